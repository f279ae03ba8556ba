//! Tables and figures of the navigation benchmark: `navigation/trials.csv` (one row per trial),
//! `navigation/logs/<trial>.csv` (its per-step log), `navigation/cvar_maps.csv` (what each
//! method's CVaR maps say), `navigation/summary.csv` and `navigation/navigation.png` (the paper's
//! navigation figure). Summary and figure are redrawn from trials.csv alone.

use std::collections::BTreeMap;
use std::path::Path;

use super::figures::{NavSeries, draw_navigation};
use super::schema::{TRIALS, names};
use super::table::{Table, f, mean_std};
use crate::error::{Error, Result};
use crate::navigate::{NavOutcome, TrialResult};
use crate::plan::PlanStep;
use crate::sim::EndReason;
use crate::storage::CsvFile;

/// Failure kinds counted in summary.csv, in column order.
pub const FAILURES: [EndReason; 6] = [
    EndReason::AttitudeLimit,
    EndReason::Rollover,
    EndReason::Stuck,
    EndReason::LeftMap,
    EndReason::TimeLimit,
    EndReason::NonFinite,
];

/// Writes trials.csv, the per-trial logs, cvar_maps.csv, summary.csv and navigation.png.
pub fn write_navigation_report(out: &Path, o: &NavOutcome) -> Result<String> {
    let dir = out.join("navigation");
    let mut t = Table::new(&names(&TRIALS));
    for r in &o.results {
        let ok = r.success();
        let mut row = vec![
            r.trial.method.clone(),
            format!("{}", r.trial.alpha),
            r.trial.map_id.to_string(),
            r.trial.pair.to_string(),
            u8::from(ok).to_string(),
            r.end.name().to_string(),
            if ok {
                f(r.duration_s as f64, 2)
            } else {
                "nan".into()
            },
            f(r.duration_s as f64, 2),
            f(r.path_length_m as f64, 3),
            f(r.max_roll_deg as f64, 3),
            f(r.max_pitch_deg as f64, 3),
            f(r.final_distance_m as f64, 3),
            f(r.ood_fraction as f64, 4),
            f(r.pair.start[0], 3),
            f(r.pair.start[1], 3),
            f(r.pair.goal[0], 3),
            f(r.pair.goal[1], 3),
            r.model_key.clone(),
        ];
        row.extend(stuck_cells(r));
        row.extend(handover_cells(r));
        t.row(row);
        let mut log = Table::new(&PlanStep::COLUMNS);
        for s in &r.log {
            log.row(s.values().iter().map(|&v| f(v as f64, 4)).collect());
        }
        log.write(&dir.join("logs").join(format!("{}.csv", r.trial.key())))?;
    }
    t.write(&dir.join("trials.csv"))?;

    let mut m = Table::new(&[
        "source",
        "map",
        "alpha",
        "mean_cvar_psi1",
        "mean_cvar_psi2",
        "mean_cvar_roll_deg",
        "mean_cvar_pitch_deg",
        "frac_over_attitude_limit",
        "frac_ood",
    ]);
    for s in &o.map_stats {
        m.row(vec![
            s.source.clone(),
            s.map_id.to_string(),
            format!("{}", s.alpha),
            f(s.mean[0], 4),
            f(s.mean[1], 4),
            f(s.mean[2], 3),
            f(s.mean[3], 3),
            f(s.frac_over_limit, 4),
            f(s.frac_ood, 4),
        ]);
    }
    m.write(&dir.join("cvar_maps.csv"))?;
    summary_from_csv(&dir, &o.methods)
}

/// The stuck diagnosis's cells of trials.csv ("none" and NaN for a trial not stuck).
fn stuck_cells(r: &TrialResult) -> Vec<String> {
    let mut v = vec![r.stuck.map_or("none", |s| s.name()).to_string()];
    let digits = [3, 3, 2, 4, 2, 2, 3, 2];
    let values = r.stuck.map_or([f32::NAN; 8], |s| s.values());
    v.extend(values.iter().zip(digits).map(|(&x, d)| f(x as f64, d)));
    v
}

/// The hand-over along the driven path: the mean learned weight per parameter over the
/// replanning steps on the map, and the share of those steps where the CVaR differs from the
/// physics prior's by more than [`OFF_PRIOR`] on some parameter (NaN where the source has no
/// weights or no prior values).
fn handover_cells(r: &TrialResult) -> Vec<String> {
    let mean = |k: usize| {
        let w: Vec<f64> = r
            .log
            .iter()
            .map(|s| s.weight[k] as f64)
            .filter(|w| w.is_finite())
            .collect();
        mean_std(&w).0
    };
    let mut v: Vec<String> = (0..4).map(|k| f(mean(k), 4)).collect();
    let on: Vec<bool> = r
        .log
        .iter()
        .filter(|s| s.prior_cvar.iter().chain(&s.cvar).all(|x| x.is_finite()))
        .map(|s| (0..4).any(|k| (s.cvar[k] - s.prior_cvar[k]).abs() > OFF_PRIOR[k]))
        .collect();
    let share = match on.is_empty() {
        true => f64::NAN,
        false => on.iter().filter(|&&x| x).count() as f64 / on.len() as f64,
    };
    v.push(f(share, 4));
    v
}

/// How far a CVaR value must lie from the physics prior's to count as the model's own: 0.05
/// of traction (psi1, psi2) and 2 degrees of roll or pitch.
pub const OFF_PRIOR: [f32; 4] = [0.05, 0.05, 0.034_906_6, 0.034_906_6];

/// One (method, alpha) cell of trials.csv.
#[derive(Default)]
struct Group {
    n: usize,
    ok: usize,
    times: Vec<f64>,
    fails: BTreeMap<String, usize>,
    lengths: Vec<f64>,
}

/// trials.csv's rows grouped by (the method's place in `order`, method, alpha bits).
fn group_trials(csv: &CsvFile, order: &[String]) -> Result<BTreeMap<(usize, String, u64), Group>> {
    let col = |n: &str| csv.col(n);
    let (cm, ca, cs, ce, ct, cl) = (
        col("method")?,
        col("alpha")?,
        col("success")?,
        col("end")?,
        col("time_to_goal_s")?,
        col("path_length_m")?,
    );
    let mut groups: BTreeMap<(usize, String, u64), Group> = BTreeMap::new();
    for (line, rec) in csv.rows.iter().enumerate() {
        let method = rec[cm].to_string();
        let order = order.iter().position(|m| *m == method).ok_or_else(|| {
            Error::bad_input(
                &csv.path,
                format!("row {}: unknown method '{method}'", line + 2),
            )
        })?;
        let alpha = csv.num(&rec[ca])?;
        let g = groups.entry((order, method, alpha.to_bits())).or_default();
        g.n += 1;
        g.lengths.push(csv.num(&rec[cl])?);
        if &rec[cs] == "1" {
            g.ok += 1;
            g.times.push(csv.num(&rec[ct])?);
        } else {
            *g.fails.entry(rec[ce].to_string()).or_default() += 1;
        }
    }
    if groups.is_empty() {
        return Err(Error::bad_input(&csv.path, "has no trials"));
    }
    Ok(groups)
}

/// summary.csv, navigation.png, paired.csv and headroom.csv from trials.csv alone (used by
/// `navigate` and `report`); returns a printable summary.
pub fn summary_from_csv(dir: &Path, order: &[String]) -> Result<String> {
    let trials = CsvFile::read(&dir.join("trials.csv"))?;
    let groups = group_trials(&trials, order)?;
    super::paired::write_power(dir, &trials, order)?;
    super::nav_diagnostics::write_stuck_tables(dir, &trials, order)?;
    super::nav_diagnostics::handover_table(&trials, order)?.write(&dir.join("handover.csv"))?;
    let mut header = vec![
        "method",
        "alpha",
        "n_trials",
        "success_rate",
        "time_to_goal_mean",
        "time_to_goal_std",
        "n_success",
    ];
    let fail_cols: Vec<String> = FAILURES.iter().map(|e| format!("n_{}", e.name())).collect();
    header.extend(fail_cols.iter().map(String::as_str));
    header.extend(["path_length_mean_m", "reference"]);
    let mut t = Table::new(&header);
    let mut series: Vec<NavSeries> = Vec::new();
    let mut text = String::new();
    for ((_, method, a_bits), g) in &groups {
        let Group {
            n,
            ok,
            times,
            fails,
            lengths,
        } = g;
        let alpha = f64::from_bits(*a_bits);
        let (tm, ts) = mean_std(times);
        let rate = *ok as f64 / *n as f64;
        let mut row = vec![
            method.clone(),
            format!("{alpha}"),
            n.to_string(),
            f(rate, 4),
            f(tm, 2),
            f(ts, 2),
            ok.to_string(),
        ];
        row.extend(
            FAILURES
                .iter()
                .map(|e| fails.get(e.name()).copied().unwrap_or(0).to_string()),
        );
        row.push(f(mean_std(lengths).0, 2));
        row.push(u8::from(crate::method::is_reference(method)).to_string());
        t.row(row);
        if series.last().is_none_or(|(m, _)| m != method) {
            series.push((method.clone(), Vec::new()));
        }
        series
            .last_mut()
            .expect("pushed above")
            .1
            .push((alpha, rate, tm, ts));
        let fails_txt: Vec<String> = fails.iter().map(|(k, v)| format!("{k} {v}")).collect();
        text.push_str(&format!(
            "    {method:<14} alpha {alpha:<4} success {ok:>3}/{n:<3} ({:>5.1} %)  time to goal {tm:>6.1} +- {ts:>5.1} s  failures: {}\n",
            100.0 * rate,
            if fails_txt.is_empty() {
                "none".to_string()
            } else {
                fails_txt.join(", ")
            }
        ));
    }
    t.write(&dir.join("summary.csv"))?;
    draw_navigation(&dir.join("navigation.png"), &series)?;
    Ok(text)
}
