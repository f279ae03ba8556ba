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

/// The longest inner dimension one matrix product may have. The `gemm` crate under burn's CPU
/// backend sums each output as one sequential chain of fused multiply-adds over a block of the
/// inner dimension, and sizes that block from the L1 cache: `max(512, f(L1 sets, ways))`, so an
/// inner dimension above 512 is summed in one block on a 48 KiB 12-way L1 and in two on a
/// 32 KiB 8-way one, and the two machines disagree in the last bits. At or below 512 every
/// machine sums in one block, in the same order.
pub const MAX_INNER: usize = 512;

/// `x W + b` with the inner dimension cut into `ceil(d_in / MAX_INNER)` equal blocks whose
/// products are added in order, then the bias: the same arithmetic on every x86-64 machine
/// (and the one `gemm` itself does where its block is the smallest, 512).
pub fn linear_forward(l: &Linear, x: Tensor<2>) -> Tensor<2> {
    let [d_in, d_out] = l.weight.dims();
    if d_in <= MAX_INNER {
        return l.forward(x);
    }
    let n = x.dims()[0];
    let blocks = d_in.div_ceil(MAX_INNER);
    let len = d_in.div_ceil(blocks);
    let w = l.weight.val();
    let mut y: Option<Tensor<2>> = None;
    for start in (0..d_in).step_by(len) {
        let end = (start + len).min(d_in);
        let part = x
            .clone()
            .slice([0..n, start..end])
            .matmul(w.clone().slice([start..end, 0..d_out]));
        y = Some(match y {
            None => part,
            Some(acc) => acc + part,
        });
    }
    let y = y.expect("d_in > 0");
    match &l.bias {
        Some(b) => y + b.val().unsqueeze::<2>(),
        None => y,
    }
}

impl Mlp {
    /// The MLP with its last layer's biases all set to `b`.
    pub fn with_output_bias(mut self, b: f64) -> Mlp {
        if let Some(last) = self.layers.last_mut() {
            let d_out = last.weight.dims()[1];
            let device = last.weight.val().device();
            last.bias = Some(Param::from_tensor(tensor1(vec![b as f32; d_out], &device)));
        }
        self
    }

    /// The MLP whose output is `(y - shift) A` of this one's `y` (`A` row-major `[d_out,
    /// d_out]`): the last layer's `W A` and `(b - shift) A`, computed in f64 from its f32 weights.
    pub fn with_output_affine(mut self, shift: &[f64], a: &[f64]) -> Mlp {
        let last = self.layers.last_mut().expect("an MLP has layers");
        let (w, b, [d_in, d]) = weights(last);
        let mut w2 = vec![0.0f32; d_in * d];
        let mut b2 = vec![0.0f32; d];
        for j in 0..d {
            for i in 0..d_in {
                w2[i * d + j] = (0..d).map(|k| w[i * d + k] * a[k * d + j]).sum::<f64>() as f32;
            }
            b2[j] = (0..d)
                .map(|k| (b[k] - shift[k]) * a[k * d + j])
                .sum::<f64>() as f32;
        }
        set_weights(last, w2, b2, [d_in, d]);
        self
    }

    /// The MLP that takes `z'` where this one took `z = z' A_inv + shift` (`A_inv` row-major
    /// `[d_in, d_in]`): the first layer's `A_inv W` and `b + shift W`.
    pub fn with_input_affine(mut self, shift: &[f64], a_inv: &[f64]) -> Mlp {
        let first = self.layers.first_mut().expect("an MLP has layers");
        let (w, b, [d, d_out]) = weights(first);
        let mut w2 = vec![0.0f32; d * d_out];
        let mut b2 = vec![0.0f32; d_out];
        for j in 0..d_out {
            for i in 0..d {
                w2[i * d_out + j] = (0..d)
                    .map(|k| a_inv[i * d + k] * w[k * d_out + j])
                    .sum::<f64>() as f32;
            }
            b2[j] = (b[j] + (0..d).map(|k| shift[k] * w[k * d_out + j]).sum::<f64>()) as f32;
        }
        set_weights(first, w2, b2, [d, d_out]);
        self
    }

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
            x = linear_forward(l, x);
            if i < last {
                x = relu(x);
            }
        }
        x
    }
}

/// A layer's weights `[d_in * d_out]` row-major and biases `[d_out]` in f64, with its sizes.
fn weights(l: &Linear) -> (Vec<f64>, Vec<f64>, [usize; 2]) {
    let dims = l.weight.dims();
    let w = super::values(l.weight.val())
        .into_iter()
        .map(f64::from)
        .collect();
    let b = match &l.bias {
        Some(b) => super::values(b.val()).into_iter().map(f64::from).collect(),
        None => vec![0.0; dims[1]],
    };
    (w, b, dims)
}

/// Replaces a layer's weights and biases (same sizes, same device).
fn set_weights(l: &mut Linear, w: Vec<f32>, b: Vec<f32>, [d_in, d_out]: [usize; 2]) {
    let device = l.weight.val().device();
    l.weight = Param::from_tensor(tensor2(w, d_in, d_out, &device));
    l.bias = Some(Param::from_tensor(tensor1(b, &device)));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{device, tensor2, values};
    use crate::rng::{Stage, stream};

    /// `x W + b` in scalar f32: one sequential fused multiply-add chain per output over each
    /// block of `block` inner indices, the blocks' sums added in order, then the bias.
    fn reference(
        x: &[f32],
        w: &[f32],
        b: &[f32],
        dims: (usize, usize, usize),
        block: usize,
    ) -> Vec<f32> {
        let (m, k, n) = dims;
        let mut out = vec![0.0f32; m * n];
        for i in 0..m {
            for j in 0..n {
                let mut total: Option<f32> = None;
                for c in (0..k).step_by(block) {
                    let mut acc = 0.0f32;
                    for t in c..(c + block).min(k) {
                        acc = x[i * k + t].mul_add(w[t * n + j], acc);
                    }
                    total = Some(total.map_or(acc, |s| s + acc));
                }
                out[i * n + j] = total.unwrap() + b[j];
            }
        }
        out
    }

    /// The layers compute exactly the machine-independent scalar arithmetic above (bit for
    /// bit), for an inner dimension below the block limit and for the feature patch's 720
    /// (two blocks of 360), with a full batch and a ragged one.
    #[test]
    fn layers_match_the_machine_independent_reference_bit_for_bit() {
        let d = device(false);
        let mut rng = stream(3, Stage::Train, 0);
        for &(m, k, n) in &[
            (512usize, 720usize, 256usize),
            (37, 720, 256),
            (512, 256, 256),
            (64, 16, 12),
        ] {
            let l = linear(k, n, &mut rng, &d);
            let x: Vec<f32> = (0..m * k).map(|_| rng.random_range(-1.0f32..1.0)).collect();
            let w = values(l.weight.val());
            let b = values(l.bias.as_ref().unwrap().val());
            let got = values(linear_forward(&l, tensor2(x.clone(), m, k, &d)));
            // Blocks of at most 512, written out rather than read from MAX_INNER.
            let block = k.div_ceil(k.div_ceil(512));
            let want = reference(&x, &w, &b, (m, k, n), block);
            let same = got
                .iter()
                .zip(&want)
                .filter(|(a, b)| a.to_bits() == b.to_bits())
                .count();
            assert_eq!(
                same,
                m * n,
                "{m}x{k}x{n}: {same} of {} outputs bit-identical",
                m * n
            );
        }
    }
}
