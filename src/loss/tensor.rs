//! The same losses on batches of burn tensors, differentiable (the learning stage trains with
//! them). Shapes: PMFs and concentrations `[n, B]`, results `[n]`. `tests/tensor_losses.rs` checks
//! them against the scalar references of `loss` and their gradients against finite differences.

use burn::tensor::Tensor;

/// Batched [`super::emd2`].
pub fn emd2(p: Tensor<2>, y: Tensor<2>) -> Tensor<1> {
    (p.cumsum(1) - y.cumsum(1))
        .square()
        .sum_dim(1)
        .squeeze_dim(1)
}

/// Batched [`super::uemd2`] (closed form: squared bias plus Dirichlet variance).
pub fn uemd2(beta: Tensor<2>, y: Tensor<2>) -> Tensor<1> {
    let b0 = beta.clone().sum_dim(1);
    let m = beta.cumsum(1) / b0.clone();
    let var = m.clone() * (m.clone().neg().add_scalar(1.0)) / b0.add_scalar(1.0);
    ((m - y.cumsum(1)).square() + var).sum_dim(1).squeeze_dim(1)
}

/// `ln Gamma(x)` element-wise for `x > 0` from differentiable primitives: the recurrence
/// shifts the argument by 6, then the Stirling series (DEPS.md: burn has no lgamma).
pub fn ln_gamma<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let mut shift = x.clone().log();
    for k in 1..6 {
        shift = shift + x.clone().add_scalar(k as f64).log();
    }
    let z = x.add_scalar(6.0);
    let zi = z.clone().recip();
    let zi2 = zi.clone().square();
    let series =
        zi.clone() * (zi2.clone() * (zi2.clone() * (1.0 / 1260.0) - 1.0 / 360.0) + 1.0 / 12.0);
    (z.clone().sub_scalar(0.5)) * z.clone().log() - z
        + 0.5 * (2.0 * std::f64::consts::PI).ln()
        + series
        - shift
}

/// The digamma function element-wise for `x > 0` (recurrence by 6, asymptotic series); its
/// autodiff derivative is the trigamma function.
pub fn digamma<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let mut shift = x.clone().recip();
    for k in 1..6 {
        shift = shift + x.clone().add_scalar(k as f64).recip();
    }
    let z = x.add_scalar(6.0);
    let zi2 = z.clone().recip().square();
    let series =
        zi2.clone() * (zi2.clone() * (zi2.clone() * (1.0 / 252.0) - 1.0 / 120.0) + 1.0 / 12.0);
    z.clone().log() - z.recip() * 0.5 - series - shift
}

/// `sum_k ln(1 + (6 - k) / (x + k))` and `sum_k (c + k) / (x + k)` over k = 0..5: the
/// pieces that the recurrence `lnGamma(x) = lnGamma(x + 6) - sum_k ln(x + k)` (and its
/// digamma twin) leaves once the large logarithms have cancelled analytically.
fn shift_sums<const D: usize>(x: &Tensor<D>, c: f64) -> (Tensor<D>, Tensor<D>) {
    let mut logs = x.clone().recip().mul_scalar(6.0).log1p();
    let mut ratios = x.clone().recip().mul_scalar(c);
    for k in 1..6 {
        let xk = x.clone().add_scalar(k as f64);
        logs = logs + xk.clone().recip().mul_scalar((6 - k) as f64).log1p();
        ratios = ratios + xk.recip().mul_scalar(c + k as f64);
    }
    (logs, ratios)
}

/// The Stirling remainders at `z = x + 6`, with the series [`ln_gamma`] and [`digamma`]
/// use: `(s1(z), s2(z))`.
fn remainders<const D: usize>(z: &Tensor<D>) -> (Tensor<D>, Tensor<D>) {
    let zi = z.clone().recip();
    let zi2 = zi.clone().square();
    let s1 = zi * (zi2.clone() * (zi2.clone() * (1.0 / 1260.0) - 1.0 / 360.0) + 1.0 / 12.0);
    let s2 = zi2.clone() * (zi2.clone() * (zi2.clone() * (1.0 / 252.0) - 1.0 / 120.0) + 1.0 / 12.0);
    (s1, s2)
}

/// [`super::entropy_bin_part`] element-wise: with `z = x + 6`, `f(x) = ln(z) / 2 +
/// sum_k ln(1 + (6 - k) / (x + k)) + (1 + ln 2 pi) / 2 + s1(z) - 7 / (2z) + (x - 1) s2(z) -
/// sum_k (k + 1) / (x + k)`, the shifted Stirling forms of lnGamma and psi with their
/// `x ln z` and `x` terms cancelled by hand (no term grows faster than ln x).
pub fn entropy_bin_part<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let z = x.clone().add_scalar(6.0);
    let (logs, ratios) = shift_sums(&x, 1.0);
    let (s1, s2) = remainders(&z);
    z.clone().log() * 0.5 + logs + s1 - z.recip() * 3.5 + x.sub_scalar(1.0) * s2 - ratios
        + 0.5 * (2.0 * std::f64::consts::PI).ln()
        + 0.5
}

/// [`super::entropy_total_part`] element-wise: `g(x) = -(B - 1/2) ln(z) - sum_k ln(1 + (6 -
/// k) / (x + k)) - (1 + ln 2 pi) / 2 - s1(z) + (6 + B) / (2z) - (x - B) s2(z) + sum_k (B +
/// k) / (x + k)`, `z = x + 6`.
pub fn entropy_total_part<const D: usize>(x: Tensor<D>, n_bins: f64) -> Tensor<D> {
    let z = x.clone().add_scalar(6.0);
    let (logs, ratios) = shift_sums(&x, n_bins);
    let (s1, s2) = remainders(&z);
    z.clone().log() * (0.5 - n_bins) - logs - s1 + z.recip() * (0.5 * (6.0 + n_bins))
        - x.sub_scalar(n_bins) * s2
        + ratios
        - 0.5 * (2.0 * std::f64::consts::PI).ln()
        - 0.5
}

/// Batched [`super::dirichlet_entropy`]: `sum_i f(beta_i) + g(beta_0)`. The textbook form's
/// terms grow as `beta ln beta` and cancel to O(ln beta); in f32 that left the entropy's
/// gradient with respect to the evidence as rounding noise of order `n * 1e-7` once
/// `n = beta_0` passes about e^15 (`tests/learning.rs`,
/// `the_entropy_gradient_is_exact_at_high_evidence`).
pub fn dirichlet_entropy(beta: Tensor<2>) -> Tensor<1> {
    let n_bins = beta.dims()[1] as f64;
    let b0 = beta.clone().sum_dim(1).squeeze_dim::<1>(1);
    entropy_bin_part(beta).sum_dim(1).squeeze_dim(1) + entropy_total_part(b0, n_bins)
}
