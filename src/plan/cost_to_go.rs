//! The planner's cost-to-go from a CVaR map (`navigation.cost_to_go = "grid"`, docs/navigation.md):
//! the shortest time to the goal over the map's cells at the CVaR traction, in metres at full
//! speed, so it replaces the straight-line distance one for one. Cells are the nodes; an edge
//! joins a cell to each of its 8 neighbours; the move from `a` to `b` along heading `theta` costs
//! `l / 2 * (1 / psi1(a, theta) + 1 / psi1(b, theta))` (`l` the centres' distance, psi1 the
//! slot's left-tail CVaR of linear traction, at least [`MIN_TRACTION`]), and is closed where
//! either slot's CVaR roll or pitch exceeds the planner's limits or a centre lies within the
//! planner's map margin. Dijkstra from the goal's cell gives every cell's value; a cell with no
//! open path keeps its straight-line distance plus [`CostToGo::unreachable_m`], so the field is
//! finite everywhere and still falls towards the goal. Between centres the field is bilinear.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::cvar_map::{CvarMap, Lookup};

/// Traction below this counts as this (a slot the car barely crawls over costs 20x its length).
pub const MIN_TRACTION: f32 = 0.05;

/// The field: one value per cell centre, `[iy][ix]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CostToGo {
    nx: usize,
    ny: usize,
    inv_cell: f32,
    values: Vec<f32>,
}

/// The eight neighbour offsets.
const MOVES: [(i64, i64); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

impl CostToGo {
    /// The field of `map` towards `goal` (metres): slots whose CVaR roll exceeds `roll_max_rad`
    /// or pitch `pitch_max_rad` are closed, and so are cells whose centre lies within
    /// `margin_m` of an edge (the planner's `bounds_margin_m`).
    pub fn grid(
        map: &CvarMap,
        goal: [f32; 2],
        roll_max_rad: f32,
        pitch_max_rad: f32,
        margin_m: f32,
    ) -> CostToGo {
        let (nx, ny, cell) = (map.nx, map.ny, map.cell_m as f32);
        let look = Lookup::new(map, margin_m);
        let centre = |i: usize| {
            [
                ((i % nx) as f32 + 0.5) * cell,
                ((i / nx) as f32 + 0.5) * cell,
            ]
        };
        // The traction of the slot at cell `i` heading `th`, None where it is closed.
        let traction = |i: usize, th: f32| {
            let [x, y] = centre(i);
            let s = look.index(x, y, th)?;
            let [p1, _, roll, pitch] = map.at(s);
            (roll <= roll_max_rad && pitch <= pitch_max_rad).then_some(p1.max(MIN_TRACTION))
        };
        let n = nx * ny;
        let mut dist = vec![f64::INFINITY; n];
        let gi = |v: f32, m: usize| ((v / cell).max(0.0) as usize).min(m - 1);
        let g = gi(goal[1], ny) * nx + gi(goal[0], nx);
        dist[g] = 0.0;
        let mut heap = BinaryHeap::new();
        heap.push(Reverse((0u64, g)));
        while let Some(Reverse((bits, b))) = heap.pop() {
            let db = f64::from_bits(bits);
            if db > dist[b] {
                continue;
            }
            let (bx, by) = ((b % nx) as i64, (b / nx) as i64);
            for (dx, dy) in MOVES {
                // The move a -> b, a = b - (dx, dy), heading along (dx, dy).
                let (ax, ay) = (bx - dx, by - dy);
                if ax < 0 || ay < 0 || ax >= nx as i64 || ay >= ny as i64 {
                    continue;
                }
                let a = ay as usize * nx + ax as usize;
                let th = (dy as f32).atan2(dx as f32);
                let (Some(ta), Some(tb)) = (traction(a, th), traction(b, th)) else {
                    continue;
                };
                let l = cell as f64 * ((dx * dx + dy * dy) as f64).sqrt();
                let d = db + 0.5 * l * (1.0 / ta as f64 + 1.0 / tb as f64);
                if d < dist[a] {
                    dist[a] = d;
                    // Non-negative f64s order as their bits: a deterministic heap.
                    heap.push(Reverse((d.to_bits(), a)));
                }
            }
        }
        let far = Self::unreachable_m(map);
        let values = (0..n)
            .map(|i| {
                if dist[i].is_finite() {
                    dist[i] as f32
                } else {
                    let [x, y] = centre(i);
                    (x - goal[0]).hypot(y - goal[1]) + far
                }
            })
            .collect();
        CostToGo {
            nx,
            ny,
            inv_cell: 1.0 / cell,
            values,
        }
    }

    /// What a cell with no open path to the goal adds to its straight-line distance: more than
    /// any open path's value (every cell at the lowest traction, twice over).
    pub fn unreachable_m(map: &CvarMap) -> f32 {
        2.0 * (map.nx * map.ny) as f32 * map.cell_m as f32 * 1.5 / MIN_TRACTION
    }

    /// The value at cell `(ix, iy)`.
    pub fn cell(&self, ix: usize, iy: usize) -> f32 {
        self.values[iy * self.nx + ix]
    }

    /// The field at `(x, y)` (metres): bilinear between cell centres, clamped to the outermost
    /// centres.
    #[inline(always)]
    pub fn at(&self, x: f32, y: f32) -> f32 {
        self.at_lanes(&[x], &[y])[0]
    }

    /// [`CostToGo::at`] at `L` points: the clamps, indices (i32, exact for any map the checks
    /// allow) and fractions as lane loops the compiler vectorises, then the four corner loads and
    /// the blend lane by lane; each lane does `at`'s operations, so the same bits.
    #[inline(always)]
    pub(super) fn at_lanes<const L: usize>(&self, x: &[f32; L], y: &[f32; L]) -> [f32; L] {
        let (nx, ny) = (self.nx as i32, self.ny as i32);
        let (hx, hy) = ((self.nx - 1) as f32, (self.ny - 1) as f32);
        let (mx, my) = ((nx - 2).max(0), (ny - 2).max(0));
        let (mut fu, mut fv) = ([0.0f32; L], [0.0f32; L]);
        let (mut i0, mut i1, mut r0, mut r1) = ([0i32; L], [0i32; L], [0i32; L], [0i32; L]);
        for l in 0..L {
            let u = (x[l] * self.inv_cell - 0.5).clamp(0.0, hx);
            let v = (y[l] * self.inv_cell - 0.5).clamp(0.0, hy);
            let (i, j) = ((u as i32).min(mx), (v as i32).min(my));
            (fu[l], fv[l]) = (u - i as f32, v - j as f32);
            (i0[l], i1[l]) = (i, (i + 1).min(nx - 1));
            (r0[l], r1[l]) = (j * nx, (j + 1).min(ny - 1) * nx);
        }
        let mut out = [0.0f32; L];
        for l in 0..L {
            let at = |r: i32, i: i32| self.values[(r + i) as usize];
            let (a, b) = (at(r0[l], i0[l]), at(r0[l], i1[l]));
            let (c, d) = (at(r1[l], i0[l]), at(r1[l], i1[l]));
            let lo = a + (b - a) * fu[l];
            let hi = c + (d - c) * fu[l];
            out[l] = lo + (hi - lo) * fv[l];
        }
        out
    }

    /// Whether [`CostToGo::at8`] may serve this field: its cells fit an i32.
    pub(super) fn lanes_ok(&self) -> bool {
        self.nx >= 1
            && self.ny >= 1
            && self.values.len() == self.nx * self.ny
            && self.values.len() < i32::MAX as usize
    }

    /// [`CostToGo::at`] at eight points in AVX2's registers: the same clamps (`f32::clamp`'s
    /// two comparisons), truncations (a NaN to 0, as `as i32` does), fractions and blend, the
    /// four corners gathered; so the same bits. Needs [`CostToGo::lanes_ok`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn at8(
        &self,
        x: std::arch::x86_64::__m256,
        y: std::arch::x86_64::__m256,
    ) -> std::arch::x86_64::__m256 {
        use std::arch::x86_64::*;
        assert!(self.lanes_ok(), "a field the gathers may read");
        let (nx, ny) = (self.nx as i32, self.ny as i32);
        let (hx, hy) = ((self.nx - 1) as f32, (self.ny - 1) as f32);
        let (mx, my) = ((nx - 2).max(0), (ny - 2).max(0));
        let clamp = |v: __m256, hi: f32| {
            let (lo, hi) = (_mm256_setzero_ps(), _mm256_set1_ps(hi));
            let v = _mm256_blendv_ps(v, lo, _mm256_cmp_ps::<_CMP_LT_OQ>(v, lo));
            _mm256_blendv_ps(v, hi, _mm256_cmp_ps::<_CMP_GT_OQ>(v, hi))
        };
        let (inv, half) = (_mm256_set1_ps(self.inv_cell), _mm256_set1_ps(0.5));
        let u = clamp(_mm256_sub_ps(_mm256_mul_ps(x, inv), half), hx);
        let v = clamp(_mm256_sub_ps(_mm256_mul_ps(y, inv), half), hy);
        let trunc = |u: __m256, m: i32| {
            let ordered = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_ORD_Q>(u, u));
            let i = _mm256_and_si256(_mm256_cvttps_epi32(u), ordered);
            _mm256_min_epi32(i, _mm256_set1_epi32(m))
        };
        let (i, j) = (trunc(u, mx), trunc(v, my));
        let fu = _mm256_sub_ps(u, _mm256_cvtepi32_ps(i));
        let fv = _mm256_sub_ps(v, _mm256_cvtepi32_ps(j));
        let one = _mm256_set1_epi32(1);
        let i1 = _mm256_min_epi32(_mm256_add_epi32(i, one), _mm256_set1_epi32(nx - 1));
        let nxv = _mm256_set1_epi32(nx);
        let r0 = _mm256_mullo_epi32(j, nxv);
        let j1 = _mm256_min_epi32(_mm256_add_epi32(j, one), _mm256_set1_epi32(ny - 1));
        let r1 = _mm256_mullo_epi32(j1, nxv);
        let base = self.values.as_ptr();
        // SAFETY: every index is a cell of the field: 0 <= i, i1 < nx and 0 <= j, j1 < ny
        // (the clamps, the NaN's 0 and the mins above), `values` holds nx ny (`lanes_ok`).
        let at = |r: __m256i, i: __m256i| unsafe {
            _mm256_i32gather_ps::<4>(base, _mm256_add_epi32(r, i))
        };
        let (a, b, c, d) = (at(r0, i), at(r0, i1), at(r1, i), at(r1, i1));
        let lo = _mm256_add_ps(a, _mm256_mul_ps(_mm256_sub_ps(b, a), fu));
        let hi = _mm256_add_ps(c, _mm256_mul_ps(_mm256_sub_ps(d, c), fu));
        _mm256_add_ps(lo, _mm256_mul_ps(_mm256_sub_ps(hi, lo), fv))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::mppi::tests::{drive, drive_with};
    use crate::plan::{Mppi, MppiConfig};

    fn flat(n: usize) -> CvarMap {
        CvarMap::uniform(n, n, 1.0, 13, [1.0, 1.0, 0.0, 0.0])
    }

    #[test]
    fn on_open_ground_the_field_is_the_octile_distance() {
        let m = flat(20);
        let f = CostToGo::grid(&m, [10.5, 10.5], 0.5, 0.5, 0.0);
        for iy in 0..20usize {
            for ix in 0..20usize {
                let (dx, dy) = (ix.abs_diff(10) as f32, iy.abs_diff(10) as f32);
                let oct = dx.max(dy) + (2f32.sqrt() - 1.0) * dx.min(dy);
                assert!((f.cell(ix, iy) - oct).abs() < 1e-4, "{ix},{iy}");
            }
        }
        // Bilinear between centres, exact at them.
        assert_eq!(f.at(12.5, 10.5), f.cell(12, 10));
        let mid = f.at(13.0, 10.5);
        assert!((mid - 0.5 * (f.cell(12, 10) + f.cell(13, 10))).abs() < 1e-5);
    }

    #[test]
    fn half_traction_doubles_the_field_and_a_wall_is_gone_around() {
        let mut m = CvarMap::uniform(20, 20, 1.0, 13, [0.5, 1.0, 0.0, 0.0]);
        let f = CostToGo::grid(&m, [2.5, 10.5], 0.5, 0.5, 0.0);
        assert!((f.cell(12, 10) - 20.0).abs() < 1e-4);
        // A wall at x = 7 from y = 3 to y = 19 (over the roll limit): the way round is longer.
        for iy in 3..20 {
            m.set_cell(7, iy, [0.5, 1.0, 1.0, 0.0]);
        }
        let g = CostToGo::grid(&m, [2.5, 10.5], 0.5, 0.5, 0.0);
        assert!(g.cell(12, 10) > f.cell(12, 10) + 4.0);
        // Walled-in cells are unreachable but finite, above every open one.
        let far = CostToGo::unreachable_m(&m);
        assert!(g.cell(7, 10) >= far && g.cell(7, 10).is_finite());
        let open_max = (0..20)
            .flat_map(|y| (0..20).map(move |x| (x, y)))
            .map(|(x, y)| g.cell(x, y))
            .filter(|v| *v < far)
            .fold(0.0f32, f32::max);
        assert!(open_max < far);
    }

    #[test]
    fn the_field_is_the_cheapest_path_by_brute_force() {
        // Bellman-Ford over the same graph agrees with Dijkstra on a random map.
        use rand::{RngExt, SeedableRng};
        let mut r = crate::rng::Rng::seed_from_u64(7);
        let mut m = flat(9);
        for iy in 0..9 {
            for ix in 0..9 {
                let roll = if r.random::<f32>() < 0.2 { 1.0 } else { 0.0 };
                m.set_cell(ix, iy, [r.random_range(0.1..1.0), 1.0, roll, 0.0]);
            }
        }
        let goal = [4.5, 4.5];
        m.set_cell(4, 4, [1.0, 1.0, 0.0, 0.0]);
        let f = CostToGo::grid(&m, goal, 0.5, 0.5, 0.0);
        let look = Lookup::new(&m, 0.0);
        let n = 81;
        let mut d = vec![f64::INFINITY; n];
        d[4 * 9 + 4] = 0.0;
        for _ in 0..n {
            for a in 0..n {
                for (dx, dy) in MOVES {
                    let (bx, by) = ((a % 9) as i64 + dx, (a / 9) as i64 + dy);
                    if !(0..9).contains(&bx) || !(0..9).contains(&by) {
                        continue;
                    }
                    let b = (by * 9 + bx) as usize;
                    let th = (dy as f32).atan2(dx as f32);
                    let p = |i: usize| {
                        let s = look
                            .index((i % 9) as f32 + 0.5, (i / 9) as f32 + 0.5, th)
                            .unwrap();
                        let v = m.at(s);
                        (v[2] <= 0.5).then_some(v[0].max(MIN_TRACTION) as f64)
                    };
                    if let (Some(pa), Some(pb)) = (p(a), p(b)) {
                        let l = ((dx * dx + dy * dy) as f64).sqrt();
                        d[a] = d[a].min(d[b] + 0.5 * l * (1.0 / pa + 1.0 / pb));
                    }
                }
            }
        }
        for (i, di) in d.iter().enumerate() {
            if di.is_finite() {
                assert!((f.cell(i % 9, i / 9) as f64 - di).abs() < 1e-4, "cell {i}");
            } else {
                assert!(f.cell(i % 9, i / 9) >= CostToGo::unreachable_m(&m));
            }
        }
    }

    #[test]
    fn the_grid_cost_to_go_goes_around_a_disc_dead_ahead_where_the_straight_line_stops() {
        let mut map = CvarMap::uniform(100, 100, 0.5, 13, [1.0, 1.0, 0.05, 0.05]);
        let (cx, cy, r) = (25.0f32, 25.0f32, 6.0f32);
        for iy in 0..100 {
            for ix in 0..100 {
                let (x, y) = ((ix as f32 + 0.5) * 0.5, (iy as f32 + 0.5) * 0.5);
                if (x - cx).hypot(y - cy) < r {
                    map.set_cell(ix, iy, [1.0, 1.0, 40f32.to_radians(), 0.05]);
                }
            }
        }
        let (start, goal) = ([8.0f32, 25.0, 0.0], [42.0f32, 25.0]);
        let (_, straight_ok) = drive(&map, start, goal, 2, 120.0);
        assert!(!straight_ok, "the straight line's local minimum is gone");
        let c = MppiConfig::default();
        let field = CostToGo::grid(&map, goal, c.roll_max_rad, c.pitch_max_rad, 0.0);
        let m = Mppi::new(c, 2).with_cost_to_go(field);
        let (path, ok) = drive_with(m, &map, start, goal, 120.0);
        assert!(ok, "did not reach the goal; ended at {:?}", path.last());
        let closest = path
            .iter()
            .map(|s| (s[0] - cx).hypot(s[1] - cy))
            .fold(f32::INFINITY, f32::min);
        assert!(closest >= r - 0.25, "entered the disc ({closest} m)");
    }
}
