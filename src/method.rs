//! The benchmark's methods and their table names: the one home of both. The scenario checks
//! names against [`Method::parse`] and [`NAV_METHODS`], the training picks its prior, loss and
//! evidence scales from the [`Method`], and the tables print [`Method::name`].

/// The trained methods (paper Learning Benchmark and Ablation Study).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum Method {
    /// Physics prior in the posterior, UPI loss, evidence scales.
    Pietra,
    /// Uniform prior, UEMD2 loss (the predecessor).
    Evora,
    /// Plain softmax network, EMD2 + kappa EMD2 to physics.
    Pi,
    /// Plain softmax network, EMD2.
    Vanilla,
    /// Ablation: EVORA with the UPI loss.
    AblationUpi,
    /// Ablation: EVORA with the physics prior (and evidence scales).
    AblationPp,
}

/// An evidential method's training schedule (`[learning] schedule`, and `schedules` where the
/// sweep offers several): docs/learning.md, "The heads-first schedule".
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum Schedule {
    /// NatPN's phases from the start: flow warm-up, joint training, fine-tuning.
    Joint,
    /// The encoder and the heads first, then the latent standardised per dimension, then
    /// NatPN's phases.
    HeadsFirst,
    /// The encoder and the heads first, then the latent whitened, NatPN's warm-up, the
    /// evidence started at e n_prior, joint training and fine-tuning.
    HeadsFirstWhitened,
}

impl Schedule {
    /// Every schedule, in the order of their names in the docs.
    pub const ALL: [Schedule; 3] = [
        Schedule::Joint,
        Schedule::HeadsFirst,
        Schedule::HeadsFirstWhitened,
    ];

    /// The schedule of a name (`None` for an unknown one).
    pub fn parse(name: &str) -> Option<Schedule> {
        Schedule::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The name in scenario files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Schedule::Joint => "joint",
            Schedule::HeadsFirst => "heads_first",
            Schedule::HeadsFirstWhitened => "heads_first_whitened",
        }
    }

    /// What a job key carries after its seed ("" for the joint schedule, so its keys and files
    /// are those it had before schedules existed).
    pub fn key_suffix(self) -> &'static str {
        match self {
            Schedule::Joint => "",
            Schedule::HeadsFirst => "_hf",
            Schedule::HeadsFirstWhitened => "_hfw",
        }
    }
}

/// The prior in a method's posterior.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PriorKind {
    /// No posterior: a plain softmax network.
    None,
    /// Uniform, one pseudo-count per bin.
    Uniform,
    /// The physics prior.
    Physics,
}

impl Method {
    /// Every trained method, in the order of the default `learning.methods`.
    pub const ALL: [Method; 6] = [
        Method::Pietra,
        Method::Evora,
        Method::Pi,
        Method::Vanilla,
        Method::AblationUpi,
        Method::AblationPp,
    ];

    /// The method of a table name (`None` for an unknown one).
    pub fn parse(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The table name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Pietra => "PIETRA",
            Method::Evora => "EVORA",
            Method::Pi => "PI",
            Method::Vanilla => "Vanilla",
            Method::AblationUpi => "UPI",
            Method::AblationPp => "PP",
        }
    }
    /// Which prior the posterior uses.
    pub fn prior(self) -> PriorKind {
        match self {
            Method::Pietra | Method::AblationPp => PriorKind::Physics,
            Method::Evora | Method::AblationUpi => PriorKind::Uniform,
            Method::Pi | Method::Vanilla => PriorKind::None,
        }
    }
    /// Whether the loss has a physics term (kappa).
    pub fn physics_loss(self) -> bool {
        matches!(self, Method::Pietra | Method::Pi | Method::AblationUpi)
    }
    /// Whether the evidence is scaled per parameter. The scales exist to weigh the learned
    /// evidence against an informative prior (paper sec. impl_details), so the methods with the
    /// physics prior have them; EVORA and its UPI ablation do not (s_k = 1).
    pub fn evidence_scales(self) -> bool {
        self.prior() == PriorKind::Physics
    }
    /// Whether the method is evidential.
    pub fn evidential(self) -> bool {
        self.prior() != PriorKind::None
    }
}

/// The file-name form of a method's name (trials, CVaR maps, step logs, recordings): `+` and
/// spaces become `-`. Two names whose stems are equal, ignoring case (a case-insensitive file
/// system), would share files, so a user model may not take such a name.
pub fn file_stem(name: &str) -> String {
    name.replace(['+', ' '], "-")
}

/// The navigation methods, by the names summary.csv uses, in its order. The first six are the
/// paper's and, with the two [`REFERENCES`], the default; "Uniform prior" (the same PMF
/// everywhere) is an optional extra baseline, and "PIETRA heads-only" (PIETRA's model planning
/// with its decoders' softmax alone, no posterior) an optional diagnostic.
pub const NAV_METHODS: [&str; 10] = [
    "PIETRA",
    "PIETRA+avoid",
    "EVORA",
    "PI",
    "Vanilla",
    "Physics prior",
    "Uniform prior",
    "Oracle",
    "Terrain-blind",
    "PIETRA heads-only",
];

/// The navigation benchmark's references, navigated beside the methods on the same tasks and
/// never ranked among them: the ceiling ("Oracle": a plain network trained on the test maps'
/// own trials as well) and the floor ("Terrain-blind": MPPI on a flat map, full traction and
/// zero attitude everywhere). What lies between them is what the benchmark can tell apart.
pub const REFERENCES: [&str; 2] = ["Oracle", "Terrain-blind"];

/// Whether navigation method `name` is one of the [`REFERENCES`].
pub fn is_reference(name: &str) -> bool {
    REFERENCES.contains(&name)
}
