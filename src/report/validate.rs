//! Checks of the CSVs `pietra report` redraws from, before it redraws anything: the columns and
//! their types, value ranges, enumerations, and completeness against the scenario (every
//! expected training and trial exactly once). A damaged file is bad input (exit 2) naming the
//! file, the row (as a line number of the file, the header being line 1) and the column.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use crate::bench::learning::jobs;
use crate::config::{Scenario, Split};
use crate::dataset::command_speeds;
use crate::error::{Error, Result};
use crate::prior::Limit;
use crate::report::learning_report::{
    BINNED_COLUMNS, EXTERNAL_COLUMNS, EXTERNAL_FILE, PRIORS_COLUMNS,
};
use crate::report::prior_report::{
    PRIOR_ERRORS_COLUMNS, PRIOR_FIT_COLUMNS, PRIOR_VALUE_COLUMNS, SLOPE_CALIBRATION_COLUMNS,
    VEG_CALIBRATION_COLUMNS, prior_cells,
};
use crate::report::schema::{
    ARENA_TRIALS, Col, DATASET_SUMMARY, NAN_FOR_PLAIN, RUNS, TRIALS, UNEVENNESS_HIST,
};
use crate::sim::EndReason;
use crate::storage::CsvFile;

/// What a column may hold.
#[derive(Debug, Clone)]
enum Kind {
    /// One of these strings.
    OneOf(Vec<String>),
    /// A number in `[min, max]`; `nan` too when `nan_ok` (a missing value); an integer when
    /// `integer`.
    Num {
        min: f64,
        max: f64,
        nan_ok: bool,
        integer: bool,
    },
    /// Anything (free text).
    Any,
}

fn num(min: f64, max: f64) -> Kind {
    Kind::Num {
        min,
        max,
        nan_ok: false,
        integer: false,
    }
}

fn num_or_nan(min: f64, max: f64) -> Kind {
    Kind::Num {
        min,
        max,
        nan_ok: true,
        integer: false,
    }
}

fn int(min: f64, max: f64) -> Kind {
    Kind::Num {
        min,
        max,
        nan_ok: false,
        integer: true,
    }
}

fn one_of<S: AsRef<str>>(v: &[S]) -> Kind {
    Kind::OneOf(v.iter().map(|s| s.as_ref().to_string()).collect())
}

/// A range's end as a person reads it: `f64::MAX` and other huge ends in exponent form, not
/// 309 digits.
fn bound(x: f64) -> String {
    if x.abs() >= 1e15 {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// The check of a schema column under scenario `sc` (the ranges it sets).
fn kind(c: Col, sc: &Scenario) -> Kind {
    let (n, big) = (&sc.navigation, f64::MAX);
    let last = |count: usize| (count.max(1) - 1) as f64;
    match c {
        Col::Text => Kind::Any,
        Col::LearnMethod => one_of(&sc.learning.methods),
        Col::NavMethod => one_of(&n.methods),
        Col::Alpha => one_of(&n.alphas.iter().map(|a| format!("{a}")).collect::<Vec<_>>()),
        Col::Map => int(0.0, last(sc.n_maps())),
        Col::Pair => int(0.0, last(n.pairs_per_map)),
        Col::ArenaTrial => int(0.0, last(n_nav_maps(sc) * n.pairs_per_map)),
        Col::Seed => int(0.0, last(sc.learning.seeds)),
        Col::Schedule => one_of(
            &crate::method::Schedule::ALL
                .iter()
                .map(|s| s.name())
                .collect::<Vec<_>>(),
        ),
        Col::Epochs => int(0.0, sc.learning.max_epochs as f64),
        Col::Flag => one_of(&["0", "1"]),
        Col::End => one_of(&EndReason::ALL.iter().map(|e| e.name()).collect::<Vec<_>>()),
        Col::ArenaEnd => one_of(&super::arena_report::ENDINGS),
        Col::Route => one_of(&super::arena_report::ROUTES),
        Col::TimeToGoal => num_or_nan(0.0, n.time_limit_s + TIME_SLACK_S),
        Col::Duration => num(0.0, n.time_limit_s + TIME_SLACK_S),
        Col::Count => int(0.0, big),
        Col::NonNegative => num(0.0, big),
        Col::Positive => num(f64::MIN_POSITIVE, big),
        Col::Finite => num(f64::MIN, big),
        Col::Degrees => num(0.0, 360.0),
        Col::Fraction => num(0.0, 1.0),
        Col::BushHeight => match &sc.arena {
            // Written with 4 decimals.
            Some(a) => num(a.bush_height_m[0] - 5e-5, a.bush_height_m[1] + 5e-5),
            None => num(0.0, big),
        },
        Col::NonNegativeOrNan => num_or_nan(0.0, big),
        Col::FractionOrNan => num_or_nan(0.0, 1.0),
        Col::Evidence => num_or_nan(f64::MIN, big),
        Col::EvidenceEpochs => int(0.0, big),
    }
}

/// One physics step of slack on the time limit (a trial ends on the step that crosses it;
/// durations are written with 2 decimals).
const TIME_SLACK_S: f64 = 0.05;

/// A writer's column names (`names`, the writer's own list) paired with their checks, in order;
/// the array lengths make a column without a check, or a check without a column, a compile error.
fn named<const N: usize>(names: [&'static str; N], kinds: [Kind; N]) -> Vec<(&'static str, Kind)> {
    names.into_iter().zip(kinds).collect()
}

/// `schema`'s columns with their checks under `sc`.
fn spec(schema: &[(&'static str, Col)], sc: &Scenario) -> Vec<(&'static str, Kind)> {
    schema.iter().map(|&(n, c)| (n, kind(c, sc))).collect()
}

fn at(csv: &CsvFile, row: usize, col: &str, reason: impl std::fmt::Display) -> Error {
    Error::bad_input(
        &csv.path,
        format!("line {}, column '{col}': {reason}", row + 2),
    )
}

/// Checks every cell of the named columns of `csv` (which must all exist) and that every row
/// has the header's width.
fn check_columns(csv: &CsvFile, spec: &[(&str, Kind)]) -> Result<()> {
    let cols = spec
        .iter()
        .map(|(name, _)| csv.col(name))
        .collect::<Result<Vec<_>>>()?;
    for (r, row) in csv.rows.iter().enumerate() {
        if row.len() != csv.header.len() {
            return Err(Error::bad_input(
                &csv.path,
                format!(
                    "line {}: {} fields, the header has {}",
                    r + 2,
                    row.len(),
                    csv.header.len()
                ),
            ));
        }
        for ((name, kind), &c) in spec.iter().zip(&cols) {
            let v = row[c].as_str();
            match kind {
                Kind::Any => {}
                Kind::OneOf(allowed) => {
                    if !allowed.iter().any(|a| a == v) {
                        return Err(at(
                            csv,
                            r,
                            name,
                            format!("'{v}' is not one of {}", allowed.join(", ")),
                        ));
                    }
                }
                Kind::Num {
                    min,
                    max,
                    nan_ok,
                    integer,
                } => {
                    let x: f64 = v
                        .parse()
                        .map_err(|_| at(csv, r, name, format!("'{v}' is not a number")))?;
                    if x.is_nan() {
                        if !nan_ok {
                            return Err(at(csv, r, name, "a value is required, got nan"));
                        }
                        continue;
                    }
                    if !x.is_finite() || x < *min || x > *max {
                        let range = format!("[{}, {}]", bound(*min), bound(*max));
                        return Err(at(csv, r, name, format!("{v} is outside {range}")));
                    }
                    if *integer && x.fract() != 0.0 {
                        return Err(at(csv, r, name, format!("{v} is not a whole number")));
                    }
                }
            }
        }
    }
    Ok(())
}

/// Every key of `want` exactly once among the rows' `key`s.
fn check_complete(csv: &CsvFile, keys: &[String], want: &[String], what: &str) -> Result<()> {
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    for (r, k) in keys.iter().enumerate() {
        if let Some(first) = seen.insert(k, r) {
            return Err(Error::bad_input(
                &csv.path,
                format!(
                    "line {}: {what} {k} is listed twice (first on line {})",
                    r + 2,
                    first + 2
                ),
            ));
        }
    }
    let want_set: BTreeSet<&str> = want.iter().map(String::as_str).collect();
    for (r, k) in keys.iter().enumerate() {
        if !want_set.contains(k.as_str()) {
            return Err(Error::bad_input(
                &csv.path,
                format!("line {}: {what} {k} is not one the scenario makes", r + 2),
            ));
        }
    }
    let missing: Vec<&str> = want
        .iter()
        .map(String::as_str)
        .filter(|k| !seen.contains_key(k))
        .collect();
    if let Some(first) = missing.first() {
        return Err(Error::bad_input(
            &csv.path,
            format!(
                "{} of {} {what}s are missing (the first: {first}); re-run the stage that writes it",
                missing.len(),
                want.len()
            ),
        ));
    }
    Ok(())
}

/// `dataset/summary.csv` (the ID threshold `report` draws with) and `unevenness_hist.csv`: the
/// three splits, counts, bin edges and densities in range.
pub fn dataset_csvs(sc: &Scenario, dir: &Path) -> Result<()> {
    let splits = ["train", "val", "test"];
    let summary = CsvFile::read(&dir.join("summary.csv"))?;
    check_columns(&summary, &spec(&DATASET_SUMMARY, sc))?;
    if summary.rows.is_empty() {
        return Err(Error::bad_input(&summary.path, "has no rows"));
    }
    let hist = CsvFile::read(&dir.join("unevenness_hist.csv"))?;
    let mut hist_spec = spec(&UNEVENNESS_HIST, sc);
    hist_spec[0].1 = one_of(&splits);
    check_columns(&hist, &hist_spec)?;
    if hist.rows.is_empty() {
        return Err(Error::bad_input(&hist.path, "has no rows"));
    }
    Ok(())
}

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
        .map(|r| crate::bench::learning::run_key(&csv, r))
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
    let now = format!("{:016x}", crate::external::files::onnx_checksum(sc, k)?);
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

/// `learning/prior_errors.csv`: every (prior, split, subset) once (the scenario's limits, and
/// the fitted ones where fitted), each row with its prior's values (`expect`: the physics
/// prior `priors.csv` has), `all` = `id` + `ood` samples, the errors `nan` only without samples.
pub fn prior_errors_csv(
    sc: &Scenario,
    dir: &Path,
    expect: &crate::config::PriorConfig,
) -> Result<()> {
    let csv = CsvFile::read(&dir.join("prior_errors.csv"))?;
    let priors: &[&str] = if sc.prior.fitted() {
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
        let values = if csv.rows[r][cp] == "scenario" {
            prior_cells(&sc.prior)
        } else {
            prior_cells(expect)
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

/// `timings.csv` (the wall times `results.md` quotes): its columns, wall times non-negative.
pub fn timings_csv(out: &Path) -> Result<()> {
    let p = out.join("timings.csv");
    if !p.exists() {
        return Ok(());
    }
    let csv = CsvFile::read(&p)?;
    check_columns(
        &csv,
        &[
            ("stage", Kind::Any),
            ("what", Kind::Any),
            ("wall_s", num(0.0, f64::MAX)),
            ("note", Kind::Any),
        ],
    )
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
    let source = if sc.arena.is_some() {
        "calibration"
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
            _ => calibration_rows(dir, "slope_calibration.csv")?,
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
    let p = dir.with_file_name("arena").join(file);
    if !p.exists() {
        return Ok(None);
    }
    Ok(Some(CsvFile::read(&p)?.rows.len() as f64))
}

/// An arena's `vehicle_calibration.csv` and `slope_calibration.csv`: every (height or slope,
/// command speed) of the scenario's calibration once, at the scenario's density and friction,
/// speeds ratios in [0, 1].
pub fn calibration_csvs(sc: &Scenario, dir: &Path) -> Result<()> {
    let Some(a) = &sc.arena else {
        return Ok(());
    };
    let speeds: Vec<String> = command_speeds(a).iter().map(|v| v.to_string()).collect();
    let friction = sc
        .vehicle
        .vegetation_friction
        .unwrap_or(sc.vehicle.friction);
    let veg = CsvFile::read(&dir.join("vehicle_calibration.csv"))?;
    check_columns(
        &veg,
        &named(
            VEG_CALIBRATION_COLUMNS,
            [
                num(0.0, 2.0),
                num(a.bush_stem_density, a.bush_stem_density),
                num(friction, friction),
                one_of(&speeds),
                num(0.0, 1.0),
            ],
        ),
    )?;
    let slope = CsvFile::read(&dir.join("slope_calibration.csv"))?;
    check_columns(
        &slope,
        &named(
            SLOPE_CALIBRATION_COLUMNS,
            [
                num(0.0, 60.0),
                one_of(&speeds),
                num(0.0, 1.0),
                num(0.0, 1.0),
                num(0.0, 90.0),
            ],
        ),
    )?;
    for (csv, col, grid, what) in [
        (
            &veg,
            "height_m",
            &a.calibration.heights_m,
            "vegetation drive",
        ),
        (&slope, "slope_deg", &a.calibration.slopes_deg, "ramp drive"),
    ] {
        let (cx, cv) = (csv.col(col)?, csv.col("command_m_s")?);
        let keys = csv
            .rows
            .iter()
            .map(|r| Ok(format!("{} at {} m/s", csv.num(&r[cx])?, r[cv])))
            .collect::<Result<Vec<String>>>()?;
        let want: Vec<String> = grid
            .iter()
            .flat_map(|x| speeds.iter().map(move |v| format!("{x} at {v} m/s")))
            .collect();
        check_complete(csv, &keys, &want, what)?;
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

/// A trial's time to goal: finite for a success (the ending `success_end`), equal to its
/// `duration` column where the file has one; `nan` for a failure. (The range check has
/// already bounded it by the time limit.)
fn check_times(csv: &CsvFile, success_end: &str, duration: Option<&str>) -> Result<()> {
    let (ce, ct) = (csv.col("end")?, csv.col("time_to_goal_s")?);
    let cd = duration.map(|d| csv.col(d)).transpose()?;
    for (r, row) in csv.rows.iter().enumerate() {
        let t = csv.num(&row[ct])?;
        if row[ce] != success_end {
            if !t.is_nan() {
                return Err(at(
                    csv,
                    r,
                    "time_to_goal_s",
                    format!("{t} for a failed trial (end '{}'), which has none", row[ce]),
                ));
            }
            continue;
        }
        if t.is_nan() {
            return Err(at(
                csv,
                r,
                "time_to_goal_s",
                "a success needs a time to goal, got nan",
            ));
        }
        if let (Some(cd), Some(name)) = (cd, duration) {
            let d = csv.num(&row[cd])?;
            if d != t {
                return Err(at(
                    csv,
                    r,
                    "time_to_goal_s",
                    format!("{t} differs from the success's {name} {d}"),
                ));
            }
        }
    }
    Ok(())
}

/// The test maps the navigation benchmark runs on, by count: the first `navigation.maps` of
/// the scenario's test maps (generated and user maps).
fn n_nav_maps(sc: &Scenario) -> usize {
    (0..sc.n_maps())
        .filter(|&i| sc.split_of(i) == Split::Test)
        .count()
        .min(sc.navigation.maps)
}

/// `navigation/trials.csv`: every (map, pair, alpha, method) of the scenario exactly once,
/// with known methods, alphas and endings, `success` 0 or 1 and agreeing with the ending.
pub fn trials_csv(sc: &Scenario, dir: &Path) -> Result<()> {
    let csv = CsvFile::read(&dir.join("trials.csv"))?;
    let n = &sc.navigation;
    let alphas: Vec<String> = n.alphas.iter().map(|a| format!("{a}")).collect();
    check_columns(&csv, &spec(&TRIALS, sc))?;
    check_times(&csv, "goal", Some("duration_s"))?;
    let col = |c: &str| csv.col(c);
    let (cm, ca, cmap, cp, cs, ce) = (
        col("method")?,
        col("alpha")?,
        col("map")?,
        col("pair")?,
        col("success")?,
        col("end")?,
    );
    for (r, row) in csv.rows.iter().enumerate() {
        if (row[cs] == "1") != (row[ce] == "goal") {
            return Err(at(
                &csv,
                r,
                "success",
                format!("{} disagrees with end '{}'", row[cs], row[ce]),
            ));
        }
        if sc.split_of(csv.num(&row[cmap])? as usize) != Split::Test {
            return Err(at(
                &csv,
                r,
                "map",
                format!("map {} is not a test map", row[cmap]),
            ));
        }
    }
    let key = |m: &str, a: &str, map: &str, p: &str| format!("{m} alpha {a} map {map} pair {p}");
    let keys: Vec<String> = csv
        .rows
        .iter()
        .map(|r| key(&r[cm], &r[ca], &r[cmap], &r[cp]))
        .collect();
    let maps: Vec<usize> = (0..sc.n_maps())
        .filter(|&i| sc.split_of(i) == Split::Test)
        .take(n_nav_maps(sc))
        .collect();
    let mut want = Vec::new();
    for m in &maps {
        for p in 0..n.pairs_per_map {
            for a in &alphas {
                for method in &n.methods {
                    want.push(key(method, a, &m.to_string(), &p.to_string()));
                }
            }
        }
    }
    check_complete(&csv, &keys, &want, "trial")
}

/// `arena/trials.csv`: every (method, test arena) of the scenario exactly once, with the
/// paper's endings and routes, `success` agreeing with the ending, values in range.
pub fn arena_trials_csv(sc: &Scenario, dir: &Path) -> Result<()> {
    let csv = CsvFile::read(&dir.join("trials.csv"))?;
    let n = &sc.navigation;
    check_columns(&csv, &spec(&ARENA_TRIALS, sc))?;
    check_times(&csv, "success", None)?;
    let (cm, cmap, cs, ce) = (
        csv.col("method")?,
        csv.col("map")?,
        csv.col("success")?,
        csv.col("end")?,
    );
    for (r, row) in csv.rows.iter().enumerate() {
        if (row[cs] == "1") != (row[ce] == "success") {
            return Err(at(
                &csv,
                r,
                "success",
                format!("{} disagrees with end '{}'", row[cs], row[ce]),
            ));
        }
    }
    let key = |m: &str, map: &str| format!("{m} on arena {map}");
    let keys: Vec<String> = csv.rows.iter().map(|r| key(&r[cm], &r[cmap])).collect();
    let mut want = Vec::new();
    for m in (0..sc.n_maps())
        .filter(|&i| sc.split_of(i) == Split::Test)
        .take(n_nav_maps(sc))
    {
        for method in &n.methods {
            want.push(key(method, &m.to_string()));
        }
    }
    check_complete(&csv, &keys, &want, "trial")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(dir: &Path, name: &str, text: &str) -> CsvFile {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        CsvFile::read(&p).unwrap()
    }

    #[test]
    fn each_kind_of_bad_cell_is_named_with_line_and_column() {
        let d = tempfile::tempdir().unwrap();
        let spec = [
            ("m", one_of(&["a", "b"])),
            ("x", num(0.0, 10.0)),
            ("k", int(0.0, 3.0)),
            ("e", num_or_nan(0.0, 1.0)),
        ];
        let ok = file(d.path(), "ok.csv", "m,x,k,e\na,1,2,nan\nb,0,3,1\n");
        check_columns(&ok, &spec).unwrap();
        for (text, needle) in [
            (
                "m,x,k,e\nc,1,2,0\n",
                "line 2, column 'm': 'c' is not one of a, b",
            ),
            ("m,x,k,e\na,-5,2,0\n", "line 2, column 'x': -5 is outside"),
            (
                "m,x,k,e\na,1,2,0\na,inf,2,0\n",
                "line 3, column 'x': inf is outside",
            ),
            ("m,x,k,e\na,nan,2,0\n", "column 'x': a value is required"),
            (
                "m,x,k,e\na,1,1.5,0\n",
                "column 'k': 1.5 is not a whole number",
            ),
            ("m,x,k,e\na,1,x,0\n", "column 'k': 'x' is not a number"),
            ("m,x,k,e\na,1,2,2\n", "column 'e': 2 is outside"),
        ] {
            let c = file(d.path(), "bad.csv", text);
            let e = check_columns(&c, &spec).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            let msg = e.to_string();
            assert!(msg.contains("bad.csv") && msg.contains(needle), "{msg}");
        }
        let c = file(d.path(), "bad.csv", "m,x\na,1\n");
        assert!(
            check_columns(&c, &spec)
                .unwrap_err()
                .to_string()
                .contains("column 'k' is missing")
        );
    }

    #[test]
    fn completeness_finds_the_duplicate_the_stranger_and_the_missing() {
        let d = tempfile::tempdir().unwrap();
        let c = file(d.path(), "t.csv", "k\nx\n");
        let want: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let keys = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        check_complete(&c, &keys(&["c", "a", "b"]), &want, "trial").unwrap();
        let e = check_complete(&c, &keys(&["a", "b", "a", "c"]), &want, "trial").unwrap_err();
        assert!(
            e.to_string().contains("line 4: trial a is listed twice"),
            "{e}"
        );
        let e = check_complete(&c, &keys(&["a", "b", "c", "z"]), &want, "trial").unwrap_err();
        assert!(e.to_string().contains("trial z is not one"), "{e}");
        let e = check_complete(&c, &keys(&["a", "c"]), &want, "trial").unwrap_err();
        assert!(
            e.to_string()
                .contains("1 of 3 trials are missing (the first: b)"),
            "{e}"
        );
    }
}
