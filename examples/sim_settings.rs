//! The simulator's physical checks (docs/simulator.md, `tests/physics.rs`) and its speed at other
//! physics step lengths and solver substep counts: the measurement that decides whether a faster
//! setting may replace the default (docs/performance.md, "Navigation speed").
//!
//! `cargo run --release --example sim_settings -- DT_S:SUBSTEPS ...` prints, per setting, each
//! check's measured values beside its limit, whether it passed, and the physics steps per second
//! and simulated seconds per wall second of the car on rock map 20 of the quick seed (one thread).
//! The 25 degree climb is compared with the converged reference, dt 0.01 s at 16 substeps.

use std::time::Instant;

use pietra::Split;
use pietra::config::{SimConfig, TerrainConfig, TrialConfig, VehicleConfig};
use pietra::sim::checks::{climb_speed, drive, plane, window_mean as mean};
use pietra::sim::{CarState, Command, Driver, EndReason, run_episode};
use pietra::terrain::generate_map;

/// A steering sinusoid at 2 m/s, the dataset drives' kind.
struct Sinusoid;
impl Driver for Sinusoid {
    fn command(&mut self, t: f64, _s: &CarState) -> Command {
        Command {
            speed_mps: 2.0,
            steer_rad: 20f64.to_radians() * (std::f64::consts::TAU * t / 6.0).sin(),
        }
    }
}

/// One row: the check, the measured values, the limit, whether it passed.
fn row(check: &str, values: &[f64], limit: &str, pass: bool) {
    let v: Vec<String> = values.iter().map(|v| format!("{v:.3}")).collect();
    println!(
        "| {check} | {} | {limit} | {} |",
        v.join(" / "),
        if pass { "pass" } else { "FAIL" }
    );
}

/// The flat-ground checks: speed tracking and the yaw rate.
fn flat_checks(sim: &SimConfig) -> bool {
    let flat = plane(0.0, 0.0);
    let speeds: Vec<f64> = [1.0, 2.0, 4.0]
        .iter()
        .map(|&v| {
            mean(&drive(&flat, sim, v, 0.0, 0.3, 8.0), 4.0, 8.0, |s| {
                s.vel_body_mps[0]
            }) / v
        })
        .collect();
    let ok_speed = speeds.iter().all(|r| (r - 1.0).abs() < 0.02);
    row(
        "flat speed / command at 1, 2, 4 m/s",
        &speeds,
        "within 2 %",
        ok_speed,
    );
    let l = VehicleConfig::default().wheelbase_m;
    let yaws: Vec<f64> = [5.0f64, 10.0, -10.0]
        .iter()
        .map(|&d| {
            let w = mean(&drive(&flat, sim, 2.0, d, 0.0, 8.0), 4.0, 8.0, |s| {
                s.angvel_rps[2]
            });
            w / (2.0 * d.to_radians().tan() / l)
        })
        .collect();
    let ok_yaw = yaws.iter().all(|r| (r - 1.0).abs() < 0.03);
    row(
        "yaw rate / bicycle at 5, 10, -10 deg",
        &yaws,
        "within 3 %",
        ok_yaw,
    );
    ok_speed && ok_yaw
}

/// The slope checks: uphill speeds, side-slope roll, the 25 degree climb.
fn slope_checks(sim: &SimConfig, reference_climb: f64) -> bool {
    let ups: Vec<f64> = [0.0f64, 10.0, 20.0, 25.0]
        .iter()
        .map(|&d| {
            let e = drive(&plane(d.to_radians().tan(), 0.0), sim, 2.0, 0.0, 0.0, 8.0);
            mean(&e, 4.0, 8.0, |s| s.vel_body_mps[0])
        })
        .collect();
    let ok_up = ups.windows(2).all(|w| w[1] < w[0] - 0.02);
    row(
        "uphill speed at 0, 10, 20, 25 deg",
        &ups,
        "slower and slower",
        ok_up,
    );
    let rolls: Vec<f64> = [5.0f64, 10.0, 15.0]
        .iter()
        .map(|&d| {
            let e = drive(&plane(0.0, d.to_radians().tan()), sim, 0.0, 0.0, 0.0, 4.0);
            mean(&e, 3.0, 4.0, |s| s.rpy_rad[0]).abs().to_degrees() - d
        })
        .collect();
    let ok_roll = rolls.iter().all(|r| r.abs() < 2.0);
    row(
        "side-slope roll - slope at 5, 10, 15 deg",
        &rolls,
        "within 2 deg",
        ok_roll,
    );
    let c = climb_speed(sim) / reference_climb;
    let ok_climb = (c - 1.0).abs() < 0.05;
    row(
        "25 deg climb / dt 0.01 at 16 substeps",
        &[c],
        "within 5 %",
        ok_climb,
    );
    ok_up && ok_roll && ok_climb
}

/// Physics steps per second and the real-time factor on the rock map, with the end of each drive.
fn speed(sim: &SimConfig) -> (f64, f64, bool) {
    let m = generate_map(&TerrainConfig::default(), 2024, 20, Split::Test, 4);
    let trials = TrialConfig {
        time_limit_s: 20.0,
        ..TrialConfig::default()
    };
    let (mut steps, mut wall, mut finite) = (0usize, 0.0, true);
    for s in &m.spawns {
        let t0 = Instant::now();
        let e = run_episode(
            &m,
            &VehicleConfig::default(),
            sim,
            &trials,
            *s,
            &mut Sinusoid,
        );
        wall += t0.elapsed().as_secs_f64();
        steps += (e.duration_s / sim.dt_s).round() as usize;
        finite &= e.end != EndReason::NonFinite;
    }
    (steps as f64 / wall, steps as f64 * sim.dt_s / wall, finite)
}

fn parse(a: &str) -> Option<SimConfig> {
    let (dt, n) = a.split_once(':')?;
    let (dt_s, solver_iterations) = (dt.parse::<f64>().ok()?, n.parse::<usize>().ok()?);
    (dt_s > 0.0 && dt_s <= 0.05 && solver_iterations > 0).then(|| SimConfig {
        dt_s,
        solver_iterations,
        ..SimConfig::default()
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let settings: Option<Vec<SimConfig>> = args.iter().map(|a| parse(a)).collect();
    let Some(settings) = settings.filter(|s| !s.is_empty()) else {
        eprintln!("usage: sim_settings DT_S:SUBSTEPS ... (e.g. 0.01:8 0.02:8; dt in (0, 0.05])");
        std::process::exit(2);
    };
    let reference = climb_speed(&SimConfig {
        dt_s: 0.01,
        solver_iterations: 16,
        ..SimConfig::default()
    });
    for sim in &settings {
        println!(
            "\n## dt {} s, {} substeps\n",
            sim.dt_s, sim.solver_iterations
        );
        println!("| check | measured | required | |\n|---|---|---|---|");
        let ok = flat_checks(sim) & slope_checks(sim, reference);
        let (steps_s, rtf, finite) = speed(sim);
        row(
            "rock map 20, 4 drives of 20 s: finite",
            &[],
            "no non-finite state",
            finite,
        );
        println!(
            "\nall checks: {}; rock map: {steps_s:.0} physics steps/s, {rtf:.1} x real time",
            if ok && finite { "pass" } else { "FAIL" }
        );
    }
}
