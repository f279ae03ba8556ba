//! The vehicle calibration drive of an arena scenario, and the ramp drive of a rock-map car whose
//! prior is fitted to one (`[prior] fit = "calibration"` or `"validated"`, `[prior.calibration]`,
//! at `trials.speed_mps`, no vegetation patches). The "vehicle characteristics" the paper
//! fits its hardware prior to (sec. hw_results: s_max "empirically tuned" to 30 degrees, h_max
//! to 0.2 m, "slightly greater than the 0.15 m wheel diameter"). The arena's training drives
//! are flat (floor and turf), so they cannot show how slope or tall vegetation slows the car;
//! `generate` therefore also drives the arena's car, at the arena's command speeds (the lowest,
//! middle and highest of `arena.drive_speed_mps`), on two kinds of test piece:
//!
//! - uniform vegetation patches of each height of `arena.calibration.heights_m`, at the bushes'
//!   stem density and the vegetation's tyre friction, straight ahead: psi1 = achieved /
//!   commanded speed;
//! - straight planar ramps of each slope of `arena.calibration.slopes_deg` on the floor, heading
//!   uphill: psi1 from a straight drive, psi2 = achieved / commanded yaw rate (`v tan(delta) /
//!   L`) from a drive at the constant steering angle `arena.calibration.steer_deg`.
//!
//! On rock maps the car also drives straight up steps of each height of
//! `prior.calibration.step_heights_m` (a flat piece, then a face one cell wide, then flat
//! again): the rows are the drive's own dataset samples (`episode_samples`, the trials' stuck
//! rule and all) whose footprint holds the step's face, so a step enters the fit as
//! the per-wheel slopes the prior sees on the rock maps (central differences over one wheel
//! radius either side: a step of height h reads as atan(h / 2r) at a wheel on its edge), with
//! the psi1 the dataset would record there.
//!
//! Each ratio of the ramp and vegetation drives is measured over the window from `dataset.warmup_s` (the dataset's own start-up
//! cut) to the end of the drive, as achieved over commanded progress (distance up the ramp or
//! across the patch, heading change), clipped to [0, 1] as the dataset's targets are: a car
//! that stalls, slides back or rolls over makes no progress, so it scores 0 rather than the
//! speed of its fall. A turning car's heading leaves the fall line, so psi2's row also records
//! the mean absolute slope along the car's heading over the same window, which is what the
//! prior's `s_i` is; the angular limit is fitted to that. `prior::fit` turns the rows into the arena's fitted limits. Every drive is
//! independent and deterministic (no random draw), so the rows do not depend on the thread
//! count.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::{
    ArenaConfig, CalibrationConfig, DatasetConfig, Scenario, SimConfig, Split, TrialConfig,
    VehicleConfig,
};
use crate::dataset::{FeatureLayout, episode_samples};
use crate::sim::{CarState, Command, Driver, Episode, run_episode};
use crate::terrain::{Map, Semantic, SpawnPose};

/// One vegetation drive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VegRow {
    /// Vegetation height of the patch.
    pub height_m: f64,
    /// Stem density of the patch.
    pub density: f64,
    /// Tyre friction on the patch.
    pub friction: f64,
    /// Commanded speed.
    pub command_m_s: f64,
    /// Achieved / commanded speed.
    pub psi1: f64,
}

/// One ramp slope at one command speed (a straight and a turning drive).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SlopeRow {
    /// The ramp's slope.
    pub slope_deg: f64,
    /// Commanded speed.
    pub command_m_s: f64,
    /// Achieved / commanded speed, driving straight uphill.
    pub psi1: f64,
    /// Achieved / commanded yaw rate at the constant steering angle.
    pub psi2: f64,
    /// Mean absolute slope along the heading during the turning drive's window.
    pub psi2_heading_slope_deg: f64,
}

/// One dataset sample of a step drive with the step's face within the footprint's length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepRow {
    /// The step's height.
    pub height_m: f64,
    /// Commanded speed.
    pub command_m_s: f64,
    /// The sample's time in the drive.
    pub t_s: f64,
    /// The sample's psi1 (the dataset's target).
    pub psi1: f64,
    /// The prior's slope input under each wheel (1 front-left, 2 rear-left, 3 rear-right,
    /// 4 front-right), degrees.
    pub slope_deg: [f64; 4],
    /// Whether the drive got its rear wheels over the step.
    pub climbed: bool,
}

/// The calibration drives of an arena scenario, in the order of the configured grids (heights
/// or slopes, then command speeds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Calibration {
    /// The vegetation drives.
    pub veg: Vec<VegRow>,
    /// The ramp drives.
    pub slope: Vec<SlopeRow>,
    /// The step drives' samples with the face within the footprint (rock maps only), drive by
    /// drive in grid order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub step: Vec<StepRow>,
    /// The [`Rig::key`] of the settings that drove them (0 on an arena).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub key: u64,
}

fn is_zero(k: &u64) -> bool {
    *k == 0
}

/// What the calibration drives read of a scenario: the car, its physics, the trials' endings
/// (the drives set their own time and stuck limits), the samples' warm-up (the start of each
/// measuring window), the grids and the command speeds, and, on an arena, the bushes' stem
/// density (the vegetation drives; none on rock maps).
#[derive(Debug, Clone)]
pub struct Rig<'a> {
    /// The car.
    pub vehicle: &'a VehicleConfig,
    /// Physics stepping.
    pub sim: &'a SimConfig,
    /// The trials' endings.
    pub trials: &'a TrialConfig,
    /// The samples' settings (`warmup_s` starts each measuring window; the step drives'
    /// samples are the dataset's own).
    pub dataset: &'a DatasetConfig,
    /// The grids, steering angle and drive length.
    pub cal: &'a CalibrationConfig,
    /// The command speeds.
    pub speeds: Vec<f64>,
    /// The stem density of the vegetation patches (None: no vegetation drives).
    pub stem_density: Option<f64>,
    /// The step heights (empty on an arena: no step drives).
    pub steps_m: &'a [f64],
}

impl<'a> Rig<'a> {
    /// The parts of scenario `sc`: an arena's `[arena.calibration]` at its command speeds, or,
    /// on rock maps whose `[prior] fit` needs it, `[prior.calibration]` (ramps only) at
    /// `trials.speed_mps`; None otherwise.
    pub fn of(sc: &'a Scenario) -> Option<Rig<'a>> {
        let (cal, speeds, stem_density, steps_m): (_, _, _, &[f64]) = match &sc.arena {
            Some(a) => (
                &a.calibration,
                command_speeds(a),
                Some(a.bush_stem_density),
                &[],
            ),
            None if sc.prior.needs_calibration() => {
                let c = &sc.prior.calibration;
                (c, vec![sc.trials.speed_mps], None, &c.step_heights_m)
            }
            None => return None,
        };
        Some(Rig {
            vehicle: &sc.vehicle,
            sim: &sc.sim,
            trials: &sc.trials,
            dataset: &sc.dataset,
            cal,
            speeds,
            stem_density,
            steps_m,
        })
    }

    /// The settings the drives depend on beyond the data's fingerprint: 0 on an arena (its
    /// `[arena.calibration]` is part of the data's fingerprint already), else the hash of the
    /// rock-map drive's settings and speed. The calibration keeps it; a prior fitted to a
    /// calibration of other settings is refused.
    pub fn key(&self) -> u64 {
        if self.stem_density.is_some() {
            return 0;
        }
        let k = serde_json::json!({
            "calibration": self.cal,
            "speeds": self.speeds,
            "steps": self.steps_m,
        });
        crate::config::fnv1a64(k.to_string().as_bytes())
    }

    /// The fastest command speed.
    fn v_max(&self) -> f64 {
        self.speeds.iter().copied().fold(0.0, f64::max)
    }
}

/// The command speeds of the calibration: the lowest, middle and highest speed of the arena's
/// manual drives.
pub fn command_speeds(a: &ArenaConfig) -> Vec<f64> {
    let [lo, hi] = a.drive_speed_mps;
    if hi > lo {
        vec![lo, 0.5 * (lo + hi), hi]
    } else {
        vec![lo]
    }
}

struct Constant(Command);

impl Driver for Constant {
    fn command(&mut self, _t_s: f64, _s: &CarState) -> Command {
        self.0
    }
}

/// The radius of the turning drive's circle, `L / tan(delta)`.
fn turn_radius_m(rig: &Rig) -> f64 {
    rig.vehicle.wheelbase_m / rig.cal.steer_deg.to_radians().tan().max(1e-3)
}

/// A test piece (a plane rising along +x at `slope_deg`, vegetation `(height, density)` on
/// every cell or none) long enough for the fastest drive and wide enough for the turning
/// drive's circle; the car starts one circle radius plus 1 m from the western edge.
fn piece(rig: &Rig, slope_deg: f64, veg: Option<(f64, f64)>) -> Map {
    let cell = 0.05;
    let r = turn_radius_m(rig);
    let len = r + 1.0 + rig.v_max() * rig.cal.duration_s + 2.0;
    let width = 4.0 * r + 2.0;
    let (nx, ny) = (
        (len / cell).ceil() as usize + 1,
        (width / cell).ceil() as usize + 1,
    );
    let mut m = Map::flat(0, Split::Train, nx, ny, cell);
    let k = slope_deg.to_radians().tan();
    for iy in 0..ny {
        for ix in 0..nx {
            let i = iy * nx + ix;
            m.elevation_m[i] = (k * ix as f64 * cell) as f32;
            if let Some((h, rho)) = veg {
                m.semantic[i] = Semantic::Vegetation;
                m.veg_height_m[i] = h as f32;
                m.veg_density[i] = rho as f32;
            }
        }
    }
    m
}

fn drive(rig: &Rig, map: &Map, speed: f64, steer_rad: f64) -> Episode {
    let trials = TrialConfig {
        time_limit_s: rig.cal.duration_s,
        // The drive runs its whole length: a stalled car is what it measures.
        stuck_time_s: f64::INFINITY,
        ..rig.trials.clone()
    };
    let spawn = SpawnPose {
        x_m: turn_radius_m(rig) + 1.0,
        y_m: 0.5 * (map.ny - 1) as f64 * map.cell_m,
        yaw_rad: 0.0,
    };
    let mut d = Constant(Command {
        speed_mps: speed,
        steer_rad,
    });
    run_episode(map, rig.vehicle, rig.sim, &trials, spawn, &mut d)
}

/// The log entries of the measuring window, from `t0` on (none when the drive ended before).
fn window(e: &Episode, t0: f64) -> &[crate::sim::StepLog] {
    let first = e.log.partition_point(|s| (s.t_s as f64) < t0);
    &e.log[first..]
}

/// Uphill progress over the window `[t0, duration]` against the commanded distance: the
/// along-slope distance the chassis moved along +x, over `speed * (duration - t0)`. A drive
/// that ended early (rolled over, left the piece) makes no progress after its end, and a car
/// that slid back or tipped over backwards makes none at all, so this is the achieved /
/// commanded speed of a car that keeps driving, and 0 of one that cannot.
fn progress_ratio(e: &Episode, t0: f64, duration: f64, speed: f64, slope_deg: f64) -> f64 {
    let w = window(e, t0);
    let (Some(a), Some(b)) = (w.first(), w.last()) else {
        return 0.0;
    };
    let along = (b.pos_m[0] - a.pos_m[0]) as f64 / slope_deg.to_radians().cos();
    unit_ratio(along / (speed * (duration - t0)))
}

/// `r` clipped to [0, 1] (a negative ratio, -0 included, is 0).
fn unit_ratio(r: f64) -> f64 {
    if r > 0.0 { r.min(1.0) } else { 0.0 }
}

/// Heading change over the window against the commanded one (`commanded_rps * (duration -
/// t0)`), the yaw unwrapped step by step; no turning after an early end.
fn turning_ratio(e: &Episode, t0: f64, duration: f64, commanded_rps: f64) -> f64 {
    let turned: f64 = window(e, t0)
        .windows(2)
        .map(|p| {
            let d = (p[1].rpy_rad[2] - p[0].rpy_rad[2]) as f64;
            (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
        })
        .sum();
    unit_ratio(turned / (commanded_rps * (duration - t0)))
}

fn veg_row(rig: &Rig, density: f64, height_m: f64, speed: f64) -> VegRow {
    let map = piece(rig, 0.0, Some((height_m, density)));
    let e = drive(rig, &map, speed, 0.0);
    let (t0, t1) = (rig.dataset.warmup_s, rig.cal.duration_s);
    let v = rig.vehicle;
    VegRow {
        height_m,
        density,
        friction: v.vegetation_friction.unwrap_or(v.friction),
        command_m_s: speed,
        psi1: progress_ratio(&e, t0, t1, speed, 0.0),
    }
}

fn slope_row(rig: &Rig, slope_deg: f64, speed: f64) -> SlopeRow {
    let map = piece(rig, slope_deg, None);
    let (t0, t1) = (rig.dataset.warmup_s, rig.cal.duration_s);
    let straight = drive(rig, &map, speed, 0.0);
    let delta = rig.cal.steer_deg.to_radians();
    let turning = drive(rig, &map, speed, delta);
    let commanded = speed * delta.tan() / rig.vehicle.wheelbase_m;
    let k = slope_deg.to_radians().tan();
    // The plane rises along +x: along a heading yaw its slope is atan(k |cos yaw|).
    let w = window(&turning, t0);
    let heading_slope = w
        .iter()
        .map(|s| (k * (s.rpy_rad[2] as f64).cos().abs()).atan().to_degrees())
        .sum::<f64>()
        / w.len().max(1) as f64;
    SlopeRow {
        slope_deg,
        command_m_s: speed,
        psi1: progress_ratio(&straight, t0, t1, speed, slope_deg),
        psi2: turning_ratio(&turning, t0, t1, commanded),
        psi2_heading_slope_deg: if w.is_empty() {
            slope_deg
        } else {
            heading_slope
        },
    }
}

/// The (value, command speed) pairs of a calibration grid, values first.
fn grid(xs: &[f64], speeds: &[f64]) -> Vec<(f64, f64)> {
    xs.iter()
        .flat_map(|&x| speeds.iter().map(move |&v| (x, v)))
        .collect()
}

/// The vegetation drives of `rig` (every height at every command speed; none without a stem
/// density), in parallel, one drive per task.
pub fn vegetation_drives(rig: &Rig) -> Vec<VegRow> {
    let Some(density) = rig.stem_density else {
        return Vec::new();
    };
    grid(&rig.cal.heights_m, &rig.speeds)
        .into_par_iter()
        .map(|(h, v)| veg_row(rig, density, h, v))
        .collect()
}

/// The ramp drives of `rig` (every slope at every command speed).
pub fn slope_drives(rig: &Rig) -> Vec<SlopeRow> {
    grid(&rig.cal.slopes_deg, &rig.speeds)
        .into_par_iter()
        .map(|(s, v)| slope_row(rig, s, v))
        .collect()
}

/// A step test piece: flat ground, then a face one cell wide rising `height_m` along +x at
/// `face_x_m`, then flat again; long enough for the car to cross the face at full speed and
/// run on to the drive's end, and wide enough for its footprint and the edge margin.
fn step_piece(rig: &Rig, height_m: f64, face_x_m: f64, duration_s: f64) -> Map {
    let cell = 0.05;
    let v = rig.vehicle;
    let len =
        face_x_m + rig.v_max() * duration_s + v.half_diagonal_m() + rig.trials.edge_margin_m + 2.0;
    let width = v.footprint_width_m + 2.0 * rig.trials.edge_margin_m + 2.0;
    let (nx, ny) = (
        (len / cell).ceil() as usize + 1,
        (width / cell).ceil() as usize + 1,
    );
    let mut m = Map::flat(0, Split::Train, nx, ny, cell);
    for iy in 0..ny {
        for ix in 0..nx {
            if ix as f64 * cell >= face_x_m {
                m.elevation_m[iy * nx + ix] = height_m as f32;
            }
        }
    }
    m
}

/// The step drive at `height_m` and `speed`: straight ahead, the face where the front wheels
/// meet it about half a second after the warm-up at full speed; the drive lasts the
/// calibration's duration plus the trials' stuck time, and stops as the trials do (stuck,
/// rolled over, off the piece), so a stall is recorded once, as in the dataset.
fn step_rows(rig: &Rig, height_m: f64, speed: f64) -> Vec<StepRow> {
    let v = rig.vehicle;
    let x0 = v.half_diagonal_m() + rig.trials.edge_margin_m + 1.0;
    let face = x0 + 0.5 * v.wheelbase_m + v.wheel_radius_m + speed * (rig.dataset.warmup_s + 0.5);
    let duration = rig.cal.duration_s + rig.trials.stuck_time_s;
    let map = step_piece(rig, height_m, face, duration);
    let trials = TrialConfig {
        time_limit_s: duration,
        ..rig.trials.clone()
    };
    let spawn = SpawnPose {
        x_m: x0,
        y_m: 0.5 * (map.ny - 1) as f64 * map.cell_m,
        yaw_rad: 0.0,
    };
    let mut d = Constant(Command {
        speed_mps: speed,
        steer_rad: 0.0,
    });
    let e = run_episode(&map, v, rig.sim, &trials, spawn, &mut d);
    let layout = FeatureLayout::new(rig.dataset, v);
    let s = episode_samples(&map, 0, &e, &layout, rig.dataset, v);
    let climbed = e
        .log
        .last()
        .is_some_and(|l| l.pos_m[0] as f64 - 0.5 * v.wheelbase_m - v.wheel_radius_m > face);
    let n = super::N_PRIOR_INPUTS;
    // The face within the footprint's length: under a wheel, or under the body only (a step
    // taller than the bumper stops the car before its wheels reach it).
    let reach = 0.5 * v.footprint_length_m;
    (0..s.len())
        .filter(|&i| s.mask[i] & 1 != 0 && (s.pose[i * 6] as f64 - face).abs() <= reach)
        .map(|i| {
            let slope = &s.prior[i * n..i * n + 4];
            StepRow {
                height_m,
                command_m_s: speed,
                t_s: s.t_s[i] as f64,
                psi1: s.targets[i * 4] as f64,
                slope_deg: std::array::from_fn(|w| (slope[w] as f64).to_degrees()),
                climbed,
            }
        })
        .collect()
}

/// The step drives of `rig` (every height at every command speed; none on an arena), their
/// rows drive by drive in grid order.
pub fn step_drives(rig: &Rig) -> Vec<StepRow> {
    let drives: Vec<Vec<StepRow>> = grid(rig.steps_m, &rig.speeds)
        .into_par_iter()
        .map(|(h, v)| step_rows(rig, h, v))
        .collect();
    drives.concat()
}

/// Runs the calibration drives of `rig`.
pub fn run_calibration(rig: &Rig) -> Calibration {
    Calibration {
        veg: vegetation_drives(rig),
        slope: slope_drives(rig),
        step: step_drives(rig),
        key: rig.key(),
    }
}
