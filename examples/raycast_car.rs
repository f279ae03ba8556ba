//! Two lighter car models, measured as candidates and not used by the harness, beside our
//! multibody car: one rigid chassis (our box and sprung plus wheel mass) on four suspensions.
//!
//! - **Ray-cast car**: rapier's `DynamicRayCastVehicleController`, one ray per wheel, with our
//!   suspension (stiffness and damping per unit mass, travel), tyre friction 0.8 as its friction
//!   slip, our wheel radius, and a drive force from our wheel-speed gain and torque limit.
//! - **Ball-cast car**: each wheel a ball of our wheel radius swept down its suspension onto the
//!   map's surface, sampled at 17 points within the wheel's radius (the point below the wheel and
//!   two rings), so a rock's edge meets the wheel's front as it meets a ball wheel, with its
//!   normal tilted back, instead of a step under the ray. The spring and damper (ours, in N/m and
//!   N s/m) push along the contact normal at the contact point; the tyre drives along the contact
//!   plane and resists side slip with the same bilateral impulse as rapier's controller, both
//!   held inside one friction circle of 0.8 times the wheel's load.
//!
//! Both springs are preloaded as ours is: the car stands on flat ground with its belly at our
//! clearance, and the wheels travel our 0.2 m up from there.
//!
//! It runs the physical checks of docs/simulator.md beside our multibody car's values
//! (`sim::checks`), times the three cars on the engine comparison's rock map and drives them on
//! the same sinusoids over quick's training and test maps (docs/performance.md, "Navigation
//! speed").
//!
//! `cargo run --release --example raycast_car -- [SUBSTEPS] [MAP_SET]` (default: ours, 8; map set
//! 0: the drives on quick's training maps 0-3 and test maps 20-23; 1: maps 4-7 and 24-27; 2:
//! maps 0-3 and 20-23 of seed 2025; `ours` as a third argument: the candidates' chassis collides
//! with our chassis's friction and never sleeps).

use std::sync::atomic::{AtomicBool, Ordering};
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

/// A candidate car: built at a pose on a map, stepped with a command, read in the map frame.
trait LightCar {
    const NAME: &'static str;
    fn new(m: &Map, substeps: usize, x: f64, y: f64, yaw: f64) -> Self;
    fn step(&mut self, speed_mps: f64, steer_rad: f64);
    fn body(&self) -> (&PhysicsWorld, RigidBodyHandle);

    /// Whether the chassis touches the ground.
    fn body_contact(&self) -> bool {
        let (pw, h) = self.body();
        pw.bodies[h].colliders().iter().any(|c| {
            pw.narrow_phase
                .contact_pairs_with(*c)
                .any(|p| p.has_any_active_contact())
        })
    }

    fn state(&self) -> State {
        let (pw, h) = self.body();
        let rb = &pw.bodies[h];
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

/// Whether the candidates' chassis collides as ours does (friction 0.8 against the ground, the
/// lower of the two, and never asleep: the third argument `ours`); otherwise rapier's defaults
/// (friction 0.5 averaged with the ground's 0.8, sleeping allowed), the measured version.
static CHASSIS_AS_OURS: AtomicBool = AtomicBool::new(false);

/// The world both candidates share: the map's ground, one box chassis of the car's whole mass
/// above `(x, y)` facing `yaw`, and the four suspension tops in the chassis frame (x forward,
/// y up, z right), front left first, counter-clockwise.
fn chassis_world(
    m: &Map,
    substeps: usize,
    x: f64,
    y: f64,
    yaw: f64,
) -> (PhysicsWorld, RigidBodyHandle, [Vector; 4]) {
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
        .can_sleep(!CHASSIS_AS_OURS.load(Ordering::Relaxed))
        .build();
    let chassis = pw.bodies.insert(body);
    let (hl, hh, hw) = (
        v.chassis_length_m as f32 / 2.0,
        v.chassis_height_m as f32 / 2.0,
        v.chassis_width_m as f32 / 2.0,
    );
    let mut col = ColliderBuilder::cuboid(hl, hh, hw).mass(car_mass(&v));
    if CHASSIS_AS_OURS.load(Ordering::Relaxed) {
        // Our chassis's: the tyre friction against the ground (the lower of the two), never asleep.
        col = col
            .friction(v.friction as f32)
            .friction_combine_rule(CoefficientCombineRule::Min);
    }
    let col = col.build();
    pw.colliders
        .insert_with_parent(col, chassis, &mut pw.bodies);
    let (lx, ly) = (v.wheelbase_m as f32 / 2.0, v.track_m as f32 / 2.0);
    let tops = [(lx, ly), (-lx, ly), (-lx, -ly), (lx, -ly)].map(|(f, l)| Vector::new(f, 0.0, -l));
    (pw, chassis, tops)
}

fn car_mass(v: &VehicleConfig) -> f32 {
    (v.chassis_mass_kg + 4.0 * v.wheel_mass_kg) as f32
}

/// The suspension's length (top to wheel centre) where the car stands still on flat ground, as
/// our car's: the chassis's belly at the clearance.
fn static_length(v: &VehicleConfig) -> f32 {
    (v.belly_clearance_m + v.chassis_height_m / 2.0 - v.wheel_radius_m) as f32
}

/// The spring's free length: longer than the static one by the static sag, as our car's
/// spring is preloaded so that the static load leaves its wheels at the static length.
fn free_length(v: &VehicleConfig) -> f32 {
    static_length(v) + car_mass(v) * 9.81 / 4.0 / v.suspension_stiffness_n_per_m as f32
}

/// The steering angle after one step toward `target` at the steering rate, within the limits.
fn steer_toward(v: &VehicleConfig, now: f64, target: f64, dt: f64) -> f64 {
    let mx = v.max_steer_deg.to_radians();
    let rate = v.steer_rate_deg_s.to_radians() * dt;
    now + (target.clamp(-mx, mx) - now).clamp(-rate, rate)
}

/// Our wheel motor as a force at the tyre: gain (N m s / rad) on the wheel-speed error,
/// torque-limited.
fn drive_force(v: &VehicleConfig, command_mps: f64, fwd_mps: f64) -> f64 {
    let r = v.wheel_radius_m;
    (v.wheel_speed_gain_nms * (command_mps - fwd_mps) / (r * r))
        .clamp(-v.max_wheel_torque_nm / r, v.max_wheel_torque_nm / r)
}

struct RayCar {
    pw: PhysicsWorld,
    chassis: RigidBodyHandle,
    car: DynamicRayCastVehicleController,
    v: VehicleConfig,
    steer: f64,
    dt: f64,
}

impl LightCar for RayCar {
    const NAME: &'static str = "ray-cast car";

    fn new(m: &Map, substeps: usize, x: f64, y: f64, yaw: f64) -> RayCar {
        let v = VehicleConfig::default();
        let (pw, chassis, tops) = chassis_world(m, substeps, x, y, yaw);
        let mut car = DynamicRayCastVehicleController::new(chassis);
        let per_kg = |x: f64| x as f32 / car_mass(&v);
        let tuning = WheelTuning {
            suspension_stiffness: per_kg(v.suspension_stiffness_n_per_m),
            suspension_damping: per_kg(v.suspension_damping_ns_per_m),
            suspension_compression: per_kg(v.suspension_damping_ns_per_m),
            max_suspension_force: 1e5,
            // Down to the static length less our travel (the travel counts from the free length).
            max_suspension_travel: free_length(&v) - static_length(&v)
                + v.suspension_travel_m as f32,
            friction_slip: v.friction as f32,
            ..WheelTuning::default()
        };
        let r = v.wheel_radius_m as f32;
        for at in tops {
            car.add_wheel(at, -Vector::Y, Vector::Z, free_length(&v), r, &tuning);
        }
        RayCar {
            pw,
            chassis,
            car,
            v,
            steer: 0.0,
            dt: SimConfig::default().dt_s,
        }
    }

    fn step(&mut self, speed_mps: f64, steer_rad: f64) {
        self.steer = steer_toward(&self.v, self.steer, steer_rad, self.dt);
        let force = drive_force(&self.v, speed_mps, self.state().fwd_mps);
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

    fn body(&self) -> (&PhysicsWorld, RigidBodyHandle) {
        (&self.pw, self.chassis)
    }
}

/// A wheel's contact with the ground this step: the ground's point and outward normal, and the
/// spring and damper's force (N) along that normal.
struct BallContact {
    point: Vector,
    normal: Vector,
    load_n: f32,
}

struct BallCar {
    pw: PhysicsWorld,
    chassis: RigidBodyHandle,
    tops: [Vector; 4],
    map: Map,
    samples: Vec<[f32; 2]>,
    v: VehicleConfig,
    steer: f64,
    dt: f64,
}

/// Where a wheel's ball looks for the ground, in units of the wheel radius around the point
/// below its centre: the centre and rings at a half and at 0.9 of the radius, 8 points each.
fn ball_samples() -> Vec<[f32; 2]> {
    let mut v = vec![[0.0, 0.0]];
    for ring in [0.5f32, 0.9] {
        for k in 0..8 {
            let a = k as f32 * std::f32::consts::FRAC_PI_4;
            v.push([ring * a.cos(), ring * a.sin()]);
        }
    }
    v
}

impl BallCar {
    /// Wheel `k`'s contact: the first point of the ground (the map's surface at the samples
    /// around the wheel) that its ball meets when swept from the suspension's top down the
    /// suspension to the free length; none when the ground is farther.
    fn contact(&self, k: usize) -> Option<BallContact> {
        let rb = &self.pw.bodies[self.chassis];
        let pose = rb.position();
        let down = pose.rotation * -Vector::Y;
        let top = *pose * self.tops[k];
        let r = self.v.wheel_radius_m as f32;
        let free = free_length(&self.v);
        let mut best: Option<(f32, Vector)> = None;
        for [dx, dz] in &self.samples {
            // The ground point below the sample (map frame: x, -z; height up).
            let (x, y) = ((top.x + dx * r) as f64, (-(top.z + dz * r)) as f64);
            let p = Vector::new(
                top.x + dx * r,
                self.map.height_at(x, y) as f32,
                top.z + dz * r,
            );
            let along = (p - top).dot(down);
            let off = (p - top - down * along).length_squared();
            if off >= r * r {
                continue;
            }
            let s = along - (r * r - off).sqrt();
            if s <= free && best.is_none_or(|(b, _)| s < b) {
                best = Some((s, p));
            }
        }
        let (s, point) = best?;
        let length = s.max(static_length(&self.v) - self.v.suspension_travel_m as f32);
        let centre = top + down * s;
        let normal = (centre - point).normalize_or(-down);
        // How fast the chassis closes on the ground along the normal, per unit of suspension.
        let along = normal.dot(-down).max(0.1);
        let closing = -normal.dot(rb.velocity_at_point(point)) / along;
        let spring = self.v.suspension_stiffness_n_per_m as f32 * (free - length) / along;
        let load_n = (spring + self.v.suspension_damping_ns_per_m as f32 * closing).max(0.0);
        Some(BallContact {
            point,
            normal,
            load_n,
        })
    }

    /// The tyre's impulses at `c` for wheel `k`: the drive along the contact plane and the
    /// bilateral impulse that removes a fifth of the side slip (rapier's controller's), inside
    /// the friction circle of the wheel's load.
    fn tyre_impulse(&self, c: &BallContact, k: usize, drive_n: f32) -> Vector {
        let rb = &self.pw.bodies[self.chassis];
        let rot = rb.rotation();
        let steer = if k == 0 || k == 3 {
            self.steer as f32
        } else {
            0.0
        };
        let up = *rot * Vector::Y;
        let axle = Rotation::from_axis_angle(up, steer) * (*rot * Vector::Z);
        let axle = (axle - c.normal * axle.dot(c.normal)).normalize_or_zero();
        let fwd = c.normal.cross(axle).normalize_or_zero();
        let arm = c.point - rb.center_of_mass();
        let inv_inertia = rb.mass_properties().effective_world_inv_inertia;
        let ang = arm.cross(axle);
        let denom = 1.0 / rb.mass() + ang.dot(inv_inertia * ang);
        let side = -0.2 * axle.dot(rb.velocity_at_point(c.point)) / denom;
        let forward = drive_n * self.dt as f32;
        let max = self.v.friction as f32 * c.load_n * self.dt as f32;
        let total = forward.hypot(side);
        let scale = if total > max { max / total } else { 1.0 };
        (fwd * forward + axle * side) * scale
    }
}

impl LightCar for BallCar {
    const NAME: &'static str = "ball-cast car";

    fn new(m: &Map, substeps: usize, x: f64, y: f64, yaw: f64) -> BallCar {
        let v = VehicleConfig::default();
        let (pw, chassis, tops) = chassis_world(m, substeps, x, y, yaw);
        BallCar {
            pw,
            chassis,
            tops,
            map: m.clone(),
            samples: ball_samples(),
            v,
            steer: 0.0,
            dt: SimConfig::default().dt_s,
        }
    }

    fn step(&mut self, speed_mps: f64, steer_rad: f64) {
        self.steer = steer_toward(&self.v, self.steer, steer_rad, self.dt);
        let drive_n = drive_force(&self.v, speed_mps, self.state().fwd_mps) as f32;
        let contacts: Vec<(usize, BallContact)> = (0..4)
            .filter_map(|k| self.contact(k).map(|c| (k, c)))
            .collect();
        let impulses: Vec<(Vector, Vector)> = contacts
            .iter()
            .map(|(k, c)| {
                let load = c.normal * c.load_n * self.dt as f32;
                (load + self.tyre_impulse(c, *k, drive_n), c.point)
            })
            .collect();
        let rb = &mut self.pw.bodies[self.chassis];
        for (j, at) in impulses {
            rb.apply_impulse_at_point(j, at, true);
        }
        self.pw.step();
    }

    fn body(&self) -> (&PhysicsWorld, RigidBodyHandle) {
        (&self.pw, self.chassis)
    }
}

/// Mean of `f` over [t0, t1] of a drive from the plane's middle.
fn light_drive<C: LightCar>(
    m: &Map,
    substeps: usize,
    speed: f64,
    steer_deg: f64,
    yaw: f64,
    t: (f64, f64),
    f: impl Fn(&State) -> f64,
) -> f64 {
    let mut car = C::new(m, substeps, 30.0, 30.0, yaw);
    let dt = SimConfig::default().dt_s;
    let (mut sum, mut n) = (0.0, 0usize);
    let steps = (t.1 / dt).round() as usize;
    for i in 1..=steps {
        car.step(speed, steer_deg.to_radians());
        if i as f64 * dt >= t.0 {
            sum += f(&car.state());
            n += 1;
        }
    }
    sum / n.max(1) as f64
}

/// One check's values for both candidates: `row(C)` for the ray-cast and the ball-cast car.
macro_rules! both {
    ($f:ident, $($arg:expr),*) => {
        [$f::<RayCar>($($arg),*), $f::<BallCar>($($arg),*)]
    };
}

fn print_row(check: &str, ours: &[f64], light: &[Vec<f64>; 2]) {
    let f = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.3}"))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    println!(
        "| {check} | {} | {} | {} |",
        f(ours),
        f(&light[0]),
        f(&light[1])
    );
}

type Log = fn(&pietra::sim::StepLog) -> f32;

/// Our car's mean of `g` over the second half of a drive of `t` s.
fn ours(m: &Map, speed: f64, steer_deg: f64, yaw: f64, t: f32, g: Log) -> f64 {
    let sim = SimConfig::default();
    window_mean(
        &drive(m, &sim, speed, steer_deg, yaw, t as f64),
        t / 2.0,
        t,
        g,
    )
}

fn flat_speeds<C: LightCar>(n: usize) -> Vec<f64> {
    [1.0, 2.0, 4.0]
        .map(|s| light_drive::<C>(&plane(0.0, 0.0), n, s, 0.0, 0.3, (4.0, 8.0), |x| x.fwd_mps) / s)
        .to_vec()
}

fn kinematic_yaw_rate(d: f64) -> f64 {
    2.0 * d.to_radians().tan() / VehicleConfig::default().wheelbase_m
}

fn yaw_rates<C: LightCar>(n: usize) -> Vec<f64> {
    [5.0f64, 10.0, -10.0]
        .map(|d| {
            light_drive::<C>(&plane(0.0, 0.0), n, 2.0, d, 0.0, (4.0, 8.0), |x| x.yaw_rate)
                / kinematic_yaw_rate(d)
        })
        .to_vec()
}

/// The flat-ground checks, the three cars.
fn flat_checks(n: usize) {
    let flat = plane(0.0, 0.0);
    let o = [1.0, 2.0, 4.0].map(|s| ours(&flat, s, 0.0, 0.3, 8.0, |l| l.vel_body_mps[0]) / s);
    print_row(
        "flat speed / command at 1, 2, 4 m/s (within 2 %)",
        &o,
        &both!(flat_speeds, n),
    );
    let o = [5.0f64, 10.0, -10.0]
        .map(|d| ours(&flat, 2.0, d, 0.0, 8.0, |l| l.angvel_rps[2]) / kinematic_yaw_rate(d));
    print_row(
        "yaw rate / bicycle at 5, 10, -10 deg (within 3 %)",
        &o,
        &both!(yaw_rates, n),
    );
}

fn up(deg: f64) -> Map {
    plane(deg.to_radians().tan(), 0.0)
}

fn uphill<C: LightCar>(n: usize, slopes: &[f64]) -> Vec<f64> {
    slopes
        .iter()
        .map(|&d| light_drive::<C>(&up(d), n, 2.0, 0.0, 0.0, (4.0, 8.0), |x| x.fwd_mps))
        .collect()
}

fn side_rolls<C: LightCar>(n: usize) -> Vec<f64> {
    [5.0f64, 10.0, 15.0]
        .map(|d| {
            let m = plane(0.0, d.to_radians().tan());
            light_drive::<C>(&m, n, 0.0, 0.0, 0.0, (3.0, 4.0), |x| x.roll)
                .abs()
                .to_degrees()
                - d
        })
        .to_vec()
}

/// The slope checks and the climb limit, the three cars.
fn slope_checks(n: usize) {
    let slopes = [0.0f64, 10.0, 20.0, 25.0];
    let o = slopes.map(|d| ours(&up(d), 2.0, 0.0, 0.0, 8.0, |l| l.vel_body_mps[0]));
    print_row(
        "uphill speed at 0, 10, 20, 25 deg (slower and slower)",
        &o,
        &both!(uphill, n, &slopes),
    );
    let o = [5.0f64, 10.0, 15.0].map(|d| {
        let m = plane(0.0, d.to_radians().tan());
        ours(&m, 0.0, 0.0, 0.0, 4.0, |l| l.rpy_rad[0])
            .abs()
            .to_degrees()
            - d
    });
    print_row(
        "side-slope roll - slope at 5, 10, 15 deg (within 2 deg)",
        &o,
        &both!(side_rolls, n),
    );
    let sim = SimConfig::default();
    let reference = climb_speed(&SimConfig {
        solver_iterations: 16,
        ..sim.clone()
    });
    let light = both!(uphill, n, &[25.0]).map(|v| vec![v[0] / reference]);
    print_row(
        "25 deg climb / multibody at 16 substeps (within 5 %)",
        &[climb_speed(&sim) / reference],
        &light,
    );
    let steep = [30.0f64, 35.0, 40.0];
    let o = steep.map(|d| ours(&up(d), 2.0, 0.0, 0.0, 8.0, |l| l.vel_body_mps[0]));
    print_row(
        "climb limit: speed at 30, 35, 40 deg",
        &o,
        &both!(uphill, n, &steep),
    );
}

/// The comparison's sinusoid at step `i`.
fn sinusoid(i: usize) -> f64 {
    let t = i as f64 * SimConfig::default().dt_s;
    20f64.to_radians() * (std::f64::consts::TAU * t / 6.0).sin()
}

fn inside(m: &Map, p: [f64; 3]) -> bool {
    p[0] > 2.0 && p[1] > 2.0 && p[0] < m.size_x_m() - 2.0 && p[1] < m.size_y_m() - 2.0
}

/// A candidate's physics steps/s on the comparison's four drives of `m`.
fn light_rate<C: LightCar>(m: &Map, n: usize) -> f64 {
    let (mut steps, mut secs) = (0usize, 0.0);
    for s in &m.spawns {
        let mut car = C::new(m, n, s.x_m, s.y_m, s.yaw_rad);
        let t0 = Instant::now();
        for i in 0..2000 {
            car.step(2.0, sinusoid(i));
            steps += 1;
            if !inside(m, car.state().pos) {
                break;
            }
        }
        secs += t0.elapsed().as_secs_f64();
    }
    steps as f64 / secs
}

/// Our car's physics steps/s on the same drives.
fn our_rate(m: &Map, n: usize) -> f64 {
    let sim = SimConfig {
        solver_iterations: n,
        ..SimConfig::default()
    };
    let v = VehicleConfig::default();
    let (mut steps, mut secs) = (0usize, 0.0);
    for s in &m.spawns {
        let mut w = SimWorld::new(m, &sim, v.friction);
        let mut car = Car::spawn(&mut w, &v, s.x_m, s.y_m, s.yaw_rad, |x, y| {
            m.height_at(x, y)
        });
        let t0 = Instant::now();
        for i in 0..2000 {
            let c = Command {
                speed_mps: 2.0,
                steer_rad: sinusoid(i),
            };
            car.apply(&mut w, c, sim.dt_s);
            w.step();
            steps += 1;
            if !inside(m, car.state(&w).pos_m) {
                break;
            }
        }
        secs += t0.elapsed().as_secs_f64();
    }
    steps as f64 / secs
}

/// The three cars' physics steps/s on the same 4 drives of the rock map, one after the other.
fn rock_map(n: usize) {
    let m = generate_map(&TerrainConfig::default(), 2024, 20, Split::Test, 4);
    let o = our_rate(&m, n);
    let [r, b] = both!(light_rate, &m, n);
    println!(
        "\nrock map 20, the same 4 drives, one thread, one after the other: multibody car (ours) \
         {o:.0} physics steps/s, ray-cast car {r:.0} ({:.1}x), ball-cast car {b:.0} ({:.1}x)",
        r / o,
        b / o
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

/// A candidate's drive under the trials' endings (the footprint's edge rule approximated by its
/// centre within the margin plus the footprint's half diagonal).
fn light_episode<C: LightCar>(
    m: &Map,
    n: usize,
    s: &SpawnPose,
    k: usize,
    tc: &TrialConfig,
) -> Ending {
    let v = VehicleConfig::default();
    let dt = SimConfig::default().dt_s;
    let edge = tc.edge_margin_m + 0.5 * v.chassis_length_m.hypot(v.chassis_width_m);
    let mut car = C::new(m, n, s.x_m, s.y_m, s.yaw_rad);
    let (mut slow_s, mut path, mut last) = (0.0, 0.0, [s.x_m, s.y_m, 0.0]);
    let steps = (tc.time_limit_s / dt).round() as usize;
    let mut touching = Vec::with_capacity(steps);
    let mut ride = 0.0;
    let share = |t: &[bool]| body_share(t, tc.stuck_time_s / dt);
    for i in 0..steps {
        car.step(2.0, steer_of(k, i as f64 * dt));
        touching.push(car.body_contact());
        let st = car.state();
        ride += st.pos[2] - m.height_at(st.pos[0], st.pos[1]);
        path += (st.pos[0] - last[0]).hypot(st.pos[1] - last[1]);
        last = st.pos;
        slow_s = if st.fwd_mps < tc.stuck_speed_mps {
            slow_s + dt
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
        if let Some(end) = end {
            return Ending {
                end,
                at: [last[0], last[1]],
                path,
                body: share(&touching),
                ride: ride / touching.len() as f64,
            };
        }
    }
    Ending {
        end: EndReason::TimeLimit,
        at: [last[0], last[1]],
        path,
        body: share(&touching),
        ride: ride / touching.len() as f64,
    }
}

/// The share of the last `window` steps in which the chassis touched the ground.
fn body_share(touching: &[bool], window: f64) -> f64 {
    let tail = &touching[touching.len().saturating_sub(window.round() as usize)..];
    tail.iter().filter(|t| **t).count() as f64 / tail.len().max(1) as f64
}

/// How a drive ended, where (m, map frame), after how long a path (m), and the share of its
/// last 3 s (the stuck window) in which the chassis touched the ground.
struct Ending {
    end: EndReason,
    at: [f64; 2],
    path: f64,
    body: f64,
    /// The chassis centre's mean height above the ground below it (m) over the drive.
    ride: f64,
}

/// Our car's drive `k` from `s`.
fn our_episode(m: &Map, s: &SpawnPose, k: usize, tc: &TrialConfig) -> Ending {
    let (sim, v) = (SimConfig::default(), VehicleConfig::default());
    let e = run_episode(m, &v, &sim, tc, *s, &mut Sinusoid(k));
    let last = e.log.last().map(|l| l.pos_m).unwrap_or([0.0; 3]);
    let path: f64 = e
        .log
        .windows(2)
        .map(|w| {
            ((w[1].pos_m[0] - w[0].pos_m[0]) as f64).hypot((w[1].pos_m[1] - w[0].pos_m[1]) as f64)
        })
        .sum();
    let t_end = e.log.last().map_or(0.0, |l| l.t_s);
    let window: Vec<bool> = (e.log.iter())
        .filter(|l| l.t_s > t_end - tc.stuck_time_s as f32)
        .map(|l| l.body_contact)
        .collect();
    Ending {
        end: e.end,
        at: [last[0] as f64, last[1] as f64],
        path,
        body: body_share(&window, window.len() as f64),
        ride: e
            .log
            .iter()
            .map(|l| l.pos_m[2] as f64 - m.height_at(l.pos_m[0] as f64, l.pos_m[1] as f64))
            .sum::<f64>()
            / e.log.len().max(1) as f64,
    }
}

/// The three cars on the same drives over quick's maps `maps` of `split`: endings, paths and
/// how each candidate agrees with ours.
fn drives(n: usize, seed: u64, split: Split, maps: std::ops::Range<usize>, per_map: usize) {
    let tc = TrialConfig {
        time_limit_s: 20.0,
        ..TrialConfig::default()
    };
    let mut rows: Vec<[Ending; 3]> = Vec::new();
    let label = format!("{split:?} maps {maps:?} of seed {seed}");
    for map_id in maps {
        let m = generate_map(&TerrainConfig::default(), seed, map_id, split, per_map);
        for (j, s) in m.spawns.iter().enumerate() {
            let k = map_id * per_map + j;
            let [r, b] = both!(light_episode, &m, n, s, k, &tc);
            rows.push([our_episode(&m, s, k, &tc), r, b]);
        }
    }
    let count = |i: usize, f: &dyn Fn(&Ending, &Ending) -> bool| {
        rows.iter().filter(|r| f(&r[0], &r[i])).count()
    };
    println!("\n{} drives of at most 20 s on the {label}:\n", rows.len());
    println!("| ending | multibody car (ours) | ray-cast car | ball-cast car |\n|---|---|---|---|");
    for e in [
        EndReason::TimeLimit,
        EndReason::Stuck,
        EndReason::LeftMap,
        EndReason::Rollover,
    ] {
        let c: Vec<usize> = (0..3)
            .map(|i| rows.iter().filter(|r| r[i].end == e).count())
            .collect();
        println!("| {e:?} | {} | {} | {} |", c[0], c[1], c[2]);
    }
    let stuck = |x: &Ending| x.end == EndReason::Stuck;
    let body_mean = |i: usize, f: &dyn Fn(&[Ending; 3]) -> bool| {
        let v: Vec<f64> = rows.iter().filter(|r| f(r)).map(|r| r[i].body).collect();
        if v.is_empty() {
            return "- (0 drives)".to_string();
        }
        format!(
            "{:.2} ({} drives)",
            v.iter().sum::<f64>() / v.len() as f64,
            v.len()
        )
    };
    let ride: Vec<String> = (0..3)
        .map(|i| {
            format!(
                "{:.3}",
                rows.iter().map(|r| r[i].ride).sum::<f64>() / rows.len() as f64
            )
        })
        .collect();
    println!(
        "\nchassis centre above the ground below it, mean over the drives (m): ours {}, ray-cast car {}, ball-cast car {}",
        ride[0], ride[1], ride[2]
    );
    println!(
        "ours, chassis on the ground over the stuck window: stuck drives {}, the others' last 3 s {}",
        body_mean(0, &|r| stuck(&r[0])),
        body_mean(0, &|r| !stuck(&r[0]))
    );
    for (i, name) in [(1, RayCar::NAME), (2, BallCar::NAME)] {
        let mean =
            |f: &dyn Fn(&[Ending; 3]) -> f64| rows.iter().map(f).sum::<f64>() / rows.len() as f64;
        println!(
            "\n{name} against ours: same ending {} of {}; both stuck {}; stuck only ours {}; stuck only {name} {}; mean path {:.2} m against {:.2} m; mean distance between the ends {:.2} m",
            count(i, &|o, c| o.end == c.end),
            rows.len(),
            count(i, &|o, c| stuck(o) && stuck(c)),
            count(i, &|o, c| stuck(o) && !stuck(c)),
            count(i, &|o, c| !stuck(o) && stuck(c)),
            mean(&|r| r[i].path),
            mean(&|r| r[0].path),
            mean(&|r| (r[0].at[0] - r[i].at[0]).hypot(r[0].at[1] - r[i].at[1])),
        );
        println!(
            "{name}, chassis on the ground over the stuck window: stuck in both {}, stuck only {name} {}, not stuck {}",
            body_mean(i, &|r| stuck(&r[0]) && stuck(&r[i])),
            body_mean(i, &|r| !stuck(&r[0]) && stuck(&r[i])),
            body_mean(i, &|r| !stuck(&r[i])),
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n = match args.first().map(|a| a.parse::<usize>()) {
        None => SimConfig::default().solver_iterations,
        Some(Ok(n)) if n > 0 => n,
        _ => usage(),
    };
    // The drives' maps: set 0, quick's training maps 0-3 and test maps 20-23; set 1, the next
    // four of each (4-7, 24-27); set 2, maps 0-3 and 20-23 of seed 2025.
    let set = match args.get(1).map(|a| a.parse::<usize>()) {
        None => 0,
        Some(Ok(s)) if s <= 2 => s,
        _ => usage(),
    };
    match args.get(2).map(String::as_str) {
        None => {}
        Some("ours") => CHASSIS_AS_OURS.store(true, Ordering::Relaxed),
        Some(_) => usage(),
    }
    let (seed, first) = match set {
        2 => (2025, 0),
        s => (2024, 4 * s),
    };
    println!(
        "| check | multibody car (ours) | ray-cast car, {n} substeps | ball-cast car, {n} substeps |\n|---|---|---|---|"
    );
    flat_checks(n);
    slope_checks(n);
    rock_map(n);
    drives(n, seed, Split::Train, first..first + 4, 10);
    drives(n, seed, Split::Test, 20 + first..24 + first, 10);
}

fn usage() -> ! {
    eprintln!("usage: raycast_car [SUBSTEPS] [MAP_SET: 0, 1 or 2] [ours]");
    std::process::exit(2);
}
