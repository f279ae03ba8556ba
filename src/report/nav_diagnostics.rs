//! The navigation diagnostics from `navigation/trials.csv` and the trials' step logs. The
//! hand-over (`navigation/handover.csv`): per source and alpha, the mean over trials of the
//! learned weight along the path per parameter and of the share of the path where the CVaR
//! differs from the physics prior's (`report::navigation_report`'s trial columns). Why the car
//! gets stuck, from `navigation/trials.csv` and the trials' step logs
//! (`navigation/logs/<trial>.csv`): `navigation/stuck_causes.csv` counts the stuck trials per
//! source and cause (`navigate::stuck`) with the terrain at their stuck poses, and
//! `navigation/stuck_auroc.csv` says per source how well each CVaR value on the slots driven in
//! the [`APPROACH_S`] seconds before an immobilisation began predicts it, against as many
//! replanning steps of the source's successful trials (AUROC: 0.5 is no better than chance, 1
//! a perfect warning; risk is 1 - CVaR traction and CVaR roll / pitch).

use std::collections::BTreeMap;
use std::path::Path;

use super::learning_report::auroc;
use super::table::{Table, f, mean_std};
use crate::error::Result;
use crate::method::file_stem;
use crate::navigate::stuck::{CAUSES, StuckCause};
use crate::storage::CsvFile;

/// Seconds before the immobilisation whose slots count as its warning.
pub const APPROACH_S: f64 = 3.0;

/// The log columns of the four CVaR values, in parameter order.
const CVAR_COLS: [&str; 4] = ["cvar_psi1", "cvar_psi2", "cvar_roll_rad", "cvar_pitch_rad"];

/// One stuck trial's numbers from trials.csv.
struct Stuck {
    cause: String,
    values: Vec<f64>,
}

/// Writes both tables in `dir` from trials.csv `trials`, sources in `order`.
pub fn write_stuck_tables(dir: &Path, trials: &CsvFile, order: &[String]) -> Result<()> {
    let c = |n: &str| trials.col(n);
    let (cm, ca, cmap, cp, ce, cc) = (
        c("method")?,
        c("alpha")?,
        c("map")?,
        c("pair")?,
        c("end")?,
        c("stuck_cause")?,
    );
    let cols: Vec<usize> = StuckCause::COLUMNS
        .iter()
        .map(|n| c(n))
        .collect::<Result<_>>()?;
    let mut stuck: BTreeMap<&str, Vec<(String, Stuck)>> = BTreeMap::new();
    let mut goal: BTreeMap<&str, Vec<String>> = BTreeMap::new();
    for r in &trials.rows {
        let key = format!(
            "{}_a{}_m{:0>3}_p{:0>2}",
            file_stem(&r[cm]),
            r[ca],
            r[cmap],
            r[cp]
        );
        match r[ce].as_str() {
            "stuck" => {
                let values = cols
                    .iter()
                    .map(|&i| trials.num(&r[i]))
                    .collect::<Result<_>>()?;
                let s = Stuck {
                    cause: r[cc].clone(),
                    values,
                };
                stuck.entry(&r[cm]).or_default().push((key, s));
            }
            "goal" => goal.entry(&r[cm]).or_default().push(key),
            _ => {}
        }
    }
    causes_table(&stuck, order).write(&dir.join("stuck_causes.csv"))?;
    auroc_table(dir, &stuck, &goal, order)?.write(&dir.join("stuck_auroc.csv"))
}

/// Per source and cause (every cause, zero counts included): the count and the mean terrain.
fn causes_table(stuck: &BTreeMap<&str, Vec<(String, Stuck)>>, order: &[String]) -> Table {
    let mut header = vec!["method", "cause", "n_trials"];
    let means: Vec<String> = StuckCause::COLUMNS[..7]
        .iter()
        .map(|c| format!("{}_mean", c.trim_start_matches("stuck_")))
        .collect();
    header.extend(means.iter().map(String::as_str));
    let mut t = Table::new(&header);
    for m in order {
        let Some(list) = stuck.get(m.as_str()) else {
            continue;
        };
        for cause in CAUSES {
            let of: Vec<&Stuck> = list
                .iter()
                .map(|(_, s)| s)
                .filter(|s| s.cause == cause)
                .collect();
            let mut row = vec![m.clone(), cause.to_string(), of.len().to_string()];
            for k in 0..7 {
                let v: Vec<f64> = of.iter().map(|s| s.values[k]).collect();
                row.push(f(mean_std(&v).0, 3));
            }
            t.row(row);
        }
    }
    t
}

/// The risk scores of the steps of log `path` in `[from, to]` seconds (all steps without a
/// window), one vector per parameter.
fn risks(path: &Path, window: Option<(f64, f64)>) -> Result<[Vec<f32>; 4]> {
    let log = CsvFile::read(path)?;
    let ct = log.col("t_s")?;
    let cols: Vec<usize> = CVAR_COLS
        .iter()
        .map(|n| log.col(n))
        .collect::<Result<_>>()?;
    let mut out: [Vec<f32>; 4] = Default::default();
    for r in &log.rows {
        let t = log.num(&r[ct])?;
        if window.is_some_and(|(a, b)| t < a || t > b) {
            continue;
        }
        for k in 0..4 {
            let v = log.num(&r[cols[k]])? as f32;
            out[k].push(if k < 2 { 1.0 - v } else { v });
        }
    }
    Ok(out)
}

/// Per source: the stuck and successful trials, the steps compared, and the AUROC per
/// parameter (NaN without both kinds).
fn auroc_table(
    dir: &Path,
    stuck: &BTreeMap<&str, Vec<(String, Stuck)>>,
    goal: &BTreeMap<&str, Vec<String>>,
    order: &[String],
) -> Result<Table> {
    let mut t = Table::new(&[
        "method",
        "n_stuck",
        "n_success",
        "n_warning_steps",
        "n_success_steps",
        "auroc_psi1",
        "auroc_psi2",
        "auroc_psi3",
        "auroc_psi4",
    ]);
    let logs = dir.join("logs");
    let since = StuckCause::COLUMNS.len() - 1;
    for m in order {
        let (s, g) = (
            stuck.get(m.as_str()).map_or(&[][..], Vec::as_slice),
            goal.get(m.as_str()).map_or(&[][..], Vec::as_slice),
        );
        if s.is_empty() && g.is_empty() {
            continue;
        }
        let mut pos: [Vec<f32>; 4] = Default::default();
        for (key, st) in s {
            let b = st.values[since];
            let r = risks(&logs.join(format!("{key}.csv")), Some((b - APPROACH_S, b)))?;
            for k in 0..4 {
                pos[k].extend(&r[k]);
            }
        }
        let mut neg: [Vec<f32>; 4] = Default::default();
        for key in g {
            let r = risks(&logs.join(format!("{key}.csv")), None)?;
            for k in 0..4 {
                neg[k].extend(&r[k]);
            }
        }
        // As many steps of successful trials as warning steps, evenly spaced over them.
        let n = pos[0].len().min(neg[0].len());
        let pick = |v: &[f32]| -> Vec<f32> { (0..n).map(|i| v[i * v.len() / n.max(1)]).collect() };
        let mut row = vec![
            m.clone(),
            s.len().to_string(),
            g.len().to_string(),
            pos[0].len().to_string(),
            n.to_string(),
        ];
        for k in 0..4 {
            let neg_k = pick(&neg[k]);
            let score: Vec<f32> = pos[k].iter().chain(&neg_k).copied().collect();
            // `auroc` ranks the positives' scores above the negatives' (NaN without both).
            let label: Vec<bool> = (0..score.len()).map(|i| i < pos[k].len()).collect();
            row.push(f(auroc(&score, &label), 4));
        }
        t.row(row);
    }
    Ok(t)
}

/// The hand-over columns of trials.csv, averaged in handover.csv.
const HANDOVER: [&str; 5] = [
    "weight_psi1_mean",
    "weight_psi2_mean",
    "weight_psi3_mean",
    "weight_psi4_mean",
    "frac_cvar_off_prior",
];

/// Per source and alpha (in trials.csv's order of alphas, sources in `order`): the trials and
/// the mean of each hand-over column over those that have it (NaN where none does).
pub fn handover_table(trials: &CsvFile, order: &[String]) -> Result<Table> {
    let (cm, ca) = (trials.col("method")?, trials.col("alpha")?);
    let cols: Vec<usize> = HANDOVER
        .iter()
        .map(|n| trials.col(n))
        .collect::<Result<_>>()?;
    let mut header = vec!["method", "alpha", "n_trials"];
    header.extend(HANDOVER);
    let mut t = Table::new(&header);
    let mut alphas: Vec<&str> = Vec::new();
    for r in &trials.rows {
        if !alphas.contains(&r[ca].as_str()) {
            alphas.push(&r[ca]);
        }
    }
    for m in order {
        for a in &alphas {
            let rows: Vec<&Vec<String>> = trials
                .rows
                .iter()
                .filter(|r| r[cm] == *m && r[ca] == *a)
                .collect();
            if rows.is_empty() {
                continue;
            }
            let mut row = vec![m.clone(), a.to_string(), rows.len().to_string()];
            for &c in &cols {
                let v: Vec<f64> = rows
                    .iter()
                    .map(|r| trials.num(&r[c]))
                    .collect::<Result<Vec<_>>>()?
                    .into_iter()
                    .filter(|x| x.is_finite())
                    .collect();
                row.push(f(mean_std(&v).0, 4));
            }
            t.row(row);
        }
    }
    Ok(t)
}
