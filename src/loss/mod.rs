//! The losses of the paper as scalar reference functions (f32 in and out, f64 inside):
//! EMD2 (eq. emd2), its uncertainty-aware expectation UEMD2 under a Dirichlet (eq. uemd2_def,
//! closed form), the UPI loss (eq. upi), the PI baseline's loss, and the Dirichlet entropy
//! regulariser (NatPN) with its gradient. The tensor versions of the learning stage must match
//! these on random inputs.

pub mod tensor;

use crate::error::{Error, Result};

/// Squared Earth Mover's distance between PMFs (eq. emd2): `sum_k (P_k - Y_k)^2` with `P, Y`
/// the cumulative sums. Proven by `loss::tests::emd2_hand_example`.
pub fn emd2(p: &[f32], y: &[f32]) -> f32 {
    emd2_f64(p, y) as f32
}

/// [`emd2`] on any float slices, returning f64 (the reference for finite differences).
pub fn emd2_f64<T: Copy + Into<f64>>(p: &[T], y: &[T]) -> f64 {
    debug_assert_eq!(p.len(), y.len());
    let (mut cp, mut cy, mut s) = (0.0f64, 0.0f64, 0.0f64);
    for (&a, &b) in p.iter().zip(y) {
        cp += a.into();
        cy += b.into();
        s += (cp - cy) * (cp - cy);
    }
    s
}

/// `E_{p ~ Dir(beta)} EMD2(p, y)` in closed form (eq. uemd2_def; MATH.md): each cumulative sum
/// `F_k` is `Beta(C_k, beta_0 - C_k)`, so the expectation is the EMD2 of the mean plus the
/// Dirichlet's variance, `sum_k (m_k - Y_k)^2 + m_k (1 - m_k) / (beta_0 + 1)`, `m_k = C_k / beta_0`
/// (this form avoids the cancellation of the expanded one). Proven by
/// `loss::tests::uemd2_matches_monte_carlo` and the proptest `uemd2_bounds_emd2_of_mean`.
pub fn uemd2(beta: &[f32], y: &[f32]) -> f32 {
    debug_assert!(beta.iter().all(|b| *b > 0.0 && b.is_finite()));
    uemd2_f64(beta, y) as f32
}

/// [`uemd2`] on any float slices, returning f64 (the reference for finite differences).
pub fn uemd2_f64<T: Copy + Into<f64>>(beta: &[T], y: &[T]) -> f64 {
    debug_assert_eq!(beta.len(), y.len());
    let b0: f64 = beta.iter().map(|&b| b.into()).sum();
    let (mut c, mut cy, mut s) = (0.0f64, 0.0f64, 0.0f64);
    for (&b, &t) in beta.iter().zip(y) {
        c += b.into();
        cy += t.into();
        let m = c / b0;
        s += (m - cy) * (m - cy) + m * (1.0 - m) / (b0 + 1.0);
    }
    s
}

/// The UPI loss (eq. upi): `UEMD2(beta, y) + kappa * UEMD2(beta, p_phys)`. Proven by
/// `loss::tests::upi_is_the_weighted_sum`.
pub fn upi(beta: &[f32], y: &[f32], p_phys: &[f32], kappa: f32) -> f32 {
    (uemd2(beta, y) as f64 + kappa as f64 * uemd2(beta, p_phys) as f64) as f32
}

/// The PI baseline's loss: `EMD2(p, y) + kappa * EMD2(p, p_phys)` on the softmax output.
/// Proven by `loss::tests::upi_is_the_weighted_sum`.
pub fn pi_loss(p: &[f32], y: &[f32], p_phys: &[f32], kappa: f32) -> f32 {
    (emd2(p, y) as f64 + kappa as f64 * emd2(p, p_phys) as f64) as f32
}

/// `ln Gamma(x)` for `x > 0`: the recurrence shifts the argument to at least 6, then the
/// Stirling series (error below 1e-12 there). Proven by
/// `loss::tests::special_functions_match_the_reference_crate`.
pub fn ln_gamma(mut x: f64) -> f64 {
    debug_assert!(x > 0.0);
    let mut acc = 0.0;
    while x < 6.0 {
        acc -= x.ln();
        x += 1.0;
    }
    let z = 1.0 / (x * x);
    let series =
        (1.0 / 12.0 - z * (1.0 / 360.0 - z * (1.0 / 1260.0 - z * (1.0 / 1680.0 - z / 1188.0)))) / x;
    acc + (x - 0.5) * x.ln() - x + 0.5 * (2.0 * std::f64::consts::PI).ln() + series
}

/// The digamma function `psi(x)` for `x > 0` (recurrence, then the asymptotic series).
/// Proven by `loss::tests::special_functions_match_the_reference_crate`.
pub fn digamma(mut x: f64) -> f64 {
    debug_assert!(x > 0.0);
    let mut acc = 0.0;
    while x < 6.0 {
        acc -= 1.0 / x;
        x += 1.0;
    }
    let z = 1.0 / (x * x);
    acc + x.ln()
        - 0.5 / x
        - z * (1.0 / 12.0 - z * (1.0 / 120.0 - z * (1.0 / 252.0 - z * (1.0 / 240.0 - z / 132.0))))
}

/// The trigamma function `psi'(x)` for `x > 0`. Proven against finite differences of
/// [`digamma`] by `loss::tests::special_functions_match_the_reference_crate`.
pub fn trigamma(mut x: f64) -> f64 {
    debug_assert!(x > 0.0);
    let mut acc = 0.0;
    while x < 6.0 {
        acc += 1.0 / (x * x);
        x += 1.0;
    }
    let z = 1.0 / (x * x);
    acc + 1.0 / x + z / 2.0 + z / x * (1.0 / 6.0 - z * (1.0 / 30.0 - z * (1.0 / 42.0 - z / 30.0)))
}

/// Entropy of `Dir(beta)` (NatPN's regulariser):
/// `sum lnGamma(beta_i) - lnGamma(beta_0) + (beta_0 - B) psi(beta_0) - sum (beta_i - 1) psi(beta_i)`,
/// evaluated as `sum_i f(beta_i) + g(beta_0)` ([`entropy_bin_part`], [`entropy_total_part`]):
/// the O(beta ln beta) pieces of the textbook form cancel analytically there instead of in
/// floating point. Proven by `loss::tests::entropy_of_flat_dirichlet`,
/// `entropy_matches_monte_carlo`, `entropy_gradient_matches_finite_differences` and
/// `entropy_parts_equal_the_textbook_form`.
pub fn dirichlet_entropy(beta: &[f32]) -> f32 {
    debug_assert!(!beta.is_empty() && beta.iter().all(|b| *b > 0.0 && b.is_finite()));
    dirichlet_entropy_f64(beta) as f32
}

/// [`dirichlet_entropy`] on any float slice, returning f64.
pub fn dirichlet_entropy_f64<T: Copy + Into<f64>>(beta: &[T]) -> f64 {
    let b0: f64 = beta.iter().map(|&b| b.into()).sum();
    let mut h = entropy_total_part(b0, beta.len() as f64);
    for &b in beta {
        h += entropy_bin_part(b.into());
    }
    h
}

/// The textbook form of [`dirichlet_entropy_f64`], for comparison (its terms grow as
/// `beta ln beta` and cancel, so it loses digits at large concentrations).
pub fn dirichlet_entropy_textbook(beta: &[f64]) -> f64 {
    let b0: f64 = beta.iter().sum();
    let n = beta.len() as f64;
    let mut h = -ln_gamma(b0) + (b0 - n) * digamma(b0);
    for &b in beta {
        h += ln_gamma(b) - (b - 1.0) * digamma(b);
    }
    h
}

/// The Stirling remainders of [`ln_gamma`] and [`digamma`] at `x >= 6`: `lnGamma(x) = (x -
/// 1/2) ln x - x + ln(2 pi) / 2 + s1(x)` and `psi(x) = ln x - 1 / (2x) - s2(x)`.
fn stirling_remainders(x: f64) -> (f64, f64) {
    let z = 1.0 / (x * x);
    let s1 =
        (1.0 / 12.0 - z * (1.0 / 360.0 - z * (1.0 / 1260.0 - z * (1.0 / 1680.0 - z / 1188.0)))) / x;
    let s2 =
        z * (1.0 / 12.0 - z * (1.0 / 120.0 - z * (1.0 / 252.0 - z * (1.0 / 240.0 - z / 132.0))));
    (s1, s2)
}

/// `f(x) = lnGamma(x) - (x - 1) psi(x) + x`, the entropy's term of one bin plus `x` (which
/// the total part takes back): about `ln(x) / 2 + (1 + ln 2 pi) / 2` for large x, computed from
/// the asymptotic series there.
pub fn entropy_bin_part(x: f64) -> f64 {
    if x < 6.0 {
        return ln_gamma(x) - (x - 1.0) * digamma(x) + x;
    }
    let (s1, s2) = stirling_remainders(x);
    0.5 * x.ln() + 0.5 * (2.0 * std::f64::consts::PI).ln() + 0.5 - 0.5 / x + s1 + (x - 1.0) * s2
}

/// `g(x) = -lnGamma(x) + (x - B) psi(x) - x` for `B` bins, the entropy's term of the total
/// concentration minus `x`: about `-(B - 1/2) ln x` for large x.
pub fn entropy_total_part(x: f64, n_bins: f64) -> f64 {
    if x < 6.0 {
        return -ln_gamma(x) + (x - n_bins) * digamma(x) - x;
    }
    let (s1, s2) = stirling_remainders(x);
    -(n_bins - 0.5) * x.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln() - 0.5 + 0.5 * n_bins / x
        - s1
        - (x - n_bins) * s2
}

/// Gradient of [`dirichlet_entropy`]:
/// `dH / d beta_j = (beta_0 - B) psi'(beta_0) - (beta_j - 1) psi'(beta_j)`. Proven by
/// `loss::tests::entropy_gradient_matches_finite_differences`.
pub fn dirichlet_entropy_grad(beta: &[f32], out: &mut [f32]) {
    debug_assert_eq!(beta.len(), out.len());
    let b0: f64 = beta.iter().map(|&b| b as f64).sum();
    let common = (b0 - beta.len() as f64) * trigamma(b0);
    for (o, &b) in out.iter_mut().zip(beta) {
        *o = (common - (b as f64 - 1.0) * trigamma(b as f64)) as f32;
    }
}

fn check_pmf(what: &str, p: &[f32]) -> Result<()> {
    if p.iter().any(|x| !x.is_finite() || *x < 0.0) {
        return Err(Error::InvalidInput {
            what: what.into(),
            reason: "entries must be finite and >= 0".into(),
        });
    }
    let s: f64 = p.iter().map(|&x| x as f64).sum();
    if (s - 1.0).abs() > 1e-3 {
        return Err(Error::InvalidInput {
            what: what.into(),
            reason: format!("must sum to 1, sums to {s}"),
        });
    }
    Ok(())
}

fn check_beta(beta: &[f32]) -> Result<()> {
    if beta.is_empty() || beta.iter().any(|b| !b.is_finite() || *b <= 0.0) {
        return Err(Error::InvalidInput {
            what: "Dirichlet concentration".into(),
            reason: "must be non-empty, finite and > 0".into(),
        });
    }
    Ok(())
}

fn check_len(a: &[f32], b: &[f32]) -> Result<()> {
    if a.len() != b.len() || a.is_empty() {
        return Err(Error::InvalidInput {
            what: "loss input".into(),
            reason: format!(
                "lengths {} and {} must be equal and non-zero",
                a.len(),
                b.len()
            ),
        });
    }
    Ok(())
}

/// [`emd2`] for data from outside.
pub fn emd2_checked(p: &[f32], y: &[f32]) -> Result<f32> {
    check_len(p, y)?;
    check_pmf("prediction", p)?;
    check_pmf("target", y)?;
    Ok(emd2(p, y))
}

/// [`uemd2`] for data from outside.
pub fn uemd2_checked(beta: &[f32], y: &[f32]) -> Result<f32> {
    check_len(beta, y)?;
    check_beta(beta)?;
    check_pmf("target", y)?;
    Ok(uemd2(beta, y))
}

/// [`upi`] for data from outside (`kappa` finite and >= 0).
pub fn upi_checked(beta: &[f32], y: &[f32], p_phys: &[f32], kappa: f32) -> Result<f32> {
    check_len(beta, y)?;
    check_len(beta, p_phys)?;
    check_beta(beta)?;
    check_pmf("target", y)?;
    check_pmf("physics prior", p_phys)?;
    check_kappa(kappa)?;
    Ok(upi(beta, y, p_phys, kappa))
}

/// [`pi_loss`] for data from outside (`kappa` finite and >= 0).
pub fn pi_loss_checked(p: &[f32], y: &[f32], p_phys: &[f32], kappa: f32) -> Result<f32> {
    check_len(p, y)?;
    check_len(p, p_phys)?;
    check_pmf("prediction", p)?;
    check_pmf("target", y)?;
    check_pmf("physics prior", p_phys)?;
    check_kappa(kappa)?;
    Ok(pi_loss(p, y, p_phys, kappa))
}

fn check_kappa(kappa: f32) -> Result<()> {
    if !(kappa.is_finite() && kappa >= 0.0) {
        return Err(Error::InvalidInput {
            what: "kappa".into(),
            reason: format!("must be finite and >= 0, is {kappa}"),
        });
    }
    Ok(())
}

/// [`dirichlet_entropy`] for data from outside.
pub fn dirichlet_entropy_checked(beta: &[f32]) -> Result<f32> {
    check_beta(beta)?;
    Ok(dirichlet_entropy(beta))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Gamma};

    fn dirichlet_draws(beta: &[f32], n: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let gs: Vec<Gamma<f64>> = beta
            .iter()
            .map(|&b| Gamma::new(b as f64, 1.0).unwrap())
            .collect();
        (0..n)
            .map(|_| {
                let g: Vec<f64> = gs.iter().map(|d| d.sample(&mut r).max(1e-300)).collect();
                let s: f64 = g.iter().sum();
                g.into_iter().map(|x| x / s).collect()
            })
            .collect()
    }

    fn emd2_f64(p: &[f64], y: &[f32]) -> f64 {
        let (mut a, mut b, mut s) = (0.0, 0.0, 0.0);
        for (x, t) in p.iter().zip(y) {
            a += x;
            b += *t as f64;
            s += (a - b) * (a - b);
        }
        s
    }

    #[test]
    fn emd2_hand_example() {
        // Cumsums (0.5, 1, 1) and (0, 0, 1): (0.5)^2 + 1^2 + 0 = 1.25.
        assert!((emd2(&[0.5, 0.5, 0.0], &[0.0, 0.0, 1.0]) - 1.25).abs() < 1e-7);
        assert_eq!(emd2(&[0.2, 0.3, 0.5], &[0.2, 0.3, 0.5]), 0.0);
    }

    #[test]
    fn uemd2_matches_monte_carlo() {
        let one_hot = {
            let mut y = vec![0.0f32; 12];
            y[3] = 1.0;
            y
        };
        let soft: Vec<f32> = (0..12)
            .map(|k| if (4..8).contains(&k) { 0.25 } else { 0.0 })
            .collect();
        let small = vec![0.3f32; 12];
        let large: Vec<f32> = (0..12).map(|k| 40.0 + 5.0 * k as f32).collect();
        let skewed: Vec<f32> = (0..12).map(|k| if k == 9 { 30.0 } else { 0.5 }).collect();
        for (i, beta) in [small, large, skewed].iter().enumerate() {
            let draws = dirichlet_draws(beta, 200_000, 10 + i as u64);
            for y in [&one_hot, &soft] {
                let mc = draws.iter().map(|p| emd2_f64(p, y)).sum::<f64>() / draws.len() as f64;
                let cf = uemd2(beta, y) as f64;
                assert!(
                    (cf / mc - 1.0).abs() < 0.01,
                    "beta {i}: closed form {cf} vs Monte Carlo {mc}"
                );
            }
        }
    }

    #[test]
    fn uemd2_tends_to_emd2_of_the_mean_for_huge_concentration() {
        let p = [0.1f32, 0.2, 0.3, 0.4];
        let y = [0.0f32, 1.0, 0.0, 0.0];
        let big: Vec<f32> = p.iter().map(|x| x * 1e7).collect();
        assert!((uemd2(&big, &y) - emd2(&p, &y)).abs() < 1e-5);
    }

    #[test]
    fn upi_is_the_weighted_sum() {
        let beta = [2.0f32, 1.0, 4.0];
        let (y, ph) = ([1.0f32, 0.0, 0.0], [0.0f32, 0.5, 0.5]);
        let u = upi(&beta, &y, &ph, 0.5);
        assert!((u - (uemd2(&beta, &y) + 0.5 * uemd2(&beta, &ph))).abs() < 1e-6);
        assert!(
            (pi_loss(&[0.2, 0.3, 0.5], &y, &ph, 1.0)
                - (emd2(&[0.2, 0.3, 0.5], &y) + emd2(&[0.2, 0.3, 0.5], &ph)))
            .abs()
                < 1e-6
        );
    }

    #[test]
    fn special_functions_match_the_reference_crate() {
        for &x in &[0.05f64, 0.3, 1.0, 2.5, 7.0, 33.3, 1e3, 1e6] {
            let (lg, _) = special::Gamma::ln_gamma(x);
            assert!(
                (ln_gamma(x) - lg).abs() <= 1e-9 * lg.abs().max(1.0),
                "ln_gamma({x})"
            );
            assert!(
                (digamma(x) - special::Gamma::digamma(x)).abs()
                    <= 1e-9 * special::Gamma::digamma(x).abs().max(1.0),
                "digamma({x})"
            );
            let h = 1e-5 * x;
            let fd = (digamma(x + h) - digamma(x - h)) / (2.0 * h);
            assert!((trigamma(x) / fd - 1.0).abs() < 1e-5, "trigamma({x})");
        }
    }

    #[test]
    fn entropy_of_flat_dirichlet() {
        for n in [2usize, 5, 12] {
            let h = dirichlet_entropy(&vec![1.0; n]) as f64;
            let expect = -(1..n).map(|k| (k as f64).ln()).sum::<f64>();
            assert!((h - expect).abs() < 1e-5, "B = {n}: {h} vs {expect}");
        }
    }

    #[test]
    fn entropy_matches_monte_carlo() {
        // H = -E[ln pdf(p)] with ln pdf = lnG(b0) - sum lnG(b_i) + sum (b_i - 1) ln p_i.
        for (i, beta) in [
            vec![2.0f32, 3.0, 0.7, 5.0],
            vec![1.5f32; 12],
            (1..=12).map(|k| k as f32).collect(),
        ]
        .iter()
        .enumerate()
        {
            let b0: f64 = beta.iter().map(|&b| b as f64).sum();
            let norm = ln_gamma(b0) - beta.iter().map(|&b| ln_gamma(b as f64)).sum::<f64>();
            let draws = dirichlet_draws(beta, 100_000, 40 + i as u64);
            let mc = -draws
                .iter()
                .map(|p| {
                    norm + p
                        .iter()
                        .zip(beta)
                        .map(|(x, &b)| (b as f64 - 1.0) * x.ln())
                        .sum::<f64>()
                })
                .sum::<f64>()
                / draws.len() as f64;
            let h = dirichlet_entropy(beta) as f64;
            assert!(
                (h - mc).abs() < 0.02 * h.abs().max(1.0),
                "beta {i}: {h} vs {mc}"
            );
        }
    }

    #[test]
    fn entropy_gradient_matches_finite_differences() {
        let beta = [0.4f32, 1.0, 2.5, 7.0, 30.0];
        let mut g = [0.0f32; 5];
        dirichlet_entropy_grad(&beta, &mut g);
        for j in 0..5 {
            let h = 1e-4 * beta[j] as f64;
            let f = |d: f64| {
                let b: Vec<f64> = beta
                    .iter()
                    .enumerate()
                    .map(|(k, &x)| x as f64 + if k == j { d } else { 0.0 })
                    .collect();
                let b0: f64 = b.iter().sum();
                -ln_gamma(b0)
                    + (b0 - 5.0) * digamma(b0)
                    + b.iter()
                        .map(|&x| ln_gamma(x) - (x - 1.0) * digamma(x))
                        .sum::<f64>()
            };
            let fd = (f(h) - f(-h)) / (2.0 * h);
            assert!(
                (g[j] as f64 - fd).abs() < 1e-4 * fd.abs().max(1.0),
                "d/dbeta_{j}: {} vs {fd}",
                g[j]
            );
        }
    }

    #[test]
    fn entropy_parts_equal_the_textbook_form() {
        // Where the textbook form still has its digits (moderate concentrations), the two agree.
        for &x in &[0.05, 0.3, 1.0, 2.5, 5.9, 6.0, 6.1, 17.0, 250.0, 4000.0] {
            for bins in [2.0, 12.0] {
                let a = entropy_bin_part(x) + entropy_total_part(x * bins, bins);
                let b = ln_gamma(x) - (x - 1.0) * digamma(x) + x - ln_gamma(x * bins)
                    + (x * bins - bins) * digamma(x * bins)
                    - x * bins;
                assert!((a - b).abs() < 1e-9 * b.abs().max(1.0), "x {x}: {a} vs {b}");
            }
        }
        for beta in [vec![0.4, 1.0, 2.5, 7.0, 30.0], vec![120.0, 3.0, 0.2, 55.0]] {
            let (a, b) = (
                dirichlet_entropy_f64(&beta),
                dirichlet_entropy_textbook(&beta),
            );
            assert!((a - b).abs() < 1e-10 * b.abs().max(1.0), "{a} vs {b}");
        }
        // At large concentrations the entropy scales as -(B - 1)/2 ln(c) when beta is scaled by
        // c; the stable form shows it to many digits, the textbook one loses them.
        let p = [0.1, 0.2, 0.3, 0.4];
        let h = |c: f64| dirichlet_entropy_f64(&p.map(|v| v * c));
        let slope = (h(1e13) - h(1e12)) / 10f64.ln();
        assert!((slope + 1.5).abs() < 1e-9, "slope {slope}");
    }

    #[test]
    fn checked_versions_refuse_bad_input() {
        assert!(emd2_checked(&[0.5, 0.5], &[1.0]).is_err());
        assert!(emd2_checked(&[0.5, 0.6], &[1.0, 0.0]).is_err());
        assert!(uemd2_checked(&[1.0, 0.0], &[1.0, 0.0]).is_err());
        assert!(uemd2_checked(&[1.0, f32::INFINITY], &[1.0, 0.0]).is_err());
        assert!(dirichlet_entropy_checked(&[]).is_err());
        assert!(dirichlet_entropy_checked(&[-1.0, 2.0]).is_err());
        assert!(uemd2_checked(&[1.0, 2.0], &[1.0, 0.0]).is_ok());
    }

    proptest! {
        #[test]
        fn uemd2_bounds_emd2_of_mean(beta in proptest::collection::vec(0.01f32..50.0, 12), k in 0usize..12) {
            let b0: f32 = beta.iter().sum();
            let mean: Vec<f32> = beta.iter().map(|b| b / b0).collect();
            let mut y = vec![0.0f32; 12];
            y[k] = 1.0;
            prop_assert!(uemd2(&beta, &y) >= emd2(&mean, &y) - 1e-6);
            prop_assert!(emd2(&mean, &y) >= 0.0);
        }
    }
}
