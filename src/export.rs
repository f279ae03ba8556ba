//! Interchange with Python: `pietra export` writes the dataset as one `.npz` per split (numpy's
//! own format: a zip of `.npy` arrays, through `npyz` and `zip`), every selected model as
//! `.safetensors` (through `safetensors`) with a JSON sidecar, the selected models' test-split
//! PMFs, a PyTorch module that loads the weights with `load_state_dict`, and a README.
//!
//! The npz layout is also what a user's own dataset must follow to be trained on
//! (`[import] dataset`, read by `npz::read_npz` and checked by `dataset::import`).

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

pub use crate::npz::{NpyArray, NpyData, read_npz, write_npz};

/// The PyTorch module the export ships (`pietra_model.py`).
pub const PYTORCH_MODULE: &str = include_str!("../python/pietra_model.py");

/// What `pietra export` wrote.
#[derive(Debug, Clone)]
pub struct ExportSummary {
    /// The export folder.
    pub dir: PathBuf,
    /// Samples per split (train, val, test).
    pub samples: [usize; 3],
    /// The methods whose selected model was exported.
    pub models: Vec<String>,
}

/// The safetensors names of a network's parameters, in the model file's visit order, and
/// whether each is a linear layer's weight (stored transposed: PyTorch's `nn.Linear` keeps
/// `[out, in]`, burn `[in, out]`).
pub fn parameter_names(cfg: &crate::model::NetConfig) -> Vec<(String, bool)> {
    let mut names = Vec::new();
    let mut mlp = |prefix: &str, layers: usize| {
        for i in 0..layers {
            names.push((format!("{prefix}.layers.{i}.weight"), true));
            names.push((format!("{prefix}.layers.{i}.bias"), false));
        }
    };
    mlp("encoder", cfg.encoder_hidden.len() + 1);
    for k in 0..4 {
        mlp(&format!("decoders.{k}"), 2);
    }
    names.push(("flow.z0".into(), false));
    names.push(("flow.a".into(), false));
    names.push(("flow.b".into(), false));
    for i in 0..2 {
        names.push((format!("scaler.layers.{i}.weight"), true));
        names.push((format!("scaler.layers.{i}.bias"), false));
    }
    names
}

fn transpose(v: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0f32; v.len()];
    for r in 0..rows {
        for c in 0..cols {
            t[c * rows + r] = v[r * cols + c];
        }
    }
    t
}

/// A network's parameters (burn's visit order, as in the model file) and the training-split
/// normalisation as safetensors bytes, named for [`PYTORCH_MODULE`]'s `PietraNet`.
pub fn model_safetensors(
    net: &crate::model::EvidentialNet,
    cfg: &crate::model::NetConfig,
    norm: &(Vec<f32>, Vec<f32>),
    path: &Path,
) -> Result<Vec<u8>> {
    use safetensors::tensor::{Dtype, TensorView};
    let params = crate::model::parameters(net);
    let names = parameter_names(cfg);
    if names.len() != params.len() {
        return Err(Error::Internal(format!(
            "the network has {} parameters, the export names {}",
            params.len(),
            names.len()
        )));
    }
    let mut owned: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for ((name, linear_weight), (dims, v)) in names.into_iter().zip(params) {
        let (dims, v) = if linear_weight {
            (vec![dims[1], dims[0]], transpose(&v, dims[0], dims[1]))
        } else {
            (dims, v)
        };
        owned.push((name, dims, bytes_of(&v)));
    }
    owned.push(("norm_mean".into(), vec![norm.0.len()], bytes_of(&norm.0)));
    owned.push(("norm_std".into(), vec![norm.1.len()], bytes_of(&norm.1)));
    let views: Vec<(String, TensorView<'_>)> = owned
        .iter()
        .map(|(n, d, b)| {
            TensorView::new(Dtype::F32, d.clone(), b)
                .map(|t| (n.clone(), t))
                .map_err(|e| Error::Internal(format!("safetensors view {n}: {e}")))
        })
        .collect::<Result<_>>()?;
    let meta = std::collections::HashMap::from([("format".to_string(), "pt".to_string())]);
    safetensors::tensor::serialize(views, Some(meta))
        .map_err(|e| Error::write(path, std::io::Error::other(e.to_string())))
}

fn bytes_of(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// A network and its training-split normalisation (mean, std per feature).
pub type NetWithNorm = (crate::model::EvidentialNet, (Vec<f32>, Vec<f32>));

/// Reads a network exported by [`model_safetensors`] back (the inverse: names, shapes and the
/// transposition checked), with its normalisation.
pub fn read_model_safetensors(
    bytes: &[u8],
    cfg: &crate::model::NetConfig,
    path: &Path,
) -> Result<NetWithNorm> {
    use safetensors::tensor::{Dtype, SafeTensors};
    let st = SafeTensors::deserialize(bytes)
        .map_err(|e| Error::bad_input(path, format!("not a safetensors file: {e}")))?;
    let get = |name: &str| -> Result<(Vec<usize>, Vec<f32>)> {
        let t = st
            .tensor(name)
            .map_err(|_| Error::bad_input(path, format!("lacks tensor '{name}'")))?;
        if t.dtype() != Dtype::F32 {
            return Err(Error::bad_input(
                path,
                format!("tensor '{name}' is {:?}, not F32", t.dtype()),
            ));
        }
        let v = t
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        Ok((t.shape().to_vec(), v))
    };
    let mut values = Vec::new();
    for (name, linear_weight) in parameter_names(cfg) {
        let (dims, v) = get(&name)?;
        values.push(if linear_weight && dims.len() == 2 {
            (vec![dims[1], dims[0]], transpose(&v, dims[0], dims[1]))
        } else {
            (dims, v)
        });
    }
    let net = crate::model::from_parameters(cfg, values)
        .map_err(|e| Error::bad_input(path, format!("does not fit the network: {e}")))?;
    let norm = (get("norm_mean")?.1, get("norm_std")?.1);
    Ok((net, norm))
}

/// The README written into the export folder.
fn readme(sc: &crate::Scenario, samples: [usize; 3], models: &[String]) -> String {
    let example_model = models
        .iter()
        .find(|m| m.as_str() == "PIETRA")
        .or(models.first())
        .cloned()
        .unwrap_or_else(|| "PIETRA".into());
    format!(
        r#"# pietra export of scenario '{name}'

Made by `pietra export`; every array is what the harness trains and evaluates on.

- `dataset/train.npz`, `val.npz`, `test.npz` ({tr}, {va}, {te} samples): `features` float32
  `[n, C, H, W]` (C = elevation m, vegetation flag, vegetation height m; H rows along the heading
  from the rear, W columns across it from the left), `prior_inputs` float32 `[n, 18]`,
  `prior_pmf` float32 `[n, 4, B]` (the physics prior), `targets` float32 `[n, 4]` (psi1 linear
  traction, psi2 angular traction, psi3 |roll| rad, psi4 |pitch| rad), `mask` bool `[n, 4]`
  (target present), `unevenness` float32 `[n]` (m), `is_id` bool `[n]` (unevenness <= tau),
  `map_id` uint32, `trial` uint32, `t_s` float32 `[n]`, `pose` float32 `[n, 6]` (x, y, z m,
  roll, pitch, yaw rad). `dataset.json`: the layout, the prior inputs' names, the bins, tau.
- `models/<METHOD>.safetensors` (the model navigation uses: the selected sweep point's
  best-validated seed) with `models/<METHOD>.json` (sizes, prior, log budget, run key);
  `pietra_model.py`'s `PietraNet` loads it with `load_state_dict` (linear weights `[out, in]`).
- `predictions/<METHOD>.npz`: the harness's own test-split PMFs `pmf` `[n, 4, B]`, to check a
  port against.

From inside this folder (needs numpy, torch and safetensors):

```python
import json, numpy as np, torch
from safetensors.torch import load_file
from pietra_model import PietraNet

test = np.load("dataset/test.npz")
net = PietraNet(json.load(open("models/{m}.json")))
net.load_state_dict(load_file("models/{m}.safetensors"))
pmf = net(torch.from_numpy(test["features"][:5]), torch.from_numpy(test["prior_pmf"][:5]))
print(pmf[:, 0])  # linear-traction PMFs over 12 bins of [0, 1]
print(np.abs(pmf.detach().numpy() - np.load("predictions/{m}.npz")["pmf"][:5]).max())
```
"#,
        name = sc.scenario.name,
        tr = samples[0],
        va = samples[1],
        te = samples[2],
        m = example_model,
    )
}

/// Runs `pietra export` on the finished stages in `out`: the dataset always; the selected
/// models and their predictions when `learning/runs.csv` is there.
pub fn export(sc: &crate::Scenario, out: &Path) -> Result<ExportSummary> {
    use crate::bins::ParamBins;
    use crate::config::Split;
    use crate::dataset::Dataset;
    use crate::prior::PhysicsPrior;
    let d = if sc.import.is_some() {
        crate::dataset::load_imported(sc)?
    } else {
        Dataset::load(out, Some(sc.data_fingerprint()))?
    };
    let bins = ParamBins::from_config(&sc.dataset);
    let prior = crate::prior::fit_prior(sc, &d)?.prior;
    let phys = PhysicsPrior::new(&prior, bins);
    let data = crate::train::Prepared::new(&d, &bins, &phys);
    let dir = out.join("export");
    let mut samples = [0usize; 3];
    for (k, split) in Split::ALL.iter().enumerate() {
        let idx: Vec<usize> = (0..d.samples.len())
            .filter(|&i| d.split[i] == *split)
            .collect();
        samples[k] = idx.len();
        write_npz(
            &dir.join("dataset").join(format!("{}.npz", split.name())),
            &split_arrays(&d, &data, &idx),
        )?;
    }
    let desc = dataset_description(sc, &d, &bins, samples);
    write_json(&dir.join("dataset").join("dataset.json"), &desc)?;
    let mut models = Vec::new();
    if out.join("learning/runs.csv").exists() {
        let learn_fp = crate::learn::fingerprint_with(sc.scenario.seed, &sc.learning, &d, &prior);
        for (method, key) in crate::navigate::selected_runs(out)? {
            let sel = crate::navigate::load_selected(out, &key, learn_fp)?;
            export_model(&dir, method, &key, &sel, &prior, &data)?;
            models.push(method.name().to_string());
        }
    }
    crate::storage::write_atomic(&dir.join("pietra_model.py"), PYTORCH_MODULE.as_bytes())?;
    crate::storage::write_atomic(
        &dir.join("README.md"),
        readme(sc, samples, &models).as_bytes(),
    )?;
    Ok(ExportSummary {
        dir,
        samples,
        models,
    })
}

/// The arrays of one split's `.npz` (samples `idx` of `d`), in the order the file lists them.
fn split_arrays(
    d: &crate::dataset::Dataset,
    data: &crate::train::Prepared,
    idx: &[usize],
) -> Vec<(&'static str, NpyArray)> {
    use crate::dataset::{N_CHANNELS, N_PRIOR_INPUTS};
    let layout = &d.index.layout;
    let (c, h, w) = (N_CHANNELS, layout.n_long, layout.n_lat);
    let (f, b, s, n) = (layout.len(), data.n_bins, &d.samples, idx.len());
    let rows = |v: &[f32], width: usize| -> Vec<f32> {
        idx.iter()
            .flat_map(|&i| v[i * width..(i + 1) * width].iter().copied())
            .collect()
    };
    let mask = idx
        .iter()
        .flat_map(|&i| (0..4).map(move |k| s.mask[i] & (1 << k) != 0))
        .collect();
    let ids = |v: &[u32]| NpyData::U32(idx.iter().map(|&i| v[i]).collect());
    vec![
        (
            "features",
            NpyArray::f32(&[n, c, h, w], rows(&s.features, f)),
        ),
        (
            "prior_inputs",
            NpyArray::f32(&[n, N_PRIOR_INPUTS], rows(&s.prior, N_PRIOR_INPUTS)),
        ),
        (
            "prior_pmf",
            NpyArray::f32(&[n, 4, b], rows(&data.prior, 4 * b)),
        ),
        ("targets", NpyArray::f32(&[n, 4], rows(&s.targets, 4))),
        ("mask", NpyArray::new(&[n, 4], NpyData::Bool(mask))),
        ("unevenness", NpyArray::f32(&[n], rows(&s.unevenness, 1))),
        (
            "is_id",
            NpyArray::new(
                &[n],
                NpyData::Bool(idx.iter().map(|&i| d.is_id(i)).collect()),
            ),
        ),
        ("map_id", NpyArray::new(&[n], ids(&s.map))),
        ("trial", NpyArray::new(&[n], ids(&s.trial))),
        ("t_s", NpyArray::f32(&[n], rows(&s.t_s, 1))),
        ("pose", NpyArray::f32(&[n, 6], rows(&s.pose, 6))),
    ]
}

/// `dataset/dataset.json`: what the arrays hold, the bins, tau and the split sizes.
fn dataset_description(
    sc: &crate::Scenario,
    d: &crate::dataset::Dataset,
    bins: &crate::bins::ParamBins,
    samples: [usize; 3],
) -> serde_json::Value {
    use crate::dataset::N_CHANNELS;
    let layout = &d.index.layout;
    serde_json::json!({
        "scenario": sc.scenario.name,
        "data_fingerprint": format!("{:016x}", d.index.fingerprint),
        "features": {
            "shape": [N_CHANNELS, layout.n_long, layout.n_lat],
            "channels": ["elevation_m", "vegetation_flag", "vegetation_height_m"],
            "rows": "along the heading, from the rear",
            "columns": "across the heading, from the left",
            "layout": layout,
        },
        "prior_inputs": crate::dataset::PriorInputs::NAMES,
        "targets": ["psi1_linear_traction", "psi2_angular_traction", "psi3_abs_roll_rad", "psi4_abs_pitch_rad"],
        "bins": bins.0.iter().map(|x| serde_json::json!({"lo": x.lo, "hi": x.hi, "n": x.n})).collect::<Vec<_>>(),
        "tau_unevenness_m": d.index.tau_unevenness_m,
        "id_percentile": d.index.id_percentile,
        "samples": {"train": samples[0], "val": samples[1], "test": samples[2]},
    })
}

/// One selected model: `models/<method>.safetensors`, its `.json` side file and its test
/// predictions `predictions/<method>.npz`.
fn export_model(
    dir: &Path,
    method: crate::train::Method,
    key: &str,
    sel: &crate::navigate::SelectedModel,
    prior: &crate::config::PriorConfig,
    data: &crate::train::Prepared,
) -> Result<()> {
    let t = &sel.trained;
    let name = method.name();
    let b = data.n_bins;
    let st_path = dir.join("models").join(format!("{name}.safetensors"));
    let bytes = model_safetensors(&t.net, &t.net_config, &sel.norm, &st_path)?;
    crate::storage::write_atomic(&st_path, &bytes)?;
    let prior_kind = match method.prior() {
        crate::train::PriorKind::Physics => "physics",
        crate::train::PriorKind::Uniform => "uniform",
        crate::train::PriorKind::None => "none",
    };
    let side = serde_json::json!({
        "method": name,
        "key": key,
        "prior": prior_kind,
        "physics_prior": prior.values(),
        "prior_fit": prior.fit,
        "evidence_scales": method.evidential() && method.evidence_scales(),
        "n_prior": b,
        "log_budget": t.net_config.log_budget(),
        "min_train_log_q": if t.min_train_log_q.is_finite() { serde_json::json!(t.min_train_log_q) } else { serde_json::Value::Null },
        "net": t.net_config,
        "norm_mean": sel.norm.0,
        "norm_std": sel.norm.1,
        "tensors": parameter_names(&t.net_config).into_iter().map(|(n, _)| n).chain(["norm_mean".into(), "norm_std".into()]).collect::<Vec<_>>(),
    });
    write_json(&dir.join("models").join(format!("{name}.json")), &side)?;
    let p = crate::train::predict(t, data, &data.test);
    write_npz(
        &dir.join("predictions").join(format!("{name}.npz")),
        &[("pmf", NpyArray::f32(&[data.test.len(), 4, b], p.pmf))],
    )
}

fn write_json(path: &Path, v: &serde_json::Value) -> Result<()> {
    let mut text = serde_json::to_string_pretty(v).expect("JSON serialises");
    text.push('\n');
    crate::storage::write_atomic(path, text.as_bytes())
}
