//! The learning benchmark's files: `learning/runs.csv`, `priors.csv`, the user models' file,
//! `evidence.csv`, `binned.csv` + `binned.png`, `auroc.csv`, `calibration.csv`, Tables 1 and 2
//! through `tables`, and through `prior_report` the prior's fit.

use std::collections::BTreeMap;
use std::path::Path;

use super::figures::error_vs_unevenness;
use super::prior_report::{PRIOR_VALUE_COLUMNS, prior_cells, write_prior_errors, write_prior_fit};
use super::schema::{EXTERNAL_FILE, RUNS, names};
use super::table::{Table, f, mean_std};
use super::tables::{Row, row_learned, summary_lines, tables_from_csv};
use crate::config::ModelKind;
use crate::error::Result;
use crate::learn::{ALPHAS, EvidenceStats, LearnOutcome, RunResult, selected_points};
use crate::storage::CsvFile;
use crate::train::Method;

pub use crate::train::masked_error;
use crate::train::per_param;
/// AUROC of `score` separating ID (positive) from OOD samples (Mann-Whitney, ties count half).
pub fn auroc(score: &[f32], is_id: &[bool]) -> f64 {
    let mut idx: Vec<usize> = (0..score.len()).filter(|&i| score[i].is_finite()).collect();
    idx.sort_by(|&a, &b| score[a].total_cmp(&score[b]));
    let (mut rank_sum, mut n_pos) = (0.0f64, 0usize);
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && score[idx[j + 1]] == score[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            if is_id[k] {
                rank_sum += avg;
                n_pos += 1;
            }
        }
        i = j + 1;
    }
    let n_neg = idx.len() - n_pos;
    if n_pos == 0 || n_neg == 0 {
        return f64::NAN;
    }
    (rank_sum - n_pos as f64 * (n_pos as f64 + 1.0) / 2.0) / (n_pos as f64 * n_neg as f64)
}

/// Sum over the four parameters of the per-parameter mean error over the samples `keep`
/// selects (`errs` is `[n, 4]`, NaN where masked); NaN when nothing is selected.
fn sum_error(errs: &[f32], keep: impl Fn(usize) -> bool) -> f64 {
    let m = masked_error(errs, &keep);
    let present = (0..4)
        .filter(|&k| {
            errs.iter()
                .enumerate()
                .any(|(j, e)| j % 4 == k && e.is_finite() && keep(j / 4))
        })
        .count();
    m * present as f64
}

fn row_of(errs: &[&[f32]], is_id: &[bool]) -> Row {
    let pick = |sel: u8| -> (f64, f64) {
        let v: Vec<f64> = errs
            .iter()
            .map(|e| masked_error(e, |i| sel == 0 || (sel == 1) == is_id[i]))
            .collect();
        mean_std(&v)
    };
    [pick(0), pick(1), pick(2)]
}

/// `evidence.csv` from `runs.csv` alone (used by `learn` and by `report`): one row per
/// training with its median log evidences, validation error and whether it "learned"
/// (median validation ID log evidence >= ln(2 n_prior), n_prior = `n_bins`; NaN for the plain
/// networks, which have no evidence).
pub fn evidence_from_csv(dir: &Path, n_bins: usize) -> Result<()> {
    let runs = CsvFile::read(&dir.join("runs.csv"))?;
    let mut names = vec!["method", "lr", "kappa", "w_ent", "seed"];
    names.extend(&EvidenceStats::KEYS[..4]);
    names.extend(["val_error", "learned", "epochs"]);
    names.extend(&EvidenceStats::KEYS[4..]);
    names.push("schedule");
    let cols = names
        .iter()
        .filter(|&&n| n != "learned")
        .map(|n| runs.col(n))
        .collect::<Result<Vec<usize>>>()?;
    let mut t = Table::new(&names);
    for r in &runs.rows {
        let learned = match row_learned(&runs, r, n_bins)? {
            None => "nan".to_string(),
            Some(l) => u8::from(l).to_string(),
        };
        let mut cells: Vec<String> = cols.iter().map(|&c| r[c].clone()).collect();
        cells.insert(10, learned);
        t.row(cells);
    }
    t.write(&dir.join("evidence.csv"))
}

/// Redraws `binned.png` from `binned.csv` alone.
pub fn binned_figure_from_csv(dir: &Path, tau: f64) -> Result<()> {
    let p = dir.join("binned.csv");
    let b = CsvFile::read(&p)?;
    let (cm, clo, chi, cn, ce) = (
        b.col("method")?,
        b.col("u_lo_m")?,
        b.col("u_hi_m")?,
        b.col("n_samples")?,
        b.col("error_mean")?,
    );
    let mut curves: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for r in &b.rows {
        let (lo, hi, n, e) = (
            b.num(&r[clo])?,
            b.num(&r[chi])?,
            b.num(&r[cn])?,
            b.num(&r[ce])?,
        );
        if curves.last().is_none_or(|(m, _)| *m != r[cm]) {
            curves.push((r[cm].clone(), Vec::new()));
        }
        if n > 0.0 && e.is_finite() {
            curves
                .last_mut()
                .expect("pushed above")
                .1
                .push(((lo + hi) / 2.0, e));
        }
    }
    error_vs_unevenness(&dir.join("binned.png"), &curves, tau)
}

/// Writes every table and figure of the learning stage into `<out>/learning/`.
pub fn write_learning_report(out: &Path, o: &LearnOutcome) -> Result<String> {
    let dir = out.join("learning");
    write_runs_csv(&dir, o)?;
    write_priors_csv(&dir, o)?;
    write_external_csv(&dir, o)?;
    let (t1, t2) = tables_from_csv(&dir, o.n_bins)?;
    evidence_from_csv(&dir, o.n_bins)?;
    let selected = selected_runs(&dir, &o.runs)?;
    write_binned(&dir, o, &selected)?;
    write_auroc_and_calibration(&dir, o, &selected)?;
    Ok(summary_lines(&t1, &t2) + &selected_lines(&selected))
}

/// The console's lines of each method's selected point: its settings and, for an evidential
/// method, its schedule.
fn selected_lines(selected: &BTreeMap<Method, Vec<&RunResult>>) -> String {
    let mut s = String::from("  selected points (lowest mean validation EMD2 over seeds):\n");
    for (m, rs) in selected {
        let j = &rs[0].job;
        let schedule = if m.evidential() {
            j.schedule.name()
        } else {
            "-"
        };
        s.push_str(&format!(
            "    {:<14} lr {:e}   kappa {}   w_ent {:e}   schedule {schedule}\n",
            m.name(),
            j.lr,
            j.kappa,
            j.w_ent
        ));
    }
    s
}

/// The error columns `priors.csv` and `external.csv` share: the method, its test errors (mean
/// and sum of 4, overall / ID / OOD) and each parameter's, as [`error_cells`] writes them.
const ERROR_COLUMNS: [&str; 11] = [
    "method",
    "overall",
    "id",
    "ood",
    "overall_sum",
    "id_sum",
    "ood_sum",
    "psi1",
    "psi2",
    "psi3",
    "psi4",
];

/// `a` then `b`, at compile time (`N` = `A + B`, checked).
const fn concat<const A: usize, const B: usize, const N: usize>(
    a: [&'static str; A],
    b: [&'static str; B],
) -> [&'static str; N] {
    assert!(A + B == N, "column list lengths");
    let mut out = [""; N];
    let mut i = 0;
    while i < A {
        out[i] = a[i];
        i += 1;
    }
    while i < N {
        out[i] = b[i - A];
        i += 1;
    }
    out
}

/// `priors.csv`'s columns: the priors' test errors ([`ERROR_COLUMNS`]) and the physics prior's
/// numbers ([`PRIOR_VALUE_COLUMNS`]).
pub const PRIORS_COLUMNS: [&str; 15] = concat(ERROR_COLUMNS, PRIOR_VALUE_COLUMNS);
/// `binned.csv`'s columns.
pub const BINNED_COLUMNS: [&str; 7] = [
    "method",
    "bin",
    "u_lo_m",
    "u_hi_m",
    "n_samples",
    "error_mean",
    "error_std",
];

/// `runs.csv`: one row per training.
fn write_runs_csv(dir: &Path, o: &LearnOutcome) -> Result<()> {
    let is_id = &o.test_is_id;
    let mut runs_t = Table::new(&names(&RUNS));
    for r in &o.runs {
        let row = row_of(&[&r.test_err], is_id);
        let mut v = vec![
            r.job.method.name().to_string(),
            format!("{:e}", r.job.lr),
            format!("{}", r.job.kappa),
            format!("{:e}", r.job.w_ent),
            r.job.seed.to_string(),
            r.epochs.to_string(),
            f(r.val_error, 5),
        ];
        v.extend([f(row[0].0, 5), f(row[1].0, 5), f(row[2].0, 5)]);
        v.extend(per_param(&r.test_err).map(|x| f(x, 5)));
        v.push(f(auroc(&r.log_evidence, is_id), 4));
        match &r.test_err_phys_if_ood {
            Some(p) => {
                let pr = row_of(&[p], is_id);
                v.extend([f(pr[0].0, 5), f(pr[1].0, 5), f(pr[2].0, 5)]);
            }
            None => v.extend(["nan".to_string(), "nan".to_string(), "nan".to_string()]),
        }
        let e = &r.test_err;
        v.extend([
            f(sum_error(e, |_| true), 5),
            f(sum_error(e, |i| is_id[i]), 5),
            f(sum_error(e, |i| !is_id[i]), 5),
        ]);
        // Epoch counts as integers, errors to 5 decimals (as val_error), log evidences to 4.
        v.extend(
            r.evidence
                .values()
                .iter()
                .zip(EvidenceStats::KEYS)
                .map(|(&x, k)| {
                    if k.ends_with("epochs") {
                        format!("{x:.0}")
                    } else if k.ends_with("error") {
                        f(x, 5)
                    } else {
                        f(x, 4)
                    }
                }),
        );
        v.push(r.job.schedule.name().to_string());
        runs_t.row(v);
    }
    runs_t.write(&dir.join("runs.csv"))?;
    Ok(())
}

/// The cells of one evaluation's row in `priors.csv` and `external.csv`: its name, its test
/// errors (mean of 4 overall / ID / OOD, their sums, per parameter), five decimals.
fn error_cells(name: &str, e: &[f32], is_id: &[bool]) -> Vec<String> {
    let r = row_of(&[e], is_id);
    let mut cells = vec![name.to_string(), f(r[0].0, 5), f(r[1].0, 5), f(r[2].0, 5)];
    cells.extend([
        f(sum_error(e, |_| true), 5),
        f(sum_error(e, |i| is_id[i]), 5),
        f(sum_error(e, |i| !is_id[i]), 5),
    ]);
    cells.extend(per_param(e).map(|x| f(x, 5)));
    cells
}

/// `priors.csv` (with the physics prior's numbers), `prior_fit.csv` + figure and
/// `prior_errors.csv`.
fn write_priors_csv(dir: &Path, o: &LearnOutcome) -> Result<()> {
    let is_id = &o.test_is_id;
    let mut priors = Table::new(&PRIORS_COLUMNS);
    for (name, e) in [
        ("Physics prior", &o.physics_err),
        ("Uniform prior", &o.uniform_err),
    ] {
        let mut cells = error_cells(name, e, is_id);
        // The physics prior's numbers (the fitted ones where fitted); the uniform has none.
        if name == "Physics prior" {
            cells.extend(prior_cells(&o.prior_fit.prior));
        } else {
            cells.extend(std::iter::repeat_n("nan".to_string(), 4));
        }
        priors.row(cells);
    }
    priors.write(&dir.join("priors.csv"))?;
    write_prior_fit(dir, &o.prior_fit)?;
    write_prior_errors(dir, &o.prior_errors)?;
    Ok(())
}

/// `external.csv`'s columns: `priors.csv`'s errors ([`ERROR_COLUMNS`]), then what identifies
/// the model.
pub const EXTERNAL_COLUMNS: [&str; 15] = concat(
    ERROR_COLUMNS,
    ["kind", "onnx_fnv1a64", "val_error", "val_log_n_median"],
);
/// `external.csv`: one row per user model; without `[[models]]` no file (an earlier one is
/// removed, so the tables never show a model the scenario no longer has).
fn write_external_csv(dir: &Path, o: &LearnOutcome) -> Result<()> {
    let path = dir.join(EXTERNAL_FILE);
    if o.external.is_empty() {
        if path.exists() {
            std::fs::remove_file(&path).map_err(|e| crate::error::Error::write(&path, e))?;
        }
        return Ok(());
    }
    let is_id = &o.test_is_id;
    let mut t = Table::new(&EXTERNAL_COLUMNS);
    for x in &o.external {
        let e = &x.test_err;
        let mut cells = error_cells(&x.name, e, is_id);
        cells.extend([
            x.kind.name().to_string(),
            format!("{:016x}", x.checksum),
            f(x.val_error, 5),
            f(x.val_log_n_median, 4),
        ]);
        t.row(cells);
    }
    t.write(&path)
}

/// Each method's runs at its selected sweep point, by the tables' rule
/// ([`crate::learn::selected_points`] on `dir/runs.csv`, whose rows are `runs` in
/// order): the figures, AUROC and calibration show the point Tables 1 and 2 and the navigation
/// benchmark use, ties and the CSV's rounding of the validation error included.
fn selected_runs<'a>(
    dir: &Path,
    runs: &'a [RunResult],
) -> Result<BTreeMap<Method, Vec<&'a RunResult>>> {
    let csv = CsvFile::read(&dir.join("runs.csv"))?;
    if csv.rows.len() != runs.len() {
        return Err(crate::error::Error::Internal(format!(
            "{} has {} rows for {} trainings",
            csv.path.display(),
            csv.rows.len(),
            runs.len()
        )));
    }
    let mut selected = BTreeMap::new();
    for (name, rows) in selected_points(&csv)? {
        if let Some(m) = Method::parse(&name) {
            selected.insert(m, rows.iter().map(|&i| &runs[i]).collect());
        }
    }
    Ok(selected)
}

/// `binned.csv` and `binned.png`: the paper's error-vs-unevenness figure.
fn write_binned(
    dir: &Path,
    o: &LearnOutcome,
    selected: &BTreeMap<Method, Vec<&RunResult>>,
) -> Result<()> {
    let is_id = &o.test_is_id;
    // Error binned by unevenness (the paper's error-vs-unevenness figure).
    let (lo, hi) = o
        .test_unevenness
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &u| (a.min(u), b.max(u)));
    let nb = 10usize;
    let width = ((hi - lo) / nb as f32).max(1e-9);
    let bin_of = |i: usize| (((o.test_unevenness[i] - lo) / width) as usize).min(nb - 1);
    let mut series: Vec<(String, Vec<&[f32]>)> = selected
        .iter()
        .map(|(m, rs)| {
            (
                m.name().to_string(),
                rs.iter().map(|r| r.test_err.as_slice()).collect(),
            )
        })
        .collect();
    for e in &o.external {
        series.push((e.name.clone(), vec![&e.test_err]));
    }
    series.push(("Physics prior".into(), vec![&o.physics_err]));
    series.push(("Uniform prior".into(), vec![&o.uniform_err]));
    let mut binned = Table::new(&BINNED_COLUMNS);
    for (name, errs) in &series {
        for k in 0..nb {
            let n = (0..is_id.len()).filter(|&i| bin_of(i) == k).count();
            let v: Vec<f64> = errs
                .iter()
                .map(|e| masked_error(e, |i| bin_of(i) == k))
                .collect();
            let (m, s) = mean_std(&v);
            let (a, b) = (lo + k as f32 * width, lo + (k + 1) as f32 * width);
            binned.row(vec![
                name.clone(),
                k.to_string(),
                f(a as f64, 5),
                f(b as f64, 5),
                n.to_string(),
                f(m, 5),
                f(s, 5),
            ]);
        }
    }
    binned.write(&dir.join("binned.csv"))?;
    binned_figure_from_csv(dir, o.tau)?;
    Ok(())
}

/// `auroc.csv` and `calibration.csv` of the selected runs.
fn write_auroc_and_calibration(
    dir: &Path,
    o: &LearnOutcome,
    selected: &BTreeMap<Method, Vec<&RunResult>>,
) -> Result<()> {
    let is_id = &o.test_is_id;
    let mut au = Table::new(&["method", "auroc_mean", "auroc_std", "n_seeds"]);
    let mut cal = Table::new(&["method", "param", "alpha", "coverage_mean", "coverage_std"]);
    for (m, rs) in selected {
        if m.evidential() {
            let v: Vec<f64> = rs.iter().map(|r| auroc(&r.log_evidence, is_id)).collect();
            let (a, s) = mean_std(&v);
            au.row(vec![
                m.name().into(),
                f(a, 4),
                f(s, 4),
                rs.len().to_string(),
            ]);
        }
        for k in 0..4 {
            for (j, alpha) in ALPHAS.iter().enumerate() {
                let v: Vec<f64> = rs
                    .iter()
                    .map(|r| r.coverage[k * ALPHAS.len() + j] as f64)
                    .collect();
                let (c, s) = mean_std(&v);
                cal.row(vec![
                    m.name().into(),
                    format!("psi{}", k + 1),
                    format!("{alpha:.1}"),
                    f(c, 4),
                    f(s, 4),
                ]);
            }
        }
    }
    for e in &o.external {
        if e.kind == ModelKind::Evidential {
            let a = auroc(&e.log_evidence, is_id);
            au.row(vec![e.name.clone(), f(a, 4), f(0.0, 4), "1".into()]);
        }
        for k in 0..4 {
            for (j, alpha) in ALPHAS.iter().enumerate() {
                cal.row(vec![
                    e.name.clone(),
                    format!("psi{}", k + 1),
                    format!("{alpha:.1}"),
                    f(e.coverage[k * ALPHAS.len() + j] as f64, 4),
                    f(0.0, 4),
                ]);
            }
        }
    }
    au.write(&dir.join("auroc.csv"))?;
    cal.write(&dir.join("calibration.csv"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::Job;
    use crate::method::Schedule;

    fn run(lr: f64, seed: usize, val_error: f64) -> RunResult {
        let nan = f64::NAN;
        RunResult {
            job: Job {
                method: Method::AblationPp,
                lr,
                kappa: 0.0,
                w_ent: 1e-3,
                seed,
                schedule: Schedule::Joint,
            },
            epochs: 18,
            val_error,
            test_err: Vec::new(),
            test_err_phys_if_ood: None,
            log_evidence: Vec::new(),
            coverage: Vec::new(),
            evidence: EvidenceStats {
                train_log_n_median: nan,
                val_id_log_n_median: nan,
                test_id_log_n_median: nan,
                test_ood_log_n_median: nan,
                warmup_epochs: 3,
                warmup_log_n_median: nan,
                log_budget_offset: 0.0,
                finetune_epochs: 0,
                head_val_error: nan,
                prior_val_error: nan,
            },
        }
    }

    #[test]
    fn the_figures_select_the_tables_point_on_a_tie_of_the_csv() {
        // Two PP points whose seeds all sit at the prior: equal in runs.csv (5 decimals), the
        // later one lower in the last digits. The tables take the first in the file (lr 1e-3);
        // so must the figures, AUROC and calibration.
        let runs = vec![
            run(1e-3, 0, 0.222_270_1),
            run(1e-3, 1, 0.222_270_1),
            run(1e-5, 0, 0.222_269_9),
            run(1e-5, 1, 0.222_269_9),
        ];
        let t = tempfile::tempdir().unwrap();
        std::fs::write(
            t.path().join("runs.csv"),
            "method,lr,kappa,w_ent,seed,val_error\nPP,1e-3,0,1e-3,0,0.22227\nPP,1e-3,0,1e-3,1,0.22227\nPP,1e-5,0,1e-3,0,0.22227\nPP,1e-5,0,1e-3,1,0.22227\n",
        )
        .unwrap();
        let sel = selected_runs(t.path(), &runs).unwrap();
        let lrs: Vec<f64> = sel[&Method::AblationPp].iter().map(|r| r.job.lr).collect();
        assert_eq!(lrs, vec![1e-3, 1e-3]);
        // A runs.csv that is not these trainings' is refused.
        assert!(selected_runs(t.path(), &runs[..3]).is_err());
    }
}
