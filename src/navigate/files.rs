//! The navigation stage's files: the selected models (from `learning/runs.csv` and the model
//! files), the cached CVaR-map sets (`navigation/cvar_maps/<source>_mNNN.bin`) and where the
//! recordings go. Trials' own files are `navigate::trial`'s.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::model::load_model;
use crate::plan::CvarMap;
use crate::storage::{Container, CsvFile, Data};
use crate::train::{Method, Trained};

use super::domain::MapSet;
use crate::learn::{method_by_name, model_file, run_key, selected_points};
pub use crate::navigate::trial::Trial;
use crate::navigate::trial::slug;

/// A learned model chosen for navigation.
pub struct SelectedModel {
    /// Its run key (the model file's name).
    pub key: String,
    /// The network and its method.
    pub trained: Trained,
    /// Training-split normalisation.
    pub norm: (Vec<f32>, Vec<f32>),
}

/// The run chosen for each method from `learning/runs.csv`: the sweep point with the lowest
/// mean validation error over seeds (the tables' rule), and within it the seed with the lowest
/// validation error (the first on ties). Returns the run keys.
pub fn selected_runs(out: &Path) -> Result<BTreeMap<Method, String>> {
    let runs = CsvFile::read(&out.join("learning").join("runs.csv"))?;
    let cv = runs.col("val_error")?;
    let mut out = BTreeMap::new();
    for (name, rows) in selected_points(&runs)? {
        let Some(method) = method_by_name(&name) else {
            continue;
        };
        // The best-validated seed of the point, the first on ties.
        let mut best = (f64::INFINITY, rows[0]);
        for &i in &rows {
            let v = runs.num(&runs.rows[i][cv])?;
            if v < best.0 {
                best = (v, i);
            }
        }
        out.insert(method, run_key(&runs, &runs.rows[best.1])?);
    }
    Ok(out)
}

/// The model file of run `key` with its method and normalisation, checked against the
/// fingerprint of that training's files: its [`crate::learn::job_fingerprint`] of
/// the learning stage's `learn_fp`.
pub fn load_selected(out: &Path, key: &str, learn_fp: u64) -> Result<SelectedModel> {
    let fp = crate::learn::job_fingerprint(learn_fp, key);
    load_model_at(&model_file(out, key), key, fp)
}

/// Where the oracle of model key `key` is cached.
pub(super) fn oracle_path(out: &Path, key: &str) -> PathBuf {
    out.join("navigation")
        .join("oracle")
        .join(format!("{}.bin", slug(key)))
}

/// Writes the oracle `t` (trained with normalisation `norm`) at `path` under fingerprint `fp`.
pub(super) fn save_oracle(
    path: &Path,
    t: &Trained,
    norm: &(Vec<f32>, Vec<f32>),
    fp: u64,
) -> Result<()> {
    let meta = serde_json::json!({"method": t.method.name(), "norm_mean": norm.0, "norm_std": norm.1, "epochs": t.epochs, "val_error": t.best_val, "min_train_log_q": null});
    crate::model::save_model(path, &t.net, &t.net_config, meta, fp)
}

/// The model file at `path` (run key `key`) with its method and normalisation, checked
/// against the fingerprint `fp`.
pub(super) fn load_model_at(path: &Path, key: &str, fp: u64) -> Result<SelectedModel> {
    let path = path.to_path_buf();
    let (net, net_config, meta) = load_model(&path, Some(fp))?;
    let bad = |what: &str| Error::bad_input(&path, format!("model metadata lacks {what}"));
    let method = meta["method"]
        .as_str()
        .and_then(method_by_name)
        .ok_or_else(|| bad("a known method"))?;
    let floats = |k: &str| -> Result<Vec<f32>> {
        serde_json::from_value::<Vec<f32>>(meta[k].clone()).map_err(|_| bad(k))
    };
    let norm = (floats("norm_mean")?, floats("norm_std")?);
    if norm.0.len() != net_config.n_features || norm.1.len() != net_config.n_features {
        return Err(Error::bad_input(
            &path,
            "normalisation statistics do not match the network's input size",
        ));
    }
    // Plain networks have no density (stored as null).
    let min_train_log_q = match meta["min_train_log_q"].as_f64() {
        Some(v) => v,
        None if !method.evidential() => f64::NAN,
        None => return Err(bad("min_train_log_q")),
    };
    Ok(SelectedModel {
        key: key.to_string(),
        trained: Trained {
            method,
            net,
            net_config,
            epochs: meta["epochs"].as_u64().unwrap_or(0) as usize,
            best_val: meta["val_error"].as_f64().unwrap_or(f64::NAN),
            min_train_log_q,
            warmup_epochs: 0,
            warmup_log_n_median: f64::NAN,
            finetune_epochs: 0,
        },
        norm,
    })
}

pub(super) fn cvar_path(out: &Path, source: &str, map_id: usize) -> PathBuf {
    out.join("navigation")
        .join("cvar_maps")
        .join(format!("{}_m{map_id:03}.bin", slug(source)))
}

/// The CVaR-map file's layout version: 2 added the learned weights and the prior's values.
const MAPSET_FORMAT: u64 = 2;

pub(super) fn save_mapset(
    path: &Path,
    s: &MapSet,
    key: &str,
    alphas: &[f64],
    fp: u64,
) -> Result<()> {
    let m0 = &s.maps[0];
    let meta = serde_json::json!({"model": key, "format": MAPSET_FORMAT, "nx": m0.nx, "ny": m0.ny, "n_yaw": m0.n_yaw, "alphas": alphas});
    let mut c = Container::new("cvar-maps", fp, meta);
    let n = m0.nx * m0.ny * m0.n_yaw;
    for (i, m) in s.maps.iter().enumerate() {
        c.push(&format!("values_{i}"), n, 4, Data::F32(m.values.clone()));
        if !m.prior_values.is_empty() {
            c.push(
                &format!("prior_{i}"),
                n,
                4,
                Data::F32(m.prior_values.clone()),
            );
        }
    }
    c.push("ood", n, 1, Data::U8(m0.ood.clone()));
    if !m0.weight.is_empty() {
        c.push("weight", n, 4, Data::F32(m0.weight.clone()));
    }
    c.write(path)
}

pub(super) fn load_mapset(
    path: &Path,
    key: &str,
    n_alphas: usize,
    cell_m: f64,
    fp: u64,
) -> Result<MapSet> {
    let c = Container::read(path, "cvar-maps")?;
    if c.fingerprint != fp || c.meta["model"] != serde_json::json!(key) {
        return Err(Error::bad_input(
            path,
            "made by other settings or another model",
        ));
    }
    if c.meta["format"] != serde_json::json!(MAPSET_FORMAT) {
        return Err(Error::bad_input(path, "written by an older version"));
    }
    let dim = |k: &str| {
        c.meta[k]
            .as_u64()
            .map(|v| v as usize)
            .ok_or_else(|| Error::bad_input(path, format!("metadata lacks {k}")))
    };
    let (nx, ny, n_yaw) = (dim("nx")?, dim("ny")?, dim("n_yaw")?);
    let n = nx * ny * n_yaw;
    let ood = c.u8s("ood", Some(n), 1, path)?.to_vec();
    // The optional blocks: absent where the source has no evidence or no physics prior.
    let optional = |name: &str| -> Result<Vec<f32>> {
        Ok(match c.has(name) {
            true => c.f32s(name, Some(n), 4, path)?.to_vec(),
            false => Vec::new(),
        })
    };
    let weight = optional("weight")?;
    let maps = (0..n_alphas)
        .map(|i| {
            Ok(CvarMap {
                nx,
                ny,
                cell_m,
                n_yaw,
                values: c.f32s(&format!("values_{i}"), Some(n), 4, path)?.to_vec(),
                ood: ood.clone(),
                weight: weight.clone(),
                prior_values: optional(&format!("prior_{i}"))?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(MapSet { maps })
}

/// Where the recording of a trial goes.
pub fn recording_path(out: &Path, t: &Trial) -> PathBuf {
    out.join("navigation")
        .join("recordings")
        .join(format!("{}.rrd", t.key()))
}
