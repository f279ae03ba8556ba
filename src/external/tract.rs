//! The tract implementation of [`UserModel`] (the `onnx` feature).

use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tract_onnx::pb;
use tract_onnx::prelude::*;

use super::{FeatureShape, SUM_TOLERANCE, UserPrediction, combine};
use crate::config::ModelKind;
use crate::error::{Error, Result};

type Plan = Arc<TypedRunnableModel>;

/// A loaded, checked and optimised user model.
pub struct UserModel {
    /// The file it came from (named in every error).
    pub path: PathBuf,
    /// What it outputs.
    pub kind: ModelKind,
    plan: Plan,
    /// Rows per run (the fixed batch size, or the evaluation chunk).
    chunk: usize,
    /// The input's dimensions after the batch.
    input_dims: Vec<usize>,
    shape: FeatureShape,
}

fn bad(path: &Path, reason: impl Into<String>) -> Error {
    Error::bad_input(path, reason)
}

/// The declared element type and dimensions (a number, or None for a symbol) of a graph value.
fn declared(v: &pb::ValueInfoProto) -> Option<(i32, Vec<Option<i64>>)> {
    use pb::tensor_shape_proto::dimension::Value;
    let Some(pb::type_proto::Value::TensorType(t)) = v.r#type.as_ref()?.value.as_ref() else {
        return None;
    };
    let dims = t
        .shape
        .as_ref()?
        .dim
        .iter()
        .map(|d| match d.value {
            Some(Value::DimValue(n)) => Some(n),
            _ => None,
        })
        .collect();
    Some((t.elem_type, dims))
}

/// ONNX's element type number of f32.
const ONNX_FLOAT: i32 = 1;

fn dims_text(d: &[Option<i64>]) -> String {
    let v: Vec<String> = d
        .iter()
        .map(|x| x.map_or("N".to_string(), |n| n.to_string()))
        .collect();
    format!("[{}]", v.join(", "))
}

/// Checks the graph's declared input and outputs against the contract; returns the input's
/// dimensions after the batch and the fixed batch size, if any.
fn check_signature(
    path: &Path,
    g: &pb::GraphProto,
    kind: ModelKind,
    s: FeatureShape,
) -> Result<(Vec<usize>, Option<usize>)> {
    let init: std::collections::BTreeSet<&str> =
        g.initializer.iter().map(|t| t.name.as_str()).collect();
    let inputs: Vec<&pb::ValueInfoProto> = g
        .input
        .iter()
        .filter(|i| !init.contains(i.name.as_str()))
        .collect();
    let names: Vec<&str> = inputs.iter().map(|i| i.name.as_str()).collect();
    if names != ["features"] {
        return Err(bad(
            path,
            format!("must have one input named \"features\", has {names:?}"),
        ));
    }
    let (ty, dims) = declared(inputs[0])
        .ok_or_else(|| bad(path, "input \"features\" declares no tensor type and shape"))?;
    if ty != ONNX_FLOAT {
        return Err(bad(
            path,
            format!("input \"features\" must be float32 (ONNX type 1), is ONNX type {ty}"),
        ));
    }
    let flat = [Some(s.len() as i64)];
    let image = [s.channels, s.rows, s.cols].map(|n| Some(n as i64));
    let rest = dims.get(1..).unwrap_or(&[]);
    let input_dims = if rest == flat {
        vec![s.len()]
    } else if rest == image {
        vec![s.channels, s.rows, s.cols]
    } else {
        return Err(bad(
            path,
            format!(
                "input \"features\" has shape {}, the contract's are [N, {}] or [N, {}, {}, {}]",
                dims_text(&dims),
                s.len(),
                s.channels,
                s.rows,
                s.cols
            ),
        ));
    };
    let batch = match dims[0] {
        Some(n) if n >= 1 => Some(n as usize),
        Some(n) => return Err(bad(path, format!("input \"features\" has batch size {n}"))),
        None => None,
    };
    let outs: Vec<&str> = g.output.iter().map(|o| o.name.as_str()).collect();
    let wanted: &[&str] = match kind {
        ModelKind::Pmf => &["pmf"],
        ModelKind::Evidential => &["pmf", "log_evidence"],
    };
    for w in wanted {
        if !outs.contains(w) {
            return Err(bad(
                path,
                format!(
                    "has no output \"{w}\" (a {} model needs {wanted:?}; it has {outs:?})",
                    kind.name()
                ),
            ));
        }
    }
    Ok((input_dims, batch))
}

impl UserModel {
    /// Parses and checks `bytes` (the file at `path`) against the contract for features of
    /// shape `s`, then optimises it for its batch size.
    pub fn from_bytes(
        path: &Path,
        bytes: &[u8],
        kind: ModelKind,
        s: FeatureShape,
    ) -> Result<UserModel> {
        let onnx = tract_onnx::onnx();
        let proto = onnx
            .proto_model_for_read(&mut &bytes[..])
            .map_err(|e| bad(path, format!("is not an ONNX model: {e}")))?;
        let graph = proto
            .graph
            .as_ref()
            .ok_or_else(|| bad(path, "holds no graph"))?;
        let (input_dims, batch) = check_signature(path, graph, kind, s)?;
        let chunk = batch.unwrap_or(crate::train::EVAL_CHUNK);
        let mut model = onnx
            .model_for_proto_model(&proto)
            .map_err(|e| bad(path, format!("cannot be loaded: {e:#}")))?;
        let want_outs: &[&str] = match kind {
            ModelKind::Pmf => &["pmf"],
            ModelKind::Evidential => &["pmf", "log_evidence"],
        };
        model
            .select_outputs_by_name(want_outs)
            .map_err(|e| bad(path, format!("outputs: {e:#}")))?;
        let mut shape = vec![chunk];
        shape.extend(&input_dims);
        let model = model
            .with_input_fact(0, f32::fact(&shape).into())
            .and_then(|m| m.into_optimized())
            .map_err(|e| {
                bad(
                    path,
                    format!("cannot run on input \"features\" {shape:?}: {e:#}"),
                )
            })?;
        check_output_facts(path, &model, kind, chunk, s.n_bins)?;
        let plan = model
            .into_runnable()
            .map_err(|e| bad(path, format!("cannot be planned: {e:#}")))?;
        Ok(UserModel {
            path: path.to_path_buf(),
            kind,
            plan,
            chunk,
            input_dims,
            shape: s,
        })
    }

    /// Runs the model on `features` (`[n, F]`, raw) with the physics prior `prior` (`[n, 4,
    /// B]`, used by an evidential model's posterior). Fails, naming the file and the sample,
    /// on a non-finite output or a `pmf` row that is negative or does not sum to 1.
    pub fn predict(&self, features: &[f32], prior: &[f32]) -> Result<UserPrediction> {
        let f = self.shape.len();
        let b = self.shape.n_bins;
        let n = features.len() / f.max(1);
        let starts: Vec<usize> = (0..n).step_by(self.chunk).collect();
        let parts: Vec<UserPrediction> = starts
            .par_iter()
            .map(|&start| {
                let rows = self.chunk.min(n - start);
                let (pmf, log_n) = self.run_chunk(&features[start * f..(start + rows) * f])?;
                self.check_chunk(&pmf, log_n.as_deref(), start)?;
                Ok(combine(
                    &pmf,
                    log_n.as_deref(),
                    &prior[start * 4 * b..(start + rows) * 4 * b],
                    b,
                ))
            })
            .collect::<Result<_>>()?;
        let mut all = UserPrediction {
            pmf: Vec::with_capacity(n * 4 * b),
            log_evidence: Vec::with_capacity(n),
        };
        for p in parts {
            all.pmf.extend(p.pmf);
            all.log_evidence.extend(p.log_evidence);
        }
        Ok(all)
    }

    /// One padded run over `rows` samples: the `pmf` rows and the `log_evidence` rows of the
    /// real samples.
    fn run_chunk(&self, x: &[f32]) -> Result<(Vec<f32>, Option<Vec<f32>>)> {
        let f = self.shape.len();
        let rows = x.len() / f;
        let mut padded = x.to_vec();
        padded.resize(self.chunk * f, 0.0);
        let mut shape = vec![self.chunk];
        shape.extend(&self.input_dims);
        let input = Tensor::from_shape(&shape, &padded)
            .map_err(|e| Error::Internal(format!("features tensor: {e}")))?;
        let out = self
            .plan
            .run(tvec!(input.into()))
            .map_err(|e| bad(&self.path, format!("failed to run: {e:#}")))?;
        let take = |i: usize, width: usize| -> Result<Vec<f32>> {
            let v = out[i]
                .to_plain_array_view::<f32>()
                .map_err(|e| bad(&self.path, format!("output {i}: {e}")))?;
            Ok(v.iter().take(rows * width).copied().collect())
        };
        let pmf = take(0, 4 * self.shape.n_bins)?;
        let log_n = match self.kind {
            ModelKind::Pmf => None,
            ModelKind::Evidential => Some(take(1, 4)?),
        };
        Ok((pmf, log_n))
    }

    /// The contract's checks of one chunk's outputs (`start`: its first sample's index).
    fn check_chunk(&self, pmf: &[f32], log_n: Option<&[f32]>, start: usize) -> Result<()> {
        let b = self.shape.n_bins;
        for (r, row) in pmf.chunks(b).enumerate() {
            let (i, k) = (start + r / 4, r % 4);
            if let Some(v) = row.iter().find(|v| !v.is_finite() || **v < 0.0) {
                return Err(bad(
                    &self.path,
                    format!(
                        "output \"pmf\" of sample {i}, parameter {k} holds {v}: every value must be finite and >= 0"
                    ),
                ));
            }
            let sum: f32 = row.iter().sum();
            if (sum - 1.0).abs() > SUM_TOLERANCE {
                return Err(bad(
                    &self.path,
                    format!(
                        "output \"pmf\" of sample {i}, parameter {k} sums to {sum}, not 1 (within {SUM_TOLERANCE})"
                    ),
                ));
            }
        }
        if let Some(l) = log_n
            && let Some(j) = l.iter().position(|v| !v.is_finite())
        {
            return Err(bad(
                &self.path,
                format!(
                    "output \"log_evidence\" of sample {}, parameter {} is {}: it must be finite",
                    start + j / 4,
                    j % 4,
                    l[j]
                ),
            ));
        }
        Ok(())
    }
}

/// Checks the optimised model's output facts: `pmf` `[chunk, 4, B]` and `log_evidence`
/// `[chunk, 4]`, both f32.
fn check_output_facts(
    path: &Path,
    model: &TypedModel,
    kind: ModelKind,
    chunk: usize,
    b: usize,
) -> Result<()> {
    let mut want: Vec<(&str, Vec<usize>)> = vec![("pmf", vec![chunk, 4, b])];
    if kind == ModelKind::Evidential {
        want.push(("log_evidence", vec![chunk, 4]));
    }
    for (i, (name, dims)) in want.iter().enumerate() {
        let fact = model
            .output_fact(i)
            .map_err(|e| bad(path, format!("output \"{name}\": {e}")))?;
        if fact.datum_type != f32::datum_type() {
            return Err(bad(
                path,
                format!(
                    "output \"{name}\" must be float32, is {:?}",
                    fact.datum_type
                ),
            ));
        }
        let got: Option<Vec<usize>> = fact.shape.as_concrete().map(|s| s.to_vec());
        if got.as_deref() != Some(dims.as_slice()) {
            let shown = got.map_or(format!("{:?}", fact.shape), |g| format!("{g:?}"));
            return Err(bad(
                path,
                format!(
                    "output \"{name}\" has shape {shown} for a batch of {chunk}, the contract's is {dims:?} ([N, 4{}])",
                    if dims.len() == 3 { ", B" } else { "" }
                ),
            ));
        }
    }
    Ok(())
}
