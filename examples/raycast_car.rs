//! Two lighter car models, measured as candidates and not used by the harness, beside our
//! multibody car: one rigid chassis on four suspensions, the box carrying our sprung mass and the
//! wheels' mass placed at their static centres, spawned at rest above the highest ground under it
//! as ours is.
//!
//! - **Ray-cast car**: rapier's `DynamicRayCastVehicleController`, one ray per wheel, with our
//!   suspension (stiffness and damping per unit mass, travel), tyre friction 0.8 as its friction
//!   slip, our wheel radius, and a drive force from our wheel-speed gain and torque limit.
//! - **Ball-cast car**: each wheel a ball of our wheel radius swept down its suspension onto the
//!   map's surface as rapier triangulates it (every vertex, edge and face near the sweep tested
//!   exactly: `pietra::sim::sweep_ball`, checked here against parry's shape cast on the rock
//!   map), so a sloped surface or a rock's edge meets the wheel as it meets a ball wheel. The
//!   spring and damper (ours, in N/m and N s/m) push along the contact normal at the contact
//!   point; the tyres,
//!   steered with our Ackermann angles, drive along their contact planes and hold the side slip
//!   at zero, solved together by sequential impulses over the chassis's velocity
//!   (`grip_impulses`), each inside a friction circle of 0.8 times its wheel's load.
//!
//! Both springs are preloaded as ours is: the car stands on flat ground with its belly at our
//! clearance, and the wheels travel our 0.2 m up from there.
//!
//! It runs the physical checks of docs/simulator.md beside our multibody car's values
//! (`sim::checks`), times the three cars on the engine comparison's rock map, drives them
//! straight at single boulders, and drives them on the same sinusoids over quick's training and
//! test maps beside ours at twice the substeps and ours from a start 1 cm away, the spread of our
//! own car (docs/performance.md, "Navigation speed").
//!
//! `cargo run --release --example raycast_car -- [SUBSTEPS] [MAP_SET]` (default: ours, 8; map set
//! 0: the drives on quick's training maps 0-3 and test maps 20-23; 1: maps 4-7 and 24-27; 2:
//! maps 0-3 and 20-23 of seed 2025; 3: the same of seed 2026, with the third rule's replays from
//! ours' poses; `ours` as a third argument: the candidates' chassis collides
//! with our chassis's friction and never sleeps). `raycast_car boulder HEIGHT OFFSET`: the three
//! cars' crossing of one boulder of radius 1.5 m, with the ground's forces on wheels and chassis
//! and the wheels' extension while the chassis touches; `raycast_car slope DEGREES`: ours' and
//! the ball-cast car's tyre loads and traction straight up a slope.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use pietra::Split;
use pietra::config::{SimConfig, TerrainConfig, TrialConfig, VehicleConfig};
use pietra::sim::checks::{climb_speed, drive, plane, window_mean};
use pietra::sim::{
    Car, CarState, Command, Driver, EndReason, SimWorld, ground_collider, run_episode, sweep_ball,
};
use pietra::terrain::{Map, SpawnPose, generate_map};
use rapier3d::control::{DynamicRayCastVehicleController, WheelTuning};
use rapier3d::parry::query::{ShapeCastOptions, cast_shapes};
use rapier3d::parry::shape::Ball;
use rapier3d::prelude::*;

/// The state in the map frame: position, forward speed, yaw rate, roll, tilt.
struct State {
    pos: [f64; 3],
    fwd_mps: f64,
    yaw_rate: f64,
    roll: f64,
    tilt: f64,
    yaw: f64,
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
    /// The wheels' summed normal load (N) and their extensions below the static position (m).
    fn wheels(&self) -> (f64, [f64; 4]);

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
            yaw: fwd[1].atan2(fwd[0]),
            tilt: up[2].clamp(-1.0, 1.0).acos(),
        }
    }
}

/// The highest ground under the centre and the wheels of a car at map pose `(x, y, yaw)`: the
/// candidates spawn at rest above it, as our car does.
fn spawn_top(m: &Map, v: &VehicleConfig, x: f64, y: f64, yaw: f64) -> f64 {
    let (c, s) = (yaw.cos(), yaw.sin());
    pietra::sim::wheel_offsets(v)
        .iter()
        .map(|[f, l]| m.height_at(x + f * c - l * s, y + f * s + l * c))
        .fold(m.height_at(x, y), f64::max)
}

/// The four wheels' masses as point masses at their static centres in the chassis frame.
fn wheel_masses(v: &VehicleConfig) -> MassProperties {
    let (lx, ly) = (v.wheelbase_m as f32 / 2.0, v.track_m as f32 / 2.0);
    let wheel_y = (v.wheel_radius_m - v.belly_clearance_m - v.chassis_height_m / 2.0) as f32;
    [(lx, ly), (-lx, ly), (-lx, -ly), (lx, -ly)]
        .map(|(f, l)| {
            MassProperties::new(
                Vector::new(f, wheel_y, -l),
                v.wheel_mass_kg as f32,
                Vector::ZERO,
            )
        })
        .into_iter()
        .fold(
            MassProperties::new(Vector::ZERO, 0.0, Vector::ZERO),
            |a, b| a + b,
        )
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
    let z0 = spawn_top(m, &v, x, y, yaw) + v.belly_clearance_m + v.chassis_height_m / 2.0 + 0.03;
    let (lx, ly) = (v.wheelbase_m as f32 / 2.0, v.track_m as f32 / 2.0);
    let wheels = wheel_masses(&v);
    // The box carries the sprung mass; the wheels' mass sits at their static centres, as ours.
    let body = RigidBodyBuilder::dynamic()
        .pose(Pose::from_parts(
            Vector::new(x as f32, z0 as f32, -y as f32),
            Rotation::from_axis_angle(Vector::Y, yaw as f32),
        ))
        .additional_mass_properties(wheels)
        .can_sleep(!CHASSIS_AS_OURS.load(Ordering::Relaxed))
        .build();
    let chassis = pw.bodies.insert(body);
    let (hl, hh, hw) = (
        v.chassis_length_m as f32 / 2.0,
        v.chassis_height_m as f32 / 2.0,
        v.chassis_width_m as f32 / 2.0,
    );
    let mut col = ColliderBuilder::cuboid(hl, hh, hw).mass(v.chassis_mass_kg as f32);
    if CHASSIS_AS_OURS.load(Ordering::Relaxed) {
        // Our chassis's: the tyre friction against the ground (the lower of the two), never asleep.
        col = col
            .friction(v.friction as f32)
            .friction_combine_rule(CoefficientCombineRule::Min);
    }
    let col = col.build();
    pw.colliders
        .insert_with_parent(col, chassis, &mut pw.bodies);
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

    fn wheels(&self) -> (f64, [f64; 4]) {
        let w = self.car.wheels();
        let load = w.iter().map(|w| w.wheel_suspension_force as f64).sum();
        let ext = std::array::from_fn(|k| {
            (w[k].raycast_info().suspension_length - static_length(&self.v)) as f64
        });
        (load, ext)
    }
}

/// A wheel's contact with the ground this step: the ground's point and outward normal, and the
/// spring and damper's force (N) along that normal.
struct BallContact {
    point: Vector,
    normal: Vector,
    load_n: f32,
}

fn from_map(p: [f64; 3]) -> Vector {
    Vector::new(p[0] as f32, p[2] as f32, -p[1] as f32)
}

struct BallCar {
    pw: PhysicsWorld,
    chassis: RigidBodyHandle,
    tops: [Vector; 4],
    ground: ColliderHandle,
    map: Map,
    v: VehicleConfig,
    steer: f64,
    dt: f64,
}

impl BallCar {
    /// Wheel `k`'s suspension top and axis (down) in rapier's frame.
    fn axis(&self, k: usize) -> (Vector, Vector) {
        let pose = self.pw.bodies[self.chassis].position();
        (*pose * self.tops[k], pose.rotation * -Vector::Y)
    }

    /// Where wheel `k`'s ball, swept from the suspension's top down its axis, first meets the
    /// map's triangulated surface within the free length ([`sweep_ball`]): distance swept, ground
    /// point and outward normal, in rapier's frame.
    fn hit(&self, k: usize) -> Option<(f32, Vector, Vector)> {
        let (top, down) = self.axis(k);
        let r = self.v.wheel_radius_m;
        let (s, p, n) = sweep_ball(
            &self.map,
            to_map(top),
            to_map(down),
            r,
            free_length(&self.v) as f64,
        )?;
        Some((s as f32, from_map(p), from_map(n)))
    }

    /// The same sweep by parry's shape cast against the ground collider (the reference the
    /// example checks [`sweep_ball`] against; 30 times slower).
    fn parry_hit(&self, k: usize) -> Option<(f32, Vector, Vector)> {
        let (top, down) = self.axis(k);
        let ground = &self.pw.colliders[self.ground];
        let options = ShapeCastOptions {
            max_time_of_impact: free_length(&self.v),
            stop_at_penetration: true,
            compute_impact_geometry_on_penetration: true,
            ..ShapeCastOptions::default()
        };
        let hit = cast_shapes(
            &Pose::from_translation(top),
            down,
            &Ball::new(self.v.wheel_radius_m as f32),
            ground.position(),
            Vector::ZERO,
            ground.shape(),
            options,
        )
        .ok()??;
        let normal = (ground.position().rotation * hit.normal2).normalize_or(-down);
        Some((
            hit.time_of_impact,
            *ground.position() * hit.witness2,
            normal,
        ))
    }

    /// Wheel `k`'s contact: the ground point and normal where its swept ball first meets the
    /// surface, and the spring and damper's load there; none when the ground is farther than
    /// the free length.
    fn contact(&self, k: usize) -> Option<BallContact> {
        let rb = &self.pw.bodies[self.chassis];
        let down = rb.rotation() * -Vector::Y;
        let free = free_length(&self.v);
        let (s, point, normal) = self.hit(k)?;
        let length = s.max(static_length(&self.v) - self.v.suspension_travel_m as f32);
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
}

/// Sequential-impulse sweeps over the four tyres per step (the side slip converges within them).
const GRIP_PASSES: usize = 4;

/// The wheels' steering angles (FL, RL, RR, FR) for the bicycle angle `steer`: Ackermann's, as
/// our car's `Car::apply` sets them.
fn ackermann(v: &VehicleConfig, steer: f64) -> [f64; 4] {
    let (l, half_t, tan_d) = (v.wheelbase_m, v.track_m / 2.0, steer.tan());
    [
        (l * tan_d / (l - half_t * tan_d)).atan(),
        0.0,
        0.0,
        (l * tan_d / (l + half_t * tan_d)).atan(),
    ]
}

impl BallCar {
    /// The tyres' impulses at `contacts` solved together: the drive along each contact plane and
    /// side impulses that remove the side slip at every contact, by sequential impulses over the
    /// chassis's velocity (`passes` sweeps), each wheel's total inside its friction circle.
    fn grip_impulses(
        &self,
        contacts: &[(usize, BallContact)],
        drive_n: f32,
        passes: usize,
    ) -> Vec<Vector> {
        let rb = &self.pw.bodies[self.chassis];
        let rot = *rb.rotation();
        let com = rb.center_of_mass();
        let inv_i = rb.mass_properties().effective_world_inv_inertia;
        let inv_m = 1.0 / rb.mass();
        let (mut lin, mut ang) = (rb.linvel(), rb.angvel());
        let dt = self.dt as f32;
        let frames: Vec<(Vector, Vector, Vector, f32, f32)> = contacts
            .iter()
            .map(|(k, c)| {
                let steer = ackermann(&self.v, self.steer)[*k] as f32;
                let up = rot * Vector::Y;
                let axle = Rotation::from_axis_angle(up, steer) * (rot * Vector::Z);
                let axle = (axle - c.normal * axle.dot(c.normal)).normalize_or_zero();
                let fwd = c.normal.cross(axle).normalize_or_zero();
                let arm = c.point - com;
                let a = arm.cross(axle);
                let denom = inv_m + a.dot(inv_i * a);
                (
                    axle,
                    fwd,
                    arm,
                    denom,
                    self.v.friction as f32 * c.load_n * dt,
                )
            })
            .collect();
        let forward = drive_n * dt;
        let mut acc = vec![(0.0f32, 0.0f32); contacts.len()];
        for _ in 0..passes {
            for (j, &(axle, fwd, arm, denom, max)) in frames.iter().enumerate() {
                let slip = axle.dot(lin + ang.cross(arm));
                let (mut f, mut sd) = (forward, acc[j].1 - slip / denom);
                let total = f.hypot(sd);
                if total > max {
                    (f, sd) = (f * max / total, sd * max / total);
                }
                let d = fwd * (f - acc[j].0) + axle * (sd - acc[j].1);
                lin += d * inv_m;
                ang += inv_i * arm.cross(d);
                acc[j] = (f, sd);
            }
        }
        frames
            .iter()
            .zip(&acc)
            .map(|(&(axle, fwd, ..), &(f, sd))| fwd * f + axle * sd)
            .collect()
    }
}

impl BallCar {
    /// This step's wheel contacts and their tyres' impulses at a commanded `speed_mps`.
    fn tyres(&self, speed_mps: f64) -> Vec<(BallContact, Vector)> {
        let drive_n = drive_force(&self.v, speed_mps, self.state().fwd_mps) as f32;
        let contacts: Vec<(usize, BallContact)> = (0..4)
            .filter_map(|k| self.contact(k).map(|c| (k, c)))
            .collect();
        let tyres = self.grip_impulses(&contacts, drive_n, GRIP_PASSES);
        contacts.into_iter().map(|(_, c)| c).zip(tyres).collect()
    }
}

impl LightCar for BallCar {
    const NAME: &'static str = "ball-cast car";

    fn new(m: &Map, substeps: usize, x: f64, y: f64, yaw: f64) -> BallCar {
        let v = VehicleConfig::default();
        let (pw, chassis, tops) = chassis_world(m, substeps, x, y, yaw);
        let ground = (pw.colliders.iter())
            .find(|(_, c)| c.parent().is_none())
            .map(|(h, _)| h)
            .expect("the world has its ground");
        BallCar {
            pw,
            chassis,
            tops,
            ground,
            map: m.clone(),
            v,
            steer: 0.0,
            dt: SimConfig::default().dt_s,
        }
    }

    fn step(&mut self, speed_mps: f64, steer_rad: f64) {
        self.steer = steer_toward(&self.v, self.steer, steer_rad, self.dt);
        let impulses: Vec<(Vector, Vector)> = (self.tyres(speed_mps).into_iter())
            .map(|(c, t)| (c.normal * c.load_n * self.dt as f32 + t, c.point))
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

    fn wheels(&self) -> (f64, [f64; 4]) {
        let load = (0..4)
            .filter_map(|k| self.contact(k))
            .map(|c| c.load_n as f64);
        let ext = std::array::from_fn(|k| {
            let s = self.hit(k).map_or(free_length(&self.v), |h| h.0.max(0.0));
            (s - static_length(&self.v)) as f64
        });
        (load.sum(), ext)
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
    // The same slopes over 12-16 s of a 16 s drive: past the start's slide.
    let o = steep.map(|d| ours(&up(d), 2.0, 0.0, 0.0, 16.0, |l| l.vel_body_mps[0]));
    print_row(
        "climb limit after the start: speed over 12-16 s at 30, 35, 40 deg",
        &o,
        &both!(uphill_late, n, &steep),
    );
}

fn uphill_late<C: LightCar>(n: usize, slopes: &[f64]) -> Vec<f64> {
    slopes
        .iter()
        .map(|&d| light_drive::<C>(&up(d), n, 2.0, 0.0, 0.0, (12.0, 16.0), |x| x.fwd_mps))
        .collect()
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

/// The ball-cast car's own sweep against parry's shape cast on the rock map, at every 10th step
/// of a 20 s sinusoid drive from each of the map's spawns: the largest differences.
fn sweep_check(m: &Map, n: usize) {
    let (mut ds, mut dp, mut dn, mut missed, mut tests) = (0.0f32, 0.0f32, 0.0f32, 0, 0);
    for (j, sp) in m.spawns.iter().enumerate() {
        let mut car = BallCar::new(m, n, sp.x_m, sp.y_m, sp.yaw_rad);
        for i in 0..2000 {
            car.step(2.0, steer_of(j, i as f64 * 0.01));
            if i % 10 != 0 {
                continue;
            }
            for k in 0..4 {
                tests += 1;
                match (car.hit(k), car.parry_hit(k)) {
                    (Some(a), Some(b)) if b.0 > 0.0 => {
                        ds = ds.max((a.0 - b.0).abs());
                        dp = dp.max((a.1 - b.1).length());
                        dn = dn.max((a.2 - b.2).length());
                    }
                    (None, None) => {}
                    (Some(_), Some(_)) => {}
                    _ => missed += 1,
                }
            }
        }
    }
    println!(
        "\nball-cast car's sweep against parry's shape cast, {tests} wheel sweeps on rock map 20: \
         largest difference in distance {ds:.2e} m, in the ground point {dp:.2e} m, in the normal \
         {dn:.2e}; found by one and not the other: {missed}"
    );
}

/// The three cars' physics steps/s on the same 4 drives of the rock map, one after the other.
fn rock_map(n: usize) {
    let m = generate_map(&TerrainConfig::default(), 2024, 20, Split::Test, 4);
    sweep_check(&m, n);
    let o = our_rate(&m, n);
    let [r, b] = both!(light_rate, &m, n);
    println!(
        "\nrock map 20, the same 4 drives, one thread, one after the other: multibody car (ours) \
         {o:.0} physics steps/s, ray-cast car {r:.0} ({:.1}x), ball-cast car {b:.0} ({:.1}x)",
        r / o,
        b / o
    );
}

/// A 60 x 60 m flat map at 0.1 m (quick's cell) with one of the generator's boulders: a
/// paraboloid of radius `radius` and height `height`, 8 m ahead of the checks' start (30, 30)
/// and `offset` to its left.
fn one_rock(radius: f64, height: f64, offset: f64) -> Map {
    let (n, cell) = (601, 0.1);
    let mut m = Map::flat(0, Split::Train, n, n, cell);
    for iy in 0..n {
        for ix in 0..n {
            let (dx, dy) = (ix as f64 * cell - 38.0, iy as f64 * cell - 30.0 - offset);
            let q = (dx * dx + dy * dy) / (radius * radius);
            if q < 1.0 {
                m.elevation_m[iy * n + ix] = (height * (1.0 - q)) as f32;
            }
        }
    }
    m
}

/// One boulder in the way of a straight drive at 2 m/s: for each radius and lateral offset, the
/// heights (the generator's, at most 0.45 of the radius) each car drives past ('P': its centre
/// 2 m beyond the rock within 12 s) or not ('.').
fn rock_climbs(n: usize) {
    let sim = SimConfig {
        solver_iterations: n,
        ..SimConfig::default()
    };
    let past = |radius: f64, x: f64| x > 38.0 + radius + 2.0;
    println!(
        "\none boulder, straight at 2 m/s, heights 0.10, 0.15, ... m up to 0.45 of the radius \
         (P: drove past it within 12 s):\n"
    );
    println!(
        "| radius, offset to the left | heights | multibody car (ours) | ray-cast car | ball-cast car |\n|---|---|---|---|---|"
    );
    for radius in [0.75, 1.5] {
        for offset in [0.0, 0.4, 0.75] {
            let heights: Vec<f64> = (2..=14)
                .map(|i| i as f64 * 0.05)
                .filter(|h| *h <= 0.45 * radius + 1e-9)
                .collect();
            let (mut o, mut r, mut b) = (String::new(), String::new(), String::new());
            for &h in &heights {
                let m = one_rock(radius, h, offset);
                let e = drive(&m, &sim, 2.0, 0.0, 0.0, 12.0);
                let x = e.log.last().map_or(0.0, |l| l.pos_m[0] as f64);
                let mark = |ok: bool| if ok { 'P' } else { '.' };
                o.push(mark(past(radius, x)));
                let [xr, xb] = both!(light_drive, &m, n, 2.0, 0.0, 0.0, (11.99, 12.0), |s| s.pos
                    [0]);
                r.push(mark(past(radius, xr)));
                b.push(mark(past(radius, xb)));
            }
            println!(
                "| {radius} m, {offset} m | {:.2}-{:.2} | {o} | {r} | {b} |",
                heights[0],
                heights[heights.len() - 1]
            );
        }
    }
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
    steer: &dyn Fn(f64) -> f64,
    tc: &TrialConfig,
) -> Ending {
    let v = VehicleConfig::default();
    let dt = SimConfig::default().dt_s;
    let edge = tc.edge_margin_m + 0.5 * v.chassis_length_m.hypot(v.chassis_width_m);
    let mut car = C::new(m, n, s.x_m, s.y_m, s.yaw_rad);
    let (mut slow_s, mut path, mut last) = (0.0, 0.0, [s.x_m, s.y_m, 0.0]);
    let steps = (tc.time_limit_s / dt).round() as usize;
    let mut touching = Vec::with_capacity(steps);
    let mut poses: Vec<[f64; 3]> = Vec::with_capacity(steps);
    let approach = |p: &[[f64; 3]]| p[p.len().saturating_sub(500)];
    let mut ride = 0.0;
    let share = |t: &[bool]| body_share(t, tc.stuck_time_s / dt);
    for i in 0..steps {
        car.step(2.0, steer(i as f64 * dt));
        touching.push(car.body_contact());
        let st = car.state();
        poses.push([st.pos[0], st.pos[1], st.yaw]);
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
                under: 0.0,
                approach: approach(&poses),
                replay: None,
                starts: Vec::new(),
            };
        }
    }
    Ending {
        end: EndReason::TimeLimit,
        at: [last[0], last[1]],
        path,
        body: share(&touching),
        ride: ride / touching.len() as f64,
        under: 0.0,
        approach: approach(&poses),
        replay: None,
        starts: Vec::new(),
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
    /// How far the highest ground within 0.8 m of the end (the chassis's half width) rises
    /// above the mean ground 2 m around it (m): the rock under the chassis.
    under: f64,
    /// The pose (x, y, yaw) 5 s before the end: 2 s before a stuck drive's slow window.
    approach: [f64; 3],
    /// For a drive stuck where ours is not: whether ours and this car stick when each drives
    /// straight at 2 m/s from this car's approach pose.
    replay: Option<[bool; 2]>,
    /// Ours only: the poses (x, y, yaw) at [`REPLAY_FROM_S`] that the drive reached.
    starts: Vec<[f64; 3]>,
}

/// The times of ours' drives from whose poses the third rule's replays start (s).
const REPLAY_FROM_S: [f32; 3] = [3.0, 6.0, 9.0];

/// The rise of the highest ground within 0.8 m of `at` over the mean ground on the circle of
/// 2 m around it.
fn rock_under(m: &Map, at: [f64; 2]) -> f64 {
    let mut top = f64::NEG_INFINITY;
    for i in -8..=8 {
        for j in -8..=8 {
            let (dx, dy) = (i as f64 * 0.1, j as f64 * 0.1);
            if dx.hypot(dy) <= 0.8 {
                top = top.max(m.height_at(at[0] + dx, at[1] + dy));
            }
        }
    }
    let ring: f64 = (0..36)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 36.0;
            m.height_at(at[0] + 2.0 * a.cos(), at[1] + 2.0 * a.sin())
        })
        .sum::<f64>()
        / 36.0;
    top - ring
}

/// Our car's drive `k` from `s`, at `substeps` solver substeps.
fn our_episode(m: &Map, s: &SpawnPose, k: usize, tc: &TrialConfig, substeps: usize) -> Ending {
    our_episode_with(m, s, &mut Sinusoid(k), tc, substeps)
}

/// Straight ahead at 2 m/s.
struct Straight;
impl Driver for Straight {
    fn command(&mut self, _t: f64, _s: &CarState) -> Command {
        Command {
            speed_mps: 2.0,
            steer_rad: 0.0,
        }
    }
}

/// Our car's drive by `d` from `s`, at `substeps` solver substeps.
fn our_episode_with(
    m: &Map,
    s: &SpawnPose,
    d: &mut dyn Driver,
    tc: &TrialConfig,
    substeps: usize,
) -> Ending {
    let sim = SimConfig {
        solver_iterations: substeps,
        ..SimConfig::default()
    };
    let v = VehicleConfig::default();
    let e = run_episode(m, &v, &sim, tc, *s, d);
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
        under: 0.0,
        approach: e
            .log
            .get(e.log.len().saturating_sub(500))
            .map_or([s.x_m, s.y_m, s.yaw_rad], |l| {
                [l.pos_m[0] as f64, l.pos_m[1] as f64, l.rpy_rad[2] as f64]
            }),
        replay: None,
        starts: REPLAY_FROM_S
            .iter()
            .filter_map(|&t| e.log.iter().find(|l| l.t_s >= t))
            .map(|l| [l.pos_m[0] as f64, l.pos_m[1] as f64, l.rpy_rad[2] as f64])
            .collect(),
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
fn drives(
    n: usize,
    seed: u64,
    split: Split,
    maps: std::ops::Range<usize>,
    per_map: usize,
    replays: bool,
) {
    let tc = TrialConfig {
        time_limit_s: 20.0,
        ..TrialConfig::default()
    };
    let mut rows: Vec<[Ending; 5]> = Vec::new();
    let label = format!("{split:?} maps {maps:?} of seed {seed}");
    let first = maps.start;
    let maps = maps_of(seed, split, maps, per_map);
    let mut on_map = Vec::new();
    for (i, (map_id, m)) in (first..).zip(&maps).enumerate() {
        for (j, s) in m.spawns.iter().enumerate() {
            on_map.push(i);
            let k = map_id * per_map + j;
            let [r, b] = both!(light_episode, &m, n, s, &|t| steer_of(k, t), &tc);
            let ours = SimConfig::default().solver_iterations;
            let shifted = SpawnPose {
                x_m: s.x_m + 0.01,
                ..*s
            };
            let mut row = [
                our_episode(m, s, k, &tc, ours),
                r,
                b,
                our_episode(m, s, k, &tc, 2 * ours),
                our_episode(m, &shifted, k, &tc, ours),
            ];
            for e in &mut row {
                e.under = rock_under(m, e.at);
            }
            replay_stuck_only(m, n, &mut row, &tc);
            rows.push(row);
        }
    }
    println!("\n{} drives of at most 20 s on the {label}:\n", rows.len());
    println!(
        "| ending | multibody car (ours) | ray-cast car | ball-cast car | ours at twice the substeps | ours from 1 cm further along x |\n|---|---|---|---|---|---|"
    );
    for e in [
        EndReason::TimeLimit,
        EndReason::Stuck,
        EndReason::LeftMap,
        EndReason::Rollover,
    ] {
        let c: Vec<String> = (0..5)
            .map(|i| rows.iter().filter(|r| r[i].end == e).count().to_string())
            .collect();
        println!("| {e:?} | {} |", c.join(" | "));
    }
    let stuck = |x: &Ending| x.end == EndReason::Stuck;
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
        body_mean(&rows, 0, &|r| stuck(&r[0])),
        body_mean(&rows, 0, &|r| !stuck(&r[0]))
    );
    compare(&rows);
    if replays {
        let of_row: Vec<&Map> = on_map.iter().map(|&i| &maps[i]).collect();
        same_approaches(&of_row, n, &rows, &tc);
    }
}

fn maps_of(seed: u64, split: Split, maps: std::ops::Range<usize>, per_map: usize) -> Vec<Map> {
    let t = TerrainConfig::default();
    maps.map(|id| generate_map(&t, seed, id, split, per_map))
        .collect()
}

/// The third rule's replays (`maps`: each row's map): from each of ours' poses at [`REPLAY_FROM_S`], ours, ours at twice
/// the substeps and both candidates drive straight at 2 m/s for 8 s; each one's endings against
/// ours', and item 4 of the rule for the ball-cast car on this split.
fn same_approaches(maps: &[&Map], n: usize, rows: &[[Ending; 5]], tc: &TrialConfig) {
    let short = TrialConfig {
        time_limit_s: 8.0,
        ..tc.clone()
    };
    let substeps = SimConfig::default().solver_iterations;
    let mut ends: Vec<[EndReason; 4]> = Vec::new();
    for (row, &m) in rows.iter().zip(maps) {
        for &[x, y, yaw] in &row[0].starts {
            let from = SpawnPose {
                x_m: x,
                y_m: y,
                yaw_rad: yaw,
            };
            let [r, b] = both!(light_episode, m, n, &from, &|_| 0.0, &short);
            ends.push([
                our_episode_with(m, &from, &mut Straight, &short, substeps).end,
                our_episode_with(m, &from, &mut Straight, &short, 2 * substeps).end,
                r.end,
                b.end,
            ]);
        }
    }
    let stuck = |i: usize| ends.iter().filter(|e| e[i] == EndReason::Stuck).count();
    let same = |i: usize| ends.iter().filter(|e| e[i] == e[0]).count();
    println!(
        "
{} replays, straight at 2 m/s for 8 s from ours' poses at {REPLAY_FROM_S:?} s:
",
        ends.len()
    );
    println!(
        "| car | ending as ours | stuck | left the map | time limit | rollover |
|---|---|---|---|---|---|"
    );
    for (i, name) in [
        "multibody car (ours)",
        "ours at twice the substeps",
        RayCar::NAME,
        BallCar::NAME,
    ]
    .iter()
    .enumerate()
    {
        let count = |r: EndReason| ends.iter().filter(|e| e[i] == r).count();
        println!(
            "| {name} | {} | {} | {} | {} | {} |",
            same(i),
            stuck(i),
            count(EndReason::LeftMap),
            count(EndReason::TimeLimit),
            count(EndReason::Rollover)
        );
    }
    let need = same(1).saturating_sub((0.05 * ends.len() as f64).ceil() as usize);
    let gap = |i: usize| stuck(i).abs_diff(stuck(0));
    let (a, b) = (same(3) >= need, gap(3) <= gap(1) + 2);
    println!(
        "
third rule, item 4, ball-cast car: (a) ending as ours {} against at least {need}: {}; (b) stuck {} against ours' {}, a difference of {} against at most {}: {}",
        same(3),
        if a { "pass" } else { "fail" },
        stuck(3),
        stuck(0),
        gap(3),
        gap(1) + 2,
        if b { "pass" } else { "fail" }
    );
}

/// For each candidate stuck where ours is not in `row`: both cars driven straight at 2 m/s for
/// 10 s from the candidate's pose 5 s before its end, stuck or not ([`Ending::replay`]).
fn replay_stuck_only(m: &Map, n: usize, row: &mut [Ending; 5], tc: &TrialConfig) {
    let stuck = |e: &Ending| e.end == EndReason::Stuck;
    let short = TrialConfig {
        time_limit_s: 10.0,
        ..tc.clone()
    };
    for i in 1..3 {
        if stuck(&row[0]) || !stuck(&row[i]) {
            continue;
        }
        let [x, y, yaw] = row[i].approach;
        let from = SpawnPose {
            x_m: x,
            y_m: y,
            yaw_rad: yaw,
        };
        let substeps = SimConfig::default().solver_iterations;
        let ours = our_episode_with(m, &from, &mut Straight, &short, substeps);
        let it = if i == 1 {
            light_episode::<RayCar>(m, n, &from, &|_| 0.0, &short)
        } else {
            light_episode::<BallCar>(m, n, &from, &|_| 0.0, &short)
        };
        row[i].replay = Some([stuck(&ours), stuck(&it)]);
    }
}

/// The mean share of the stuck window with the chassis on the ground, of car `i` over the
/// drives where `f` holds.
fn body_mean(rows: &[[Ending; 5]], i: usize, f: &dyn Fn(&[Ending; 5]) -> bool) -> String {
    let v: Vec<f64> = rows.iter().filter(|r| f(r)).map(|r| r[i].body).collect();
    if v.is_empty() {
        return "- (0 drives)".to_string();
    }
    format!(
        "{:.2} ({} drives)",
        v.iter().sum::<f64>() / v.len() as f64,
        v.len()
    )
}

/// Each other car's endings against ours (column 0 of `rows`).
fn compare(rows: &[[Ending; 5]]) {
    let stuck = |x: &Ending| x.end == EndReason::Stuck;
    let count = |i: usize, f: &dyn Fn(&Ending, &Ending) -> bool| {
        rows.iter().filter(|r| f(&r[0], &r[i])).count()
    };
    for (i, name) in [
        (1, RayCar::NAME),
        (2, BallCar::NAME),
        (3, "ours at twice the substeps"),
        (4, "ours from 1 cm further along x"),
    ] {
        let mean =
            |f: &dyn Fn(&[Ending; 5]) -> f64| rows.iter().map(f).sum::<f64>() / rows.len() as f64;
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
        let only: Vec<String> = (rows.iter().enumerate())
            .filter(|(_, r)| !stuck(&r[0]) && stuck(&r[i]))
            .map(|(d, r)| {
                let replay = match r[i].replay {
                    Some([o, c]) => format!(
                        ", straight from 5 s before: ours {}, it {}",
                        if o { "stuck" } else { "through" },
                        if c { "stuck" } else { "through" }
                    ),
                    None => String::new(),
                };
                format!(
                    "drive {d} at ({:.1}, {:.1}), rock {:.2} m{replay}",
                    r[i].at[0], r[i].at[1], r[i].under
                )
            })
            .collect();
        let rock = |j: usize| {
            let v: Vec<f64> = rows
                .iter()
                .filter(|r| stuck(&r[j]))
                .map(|r| r[j].under)
                .collect();
            v.iter().sum::<f64>() / v.len().max(1) as f64
        };
        println!(
            "{name}, stuck only it: [{}]; mean rock under its stuck ends {:.2} m, ours' {:.2} m",
            only.join("; "),
            rock(i),
            rock(0)
        );
        println!(
            "{name}, chassis on the ground over the stuck window: stuck in both {}, stuck only {name} {}, not stuck {}",
            body_mean(rows, i, &|r| stuck(&r[0]) && stuck(&r[i])),
            body_mean(rows, i, &|r| !stuck(&r[0]) && stuck(&r[i])),
            body_mean(rows, i, &|r| !stuck(&r[i])),
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("slope") {
        match args.get(1).and_then(|a| a.parse::<f64>().ok()) {
            Some(d) if (0.0..=45.0).contains(&d) => slope(d),
            _ => usage(),
        }
        return;
    }
    if args.first().map(String::as_str) == Some("boulder") {
        let num = |i: usize| {
            args.get(i)
                .and_then(|a| a.parse::<f64>().ok())
                .filter(|x| x.is_finite())
        };
        match (num(1), num(2)) {
            (Some(h), Some(o)) if h > 0.0 && h <= 0.675 && o.abs() <= 5.0 => boulder(h, o),
            _ => usage(),
        }
        return;
    }
    let n = match args.first().map(|a| a.parse::<usize>()) {
        None => SimConfig::default().solver_iterations,
        Some(Ok(n)) if n > 0 => n,
        _ => usage(),
    };
    // The drives' maps: set 0, quick's training maps 0-3 and test maps 20-23; set 1, the next
    // four of each (4-7, 24-27); set 2, maps 0-3 and 20-23 of seed 2025; set 3, the same of
    // seed 2026, with the third rule's replays (docs/performance.md).
    let set = match args.get(1).map(|a| a.parse::<usize>()) {
        None => 0,
        Some(Ok(s)) if s <= 3 => s,
        _ => usage(),
    };
    match args.get(2).map(String::as_str) {
        None => {}
        Some("ours") => CHASSIS_AS_OURS.store(true, Ordering::Relaxed),
        Some(_) => usage(),
    }
    let (seed, first) = match set {
        2 => (2025, 0),
        3 => (2026, 0),
        s => (2024, 4 * s),
    };
    println!(
        "| check | multibody car (ours) | ray-cast car, {n} substeps | ball-cast car, {n} substeps |\n|---|---|---|---|"
    );
    flat_checks(n);
    slope_checks(n);
    rock_map(n);
    rock_climbs(n);
    drives(n, seed, Split::Train, first..first + 4, 10, set == 3);
    drives(n, seed, Split::Test, 20 + first..24 + first, 10, set == 3);
}

/// The ground's contact forces this step (N, a pair's impulse over the step): on each wheel
/// ball in the order of the contact pairs, and on the chassis box.
fn ground_forces(pw: &PhysicsWorld, dt: f64) -> (Vec<f64>, f64) {
    let (mut wheels, mut body) = (Vec::new(), 0.0);
    for pair in pw.narrow_phase.contact_pairs() {
        let f = pair.total_impulse().length() as f64 / dt;
        let (c1, c2) = (&pw.colliders[pair.collider1], &pw.colliders[pair.collider2]);
        let car = if c1.parent().is_some() { c1 } else { c2 };
        if car.shape().as_ball().is_some() {
            wheels.push(f);
        } else {
            body += f;
        }
    }
    (wheels, body)
}

/// Our car's wheels' normal and friction forces from the ground (N, the solver's impulses over
/// the step), in the order of the contact pairs.
fn our_tyre_forces(pw: &PhysicsWorld, dt: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for pair in pw.narrow_phase.contact_pairs() {
        let (c1, c2) = (&pw.colliders[pair.collider1], &pw.colliders[pair.collider2]);
        let car = if c1.parent().is_some() { c1 } else { c2 };
        if car.shape().as_ball().is_none() {
            continue;
        }
        let points = pair.solver_manifolds().iter().flat_map(|m| m.points.iter());
        let (n, t) = points.fold((0.0, 0.0), |(n, t), p| {
            (
                n + p.data.impulse as f64,
                t + p.data.tangent_impulse.norm() as f64,
            )
        });
        out.push((n / dt, t / dt));
    }
    out
}

/// Ours and the ball-cast car driven straight up a `deg` slope at 2 m/s: speed, and each
/// wheel's load and traction, every second.
fn slope(deg: f64) {
    let m = up(deg);
    let (sim, v) = (SimConfig::default(), VehicleConfig::default());
    let dt = sim.dt_s;
    let mut w = SimWorld::new(&m, &sim, v.friction);
    let mut car = Car::spawn(&mut w, &v, 30.0, 30.0, 0.0, |x, y| m.height_at(x, y));
    let mut ball = BallCar::new(&m, sim.solver_iterations, 30.0, 30.0, 0.0);
    let cmd = Command {
        speed_mps: 2.0,
        steer_rad: 0.0,
    };
    let show = |f: &[(f64, f64)]| {
        let v: Vec<String> = f.iter().map(|(n, t)| format!("{n:.0} / {t:.0}")).collect();
        let sum = f.iter().map(|(_, t)| t).sum::<f64>();
        format!("{} (traction {sum:.0} N)", v.join(", "))
    };
    println!(
        "straight up a {deg} degree slope at 2 m/s: speed, then each wheel's load / traction (N)"
    );
    for i in 1..=800 {
        car.apply(&mut w, cmd, dt);
        w.step();
        ball.step(2.0, 0.0);
        if i % 100 == 0 {
            let bf: Vec<(f64, f64)> = (ball.tyres(2.0).iter())
                .map(|(c, t)| (c.load_n as f64, t.length() as f64 / dt))
                .collect();
            println!(
                "  {:.0} s  ours {:.2} m/s: {}\n       ball-cast car {:.2} m/s: {}",
                i as f64 * dt,
                car.state(&w).vel_body_mps[0],
                show(&our_tyre_forces(w.physics(), dt)),
                ball.state().fwd_mps,
                show(&bf)
            );
        }
    }
}

/// One step of a boulder crossing: time, chassis x, forward speed, the wheels' summed normal
/// load and the chassis's contact force (N).
struct Crossing {
    t: f64,
    x: f64,
    v: f64,
    wheels: f64,
    body: f64,
    /// The wheels' mean extension below their static position in the chassis frame (m).
    ext: f64,
    /// The least extended wheel's extension (m).
    ext_min: f64,
    /// The chassis's roll (degrees, right side down positive).
    roll_deg: f64,
}

/// The mean and the least of four wheels' extensions.
fn mean_min(e: [f64; 4]) -> (f64, f64) {
    (
        e.iter().sum::<f64>() / 4.0,
        e.iter().copied().fold(f64::INFINITY, f64::min),
    )
}

/// Our car's wheels' extension below their static position in the chassis frame (m).
fn our_extension(pw: &PhysicsWorld, v: &VehicleConfig) -> [f64; 4] {
    let body_of = |ball: bool| {
        pw.colliders
            .iter()
            .filter(move |(_, c)| c.parent().is_some() && c.shape().as_ball().is_some() == ball)
            .filter_map(|(_, c)| c.parent())
    };
    let Some(chassis) = body_of(false).next() else {
        return [f64::NAN; 4];
    };
    let pose = pw.bodies[chassis].position();
    let static_y = v.wheel_radius_m - v.belly_clearance_m - v.chassis_height_m / 2.0;
    let mut ext = [f64::NAN; 4];
    for (e, w) in ext.iter_mut().zip(body_of(true)) {
        *e = static_y - pose.inverse_transform_point(pw.bodies[w].translation()).y as f64;
    }
    ext
}

/// Ours, the ray-cast and the ball-cast car driven straight at 2 m/s at one boulder (radius
/// 1.5 m, `height`, `offset` to the left) for 10 s: the ground's forces on wheels and chassis.
fn boulder(height: f64, offset: f64) {
    let m = one_rock(1.5, height, offset);
    let runs = [
        ("multibody car (ours)", our_crossing(&m)),
        (RayCar::NAME, light_crossing::<RayCar>(&m)),
        (BallCar::NAME, light_crossing::<BallCar>(&m)),
    ];
    println!(
        "one boulder of radius 1.5 m, {height} m high, {offset} m to the left, straight at 2 m/s:\n"
    );
    println!(
        "| car | drove past it | steps with the chassis on the ground | mean wheel load then (N) | mean chassis force then (N) | wheels' mean extension below static then (m) | the least extended wheel's then (m) | roll then (degrees) |\n|---|---|---|---|---|---|---|---|"
    );
    for (name, log) in &runs {
        let on: Vec<&Crossing> = log.iter().filter(|c| c.body > 0.0).collect();
        let mean = |f: &dyn Fn(&Crossing) -> f64| {
            on.iter().map(|c| f(c)).sum::<f64>() / on.len().max(1) as f64
        };
        let past = log.last().is_some_and(|c| c.x > 38.0 + 1.5 + 2.0);
        println!(
            "| {name} | {} | {} | {:.0} | {:.0} | {:.3} | {:.3} | {:.1} |",
            if past { "yes" } else { "no" },
            on.len(),
            mean(&|c| c.wheels),
            mean(&|c| c.body),
            mean(&|c| c.ext),
            mean(&|c| c.ext_min),
            mean(&|c| c.roll_deg)
        );
    }
    for (name, log) in &runs {
        println!(
            "\n{name}, every 0.2 s from 3.6 s: t, x, forward speed, wheel load, chassis force, extension (mean, least), roll"
        );
        for c in log.iter().filter(|c| {
            c.t > 3.55 && c.t < 5.45 && ((c.t * 100.0).round() as usize).is_multiple_of(20)
        }) {
            println!(
                "  {:.1} s  x {:.2} m  v {:.2} m/s  wheels {:.0} N  chassis {:.0} N  extension {:.3} / {:.3} m  roll {:.1} degrees",
                c.t, c.x, c.v, c.wheels, c.body, c.ext, c.ext_min, c.roll_deg
            );
        }
    }
}

/// Our car's 10 s straight drive at 2 m/s from (30, 30) on `m`.
fn our_crossing(m: &Map) -> Vec<Crossing> {
    let (sim, v) = (SimConfig::default(), VehicleConfig::default());
    let dt = sim.dt_s;
    let mut w = SimWorld::new(m, &sim, v.friction);
    let mut car = Car::spawn(&mut w, &v, 30.0, 30.0, 0.0, |x, y| m.height_at(x, y));
    let cmd = Command {
        speed_mps: 2.0,
        steer_rad: 0.0,
    };
    (0..1000)
        .map(|i| {
            car.apply(&mut w, cmd, dt);
            w.step();
            let (st, (wh, body)) = (car.state(&w), ground_forces(w.physics(), dt));
            let (ext, ext_min) = mean_min(our_extension(w.physics(), &v));
            Crossing {
                t: (i + 1) as f64 * dt,
                x: st.pos_m[0],
                v: st.vel_body_mps[0],
                wheels: wh.iter().sum(),
                body,
                ext,
                ext_min,
                roll_deg: st.rpy_rad[0].to_degrees(),
            }
        })
        .collect()
}

/// A candidate's 10 s straight drive at 2 m/s from (30, 30) on `m`.
fn light_crossing<C: LightCar>(m: &Map) -> Vec<Crossing> {
    let dt = SimConfig::default().dt_s;
    let mut car = C::new(m, SimConfig::default().solver_iterations, 30.0, 30.0, 0.0);
    (0..1000)
        .map(|i| {
            car.step(2.0, 0.0);
            let st = car.state();
            let (pw, _) = car.body();
            let (wheels, ext) = car.wheels();
            let (ext, ext_min) = mean_min(ext);
            Crossing {
                t: (i + 1) as f64 * dt,
                x: st.pos[0],
                v: st.fwd_mps,
                wheels,
                body: ground_forces(pw, dt).1,
                ext,
                ext_min,
                roll_deg: st.roll.to_degrees(),
            }
        })
        .collect()
}

fn usage() -> ! {
    eprintln!(
        "usage: raycast_car [SUBSTEPS] [MAP_SET: 0, 1, 2 or 3] [ours] | raycast_car boulder HEIGHT OFFSET \
         (HEIGHT in (0, 0.675] m, |OFFSET| <= 5 m) | raycast_car slope DEGREES (0-45)"
    );
    std::process::exit(2);
}
