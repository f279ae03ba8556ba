//! Building blocks of the car's physical checks (docs/simulator.md): inclined planes, drives at a
//! constant command, means over a time window. `tests/physics.rs` asserts the checks at the
//! default settings; `examples/sim_settings.rs` measures them at others.

use super::{CarState, Command, Driver, Episode, StepLog, run_episode};
use crate::Split;
use crate::config::{SimConfig, TrialConfig, VehicleConfig};
use crate::terrain::{Map, SpawnPose};

/// A driver that always sends the same command.
pub struct Constant(pub Command);

impl Driver for Constant {
    fn command(&mut self, _t: f64, _s: &CarState) -> Command {
        self.0
    }
}

/// A 60 x 60 m plane (301 x 301 nodes at 0.2 m) whose height rises by `slope_x` metres per metre
/// east and `slope_y` per metre north.
pub fn plane(slope_x: f64, slope_y: f64) -> Map {
    let (n, cell) = (301, 0.2);
    let mut m = Map::flat(0, Split::Train, n, n, cell);
    for iy in 0..n {
        for ix in 0..n {
            m.elevation_m[iy * n + ix] =
                (slope_x * ix as f64 * cell + slope_y * iy as f64 * cell) as f32;
        }
    }
    m
}

/// The default car driven for `time_s` from the middle of `map` (30, 30) heading `yaw_rad`, at a
/// constant `speed_mps` and steering `steer_deg`, with the stuck rule off.
pub fn drive(
    map: &Map,
    sim: &SimConfig,
    speed_mps: f64,
    steer_deg: f64,
    yaw_rad: f64,
    time_s: f64,
) -> Episode {
    let trials = TrialConfig {
        time_limit_s: time_s,
        stuck_time_s: 1e9,
        ..TrialConfig::default()
    };
    let spawn = SpawnPose {
        x_m: 30.0,
        y_m: 30.0,
        yaw_rad,
    };
    let mut d = Constant(Command {
        speed_mps,
        steer_rad: steer_deg.to_radians(),
    });
    run_episode(map, &VehicleConfig::default(), sim, &trials, spawn, &mut d)
}

/// The mean of `f` over the log entries with time in `[t0, t1]`; NaN (which fails every
/// comparison) if there are none.
pub fn window_mean(e: &Episode, t0: f32, t1: f32, f: impl Fn(&StepLog) -> f32) -> f64 {
    let v: Vec<f64> = e
        .log
        .iter()
        .filter(|s| s.t_s >= t0 && s.t_s <= t1)
        .map(|s| f(s) as f64)
        .collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

/// The mean forward speed over 4-8 s of an 8 s straight drive at 2 m/s up a 25 degree slope: the
/// climb check, at `sim`'s step and substeps.
pub fn climb_speed(sim: &SimConfig) -> f64 {
    let e = drive(
        &plane(25f64.to_radians().tan(), 0.0),
        sim,
        2.0,
        0.0,
        0.0,
        8.0,
    );
    window_mean(&e, 4.0, 8.0, |s| s.vel_body_mps[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_window_mean_is_nan_over_an_empty_window_and_the_mean_otherwise() {
        let e = drive(&plane(0.0, 0.0), &SimConfig::default(), 0.0, 0.0, 0.0, 0.5);
        assert!(window_mean(&e, 10.0, 20.0, |s| s.t_s).is_nan());
        let m = window_mean(&e, 0.0, 1.0, |s| s.t_s);
        let n = e.log.len() as f64;
        let expected = e.log.iter().map(|s| s.t_s as f64).sum::<f64>() / n;
        assert!((m - expected).abs() < 1e-9, "{m} vs {expected}");
    }

    #[test]
    fn the_plane_rises_by_its_slopes() {
        let m = plane(0.1, -0.2);
        let (x, y) = (10.0, 20.0);
        let h = m.height_at(x, y);
        assert!((h - (0.1 * x - 0.2 * y)).abs() < 1e-4, "{h}");
    }
}
