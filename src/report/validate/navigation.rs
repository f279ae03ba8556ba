//! The navigation CSVs: `navigation/trials.csv` and the arena's `arena/trials.csv`.

use super::*;
use crate::config::{Scenario, Split};
use crate::error::Result;
use crate::report::schema::{ARENA_TRIALS, TRIALS};
use crate::storage::CsvFile;
use std::path::Path;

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
        for p in 0..n.pairs_on(*m) {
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
