//! The learning stage's CSVs: `runs.csv`, `priors.csv`, the user models' file and `binned.csv`.

use super::*;
use crate::config::Scenario;
use crate::error::{Error, Result};
use crate::learn::jobs;
use crate::report::learning_report::{BINNED_COLUMNS, EXTERNAL_COLUMNS, PRIORS_COLUMNS};
use crate::report::prior_report::{PRIOR_VALUE_COLUMNS, prior_cells};
use crate::report::schema::{Col, EXTERNAL_FILE, NAN_FOR_PLAIN, RUNS};
use crate::storage::CsvFile;
use std::path::Path;

/// `learning/runs.csv`: one row per training of the scenario's sweep, values in range, the
/// evidence columns finite wherever they are finite by construction.
pub fn runs_csv(sc: &Scenario, dir: &Path) -> Result<()> {
    let csv = CsvFile::read(&dir.join("runs.csv"))?;
    let l = &sc.learning;
    check_columns(&csv, &spec(&RUNS, sc))?;
    check_evidence_nans(&csv)?;
    let keys: Vec<String> = csv
        .rows
        .iter()
        .map(|r| crate::learn::run_key(&csv, r))
        .collect::<Result<_>>()?;
    let want: Vec<String> = jobs(l).iter().map(|j| j.key()).collect();
    check_complete(&csv, &keys, &want, "training")
}

/// NaN in an evidence column only where it is documented: the plain networks'
/// [`NAN_FOR_PLAIN`] columns, and a test-split median where the split has no sample of its
/// kind (its `test_id` / `test_ood` error is NaN too).
fn check_evidence_nans(csv: &CsvFile) -> Result<()> {
    let cm = csv.col("method")?;
    let evidence: Vec<(&str, usize)> = RUNS
        .iter()
        .filter(|(_, c)| matches!(c, Col::Evidence | Col::EvidenceEpochs))
        .map(|&(n, _)| csv.col(n).map(|i| (n, i)))
        .collect::<Result<_>>()?;
    let (tid, tood) = (csv.col("test_id")?, csv.col("test_ood")?);
    for (r, row) in csv.rows.iter().enumerate() {
        let plain = crate::method::Method::parse(&row[cm]).is_some_and(|m| !m.evidential());
        for &(name, c) in &evidence {
            if csv.num(&row[c])?.is_finite() {
                continue;
            }
            let empty_split = match name {
                "test_id_log_n_median" => csv.num(&row[tid])?.is_nan(),
                "test_ood_log_n_median" => csv.num(&row[tood])?.is_nan(),
                _ => false,
            };
            if !(empty_split || plain && NAN_FOR_PLAIN.contains(&name)) {
                return Err(at(
                    csv,
                    r,
                    name,
                    format!(
                        "{} is not finite (it is for a {} training)",
                        row[c], row[cm]
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// `learning/priors.csv`: the physics and the uniform prior, once each, the physics prior
/// with the numbers the scenario uses (its own for `fit = "none"`, else those `prior_fit.csv`
/// selected, which is checked too).
pub fn priors_csv(sc: &Scenario, dir: &Path) -> Result<()> {
    let csv = CsvFile::read(&dir.join("priors.csv"))?;
    let names = ["Physics prior", "Uniform prior"];
    // The method and its errors, then the prior's values (`nan` for the uniform prior).
    let errors = error_kinds(one_of(&names));
    let values = PRIOR_VALUE_COLUMNS.map(|_| num_or_nan(0.0, f64::MAX));
    let spec: Vec<(&str, Kind)> = PRIORS_COLUMNS
        .into_iter()
        .zip(errors.into_iter().chain(values))
        .collect();
    check_columns(&csv, &spec)?;
    let cm = csv.col("method")?;
    let keys: Vec<String> = csv.rows.iter().map(|r| r[cm].clone()).collect();
    let want: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    check_complete(&csv, &keys, &want, "prior")?;
    let mut expect = sc.prior.clone();
    if sc.prior.fitted() {
        for (limit, v) in prior_fit_csv(sc, dir)? {
            expect = limit.set(&expect, v);
        }
    }
    same_empty_splits(&csv, &csv)?;
    prior_errors_csv(sc, dir, &expect)?;
    let r = keys.iter().position(|k| k == "Physics prior").unwrap_or(0);
    for (c, want) in PRIOR_VALUE_COLUMNS.iter().zip(prior_cells(&expect)) {
        let got = csv.num(&csv.rows[r][csv.col(c)?])?;
        if got.to_string() != want {
            return Err(at(
                &csv,
                r,
                c,
                format!("the physics prior's {c} is {got}, the scenario's prior has {want}"),
            ));
        }
    }
    Ok(())
}

/// The error columns' checks (`ERROR_COLUMNS` order: method, overall / ID / OOD, their sums,
/// psi1..psi4): the overall ones always a number, the ID and OOD ones `nan` only where the test
/// split has no such sample (checked against `priors.csv` by [`same_empty_splits`]).
fn error_kinds(method: Kind) -> [Kind; 11] {
    let (e, e_nan) = (|| num(0.0, f64::MAX), || num_or_nan(0.0, f64::MAX));
    [
        method,
        e(),
        e_nan(),
        e_nan(),
        e(),
        e_nan(),
        e_nan(),
        e_nan(),
        e_nan(),
        e_nan(),
        e_nan(),
    ]
}

/// The ID and OOD columns of `csv` are `nan` exactly where `priors.csv`'s physics prior's are
/// (where the test split has no ID or no OOD sample).
fn same_empty_splits(csv: &CsvFile, priors: &CsvFile) -> Result<()> {
    let prior_row = priors
        .rows
        .iter()
        .find(|r| r[0] == "Physics prior")
        .ok_or_else(|| Error::bad_input(&priors.path, "has no Physics prior row"))?;
    for name in ["id", "ood", "id_sum", "ood_sum"] {
        let (c, pc) = (csv.col(name)?, priors.col(name)?);
        let empty = priors.num(&prior_row[pc])?.is_nan();
        for (r, row) in csv.rows.iter().enumerate() {
            if csv.num(&row[c])?.is_nan() != empty {
                let why = if empty {
                    "must be nan: the test split has no such sample (priors.csv)"
                } else {
                    "is nan, but the test split has such samples (priors.csv)"
                };
                return Err(at(csv, r, name, format!("{} {why}", row[c])));
            }
        }
    }
    Ok(())
}

/// `learning/external.csv`: exactly the scenario's `[[models]]`, once each, with their kinds
/// and the checksums of their files as they are now (a row of a replaced file is of another
/// model than the trials `navigate` made with the new one); no file when the scenario has none.
pub fn external_csv(sc: &Scenario, dir: &Path) -> Result<()> {
    let path = dir.join(EXTERNAL_FILE);
    let want: Vec<String> = sc.models.iter().map(|m| m.name.clone()).collect();
    if !path.exists() {
        if want.is_empty() {
            return Ok(());
        }
        return Err(Error::bad_input(
            &path,
            format!("is missing: the scenario has [[models]] {want:?} (run `pietra learn`)"),
        ));
    }
    let csv = CsvFile::read(&path)?;
    if want.is_empty() && !csv.rows.is_empty() {
        return Err(Error::bad_input(
            &path,
            "has rows, but the scenario has no user models ([[models]])",
        ));
    }
    let [m, o, i, d, os, is, ds, p1, p2, p3, p4] = error_kinds(one_of(&want));
    let spec = named(
        EXTERNAL_COLUMNS,
        [
            m,
            o,
            i,
            d,
            os,
            is,
            ds,
            p1,
            p2,
            p3,
            p4,
            one_of(&["pmf", "evidential"]),
            Kind::Any,
            num(0.0, f64::MAX),
            num_or_nan(-f64::MAX, f64::MAX),
        ],
    );
    check_columns(&csv, &spec)?;
    let cm = csv.col("method")?;
    let keys: Vec<String> = csv.rows.iter().map(|r| r[cm].clone()).collect();
    check_complete(&csv, &keys, &want, "model")?;
    same_empty_splits(&csv, &CsvFile::read(&dir.join("priors.csv"))?)?;
    for (r, row) in csv.rows.iter().enumerate() {
        let k = sc
            .models
            .iter()
            .position(|x| x.name == row[cm])
            .unwrap_or(0);
        external_row_matches(sc, &csv, r, k)?;
    }
    Ok(())
}

/// Row `r` of `external.csv` against model `k`: its kind, its log evidence (`nan` exactly for
/// a PMF model) and the checksum of its file now.
fn external_row_matches(sc: &Scenario, csv: &CsvFile, r: usize, k: usize) -> Result<()> {
    let (row, cfg) = (&csv.rows[r], &sc.models[k]);
    let kind = &row[csv.col("kind")?];
    if kind != cfg.kind.name() {
        return Err(at(
            csv,
            r,
            "kind",
            format!("{kind}, but models[{k}] is a {} model", cfg.kind.name()),
        ));
    }
    let ev = csv.num(&row[csv.col("val_log_n_median")?])?;
    if ev.is_nan() != (cfg.kind == crate::config::ModelKind::Pmf) {
        let why = if ev.is_nan() {
            "is nan for an evidential model"
        } else {
            "must be nan for a PMF model (it has no evidence)"
        };
        return Err(at(csv, r, "val_log_n_median", format!("{ev} {why}")));
    }
    let sum = &row[csv.col("onnx_fnv1a64")?];
    let hex = sum.len() == 16
        && sum
            .bytes()
            .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase());
    if !hex {
        return Err(at(
            csv,
            r,
            "onnx_fnv1a64",
            format!("'{sum}' is not 16 hex digits"),
        ));
    }
    let now = format!("{:016x}", crate::user_models::files::onnx_checksum(sc, k)?);
    if *sum != now {
        return Err(at(
            csv,
            r,
            "onnx_fnv1a64",
            format!(
                "{sum} is not the checksum of {} now ({now}): the file was replaced after `pietra learn`, so these errors are of another model than its trials; run `pietra learn` again",
                sc.resolve(&cfg.onnx).display()
            ),
        ));
    }
    Ok(())
}

/// `learning/binned.csv`: known methods, bin edges in order, counts and errors in range.
pub fn binned_csv(sc: &Scenario, dir: &Path) -> Result<()> {
    let csv = CsvFile::read(&dir.join("binned.csv"))?;
    let mut names = vec![
        "PIETRA",
        "EVORA",
        "PI",
        "Vanilla",
        "UPI",
        "PP",
        "Physics prior",
        "Uniform prior",
    ];
    names.extend(sc.models.iter().map(|m| m.name.as_str()));
    check_columns(
        &csv,
        &named(
            BINNED_COLUMNS,
            [
                Kind::Any,
                int(0.0, f64::MAX),
                num(0.0, f64::MAX),
                num(0.0, f64::MAX),
                int(0.0, f64::MAX),
                num_or_nan(0.0, f64::MAX),
                num_or_nan(0.0, f64::MAX),
            ],
        ),
    )?;
    let (cm, lo, hi) = (csv.col("method")?, csv.col("u_lo_m")?, csv.col("u_hi_m")?);
    for (r, row) in csv.rows.iter().enumerate() {
        if !names.contains(&row[cm].as_str()) {
            return Err(at(
                &csv,
                r,
                "method",
                format!("unknown method '{}'", row[cm]),
            ));
        }
        if csv.num(&row[lo])? > csv.num(&row[hi])? {
            return Err(at(&csv, r, "u_hi_m", "bin ends before it starts"));
        }
    }
    Ok(())
}
