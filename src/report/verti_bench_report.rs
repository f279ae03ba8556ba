//! `navigation/verti_bench.csv`: navigation success per method, alpha and Verti-Bench
//! difficulty, from `trials.csv` alone.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use super::table::{Table, f};
use crate::config::Scenario;
use crate::error::{Error, Result};
use crate::storage::CsvFile;

/// The columns of `navigation/verti_bench.csv`.
pub const DIFFICULTY_COLUMNS: [&str; 7] = [
    "method",
    "alpha",
    "difficulty",
    "n_worlds",
    "n_trials",
    "n_success",
    "success_rate",
];

/// Writes `dir/verti_bench.csv` when the scenario drives Verti-Bench worlds; returns whether it
/// did.
pub fn write_for(sc: &Scenario, dir: &Path) -> Result<bool> {
    if sc.verti_bench_worlds.is_empty() {
        return Ok(false);
    }
    write_difficulty_table(dir, &sc.verti_bench_worlds, &sc.known_nav_methods())?;
    Ok(true)
}

/// Writes `dir/verti_bench.csv` from `dir/trials.csv`: for every method (in `order`), alpha
/// and difficulty of `worlds` (map id, difficulty), then over all of them ("all"), the worlds
/// driven, the trials and the successes. Trials on other maps are left out.
fn write_difficulty_table(dir: &Path, worlds: &[(usize, String)], order: &[String]) -> Result<()> {
    let csv = CsvFile::read(&dir.join("trials.csv"))?;
    let (cm, ca, cmap, cs) = (
        csv.col("method")?,
        csv.col("alpha")?,
        csv.col("map")?,
        csv.col("success")?,
    );
    let difficulty: BTreeMap<String, &str> = worlds
        .iter()
        .map(|(m, d)| (m.to_string(), d.as_str()))
        .collect();
    // (method rank, alpha, difficulty's rank, difficulty) -> (maps, trials, successes).
    type Key = (usize, String, usize, String);
    let d_rank = |d: &str| {
        ["low", "mid", "high"]
            .iter()
            .position(|x| *x == d)
            .unwrap_or(3)
    };
    let mut groups: BTreeMap<Key, (Vec<String>, usize, usize)> = BTreeMap::new();
    for (r, row) in csv.rows.iter().enumerate() {
        let Some(d) = difficulty.get(&row[cmap]) else {
            continue;
        };
        let rank = order.iter().position(|m| *m == row[cm]).ok_or_else(|| {
            Error::bad_input(
                &csv.path,
                format!("line {}: unknown method '{}'", r + 2, row[cm]),
            )
        })?;
        for (k, d) in [(d_rank(d), d.to_string()), (4, "all".to_string())] {
            let g = groups.entry((rank, row[ca].clone(), k, d)).or_default();
            if !g.0.contains(&row[cmap]) {
                g.0.push(row[cmap].clone());
            }
            g.1 += 1;
            g.2 += usize::from(row[cs] == "1");
        }
    }
    let mut t = Table::new(&DIFFICULTY_COLUMNS);
    for ((rank, alpha, _, d), (maps, n, ok)) in &groups {
        t.row(vec![
            order[*rank].clone(),
            alpha.clone(),
            d.clone(),
            maps.len().to_string(),
            n.to_string(),
            ok.to_string(),
            f(*ok as f64 / *n as f64, 4),
        ]);
    }
    t.write(&dir.join("verti_bench.csv"))
}

/// The results page's section from `dir/verti_bench.csv`: success per method and alpha (rows)
/// and difficulty (columns), each cell the rate and successes over trials.
pub fn results_section(dir: &Path) -> Result<String> {
    let csv = CsvFile::read(&dir.join("verti_bench.csv"))?;
    let (cm, ca, cd, cn, ck, cr) = (
        csv.col("method")?,
        csv.col("alpha")?,
        csv.col("difficulty")?,
        csv.col("n_trials")?,
        csv.col("n_success")?,
        csv.col("success_rate")?,
    );
    let mut difficulties: Vec<&str> = Vec::new();
    // (method, alpha) in file order -> difficulty -> cell.
    type Cells<'a> = BTreeMap<&'a str, String>;
    let mut rows: Vec<((&str, &str), Cells)> = Vec::new();
    for r in &csv.rows {
        let key = (r[cm].as_str(), r[ca].as_str());
        if !difficulties.contains(&r[cd].as_str()) {
            difficulties.push(&r[cd]);
        }
        let cell = format!("{} ({}/{})", r[cr], r[ck], r[cn]);
        match rows.iter_mut().find(|(k, _)| *k == key) {
            Some((_, cells)) => {
                cells.insert(&r[cd], cell);
            }
            None => rows.push((key, BTreeMap::from([(r[cd].as_str(), cell)]))),
        }
    }
    let mut s = String::from(
        "\n### Verti-Bench worlds by difficulty\n\n`navigation/verti_bench.csv`: success rate (successes / trials) per method and alpha on the worlds of each Verti-Bench difficulty, and over all of them.\n\n",
    );
    let _ = writeln!(
        s,
        "| method | alpha | {} |\n|---|---|{}",
        difficulties.join(" | "),
        "---|".repeat(difficulties.len())
    );
    for ((m, a), cells) in &rows {
        let c: Vec<&str> = difficulties
            .iter()
            .map(|d| cells.get(d).map_or("-", String::as_str))
            .collect();
        let _ = writeln!(s, "| {m} | {a} | {} |", c.join(" | "));
    }
    Ok(s)
}
