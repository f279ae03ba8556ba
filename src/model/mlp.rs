//! A ReLU multi-layer perceptron with seeded initialisation.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};
use rand::RngExt;

use super::{tensor1, tensor2};
use crate::rng::Rng;

/// Linear layers with ReLU between them (none after the last).
#[derive(Module, Debug)]
pub struct Mlp {
    layers: Vec<Linear>,
}

/// A linear layer `d_in -> d_out`, weights and biases uniform in `+-1/sqrt(d_in)` (PyTorch's
/// and burn's default rule), drawn from `rng`.
pub fn linear(d_in: usize, d_out: usize, rng: &mut Rng, device: &Device) -> Linear {
    let k = 1.0 / (d_in as f32).sqrt();
    let w: Vec<f32> = (0..d_in * d_out).map(|_| rng.random_range(-k..k)).collect();
    let b: Vec<f32> = (0..d_out).map(|_| rng.random_range(-k..k)).collect();
    Linear {
        weight: Param::from_tensor(tensor2(w, d_in, d_out, device)),
        bias: Some(Param::from_tensor(tensor1(b, device))),
    }
}

impl Mlp {
    /// An MLP with layer sizes `sizes` (input first, output last).
    pub fn new(sizes: &[usize], rng: &mut Rng, device: &Device) -> Mlp {
        assert!(sizes.len() >= 2, "an MLP needs an input and an output size");
        Mlp {
            layers: sizes
                .windows(2)
                .map(|w| linear(w[0], w[1], rng, device))
                .collect(),
        }
    }

    /// Applies the MLP to `[n, d_in]`.
    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        let last = self.layers.len() - 1;
        for (i, l) in self.layers.iter().enumerate() {
            x = l.forward(x);
            if i < last {
                x = relu(x);
            }
        }
        x
    }
}
