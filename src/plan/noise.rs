//! Standard normal draws for MPPI's perturbations, in bulk and in f32.
//!
//! [`fill_box_muller`] turns one 64-bit word of the generator into two independent standard
//! normals by the Box–Muller transform, `r = sqrt(-2 ln u)`, `(z0, z1) = r (cos phi, sin phi)`
//! with `phi` uniform on [0, 2 pi): 24 bits make `u` on (0, 1], 24 bits make `phi` on the first
//! quadrant and two bits pick the quadrant by the signs of `z0` and `z1` (the reflections of a
//! uniform first-quadrant angle are uniform on the circle). The words come from the generator's
//! bulk fill, the logarithm, sine and cosine are polynomials of plain IEEE operations (no
//! library calls, no fused multiply-adds), so the draws are the same bytes on every x86-64 CPU
//! and the loop over a block is vectorised by the compiler. Its largest draw is
//! `sqrt(48 ln 2) = 5.77`; tests compare moments, the distribution function and the pairs'
//! independence with the closed forms.
//!
//! [`fill_ziggurat`] is `rand_distr`'s f64 ziggurat cast to f32, one draw at a time, the
//! sampler of the results so far (`navigation.noise_sampler = "ziggurat"`).

use crate::rng::Rng;
use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};

/// Standard normals into `out` (an odd length draws one pair and drops its second member).
pub fn fill_box_muller(rng: &mut Rng, out: &mut [f32]) {
    const BLOCK: usize = 512;
    let mut words = [0u32; BLOCK];
    let mut chunks = out.chunks_exact_mut(BLOCK);
    for chunk in &mut chunks {
        rng.fill(&mut words[..]);
        transform(&words, chunk);
    }
    let rest = chunks.into_remainder();
    let words = &mut words[..rest.len().div_ceil(2) * 2];
    rng.fill(&mut words[..]);
    let even = rest.len() / 2 * 2;
    let (pairs, last) = rest.split_at_mut(even);
    transform(&words[..even], pairs);
    if let [z] = last {
        *z = box_muller(words[even], words[even + 1])[0];
    }
}

/// The pairs of `words` into `out` (as long), eight lanes at a time where the CPU has AVX2:
/// the same operations in the same order either way, so the same bits
/// (`the_avx2_and_the_baseline_transform_agree_to_the_bit`).
fn transform(words: &[u32], out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { transform_avx2(words, out) };
    }
    transform_baseline(words, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn transform_avx2(words: &[u32], out: &mut [f32]) {
    transform_baseline(words, out)
}

#[inline(always)]
fn transform_baseline(words: &[u32], out: &mut [f32]) {
    for (z, w) in out.chunks_exact_mut(2).zip(words.chunks_exact(2)) {
        [z[0], z[1]] = box_muller(w[0], w[1]);
    }
}

/// `rand_distr`'s standard normal (an f64 ziggurat) cast to f32, into `out` in order.
pub fn fill_ziggurat(rng: &mut Rng, out: &mut [f32]) {
    for z in out.iter_mut() {
        *z = StandardNormal.sample(rng);
    }
}

/// The pair of standard normals of the words `a` (radius) and `b` (angle and signs).
#[inline(always)]
fn box_muller(a: u32, b: u32) -> [f32; 2] {
    const TWO_M24: f32 = 1.0 / 16_777_216.0;
    // u on (0, 1], exact in f32.
    let u = ((a >> 8) + 1) as i32 as f32 * TWO_M24;
    let r = (-2.0 * ln(u)).sqrt();
    let f = ((b >> 8) as i32 as f32) * TWO_M24;
    let (s, c) = sin_cos_quadrant(f * std::f32::consts::FRAC_PI_2);
    let z0 = f32::from_bits((r * c).to_bits() ^ (b & 0x80) << 24);
    let z1 = f32::from_bits((r * s).to_bits() ^ (b & 0x40) << 25);
    [z0, z1]
}

/// Natural logarithm of a positive normal `x`: `x = m 2^e` with `m` in [sqrt(1/2), sqrt(2)),
/// `ln x = e ln 2 + ln m`, `ln m` by a degree-9 polynomial in `m - 1` (relative error about
/// 1e-7 over the range; `ln_matches_f64_to_f32_precision`).
#[inline(always)]
fn ln(x: f32) -> f32 {
    const SQRT_HALF_BITS: i32 = 0x3f35_04f3; // 0.70710677
    let bits = x.to_bits() as i32;
    // Exponent such that the mantissa falls in [sqrt(1/2), sqrt(2)).
    let e = (bits - SQRT_HALF_BITS) >> 23;
    let m = f32::from_bits((bits - (e << 23)) as u32);
    let e = e as f32;
    let t = m - 1.0;
    let t2 = t * t;
    let mut p = 7.037_683_6e-2f32;
    p = p * t - 1.151_461e-1;
    p = p * t + 1.167_699_9e-1;
    p = p * t - 1.242_014_1e-1;
    p = p * t + 1.424_932_3e-1;
    p = p * t - 1.666_805_8e-1;
    p = p * t + 2.000_071_4e-1;
    p = p * t - 2.499_999_4e-1;
    p = p * t + 3.333_333e-1;
    // ln 2 split in a part exact in f32 times small integers, and the rest.
    let y = p * t * t2 + e * -2.121_944_4e-4 - 0.5 * t2;
    t + y + e * 0.693_359_4
}

/// `(sin x, cos x)` for `x` in [0, pi/2]: Taylor series to degree 11 and 12, whose truncation
/// error at pi/2 is below 6e-8 and 7e-9 (`sin_cos_match_f64_on_the_quadrant`).
#[inline(always)]
fn sin_cos_quadrant(x: f32) -> (f32, f32) {
    let x2 = x * x;
    let mut s = -1.0f32 / 39_916_800.0;
    s = s * x2 + 1.0 / 362_880.0;
    s = s * x2 - 1.0 / 5_040.0;
    s = s * x2 + 1.0 / 120.0;
    s = s * x2 - 1.0 / 6.0;
    let s = x + x * x2 * s;
    let mut c = 1.0f32 / 479_001_600.0;
    c = c * x2 - 1.0 / 3_628_800.0;
    c = c * x2 + 1.0 / 40_320.0;
    c = c * x2 - 1.0 / 720.0;
    c = c * x2 + 1.0 / 24.0;
    c = c * x2 - 0.5;
    let c = 1.0 + x2 * c;
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn draws(n: usize, seed: u64) -> Vec<f32> {
        let mut out = vec![0.0; n];
        fill_box_muller(&mut Rng::seed_from_u64(seed), &mut out);
        out
    }

    /// Phi(x) (f64).
    fn phi(x: f64) -> f64 {
        0.5 * erfc(-x / std::f64::consts::SQRT_2)
    }

    /// erfc from Numerical Recipes' Chebyshev fit (relative error below 1.2e-7).
    fn erfc(x: f64) -> f64 {
        let z = x.abs();
        let t = 1.0 / (1.0 + 0.5 * z);
        let r = t
            * (-z * z - 1.265_512_23
                + t * (1.000_023_68
                    + t * (0.374_091_96
                        + t * (0.096_784_18
                            + t * (-0.186_288_06
                                + t * (0.278_868_07
                                    + t * (-1.135_203_98
                                        + t * (1.488_515_87
                                            + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
                .exp();
        if x >= 0.0 { r } else { 2.0 - r }
    }

    #[test]
    fn ln_matches_f64_to_f32_precision() {
        let mut worst = 0.0f64;
        for k in 1..=(1 << 16) {
            let u = (k as f32) / 65_536.0;
            for x in [u, u * 1e-3, u * 3.7e-7, 1.0 - u * 0.5] {
                let (got, want) = (ln(x) as f64, (x as f64).ln());
                worst = worst.max((got - want).abs() / want.abs().max(1.0));
            }
        }
        assert!(worst < 3e-7, "worst scaled error {worst:e}");
        assert_eq!(ln(1.0), 0.0);
    }

    #[test]
    fn sin_cos_match_f64_on_the_quadrant() {
        let mut worst = 0.0f64;
        for k in 0..=100_000 {
            let x = k as f32 / 100_000.0 * std::f32::consts::FRAC_PI_2;
            let (s, c) = sin_cos_quadrant(x);
            let (ws, wc) = (x as f64).sin_cos();
            worst = worst.max((s as f64 - ws).abs()).max((c as f64 - wc).abs());
        }
        assert!(worst < 3e-7, "worst error {worst:e}");
    }

    #[test]
    fn moments_match_the_standard_normal() {
        let n = 1 << 21;
        let z = draws(n, 11);
        let m = |p: i32| z.iter().map(|&v| (v as f64).powi(p)).sum::<f64>() / n as f64;
        // Standard errors: sqrt(Var(z^p) / n) with Var = E z^2p - (E z^p)^2.
        let se = |var: f64| 5.0 * (var / n as f64).sqrt();
        assert!(m(1).abs() < se(1.0), "mean {}", m(1));
        assert!((m(2) - 1.0).abs() < se(2.0), "variance {}", m(2));
        assert!(m(3).abs() < se(15.0), "third moment {}", m(3));
        assert!((m(4) - 3.0).abs() < se(96.0), "fourth moment {}", m(4));
    }

    #[test]
    fn the_distribution_function_is_the_normal_one() {
        // Kolmogorov-Smirnov against Phi; the 0.1 % critical value is 1.95 / sqrt(n).
        let n = 200_000;
        let mut z: Vec<f64> = draws(n, 5).into_iter().map(f64::from).collect();
        z.sort_by(f64::total_cmp);
        let d = z
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let f = phi(x);
                (f - i as f64 / n as f64).max((i + 1) as f64 / n as f64 - f)
            })
            .fold(0.0, f64::max);
        assert!(d < 1.95 / (n as f64).sqrt(), "KS distance {d}");
        // Tails: P(|z| > 3) = 0.0026998.
        let tail = z.iter().filter(|x| x.abs() > 3.0).count() as f64 / n as f64;
        let se = (0.0027 * (1.0 - 0.0027) / n as f64).sqrt();
        assert!((tail - 0.002_699_8).abs() < 5.0 * se, "tail {tail}");
        assert!(z[n - 1] <= 5.78 && z[0] >= -5.78);
    }

    #[test]
    fn the_two_members_of_a_pair_are_independent() {
        // Uncorrelated, and their squares too (a shared radius would correlate the squares).
        let n = 1 << 20;
        let z = draws(2 * n, 3);
        let (mut c1, mut c2) = (0.0f64, 0.0f64);
        for p in z.chunks_exact(2) {
            let (a, b) = (p[0] as f64, p[1] as f64);
            c1 += a * b;
            c2 += (a * a - 1.0) * (b * b - 1.0);
        }
        let (c1, c2) = (c1 / n as f64, c2 / n as f64 / 2.0);
        let se = 5.0 / (n as f64).sqrt();
        assert!(c1.abs() < se && c2.abs() < se, "correlations {c1} {c2}");
        // Consecutive pairs are independent as well.
        let lag: f64 = z
            .windows(3)
            .step_by(2)
            .map(|w| w[1] as f64 * w[2] as f64)
            .sum();
        assert!(
            (lag / n as f64).abs() < se,
            "lag correlation {}",
            lag / n as f64
        );
    }

    #[test]
    fn each_pair_is_the_transform_of_the_next_two_words_of_the_stream() {
        let mut rng = Rng::seed_from_u64(21);
        let z = draws(2 * 700 + 1, 21);
        for (k, p) in z.chunks(2).enumerate() {
            let (a, b) = (rand::Rng::next_u32(&mut rng), rand::Rng::next_u32(&mut rng));
            let want = box_muller(a, b);
            assert_eq!(p, &want[..p.len()], "pair {k}");
        }
    }

    #[test]
    fn the_avx2_and_the_baseline_transform_agree_to_the_bit() {
        let mut words = vec![0u32; 1 << 16];
        rng_fill(&mut words);
        // The extremes of both words too.
        words[..8].copy_from_slice(&[0, 0, u32::MAX, u32::MAX, 0, u32::MAX, u32::MAX, 0]);
        let (mut a, mut b) = (vec![0.0f32; words.len()], vec![0.0f32; words.len()]);
        transform(&words, &mut a);
        transform_baseline(&words, &mut b);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
        assert!(a.iter().all(|z| z.is_finite() && z.abs() <= 5.78));
    }

    fn rng_fill(words: &mut [u32]) {
        rand::RngExt::fill(&mut Rng::seed_from_u64(4), words);
    }

    #[test]
    fn draws_are_the_same_in_one_call_or_block_by_block_and_for_a_seed() {
        let whole = draws(1000, 9);
        assert_eq!(whole, draws(1000, 9));
        assert_ne!(whole, draws(1000, 10));
        // A prefix of the stream: the first 512 normals of a longer fill.
        assert_eq!(&draws(512, 9)[..], &whole[..512]);
        // Odd lengths drop the last pair's second member, no more.
        assert_eq!(&draws(7, 9)[..], &whole[..7]);
        assert!(whole.iter().all(|z| z.is_finite()));
    }
}
