//! Our car's physics speed beside other engines' (`scripts/compare-baselines.sh`): the same
//! rock map, car and sinusoidal drive, here in rapier and in `benches/baselines/engine_car.py`
//! in MuJoCo and PyBullet.
//!
//! `cargo run --release --example engine_speed -- export DIR` writes the task: `DIR/map.npz`
//! (`heights`, ny x nx node heights in metres, row iy north of row iy - 1, column ix east of
//! column ix - 1, with `cell_m`) and `DIR/task.json` (the vehicle, the step, the spawns and the
//! drive). `... -- time [SUBSTEPS]` drives our multibody car (the model the other engines
//! build) through the task on one thread (at the default solver substeps, or `SUBSTEPS`) and
//! prints one JSON line: physics steps, wall seconds of stepping and of those the seconds inside
//! the engine's step call, and where each drive ended. `... -- time ball_cast` drives the
//! ball-cast car, the harness's default, whose "engine" seconds are rapier's step and the
//! car's own wheel sweeps and impulses (`BallCar::apply`), its contact model.

use std::f64::consts::TAU;
use std::path::Path;
use std::time::Instant;

use pietra::Split;
use pietra::config::{SimConfig, TerrainConfig, VehicleConfig};
use pietra::npz::{NpyArray, write_npz};
use pietra::sim::{BallCar, Car, Command, SimWorld};
use pietra::terrain::{Map, generate_map};

/// The task: a test-split rock map of quick's seed, four of its spawn poses, 20 s each.
const SEED: u64 = 2024;
const MAP_ID: usize = 20;
const DRIVES: usize = 4;
const DURATION_S: f64 = 20.0;
/// A drive ends early when the chassis centre comes this close to the map's edge (the engines
/// would otherwise time a car falling off the terrain).
const EDGE_M: f64 = 2.0;
/// The dataset drives' speed and a steering sinusoid inside their ranges.
const SPEED_MPS: f64 = 2.0;
const STEER_AMPLITUDE_DEG: f64 = 20.0;
const STEER_PERIOD_S: f64 = 6.0;

fn map() -> Map {
    generate_map(&TerrainConfig::default(), SEED, MAP_ID, Split::Test, DRIVES)
}

fn command(t_s: f64) -> Command {
    Command {
        speed_mps: SPEED_MPS,
        steer_rad: STEER_AMPLITUDE_DEG.to_radians() * (TAU * t_s / STEER_PERIOD_S).sin(),
    }
}

fn export(dir: &Path) -> Result<(), Box<dyn std::error::Error>> {
    std::fs::create_dir_all(dir)?;
    let m = map();
    let heights = NpyArray::f32(&[m.ny, m.nx], m.elevation_m.clone());
    let cell = NpyArray::new(&[1], pietra::npz::NpyData::F64(vec![m.cell_m]));
    write_npz(
        &dir.join("map.npz"),
        &[("heights", heights), ("cell_m", cell)],
    )?;
    let sim = SimConfig::default();
    let spawns: Vec<[f64; 3]> = m.spawns.iter().map(|s| [s.x_m, s.y_m, s.yaw_rad]).collect();
    let task = serde_json::json!({
        "map": format!("rock map {MAP_ID} (test split) of seed {SEED}, terrain defaults"),
        "vehicle": VehicleConfig::default(),
        "dt_s": sim.dt_s,
        "solver_iterations": sim.solver_iterations,
        "spawns": spawns,
        "duration_s": DURATION_S,
        "speed_mps": SPEED_MPS,
        "steer_amplitude_deg": STEER_AMPLITUDE_DEG,
        "steer_period_s": STEER_PERIOD_S,
        "edge_m": EDGE_M,
    });
    std::fs::write(dir.join("task.json"), serde_json::to_string_pretty(&task)?)?;
    Ok(())
}

/// The car `time` drives.
enum AnyCar {
    Multibody(Car),
    BallCast(BallCar),
}

impl AnyCar {
    fn pos(&self, w: &SimWorld) -> [f64; 3] {
        match self {
            AnyCar::Multibody(c) => c.state(w).pos_m,
            AnyCar::BallCast(c) => c.state(w).pos_m,
        }
    }
}

fn time(substeps: usize, ball_cast: bool) -> serde_json::Value {
    let m = map();
    let sim = SimConfig {
        solver_iterations: substeps,
        ..SimConfig::default()
    };
    let v = VehicleConfig::default();
    let steps_per_drive = (DURATION_S / sim.dt_s).round() as u64;
    let (mut wall_s, mut engine_s, mut steps, mut ends) = (0.0, 0.0, 0u64, Vec::new());
    let inside = |p: [f64; 3]| {
        let (sx, sy) = (m.size_x_m(), m.size_y_m());
        p[0] > EDGE_M && p[0] < sx - EDGE_M && p[1] > EDGE_M && p[1] < sy - EDGE_M
    };
    for s in &m.spawns {
        let mut w = SimWorld::new(&m, &sim, v.friction);
        let h = |x, y| m.height_at(x, y);
        let mut car = if ball_cast {
            AnyCar::BallCast(BallCar::spawn(&mut w, &v, s.x_m, s.y_m, s.yaw_rad, h))
        } else {
            AnyCar::Multibody(Car::spawn(&mut w, &v, s.x_m, s.y_m, s.yaw_rad, h))
        };
        let t0 = Instant::now();
        let mut path_m = 0.0;
        let mut last = car.pos(&w);
        for i in 0..steps_per_drive {
            let cmd = command(i as f64 * sim.dt_s);
            let ts = match &mut car {
                AnyCar::Multibody(c) => {
                    c.apply(&mut w, cmd, sim.dt_s);
                    Instant::now()
                }
                AnyCar::BallCast(c) => {
                    let ts = Instant::now();
                    c.apply(&mut w, &m, cmd, sim.dt_s, false);
                    ts
                }
            };
            w.step();
            engine_s += ts.elapsed().as_secs_f64();
            let p = car.pos(&w);
            path_m += ((p[0] - last[0]).powi(2) + (p[1] - last[1]).powi(2)).sqrt();
            last = p;
            steps += 1;
            if !inside(p) {
                break;
            }
        }
        wall_s += t0.elapsed().as_secs_f64();
        ends.push(serde_json::json!({"end": last, "path_m": path_m, "edge": !inside(last)}));
    }
    serde_json::json!({
        "engine": "rapier3d",
        "car": if ball_cast { "ball_cast" } else { "multibody" },
        "substeps": substeps,
        "dt_s": sim.dt_s,
        "steps": steps,
        "wall_s": wall_s,
        "engine_wall_s": engine_s,
        "sim_s": steps as f64 * sim.dt_s,
        "drives": ends,
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let r = match args.as_slice() {
        [cmd, dir] if cmd == "export" => export(Path::new(dir)),
        [cmd] if cmd == "time" => {
            println!("{}", time(SimConfig::default().solver_iterations, false));
            Ok(())
        }
        [cmd, car] if cmd == "time" && car == "ball_cast" => {
            println!("{}", time(SimConfig::default().solver_iterations, true));
            Ok(())
        }
        [cmd, n] if cmd == "time" && n.parse::<usize>().is_ok_and(|n| n > 0) => {
            let substeps = n.parse().expect("checked by the guard");
            println!("{}", time(substeps, false));
            Ok(())
        }
        _ => {
            eprintln!("usage: engine_speed export DIR | engine_speed time [SUBSTEPS | ball_cast]");
            std::process::exit(2);
        }
    };
    if let Err(e) = r {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
