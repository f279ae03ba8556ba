//! The evidential network and its Dirichlet posterior.

use burn::module::{Module, ModuleVisitor, Param};
use burn::tensor::activation::{log_sigmoid, softmax};
use burn::tensor::{Device, Gradients, Tensor};

use super::{flow::RadialFlow, mlp::Mlp};
use crate::rng::Rng;

/// Sizes of the network (paper sec. impl_details; NatPN's flow defaults).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NetConfig {
    /// Input features (flattened patch).
    pub n_features: usize,
    /// Hidden sizes of the encoder.
    pub encoder_hidden: Vec<usize>,
    /// Latent dimension D (NatPN: 16).
    pub latent_dim: usize,
    /// Hidden size of each decoder.
    pub decoder_hidden: usize,
    /// Bins per parameter B.
    pub n_bins: usize,
    /// Radial flow layers (NatPN: 8).
    pub flow_layers: usize,
    /// Hidden size of the evidence-scale MLP.
    pub scaler_hidden: usize,
    /// Added to NatPN's `log N` (0 unless `[learning] init_at_prior` lowered the budget after
    /// the warm-up; fixed from then on and stored with the model).
    #[serde(default)]
    pub log_budget_offset: f64,
}

impl NetConfig {
    /// The log certainty budget of this network: [`log_budget`] of its latent dimension plus
    /// its offset.
    pub fn log_budget(&self) -> f64 {
        log_budget(self.latent_dim) + self.log_budget_offset
    }
}

/// Encoder, four decoders, flow and evidence scaler.
#[derive(Module, Debug)]
pub struct EvidentialNet {
    encoder: Mlp,
    decoders: Vec<Mlp>,
    /// The density model on the latent.
    pub flow: RadialFlow,
    scaler: Mlp,
}

/// What the network computes for a batch.
pub struct NetOutput {
    /// Softmax PMFs `[n, 4, B]`.
    pub probs: Tensor<3>,
    /// Latent log-density `[n]` (only for evidential methods).
    pub log_q: Option<Tensor<1>>,
    /// Log of the per-parameter evidence scales `[n, 4]` (only when asked for).
    pub log_scale: Option<Tensor<2>>,
}

/// `log N = 0.5 D ln(4 pi)`: NatPN's certainty budget, exponential in the latent dimension.
pub fn log_budget(latent_dim: usize) -> f64 {
    0.5 * latent_dim as f64 * (4.0 * std::f64::consts::PI).ln()
}

impl EvidentialNet {
    /// A network with parameters drawn from `rng`.
    pub fn new(c: &NetConfig, rng: &mut Rng, device: &Device) -> EvidentialNet {
        let mut sizes = vec![c.n_features];
        sizes.extend(&c.encoder_hidden);
        sizes.push(c.latent_dim);
        let encoder = Mlp::new(&sizes, rng, device);
        let decoders = (0..4)
            .map(|_| Mlp::new(&[c.latent_dim, c.decoder_hidden, c.n_bins], rng, device))
            .collect();
        let flow = RadialFlow::new(c.latent_dim, c.flow_layers, rng, device);
        let scaler = Mlp::new(&[c.latent_dim, c.scaler_hidden, 4], rng, device);
        EvidentialNet {
            encoder,
            decoders,
            flow,
            scaler,
        }
    }

    /// The encoder's latent `[n, D]` of `[n, F]`.
    pub fn latent(&self, x: Tensor<2>) -> Tensor<2> {
        self.encoder.forward(x)
    }

    /// Runs the network on `[n, F]`; the flow and the scaler only when asked for.
    pub fn forward(&self, x: Tensor<2>, density: bool, scales: bool) -> NetOutput {
        self.forward_with(x, density, scales, false)
    }

    /// [`EvidentialNet::forward`], optionally with the latent's gradient stopped on the way
    /// into the flow and the evidence scaler (`detach_evidence`), so that only the decoders
    /// train the encoder.
    pub fn forward_with(
        &self,
        x: Tensor<2>,
        density: bool,
        scales: bool,
        detach_evidence: bool,
    ) -> NetOutput {
        self.forward_latent(self.encoder.forward(x), density, scales, detach_evidence)
    }

    /// [`EvidentialNet::forward_with`] from the encoder's latent `z` (`[n, D]`): the heads, and
    /// the flow and the scaler when asked for. A detached `z` trains everything but the encoder.
    pub fn forward_latent(
        &self,
        z: Tensor<2>,
        density: bool,
        scales: bool,
        detach_evidence: bool,
    ) -> NetOutput {
        let z_ev = if detach_evidence {
            z.clone().detach()
        } else {
            z.clone()
        };
        let probs = Tensor::stack::<3>(
            self.decoders
                .iter()
                .map(|d| softmax(d.forward(z.clone()), 1))
                .collect(),
            1,
        );
        let log_q = density.then(|| self.flow.log_prob(z_ev.clone()));
        let log_scale = scales.then(|| log_sigmoid(self.scaler.forward(z_ev)));
        NetOutput {
            probs,
            log_q,
            log_scale,
        }
    }
}

/// The parameter groups of [`EvidentialNet::group_grad_norms`], in its order.
pub const PARAM_GROUPS: [&str; 4] = ["heads", "encoder", "flow", "scaler"];

/// Sums the squared gradients of the float parameters it visits.
struct SquaredGrads<'a> {
    grads: &'a Gradients,
    sum: f64,
}

impl ModuleVisitor for SquaredGrads<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if !param.is_require_grad() {
            return;
        }
        if let Some(g) = param.val().grad(self.grads) {
            self.sum += super::values(g)
                .iter()
                .map(|&x| (x as f64) * (x as f64))
                .sum::<f64>();
        }
    }
}

impl EvidentialNet {
    /// The network with the evidence-scale MLP's output biases set to `b` (the scales then
    /// start near sigmoid(b)); every other parameter unchanged.
    pub fn with_scale_bias(mut self, b: f64) -> EvidentialNet {
        self.scaler = self.scaler.with_output_bias(b);
        self
    }

    /// The same network on the latent `z' = (z - shift) A` (`A` and its inverse `a_inv`
    /// row-major `[D, D]`): the encoder's last layer outputs `z'`, and the first layers of the
    /// decoders and of the evidence scaler take it back to `z`, so the heads and the scales
    /// compute what they did (up to f32 rounding). The flow is not changed: it sees `z'`.
    pub fn with_latent_affine(mut self, shift: &[f64], a: &[f64], a_inv: &[f64]) -> EvidentialNet {
        self.encoder = self.encoder.with_output_affine(shift, a);
        self.decoders = self
            .decoders
            .into_iter()
            .map(|d| d.with_input_affine(shift, a_inv))
            .collect();
        self.scaler = self.scaler.with_input_affine(shift, a_inv);
        self
    }

    /// The L2 norm of `grads` over each parameter group ([`PARAM_GROUPS`]: the four decoders,
    /// the encoder, the flow, the evidence scaler): how much of a loss term's gradient reaches
    /// each part of the network (the evidence study's diagnostics).
    pub fn group_grad_norms(&self, grads: &Gradients) -> [f64; 4] {
        let norm = |visit: &dyn Fn(&mut SquaredGrads)| {
            let mut v = SquaredGrads { grads, sum: 0.0 };
            visit(&mut v);
            v.sum.sqrt()
        };
        [
            norm(&|v| self.decoders.iter().for_each(|d| d.visit(v))),
            norm(&|v| self.encoder.visit(v)),
            norm(&|v| self.flow.visit(v)),
            norm(&|v| self.scaler.visit(v)),
        ]
    }
}

/// The Dirichlet posterior (eqs. dirichlet_posterior, dir_new_evidence):
/// `beta = n_prior * p_prior + n * p_phi` with `log n = log s_k + log N + log q(z)` clamped to
/// [-30, 30] with the gradient passed straight through (NatPN). `prior` and `probs` are
/// `[n, 4, B]`, `log_q` is `[n]`, `log_scale` `[n, 4]` (absent: s_k = 1, as in EVORA).
pub fn posterior(
    probs: Tensor<3>,
    log_q: Tensor<1>,
    log_scale: Option<Tensor<2>>,
    prior: Tensor<3>,
    n_prior: f64,
    log_budget: f64,
) -> Tensor<3> {
    let [n, k, _] = probs.dims();
    let mut log_n = log_q
        .unsqueeze_dim::<2>(1)
        .expand([n, k])
        .add_scalar(log_budget);
    if let Some(ls) = log_scale {
        log_n = log_n + ls;
    }
    let clamped = log_n.clone().clamp(-30.0, 30.0);
    let log_n = log_n.clone() + (clamped - log_n).detach();
    prior * n_prior + probs * log_n.exp().unsqueeze_dim::<3>(2)
}
