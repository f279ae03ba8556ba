//! The calibration of the vegetation drag coefficients (docs/arena.md, "Vegetation drag"):
//! `cargo run --release --example vegetation_drag -- scenarios/arena.toml`.
//!
//! No source measures how fake bushes resist an RC car, so `sim.vegetation.wheel_drag` and
//! `chassis_drag_n_per_m2` are calibrated to the paper's observation instead: vegetation slows
//! the car more the taller it is and stops it near 0.2 m, "slightly greater than the 0.15 m
//! wheel diameter". The rule: both coefficients are multiplied by one factor c (their ratio is
//! kept); c is the smallest factor, by bisection on log c to 0.5 %, at which the scenario's
//! calibration drive (the arena's stem density and vegetation friction, its command speeds)
//! stalls the car at 0.2 m at every command speed, "stalls" meaning psi1 below 1/12, the top
//! of the prior's zero-traction bin. The program prints the scenario's curve, the bisection and
//! the curve at the chosen factor.

use std::path::Path;

use pietra::Scenario;
use pietra::config::VegetationConfig;
use pietra::dataset::{Rig, vegetation_drives};

/// The height at which the car must stall, and the speed ratio that counts as stalled.
const STALL_HEIGHT_M: f64 = 0.2;
const STALLED_PSI1: f64 = 1.0 / 12.0;

fn scaled(v: &VegetationConfig, c: f64) -> VegetationConfig {
    VegetationConfig {
        wheel_drag: v.wheel_drag * c,
        chassis_drag_n_per_m2: v.chassis_drag_n_per_m2 * c,
        ..v.clone()
    }
}

/// The scenario with its calibration heights replaced and its drag scaled by `c`.
fn with(sc: &Scenario, heights: &[f64], c: f64) -> Scenario {
    let mut s = sc.clone();
    s.sim.vegetation = scaled(&sc.sim.vegetation, c);
    if let Some(a) = s.arena.as_mut() {
        a.calibration.heights_m = heights.to_vec();
    }
    s
}

fn print_curve(sc: &Scenario, c: f64) {
    let a = sc.arena.as_ref().expect("an arena scenario");
    let s = with(sc, &a.calibration.heights_m, c);
    let rows = vegetation_drives(&Rig::of(&s).expect("an arena scenario"));
    println!("height_m,command_m_s,psi1 (drag x {c:.4})");
    for r in rows {
        println!("{},{},{:.4}", r.height_m, r.command_m_s, r.psi1);
    }
}

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenarios/arena.toml".into());
    let sc = match Scenario::load(Path::new(&path)) {
        Ok(sc) if sc.arena.is_some() => sc,
        Ok(_) => {
            eprintln!("error: {path}: not an arena scenario");
            std::process::exit(2);
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(e.exit_code());
        }
    };
    let v = &sc.sim.vegetation;
    println!(
        "scenario coefficients: wheel_drag {}, chassis_drag_n_per_m2 {}",
        v.wheel_drag, v.chassis_drag_n_per_m2
    );
    print_curve(&sc, 1.0);
    // The smallest factor that stalls: doubling from the bracket's low end to the first factor
    // that stalls, then bisection between it and the one before.
    let stalls = |c: f64| {
        let s = with(&sc, &[STALL_HEIGHT_M], c);
        let rows = vegetation_drives(&Rig::of(&s).expect("checked above"));
        println!(
            "factor {c:.5}: psi1 at {STALL_HEIGHT_M} m {:?}",
            rows.iter()
                .map(|r| (r.psi1 * 1e4).round() / 1e4)
                .collect::<Vec<_>>()
        );
        rows.iter().all(|r| r.psi1 < STALLED_PSI1)
    };
    let (mut lo, mut hi) = (1.0f64 / 64.0, 1.0f64 / 64.0);
    if stalls(lo) {
        eprintln!("error: the car stalls already at the bracket's low end {lo}");
        std::process::exit(1);
    }
    while !stalls(hi) {
        lo = hi;
        hi *= 2.0;
        if hi > 64.0 {
            eprintln!("error: no factor up to 64 stalls the car at {STALL_HEIGHT_M} m");
            std::process::exit(1);
        }
    }
    while hi / lo > 1.005 {
        let mid = (lo * hi).sqrt();
        if stalls(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let c = hi;
    let w = scaled(v, c);
    println!(
        "chosen factor {c:.5}: wheel_drag {:.4}, chassis_drag_n_per_m2 {:.2}",
        w.wheel_drag, w.chassis_drag_n_per_m2
    );
    print_curve(&sc, c);
}
