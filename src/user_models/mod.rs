//! Traversability models a user brings as ONNX files (`[[models]]`, docs/byom.md), run with
//! tract (pure Rust). The contract, checked when a model is loaded and on every batch:
//!
//! - one input `features`, f32, `[N, F]` (the flattened patch) or `[N, C, H, W]`, holding the
//!   raw features exactly as `pietra export`'s `features` array does (not normalised);
//! - an output `pmf`, f32 `[N, 4, B]`, each row non-negative and summing to 1 within 1e-4;
//! - for `kind = "evidential"` also `log_evidence`, f32 `[N, 4]`: log n per parameter, which
//!   enters the Dirichlet posterior `beta = B p_prior + n p` exactly as PIETRA's evidence does
//!   (clamped to [-30, 30]), with the scenario's physics prior as `p_prior`.
//!
//! `N` may be symbolic (any batch) or fixed; samples go through in chunks of
//! [`crate::train::EVAL_CHUNK`] rows (or the fixed `N`), the last one padded with zeros, over
//! the rayon pool, so a sample's outputs depend neither on the thread count nor on its
//! neighbours. tract picks its kernels for the CPU it runs on: a user model's numbers are
//! deterministic on one machine, not promised bit for bit across machines.
//!
//! Only this module imports tract; [`files`] reads the `.onnx` file.

pub mod files;
#[cfg(feature = "onnx")]
mod tract;
#[cfg(feature = "onnx")]
pub use tract::UserModel;

#[cfg(not(feature = "onnx"))]
use crate::config::ModelKind;

/// Tolerance of a `pmf` row's sum.
pub const SUM_TOLERANCE: f32 = 1e-4;

/// What the model is fed: the dataset's feature layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FeatureShape {
    /// Channels C.
    pub channels: usize,
    /// Rows H (along the heading).
    pub rows: usize,
    /// Columns W (across it).
    pub cols: usize,
    /// Bins per parameter B.
    pub n_bins: usize,
}

impl FeatureShape {
    /// Features per sample F = C H W.
    pub fn len(&self) -> usize {
        self.channels * self.rows * self.cols
    }
    /// Whether there are no features.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// What a user model predicts for a set of samples.
#[derive(Debug, Clone, PartialEq)]
pub struct UserPrediction {
    /// Expected PMFs `[n, 4, B]` (the posterior mean for an evidential model).
    pub pmf: Vec<f32>,
    /// Log evidence averaged over the four parameters, then clamped to [-30, 30], `[n]` (as
    /// PIETRA's; NaN for a PMF model).
    pub log_evidence: Vec<f32>,
}

/// Without the `onnx` feature a user model cannot be loaded: every `[[models]]` entry is
/// refused with a line saying so.
#[cfg(not(feature = "onnx"))]
pub struct UserModel {
    /// The file it came from.
    pub path: std::path::PathBuf,
    /// What it outputs.
    pub kind: ModelKind,
    never: std::convert::Infallible,
}

#[cfg(not(feature = "onnx"))]
impl UserModel {
    /// Refuses: this build has no ONNX runtime.
    pub fn from_bytes(
        path: &std::path::Path,
        _bytes: &[u8],
        _kind: ModelKind,
        _s: FeatureShape,
    ) -> crate::error::Result<UserModel> {
        Err(crate::error::Error::bad_input(
            path,
            "cannot be run: this pietra was built without the `onnx` feature (build with the default features)",
        ))
    }

    /// Never called: no such model can exist.
    pub fn predict(&self, _x: &[f32], _prior: &[f32]) -> crate::error::Result<UserPrediction> {
        match self.never {}
    }
}

/// The expected PMFs of one chunk: the model's `pmf` itself, or with `log_n` the mean of the
/// Dirichlet posterior `beta = B p_prior + exp(clamp(log n)) p` (eqs. dirichlet_posterior,
/// dir_new_evidence, as [`crate::model::posterior`] computes PIETRA's).
pub fn combine(pmf: &[f32], log_n: Option<&[f32]>, prior: &[f32], b: usize) -> UserPrediction {
    let rows = pmf.len() / (4 * b);
    let Some(log_n) = log_n else {
        return UserPrediction {
            pmf: pmf.to_vec(),
            log_evidence: vec![f32::NAN; rows],
        };
    };
    let mut out = Vec::with_capacity(pmf.len());
    let mut log_ev = Vec::with_capacity(rows);
    for r in 0..rows {
        let mut mean = 0.0f64;
        for k in 0..4 {
            let raw = log_n[r * 4 + k] as f64;
            mean += raw / 4.0;
            let ln = raw.clamp(-30.0, 30.0);
            let n = ln.exp();
            let at = (r * 4 + k) * b;
            let beta: Vec<f64> = (0..b)
                .map(|j| b as f64 * prior[at + j] as f64 + n * pmf[at + j] as f64)
                .collect();
            let s: f64 = beta.iter().sum();
            out.extend(beta.iter().map(|v| (v / s) as f32));
        }
        log_ev.push(mean.clamp(-30.0, 30.0) as f32);
    }
    UserPrediction {
        pmf: out,
        log_evidence: log_ev,
    }
}
