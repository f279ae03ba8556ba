//! The radial normalising flow of NatPN on the encoder's latent (MATH.md):
//! per layer, `alpha = softplus(a')`, `beta = -alpha + softplus(b')`, `r = |z - z0|`,
//! `h = 1 / (alpha + r)`, `z' = z + beta h (z - z0)`, and
//! `log|det J| = (D - 1) log(1 + beta h) + log(1 + beta h - beta h^2 r)`;
//! `log q(z) = -0.5 (D ln(2 pi) + |z_L|^2) + sum of log-dets`.

use burn::module::{Module, Param};
use burn::tensor::activation::softplus;
use burn::tensor::{Device, Tensor};
use rand::RngExt;

use super::{tensor1, tensor2};
use crate::rng::Rng;

/// A stack of radial flow layers.
#[derive(Module, Debug)]
pub struct RadialFlow {
    /// Reference points, `[layers, D]`.
    z0: Param<Tensor<2>>,
    /// Unconstrained alpha per layer.
    a: Param<Tensor<1>>,
    /// Unconstrained beta per layer.
    b: Param<Tensor<1>>,
}

impl RadialFlow {
    /// `layers` radial layers on dimension `dim`, parameters uniform in `+-1/sqrt(D)` (NatPN).
    pub fn new(dim: usize, layers: usize, rng: &mut Rng, device: &Device) -> RadialFlow {
        let k = 1.0 / (dim as f32).sqrt();
        let mut u = |n: usize| {
            (0..n)
                .map(|_| rng.random_range(-k..k))
                .collect::<Vec<f32>>()
        };
        RadialFlow {
            z0: Param::from_tensor(tensor2(u(layers * dim), layers, dim, device)),
            a: Param::from_tensor(tensor1(u(layers), device)),
            b: Param::from_tensor(tensor1(u(layers), device)),
        }
    }

    /// Latent dimension D.
    pub fn dim(&self) -> usize {
        self.z0.val().dims()[1]
    }

    /// Transforms `z` (`[n, D]`) through every layer; returns `z_L` and the summed log-dets `[n]`.
    pub fn transform(&self, mut z: Tensor<2>) -> (Tensor<2>, Tensor<1>) {
        let [n, dim] = z.dims();
        let layers = self.z0.val().dims()[0];
        let alpha_all = softplus(self.a.val(), 1.0);
        let beta_all = softplus(self.b.val(), 1.0) - alpha_all.clone();
        let mut logdet = Tensor::<1>::zeros([n], &z.device());
        for l in 0..layers {
            let z0 = self.z0.val().narrow(0, l, 1); // [1, D]
            let alpha = alpha_all.clone().narrow(0, l, 1).unsqueeze_dim::<2>(0); // [1, 1]
            let beta = beta_all.clone().narrow(0, l, 1).unsqueeze_dim::<2>(0);
            let diff = z.clone() - z0;
            let r = diff.clone().square().sum_dim(1).sqrt(); // [n, 1]
            let h = (r.clone() + alpha).recip();
            let bh = h.clone() * beta; // [n, 1]
            z = z + diff * bh.clone();
            let one_bh = bh.clone().add_scalar(1.0);
            let ld = one_bh.clone().log() * (dim as f64 - 1.0) + (one_bh - bh * h * r).log();
            logdet = logdet + ld.squeeze_dim(1);
        }
        (z, logdet)
    }

    /// `log q(z)` for each row of `z` (`[n, D]` -> `[n]`).
    pub fn log_prob(&self, z: Tensor<2>) -> Tensor<1> {
        let dim = z.dims()[1] as f64;
        let (zl, logdet) = self.transform(z);
        let norm = zl
            .square()
            .sum_dim(1)
            .squeeze_dim::<1>(1)
            .add_scalar(dim * (2.0 * std::f64::consts::PI).ln())
            * -0.5;
        norm + logdet
    }
}
