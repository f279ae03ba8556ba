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

/// A run's `pmf` rows and, for an evidential model, its `log_evidence` rows.
type Outputs = (Vec<f32>, Option<Vec<f32>>);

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

/// The largest fixed batch a model may declare (rows per run).
pub const MAX_BATCH: usize = 65_536;

/// The largest tensor a model's shapes may imply, in bytes (checked before it is optimised,
/// so that a declared shape never becomes an allocation that aborts the process).
pub const MAX_TENSOR_BYTES: usize = 1 << 30;

/// Rows of the synthetic batch every model runs when it is loaded.
const PROBE_ROWS: usize = 8;

/// Largest difference of a row's `pmf` values (and relative difference of its `log_evidence`)
/// between two runs with other neighbours before the model counts as batch-dependent.
const ROW_TOLERANCE: f32 = 1e-4;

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
        Some(n) if n > MAX_BATCH as i64 => {
            return Err(bad(
                path,
                format!(
                    "input \"features\" has a fixed batch of {n} rows: at most {MAX_BATCH} (or a symbolic batch)"
                ),
            ));
        }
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
        let cannot_run = |e: TractError| {
            bad(
                path,
                format!("cannot run on input \"features\" {shape:?}: {e:#}"),
            )
        };
        let typed = model
            .with_input_fact(0, f32::fact(&shape).into())
            .and_then(|m| m.into_typed())
            .map_err(cannot_run)?;
        check_tensor_sizes(path, &typed)?;
        let model = typed.into_optimized().map_err(cannot_run)?;
        check_output_facts(path, &model, kind, chunk, s.n_bins)?;
        let plan = model
            .into_runnable()
            .map_err(|e| bad(path, format!("cannot be planned: {e:#}")))?;
        let model = UserModel {
            path: path.to_path_buf(),
            kind,
            plan,
            chunk,
            input_dims,
            shape: s,
        };
        model.probe()?;
        Ok(model)
    }

    /// Runs a synthetic batch (values in [0, 1) from a fixed stream) through the model, twice:
    /// its outputs must pass the contract's checks, and each row's must not move when its
    /// neighbours and the padding change (rows reversed, padding of other values), since the
    /// benchmark pads the last chunk and a row's prediction may depend on that row alone.
    fn probe(&self) -> Result<()> {
        use rand::{RngExt, SeedableRng};
        let f = self.shape.len();
        let rows = PROBE_ROWS.min(self.chunk);
        let mut rng = crate::rng::Rng::seed_from_u64(PROBE_ROWS as u64);
        let x: Vec<f32> = (0..self.chunk * f).map(|_| rng.random()).collect();
        let mut first = x[..rows * f].to_vec();
        first.resize(self.chunk * f, 0.0);
        let a = self.run_padded(first, rows)?;
        let synthetic = |r: usize| format!("synthetic sample {r} (the batch run on loading)");
        self.check_chunk(&a.0, a.1.as_deref(), &synthetic)?;
        if rows < 2 {
            return Ok(());
        }
        let (real, padding) = x.split_at(rows * f);
        let reversed: Vec<f32> = real
            .chunks(f)
            .rev()
            .flatten()
            .chain(padding)
            .copied()
            .collect();
        let b = self.run_padded(reversed, rows)?;
        self.compare_rows(&a, &b, rows)
    }

    /// Refuses the model when row `r` of run `a` differs from row `rows - 1 - r` of run `b`.
    fn compare_rows(&self, a: &Outputs, b: &Outputs, rows: usize) -> Result<()> {
        let w = 4 * self.shape.n_bins;
        for r in 0..rows {
            let s = rows - 1 - r;
            let (pa, pb) = (&a.0[r * w..(r + 1) * w], &b.0[s * w..(s + 1) * w]);
            let pmf_moved = pa
                .iter()
                .zip(pb)
                .find(|(u, v)| (*u - *v).abs() > ROW_TOLERANCE)
                .map(|(u, v)| format!("\"pmf\" {u} became {v}"));
            let ev_moved = a.1.as_ref().zip(b.1.as_ref()).and_then(|(la, lb)| {
                la[r * 4..(r + 1) * 4]
                    .iter()
                    .zip(&lb[s * 4..(s + 1) * 4])
                    .find(|(u, v)| (*u - *v).abs() > ROW_TOLERANCE * u.abs().max(1.0))
                    .map(|(u, v)| format!("\"log_evidence\" {u} became {v}"))
            });
            if let Some(what) = pmf_moved.or(ev_moved) {
                return Err(bad(
                    &self.path,
                    format!(
                        "gives a row other outputs beside other rows (synthetic sample {r}: {what}): a row's outputs must depend on that row alone, not on the batch"
                    ),
                ));
            }
        }
        Ok(())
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
                self.check_chunk(&pmf, log_n.as_deref(), &|r| format!("sample {}", start + r))?;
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
    fn run_chunk(&self, x: &[f32]) -> Result<Outputs> {
        let rows = x.len() / self.shape.len();
        let mut padded = x.to_vec();
        padded.resize(self.chunk * self.shape.len(), 0.0);
        self.run_padded(padded, rows)
    }

    /// One run over a whole chunk `padded` (`[chunk, F]`): the outputs of its first `rows` rows.
    fn run_padded(&self, padded: Vec<f32>, rows: usize) -> Result<Outputs> {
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

    /// The contract's checks of one chunk's outputs (`sample` names its row `r`).
    fn check_chunk(
        &self,
        pmf: &[f32],
        log_n: Option<&[f32]>,
        sample: &dyn Fn(usize) -> String,
    ) -> Result<()> {
        let b = self.shape.n_bins;
        for (r, row) in pmf.chunks(b).enumerate() {
            let (i, k) = (sample(r / 4), r % 4);
            if let Some(v) = row.iter().find(|v| !v.is_finite() || **v < 0.0) {
                return Err(bad(
                    &self.path,
                    format!(
                        "output \"pmf\" of {i}, parameter {k} holds {v}: every value must be finite and >= 0"
                    ),
                ));
            }
            let sum: f32 = row.iter().sum();
            if (sum - 1.0).abs() > SUM_TOLERANCE {
                return Err(bad(
                    &self.path,
                    format!(
                        "output \"pmf\" of {i}, parameter {k} sums to {sum}, not 1 (within {SUM_TOLERANCE})"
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
                    "output \"log_evidence\" of {}, parameter {} is {}: it must be finite",
                    sample(j / 4),
                    j % 4,
                    l[j]
                ),
            ));
        }
        Ok(())
    }
}

/// Refuses a model one of whose tensors, as its shapes declare them for the run's batch,
/// would hold more than [`MAX_TENSOR_BYTES`].
fn check_tensor_sizes(path: &Path, model: &TypedModel) -> Result<()> {
    for node in model.nodes() {
        for o in &node.outputs {
            let Some(dims) = o.fact.shape.as_concrete() else {
                continue;
            };
            let bytes = dims
                .iter()
                .try_fold(o.fact.datum_type.size_of(), |a, &d| a.checked_mul(d));
            if bytes.is_none_or(|b| b > MAX_TENSOR_BYTES) {
                return Err(bad(
                    path,
                    format!(
                        "node \"{}\" would make a tensor of shape {dims:?} ({}), more than {} GiB",
                        node.name,
                        bytes.map_or("over 2^64 bytes".into(), |b| format!("{b} bytes")),
                        MAX_TENSOR_BYTES >> 30
                    ),
                ));
            }
        }
    }
    Ok(())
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
