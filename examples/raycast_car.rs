//! A lighter car model, measured as a candidate and not used by the harness: one rigid chassis
//! (our box and sprung plus wheel mass) on four suspension rays, rapier's
//! `DynamicRayCastVehicleController` with our suspension (stiffness and damping per unit mass,
//! travel), tyre friction 0.8 as its friction slip, our wheel radius, and a drive force from our
//! wheel-speed gain and torque limit. It runs the physical checks of docs/simulator.md beside our
//! multibody car's values (`sim::checks`) and times both on the engine comparison's rock map
//! (docs/performance.md, "Navigation speed").
//!
//! `cargo run --release --example raycast_car -- [SUBSTEPS]` (default: ours, 8).

use std::time::Instant;

use pietra::Split;
use pietra::config::{SimConfig, TerrainConfig, TrialConfig, VehicleConfig};
use pietra::sim::checks::{climb_speed, drive, plane, window_mean};
use pietra::sim::{
    Car, CarState, Command, Driver, EndReason, SimWorld, ground_collider, run_episode,
};
use pietra::terrain::{Map, SpawnPose, generate_map};
use rapier3d::control::{DynamicRayCastVehicleController, WheelTuning};
use rapier3d::prelude::*;

struct RayCar {
    pw: PhysicsWorld,
    chassis: RigidBodyHandle,
    car: DynamicRayCastVehicleController,
    v: VehicleConfig,
    steer: f64,
    dt: f64,
}

/// The state in the map frame: position, forward speed, yaw rate, roll, tilt.
struct State {
    pos: [f64; 3],
    fwd_mps: f64,
    yaw_rate: f64,
    roll: f64,
    tilt: f64,
}

fn to_map(v: Vector) -> [f64; 3] {
    [v.x as f64, -v.z as f64, v.y as f64]
}

impl RayCar {
    fn new(m: &Map, substeps: usize, x: f64, y: f64, yaw: f64) -> RayCar {
        let (sim, v) = (SimConfig::default(), VehicleConfig::default());
        let mut pw = PhysicsWorld::new();
        pw.gravity = Vector::new(0.0, -9.81, 0.0);
        pw.integration_parameters.dt = sim.dt_s as f32;
        pw.integration_parameters.num_solver_iterations = substeps;
        pw.colliders.insert(ground_collider(m, v.friction));
        let z0 = m.height_at(x, y) + v.belly_clearance_m + v.chassis_height_m / 2.0 + 0.05;
        let body = RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(
                Vector::new(x as f32, z0 as f32, -y as f32),
                Rotation::from_axis_angle(Vector::Y, yaw as f32),
            ))
            .build();
        let chassis = pw.bodies.insert(body);
        let mass = (v.chassis_mass_kg + 4.0 * v.wheel_mass_kg) as f32;
        let (hl, hh, hw) = (
            v.chassis_length_m as f32 / 2.0,
            v.chassis_height_m as f32 / 2.0,
            v.chassis_width_m as f32 / 2.0,
        );
        let col = ColliderBuilder::cuboid(hl, hh, hw).mass(mass).build();
        pw.colliders
            .insert_with_parent(col, chassis, &mut pw.bodies);
        let mut car = DynamicRayCastVehicleController::new(chassis);
        let per_kg = |x: f64| x as f32 / mass;
        let tuning = WheelTuning {
            suspension_stiffness: per_kg(v.suspension_stiffness_n_per_m),
            suspension_damping: per_kg(v.suspension_damping_ns_per_m),
            suspension_compression: per_kg(v.suspension_damping_ns_per_m),
            max_suspension_force: 1e5,
            max_suspension_travel: v.suspension_travel_m as f32,
            friction_slip: v.friction as f32,
            ..WheelTuning::default()
        };
        let r = v.wheel_radius_m as f32;
        let drop = (v.belly_clearance_m + v.chassis_height_m / 2.0) as f32 - r;
        let (lx, ly) = (v.wheelbase_m as f32 / 2.0, v.track_m as f32 / 2.0);
        for (f, l) in [(lx, ly), (-lx, ly), (-lx, -ly), (lx, -ly)] {
            // Chassis frame: x forward, y up, z right (map left is -z).
            let at = Vector::new(f, 0.0, -l);
            car.add_wheel(at, -Vector::Y, Vector::Z, drop, r, &tuning);
        }
        RayCar {
            pw,
            chassis,
            car,
            v,
            steer: 0.0,
            dt: sim.dt_s,
        }
    }

    fn step(&mut self, speed_mps: f64, steer_rad: f64) {
        let v = &self.v;
        let mx = v.max_steer_deg.to_radians();
        let rate = v.steer_rate_deg_s.to_radians() * self.dt;
        self.steer += (steer_rad.clamp(-mx, mx) - self.steer).clamp(-rate, rate);
        let fwd = self.state().fwd_mps;
        // Our wheel motor: gain (N m s / rad) on the wheel-speed error, torque-limited.
        let r = v.wheel_radius_m;
        let force = (v.wheel_speed_gain_nms * (speed_mps - fwd) / (r * r))
            .clamp(-v.max_wheel_torque_nm / r, v.max_wheel_torque_nm / r);
        let steer = self.steer as f32;
        for (k, w) in self.car.wheels_mut().iter_mut().enumerate() {
            w.engine_force = force as f32;
            w.steering = if k == 0 || k == 3 { steer } else { 0.0 };
        }
        let qp = self.pw.broad_phase.as_query_pipeline_mut(
            self.pw.narrow_phase.query_dispatcher(),
            &mut self.pw.bodies,
            &mut self.pw.colliders,
            QueryFilter::default().exclude_rigid_body(self.chassis),
        );
        self.car.update_vehicle(self.dt as f32, qp);
        self.pw.step();
    }

    fn state(&self) -> State {
        let rb = &self.pw.bodies[self.chassis];
        let rot = *rb.rotation();
        let (fwd, left, up) = (
            to_map(rot * Vector::X),
            to_map(rot * -Vector::Z),
            to_map(rot * Vector::Y),
        );
        let vel = to_map(rb.linvel());
        State {
            pos: to_map(rb.translation()),
            fwd_mps: fwd[0] * vel[0] + fwd[1] * vel[1] + fwd[2] * vel[2],
            yaw_rate: to_map(rb.angvel())[2],
            roll: left[2].atan2(up[2]),
            tilt: up[2].clamp(-1.0, 1.0).acos(),
        }
    }
}

/// Mean of `f` over [t0, t1] of a drive from the plane's middle.
fn ray_drive(
    m: &Map,
    substeps: usize,
    speed: f64,
    steer_deg: f64,
    yaw: f64,
    t: (f64, f64),
    f: impl Fn(&State) -> f64,
) -> f64 {
    let mut car = RayCar::new(m, substeps, 30.0, 30.0, yaw);
    let (mut sum, mut n) = (0.0, 0usize);
    let steps = (t.1 / car.dt).round() as usize;
    for i in 1..=steps {
        car.step(speed, steer_deg.to_radians());
        if i as f64 * car.dt >= t.0 {
            sum += f(&car.state());
            n += 1;
        }
    }
    sum / n.max(1) as f64
}

fn print_row(check: &str, ours: &[f64], ray: &[f64]) {
    let f = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.3}"))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    println!("| {check} | {} | {} |", f(ours), f(ray));
}

/// The flat-ground checks, both cars.
fn flat_checks(n: usize) {
    let sim = SimConfig::default();
    let flat = plane(0.0, 0.0);
    let ours = |m: &Map, s: f64, d: f64, y: f64, t: f32, g: fn(&pietra::sim::StepLog) -> f32| {
        window_mean(&drive(m, &sim, s, d, y, t as f64), t / 2.0, t, g)
    };
    let speeds = [1.0, 2.0, 4.0];
    let o: Vec<f64> = speeds
        .iter()
        .map(|&s| ours(&flat, s, 0.0, 0.3, 8.0, |l| l.vel_body_mps[0]) / s)
        .collect();
    let r: Vec<f64> = speeds
        .iter()
        .map(|&s| ray_drive(&flat, n, s, 0.0, 0.3, (4.0, 8.0), |x| x.fwd_mps) / s)
        .collect();
    print_row("flat speed / command at 1, 2, 4 m/s (within 2 %)", &o, &r);
    let l = VehicleConfig::default().wheelbase_m;
    let steers = [5.0f64, 10.0, -10.0];
    let kin = |d: f64| 2.0 * d.to_radians().tan() / l;
    let o: Vec<f64> = steers
        .iter()
        .map(|&d| ours(&flat, 2.0, d, 0.0, 8.0, |l| l.angvel_rps[2]) / kin(d))
        .collect();
    let r: Vec<f64> = steers
        .iter()
        .map(|&d| ray_drive(&flat, n, 2.0, d, 0.0, (4.0, 8.0), |x| x.yaw_rate) / kin(d))
        .collect();
    print_row("yaw rate / bicycle at 5, 10, -10 deg (within 3 %)", &o, &r);
}

/// The slope checks and the climb limit, both cars.
fn slope_checks(n: usize) {
    let sim = SimConfig::default();
    let ours = |m: &Map, s: f64, d: f64, y: f64, t: f32, g: fn(&pietra::sim::StepLog) -> f32| {
        window_mean(&drive(m, &sim, s, d, y, t as f64), t / 2.0, t, g)
    };
    let slopes = [0.0f64, 10.0, 20.0, 25.0];
    let up = |d: f64| plane(d.to_radians().tan(), 0.0);
    let o: Vec<f64> = slopes
        .iter()
        .map(|&d| ours(&up(d), 2.0, 0.0, 0.0, 8.0, |l| l.vel_body_mps[0]))
        .collect();
    let r: Vec<f64> = slopes
        .iter()
        .map(|&d| ray_drive(&up(d), n, 2.0, 0.0, 0.0, (4.0, 8.0), |x| x.fwd_mps))
        .collect();
    print_row(
        "uphill speed at 0, 10, 20, 25 deg (slower and slower)",
        &o,
        &r,
    );
    let side = |d: f64| plane(0.0, d.to_radians().tan());
    let sides = [5.0f64, 10.0, 15.0];
    let o: Vec<f64> = sides
        .iter()
        .map(|&d| {
            ours(&side(d), 0.0, 0.0, 0.0, 4.0, |l| l.rpy_rad[0])
                .abs()
                .to_degrees()
                - d
        })
        .collect();
    let r: Vec<f64> = sides
        .iter()
        .map(|&d| {
            ray_drive(&side(d), n, 0.0, 0.0, 0.0, (3.0, 4.0), |x| x.roll)
                .abs()
                .to_degrees()
                - d
        })
        .collect();
    print_row(
        "side-slope roll - slope at 5, 10, 15 deg (within 2 deg)",
        &o,
        &r,
    );
    let reference = climb_speed(&SimConfig {
        solver_iterations: 16,
        ..sim.clone()
    });
    let o = climb_speed(&sim) / reference;
    let r = ray_drive(&up(25.0), n, 2.0, 0.0, 0.0, (4.0, 8.0), |x| x.fwd_mps) / reference;
    print_row(
        "25 deg climb / multibody at 16 substeps (within 5 %)",
        &[o],
        &[r],
    );
    let steep: Vec<f64> = [30.0f64, 35.0, 40.0]
        .iter()
        .map(|&d| ours(&up(d), 2.0, 0.0, 0.0, 8.0, |l| l.vel_body_mps[0]))
        .collect();
    let rs: Vec<f64> = [30.0f64, 35.0, 40.0]
        .iter()
        .map(|&d| ray_drive(&up(d), n, 2.0, 0.0, 0.0, (4.0, 8.0), |x| x.fwd_mps))
        .collect();
    print_row("climb limit: speed at 30, 35, 40 deg", &steep, &rs);
}

/// Both cars' physics steps/s on the same drives of the rock map (the comparison's sinusoid).
fn rock_map(n: usize) {
    let m = generate_map(&TerrainConfig::default(), 2024, 20, Split::Test, 4);
    let inside = |p: [f64; 3]| {
        p[0] > 2.0 && p[1] > 2.0 && p[0] < m.size_x_m() - 2.0 && p[1] < m.size_y_m() - 2.0
    };
    let steer = |i: usize| {
        let t = i as f64 * SimConfig::default().dt_s;
        20f64.to_radians() * (std::f64::consts::TAU * t / 6.0).sin()
    };
    let (mut ray, mut ours) = ((0usize, 0.0), (0usize, 0.0));
    let sim = SimConfig {
        solver_iterations: n,
        ..SimConfig::default()
    };
    let v = VehicleConfig::default();
    for s in &m.spawns {
        let mut car = RayCar::new(&m, n, s.x_m, s.y_m, s.yaw_rad);
        let t0 = Instant::now();
        for i in 0..2000 {
            car.step(2.0, steer(i));
            ray.0 += 1;
            if !inside(car.state().pos) {
                break;
            }
        }
        ray.1 += t0.elapsed().as_secs_f64();
        let mut w = SimWorld::new(&m, &sim, v.friction);
        let mut car = Car::spawn(&mut w, &v, s.x_m, s.y_m, s.yaw_rad, |x, y| {
            m.height_at(x, y)
        });
        let t0 = Instant::now();
        for i in 0..2000 {
            let c = Command {
                speed_mps: 2.0,
                steer_rad: steer(i),
            };
            car.apply(&mut w, c, sim.dt_s);
            w.step();
            ours.0 += 1;
            if !inside(car.state(&w).pos_m) {
                break;
            }
        }
        ours.1 += t0.elapsed().as_secs_f64();
    }
    let (r, o) = (ray.0 as f64 / ray.1, ours.0 as f64 / ours.1);
    println!(
        "\nrock map 20, the same 4 drives, one thread, one after the other: ray-cast car {r:.0} \
         physics steps/s, multibody car (ours) {o:.0}: {:.1}x",
        r / o
    );
}

/// The k-th drive's steering: amplitudes 5-30 degrees and periods 4-12 s, the trials' ranges.
fn steer_of(k: usize, t: f64) -> f64 {
    let (a, p) = (
        5.0 + 25.0 * (k % 6) as f64 / 5.0,
        4.0 + 8.0 * (k % 5) as f64 / 4.0,
    );
    a.to_radians() * (std::f64::consts::TAU * t / p + k as f64).sin()
}

struct Sinusoid(usize);
impl Driver for Sinusoid {
    fn command(&mut self, t: f64, _s: &CarState) -> Command {
        Command {
            speed_mps: 2.0,
            steer_rad: steer_of(self.0, t),
        }
    }
}

/// The ray-cast car's drive under the trials' endings (the footprint's edge rule approximated
/// by its centre within the margin plus the footprint's half diagonal).
fn ray_episode(
    m: &Map,
    n: usize,
    s: &SpawnPose,
    k: usize,
    tc: &TrialConfig,
) -> (EndReason, [f64; 3], f64) {
    let v = VehicleConfig::default();
    let edge = tc.edge_margin_m + 0.5 * v.chassis_length_m.hypot(v.chassis_width_m);
    let mut car = RayCar::new(m, n, s.x_m, s.y_m, s.yaw_rad);
    let (mut slow_s, mut path, mut last) = (0.0, 0.0, [s.x_m, s.y_m, 0.0]);
    let steps = (tc.time_limit_s / car.dt).round() as usize;
    for i in 0..steps {
        car.step(2.0, steer_of(k, i as f64 * car.dt));
        let st = car.state();
        path += (st.pos[0] - last[0]).hypot(st.pos[1] - last[1]);
        last = st.pos;
        slow_s = if st.fwd_mps < tc.stuck_speed_mps {
            slow_s + car.dt
        } else {
            0.0
        };
        let (x, y) = (st.pos[0], st.pos[1]);
        let end = if st.tilt > tc.rollover_deg.to_radians() {
            Some(EndReason::Rollover)
        } else if slow_s >= tc.stuck_time_s {
            Some(EndReason::Stuck)
        } else if x < edge || y < edge || x > m.size_x_m() - edge || y > m.size_y_m() - edge {
            Some(EndReason::LeftMap)
        } else {
            None
        };
        if let Some(e) = end {
            return (e, last, path);
        }
    }
    (EndReason::TimeLimit, last, path)
}

/// One drive by both cars: the endings, the paths (m) and the distance between the ends (m).
struct Pair {
    ours: EndReason,
    ours_path: f64,
    ray: EndReason,
    ray_path: f64,
    gap: f64,
}

/// Both cars on the same drives over quick's first four test maps: endings, paths, agreement.
fn drives(n: usize, split: Split, maps: std::ops::Range<usize>, per_map: usize) {
    let tc = TrialConfig {
        time_limit_s: 20.0,
        ..TrialConfig::default()
    };
    let (sim, v) = (SimConfig::default(), VehicleConfig::default());
    let (mut rows, label) = (Vec::new(), format!("{split:?} maps {maps:?}"));
    for map_id in maps {
        let m = generate_map(&TerrainConfig::default(), 2024, map_id, split, per_map);
        for (j, s) in m.spawns.iter().enumerate() {
            let k = map_id * per_map + j;
            let e = run_episode(&m, &v, &sim, &tc, *s, &mut Sinusoid(k));
            let last = e.log.last().map(|l| l.pos_m).unwrap_or([0.0; 3]);
            let path: f64 = e
                .log
                .windows(2)
                .map(|w| {
                    ((w[1].pos_m[0] - w[0].pos_m[0]) as f64)
                        .hypot((w[1].pos_m[1] - w[0].pos_m[1]) as f64)
                })
                .sum();
            let (re, rl, rp) = ray_episode(&m, n, s, k, &tc);
            let gap = (last[0] as f64 - rl[0]).hypot(last[1] as f64 - rl[1]);
            rows.push(Pair {
                ours: e.end,
                ours_path: path,
                ray: re,
                ray_path: rp,
                gap,
            });
        }
    }
    let count = |f: &dyn Fn(&Pair) -> bool| rows.iter().filter(|r| f(r)).count();
    println!(
        "\n{} drives of at most 20 s on the quick seed's {label}:\n",
        rows.len()
    );
    println!("| ending | multibody car (ours) | ray-cast car |\n|---|---|---|");
    for e in [
        EndReason::TimeLimit,
        EndReason::Stuck,
        EndReason::LeftMap,
        EndReason::Rollover,
    ] {
        println!(
            "| {e:?} | {} | {} |",
            count(&|r| r.ours == e),
            count(&|r| r.ray == e)
        );
    }
    let mean = |f: &dyn Fn(&Pair) -> f64| rows.iter().map(f).sum::<f64>() / rows.len() as f64;
    println!(
        "\nsame ending: {} of {}; both stuck: {}; stuck only ours: {}; stuck only ray-cast: {}; mean path {:.2} m against {:.2} m; mean distance between the two cars' ends {:.2} m",
        count(&|r| r.ours == r.ray),
        rows.len(),
        count(&|r| r.ours == EndReason::Stuck && r.ray == EndReason::Stuck),
        count(&|r| r.ours == EndReason::Stuck && r.ray != EndReason::Stuck),
        count(&|r| r.ours != EndReason::Stuck && r.ray == EndReason::Stuck),
        mean(&|r| r.ours_path),
        mean(&|r| r.ray_path),
        mean(&|r| r.gap),
    );
}

fn main() {
    let n = match std::env::args().nth(1).map(|a| a.parse::<usize>()) {
        None => SimConfig::default().solver_iterations,
        Some(Ok(n)) if n > 0 => n,
        _ => {
            eprintln!("usage: raycast_car [SUBSTEPS]");
            std::process::exit(2);
        }
    };
    println!("| check | multibody car (ours) | ray-cast car, {n} substeps |\n|---|---|---|");
    flat_checks(n);
    slope_checks(n);
    rock_map(n);
    drives(n, Split::Train, 0..4, 10);
    drives(n, Split::Test, 20..24, 10);
}
