//! A CVaR map: for every cell and yaw bin, `[CVaR_left(psi1), CVaR_left(psi2), CVaR_right(psi3),
//! CVaR_right(psi4)]` at one risk level alpha, plus an OOD flag.

use crate::bins::ParamBins;
use crate::risk::{cvar_left, cvar_right};

/// CVaR values on a grid of cells (centres at `(ix + 0.5) * cell_m`) and `n_yaw` heading bins
/// (bin k centred on `k * 2 pi / n_yaw`).
#[derive(Debug, Clone, PartialEq)]
pub struct CvarMap {
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Cell size.
    pub cell_m: f64,
    /// Heading bins.
    pub n_yaw: usize,
    /// `[iy][ix][yaw][4]`, row-major.
    pub values: Vec<f32>,
    /// `[iy][ix][yaw]`: 1 where the prediction counts as out of distribution.
    pub ood: Vec<u8>,
    /// `[iy][ix][yaw][4]`: the learned weight n_k / (n_k + n_prior) of an evidential model's
    /// posterior per parameter (empty for a source without evidence).
    pub weight: Vec<f32>,
    /// `[iy][ix][yaw][4]`: the CVaR values of the physics prior alone at the same slots and
    /// alpha, for a model whose posterior falls back to it (empty otherwise).
    pub prior_values: Vec<f32>,
}

impl CvarMap {
    /// A map with the same values everywhere.
    pub fn uniform(nx: usize, ny: usize, cell_m: f64, n_yaw: usize, v: [f32; 4]) -> CvarMap {
        CvarMap {
            nx,
            ny,
            cell_m,
            n_yaw,
            values: v
                .iter()
                .copied()
                .cycle()
                .take(nx * ny * n_yaw * 4)
                .collect(),
            ood: vec![0; nx * ny * n_yaw],
            weight: Vec::new(),
            prior_values: Vec::new(),
        }
    }

    /// From PMFs `[ny][nx][yaw][4][B]` at risk level `alpha` (the scalar reference functions of
    /// `risk`, applied per cell; proven equal to them by `plan::cvar_map::tests`).
    pub fn from_pmfs(
        nx: usize,
        ny: usize,
        cell_m: f64,
        n_yaw: usize,
        pmfs: &[f32],
        bins: &ParamBins,
        alpha: f32,
    ) -> CvarMap {
        let b = bins.0[0].n;
        let centres: Vec<Vec<f32>> = bins.0.iter().map(|x| x.centres()).collect();
        let n = nx * ny * n_yaw;
        assert_eq!(pmfs.len(), n * 4 * b, "PMF field size");
        let mut values = Vec::with_capacity(n * 4);
        for c in pmfs.chunks_exact(4 * b) {
            for k in 0..4 {
                let p = &c[k * b..(k + 1) * b];
                values.push(if k < 2 {
                    cvar_left(p, &centres[k], alpha)
                } else {
                    cvar_right(p, &centres[k], alpha)
                });
            }
        }
        CvarMap {
            nx,
            ny,
            cell_m,
            n_yaw,
            values,
            ood: vec![0; n],
            weight: Vec::new(),
            prior_values: Vec::new(),
        }
    }

    /// Index of the cell and yaw bin of a pose, `None` off the map (the planner's own lookup,
    /// in f32).
    #[inline]
    pub fn index(&self, x_m: f32, y_m: f32, yaw_rad: f32) -> Option<usize> {
        Lookup::new(self, 0.0).index(x_m, y_m, yaw_rad)
    }

    /// The four CVaR values at slot `i` (from [`CvarMap::index`]).
    #[inline]
    pub fn at(&self, i: usize) -> [f32; 4] {
        let v = &self.values[i * 4..i * 4 + 4];
        [v[0], v[1], v[2], v[3]]
    }

    /// The learned weights at slot `i` (NaN where the map has none).
    #[inline]
    pub fn weight_at(&self, i: usize) -> [f32; 4] {
        match self.weight.get(i * 4..i * 4 + 4) {
            Some(v) => [v[0], v[1], v[2], v[3]],
            None => [f32::NAN; 4],
        }
    }

    /// The physics prior's CVaR values at slot `i` (NaN where the map has none).
    #[inline]
    pub fn prior_at(&self, i: usize) -> [f32; 4] {
        match self.prior_values.get(i * 4..i * 4 + 4) {
            Some(v) => [v[0], v[1], v[2], v[3]],
            None => [f32::NAN; 4],
        }
    }

    /// Sets the values of every yaw bin of cell `(ix, iy)`.
    pub fn set_cell(&mut self, ix: usize, iy: usize, v: [f32; 4]) {
        for k in 0..self.n_yaw {
            let i = ((iy * self.nx + ix) * self.n_yaw + k) * 4;
            self.values[i..i + 4].copy_from_slice(&v);
        }
    }

    /// Extent along x.
    pub fn size_x_m(&self) -> f64 {
        self.nx as f64 * self.cell_m
    }

    /// Extent along y.
    pub fn size_y_m(&self) -> f64 {
        self.ny as f64 * self.cell_m
    }
}

/// Cell and heading-bin lookup with the reciprocals precomputed (the rollout's inner loop).
pub(super) struct Lookup {
    inv_cell: f32,
    lo: f32,
    hi_x: f32,
    hi_y: f32,
    nx: usize,
    ny: usize,
    n_yaw: usize,
    yaw_scale: f32,
}

impl Lookup {
    #[inline(always)]
    pub(super) fn new(map: &CvarMap, margin: f32) -> Lookup {
        Lookup {
            inv_cell: (1.0 / map.cell_m) as f32,
            lo: margin,
            hi_x: map.size_x_m() as f32 - margin,
            hi_y: map.size_y_m() as f32 - margin,
            nx: map.nx,
            ny: map.ny,
            n_yaw: map.n_yaw,
            yaw_scale: map.n_yaw as f32 / std::f32::consts::TAU,
        }
    }

    /// The slot of [`CvarMap::index`], `None` within the margin of an edge or off the map.
    #[inline(always)]
    pub(super) fn index(&self, x: f32, y: f32, yaw: f32) -> Option<usize> {
        if !(x >= self.lo && y >= self.lo && x < self.hi_x && y < self.hi_y) {
            return None;
        }
        let (ix, iy) = ((x * self.inv_cell) as usize, (y * self.inv_cell) as usize);
        if ix >= self.nx || iy >= self.ny {
            return None;
        }
        // Nearest bin centre: floor(v + 1/2), by truncation corrected for negative values (no
        // libm round / fmod calls in the rollout's inner loop), then wrapped.
        let v = yaw * self.yaw_scale + 0.5;
        let t = v as i64;
        let f = t - i64::from(v < t as f32);
        let n = self.n_yaw as i64;
        // Headings of rollouts stay within a turn or two of the start: no division then.
        let k = if (0..n).contains(&f) {
            f
        } else if (-n..0).contains(&f) {
            f + n
        } else if (n..2 * n).contains(&f) {
            f - n
        } else {
            f.rem_euclid(n)
        } as usize;
        Some((iy * self.nx + ix) * self.n_yaw + k)
    }

    /// Whether [`Lookup::index8`] may serve `map` (the map this lookup was made of): its slots
    /// fit an i32, its arrays have their sizes (the gathers read no bounds-checked slice), the
    /// margin is not negative (the truncation to a cell is then the scalar `as usize`'s).
    pub(super) fn lanes_ok(&self, map: &CvarMap) -> bool {
        let slots = map
            .nx
            .checked_mul(map.ny)
            .and_then(|c| c.checked_mul(map.n_yaw));
        self.lo >= 0.0
            && slots.is_some_and(|s| {
                s < i32::MAX as usize / 4 && map.values.len() == 4 * s && map.ood.len() == s
            })
    }

    /// [`Lookup::index`] of eight poses at once in AVX2's registers: the slots, and a bit per
    /// lane (bit `l` for lane `l`) set where the slot is the scalar lookup's `Some`. A lane left
    /// unset is off the map, or its heading is beyond `[-n_yaw, 2 n_yaw)` bins (the scalar
    /// lookup's `rem_euclid` branch, or a NaN): the scalar lookup tells which.
    /// Every step is the scalar one's: the same float products and sum, truncation to a cell
    /// (exact for the non-negative in-bound coordinates [`Lookup::lanes_ok`] asks for),
    /// `floor` where the scalar corrects the truncation (equal for every f32 below 2^31), the
    /// same wrap, and the slot in i32 (exact by `lanes_ok`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn index8(
        &self,
        x: std::arch::x86_64::__m256,
        y: std::arch::x86_64::__m256,
        yaw: std::arch::x86_64::__m256,
    ) -> Slots8 {
        use std::arch::x86_64::*;
        let (lo, inv) = (_mm256_set1_ps(self.lo), _mm256_set1_ps(self.inv_cell));
        let inside = _mm256_and_ps(
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GE_OQ>(x, lo),
                _mm256_cmp_ps::<_CMP_GE_OQ>(y, lo),
            ),
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_LT_OQ>(x, _mm256_set1_ps(self.hi_x)),
                _mm256_cmp_ps::<_CMP_LT_OQ>(y, _mm256_set1_ps(self.hi_y)),
            ),
        );
        let ix = _mm256_cvttps_epi32(_mm256_mul_ps(x, inv));
        let iy = _mm256_cvttps_epi32(_mm256_mul_ps(y, inv));
        // Unsigned `<= n - 1`, so a truncation's 0x80000000 (2^31 and beyond) is out too.
        let below = |i: __m256i, n: usize| {
            let top = _mm256_set1_epi32(n as i32 - 1);
            _mm256_cmpeq_epi32(_mm256_min_epu32(i, top), i)
        };
        let cell = _mm256_and_si256(below(ix, self.nx), below(iy, self.ny));
        let v = _mm256_add_ps(
            _mm256_mul_ps(yaw, _mm256_set1_ps(self.yaw_scale)),
            _mm256_set1_ps(0.5),
        );
        let f = _mm256_cvttps_epi32(_mm256_floor_ps(v));
        let n = self.n_yaw as i32;
        let wrap_ok = _mm256_and_si256(
            _mm256_cmpgt_epi32(f, _mm256_set1_epi32(-n - 1)),
            _mm256_cmpgt_epi32(_mm256_set1_epi32(2 * n), f),
        );
        let nv = _mm256_set1_epi32(n);
        let up = _mm256_and_si256(_mm256_cmpgt_epi32(_mm256_setzero_si256(), f), nv);
        let down = _mm256_and_si256(_mm256_cmpgt_epi32(f, _mm256_set1_epi32(n - 1)), nv);
        let k = _mm256_sub_epi32(_mm256_add_epi32(f, up), down);
        let row = _mm256_add_epi32(
            _mm256_mullo_epi32(iy, _mm256_set1_epi32(self.nx as i32)),
            ix,
        );
        let slot = _mm256_add_epi32(_mm256_mullo_epi32(row, nv), k);
        let on = _mm256_and_si256(_mm256_castps_si256(inside), cell);
        let ok = _mm256_and_si256(on, wrap_ok);
        Slots8 {
            slot,
            ok: _mm256_movemask_ps(_mm256_castsi256_ps(ok)) as u8,
        }
    }
}

/// Eight lanes' slots from [`Lookup::index8`].
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(super) struct Slots8 {
    /// The slots (meaningful in the lanes of `ok`).
    pub(super) slot: std::arch::x86_64::__m256i,
    /// Lanes whose slot is the scalar lookup's.
    pub(super) ok: u8,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DatasetConfig;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn map_of_a_known_pmf_field_equals_the_scalar_reference() {
        let bins = ParamBins::from_config(&DatasetConfig::default());
        let (nx, ny, ny_aw) = (3, 2, 4);
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let pmfs: Vec<f32> = (0..nx * ny * ny_aw * 4)
            .flat_map(|_| {
                let w: Vec<f32> = (0..12).map(|_| r.random_range(0.0f32..1.0)).collect();
                let s: f32 = w.iter().sum();
                w.into_iter().map(move |x| x / s)
            })
            .collect();
        let m = CvarMap::from_pmfs(nx, ny, 0.5, ny_aw, &pmfs, &bins, 0.4);
        for slot in 0..nx * ny * ny_aw {
            for k in 0..4 {
                let p = &pmfs[(slot * 4 + k) * 12..(slot * 4 + k + 1) * 12];
                let c = bins.0[k].centres();
                let want = if k < 2 {
                    cvar_left(p, &c, 0.4)
                } else {
                    cvar_right(p, &c, 0.4)
                };
                assert_eq!(m.at(slot)[k], want);
            }
        }
        // Lookup: cell (ix 1, iy 1) is slot 1 * 3 + 1; a heading just under 2 pi wraps to bin 0.
        assert_eq!(m.index(0.7, 0.6, 6.27), Some((3 + 1) * 4));
        assert_eq!(
            m.index(0.7, 0.6, std::f32::consts::FRAC_PI_2),
            Some((3 + 1) * 4 + 1)
        );
        assert_eq!(m.index(-0.1, 0.6, 0.0), None);
        assert_eq!(m.index(1.6, 0.6, 0.0), None);
    }
}
