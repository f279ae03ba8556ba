//! The navigation benchmark's domain: where each method's CVaR maps come from, the seeded
//! start-goal pairs, the trials of a scenario, one closed-loop trial under MPPI and what the
//! CVaR maps say. No file access: the stage (`navigation`) reads and writes through `files`.
//! Nothing here reads a [`Scenario`]: each function takes the typed parts it needs, the trial
//! ones gathered in a [`Drive`].

use crate::config::{
    ArenaConfig, CostToGoKind, ModelConfig, NavigationConfig, RecordSpec, Scenario, SimConfig,
    Split, TrialConfig, VehicleConfig, fnv1a64, user_nav_method,
};
use crate::dataset::N_PRIOR_INPUTS;
use crate::dataset::{Dataset, FeatureLayout, extract_patch};
use crate::error::{Result, Setting};
use crate::plan::{CostToGo, CvarMap, Mppi, MppiConfig, MppiDriver, PlanTrace};
use crate::prior::PhysicsPrior;
use crate::rng::{self, Stage};
use crate::sim::{StepLog, run_episode};
use crate::terrain::{Map, SpawnPose};
use crate::train::Method;
use crate::user_models::UserModel;

pub use crate::navigate::trial::{Pair, Trial, TrialResult};

/// Where a navigation method's CVaR maps come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Source {
    /// The selected model of a learned method.
    Model(Method),
    /// The physics prior itself.
    Physics,
    /// The uniform prior (the same PMF everywhere: a terrain-blind planner).
    Uniform,
    /// A user's ONNX model: entry `i` of the scenario's `[[models]]`.
    User(usize),
    /// The ceiling reference: a plain network trained on the training and the test maps'
    /// trials, ID and OOD (`navigate::oracle`).
    Oracle,
    /// The floor reference: a flat map (full traction, zero attitude everywhere).
    Flat,
    /// A learned evidential method's selected model planning with its heads' softmax alone
    /// (no posterior, no prior): a diagnostic.
    Heads(Method),
}

impl Source {
    /// Name in cvar_maps.csv (a user model's is its name in `models`, the scenario's
    /// `[[models]]`).
    pub fn label(self, models: &[ModelConfig]) -> String {
        match self {
            Source::Model(m) => m.name().to_string(),
            Source::Physics => "Physics prior".to_string(),
            Source::Uniform => "Uniform prior".to_string(),
            Source::User(i) => models[i].name.clone(),
            Source::Oracle => "Oracle".to_string(),
            Source::Flat => "Terrain-blind".to_string(),
            Source::Heads(m) => format!("{} heads-only", m.name()),
        }
    }
}

/// [`nav_method`], with the user models `models` (`NAME`, and `NAME+avoid` for an evidential
/// one) as well.
pub fn nav_source(models: &[ModelConfig], name: &str) -> Option<(Source, bool)> {
    nav_method(name).or_else(|| user_nav_method(models, name).map(|(i, a)| (Source::User(i), a)))
}

/// What a closed-loop trial reads of a scenario: the car and its physics, the planner's and
/// the trials' settings, an arena's fixed task and the seed of the random streams.
/// [`Drive::of`] takes them from a scenario; a caller without one fills them in itself.
#[derive(Debug, Clone, Copy)]
pub struct Drive<'a> {
    /// The car.
    pub vehicle: &'a VehicleConfig,
    /// Physics stepping.
    pub sim: &'a SimConfig,
    /// The planner, the pairs and the trials' limits.
    pub navigation: &'a NavigationConfig,
    /// The episode endings besides the navigation's time and stuck limits.
    pub trials: &'a TrialConfig,
    /// An arena's fixed start, goal and start heading (None: seeded pairs on rock maps).
    pub arena: Option<&'a ArenaConfig>,
    /// The scenario's seed.
    pub seed: u64,
}

impl<'a> Drive<'a> {
    /// The parts of scenario `sc`.
    pub fn of(sc: &'a Scenario) -> Drive<'a> {
        Drive {
            vehicle: &sc.vehicle,
            sim: &sc.sim,
            navigation: &sc.navigation,
            trials: &sc.trials,
            arena: sc.arena.as_ref(),
            seed: sc.scenario.seed,
        }
    }
}

/// The OOD threshold of an evidential user model, as EVORA's: the lowest log evidence it gives
/// a training sample (the training split's ID samples, raw features and their physics prior).
pub fn user_ood_threshold(m: &UserModel, d: &Dataset, phys: &PhysicsPrior) -> Result<f64> {
    let f = d.index.layout.len();
    let idx: Vec<usize> = (0..d.split.len())
        .filter(|&i| d.split[i] == Split::Train && d.is_id(i))
        .collect();
    let x: Vec<f32> = idx
        .iter()
        .flat_map(|&i| d.samples.features[i * f..(i + 1) * f].iter().copied())
        .collect();
    let inputs: Vec<f32> = idx
        .iter()
        .flat_map(|&i| {
            d.samples.prior[i * N_PRIOR_INPUTS..(i + 1) * N_PRIOR_INPUTS]
                .iter()
                .copied()
        })
        .collect();
    let mut prior = vec![0.0f32; idx.len() * 4 * phys.n_bins()];
    phys.pmfs_batch(&inputs, &mut prior);
    let p = m.predict(&x, &prior)?;
    Ok(p.log_evidence
        .iter()
        .filter(|v| v.is_finite())
        .fold(f64::INFINITY, |a, &v| a.min(v as f64)))
}

/// The CVaR-map source a navigation method plans with and whether it avoids OOD cells.
pub fn nav_method(name: &str) -> Option<(Source, bool)> {
    Some(match name {
        "PIETRA" => (Source::Model(Method::Pietra), false),
        "PIETRA+avoid" => (Source::Model(Method::Pietra), true),
        "EVORA" => (Source::Model(Method::Evora), true),
        "PI" => (Source::Model(Method::Pi), false),
        "Vanilla" => (Source::Model(Method::Vanilla), false),
        "Physics prior" => (Source::Physics, false),
        "Uniform prior" => (Source::Uniform, false),
        "Oracle" => (Source::Oracle, false),
        "Terrain-blind" => (Source::Flat, false),
        "PIETRA heads-only" => (Source::Heads(Method::Pietra), false),
        _ => return None,
    })
}

/// The seeded start-goal pairs of `map`: `pairs_per_map` pairs `pair_distance_m` apart, both
/// ends at least `pair_margin_m` inside the map and on ground whose footprint unevenness (facing
/// the other end) is at most `pair_unevenness_factor` x the ID threshold `tau_m`, so that no trial
/// starts high-centred on a boulder or aims at a goal on one.
pub fn pairs(
    drive: &Drive,
    map: &Map,
    layout: &FeatureLayout,
    tau_m: f64,
) -> Result<Vec<Pair>, Setting> {
    use rand::RngExt;
    let n = drive.navigation;
    // An arena's task is its fixed start and goal (pair 0); more pairs repeat it.
    if let Some(a) = drive.arena {
        let p = Pair::new(a.start_m, a.goal_m);
        return Ok(vec![p; n.pairs_per_map]);
    }
    let mut r = rng::stream(drive.seed, Stage::NavPairs, map.id as u64);
    let (m, d) = (n.pair_margin_m, n.pair_distance_m);
    let (w, h) = (map.size_x_m(), map.size_y_m());
    if w <= 2.0 * m || h <= 2.0 * m {
        return Err(Setting::new(
            "navigation.pair_margin_m",
            format!("leaves no room on map {} ({w:.1} m x {h:.1} m)", map.id),
        ));
    }
    let max_u = n.pair_unevenness_factor * tau_m;
    let mut patch = vec![0.0f32; layout.len()];
    let mut smooth =
        |p: [f64; 2], yaw: f64| extract_patch(map, layout, p[0], p[1], yaw, &mut patch) <= max_u;
    let inside = |p: [f64; 2]| p[0] >= m && p[0] <= w - m && p[1] >= m && p[1] <= h - m;
    let mut out = Vec::with_capacity(n.pairs_per_map);
    for _ in 0..n.pairs_per_map {
        let mut found = None;
        for _ in 0..100_000 {
            let start = [r.random_range(m..=w - m), r.random_range(m..=h - m)];
            let a: f64 = r.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let goal = [start[0] + d * a.cos(), start[1] + d * a.sin()];
            if inside(goal) && smooth(start, a) && smooth(goal, a) {
                found = Some(Pair::new(start, goal));
                break;
            }
        }
        out.push(found.ok_or_else(|| {
            Setting::new(
                "navigation.pair_distance_m",
                format!(
                    "no start-goal pair {d} m apart fits on map {} ({w:.1} m x {h:.1} m, {m} m margins, ends at most {max_u:.3} m uneven; see also navigation.pair_unevenness_factor)",
                    map.id
                ),
            )
        })?);
    }
    for (i, t) in n.tasks_on(map.id) {
        out.push(task_pair(drive, map, layout, i, t)?);
    }
    Ok(out)
}

/// The heading from a pair's start to its goal.
fn heading(p: &Pair) -> f64 {
    (p.goal[1] - p.start[1]).atan2(p.goal[0] - p.start[0])
}

/// The tilt of the plane through the map's heights under the footprint at `(x, y, yaw)`, least
/// squares over the footprint cells of `layout`: its pitch (along the heading) and roll (across
/// it), radians.
pub fn footprint_tilt(map: &Map, layout: &FeatureLayout, x: f64, y: f64, yaw: f64) -> (f64, f64) {
    let (c, s) = (yaw.cos(), yaw.sin());
    let mut pts = Vec::new();
    for i in 0..layout.n_long {
        let f = layout.offset(i, 0).0;
        for j in 0..layout.n_lat {
            let l = layout.offset(0, j).1;
            if layout.in_footprint_at(f, l) {
                pts.push((f, l, map.height_at(x + f * c - l * s, y + f * s + l * c)));
            }
        }
    }
    let (mut ata, mut atb) = (
        nalgebra::Matrix3::<f64>::zeros(),
        nalgebra::Vector3::<f64>::zeros(),
    );
    for &(f, l, h) in &pts {
        let r = nalgebra::Vector3::new(1.0, f, l);
        ata += r * r.transpose();
        atb += r * h;
    }
    let k = ata
        .lu()
        .solve(&atb)
        .unwrap_or_else(nalgebra::Vector3::zeros);
    (k[1].atan(), k[2].atan())
}

/// The `i`-th `[[navigation.task]]` `t` on `map` as a pair: both ends inside the map by
/// `navigation.bounds_margin_m` (nearer the edge the car leaves the map at once), and under the
/// footprint (at the start along its heading, at the goal facing away from the start) ground
/// whose fitted plane tilts the car within the attitude limits (steeper: on a cliff, the trial
/// would fail at once). The seeded pairs' bound on the unevenness (relative to the training
/// maps' tau) is not applied: a task is the scenario's choice and may lie on rougher terrain
/// than the training maps (a Verti-Bench world); a car that cannot move from a rough start
/// ends the trial stuck, with its cause.
fn task_pair(
    drive: &Drive,
    map: &Map,
    layout: &FeatureLayout,
    i: usize,
    t: &crate::config::TaskConfig,
) -> Result<Pair, Setting> {
    let n = drive.navigation;
    let (w, h, b) = (map.size_x_m(), map.size_y_m(), n.bounds_margin_m);
    let p = Pair {
        start: t.start,
        goal: t.goal,
        yaw_rad: t.yaw_deg.map(f64::to_radians),
    };
    let towards = heading(&p);
    for (end, q, yaw) in [
        ("start", p.start, p.yaw_rad.unwrap_or(towards)),
        ("goal", p.goal, towards),
    ] {
        let key = format!("navigation.task[{i}].{end}");
        if !(q[0] >= b && q[0] <= w - b && q[1] >= b && q[1] <= h - b) {
            return Err(Setting::new(
                &key,
                format!(
                    "({}, {}) is off map {} or within navigation.bounds_margin_m ({b} m) of its edge ({w:.1} m x {h:.1} m)",
                    q[0], q[1], map.id
                ),
            ));
        }
        let (pitch, roll) = footprint_tilt(map, layout, q[0], q[1], yaw);
        let (pitch, roll) = (pitch.to_degrees(), roll.to_degrees());
        if pitch.abs() > n.pitch_limit_deg() || roll.abs() > n.attitude_limit_deg {
            return Err(Setting::new(
                &key,
                format!(
                    "({}, {}) on map {} tilts the car {pitch:.1} degrees in pitch and {roll:.1} in roll, beyond navigation's attitude limits ({} and {} degrees): the task starts or ends on a cliff",
                    q[0],
                    q[1],
                    map.id,
                    n.pitch_limit_deg(),
                    n.attitude_limit_deg
                ),
            ));
        }
    }
    Ok(p)
}

/// The CVaR maps of one source on one terrain map, one per alpha.
pub(super) struct MapSet {
    pub(super) maps: Vec<CvarMap>,
}

/// Per source, map and alpha: what the CVaR map says (cvar_maps.csv).
#[derive(Debug, Clone, PartialEq)]
pub struct MapStat {
    /// Source name (a learned method or "Physics prior").
    pub source: String,
    /// Map id.
    pub map_id: usize,
    /// Risk tolerance.
    pub alpha: f64,
    /// Mean over cells and headings of the four CVaR values (psi3, psi4 in degrees).
    pub mean: [f64; 4],
    /// Share of (cell, heading) slots whose CVaR roll or pitch exceeds the attitude limit.
    pub frac_over_limit: f64,
    /// Share of slots flagged OOD.
    pub frac_ood: f64,
}

pub(super) fn map_stats(
    source: String,
    map_id: usize,
    set: &MapSet,
    alphas: &[f64],
    limit: f32,
) -> Vec<MapStat> {
    set.maps
        .iter()
        .zip(alphas)
        .map(|(m, &alpha)| {
            let n = (m.nx * m.ny * m.n_yaw).max(1);
            let mut mean = [0.0f64; 4];
            let mut over = 0usize;
            for i in 0..n {
                let v = m.at(i);
                for k in 0..4 {
                    mean[k] += v[k] as f64;
                }
                over += usize::from(v[2] > limit || v[3] > limit);
            }
            for (k, x) in mean.iter_mut().enumerate() {
                *x /= n as f64;
                if k >= 2 {
                    *x = x.to_degrees();
                }
            }
            MapStat {
                source: source.clone(),
                map_id,
                alpha,
                mean,
                frac_over_limit: over as f64 / n as f64,
                frac_ood: m.ood.iter().filter(|&&o| o != 0).count() as f64 / n as f64,
            }
        })
        .collect()
}

/// The test maps the benchmark uses: the first `n_maps` (`navigation.maps`) of the test split.
pub fn nav_maps(n_maps: usize, d: &Dataset) -> Result<Vec<usize>, Setting> {
    let ids: Vec<usize> = d
        .index
        .splits
        .iter()
        .enumerate()
        .filter(|(_, s)| **s == Split::Test)
        .map(|(i, _)| i)
        .take(n_maps)
        .collect();
    if ids.is_empty() {
        return Err(Setting::new(
            "terrain.n_test",
            "navigation needs at least one test map",
        ));
    }
    Ok(ids)
}

/// All trials of the navigation settings `n` on `maps`, in a fixed order (map, pair, alpha,
/// method; methods in the order of `known`, the scenario's
/// [`Scenario::known_nav_methods`]).
pub fn trials(n: &NavigationConfig, known: &[String], maps: &[usize]) -> Vec<Trial> {
    let mut out = Vec::new();
    for &map_id in maps {
        for pair in 0..n.pairs_on(map_id) {
            for &alpha in &n.alphas {
                for m in known.iter().filter(|m| n.methods.contains(m)) {
                    out.push(Trial {
                        method: m.to_string(),
                        alpha,
                        map_id,
                        pair,
                    });
                }
            }
        }
    }
    out
}

/// The stage's fingerprint, what every CVaR map and trial file shares before its source's
/// model checksum goes in: `base` (the data, the physics prior and the seed:
/// [`crate::learn::prior_fingerprint`]) and `[navigation]` `n` without its methods
/// and recordings. A trial depends on its own method's model (its file's checksum), never on
/// which other methods run or how the others were trained, so adding, removing or retraining
/// one method keeps every other method's files, sharded or not.
pub fn fingerprint(n: &NavigationConfig, base: u64) -> u64 {
    let mut n = n.clone();
    n.record = None;
    n.record_rollouts = 0;
    n.methods = Vec::new();
    base ^ fnv1a64(serde_json::to_string(&n).unwrap_or_default().as_bytes()).rotate_left(1)
}

/// One closed-loop trial's task: the trial, the terrain it drives on, the CVaR map it plans
/// on, its start and goal, whether the planner avoids OOD cells, and the model key its result
/// records.
#[derive(Debug, Clone, Copy)]
pub struct TrialTask<'a> {
    /// The trial (method, alpha, map, pair).
    pub trial: &'a Trial,
    /// The terrain.
    pub terrain: &'a Map,
    /// The CVaR map of the trial's method at its alpha.
    pub cmap: &'a CvarMap,
    /// Its start and goal.
    pub pair: Pair,
    /// Whether the planner avoids the map's OOD cells (EVORA, `+avoid` methods).
    pub avoid: bool,
    /// The model the CVaR map came from (its run key), recorded in the result.
    pub model_key: &'a str,
    /// The dataset's footprint (the stuck diagnosis measures the terrain with it).
    pub layout: &'a FeatureLayout,
}

/// Runs one trial of `task` as `drive` says; `trace` sampled rollouts per step are kept for
/// recordings (0: none).
pub fn run_trial(drive: &Drive, task: &TrialTask, trace: usize) -> (TrialResult, Vec<PlanTrace>) {
    let n = drive.navigation;
    let TrialTask {
        trial,
        terrain,
        cmap,
        pair,
        model_key,
        layout,
        ..
    } = *task;
    let goal = [pair.goal[0] as f32, pair.goal[1] as f32];
    let mut driver = planner(drive, task, goal, trace);
    let limits = TrialConfig {
        time_limit_s: n.time_limit_s,
        stuck_time_s: n.stuck_time_s,
        ..drive.trials.clone()
    };
    let spawn = SpawnPose {
        x_m: pair.start[0],
        y_m: pair.start[1],
        // The car starts facing the goal (an arena: at its start heading; a scenario task: at
        // its own, where it has one).
        yaw_rad: match (drive.arena, pair.yaw_rad) {
            (Some(a), _) => a.start_yaw_deg.to_radians(),
            (None, Some(y)) => y,
            (None, None) => heading(&pair),
        },
    };
    let ep = run_episode(
        terrain,
        drive.vehicle,
        drive.sim,
        &limits,
        spawn,
        &mut driver,
    );
    let path = DriveStats::of(&ep.log, pair.start);
    let log = driver.log().to_vec();
    let in_ood = log
        .iter()
        .filter(|s| {
            cmap.index(s.pos_m[0], s.pos_m[1], s.rpy_rad[2])
                .is_some_and(|i| cmap.ood[i] != 0)
        })
        .count();
    let res = TrialResult {
        trial: trial.clone(),
        model_key: model_key.to_string(),
        // Through f32, as stored, so fresh and reloaded results print the same.
        pair: Pair::new(
            pair.start.map(|v| v as f32 as f64),
            pair.goal.map(|v| v as f32 as f64),
        ),
        end: ep.end,
        duration_s: ep.duration_s as f32,
        path_length_m: path.length_m as f32,
        max_roll_deg: path.max_roll_rad.to_degrees(),
        max_pitch_deg: path.max_pitch_rad.to_degrees(),
        final_distance_m: (path.last[0] - goal[0]).hypot(path.last[1] - goal[1]),
        ood_fraction: in_ood as f32 / log.len().max(1) as f32,
        log,
        stuck: (ep.end == crate::sim::EndReason::Stuck)
            .then(|| {
                super::stuck::diagnose(&ep.log, n.stuck_time_s, terrain, drive.vehicle, layout)
            })
            .flatten(),
    };
    (res, driver.traces().to_vec())
}

/// The trial's MPPI driver: the planner at the scenario's settings (its noise from the task,
/// its cost-to-go as `[navigation]` says) tracking `goal` on the task's CVaR map.
fn planner<'a>(
    drive: &Drive,
    task: &TrialTask<'a>,
    goal: [f32; 2],
    trace: usize,
) -> MppiDriver<'a> {
    let n = drive.navigation;
    let cfg = MppiConfig::from_scenario(n, drive.vehicle, task.avoid);
    // Common random numbers: the noise depends on the task (map, pair), not on the method.
    let seed = rng::child_seed(
        drive.seed,
        Stage::Navigate,
        (task.trial.map_id as u64) << 32 | task.trial.pair as u64,
    );
    let mppi = match n.cost_to_go {
        CostToGoKind::Straight => Mppi::new(cfg, seed),
        CostToGoKind::Grid => {
            let f = CostToGo::grid(
                task.cmap,
                goal,
                cfg.roll_max_rad,
                cfg.pitch_max_rad,
                cfg.bounds_margin_m,
            );
            Mppi::new(cfg, seed).with_cost_to_go(f)
        }
    };
    MppiDriver::new(mppi, task.cmap, goal, 1.0 / n.replan_hz)
        .with_attitude_limits(
            n.attitude_limit_deg.to_radians(),
            n.pitch_limit_deg().to_radians(),
        )
        .with_trace(trace)
}

/// What a trial's drive did: its length in the plane, its largest |roll| and |pitch|, and where
/// it ended.
struct DriveStats {
    length_m: f64,
    max_roll_rad: f32,
    max_pitch_rad: f32,
    last: [f32; 2],
}

impl DriveStats {
    /// Over the episode's log, from the trial's start.
    fn of(log: &[StepLog], start: [f64; 2]) -> Self {
        let mut length_m = 0.0f64;
        let (mut max_roll_rad, mut max_pitch_rad) = (0.0f32, 0.0f32);
        let mut prev = [start[0] as f32, start[1] as f32];
        for s in log {
            length_m += ((s.pos_m[0] - prev[0]) as f64).hypot((s.pos_m[1] - prev[1]) as f64);
            prev = [s.pos_m[0], s.pos_m[1]];
            max_roll_rad = max_roll_rad.max(s.rpy_rad[0].abs());
            max_pitch_rad = max_pitch_rad.max(s.rpy_rad[1].abs());
        }
        Self {
            length_m,
            max_roll_rad,
            max_pitch_rad,
            last: prev,
        }
    }
}

/// The trials to record: `n.record`, or by default the first pair of the first map that has one
/// at the first alpha for every method (in the order of `known`, as [`trials`]).
pub fn record_specs(n: &NavigationConfig, known: &[String], maps: &[usize]) -> Vec<RecordSpec> {
    match (&n.record, maps.iter().find(|&&m| n.pairs_on(m) > 0)) {
        (Some(r), _) => r.clone(),
        (None, None) => Vec::new(),
        (None, Some(&map)) => known
            .iter()
            .filter(|m| n.methods.contains(m))
            .map(|m| RecordSpec {
                method: m.to_string(),
                alpha: n.alphas[0],
                map,
                pair: 0,
            })
            .collect(),
    }
}

/// What a trial's recording is tied to: the trial, its source's fingerprint and the number of
/// sampled rollouts drawn.
pub(super) fn recording_tie(t: &Trial, fp: u64, rollouts: usize) -> u64 {
    fp ^ fnv1a64(format!("{} {rollouts}", t.key()).as_bytes())
}
