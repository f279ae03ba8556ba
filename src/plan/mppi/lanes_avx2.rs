//! Eight of MPPI's rollouts stepped in AVX2's registers from start to end: the states stay in
//! registers, the goal test, map lookup ([`Lookup::index8`]), constraints, CVaR and control
//! gathers and the bicycle update are vector instructions, and a lane goes through the scalar
//! scan ([`Mppi::scan_one`]) only in the step it ends in (or where its heading needs the
//! scalar wrap), the library `tan` / `sin_cos` only past the polynomials' ranges. Every lane
//! does [`Mppi::step`]'s operations in its order (no fused multiply-adds, IEEE division and
//! square root), so its cost is bit for bit [`Mppi::rollout_cost`]'s
//! (`lockstep_rollouts_cost_exactly_what_single_rollouts_cost`).

use std::arch::x86_64::*;

use super::lockstep::{LaneAt, Scan};
use super::*;

/// Eight f32 lanes' values as an array.
#[target_feature(enable = "avx2")]
#[inline]
fn arr(v: __m256) -> [f32; 8] {
    let mut a = [0.0f32; 8];
    // SAFETY: stores 8 f32s into an array of 8.
    unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) };
    a
}

/// An array of eight f32s as lanes.
#[target_feature(enable = "avx2")]
#[inline]
fn lanes(a: &[f32; 8]) -> __m256 {
    // SAFETY: loads 8 f32s from an array of 8.
    unsafe { _mm256_loadu_ps(a.as_ptr()) }
}

/// The lanes of `bits` (bit `l` for lane `l`) as a mask (all ones where set).
#[target_feature(enable = "avx2")]
#[inline]
fn mask_of(bits: u8) -> __m256 {
    let lane = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    let b = _mm256_set1_epi32(i32::from(bits));
    _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(b, lane), lane))
}

/// The bits of a mask's lanes.
#[target_feature(enable = "avx2")]
#[inline]
fn bits_of(m: __m256) -> u8 {
    _mm256_movemask_ps(m) as u8
}

/// The four CVaR values of the slots of the lanes of `bits` (zeros elsewhere), transposed to
/// one register per value: a 16-byte load per lane and a 4 x 4 transpose in each half, fewer
/// micro-operations than four gathers.
#[target_feature(enable = "avx2")]
#[inline]
fn cells8(values: &[f32], slot: __m256i, bits: u8) -> [__m256; 4] {
    if bits == 0 {
        return [_mm256_setzero_ps(); 4];
    }
    let mut at = [0i32; 8];
    // The other lanes read slot 0 (a map with a lane on it has one) and are zeroed after.
    let m = mask_of(bits);
    // SAFETY: stores 8 i32s into an array of 8.
    unsafe {
        _mm256_storeu_si256(
            at.as_mut_ptr().cast(),
            _mm256_and_si256(slot, _mm256_castps_si256(m)),
        )
    };
    let row = |l: usize| {
        let i = 4 * at[l] as usize;
        let r: &[f32; 4] = values[i..i + 4].try_into().unwrap();
        // SAFETY: loads 4 f32s from an array of 4.
        unsafe { _mm_loadu_ps(r.as_ptr()) }
    };
    let pair = |a: usize| _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(row(a)), row(a + 4));
    let (y0, y1, y2, y3) = (pair(0), pair(1), pair(2), pair(3));
    let (t0, t1) = (_mm256_unpacklo_ps(y0, y1), _mm256_unpackhi_ps(y0, y1));
    let (t2, t3) = (_mm256_unpacklo_ps(y2, y3), _mm256_unpackhi_ps(y2, y3));
    let pd = _mm256_castps_pd;
    let lo = |a: __m256, b: __m256| _mm256_castpd_ps(_mm256_unpacklo_pd(pd(a), pd(b)));
    let hi = |a: __m256, b: __m256| _mm256_castpd_ps(_mm256_unpackhi_pd(pd(a), pd(b)));
    [lo(t0, t2), hi(t0, t2), lo(t1, t3), hi(t1, t3)].map(|v| _mm256_and_ps(v, m))
}

/// [`tan_poly`] in the lanes, the same operations in the same order.
#[target_feature(enable = "avx2")]
#[inline]
fn tan_poly8(x: __m256) -> __m256 {
    let c = _mm256_set1_ps;
    let x2 = _mm256_mul_ps(x, x);
    let mut p = _mm256_mul_ps(x2, c(62.0 / 2835.0));
    p = _mm256_mul_ps(x2, _mm256_add_ps(c(17.0 / 315.0), p));
    p = _mm256_mul_ps(x2, _mm256_add_ps(c(2.0 / 15.0), p));
    p = _mm256_mul_ps(x2, _mm256_add_ps(c(1.0 / 3.0), p));
    _mm256_mul_ps(x, _mm256_add_ps(c(1.0), p))
}

/// [`sin_cos_poly`] in the lanes, the same operations in the same order.
#[target_feature(enable = "avx2")]
#[inline]
fn sin_cos_poly8(x: __m256) -> (__m256, __m256) {
    let c = _mm256_set1_ps;
    let x2 = _mm256_mul_ps(x, x);
    let s = _mm256_sub_ps(c(1.0 / 6.0), _mm256_div_ps(x2, c(120.0)));
    let s = _mm256_mul_ps(x, _mm256_sub_ps(c(1.0), _mm256_mul_ps(x2, s)));
    let k = _mm256_sub_ps(c(0.5), _mm256_div_ps(x2, c(24.0)));
    let k = _mm256_sub_ps(c(1.0), _mm256_mul_ps(x2, k));
    (s, k)
}

/// The lanes of `bits` where `|x| > max`.
#[target_feature(enable = "avx2")]
#[inline]
fn beyond(x: __m256, max: f32, bits: u8) -> u8 {
    let abs = _mm256_andnot_ps(_mm256_set1_ps(-0.0), x);
    bits & bits_of(_mm256_cmp_ps::<_CMP_GT_OQ>(abs, _mm256_set1_ps(max)))
}

/// Eight rollouts' states in the registers: pose, the heading's sine and cosine, cost, and
/// the lanes still going (bit `l` for lane `l`).
#[derive(Clone, Copy)]
struct Chunk {
    x: __m256,
    y: __m256,
    th: __m256,
    sn: __m256,
    cs: __m256,
    cost: __m256,
    live: u8,
}

impl Mppi {
    /// The costs of sampled rollouts `k0 .. k0 + 8 N` into `out` (length `8 N`), their
    /// perturbations lane-major in `lanes` (`[N][horizon][2][8]`, and `[rollout][step]` in
    /// `eps`): `N` chunks of eight lanes stepped in turn, so each step's latency chain (lookup,
    /// gathers, update) is hidden behind the other chunks' steps.
    ///
    /// # Safety
    /// The CPU must have AVX2, and [`Mppi::lanes_ok`] must hold for `map`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn rollouts8_avx2<const N: usize>(
        &self,
        map: &CvarMap,
        state: [f32; 3],
        goal: [f32; 2],
        k0: usize,
        lanes: &[f32],
        out: &mut [f32],
    ) {
        let (h, k) = (self.cfg.horizon, Consts::new(&self.cfg, map));
        assert!(
            lanes.len() >= N * 16 * h && out.len() == 8 * N,
            "lanes and costs of N chunks"
        );
        let s0 = Lane::new(state);
        let set = _mm256_set1_ps;
        let mut ch = [Chunk {
            x: set(s0.x),
            y: set(s0.y),
            th: set(s0.th),
            sn: set(s0.sn),
            cs: set(s0.cs),
            cost: set(0.0),
            live: 0xff,
        }; N];
        let eps = &self.eps[k0 * h..(k0 + 8 * N) * h];
        for t in 0..h {
            let mut any = false;
            for (n, (c, out)) in ch.iter_mut().zip(out.chunks_exact_mut(8)).enumerate() {
                if c.live != 0 {
                    let eps = &eps[8 * n * h..8 * (n + 1) * h];
                    let e = &lanes[16 * (n * h + t)..16 * (n * h + t + 1)];
                    // SAFETY: the caller's.
                    unsafe { self.step8(&k, (map, goal), (eps, e), t, c, out) };
                    any |= c.live != 0;
                }
            }
            if !any {
                return;
            }
        }
        for (c, out) in ch.iter().zip(out.chunks_exact_mut(8)) {
            let (xa, ya, ca) = (arr(c.x), arr(c.y), arr(c.cost));
            for l in (0..8).filter(|l| c.live >> l & 1 == 1) {
                out[l] = ca[l] + self.cost_to_go(xa[l], ya[l], goal);
            }
        }
    }

    /// Step `t` of the chunk `ch` of eight rollouts whose perturbations are `eps`
    /// (`[8][horizon]`), step `t`'s in `e` (`[2][8]`): the lanes that end write their costs
    /// into `out` and leave `live`.
    ///
    /// # Safety
    /// The CPU must have AVX2, and [`Mppi::lanes_ok`] must hold for `map`.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn step8(
        &self,
        k: &Consts,
        (map, goal): (&CvarMap, [f32; 2]),
        (eps, e): (&[[f32; 2]], &[f32]),
        t: usize,
        ch: &mut Chunk,
        out: &mut [f32],
    ) {
        let c = &self.cfg;
        let set = _mm256_set1_ps;
        let Chunk {
            mut x,
            mut y,
            mut th,
            mut sn,
            mut cs,
            mut cost,
            mut live,
        } = *ch;
        {
            let (dx, dy) = (
                _mm256_sub_ps(x, set(goal[0])),
                _mm256_sub_ps(y, set(goal[1])),
            );
            let d2 = _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy));
            let g = match &self.field {
                None => _mm256_sqrt_ps(d2),
                Some(f) => f.at8(x, y),
            };
            let look = if t == 0 { &k.on_map } else { &k.look };
            let at = look.index8(x, y, th);
            let goal_in = bits_of(_mm256_cmp_ps::<_CMP_LE_OQ>(d2, set(k.r2)));
            let mut fast = live & !goal_in & at.ok;
            let [p1, p2, roll, pitch] = cells8(&map.values, at.slot, fast);
            if t > 0 {
                let over = _mm256_or_ps(
                    _mm256_cmp_ps::<_CMP_GT_OQ>(roll, set(c.roll_max_rad)),
                    _mm256_cmp_ps::<_CMP_GT_OQ>(pitch, set(c.pitch_max_rad)),
                );
                fast &= !bits_of(over);
            }
            let (mut p1, mut p2) = (p1, p2);
            let (e0, e1) = (
                lanes(e[..8].try_into().unwrap()),
                lanes(e[8..16].try_into().unwrap()),
            );
            let [n0, n1] = self.nominal[t];
            let (mut v, mut delta) = (_mm256_add_ps(set(n0), e0), _mm256_add_ps(set(n1), e1));
            let mut ood = if k.ood_cost == 0.0 {
                // Adding zero changes no cost (a cost is never -0), so no flags are read.
                0u8
            } else {
                let mut slots = [0i32; 8];
                // SAFETY: stores 8 i32s into an array of 8.
                unsafe { _mm256_storeu_si256(slots.as_mut_ptr().cast(), at.slot) };
                (0..8)
                    .filter(|&l| fast >> l & 1 == 1 && map.ood[slots[l] as usize] != 0)
                    .fold(0u8, |b, l| b | 1 << l)
            };
            let mut act = fast;
            let slow = live & !fast;
            if slow != 0 {
                let (xa, ya, tha) = (arr(x), arr(y), arr(th));
                let (d2a, ga, ca) = (arr(d2), arr(g), arr(cost));
                let (mut p1a, mut p2a, mut va, mut da) = (arr(p1), arr(p2), arr(v), arr(delta));
                for l in (0..8).filter(|l| slow >> l & 1 == 1) {
                    let pose = [xa[l], ya[l], tha[l]];
                    let (d2, g, cost) = (d2a[l], ga[l], ca[l]);
                    let lane = LaneAt {
                        t,
                        l,
                        pose,
                        d2,
                        g,
                        cost,
                    };
                    match self.scan_one(k, map, eps, lane) {
                        Scan::End(end) => {
                            out[l] = end;
                            live &= !(1 << l);
                        }
                        Scan::Go(s) => {
                            (p1a[l], p2a[l], va[l], da[l]) = (s.p1, s.p2, s.v, s.delta);
                            ood |= u8::from(s.ood) << l;
                            act |= 1 << l;
                        }
                    }
                }
                (p1, p2, v, delta) = (lanes(&p1a), lanes(&p2a), lanes(&va), lanes(&da));
            }
            if act == 0 {
                ch.live = live;
                return;
            }
            // The bicycle update, lane-parallel; inactive lanes keep their states.
            let mut tn = tan_poly8(delta);
            let wide = beyond(delta, TAN_POLY_MAX, act);
            if wide != 0 {
                let mut a = arr(tn);
                let d = arr(delta);
                for l in (0..8).filter(|l| wide >> l & 1 == 1) {
                    a[l] = d[l].tan();
                }
                tn = lanes(&a);
            }
            let dth = _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(set(k.turn), p2), v), tn);
            let (mut sd, mut cd) = sin_cos_poly8(dth);
            let wide = beyond(dth, SIN_COS_POLY_MAX, act);
            if wide != 0 {
                let (mut sa, mut ca, d) = (arr(sd), arr(cd), arr(dth));
                for l in (0..8).filter(|l| wide >> l & 1 == 1) {
                    (sa[l], ca[l]) = d[l].sin_cos();
                }
                (sd, cd) = (lanes(&sa), lanes(&ca));
            }
            let dist = _mm256_mul_ps(_mm256_mul_ps(set(c.dt_s), p1), v);
            let nsn = _mm256_add_ps(_mm256_mul_ps(sn, cd), _mm256_mul_ps(cs, sd));
            let ncs = _mm256_sub_ps(_mm256_mul_ps(cs, cd), _mm256_mul_ps(sn, sd));
            let inc = _mm256_add_ps(set(k.step_cost), _mm256_mul_ps(set(k.dist_cost), g));
            let mut step = _mm256_add_ps(cost, inc);
            if ood != 0 {
                let with = _mm256_add_ps(step, set(k.ood_cost));
                step = _mm256_blendv_ps(step, with, mask_of(ood));
            }
            let m = mask_of(act);
            let pick = |new: __m256, old: __m256| _mm256_blendv_ps(old, new, m);
            x = pick(_mm256_add_ps(x, _mm256_mul_ps(dist, cs)), x);
            y = pick(_mm256_add_ps(y, _mm256_mul_ps(dist, sn)), y);
            th = pick(_mm256_add_ps(th, dth), th);
            (sn, cs, cost) = (pick(nsn, sn), pick(ncs, cs), pick(step, cost));
        }
        *ch = Chunk {
            x,
            y,
            th,
            sn,
            cs,
            cost,
            live,
        };
    }
}

/// The 8 x 8 transpose of `r` (row `i` of the result holds element `i` of every input).
#[target_feature(enable = "avx2")]
#[inline]
fn transpose8(r: [__m256; 8]) -> [__m256; 8] {
    let (lo, hi) = (_mm256_unpacklo_ps, _mm256_unpackhi_ps);
    let t = [
        lo(r[0], r[1]),
        hi(r[0], r[1]),
        lo(r[2], r[3]),
        hi(r[2], r[3]),
        lo(r[4], r[5]),
        hi(r[4], r[5]),
        lo(r[6], r[7]),
        hi(r[6], r[7]),
    ];
    let (a, b) = (_mm256_shuffle_ps::<0x44>, _mm256_shuffle_ps::<0xee>);
    let u = [
        a(t[0], t[2]),
        b(t[0], t[2]),
        a(t[1], t[3]),
        b(t[1], t[3]),
        a(t[4], t[6]),
        b(t[4], t[6]),
        a(t[5], t[7]),
        b(t[5], t[7]),
    ];
    let (low, high) = (
        _mm256_permute2f128_ps::<0x20>,
        _mm256_permute2f128_ps::<0x31>,
    );
    [
        low(u[0], u[4]),
        low(u[1], u[5]),
        low(u[2], u[6]),
        low(u[3], u[7]),
        high(u[0], u[4]),
        high(u[1], u[5]),
        high(u[2], u[6]),
        high(u[3], u[7]),
    ]
}

/// `x.clamp(lo, hi)` in the lanes: `f32::clamp`'s two comparisons (a NaN stays).
#[target_feature(enable = "avx2")]
#[inline]
fn clamp8(x: __m256, lo: f32, hi: f32) -> __m256 {
    let (lo, hi) = (_mm256_set1_ps(lo), _mm256_set1_ps(hi));
    let x = _mm256_blendv_ps(x, lo, _mm256_cmp_ps::<_CMP_LT_OQ>(x, lo));
    _mm256_blendv_ps(x, hi, _mm256_cmp_ps::<_CMP_GT_OQ>(x, hi))
}

impl Perturb {
    /// [`Perturb::filter`] of eight rollouts in AVX2's registers: four steps of the draws
    /// (eight f32s per rollout) loaded and transposed to one register per step and component,
    /// the filter's operations in its order, and the perturbations transposed back; the steps
    /// past the last multiple of four as the scalar filter does them.
    #[target_feature(enable = "avx2")]
    pub(super) fn filter8_avx2(
        &self,
        z: &[f32],
        eps: &mut [[f32; 2]],
        lanes: &mut [f32],
        nominal: &[[f32; 2]],
    ) {
        let h = nominal.len();
        assert!(
            z.len() == 16 * h && eps.len() == 8 * h && lanes.len() >= 16 * h,
            "8 rollouts"
        );
        let (a, b, [sv, sd], [vmax, dmax]) = (self.a, self.b, self.std, self.max);
        let set = _mm256_set1_ps;
        let (mut n0, mut n1) = (_mm256_setzero_ps(), _mm256_setzero_ps());
        let mut t0 = 0;
        while t0 + 4 <= h {
            let zt = transpose8(std::array::from_fn(|l| {
                lanes_at(&z[2 * (l * h + t0)..2 * (l * h + t0) + 8])
            }));
            let mut et = [_mm256_setzero_ps(); 8];
            for s in 0..4 {
                let t = t0 + s;
                let (z0, z1) = (zt[2 * s], zt[2 * s + 1]);
                (n0, n1) = if t == 0 {
                    (z0, z1)
                } else {
                    let ar = |n: __m256, z: __m256| {
                        _mm256_add_ps(_mm256_mul_ps(set(a), n), _mm256_mul_ps(set(b), z))
                    };
                    (ar(n0, z0), ar(n1, z1))
                };
                let [v0, d0] = nominal[t];
                let v = clamp8(
                    _mm256_add_ps(set(v0), _mm256_mul_ps(set(sv), n0)),
                    0.0,
                    vmax,
                );
                let d = clamp8(
                    _mm256_add_ps(set(d0), _mm256_mul_ps(set(sd), n1)),
                    -dmax,
                    dmax,
                );
                let (e0, e1) = (_mm256_sub_ps(v, set(v0)), _mm256_sub_ps(d, set(d0)));
                store_at(&mut lanes[16 * t..16 * t + 8], e0);
                store_at(&mut lanes[16 * t + 8..16 * t + 16], e1);
                (et[2 * s], et[2 * s + 1]) = (e0, e1);
            }
            for (l, row) in transpose8(et).into_iter().enumerate() {
                let e = eps[l * h + t0..l * h + t0 + 4].as_flattened_mut();
                store_at(e, row);
            }
            t0 += 4;
        }
        self.filter_from::<8>(z, eps, lanes, nominal, t0, (arr(n0), arr(n1)));
    }
}

/// The first eight f32s of `a` as lanes.
#[target_feature(enable = "avx2")]
#[inline]
fn lanes_at(a: &[f32]) -> __m256 {
    lanes(a[..8].try_into().unwrap())
}

/// The lanes into the first eight f32s of `a`.
#[target_feature(enable = "avx2")]
#[inline]
fn store_at(a: &mut [f32], v: __m256) {
    let a: &mut [f32; 8] = (&mut a[..8]).try_into().unwrap();
    // SAFETY: stores 8 f32s into an array of 8.
    unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) };
}
