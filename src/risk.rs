//! CVaR of binned PMFs (paper fig. cvar_definition; MATH.md "CVaR of a binned PMF").
//!
//! With bin values `v_1 < ... < v_B` and masses `p_b`, the left tail takes bins from the bottom
//! until their mass reaches `alpha`, the last one only with the part of its mass needed to reach
//! `alpha` exactly, and averages their values: `CVaR_left = (1 / alpha) sum mass * value`. The
//! right tail does the same from the top. `alpha = 1` gives the mean; `CVaR_left <= mean <=
//! CVaR_right`; both are monotone in `alpha`. EVORA's code rounded the tail to whole bins; this is
//! the exact fractional rule. Computed in f64.

use crate::error::{Error, Result};

/// Averages the worst `alpha` of mass taken in the order of `order` (bin indices).
#[inline]
fn tail(pmf: &[f32], values: &[f32], alpha: f32, order: impl Iterator<Item = usize>) -> f32 {
    let alpha = alpha as f64;
    let (mut taken, mut acc) = (0.0f64, 0.0f64);
    for b in order {
        let need = alpha - taken;
        if need <= 0.0 {
            break;
        }
        let m = (pmf[b] as f64).min(need);
        taken += m;
        acc += m * values[b] as f64;
    }
    // Divide by the mass actually taken: equals alpha for a normalised PMF, and keeps alpha = 1
    // equal to the mean when rounding leaves the PMF a hair short of 1.
    if taken > 0.0 {
        (acc / taken) as f32
    } else {
        values[0]
    }
}

/// Left-tail CVaR (worst = low values, used for traction psi1, psi2). Invalid input is a
/// programming error here (checked with `debug_assert!`); use [`cvar_left_checked`] for data
/// from outside. Proven by `risk::tests` (`one_hot_gives_its_value`, `hand_worked_fractional_bin`,
/// `agrees_with_sample_cvar`) and the proptest `cvar_invariants`.
pub fn cvar_left(pmf: &[f32], values: &[f32], alpha: f32) -> f32 {
    debug_assert!(
        check(pmf, values, alpha).is_ok(),
        "{:?}",
        check(pmf, values, alpha)
    );
    tail(pmf, values, alpha, 0..pmf.len())
}

/// Right-tail CVaR (worst = high values, used for |roll| psi3 and |pitch| psi4). See
/// [`cvar_left`]; proven by the same tests.
pub fn cvar_right(pmf: &[f32], values: &[f32], alpha: f32) -> f32 {
    debug_assert!(
        check(pmf, values, alpha).is_ok(),
        "{:?}",
        check(pmf, values, alpha)
    );
    tail(pmf, values, alpha, (0..pmf.len()).rev())
}

/// Mean of a binned PMF (`sum p v / sum p`), the `alpha = 1` limit of both tails.
pub fn mean(pmf: &[f32], values: &[f32]) -> f32 {
    let s: f64 = pmf.iter().map(|&p| p as f64).sum();
    let m: f64 = pmf
        .iter()
        .zip(values)
        .map(|(&p, &v)| p as f64 * v as f64)
        .sum();
    (m / s) as f32
}

fn check(pmf: &[f32], values: &[f32], alpha: f32) -> Result<()> {
    let bad = |reason: String| {
        Err(Error::InvalidInput {
            what: "CVaR input".into(),
            reason,
        })
    };
    if pmf.is_empty() || pmf.len() != values.len() {
        return bad(format!(
            "pmf has {} bins and values {}",
            pmf.len(),
            values.len()
        ));
    }
    if !(alpha > 0.0 && alpha <= 1.0) {
        return bad(format!("alpha must be in (0, 1], got {alpha}"));
    }
    if let Some(p) = pmf.iter().find(|p| !p.is_finite() || **p < 0.0) {
        return bad(format!("pmf entries must be finite and >= 0, found {p}"));
    }
    let s: f64 = pmf.iter().map(|&p| p as f64).sum();
    if (s - 1.0).abs() > 1e-3 {
        return bad(format!("pmf must sum to 1, sums to {s}"));
    }
    if values.iter().any(|v| !v.is_finite()) || values.windows(2).any(|w| w[0] >= w[1]) {
        return bad("values must be finite and strictly increasing".into());
    }
    Ok(())
}

/// [`cvar_left`] for data from outside: refuses invalid input with a clear error.
pub fn cvar_left_checked(pmf: &[f32], values: &[f32], alpha: f32) -> Result<f32> {
    check(pmf, values, alpha)?;
    Ok(cvar_left(pmf, values, alpha))
}

/// [`cvar_right`] for data from outside: refuses invalid input with a clear error.
pub fn cvar_right_checked(pmf: &[f32], values: &[f32], alpha: f32) -> Result<f32> {
    check(pmf, values, alpha)?;
    Ok(cvar_right(pmf, values, alpha))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::{RngExt, SeedableRng};

    fn centres(n: usize) -> Vec<f32> {
        (0..n).map(|b| (b as f32 + 0.5) / n as f32).collect()
    }

    #[test]
    fn one_hot_gives_its_value() {
        let v = centres(12);
        for b in 0..12 {
            let mut p = vec![0.0; 12];
            p[b] = 1.0;
            for alpha in [0.01, 0.3, 0.5, 1.0] {
                assert_eq!(cvar_left(&p, &v, alpha), v[b]);
                assert_eq!(cvar_right(&p, &v, alpha), v[b]);
            }
        }
    }

    #[test]
    fn hand_worked_fractional_bin() {
        // Values 1, 2, 3, 4 with masses 0.1, 0.2, 0.3, 0.4; alpha = 0.25.
        let (p, v) = ([0.1f32, 0.2, 0.3, 0.4], [1.0f32, 2.0, 3.0, 4.0]);
        // Left: all of bin 1 (0.1) and 0.15 of bin 2: (0.1 * 1 + 0.15 * 2) / 0.25 = 1.6.
        assert!((cvar_left(&p, &v, 0.25) - 1.6).abs() < 1e-6);
        // Right: 0.25 of bin 4 alone: 4.
        assert!((cvar_right(&p, &v, 0.25) - 4.0).abs() < 1e-6);
        // Right, alpha 0.5: 0.4 * 4 + 0.1 * 3 = 1.9, / 0.5 = 3.8.
        assert!((cvar_right(&p, &v, 0.5) - 3.8).abs() < 1e-6);
        assert!((cvar_left(&p, &v, 1.0) - 3.0).abs() < 1e-6);
    }

    #[test]
    fn agrees_with_sample_cvar() {
        // CVaR of 400k draws from the PMF (values are the bin centres): mean of the worst alpha.
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let v = centres(12);
        for _ in 0..5 {
            let mut p: Vec<f32> = (0..12)
                .map(|_| r.random_range(0.0f32..1.0).powi(3))
                .collect();
            let s: f32 = p.iter().sum();
            p.iter_mut().for_each(|x| *x /= s);
            let cdf: Vec<f64> = p
                .iter()
                .scan(0.0f64, |a, &x| {
                    *a += x as f64;
                    Some(*a)
                })
                .collect();
            let mut draws: Vec<f32> = (0..400_000)
                .map(|_| {
                    let u: f64 = r.random_range(0.0..1.0);
                    v[cdf.iter().position(|&c| u < c).unwrap_or(11)]
                })
                .collect();
            draws.sort_by(|a, b| a.total_cmp(b));
            for alpha in [0.1f32, 0.4, 0.8] {
                let k = (alpha as f64 * draws.len() as f64) as usize;
                let lo = draws[..k].iter().map(|&x| x as f64).sum::<f64>() / k as f64;
                let hi = draws[draws.len() - k..]
                    .iter()
                    .map(|&x| x as f64)
                    .sum::<f64>()
                    / k as f64;
                assert!(
                    (cvar_left(&p, &v, alpha) as f64 - lo).abs() < 5e-3,
                    "left {alpha}"
                );
                assert!(
                    (cvar_right(&p, &v, alpha) as f64 - hi).abs() < 5e-3,
                    "right {alpha}"
                );
            }
        }
    }

    #[test]
    fn checked_versions_refuse_bad_input() {
        let v = centres(3);
        assert!(cvar_left_checked(&[0.5, 0.5], &v, 0.5).is_err());
        assert!(cvar_left_checked(&[0.2, 0.3, 0.5], &v, 0.0).is_err());
        assert!(cvar_right_checked(&[0.2, 0.3, 0.5], &v, 1.5).is_err());
        assert!(cvar_right_checked(&[0.2, f32::NAN, 0.5], &v, 0.5).is_err());
        assert!(cvar_right_checked(&[-0.2, 0.7, 0.5], &v, 0.5).is_err());
        assert!(cvar_right_checked(&[0.2, 0.2, 0.2], &v, 0.5).is_err());
        assert!(cvar_left_checked(&[], &[], 0.5).is_err());
        assert!(cvar_left_checked(&[0.2, 0.3, 0.5], &v, 0.5).is_ok());
    }

    fn pmf_strategy() -> impl Strategy<Value = Vec<f32>> {
        proptest::collection::vec(0.0f32..1.0, 12).prop_filter_map("non-zero", |w| {
            let s: f32 = w.iter().sum();
            (s > 1e-3).then(|| w.iter().map(|x| x / s).collect())
        })
    }

    proptest! {
        #[test]
        fn cvar_invariants(p in pmf_strategy(), a in 0.01f32..1.0, b in 0.01f32..1.0) {
            let v = centres(12);
            let m = mean(&p, &v);
            let (lo, hi) = (a.min(b), a.max(b));
            let eps = 1e-5;
            prop_assert!(cvar_left(&p, &v, lo) <= m + eps);
            prop_assert!(cvar_right(&p, &v, lo) >= m - eps);
            // Monotone: a wider tail is less extreme.
            prop_assert!(cvar_left(&p, &v, lo) <= cvar_left(&p, &v, hi) + eps);
            prop_assert!(cvar_right(&p, &v, lo) >= cvar_right(&p, &v, hi) - eps);
            prop_assert!((cvar_left(&p, &v, 1.0) - m).abs() <= 1e-6);
            prop_assert!((cvar_right(&p, &v, 1.0) - m).abs() <= 1e-6);
        }
    }
}
