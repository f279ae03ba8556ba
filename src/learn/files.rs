//! The learning stage's files: each training's results (`learning/runs/<key>.bin`) and weights
//! (`learning/models/<key>.bin`), and the selection rule read from `learning/runs.csv`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::method::Schedule;
use crate::storage::{Container, CsvFile, Data};

use super::domain::*;

pub(super) fn run_path(out: &Path, job: &Job) -> PathBuf {
    out.join("learning")
        .join("runs")
        .join(format!("{}.bin", job.key()))
}

pub(super) fn model_path(out: &Path, job: &Job) -> PathBuf {
    model_file(out, &job.key())
}

pub(super) fn save_run(path: &Path, r: &RunResult, fingerprint: u64, n_test: usize) -> Result<()> {
    let mut meta =
        serde_json::json!({"key": r.job.key(), "epochs": r.epochs, "val_error": r.val_error});
    // NaN has no JSON form: a missing value is stored as null.
    for (k, v) in EvidenceStats::KEYS.iter().zip(r.evidence.values()) {
        meta[*k] = if v.is_finite() {
            serde_json::json!(v)
        } else {
            serde_json::Value::Null
        };
    }
    let mut c = Container::new("learning-run", fingerprint, meta);
    c.push("test_err", n_test, 4, Data::F32(r.test_err.clone()));
    if let Some(p) = &r.test_err_phys_if_ood {
        c.push("test_err_phys_if_ood", n_test, 4, Data::F32(p.clone()));
    }
    c.push("log_evidence", n_test, 1, Data::F32(r.log_evidence.clone()));
    c.push("coverage", 4, ALPHAS.len(), Data::F32(r.coverage.clone()));
    c.write(path)
}

/// Checks a finished training's model file: it loads (checksum, shapes) under this stage's
/// fingerprint and holds the job's method.
pub(super) fn verify_model(path: &Path, job: &Job, fingerprint: u64) -> Result<()> {
    let (_, _, meta) = crate::model::load_model(path, Some(fingerprint))?;
    if meta["method"] != serde_json::json!(job.method.name()) {
        return Err(Error::bad_input(path, "holds another method's model"));
    }
    Ok(())
}

pub(super) fn load_run(
    path: &Path,
    job: &Job,
    fingerprint: u64,
    n_test: usize,
) -> Result<RunResult> {
    let c = Container::read(path, "learning-run")?;
    if c.fingerprint != fingerprint || c.meta["key"] != serde_json::json!(job.key()) {
        return Err(Error::bad_input(
            path,
            "made by another scenario or sweep point",
        ));
    }
    let num = |k: &str| {
        c.meta[k]
            .as_f64()
            .ok_or_else(|| Error::bad_input(path, format!("metadata lacks {k}")))
    };
    let mut ev = [f64::NAN; 10];
    for (slot, k) in ev.iter_mut().zip(EvidenceStats::KEYS) {
        *slot = match &c.meta[k] {
            serde_json::Value::Null => f64::NAN,
            v => v
                .as_f64()
                .ok_or_else(|| Error::bad_input(path, format!("metadata lacks {k}")))?,
        };
    }
    if c.meta.get("train_log_n_median").is_none() {
        return Err(Error::bad_input(
            path,
            "made before the evidence was recorded",
        ));
    }
    Ok(RunResult {
        job: job.clone(),
        evidence: EvidenceStats::from_values(ev),
        epochs: num("epochs")? as usize,
        val_error: num("val_error")?,
        test_err: c.f32s("test_err", Some(n_test), 4, path)?.to_vec(),
        test_err_phys_if_ood: c
            .f32s("test_err_phys_if_ood", Some(n_test), 4, path)
            .ok()
            .map(|v| v.to_vec()),
        log_evidence: c.f32s("log_evidence", Some(n_test), 1, path)?.to_vec(),
        coverage: c.f32s("coverage", Some(4), ALPHAS.len(), path)?.to_vec(),
    })
}

/// A finished training, reused only when its run file and its model both verify under its
/// [`job_fingerprint`] of the stage's `stage_fp`.
pub(super) fn finished(out: &Path, job: &Job, stage_fp: u64, n_test: usize) -> Result<RunResult> {
    let fp = job_fingerprint(stage_fp, &job.key());
    load_run(&run_path(out, job), job, fp, n_test).and_then(|r| {
        verify_model(&model_path(out, job), job, fp)?;
        Ok(r)
    })
}

/// The tables' selection rule on `runs.csv`: for each method (by its name in the file), the
/// rows of its sweep point (lr, kappa, w_ent and, where `runs.csv` has it, the schedule) with
/// the lowest mean validation error over seeds, the first point in file order on ties. Rows are
/// indices into `runs.rows`, in file order.
/// Tables 1 and 2 and the navigation benchmark's model choice both use it.
pub fn selected_points(runs: &CsvFile) -> Result<BTreeMap<String, Vec<usize>>> {
    let (cm, cv) = (runs.col("method")?, runs.col("val_error")?);
    let mut point_cols = vec![cm, runs.col("lr")?, runs.col("kappa")?, runs.col("w_ent")?];
    point_cols.extend(runs.col("schedule").ok());
    // Points in order of first appearance, each with its rows.
    let mut points: Vec<(&[String], Vec<usize>)> = Vec::new();
    for (i, r) in runs.rows.iter().enumerate() {
        let same = |p: &[String]| point_cols.iter().all(|&c| p[c] == r[c]);
        match points.iter_mut().find(|(p, _)| same(p)) {
            Some((_, rows)) => rows.push(i),
            None => points.push((r, vec![i])),
        }
    }
    let mut best: BTreeMap<String, (f64, Vec<usize>)> = BTreeMap::new();
    for (p, rows) in points {
        let mut mean = 0.0;
        for &i in &rows {
            mean += runs.num(&runs.rows[i][cv])?;
        }
        mean /= rows.len() as f64;
        if best.get(&p[cm]).is_none_or(|(b, _)| mean < *b) {
            best.insert(p[cm].clone(), (mean, rows));
        }
    }
    Ok(best.into_iter().map(|(m, (_, rows))| (m, rows)).collect())
}

/// The job key of a row of `runs.csv` (as [`super::Job::key`]): its method, lr, kappa, w_ent
/// and seed cells, and the suffix of its schedule (none without a `schedule` column, the runs
/// made before schedules existed, which were all joint).
pub fn run_key(runs: &CsvFile, r: &[String]) -> Result<String> {
    let cell = |name: &str| runs.col(name).map(|c| r[c].as_str());
    let suffix = match runs.col("schedule") {
        Ok(c) => Schedule::parse(&r[c])
            .ok_or_else(|| Error::bad_input(&runs.path, format!("'{}' is not a schedule", r[c])))?
            .key_suffix(),
        Err(_) => "",
    };
    Ok(format!(
        "{}_lr{}_k{}_e{}_s{}{suffix}",
        cell("method")?,
        cell("lr")?,
        cell("kappa")?,
        cell("w_ent")?,
        cell("seed")?
    ))
}

/// Where the weights of a training are.
pub fn model_file(out: &Path, key: &str) -> PathBuf {
    out.join("learning")
        .join("models")
        .join(format!("{key}.bin"))
}
