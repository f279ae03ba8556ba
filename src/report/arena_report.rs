//! The arena's tables and figure (docs/arena.md): `arena/trials.csv` (one row per trial, with
//! the arena's bush height and cover, the ending in the paper's terms and the route taken),
//! `arena/summary.csv` and `arena/arena.png` (success rate and time to goal per method, the
//! paper's hardware figure), redrawn from trials.csv alone; and `arena/paths.png` (the arenas
//! with the shortest and the tallest bushes, every method's path over the semantic map), drawn
//! by `navigate`.

use std::collections::BTreeMap;
use std::path::Path;

use super::figures::{NavSeries, draw_navigation};
use super::schema::{ARENA_TRIALS, names};
use super::table::{Table, f, mean_std};
use crate::config::{ArenaConfig, Scenario};
use crate::error::{Error, Result};
use crate::navigate::TrialResult;
use crate::sim::EndReason;
use crate::storage::CsvFile;
use crate::terrain::arena_draw;

/// The endings of an arena trial, in the paper's terms, in summary column order (success
/// first).
pub const ENDINGS: [&str; 7] = [
    "success",
    "out_of_bounds",
    "roll_violation",
    "pitch_violation",
    "stuck",
    "time_limit",
    "non_finite",
];

/// The routes an arena trial can take.
pub const ROUTES: [&str; 3] = ["vegetation", "ramp", "floor"];

/// The paper's ending of a trial: leaving the arena is out of bounds; passing the roll or the
/// pitch limit (or rolling over) a violation of that limit.
pub fn ending(r: &TrialResult, roll_limit_deg: f64) -> &'static str {
    match r.end {
        EndReason::Goal => "success",
        EndReason::LeftMap => "out_of_bounds",
        EndReason::Rollover => "roll_violation",
        EndReason::AttitudeLimit => {
            if r.max_roll_deg as f64 > roll_limit_deg {
                "roll_violation"
            } else {
                "pitch_violation"
            }
        }
        EndReason::Stuck => "stuck",
        EndReason::TimeLimit => "time_limit",
        EndReason::NonFinite => "non_finite",
    }
}

/// The route of a trial: over the ramp if any replanning position lies on it, else through the
/// vegetation if any lies in the obstacle band, else around it on the floor.
pub fn route(a: &ArenaConfig, r: &TrialResult) -> &'static str {
    let on_ramp = |x: f64, y: f64| a.in_band(x, y) && (a.ramp_y_m[0]..=a.ramp_y_m[1]).contains(&y);
    let pts: Vec<(f64, f64)> = r
        .log
        .iter()
        .map(|s| (s.pos_m[0] as f64, s.pos_m[1] as f64))
        .collect();
    if pts.iter().any(|&(x, y)| on_ramp(x, y)) {
        "ramp"
    } else if pts.iter().any(|&(x, y)| a.in_band(x, y)) {
        "vegetation"
    } else {
        "floor"
    }
}

/// Writes `arena/trials.csv`, `summary.csv` and `arena.png` from the navigation results of an
/// arena scenario; returns a printable summary.
pub fn write_arena_report(sc: &Scenario, out: &Path, results: &[TrialResult]) -> Result<String> {
    let a = sc
        .arena
        .as_ref()
        .ok_or_else(|| Error::Internal("the arena report needs an [arena] scenario".into()))?;
    let dir = out.join("arena");
    let mut t = Table::new(&names(&ARENA_TRIALS));
    // Trials are numbered by their arena (the same 20 arenas for every method).
    let mut maps: Vec<usize> = results.iter().map(|r| r.trial.map_id).collect();
    maps.sort_unstable();
    maps.dedup();
    for r in results {
        let draw = arena_draw(a, sc.scenario.seed, r.trial.map_id);
        let end = ending(r, sc.navigation.attitude_limit_deg);
        let ok = end == "success";
        let number = maps.iter().position(|&m| m == r.trial.map_id).unwrap_or(0)
            * sc.navigation.pairs_per_map
            + r.trial.pair;
        t.row(vec![
            r.trial.method.clone(),
            number.to_string(),
            r.trial.map_id.to_string(),
            f(draw.bush_height_m, 4),
            f(draw.bush_cover, 4),
            (ok as u8).to_string(),
            end.to_string(),
            if ok {
                f(r.duration_s as f64, 2)
            } else {
                "nan".to_string()
            },
            f(r.path_length_m as f64, 3),
            route(a, r).to_string(),
            f(r.max_roll_deg as f64, 2),
            f(r.max_pitch_deg as f64, 2),
            f(r.final_distance_m as f64, 3),
            f(r.ood_fraction as f64, 4),
            r.stuck.map_or("none", |s| s.name()).to_string(),
        ]);
    }
    t.write(&dir.join("trials.csv"))?;
    draw_representative(sc, a, out, results)?;
    summary_from_csv(&dir, &sc.known_nav_methods())
}

/// `arena/paths.png`: the test arenas with the shortest and the tallest bushes, every method's
/// path over the semantic map (drawn by `navigate`, which has the maps and the paths).
fn draw_representative(
    sc: &Scenario,
    a: &ArenaConfig,
    out: &Path,
    results: &[TrialResult],
) -> Result<()> {
    let mut maps: Vec<usize> = results.iter().map(|r| r.trial.map_id).collect();
    maps.sort_unstable();
    maps.dedup();
    let height = |m: usize| arena_draw(a, sc.scenario.seed, m).bush_height_m;
    let (Some(&short), Some(&tall)) = (
        maps.iter()
            .min_by(|x, y| height(**x).total_cmp(&height(**y))),
        maps.iter()
            .max_by(|x, y| height(**x).total_cmp(&height(**y))),
    ) else {
        return Ok(());
    };
    let chosen: Vec<usize> = if short == tall {
        vec![short]
    } else {
        vec![short, tall]
    };
    let terrains = chosen
        .iter()
        .map(|&m| crate::dataset::load_map(out, m, None))
        .collect::<Result<Vec<_>>>()?;
    let panels: Vec<super::arena_figure::ArenaPanel<'_>> = chosen
        .iter()
        .zip(&terrains)
        .map(|(&m, map)| {
            let paths = results
                .iter()
                .filter(|r| r.trial.map_id == m && r.trial.pair == 0)
                .map(|r| {
                    let pts = std::iter::once((r.pair.start[0], r.pair.start[1]))
                        .chain(r.log.iter().map(|s| (s.pos_m[0] as f64, s.pos_m[1] as f64)))
                        .collect();
                    (
                        format!(
                            "{} ({})",
                            r.trial.method,
                            ending(r, sc.navigation.attitude_limit_deg)
                        ),
                        pts,
                    )
                })
                .collect();
            (format!("arena {m}: bushes {:.2} m", height(m)), map, paths)
        })
        .collect();
    super::arena_figure::draw_arena_paths(&out.join("arena").join("paths.png"), &panels, a.goal_m)
}

/// One method's arena trials.
#[derive(Default)]
struct ArenaGroup {
    ends: BTreeMap<String, usize>,
    times: Vec<f64>,
    routes: BTreeMap<String, usize>,
    n: usize,
}

/// `arena/trials.csv`'s rows grouped by (the method's place in `order`, method).
fn group_arena_trials(
    csv: &CsvFile,
    order: &[String],
) -> Result<BTreeMap<(usize, String), ArenaGroup>> {
    let (cm, ce, ct, cr) = (
        csv.col("method")?,
        csv.col("end")?,
        csv.col("time_to_goal_s")?,
        csv.col("route")?,
    );
    let mut groups: BTreeMap<(usize, String), ArenaGroup> = BTreeMap::new();
    for (line, row) in csv.rows.iter().enumerate() {
        let m = row[cm].clone();
        let order = order.iter().position(|x| *x == m).ok_or_else(|| {
            Error::bad_input(
                &csv.path,
                format!("line {}: unknown method '{m}'", line + 2),
            )
        })?;
        let g = groups.entry((order, m)).or_default();
        *g.ends.entry(row[ce].clone()).or_default() += 1;
        *g.routes.entry(row[cr].clone()).or_default() += 1;
        g.n += 1;
        if row[ce] == "success" {
            g.times.push(csv.num(&row[ct])?);
        }
    }
    if groups.is_empty() {
        return Err(Error::bad_input(&csv.path, "has no trials"));
    }
    Ok(groups)
}

/// `arena/summary.csv` and `arena.png` from `arena/trials.csv` alone (used by `navigate` and
/// `report`); returns a printable summary.
pub fn summary_from_csv(dir: &Path, order: &[String]) -> Result<String> {
    let groups = group_arena_trials(&CsvFile::read(&dir.join("trials.csv"))?, order)?;
    let mut t = Table::new(&[
        "method",
        "n_trials",
        "success_rate",
        "time_to_goal_mean",
        "time_to_goal_std",
        "n_out_of_bounds",
        "n_roll_violation",
        "n_pitch_violation",
        "n_stuck",
        "n_time_limit",
        "share_vegetation",
        "share_ramp",
        "share_floor",
        "n_success",
        "n_non_finite",
        "reference",
    ]);
    let mut series: Vec<NavSeries> = Vec::new();
    let mut text = String::new();
    for ((_, m), g) in &groups {
        let ArenaGroup {
            ends,
            times,
            routes,
            n,
        } = g;
        let count = |k: &str| ends.get(k).copied().unwrap_or(0);
        let share = |k: &str| routes.get(k).copied().unwrap_or(0) as f64 / *n as f64;
        let rate = count("success") as f64 / *n as f64;
        let (tm, ts) = mean_std(times);
        t.row(vec![
            m.clone(),
            n.to_string(),
            f(rate, 4),
            f(tm, 2),
            f(ts, 2),
            count("out_of_bounds").to_string(),
            count("roll_violation").to_string(),
            count("pitch_violation").to_string(),
            count("stuck").to_string(),
            count("time_limit").to_string(),
            f(share("vegetation"), 4),
            f(share("ramp"), 4),
            f(share("floor"), 4),
            count("success").to_string(),
            count("non_finite").to_string(),
            u8::from(crate::method::is_reference(m)).to_string(),
        ]);
        series.push((m.clone(), vec![(0.5, rate, tm, ts)]));
        text.push_str(&format!(
            "    {m:<14} success {}/{n}  time to goal {tm:.1} +- {ts:.1} s  out of bounds {}  roll {}  pitch {}  stuck {}  time limit {}  routes: vegetation {:.0} %, ramp {:.0} %, floor {:.0} %\n",
            count("success"),
            count("out_of_bounds"),
            count("roll_violation"),
            count("pitch_violation"),
            count("stuck"),
            count("time_limit"),
            100.0 * share("vegetation"),
            100.0 * share("ramp"),
            100.0 * share("floor"),
        ));
    }
    t.write(&dir.join("summary.csv"))?;
    draw_navigation(&dir.join("arena.png"), &series)?;
    Ok(text)
}
