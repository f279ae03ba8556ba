//! The per-method losses (the data term, the physics term of UPI or PI, the entropy term) on a
//! batch, their value for a whole split ([`objective`]) and how much of each term's gradient
//! reaches each parameter group ([`gradient_norms`]).

use super::*;

/// The training loss of `method` on a batch (masked mean over samples and parameters).
pub(super) fn loss(
    method: Method,
    cfg: &TrainConfig,
    net: &EvidentialNet,
    batch: &Batch,
    log_budget: f64,
) -> Tensor<1> {
    let z = net.latent(batch.x.clone());
    let z = if cfg.freeze_encoder { z.detach() } else { z };
    let out = net.forward_latent(
        z,
        method.evidential(),
        method.evidence_scales(),
        cfg.stop_evidence_gradient,
    );
    objective(
        method,
        cfg,
        out,
        (&batch.y, &batch.prior, &batch.mask),
        log_budget,
    )
}

/// The training objective of `method` given the network's outputs for a batch, with the
/// targets and the physics prior (`[n, 4, B]`) and the target mask (`[n, 4]`): the method's
/// per-sample loss (EMD2 / UEMD2, the physics term, the entropy term) as a masked mean over
/// samples and parameters. `loss` is this on the network's forward pass; the tests
/// differentiate it with respect to the outputs (head logits, evidence scales, log q) directly.
pub fn objective(
    method: Method,
    cfg: &TrainConfig,
    out: NetOutput,
    (targets, prior, mask): (&Tensor<3>, &Tensor<3>, &Tensor<2>),
    log_budget: f64,
) -> Tensor<1> {
    let [n, k, _] = out.probs.dims();
    let y = flat(targets.clone());
    let own_pmf = flat(out.probs.clone());
    let per = match method_posterior(method, out, prior, log_budget) {
        Head::Softmax(probs) => {
            let parts = (targets, prior, mask);
            return schedule::heads_objective(method.physics_loss(), cfg.kappa, probs, parts);
        }
        Head::Dirichlet(beta) => {
            let beta = flat(beta);
            let mut l = lt::uemd2(beta.clone(), y);
            if method.physics_loss() {
                let phys = flat(prior.clone());
                l = l + if cfg.upi_on_network {
                    lt::emd2(own_pmf, phys)
                } else {
                    lt::uemd2(beta.clone(), phys)
                } * cfg.kappa;
            }
            l - lt::dirichlet_entropy(beta) * cfg.w_ent
        }
    };
    let m = mask.clone().reshape([n * k]);
    (per * m.clone()).sum() / m.sum().clamp_min(1.0)
}

/// The loss terms of [`loss`] on their own, each a masked mean over samples and parameters:
/// the data term (UEMD2 or EMD2 against the targets), the physics term (kappa times UEMD2 or
/// EMD2 against the physics prior) and the entropy term (-w_ent H); None where the method has
/// no such term. Their sum is the training loss up to the order of the floating-point sums;
/// used only for diagnostics (`gradient_norms`), never to train.
pub(super) fn loss_terms(
    method: Method,
    cfg: &TrainConfig,
    net: &EvidentialNet,
    batch: &Batch,
    log_budget: f64,
) -> [Option<Tensor<1>>; 3] {
    let out = net.forward_with(
        batch.x.clone(),
        method.evidential(),
        method.evidence_scales(),
        cfg.stop_evidence_gradient,
    );
    let [n, k, _] = out.probs.dims();
    let y = flat(batch.y.clone());
    let phys = flat(batch.prior.clone());
    let own_pmf = flat(out.probs.clone());
    let m = batch.mask.clone().reshape([n * k]);
    let mean = |per: Tensor<1>| Some((per * m.clone()).sum() / m.clone().sum().clamp_min(1.0));
    match method_posterior(method, out, &batch.prior, log_budget) {
        Head::Softmax(probs) => {
            let p = flat(probs);
            let physics = method
                .physics_loss()
                .then(|| lt::emd2(p.clone(), phys) * cfg.kappa)
                .and_then(mean);
            [mean(lt::emd2(p, y)), physics, None]
        }
        Head::Dirichlet(beta) => {
            let beta = flat(beta);
            let physics = method
                .physics_loss()
                .then(|| {
                    if cfg.upi_on_network {
                        lt::emd2(own_pmf, phys)
                    } else {
                        lt::uemd2(beta.clone(), phys)
                    }
                })
                .and_then(|t| mean(t * cfg.kappa));
            [
                mean(lt::uemd2(beta.clone(), y)),
                physics,
                mean(lt::dirichlet_entropy(beta) * (-cfg.w_ent)),
            ]
        }
    }
}

/// The loss terms' names, in [`gradient_norms`] order.
pub const LOSS_TERMS: [&str; 3] = ["data", "physics", "entropy"];

/// How much of each loss term's gradient ([`LOSS_TERMS`]) reaches each parameter group
/// ([`crate::model::PARAM_GROUPS`]) on the samples `idx` (one batch): the L2 norms of the
/// gradients of that term alone, and the term's value (zeros for a term the method lacks).
/// Does not change `net`.
pub fn gradient_norms(
    method: Method,
    cfg: &TrainConfig,
    net: &EvidentialNet,
    net_cfg: &NetConfig,
    data: &Prepared,
    idx: &[usize],
) -> [([f64; 4], f64); 3] {
    let device = model::device(true);
    let batch = data.gather(idx, &device);
    std::array::from_fn(|t| {
        match loss_terms(method, cfg, net, &batch, net_cfg.log_budget())[t].clone() {
            Some(term) => {
                let value = model::values(term.clone())[0] as f64;
                (net.group_grad_norms(&term.backward()), value)
            }
            None => ([0.0; 4], 0.0),
        }
    })
}
