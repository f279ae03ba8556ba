//! The prior's CSVs: its error per split (`prior_errors.csv`) and its fit (`prior_fit.csv`),
//! checked against the rows it was fitted to.

use super::*;
use crate::config::{Scenario, Split};
use crate::error::{Error, Result};
use crate::prior::Limit;
use crate::report::prior_report::{
    PRIOR_ERRORS_COLUMNS, PRIOR_FIT_COLUMNS, PRIOR_VALUE_COLUMNS, prior_cells,
};
use crate::storage::CsvFile;
use std::path::Path;

/// `learning/prior_errors.csv`: every (prior, split, subset) once (the scenario's limits, and
/// the fitted ones where fitted), each row with its prior's values (`expect`: the physics
/// prior `priors.csv` has), `all` = `id` + `ood` samples, the errors `nan` only without samples.
pub fn prior_errors_csv(
    sc: &Scenario,
    dir: &Path,
    expect: &crate::config::PriorConfig,
) -> Result<()> {
    let csv = CsvFile::read(&dir.join("prior_errors.csv"))?;
    let priors: &[&str] = if sc.prior.fit == "validated" && sc.arena.is_none() {
        &[
            "scenario",
            "fitted",
            "candidate_train",
            "candidate_calibration",
        ]
    } else if sc.prior.fitted() {
        &["scenario", "fitted"]
    } else {
        &["scenario"]
    };
    let splits: Vec<&str> = Split::ALL.iter().map(|s| s.name()).collect();
    let (e, v) = (|| num_or_nan(0.0, f64::MAX), || num(0.0, f64::MAX));
    let kinds = [
        one_of(priors),
        one_of(&splits),
        one_of(&crate::prior::fit::SUBSETS),
        int(0.0, f64::MAX),
        v(),
        v(),
        v(),
        v(),
        e(),
        e(),
        e(),
        e(),
        e(),
    ];
    check_columns(&csv, &named(PRIOR_ERRORS_COLUMNS, kinds))?;
    let col = |n: &str| csv.col(n);
    let (cp, cs, cu, cn) = (
        col("prior")?,
        col("split")?,
        col("subset")?,
        col("n_samples")?,
    );
    let key = |r: &Vec<String>| format!("{}/{}/{}", r[cp], r[cs], r[cu]);
    let keys: Vec<String> = csv.rows.iter().map(key).collect();
    let mut want = Vec::new();
    for p in priors {
        for s in &splits {
            want.extend(crate::prior::fit::SUBSETS.map(|u| format!("{p}/{s}/{u}")));
        }
    }
    check_complete(&csv, &keys, &want, "row")?;
    for r in 0..csv.rows.len() {
        // A validated fit's candidates carry their own limits (`prior_source.csv`).
        let values = match csv.rows[r][cp].as_str() {
            "scenario" => prior_cells(&sc.prior),
            "fitted" => prior_cells(expect),
            _ => Vec::new(),
        };
        for (c, want) in PRIOR_VALUE_COLUMNS.iter().zip(values) {
            let got = csv.num(&csv.rows[r][col(c)?])?;
            if got.to_string() != want {
                let p = &csv.rows[r][cp];
                return Err(at(
                    &csv,
                    r,
                    c,
                    format!("{got}, but the {p} limits have {want}"),
                ));
            }
        }
        check_prior_error_counts(&csv, r, &keys, (cp, cs, cu, cn))?;
        check_mean_of_psi(&csv, r)?;
    }
    Ok(())
}

/// Row `r` of `prior_errors.csv` (rows keyed `prior/split/subset` in `keys`): an `all` row
/// counts its split's ID + OOD samples, the same for both priors; a row without samples has
/// `nan` errors.
fn check_prior_error_counts(
    csv: &CsvFile,
    r: usize,
    keys: &[String],
    (cp, cs, cu, cn): (usize, usize, usize, usize),
) -> Result<()> {
    let n_of = |k: &str| -> Result<f64> {
        let i = keys.iter().position(|x| x == k).unwrap_or(0);
        csv.num(&csv.rows[i][cn])
    };
    let row = &csv.rows[r];
    let n = csv.num(&row[cn])?;
    if row[cu] == "all" {
        let (p, s) = (&row[cp], &row[cs]);
        let parts = n_of(&format!("{p}/{s}/id"))? + n_of(&format!("{p}/{s}/ood"))?;
        if n != parts || n != n_of(&format!("scenario/{s}/all"))? {
            return Err(at(
                csv,
                r,
                "n_samples",
                format!(
                    "{n} is not its split's ID + OOD samples ({parts}), nor the same for both priors"
                ),
            ));
        }
    }
    for k in ["psi1", "psi2", "psi3", "psi4", "mean"] {
        let v = &row[csv.col(k)?];
        if n == 0.0 && v != "nan" {
            return Err(at(
                csv,
                r,
                k,
                format!("{v} for a subset without samples (must be nan)"),
            ));
        }
    }
    Ok(())
}

/// Row `r`'s `mean` is the mean of its finite `psi1..psi4` (`nan` when none is), to the
/// written precision.
fn check_mean_of_psi(csv: &CsvFile, r: usize) -> Result<()> {
    let row = &csv.rows[r];
    let psi = ["psi1", "psi2", "psi3", "psi4"]
        .iter()
        .map(|k| csv.num(&row[csv.col(k)?]))
        .collect::<Result<Vec<f64>>>()?;
    let finite: Vec<f64> = psi.into_iter().filter(|x| x.is_finite()).collect();
    let want = finite.iter().sum::<f64>() / finite.len() as f64;
    let got = csv.num(&row[csv.col("mean")?])?;
    let same = if finite.is_empty() {
        got.is_nan()
    } else {
        (got - want).abs() <= 2e-5
    };
    if !same {
        return Err(at(
            csv,
            r,
            "mean",
            format!("{got} is not the mean of its psi columns ({want:.5})"),
        ));
    }
    Ok(())
}

/// `learning/prior_fit.csv`: for each limit the scenario fits, its grid in order, one row
/// selected, and that row's mean EMD2 the lowest of its curve. Returns the selected values.
pub fn prior_fit_csv(sc: &Scenario, dir: &Path) -> Result<Vec<(Limit, f64)>> {
    let csv = CsvFile::read(&dir.join("prior_fit.csv"))?;
    let mut limits = vec![Limit::SlopeLinear, Limit::SlopeAngular];
    if sc.arena.is_some() {
        limits.push(Limit::VegHeight);
    }
    let keys: Vec<&str> = limits.iter().map(|l| l.key()).collect();
    check_columns(
        &csv,
        &named(
            PRIOR_FIT_COLUMNS,
            [
                one_of(&keys),
                num(0.0, f64::MAX),
                num(0.0, f64::MAX),
                int(0.0, 1.0),
                one_of(&["train", "calibration"]),
                int(1.0, f64::MAX),
            ],
        ),
    )?;
    let (cp, cv, ce, cs) = (
        csv.col("parameter")?,
        csv.col("value")?,
        csv.col("train_emd2")?,
        csv.col("selected")?,
    );
    fit_sources(sc, dir, &csv, &limits)?;
    limits
        .into_iter()
        .map(|limit| {
            let rows: Vec<usize> = (0..csv.rows.len())
                .filter(|&r| csv.rows[r][cp] == limit.key())
                .collect();
            check_fit_grid(sc, &csv, limit, &rows, cv)?;
            let r = check_fit_selection(&csv, limit, &rows, (cs, ce))?;
            Ok((limit, csv.num(&csv.rows[r][cv])?))
        })
        .collect()
}

/// The rows `rows` of `limit` hold the scenario's grid for it, value by value, in order.
fn check_fit_grid(
    sc: &Scenario,
    csv: &CsvFile,
    limit: Limit,
    rows: &[usize],
    cv: usize,
) -> Result<()> {
    let (grid, key) = match limit {
        Limit::VegHeight => (&sc.prior.h_max_grid_m, "h_max_grid_m"),
        _ => (&sc.prior.s_max_grid_deg, "s_max_grid_deg"),
    };
    let values = rows
        .iter()
        .map(|&r| csv.num(&csv.rows[r][cv]))
        .collect::<Result<Vec<f64>>>()?;
    let moved = (values.len() == grid.len())
        .then(|| (0..grid.len()).find(|&k| values[k] != grid[k]))
        .flatten();
    if let Some(k) = moved {
        return Err(at(
            csv,
            rows[k],
            "value",
            format!(
                "{} is not the scenario's grid value {} (prior.{key}[{k}])",
                csv.rows[rows[k]][cv], grid[k]
            ),
        ));
    }
    if values != *grid {
        return Err(Error::bad_input(
            &csv.path,
            format!(
                "{}: {} values, not the scenario's grid of {} (prior.{key})",
                limit.key(),
                values.len(),
                grid.len(),
            ),
        ));
    }
    Ok(())
}

/// Exactly one of `limit`'s rows is selected, and none has a lower `train_emd2`; returns it.
fn check_fit_selection(
    csv: &CsvFile,
    limit: Limit,
    rows: &[usize],
    (cs, ce): (usize, usize),
) -> Result<usize> {
    let chosen: Vec<usize> = rows
        .iter()
        .copied()
        .filter(|&r| csv.rows[r][cs] == "1")
        .collect();
    let [r] = chosen[..] else {
        return Err(Error::bad_input(
            &csv.path,
            format!(
                "{}: {} rows selected, one expected",
                limit.key(),
                chosen.len()
            ),
        ));
    };
    let best = csv.num(&csv.rows[r][ce])?;
    for &o in rows {
        if csv.num(&csv.rows[o][ce])? < best {
            return Err(at(
                csv,
                r,
                "selected",
                format!("line {} has a lower train_emd2", o + 2),
            ));
        }
    }
    Ok(r)
}

/// `prior_fit.csv`'s `source` and `n_rows`: the arena's calibration drive in an arena (as many
/// rows as its calibration file has), else the training split's ID samples (at most as many as
/// `prior_errors.csv` counts); one count per limit.
fn fit_sources(sc: &Scenario, dir: &Path, csv: &CsvFile, limits: &[Limit]) -> Result<()> {
    let (cp, cs, cn) = (
        csv.col("parameter")?,
        csv.col("source")?,
        csv.col("n_rows")?,
    );
    let source = if sc.arena.is_some() || sc.prior.fit == "calibration" {
        "calibration"
    } else if sc.prior.fit == "validated" {
        // The source the rule chose: the first limit's, the same for every limit.
        let c = csv.col("source")?;
        match csv.rows.first().map(|r| r[c].as_str()) {
            Some("calibration") => "calibration",
            _ => "train",
        }
    } else {
        "train"
    };
    for &limit in limits {
        let rows: Vec<usize> = (0..csv.rows.len())
            .filter(|&r| csv.rows[r][cp] == limit.key())
            .collect();
        let Some(&first) = rows.first() else { continue };
        let n = csv.rows[first][cn].clone();
        // The most rows the fit can have had (exactly that many from a calibration file).
        let most = match (source, limit) {
            ("train", _) => train_id_samples(dir)?,
            (_, Limit::VegHeight) => calibration_rows(dir, "vehicle_calibration.csv")?,
            (_, Limit::SlopeAngular) => calibration_rows(dir, "slope_calibration.csv")?,
            // The ramps' straight drives and, on rock maps, the step drives' samples.
            _ => {
                let steps = calibration_rows(dir, "step_calibration.csv")?.unwrap_or(0.0);
                calibration_rows(dir, "slope_calibration.csv")?.map(|n| n + steps)
            }
        };
        for &r in &rows {
            let row = &csv.rows[r];
            if row[cs] != source {
                let what = if source == "train" {
                    "a rock-map or imported"
                } else {
                    "an arena"
                };
                return Err(at(
                    csv,
                    r,
                    "source",
                    format!(
                        "{}, but {what} scenario's prior is fitted on '{source}' rows",
                        row[cs]
                    ),
                ));
            }
            if row[cn] != n {
                return Err(at(
                    csv,
                    r,
                    "n_rows",
                    format!(
                        "{}, but line {} of {} says {n}",
                        row[cn],
                        first + 2,
                        limit.key()
                    ),
                ));
            }
            let x = csv.num(&row[cn])?;
            if let Some(m) = most.filter(|&m| x > m || (source == "calibration" && x != m)) {
                return Err(at(
                    csv,
                    r,
                    "n_rows",
                    format!("{x}, but the {source} rows number {m}"),
                ));
            }
        }
    }
    Ok(())
}

/// The training split's ID samples per `prior_errors.csv` (None without the file or the row).
fn train_id_samples(dir: &Path) -> Result<Option<f64>> {
    let p = dir.join("prior_errors.csv");
    if !p.exists() {
        return Ok(None);
    }
    let e = CsvFile::read(&p)?;
    let (cs, cu, cn) = (e.col("split")?, e.col("subset")?, e.col("n_samples")?);
    e.rows
        .iter()
        .find(|r| r[cs] == "train" && r[cu] == "id")
        .map(|r| e.num(&r[cn]))
        .transpose()
}

/// The rows of an arena calibration file beside `learning/` (None without it).
fn calibration_rows(dir: &Path, file: &str) -> Result<Option<f64>> {
    // An arena's files are in `arena/`, a rock-map car's ramp drive in `dataset/`.
    let p = ["arena", "dataset"]
        .map(|d| dir.with_file_name(d).join(file))
        .into_iter()
        .find(|p| p.exists())
        .unwrap_or_default();
    if !p.exists() {
        return Ok(None);
    }
    Ok(Some(CsvFile::read(&p)?.rows.len() as f64))
}
