//! The learning benchmark: `[learning]` with `[[learning.points]]`, with its checks.

use serde::{Deserialize, Serialize};

use super::{Check, bounds};
use crate::error::Result;
use crate::method::{Method, Schedule};

/// `[learning]`: the learning benchmark (paper, Learning Benchmark and Implementation Details).
/// The sweep grids default to the paper's hardware values (lr 1e-4, entropy 1e-4, kappa 0.1);
/// `paper.toml` lists the paper's full grids.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearningConfig {
    /// Methods to train, by table name ([`Method::name`]): PIETRA, EVORA, PI, Vanilla, UPI, PP.
    pub methods: Vec<String>,
    /// Learning rates swept (paper: 1e-3, 1e-4, 1e-5).
    pub lr: Vec<f64>,
    /// Physics-loss weights swept where a physics loss exists (paper: 0.1, 0.5, 1.0).
    pub kappa: Vec<f64>,
    /// Entropy weights swept for evidential methods (paper: 1e-3, 1e-4, 1e-5).
    pub w_ent: Vec<f64>,
    /// Training seeds per sweep point (paper: 5).
    pub seeds: usize,
    /// Minibatch size.
    pub batch_size: usize,
    /// Joint-training epochs at most.
    pub max_epochs: usize,
    /// Early-stopping patience in epochs.
    pub patience: usize,
    /// NatPN's flow-only warm-up (maximum likelihood of the frozen encoder's training latents):
    /// this many epochs (NatPN's default, 3), or at most this many with `warmup = "plateau"`.
    pub warmup_epochs: usize,
    /// How the warm-up ends. "fixed": after exactly `warmup_epochs` epochs, as in NatPN's
    /// reference code (`natpn/model/estimator.py` of borchero/natural-posterior-network:
    /// `warmup_epochs: int = 3`, and `_fit_model` runs the warm-up with `early_stopping=False`
    /// and `max_epochs=self.warmup_epochs`). "plateau": earlier, on the plateau rule of
    /// `flow_patience` / `flow_min_delta` (the evidence study's rule). Left out of the
    /// serialised settings when "plateau", so a plateau run's fingerprint is the one it would
    /// have without this key.
    #[serde(skip_serializing_if = "is_plateau")]
    pub warmup: String,
    /// NatPN's flow-only fine-tuning (maximum likelihood of the training latents, keeping the
    /// epoch of best validation log-density): at most this many epochs (0: none).
    pub finetune_epochs: usize,
    /// The flow phases stop after this many epochs without an improvement of at least
    /// `flow_min_delta` nats of mean log-density (training latents in the warm-up, validation
    /// latents in the fine-tuning). NatPN's early stopping on `val/log_prob` uses 0.01 nats.
    pub flow_patience: usize,
    /// The smallest improvement of mean log-density (nats) that counts for `flow_patience`.
    pub flow_min_delta: f64,
    /// Study variant (the first evidence study): start the posterior at the prior. After the warm-up, the
    /// certainty budget of each evidential training is lowered by the excess of the median
    /// training log evidence over ln(n_prior), so that the median training sample starts with
    /// n <= n_prior. The same rule for every evidential method.
    pub init_at_prior: bool,
    /// Study variant (the first evidence study): in joint training the flow and the evidence scales see the
    /// encoder's latent with its gradient stopped, so the loss cannot lower the evidence by
    /// moving latents off the flow's mass (the flow and the scales still learn).
    pub stop_evidence_gradient: bool,
    /// Study variant (the first evidence study): where the physics term of the UPI loss (PIETRA, UPI) is taken:
    /// "posterior" (the paper's eq. upi: kappa UEMD2(q, p_phys)) or "network" (kappa
    /// EMD2(p_phi, p_phys) on the network's own PMF, as PI does; with the prior inside the
    /// posterior the paper's form divides the gain from learning by 1 + kappa).
    pub upi_physics_on: String,
    /// Study variant: what joint training's early stopping watches. "val_error" (the default):
    /// the validation EMD2 of the expected PMF, the tables' metric, every improvement counting;
    /// "val_loss": the method's own loss on the validation samples, improvements below
    /// `stop_min_delta` not counting, the epoch of lowest validation loss kept, as NatPN does
    /// (`natpn/model/lightning_module.py`: `EarlyStopping("val/loss", min_delta=1e-3,
    /// patience=self.trainer.max_epochs // 10)`; `natpn/model/estimator.py` keeps the checkpoint
    /// of best `val/loss`). Left out of the serialised settings at its default.
    #[serde(skip_serializing_if = "is_val_error")]
    pub stop_on: String,
    /// The smallest improvement of the validation loss that counts with `stop_on = "val_loss"`
    /// (absent: NatPN's 1e-3).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_min_delta: Option<f64>,
    /// Study variant: the evidence-scale MLP's output biases at initialisation (absent: drawn
    /// like every bias, so the scales start near sigmoid(0) = 0.5; 4 starts them near 0.98,
    /// i.e. near EVORA's s = 1). The same for every method with scales (PIETRA, PP).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale_bias_init: Option<f64>,
    /// The evidential methods' training schedule ([`Schedule::name`]). "joint" (the default):
    /// NatPN's phases from the start (flow warm-up, joint training, fine-tuning).
    /// "heads_first": first the encoder and the heads alone on the method's loss without the
    /// posterior (EMD2, plus kappa EMD2 to the physics prior for PIETRA and UPI), early
    /// stopping on the heads' validation EMD2 with the best epoch kept; then the latent
    /// standardised per dimension on the training latents, folded into the adjacent layers;
    /// then NatPN's phases (Posterior Network's order: Charpentier et al., 2020).
    /// "heads_first_whitened": the same with the latent whitened (its full covariance) and the
    /// evidence started at e n_prior after the warm-up. PI and Vanilla are unaffected. Left out
    /// of the serialised settings when "joint".
    #[serde(skip_serializing_if = "is_joint")]
    pub schedule: String,
    /// The schedules swept for the evidential methods, a dimension of the sweep like `lr`
    /// (validation selects per method); empty (the default): `schedule` alone. A job's key ends
    /// in `_hf` / `_hfw` for the heads-first schedules.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub schedules: Vec<String>,
    /// Where the evidence starts after the warm-up. "warm_up" (the default): as the warm-up
    /// left it. "above_prior": the budget moved (up or down) so that the median training
    /// sample's evidence is e n_prior. Left out of the serialised settings at its default.
    #[serde(skip_serializing_if = "is_warm_up")]
    pub evidence_start: String,
    /// Whether the encoder trains in joint training after "heads_first": "trained" (the
    /// default) or "frozen" (the heads, the flow and the scales train on the latent the heads'
    /// phase left, as Posterior Network's sequential training freezes its encoder while its
    /// flows train: `src/posterior_networks/train.py` of sharpenb/Posterior-Network). Left out
    /// of the serialised settings when "trained".
    #[serde(skip_serializing_if = "is_trained")]
    pub joint_encoder: String,
    /// Hidden sizes of the encoder.
    pub encoder_hidden: Vec<usize>,
    /// Latent dimension D (NatPN: 16).
    pub latent_dim: usize,
    /// Hidden size of each decoder.
    pub decoder_hidden: usize,
    /// Radial flow layers (NatPN: 8).
    pub flow_layers: usize,
    /// Hidden size of the evidence-scale MLP.
    pub scaler_hidden: usize,
    /// Unevenness bins of the error-vs-unevenness figure.
    pub unevenness_bins: usize,
    /// Explicit sweep points (`[[learning.points]]`): a method named here trains only these
    /// points, each with `seeds` seeds, instead of the `lr` x `kappa` x `w_ent` grid. Used to
    /// retrain the points a full sweep selected without rerunning the sweep: a training's
    /// random stream depends only on the scenario seed and its key, so the models are the
    /// sweep's own.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub points: Vec<LearningPoint>,
}

/// One explicit sweep point of `[[learning.points]]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningPoint {
    /// Method, by table name (one of `learning.methods`).
    pub method: String,
    /// Learning rate.
    pub lr: f64,
    /// Physics-loss weight: required for PIETRA, PI and UPI, not allowed for the others.
    pub kappa: Option<f64>,
    /// Entropy weight: required for the evidential methods (PIETRA, EVORA, UPI, PP), not
    /// allowed for PI and Vanilla.
    pub w_ent: Option<f64>,
    /// The schedule of this point (evidential methods only; absent: every schedule of
    /// `learning.schedules`, or `learning.schedule`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<String>,
}

fn is_plateau(rule: &str) -> bool {
    rule == "plateau"
}

fn is_joint(rule: &str) -> bool {
    rule == "joint"
}

fn is_trained(rule: &str) -> bool {
    rule == "trained"
}

fn is_warm_up(rule: &str) -> bool {
    rule == "warm_up"
}

fn is_val_error(rule: &str) -> bool {
    rule == "val_error"
}

impl Default for LearningConfig {
    fn default() -> Self {
        Self {
            methods: Method::ALL.iter().map(|m| m.name().to_string()).collect(),
            lr: vec![1e-4],
            kappa: vec![0.1],
            w_ent: vec![1e-4],
            seeds: 5,
            batch_size: 128,
            max_epochs: 200,
            patience: 15,
            warmup_epochs: 3,
            warmup: "fixed".into(),
            finetune_epochs: 100,
            flow_patience: 5,
            flow_min_delta: 0.01,
            init_at_prior: false,
            stop_evidence_gradient: false,
            upi_physics_on: "posterior".into(),
            stop_on: "val_error".into(),
            stop_min_delta: None,
            scale_bias_init: None,
            schedule: "joint".into(),
            schedules: Vec::new(),
            evidence_start: "warm_up".into(),
            joint_encoder: "trained".into(),
            encoder_hidden: vec![256, 256],
            latent_dim: 16,
            decoder_hidden: 64,
            flow_layers: 8,
            scaler_hidden: 32,
            unevenness_bins: 10,
            points: Vec::new(),
        }
    }
}

impl LearningConfig {
    /// The schedules the evidential methods are trained with where a point names none:
    /// `schedules`, or `schedule` alone (unknown names, refused by validation, are skipped).
    pub fn swept_schedules(&self) -> Vec<Schedule> {
        if self.schedules.is_empty() {
            Schedule::parse(&self.schedule).into_iter().collect()
        } else {
            self.schedules
                .iter()
                .filter_map(|s| Schedule::parse(s))
                .collect()
        }
    }
}

impl super::Scenario {
    /// The `[learning]` checks.
    pub(super) fn validate_learning(&self, c: &Check) -> Result<()> {
        let l = &self.learning;
        if l.methods.is_empty() {
            return Err(c.err("learning.methods", "needs at least one method"));
        }
        c.distinct("learning.methods", &l.methods)?;
        for (i, m) in l.methods.iter().enumerate() {
            if Method::parse(m).is_none() {
                let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
                return Err(c.err(
                    &format!("learning.methods[{i}]"),
                    format!("unknown method \"{m}\" ({})", names.join(", ")),
                ));
            }
        }
        for (k, v) in [
            ("learning.lr", &l.lr),
            ("learning.kappa", &l.kappa),
            ("learning.w_ent", &l.w_ent),
        ] {
            if v.is_empty() {
                return Err(c.err(k, "needs at least one value"));
            }
            if v.len() > bounds::GRID_VALUES {
                return Err(c.err(
                    k,
                    format!("at most {} values, got {}", bounds::GRID_VALUES, v.len()),
                ));
            }
            c.distinct(k, v)?;
            for x in v.iter() {
                c.non_negative(k, *x)?;
            }
        }
        for x in &l.lr {
            c.positive("learning.lr", *x)?;
        }
        self.validate_learning_rules(c)?;
        self.validate_learning_sizes(c)?;
        self.validate_learning_points(c)
    }

    /// The training rules: seeds, batch, epochs, patience, the flow phases, the study variants.
    fn validate_learning_rules(&self, c: &Check) -> Result<()> {
        let l = &self.learning;
        c.count("learning.seeds", l.seeds, 1, bounds::SEEDS)?;
        c.count("learning.batch_size", l.batch_size, 1, bounds::BATCH)?;
        c.count("learning.max_epochs", l.max_epochs, 1, bounds::EPOCHS)?;
        c.count("learning.warmup_epochs", l.warmup_epochs, 0, bounds::EPOCHS)?;
        c.count(
            "learning.finetune_epochs",
            l.finetune_epochs,
            0,
            bounds::EPOCHS,
        )?;
        c.at_least("learning.patience", l.patience, 1)?;
        c.at_least("learning.flow_patience", l.flow_patience, 1)?;
        c.non_negative("learning.flow_min_delta", l.flow_min_delta)?;
        if !["posterior", "network"].contains(&l.upi_physics_on.as_str()) {
            return Err(c.err(
                "learning.upi_physics_on",
                format!(
                    "must be \"posterior\" or \"network\", got \"{}\"",
                    l.upi_physics_on
                ),
            ));
        }
        if !["val_error", "val_loss"].contains(&l.stop_on.as_str()) {
            return Err(c.err(
                "learning.stop_on",
                format!(
                    "must be \"val_error\" or \"val_loss\", got \"{}\"",
                    l.stop_on
                ),
            ));
        }
        if let Some(d) = l.stop_min_delta {
            c.within("learning.stop_min_delta", d, 0.0, 1e6)?;
        }
        if let Some(b) = l.scale_bias_init {
            c.within("learning.scale_bias_init", b, -30.0, 30.0)?;
        }
        if !["fixed", "plateau"].contains(&l.warmup.as_str()) {
            return Err(c.err(
                "learning.warmup",
                format!("must be \"fixed\" or \"plateau\", got \"{}\"", l.warmup),
            ));
        }
        self.validate_learning_schedule(c)
    }

    /// The schedules, where the evidence starts and whether the encoder trains jointly.
    fn validate_learning_schedule(&self, c: &Check) -> Result<()> {
        let l = &self.learning;
        let known = |key: &str, name: &str| -> Result<()> {
            if Schedule::parse(name).is_none() {
                let names: Vec<&str> = Schedule::ALL.iter().map(|s| s.name()).collect();
                return Err(c.err(
                    key,
                    format!("unknown schedule \"{name}\" ({})", names.join(", ")),
                ));
            }
            Ok(())
        };
        known("learning.schedule", &l.schedule)?;
        c.distinct("learning.schedules", &l.schedules)?;
        for (i, name) in l.schedules.iter().enumerate() {
            known(&format!("learning.schedules[{i}]"), name)?;
        }
        if !l.schedules.is_empty() && l.schedule != "joint" {
            return Err(c.err(
                "learning.schedule",
                "set learning.schedule or learning.schedules, not both",
            ));
        }
        for (key, value, allowed) in [
            (
                "learning.evidence_start",
                &l.evidence_start,
                ["warm_up", "above_prior"],
            ),
            (
                "learning.joint_encoder",
                &l.joint_encoder,
                ["trained", "frozen"],
            ),
        ] {
            if !allowed.contains(&value.as_str()) {
                return Err(c.err(
                    key,
                    format!(
                        "must be \"{}\" or \"{}\", got \"{value}\"",
                        allowed[0], allowed[1]
                    ),
                ));
            }
        }
        let heads_first = l.swept_schedules().iter().any(|&s| s != Schedule::Joint)
            || l.points
                .iter()
                .any(|p| p.schedule.as_deref().is_some_and(|s| s != "joint"));
        if l.joint_encoder != "trained" && !heads_first {
            return Err(c.err(
                "learning.joint_encoder",
                "applies only to the heads-first schedules",
            ));
        }
        if l.evidence_start != "warm_up" && l.init_at_prior {
            return Err(c.err(
                "learning.evidence_start",
                "cannot be combined with init_at_prior (both set where the evidence starts)",
            ));
        }
        Ok(())
    }

    /// The networks' sizes and the number of trainings the grid makes.
    fn validate_learning_sizes(&self, c: &Check) -> Result<()> {
        let l = &self.learning;
        c.count("learning.latent_dim", l.latent_dim, 1, bounds::LATENT)?;
        c.count(
            "learning.flow_layers",
            l.flow_layers,
            1,
            bounds::FLOW_LAYERS,
        )?;
        c.count(
            "learning.decoder_hidden",
            l.decoder_hidden,
            1,
            bounds::WIDTH,
        )?;
        c.count("learning.scaler_hidden", l.scaler_hidden, 1, bounds::WIDTH)?;
        c.count(
            "learning.unevenness_bins",
            l.unevenness_bins,
            1,
            bounds::UNEVENNESS_BINS,
        )?;
        if l.encoder_hidden.len() > bounds::ENCODER_LAYERS {
            return Err(c.err(
                "learning.encoder_hidden",
                format!("at most {} hidden layers", bounds::ENCODER_LAYERS),
            ));
        }
        for (i, &w) in l.encoder_hidden.iter().enumerate() {
            c.count(
                &format!("learning.encoder_hidden[{i}]"),
                w,
                1,
                bounds::WIDTH,
            )?;
        }
        let trainings = l.methods.len()
            * l.lr.len()
            * l.kappa.len()
            * l.w_ent.len()
            * l.seeds
            * l.swept_schedules().len().max(1);
        if trainings > bounds::TRAININGS {
            return Err(c.err(
                "learning.seeds",
                format!(
                    "the grid makes {trainings} trainings, at most {}",
                    bounds::TRAININGS
                ),
            ));
        }
        Ok(())
    }

    /// The explicit `[[learning.points]]`: a method of `learning.methods`, a positive learning rate,
    /// and a kappa and entropy weight exactly where the method has those terms.
    fn validate_learning_points(&self, c: &Check) -> Result<()> {
        let l = &self.learning;
        for (i, pt) in l.points.iter().enumerate() {
            let key = |f: &str| format!("learning.points[{i}].{f}");
            if !l.methods.contains(&pt.method) {
                return Err(c.err(
                    &key("method"),
                    format!("\"{}\" is not one of learning.methods", pt.method),
                ));
            }
            c.positive(&key("lr"), pt.lr)?;
            // `learning.methods` holds only known names (checked above).
            let method = Method::parse(&pt.method);
            for (field, value, needed) in [
                ("kappa", pt.kappa, method.is_some_and(Method::physics_loss)),
                ("w_ent", pt.w_ent, method.is_some_and(Method::evidential)),
            ] {
                match (value, needed) {
                    (Some(x), true) => c.non_negative(&key(field), x)?,
                    (None, true) => {
                        return Err(c.err(&key(field), format!("{} needs a value", pt.method)));
                    }
                    (Some(_), false) => {
                        return Err(c.err(
                            &key(field),
                            format!("{} has no such term; leave it out", pt.method),
                        ));
                    }
                    (None, false) => {}
                }
            }
            if let Some(name) = &pt.schedule {
                if Schedule::parse(name).is_none() {
                    return Err(c.err(&key("schedule"), format!("unknown schedule \"{name}\"")));
                }
                if !method.is_some_and(Method::evidential) {
                    return Err(c.err(
                        &key("schedule"),
                        format!("{} has one schedule; leave it out", pt.method),
                    ));
                }
            }
        }
        Ok(())
    }
}
