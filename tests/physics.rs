//! Physical sanity of the simulated car (issue: each test asserts a number).

use pietra::Split;
use pietra::config::{CarModel, SimConfig, TrialConfig, VehicleConfig};
use pietra::sim::checks::{self, Constant, plane, window_mean as mean};
use pietra::sim::{Command, Episode, run_episode};
use pietra::terrain::{Map, SpawnPose};

/// Both car models at the default settings: every check holds for each (docs/simulator.md,
/// "Car models").
fn models() -> [SimConfig; 2] {
    [
        SimConfig {
            car: CarModel::Multibody,
            ..SimConfig::default()
        },
        SimConfig {
            car: CarModel::BallCast,
            ..SimConfig::default()
        },
    ]
}

fn drive(sim: &SimConfig, map: &Map, speed: f64, steer_deg: f64, yaw: f64, time_s: f64) -> Episode {
    checks::drive(map, sim, speed, steer_deg, yaw, time_s)
}

#[test]
fn flat_ground_speed_tracks_command_within_2_percent() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        let m = plane(0.0, 0.0);
        for speed in [1.0, 2.0, 4.0] {
            let e = drive(sim, &m, speed, 0.0, 0.3, 8.0);
            let v = mean(&e, 4.0, 8.0, |s| s.vel_body_mps[0]);
            eprintln!("speed {speed}: achieved {v:.4}");
            assert!(
                (v / speed - 1.0).abs() < 0.02,
                "speed {speed}: achieved {v}"
            );
        }
    }
}

#[test]
fn flat_ground_yaw_rate_matches_kinematic_bicycle_within_3_percent() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        let m = plane(0.0, 0.0);
        let l = VehicleConfig::default().wheelbase_m;
        for steer in [5.0f64, 10.0, -10.0] {
            let e = drive(sim, &m, 2.0, steer, 0.0, 8.0);
            let w = mean(&e, 4.0, 8.0, |s| s.angvel_rps[2]);
            let kin = 2.0 * steer.to_radians().tan() / l;
            eprintln!("steer {steer}: yaw rate {w:.4} kinematic {kin:.4}");
            assert!((w / kin - 1.0).abs() < 0.03, "steer {steer}: {w} vs {kin}");
        }
    }
}

#[test]
fn uphill_is_slower_and_slower_the_steeper() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        let flat = mean(
            &drive(sim, &plane(0.0, 0.0), 2.0, 0.0, 0.0, 8.0),
            4.0,
            8.0,
            |s| s.vel_body_mps[0],
        );
        let mut last = flat;
        for deg in [10.0f64, 20.0, 25.0] {
            let e = drive(sim, &plane(deg.to_radians().tan(), 0.0), 2.0, 0.0, 0.0, 8.0);
            let v = mean(&e, 4.0, 8.0, |s| s.vel_body_mps[0]);
            eprintln!("uphill {deg} deg: {v:.3} m/s (flat {flat:.3})");
            assert!(v < last - 0.02, "{deg} deg: {v} not slower than {last}");
            last = v;
        }
    }
}

#[test]
fn standing_across_a_side_slope_rolls_by_the_slope_angle() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        for deg in [5.0f64, 10.0, 15.0] {
            // Heading east on a slope rising to the north: the slope is across the car.
            let e = drive(sim, &plane(0.0, deg.to_radians().tan()), 0.0, 0.0, 0.0, 4.0);
            let roll = mean(&e, 3.0, 4.0, |s| s.rpy_rad[0]).abs().to_degrees();
            eprintln!("side slope {deg}: roll {roll:.2}");
            assert!((roll - deg).abs() < 2.0, "slope {deg}: roll {roll}");
        }
    }
}

#[test]
fn nothing_goes_non_finite_on_a_rough_map() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        let cfg = pietra::config::TerrainConfig {
            size_m: 30.0,
            spawn_margin_m: 8.0,
            test_scale: 2.0,
            ..Default::default()
        };
        let m = pietra::terrain::generate_map(&cfg, 11, 0, Split::Test, 2);
        for s in &m.spawns {
            let trials = TrialConfig {
                time_limit_s: 10.0,
                ..TrialConfig::default()
            };
            let mut d = Constant(Command {
                speed_mps: 2.0,
                steer_rad: 0.2,
            });
            let e = run_episode(&m, &VehicleConfig::default(), sim, &trials, *s, &mut d);
            assert_ne!(e.end, pietra::sim::EndReason::NonFinite);
            assert!(
                e.log
                    .iter()
                    .all(|l| l.pos_m.iter().chain(&l.rpy_rad).all(|v| v.is_finite()))
            );
        }
    }
}

#[test]
fn default_solver_iterations_resolve_friction_on_a_steep_climb() {
    // Regression: with rapier's default 4 substeps the 25 degree climb lost 15 % of its speed to
    // unconverged friction; each car model at the default substeps must stay within 5 % of the
    // converged reference, the multibody car at 16 substeps.
    let reference = checks::climb_speed(&SimConfig {
        solver_iterations: 16,
        car: CarModel::Multibody,
        ..SimConfig::default()
    });
    for sim in &models() {
        let speed = checks::climb_speed(sim);
        eprintln!(
            "25 deg climb, {:?}: {speed:.3} m/s, reference {reference:.3} m/s",
            sim.car
        );
        assert!(
            (speed / reference - 1.0).abs() < 0.05,
            "{:?}: {speed} vs {reference}",
            sim.car
        );
    }
}

#[test]
fn mppi_drives_the_simulated_car_to_a_goal_on_flat_ground() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        use pietra::plan::{CvarMap, Mppi, MppiConfig, MppiDriver};
        let m = plane(0.0, 0.0); // 60 m x 60 m
        let map = CvarMap::uniform(120, 120, 0.5, 13, [1.0, 1.0, 0.0, 0.0]);
        let goal = [40.0f32, 42.0];
        let mut d = MppiDriver::new(Mppi::new(MppiConfig::default(), 5), &map, goal, 0.1);
        let trials = TrialConfig {
            time_limit_s: 90.0,
            ..TrialConfig::default()
        };
        let spawn = SpawnPose {
            x_m: 15.0,
            y_m: 15.0,
            yaw_rad: 0.3,
        };
        let e = run_episode(&m, &VehicleConfig::default(), sim, &trials, spawn, &mut d);
        let last = e.log.last().unwrap();
        eprintln!(
            "MPPI in the simulator: {:?} after {:.1} s at ({:.1}, {:.1})",
            e.end, e.duration_s, last.pos_m[0], last.pos_m[1]
        );
        assert_eq!(
            e.end,
            pietra::sim::EndReason::Goal,
            "ended {:?} at {:?}",
            e.end,
            last.pos_m
        );
        // 36 m at up to 1 m/s.
        assert!(e.duration_s < 70.0, "took {} s", e.duration_s);
    }
}

#[test]
fn mppi_drives_the_simulated_car_around_a_region_whose_cvar_roll_exceeds_the_limit() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        use pietra::plan::{CvarMap, Mppi, MppiConfig, MppiDriver};
        let m = plane(0.0, 0.0); // 60 m x 60 m
        let mut map = CvarMap::uniform(120, 120, 0.5, 13, [1.0, 1.0, 0.05, 0.05]);
        // Off the straight line (a symmetric disc dead ahead is a local minimum; README).
        let (cx, cy, r) = (30.0f32, 27.5f32, 6.0f32);
        for iy in 0..120 {
            for ix in 0..120 {
                let (x, y) = ((ix as f32 + 0.5) * 0.5, (iy as f32 + 0.5) * 0.5);
                if (x - cx).hypot(y - cy) < r {
                    map.set_cell(ix, iy, [1.0, 1.0, 40f32.to_radians(), 0.05]);
                }
            }
        }
        let goal = [48.0f32, 30.0];
        let cfg = MppiConfig {
            bounds_margin_m: 3.0,
            ..MppiConfig::default()
        };
        let mut d = MppiDriver::new(Mppi::new(cfg, 9), &map, goal, 0.1)
            .with_attitude_limit(30f64.to_radians());
        let trials = TrialConfig {
            time_limit_s: 120.0,
            ..TrialConfig::default()
        };
        let spawn = SpawnPose {
            x_m: 12.0,
            y_m: 30.0,
            yaw_rad: 0.0,
        };
        let e = run_episode(&m, &VehicleConfig::default(), sim, &trials, spawn, &mut d);
        let last = e.log.last().unwrap();
        assert_eq!(
            e.end,
            pietra::sim::EndReason::Goal,
            "ended {:?} at {:?}",
            e.end,
            last.pos_m
        );
        // The chassis centre stays out of the forbidden disc (a quarter cell of slack for the
        // physical car's small tracking error).
        let closest = e
            .log
            .iter()
            .map(|s| (s.pos_m[0] - cx).hypot(s.pos_m[1] - cy))
            .fold(f32::INFINITY, f32::min);
        assert!(
            closest >= r - 0.5,
            "the car entered the forbidden region (closest approach {closest} m)"
        );
    }
}

#[test]
fn a_roll_past_the_attitude_limit_ends_the_trial_as_attitude_limit() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        use pietra::plan::{CvarMap, Mppi, MppiConfig, MppiDriver};
        // A 25 degree side slope: the car starts facing along the contour, rolled by ~25 degrees;
        // a 20 degree limit must end the trial at once, a 40 degree one must not.
        let m = plane(0.0, 25f64.to_radians().tan());
        let map = CvarMap::uniform(120, 120, 0.5, 13, [1.0, 1.0, 0.0, 0.0]);
        let run = |limit_deg: f64| {
            let mut d =
                MppiDriver::new(Mppi::new(MppiConfig::default(), 1), &map, [50.0, 30.0], 0.1)
                    .with_attitude_limit(limit_deg.to_radians());
            let trials = TrialConfig {
                time_limit_s: 3.0,
                ..TrialConfig::default()
            };
            let spawn = SpawnPose {
                x_m: 20.0,
                y_m: 30.0,
                yaw_rad: 0.0,
            };
            run_episode(&m, &VehicleConfig::default(), sim, &trials, spawn, &mut d).end
        };
        assert_eq!(run(20.0), pietra::sim::EndReason::AttitudeLimit);
        assert_ne!(run(40.0), pietra::sim::EndReason::AttitudeLimit);
    }
}

// ------------------------------------------------------------------ the RC car

/// A flat 12 m map at 0.05 m for the RC car, optionally with a vegetation strip across
/// x in [4, 8] m of height `h` and density `rho`.
fn rc_map(veg: Option<(f64, f64)>) -> Map {
    let (n, cell) = (241, 0.05);
    let mut m = Map::flat(0, Split::Train, n, n, cell);
    if let Some((h, rho)) = veg {
        for iy in 0..n {
            for ix in 0..n {
                let x = ix as f64 * cell;
                if (4.0..=8.0).contains(&x) {
                    let i = iy * n + ix;
                    m.semantic[i] = pietra::terrain::Semantic::Vegetation;
                    m.veg_height_m[i] = h as f32;
                    m.veg_density[i] = rho as f32;
                }
            }
        }
    }
    m
}

fn rc_drive(
    sim: &SimConfig,
    map: &Map,
    speed: f64,
    steer_deg: f64,
    x0: f64,
    time_s: f64,
) -> Episode {
    rc_drive_with(
        sim,
        &VehicleConfig::rc_car(),
        map,
        speed,
        steer_deg,
        x0,
        time_s,
    )
}

fn rc_drive_with(
    sim: &SimConfig,
    car: &VehicleConfig,
    map: &Map,
    speed: f64,
    steer_deg: f64,
    x0: f64,
    time_s: f64,
) -> Episode {
    let trials = TrialConfig {
        time_limit_s: time_s,
        stuck_time_s: 1e9,
        edge_margin_m: 0.1,
        ..TrialConfig::default()
    };
    let spawn = SpawnPose {
        x_m: x0,
        y_m: 6.0,
        yaw_rad: 0.0,
    };
    let mut d = Constant(Command {
        speed_mps: speed,
        steer_rad: steer_deg.to_radians(),
    });
    run_episode(map, car, sim, &trials, spawn, &mut d)
}

#[test]
fn rc_car_tracks_speed_and_turns_like_a_bicycle() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        let m = rc_map(None);
        for speed in [0.5, 1.0, 1.5] {
            let e = rc_drive(sim, &m, speed, 0.0, 1.0, 5.0);
            let v = mean(&e, 2.0, 5.0, |s| s.vel_body_mps[0]);
            eprintln!("rc speed {speed}: achieved {v:.4}");
            assert!((v / speed - 1.0).abs() < 0.03, "speed {speed}: {v}");
        }
        let l = VehicleConfig::rc_car().wheelbase_m;
        for steer in [10.0f64, -15.0] {
            let e = rc_drive(sim, &m, 0.5, steer, 6.0, 6.0);
            let w = mean(&e, 3.0, 6.0, |s| s.angvel_rps[2]);
            let kin = 0.5 * steer.to_radians().tan() / l;
            eprintln!("rc steer {steer}: yaw rate {w:.4} kinematic {kin:.4}");
            assert!((w / kin - 1.0).abs() < 0.05, "steer {steer}: {w} vs {kin}");
        }
    }
}

#[test]
fn rc_car_climbs_a_ramp_slower_the_steeper() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        let mut last = f64::INFINITY;
        for deg in [0.0f64, 10.0, 20.0] {
            let (n, cell) = (241, 0.05);
            let mut m = Map::flat(0, Split::Train, n, n, cell);
            let k = deg.to_radians().tan();
            for iy in 0..n {
                for ix in 0..n {
                    m.elevation_m[iy * n + ix] = (k * ix as f64 * cell) as f32;
                }
            }
            let e = rc_drive(sim, &m, 1.0, 0.0, 1.0, 5.0);
            let v = mean(&e, 2.0, 5.0, |s| s.vel_body_mps[0]);
            let climb = e.log.last().unwrap().pos_m[2] - e.log[0].pos_m[2];
            eprintln!("rc ramp {deg} deg: {v:.3} m/s, climbed {climb:.2} m");
            assert!(v > 0.5, "{deg} deg: the car barely climbs ({v} m/s)");
            assert!(v <= last + 1e-3, "{deg} deg: {v} faster than {last}");
            if deg > 0.0 {
                assert!(climb > 0.3, "{deg} deg: climbed only {climb} m");
            }
            last = v;
        }
    }
}

#[test]
fn vegetation_slows_the_car_more_the_taller_and_turf_costs_little() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        // Mean forward speed while the car is inside the strip (x in [5, 7.5] m).
        let speed_in_strip = |veg: Option<(f64, f64)>| {
            let e = rc_drive(sim, &rc_map(veg), 1.0, 0.0, 1.0, 14.0);
            let v: Vec<f64> = e
                .log
                .iter()
                .filter(|s| (5.0..=7.5).contains(&s.pos_m[0]))
                .map(|s| s.vel_body_mps[0] as f64)
                .collect();
            let (reached, mean_v) = if v.is_empty() {
                (false, 0.0)
            } else {
                (true, v.iter().sum::<f64>() / v.len() as f64)
            };
            (reached, mean_v, e.end)
        };
        let (_, floor, _) = speed_in_strip(None);
        let (_, turf, _) = speed_in_strip(Some((0.02, 0.9)));
        let (_, short, _) = speed_in_strip(Some((0.1, 0.6)));
        let (_, tall, _) = speed_in_strip(Some((0.3, 0.6)));
        eprintln!("floor {floor:.3} turf {turf:.3} short bush {short:.3} tall bush {tall:.3} m/s");
        assert!((floor - 1.0).abs() < 0.03, "floor {floor}");
        assert!(turf > 0.95 * floor, "turf costs little: {turf} vs {floor}");
        assert!(short < turf - 0.02, "a 0.1 m bush slows the car: {short}");
        assert!(
            tall < short - 0.02,
            "a 0.3 m bush slows it more: {tall} vs {short}"
        );
    }
}

#[test]
fn vegetation_friction_reaches_each_wheel_and_equal_values_change_nothing() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        // A 15 degree climb along x with a vegetation strip over x in [4, 8] m that has no stems
        // (density 0: no drag), so only the tyre friction differs between floor and strip.
        let (n, cell) = (241, 0.05);
        let mut m = Map::flat(0, Split::Train, n, n, cell);
        let k = 15f64.to_radians().tan();
        for iy in 0..n {
            for ix in 0..n {
                let x = ix as f64 * cell;
                m.elevation_m[iy * n + ix] = (k * x) as f32;
                if (4.0..=8.0).contains(&x) {
                    m.semantic[iy * n + ix] = pietra::terrain::Semantic::Vegetation;
                }
            }
        }
        let run = |mu: Option<f64>| {
            let car = VehicleConfig {
                vegetation_friction: mu,
                ..VehicleConfig::rc_car()
            };
            rc_drive_with(sim, &car, &m, 1.0, 0.0, 1.0, 12.0)
        };
        let reach = |e: &Episode| e.log.iter().map(|s| s.pos_m[0]).fold(f32::MIN, f32::max);
        let floor = run(None);
        // The strip's friction equal to the floor's: the same trajectory bit for bit.
        let same = run(Some(VehicleConfig::rc_car().friction));
        assert_eq!(floor.log.len(), same.log.len());
        for (a, b) in floor.log.iter().zip(&same.log) {
            assert_eq!(a.pos_m, b.pos_m);
        }
        // Below tan(15 deg) = 0.27 the wheels cannot hold the climb on the strip; 0.7 can.
        let slippery = run(Some(0.15));
        // A higher value than the floor's is the wheels' own on the strip (the ground carries it).
        let grippy = run(Some(1.2));
        eprintln!(
            "reach: floor {:.2} m, strip mu 0.15 {:.2} m, strip mu 1.2 {:.2} m",
            reach(&floor),
            reach(&slippery),
            reach(&grippy)
        );
        assert!(
            reach(&floor) > 9.0,
            "the car climbs through: {}",
            reach(&floor)
        );
        assert!(
            reach(&grippy) > 9.0,
            "more grip climbs too: {}",
            reach(&grippy)
        );
        assert!(
            reach(&slippery) < 7.0,
            "a slippery strip stops the climb: {}",
            reach(&slippery)
        );
    }
}

#[test]
fn the_manual_waypoint_driver_stays_in_the_arena_and_varies_speed_and_steering() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        use pietra::sim::WaypointDriver;
        let arena = pietra::config::ArenaConfig::default();
        let map = pietra::terrain::generate_arena(&arena, 4, 0, Split::Train, 1);
        let trials = TrialConfig {
            time_limit_s: 60.0,
            stuck_speed_mps: 0.05,
            edge_margin_m: 0.05,
            ..TrialConfig::default()
        };
        let v = VehicleConfig::rc_car();
        for seed in 0..3u64 {
            let rng = pietra::rng::stream(seed, pietra::rng::Stage::Trial, 0);
            let mut d = WaypointDriver::new(
                [arena.size_x_m, arena.size_y_m],
                arena.drive_margin_m,
                arena.drive_speed_mps,
                v.max_steer_deg,
                rng,
            );
            let e = run_episode(&map, &v, sim, &trials, map.spawns[0], &mut d);
            assert_eq!(
                e.end,
                pietra::sim::EndReason::TimeLimit,
                "seed {seed}: {:?}",
                e.end
            );
            let speeds: Vec<f32> = e.log.iter().map(|s| s.cmd_speed_mps).collect();
            let steers: Vec<f32> = e.log.iter().map(|s| s.cmd_steer_rad).collect();
            let span = |v: &[f32]| {
                v.iter().cloned().fold(f32::MIN, f32::max)
                    - v.iter().cloned().fold(f32::MAX, f32::min)
            };
            assert!(span(&speeds) > 0.3, "seed {seed}: speed barely varies");
            assert!(span(&steers) > 0.5, "seed {seed}: steering barely varies");
            assert!(speeds.iter().all(|&s| (0.4..=1.2).contains(&s)));
        }
    }
}

#[test]
fn at_the_arenas_density_and_friction_vegetation_slows_the_rc_car_the_taller_and_stops_it_at_0_2_m()
{
    // The calibrated drag (docs/arena.md, "Vegetation drag"): the arena's calibration drive
    // (stem density 0.8, vegetation friction 0.35, 0.4 / 0.8 / 1.2 m/s) slows the car more the
    // taller the vegetation and stalls it (psi1 below 1/12) at 0.2 m at every speed, while
    // 0.1 m still lets it through at most of its speed.
    // Each car at its own calibrated drag: the ball-cast car's in arena.toml, the multibody
    // car's 0.6143 of the first coefficients (docs/arena.md).
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let load = |f: &str| pietra::Scenario::load(&root.join("scenarios").join(f)).unwrap();
    for car in [CarModel::Multibody, CarModel::BallCast] {
        let mut sc = load("arena.toml");
        if car == CarModel::Multibody {
            sc.sim.car = CarModel::Multibody;
            sc.sim.vegetation.wheel_drag = 0.6143;
            sc.sim.vegetation.chassis_drag_n_per_m2 = 184.3;
        }
        assert_eq!(sc.sim.car, car);
        let heights = [0.0, 0.05, 0.1, 0.15, 0.2];
        let a = sc.arena.as_mut().unwrap();
        a.calibration.heights_m = heights.to_vec();
        let a = a.clone();
        let rig = pietra::dataset::Rig::of(&sc).unwrap();
        let rows = pietra::dataset::vegetation_drives(&rig);
        for v in pietra::dataset::command_speeds(&a) {
            let psi: Vec<f64> = rows
                .iter()
                .filter(|r| r.command_m_s == v)
                .map(|r| r.psi1)
                .collect();
            eprintln!("{car:?}, {v} m/s: psi1 at {heights:?} m: {psi:.3?}");
            assert_eq!(psi.len(), heights.len());
            assert!(psi.windows(2).all(|w| w[1] <= w[0] + 0.005), "{v}: {psi:?}");
            assert!(
                psi[2] > 0.5,
                "{v} m/s: 0.1 m stops the car already: {psi:?}"
            );
            assert!(
                psi[4] < 1.0 / 12.0,
                "{v} m/s: 0.2 m does not stop the car: {psi:?}"
            );
        }
    }
}

#[test]
fn a_cloned_stepper_steps_on_to_the_bit() {
    for sim in &models() {
        eprintln!("car model {:?}", sim.car);
        // On rough ground, mid-manoeuvre (contacts, suspension and warm-started impulses live), a
        // clone and its original given the same commands give the same states to the bit.
        let cfg = pietra::config::TerrainConfig {
            size_m: 30.0,
            spawn_margin_m: 8.0,
            test_scale: 2.0,
            ..Default::default()
        };
        let m = pietra::terrain::generate_map(&cfg, 5, 0, Split::Test, 2);
        let v = VehicleConfig::default();
        let trials = TrialConfig {
            time_limit_s: 60.0,
            stuck_time_s: 1e9,
            ..TrialConfig::default()
        };
        let cmd = |k: usize| Command {
            speed_mps: 2.0,
            steer_rad: 0.3 * (k as f64 * 0.05).sin(),
        };
        let none = Constant(cmd(0));
        let mut a = pietra::sim::Stepper::new(&m, &v, sim, &trials, m.spawns[0]);
        for k in 0..150 {
            a.step(&m, sim, &trials, cmd(k), &none);
        }
        let mut b = a.clone();
        for k in 150..400 {
            let (ea, eb) = (
                a.step(&m, sim, &trials, cmd(k), &none),
                b.step(&m, sim, &trials, cmd(k), &none),
            );
            assert_eq!(ea, eb, "step {k}");
            assert_eq!(a.state(), b.state(), "step {k}");
        }
        assert_eq!(a.log(), b.log());
        assert!(a.log().len() > 300, "the car drove on: {}", a.log().len());
    }
}
