//! Checks of the CSVs `pietra report` redraws from, before it redraws anything: the columns and
//! their types, value ranges, enumerations, and completeness against the scenario (every
//! expected training and trial exactly once). A damaged file is bad input (exit 2) naming the
//! file, the row (as a line number of the file, the header being line 1) and the column.

mod dataset;
mod learning;
mod navigation;
mod prior;

pub use dataset::*;
pub use learning::*;
pub use navigation::*;
pub use prior::*;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use crate::config::{Scenario, Split};
use crate::error::{Error, Result};
use crate::report::schema::Col;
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
        Col::Pair => int(
            0.0,
            last(
                sc.nav_map_ids()
                    .iter()
                    .map(|&m| n.pairs_on(m))
                    .fold(n.pairs_per_map, usize::max),
            ),
        ),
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
        Col::FiniteOrNan => num_or_nan(f64::MIN, big),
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

/// The test maps the navigation benchmark runs on, by count: the first `navigation.maps` of
/// the scenario's test maps (generated and user maps).
fn n_nav_maps(sc: &Scenario) -> usize {
    (0..sc.n_maps())
        .filter(|&i| sc.split_of(i) == Split::Test)
        .count()
        .min(sc.navigation.maps)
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
