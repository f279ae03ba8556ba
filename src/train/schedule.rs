//! The heads-first schedule (`[learning] schedule = "heads_first"`): before NatPN's phases,
//! the encoder and the heads train alone on the method's loss without the posterior, then the
//! latent is standardised (or whitened) with the training latents' statistics, folded exactly
//! into the layers beside it, so that NatPN's flow starts on a latent of mean 0 and unit
//! spread. Posterior Network (Charpentier et al., 2020) trains its encoder and classifier
//! before its flows and batch-normalises the latent in front of them; this is that order,
//! with the normalisation folded into the weights instead of a module of its own.

use burn::optim::GradientsParams;
use rand::seq::SliceRandom;

use super::{Method, Prepared, TrainConfig, flat, head_errors, mean_error};
use crate::loss::tensor as lt;
use crate::model::{self, EvidentialNet, NetConfig};
use crate::rng::Rng;

/// How the latent is normalised after the heads' phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LatentNorm {
    /// Per dimension: `(z - mean) / sd`.
    Standardise,
    /// With the full covariance: `(z - mean) C^(-1/2)` (the symmetric inverse square root).
    Whiten,
}

/// The affine map `z' = (z - shift) A` that normalises the latent, with `A`'s inverse
/// (row-major `[D, D]` each).
#[derive(Debug, Clone, PartialEq)]
pub struct LatentAffine {
    /// The training latents' mean.
    pub shift: Vec<f64>,
    /// `A`.
    pub a: Vec<f64>,
    /// `A^-1`.
    pub a_inv: Vec<f64>,
}

/// The smallest spread (standard deviation, or square root of a covariance eigenvalue)
/// scaled to 1: a latent direction that does not vary at all (below this) is left as it is
/// instead of being blown up to unit spread.
pub const MIN_SPREAD: f64 = 1e-6;

/// The normalising map of the latents `z` (`[n * d]` row-major), from their mean and
/// covariance in f64 (population statistics, summed in sample order).
pub fn latent_affine(z: &[f32], d: usize, norm: LatentNorm) -> LatentAffine {
    let n = (z.len() / d.max(1)).max(1) as f64;
    let mut shift = vec![0.0f64; d];
    for row in z.chunks(d) {
        for (m, &v) in shift.iter_mut().zip(row) {
            *m += v as f64;
        }
    }
    shift.iter_mut().for_each(|m| *m /= n);
    let mut cov = vec![0.0f64; d * d];
    for row in z.chunks(d) {
        for i in 0..d {
            let di = row[i] as f64 - shift[i];
            for j in 0..d {
                cov[i * d + j] += di * (row[j] as f64 - shift[j]);
            }
        }
    }
    cov.iter_mut().for_each(|c| *c /= n);
    let (a, a_inv) = match norm {
        LatentNorm::Standardise => {
            let mut a = vec![0.0; d * d];
            let mut a_inv = vec![0.0; d * d];
            for i in 0..d {
                let sd = cov[i * d + i].sqrt();
                let sd = if sd > MIN_SPREAD { sd } else { 1.0 };
                a[i * d + i] = 1.0 / sd;
                a_inv[i * d + i] = sd;
            }
            (a, a_inv)
        }
        LatentNorm::Whiten => inverse_square_root(&cov, d),
    };
    LatentAffine { shift, a, a_inv }
}

/// `C^(-1/2)` and `C^(1/2)` of a symmetric positive semi-definite `C` (row-major `[d, d]`) from
/// its eigendecomposition, eigenvalues below [`MIN_SPREAD`]^2 taken as 1.
fn inverse_square_root(cov: &[f64], d: usize) -> (Vec<f64>, Vec<f64>) {
    let c = nalgebra::DMatrix::from_row_slice(d, d, cov);
    let eig = nalgebra::SymmetricEigen::new(c);
    let spread = |l: f64| {
        let s = l.max(0.0).sqrt();
        if s > MIN_SPREAD { s } else { 1.0 }
    };
    let v = &eig.eigenvectors;
    let build = |f: &dyn Fn(f64) -> f64| {
        let diag = nalgebra::DMatrix::from_diagonal(&eig.eigenvalues.map(|l| f(spread(l))));
        let m = v * diag * v.transpose();
        (0..d * d).map(|k| m[(k / d, k % d)]).collect::<Vec<f64>>()
    };
    (build(&|s| 1.0 / s), build(&|s| s))
}

/// What the heads' phase returns.
pub struct Heads {
    /// The weights of the epoch of best heads' validation EMD2 (or the start).
    pub net: EvidentialNet,
    /// That validation EMD2.
    pub best_val: f64,
    /// Epochs run.
    pub epochs: usize,
}

/// The loss of the heads alone on a batch: EMD2 to the targets, plus kappa times EMD2 to the
/// physics prior for the methods with a physics term (PI's loss, eq. pi_loss), as a masked mean.
pub(super) fn heads_objective(
    physics: bool,
    kappa: f64,
    probs: burn::tensor::Tensor<3>,
    (targets, prior, mask): (
        &burn::tensor::Tensor<3>,
        &burn::tensor::Tensor<3>,
        &burn::tensor::Tensor<2>,
    ),
) -> burn::tensor::Tensor<1> {
    let [n, k, _] = probs.dims();
    let p = flat(probs);
    let mut per = lt::emd2(p.clone(), flat(targets.clone()));
    if physics {
        per = per + lt::emd2(p, flat(prior.clone())) * kappa;
    }
    let m = mask.clone().reshape([n * k]);
    (per * m.clone()).sum() / m.sum().clamp_min(1.0)
}

/// The heads' phase: the encoder and the four heads train on `heads_objective` with a fresh
/// Adam at the method's learning rate, at most `max_epochs`, stopping after `patience` epochs
/// without a better validation EMD2 of the heads; the best epoch is kept. The flow and the
/// evidence scaler are not used, so they keep their initial weights. `on_epoch` sees each
/// epoch's network.
pub fn heads(
    method: Method,
    cfg: &TrainConfig,
    net_cfg: &NetConfig,
    mut net: EvidentialNet,
    data: &Prepared,
    rng: &mut Rng,
    mut on_epoch: impl FnMut(usize, &EvidentialNet),
) -> Heads {
    let device = model::device(true);
    let mut optim = super::adam().init();
    let watch =
        |net: &EvidentialNet| mean_error(&head_errors(method, net, net_cfg, data, &data.val));
    let mut best = (watch(&net), net.clone(), 0usize);
    let mut order = data.train.clone();
    let mut epochs = 0;
    for epoch in 1..=cfg.max_epochs {
        // A stop request ends the training early; the learning stage discards it.
        if crate::interrupt::requested() {
            break;
        }
        order.shuffle(rng);
        for chunk in order.chunks(cfg.batch_size) {
            let batch = data.gather(chunk, &device);
            let probs = net.forward(batch.x.clone(), false, false).probs;
            let l = heads_objective(
                method.physics_loss(),
                cfg.kappa,
                probs,
                (&batch.y, &batch.prior, &batch.mask),
            );
            let grads = GradientsParams::from_grads(l.backward(), &net);
            net = optim.step(cfg.lr, net, grads);
        }
        epochs = epoch;
        on_epoch(epoch, &net);
        let v = watch(&net);
        if v < best.0 {
            best = (v, net.clone(), epoch);
        } else if epoch - best.2 >= cfg.patience {
            break;
        }
    }
    Heads {
        net: best.1,
        best_val: best.0,
        epochs,
    }
}

/// The network after the heads' phase with its latent normalised on the training samples:
/// [`latent_affine`] of their latents, folded by [`EvidentialNet::with_latent_affine`].
pub fn normalise_latent(
    net: EvidentialNet,
    net_cfg: &NetConfig,
    data: &Prepared,
    norm: LatentNorm,
) -> EvidentialNet {
    let z = super::phases::latents(&net, data, &data.train);
    let m = latent_affine(&z, net_cfg.latent_dim, norm);
    net.with_latent_affine(&m.shift, &m.a, &m.a_inv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::values;
    use rand::{RngExt, SeedableRng};

    /// A small network and 400 random samples whose latents have a mean far from 0, unequal
    /// spreads and correlated dimensions (a deliberately skewed affine map on the encoder's
    /// output), every sample a training sample.
    fn skewed() -> (EvidentialNet, NetConfig, Prepared) {
        let (n, f, d, b) = (400, 7, 4, 5);
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let net_cfg = NetConfig {
            n_features: f,
            encoder_hidden: vec![16],
            latent_dim: d,
            decoder_hidden: 8,
            n_bins: b,
            flow_layers: 2,
            scaler_hidden: 6,
            log_budget_offset: 0.0,
        };
        let mut data = Prepared::unlabelled(
            (0..n * f).map(|_| r.random_range(-2.0f32..2.0)).collect(),
            f,
            vec![1.0 / b as f32; n * 4 * b],
            b,
            (vec![0.0; f], vec![1.0; f]),
        );
        data.train = (0..n).collect();
        let net = EvidentialNet::new(
            &net_cfg,
            &mut crate::rng::stream(5, crate::rng::Stage::Train, 0),
            &model::device(false),
        );
        let shift: Vec<f64> = (0..d).map(|i| -3.0 + i as f64).collect();
        let a: Vec<f64> = (0..d * d)
            .map(|k| {
                if k % (d + 1) == 0 {
                    4.0 + k as f64
                } else {
                    r.random_range(-2.0..2.0)
                }
            })
            .collect();
        // The heads are not compared here, so A's inverse does not matter: identity.
        let eye: Vec<f64> = (0..d * d).map(|k| f64::from(k % (d + 1) == 0)).collect();
        (net.with_latent_affine(&shift, &a, &eye), net_cfg, data)
    }

    /// The heads' PMFs `[n, 4, B]`, the log evidence scales `[n, 4]` and the latents `[n, D]`.
    fn outputs(net: &EvidentialNet, data: &Prepared) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let device = model::device(false);
        let batch = data.gather(&data.train, &device);
        let out = net.forward(batch.x.clone(), true, true);
        let scales = values(out.log_scale.expect("scales asked for"));
        (values(out.probs), scales, values(net.latent(batch.x)))
    }

    fn largest_difference(a: &[f32], b: &[f32]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs() as f64)
            .fold(0.0, f64::max)
    }

    /// The mean and the covariance of the rows of `z` (`[n, d]`), in f64.
    fn moments(z: &[f32], d: usize) -> (Vec<f64>, Vec<f64>) {
        let m = latent_affine(z, d, LatentNorm::Standardise).shift;
        let n = (z.len() / d) as f64;
        let mut c = vec![0.0; d * d];
        for row in z.chunks(d) {
            for i in 0..d {
                for j in 0..d {
                    c[i * d + j] += (row[i] as f64 - m[i]) * (row[j] as f64 - m[j]) / n;
                }
            }
        }
        (m, c)
    }

    #[test]
    fn normalising_the_latent_keeps_every_head_and_centres_the_latents() {
        let (net, net_cfg, data) = skewed();
        let d = net_cfg.latent_dim;
        let (probs, scales, z) = outputs(&net, &data);
        let (m0, c0) = moments(&z, d);
        assert!(
            m0.iter().any(|m| m.abs() > 1.0),
            "the start is not centred: {m0:?}"
        );
        assert!(c0[1].abs() > 0.1, "the start is correlated: {c0:?}");
        for norm in [LatentNorm::Standardise, LatentNorm::Whiten] {
            let folded = normalise_latent(net.clone(), &net_cfg, &data, norm);
            let (p, s, z) = outputs(&folded, &data);
            let dp = largest_difference(&p, &probs);
            let ds = largest_difference(&s, &scales);
            assert!(dp < 1e-5, "{norm:?}: heads' PMFs moved by {dp}");
            assert!(ds < 1e-5, "{norm:?}: evidence scales moved by {ds}");
            let (m, c) = moments(&z, d);
            for i in 0..d {
                assert!(
                    m[i].abs() < 1e-4,
                    "{norm:?}: mean of dimension {i} is {}",
                    m[i]
                );
                for j in 0..d {
                    let want = f64::from(i == j);
                    let checked = norm == LatentNorm::Whiten || i == j;
                    let got = c[i * d + j];
                    assert!(
                        !checked || (got - want).abs() < 1e-3,
                        "{norm:?}: covariance ({i}, {j}) is {got}, not {want}"
                    );
                }
            }
            if norm == LatentNorm::Standardise {
                // Per-dimension scaling leaves the correlations as they were.
                let corr = |c: &[f64]| c[1] / (c[0] * c[d + 1]).sqrt();
                assert!((corr(&c) - corr(&c0)).abs() < 1e-3);
            }
        }
    }

    #[test]
    fn whitening_inverts_exactly_and_leaves_a_constant_direction_alone() {
        // Latents on a plane in 3-D (the third coordinate constant): the constant direction
        // keeps spread 1 instead of being divided by zero.
        let z: Vec<f32> = (0..300)
            .flat_map(|i| {
                let t = i as f32 * 0.1;
                [t.sin() * 3.0 + 1.0, t.cos() + 0.5 * t.sin(), 2.0]
            })
            .collect();
        let m = latent_affine(&z, 3, LatentNorm::Whiten);
        for i in 0..3 {
            for j in 0..3 {
                let prod: f64 = (0..3).map(|k| m.a[i * 3 + k] * m.a_inv[k * 3 + j]).sum();
                assert!(
                    (prod - f64::from(i == j)).abs() < 1e-9,
                    "A A^-1 ({i}, {j}) = {prod}"
                );
                assert!(
                    (m.a[i * 3 + j] - m.a[j * 3 + i]).abs() < 1e-9,
                    "A is symmetric"
                );
            }
        }
        assert!((m.shift[2] - 2.0).abs() < 1e-6);
        assert!(m.a.iter().all(|v| v.is_finite()));
        let s = latent_affine(&z, 3, LatentNorm::Standardise);
        assert_eq!(s.a[8], 1.0, "a constant dimension is not scaled");
    }
}
