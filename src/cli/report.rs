//! `pietra report`: every CSV of the run folder validated, then every figure, table and the
//! results page redrawn from them alone.

use std::path::Path;

use super::timings::machine;
use crate::config::Scenario;
use crate::dataset;
use crate::error::{Error, Result};
use crate::report;
use crate::storage::CsvFile;

/// The ID threshold recorded in `<out>/dataset/summary.csv`.
pub(super) fn tau_from_summary(out: &Path) -> Result<f64> {
    let summary = CsvFile::read(&out.join("dataset/summary.csv"))?;
    let col = summary.col("tau_unevenness_m")?;
    let row = summary
        .rows
        .first()
        .ok_or_else(|| Error::bad_input(&summary.path, "no rows"))?;
    summary.num(&row[col])
}

/// Validates the run folder's CSVs and redraws what they make.
pub(super) fn run_report(sc: &Scenario, out: &Path) -> Result<()> {
    // The calibration drive before the learning tables (the prior's fit counts its rows).
    let cal_dir = report::prior_report::calibration_dir(sc, out);
    let calibrated = (sc.arena.is_some() || sc.prior.needs_calibration())
        && cal_dir.join("vehicle_calibration.csv").exists();
    // Every CSV is checked before anything is redrawn.
    validate_csvs(sc, out, calibrated.then_some(cal_dir.as_path()))?;
    let mut done = redraw_learning(sc, out)?;
    if out.join("navigation/trials.csv").exists() {
        report::summary_from_csv(&out.join("navigation"), &sc.known_nav_methods())?;
        done.extend(["navigation/summary.csv", "navigation/navigation.png"]);
        if report::verti_bench_report::write_for(sc, &out.join("navigation"))? {
            done.push("navigation/verti_bench.csv");
        }
    }
    if calibrated {
        report::prior_report::calibration_figure_from_csv(&cal_dir)?;
        done.push(if sc.arena.is_some() {
            "arena/vehicle_calibration.png"
        } else {
            "dataset/vehicle_calibration.png"
        });
    }
    if out.join("arena/trials.csv").exists() {
        report::arena_report::summary_from_csv(&out.join("arena"), &sc.known_nav_methods())?;
        done.extend(["arena/summary.csv", "arena/arena.png"]);
    }
    if done.is_empty() {
        return Err(Error::bad_input(
            out,
            "nothing to report: no dataset/unevenness_hist.csv, learning/runs.csv or navigation/trials.csv (run `pietra run` first)",
        ));
    }
    report::results_page::write_results_page(sc, out, &machine())?;
    done.push("results.md");
    println!(
        "pietra report: redrew from the CSVs in {}: {}",
        out.display(),
        done.join(", ")
    );
    Ok(())
}

/// Every CSV of the run folder the report reads, checked (the calibration drive's in `cal_dir`
/// where the run has one).
fn validate_csvs(sc: &Scenario, out: &Path, cal_dir: Option<&Path>) -> Result<()> {
    if sc.import.is_none()
        && (out.join("dataset/unevenness_hist.csv").exists()
            || out.join("learning/runs.csv").exists())
    {
        report::validate::dataset_csvs(sc, &out.join("dataset"))?;
    }
    if let Some(dir) = cal_dir {
        report::validate::calibration_csvs(sc, dir)?;
    }
    if out.join("learning/runs.csv").exists() {
        let dir = out.join("learning");
        report::validate::runs_csv(sc, &dir)?;
        report::validate::priors_csv(sc, &dir)?;
        report::validate::external_csv(sc, &dir)?;
        report::validate::binned_csv(sc, &dir)?;
    }
    if out.join("navigation/trials.csv").exists() {
        report::validate::trials_csv(sc, &out.join("navigation"))?;
    }
    if out.join("arena/trials.csv").exists() {
        report::validate::arena_trials_csv(sc, &out.join("arena"))?;
    }
    report::validate::timings_csv(out)
}

/// The dataset's figure and the learning stage's tables and figures, redrawn; what was written.
fn redraw_learning(sc: &Scenario, out: &Path) -> Result<Vec<&'static str>> {
    let mut done = Vec::new();
    if out.join("dataset/unevenness_hist.csv").exists() {
        let tau = tau_from_summary(out)?;
        report::unevenness_figure_from_csv(&out.join("dataset"), tau)?;
        done.push("dataset/unevenness.png");
    }
    if !out.join("learning/runs.csv").exists() {
        return Ok(done);
    }
    let tau = if sc.import.is_some() {
        dataset::load_imported(sc)?.index.tau_unevenness_m
    } else {
        tau_from_summary(out)?
    };
    let dir = out.join("learning");
    report::tables_from_csv(&dir, sc.dataset.n_bins)?;
    report::evidence_from_csv(&dir, sc.dataset.n_bins)?;
    report::binned_figure_from_csv(&dir, tau)?;
    if sc.prior.fitted() {
        report::prior_report::prior_fit_figure_from_csv(&dir)?;
        done.push("learning/prior_fit.png");
    }
    done.extend([
        "learning/evidence.csv",
        "learning/table1.csv",
        "learning/table1.md",
        "learning/table2.csv",
        "learning/table2.md",
        "learning/binned.png",
    ]);
    Ok(done)
}
