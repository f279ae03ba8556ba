//! The user models' evaluation (`[[models]]`): each evaluated as a training is, on the same
//! splits, without seeds or a sweep.

use super::domain::{median_of, pmf_errors, tail_coverage};
use crate::config::ModelKind;
use crate::dataset::Dataset;
use crate::error::Result;
use crate::train::Prepared;
use crate::user_models::files::LoadedModel;
use crate::user_models::{UserModel, UserPrediction};

/// A user model's evaluation (`[[models]]`): one row, no seeds or sweep.
#[derive(Debug, Clone)]
pub struct ExternalResult {
    /// Its name.
    pub name: String,
    /// What it outputs.
    pub kind: ModelKind,
    /// FNV-1a of its ONNX file.
    pub checksum: u64,
    /// Validation error (mean over parameters).
    pub val_error: f64,
    /// Test error per sample and parameter `[n_test, 4]` (NaN where masked).
    pub test_err: Vec<f32>,
    /// Log evidence per test sample (NaN for a PMF model).
    pub log_evidence: Vec<f32>,
    /// Tail coverage `[4, ALPHAS.len()]`.
    pub coverage: Vec<f32>,
    /// Median log evidence on the validation split (NaN for a PMF model).
    pub val_log_n_median: f64,
}

/// The user model's prediction on samples `idx`: their raw features (as `pietra export`
/// writes them) and their physics-prior PMFs.
pub fn predict_user(
    m: &UserModel,
    d: &Dataset,
    data: &Prepared,
    idx: &[usize],
) -> Result<UserPrediction> {
    let f = data.n_features;
    let w = 4 * data.n_bins;
    let rows = |v: &[f32], width: usize| -> Vec<f32> {
        idx.iter()
            .flat_map(|&i| v[i * width..(i + 1) * width].iter().copied())
            .collect()
    };
    m.predict(&rows(&d.samples.features, f), &rows(&data.prior, w))
}

/// Evaluates a user model as a training is evaluated: validation and test errors, its
/// evidence, the calibration of its tails.
pub fn evaluate_user_model(
    m: &LoadedModel,
    d: &Dataset,
    data: &Prepared,
) -> Result<ExternalResult> {
    let val = predict_user(&m.model, d, data, &data.val)?;
    let test = predict_user(&m.model, d, data, &data.test)?;
    Ok(ExternalResult {
        name: m.cfg.name.clone(),
        kind: m.cfg.kind,
        checksum: m.checksum,
        val_error: crate::train::mean_error(&pmf_errors(&val.pmf, data, &data.val)),
        test_err: pmf_errors(&test.pmf, data, &data.test),
        coverage: tail_coverage(&test.pmf, data, &data.test),
        val_log_n_median: median_of(val.log_evidence.iter().copied()),
        log_evidence: test.log_evidence,
    })
}
