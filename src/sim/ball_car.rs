//! The ball-cast car (docs/simulator.md, "Car models"): one rigid chassis box on four
//! suspensions, the lighter of the two car models. The box carries the sprung mass and the
//! wheels' mass sits at their static centres. Each wheel is a ball of the wheel's radius swept
//! down its suspension onto the map's surface as rapier triangulates it (`sim::sweep`); the
//! spring (preloaded so that the static load leaves the belly at the clearance) and the damper
//! push along the contact normal at the contact point; the tyres, steered with Ackermann
//! angles, drive with the wheel motor's force (the velocity loop's gain, torque-limited) along
//! their contact planes and hold their side slip at zero, the four solved together by
//! sequential impulses over the chassis's velocity, each inside a friction circle of its
//! surface's friction times its wheel's load. The chassis box collides with the ground in rapier
//! with rapier's default contact (friction 0.5 averaged with the ground's).
//!
//! It was judged against the multibody car (`sim::car`) by a rule written before the
//! measurement (docs/performance.md, "Navigation speed") and runs about 6 times as fast.

use rapier3d::prelude::*;

use super::car::{
    CarState, Command, against, chassis_drag, chassis_state, highest_ground, wheel_offsets,
};
use super::sweep::sweep_ball;
use super::vegetation;
use super::world::{CAR, GROUND, SimWorld, to_map, to_rapier};
use crate::config::{VegetationConfig, VehicleConfig};
use crate::terrain::{Map, Semantic};

/// Sequential-impulse sweeps over the four tyres per step (the side slip converges within them).
const GRIP_PASSES: usize = 4;

/// Handles and controller state of one ball-cast car inside a [`SimWorld`].
#[derive(Clone)]
pub struct BallCar {
    cfg: VehicleConfig,
    chassis: RigidBodyHandle,
    /// The suspension tops in the chassis frame (rapier axes: x forward, y up, z right), FL, RL,
    /// RR, FR.
    tops: [Vector; 4],
    steer_rad: f64,
    /// Bit k: wheel k touched the ground in the last step.
    contacts: u8,
    /// The wheels' mean spin speed in the last step (m/s).
    wheel_spin_mps: f64,
    /// Whether vegetation drag was added to the chassis in the last step.
    veg_forces: bool,
}

/// One wheel's contact: the ground point, its outward normal (rapier frame) and the
/// suspension's load along it.
struct Contact {
    wheel: usize,
    point: Vector,
    normal: Vector,
    load_n: f32,
    friction: f32,
}

/// One tyre's impulse over the step (rapier frame), its drive part along the contact plane
/// (N s) and whether its friction circle cut it.
struct Tyre {
    impulse: Vector,
    drive: f32,
    cut: bool,
}

fn from_map(p: [f64; 3]) -> Vector {
    Vector::new(p[0] as f32, p[2] as f32, -p[1] as f32)
}

/// The suspension's length (top to wheel centre) where the car stands still on flat ground:
/// the chassis's belly at the clearance.
fn static_length(v: &VehicleConfig) -> f32 {
    (v.belly_clearance_m + v.chassis_height_m / 2.0 - v.wheel_radius_m) as f32
}

/// The spring's free length: longer than the static one by the static sag.
fn free_length(v: &VehicleConfig) -> f32 {
    let mass = (v.chassis_mass_kg + 4.0 * v.wheel_mass_kg) as f32;
    static_length(v) + mass * 9.81 / 4.0 / v.suspension_stiffness_n_per_m as f32
}

/// The wheel motor as a force at the tyre: the loop's gain on the wheel-speed error with the
/// wheel rolling at `fwd_mps`, torque-limited.
fn drive_force(v: &VehicleConfig, command_mps: f64, fwd_mps: f64) -> f64 {
    let r = v.wheel_radius_m;
    (v.wheel_speed_gain_nms * (command_mps - fwd_mps) / (r * r))
        .clamp(-v.max_wheel_torque_nm / r, v.max_wheel_torque_nm / r)
}

/// The wheels' steering angles (FL, RL, RR, FR) for the bicycle angle `steer`: Ackermann's.
fn ackermann(v: &VehicleConfig, steer: f64) -> [f64; 4] {
    let (l, half_t, tan_d) = (v.wheelbase_m, v.track_m / 2.0, steer.tan());
    [
        (l * tan_d / (l - half_t * tan_d)).atan(),
        0.0,
        0.0,
        (l * tan_d / (l + half_t * tan_d)).atan(),
    ]
}

/// The four wheels' masses as point masses at their static centres in the chassis frame.
fn wheel_masses(v: &VehicleConfig) -> MassProperties {
    let wheel_y = (v.wheel_radius_m - v.belly_clearance_m - v.chassis_height_m / 2.0) as f32;
    wheel_offsets(v)
        .map(|[f, l]| {
            MassProperties::new(
                Vector::new(f as f32, wheel_y, -l as f32),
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

/// The chassis's forward speed (m/s), in the map frame's f64 arithmetic.
fn forward_speed(rb: &RigidBody) -> f64 {
    let (fwd, vel) = (to_map(*rb.rotation() * Vector::X), to_map(rb.linvel()));
    fwd[0] * vel[0] + fwd[1] * vel[1] + fwd[2] * vel[2]
}

impl BallCar {
    /// Adds a car to `world`, at rest, 3 cm above the highest ground under its centre and
    /// wheels at map pose `(x, y, yaw)`, as the multibody car spawns; `ground_h` gives the
    /// terrain height at a map point.
    pub fn spawn(
        world: &mut SimWorld,
        cfg: &VehicleConfig,
        x_m: f64,
        y_m: f64,
        yaw_rad: f64,
        ground_h: impl Fn(f64, f64) -> f64,
    ) -> BallCar {
        let offsets = wheel_offsets(cfg);
        let top = highest_ground(cfg, [x_m, y_m, yaw_rad], ground_h);
        let z0 = top + cfg.belly_clearance_m + cfg.chassis_height_m / 2.0 + 0.03;
        let pw = &mut world.pw;
        let body = RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(
                to_rapier(x_m, y_m, z0),
                Rotation::from_axis_angle(Vector::Y, yaw_rad as f32),
            ))
            .additional_mass_properties(wheel_masses(cfg))
            .build();
        let chassis = pw.bodies.insert(body);
        let half = |x: f64| x as f32 / 2.0;
        let col = ColliderBuilder::cuboid(
            half(cfg.chassis_length_m),
            half(cfg.chassis_height_m),
            half(cfg.chassis_width_m),
        )
        .mass(cfg.chassis_mass_kg as f32)
        .collision_groups(InteractionGroups::new(
            CAR,
            GROUND,
            InteractionTestMode::And,
        ))
        .build();
        pw.colliders
            .insert_with_parent(col, chassis, &mut pw.bodies);
        BallCar {
            cfg: cfg.clone(),
            chassis,
            tops: offsets.map(|[f, l]| Vector::new(f as f32, 0.0, -l as f32)),
            steer_rad: 0.0,
            contacts: 0,
            wheel_spin_mps: 0.0,
            veg_forces: false,
        }
    }

    /// Wheel `k`'s contact, if its ball swept from the suspension's top down its axis meets the
    /// ground within the spring's free length; the tyre friction of the surface under the
    /// touched point when `vegetation` (otherwise the car's).
    fn contact(&self, rb: &RigidBody, map: &Map, k: usize, vegetation: bool) -> Option<Contact> {
        let v = &self.cfg;
        let down = rb.rotation() * -Vector::Y;
        let top = *rb.position() * self.tops[k];
        let free = free_length(v);
        let (s, p, n) = sweep_ball(
            map,
            to_map(top),
            to_map(down),
            v.wheel_radius_m,
            free as f64,
        )?;
        let (s, point, normal) = (s as f32, from_map(p), from_map(n));
        let length = s.max(static_length(v) - v.suspension_travel_m as f32);
        // How fast the chassis closes on the ground along the normal, per unit of suspension.
        let along = normal.dot(-down).max(0.1);
        let closing = -normal.dot(rb.velocity_at_point(point)) / along;
        let spring = v.suspension_stiffness_n_per_m as f32 * (free - length) / along;
        let load_n = (spring + v.suspension_damping_ns_per_m as f32 * closing).max(0.0);
        let friction = match v.vegetation_friction {
            Some(mu) if vegetation && map.semantic_at(p[0], p[1]) == Semantic::Vegetation => mu,
            _ => v.friction,
        } as f32;
        Some(Contact {
            wheel: k,
            point,
            normal,
            load_n,
            friction,
        })
    }

    /// The tyres' impulses at `contacts` solved together: the drive along each contact plane and
    /// side impulses that remove the side slip at every contact, by sequential impulses over the
    /// chassis's velocity, each wheel's total inside its friction circle.
    fn grip_impulses(
        &self,
        rb: &RigidBody,
        contacts: &[Contact],
        drive_n: f32,
        dt: f32,
    ) -> Vec<Tyre> {
        let rot = *rb.rotation();
        let com = rb.center_of_mass();
        let inv_i = rb.mass_properties().effective_world_inv_inertia;
        let inv_m = 1.0 / rb.mass();
        let (mut lin, mut ang) = (rb.linvel(), rb.angvel());
        let steer = ackermann(&self.cfg, self.steer_rad);
        let frames: Vec<(Vector, Vector, Vector, f32, f32)> = contacts
            .iter()
            .map(|c| {
                let up = rot * Vector::Y;
                let axle = Rotation::from_axis_angle(up, steer[c.wheel] as f32) * (rot * Vector::Z);
                let axle = (axle - c.normal * axle.dot(c.normal)).normalize_or_zero();
                let fwd = c.normal.cross(axle).normalize_or_zero();
                let arm = c.point - com;
                let a = arm.cross(axle);
                let denom = inv_m + a.dot(inv_i * a);
                (axle, fwd, arm, denom, c.friction * c.load_n * dt)
            })
            .collect();
        let forward = drive_n * dt;
        let mut acc = vec![(0.0f32, 0.0f32, false); contacts.len()];
        for _ in 0..GRIP_PASSES {
            for (j, &(axle, fwd, arm, denom, max)) in frames.iter().enumerate() {
                let slip = axle.dot(lin + ang.cross(arm));
                let (mut f, mut sd) = (forward, acc[j].1 - slip / denom);
                let total = f.hypot(sd);
                let cut = total > max;
                if cut {
                    (f, sd) = (f * max / total, sd * max / total);
                }
                let d = fwd * (f - acc[j].0) + axle * (sd - acc[j].1);
                lin += d * inv_m;
                ang += inv_i * arm.cross(d);
                acc[j] = (f, sd, cut);
            }
        }
        frames
            .iter()
            .zip(&acc)
            .map(|(&(axle, fwd, ..), &(f, sd, cut))| Tyre {
                impulse: fwd * f + axle * sd,
                drive: f,
                cut,
            })
            .collect()
    }

    /// Applies a command for the next step of length `dt_s` on `map`: rate-limited steering,
    /// and the suspensions' and tyres' impulses from the wheels' contacts now (the tyre friction
    /// of each contact's surface when `vegetation`).
    pub fn apply(
        &mut self,
        world: &mut SimWorld,
        map: &Map,
        cmd: Command,
        dt_s: f64,
        vegetation: bool,
    ) {
        let v = &self.cfg;
        let max = v.max_steer_deg.to_radians();
        let step = v.steer_rate_deg_s.to_radians() * dt_s;
        self.steer_rad += (cmd.steer_rad.clamp(-max, max) - self.steer_rad).clamp(-step, step);
        let speed = cmd.speed_mps.max(0.0);
        let rb = &world.pw.bodies[self.chassis];
        let fwd_mps = forward_speed(rb);
        let drive_n = drive_force(v, speed, fwd_mps) as f32;
        let contacts: Vec<Contact> = (0..4)
            .filter_map(|k| self.contact(rb, map, k, vegetation))
            .collect();
        let tyres = self.grip_impulses(rb, &contacts, drive_n, dt_s as f32);
        self.contacts = contacts.iter().fold(0, |b, c| b | 1 << c.wheel);
        self.wheel_spin_mps = self.spin(&tyres, speed, fwd_mps, dt_s);
        let rb = &mut world.pw.bodies[self.chassis];
        for (c, t) in contacts.iter().zip(tyres) {
            let j = c.normal * c.load_n * dt_s as f32 + t.impulse;
            rb.apply_impulse_at_point(j, c.point, true);
        }
    }

    /// The wheels' mean spin speed (m/s) with massless wheels: a wheel whose tyre grips rolls at
    /// the chassis's forward speed; one whose drive its friction circle cut spins up until the
    /// motor's torque falls to the friction's (`command - traction r^2 / gain`); one in the air
    /// runs at the command.
    fn spin(&self, tyres: &[Tyre], command: f64, fwd_mps: f64, dt_s: f64) -> f64 {
        let v = &self.cfg;
        let r2 = v.wheel_radius_m * v.wheel_radius_m;
        let rolling = fwd_mps.abs();
        let on_ground: f64 = (tyres.iter())
            .map(|t| {
                if t.cut {
                    let traction = t.drive.abs() as f64 / dt_s;
                    (command - traction * r2 / v.wheel_speed_gain_nms).max(rolling)
                } else {
                    rolling
                }
            })
            .sum();
        (on_ground + (4 - tyres.len()) as f64 * command) / 4.0
    }
}

impl BallCar {
    /// Sets the vegetation drag (`sim::vegetation`) for the next step: on each wheel, at its
    /// static centre, against that point's velocity, and on the chassis' front, as the
    /// multibody car's. `Stepper` calls it only on maps with vegetation.
    pub fn apply_vegetation(&mut self, world: &mut SimWorld, map: &Map, cfg: &VegetationConfig) {
        let rb = &mut world.pw.bodies[self.chassis];
        if self.veg_forces {
            rb.reset_forces(false);
            rb.reset_torques(false);
            self.veg_forces = false;
        }
        let c = &self.cfg;
        let load = (c.chassis_mass_kg + 4.0 * c.wheel_mass_kg) * 9.81 / 4.0;
        let below = Vector::Y * static_length(c);
        for top in self.tops {
            let centre = *rb.position() * (top - below);
            let (p, v) = (to_map(centre), to_map(rb.velocity_at_point(centre)));
            let f = vegetation::wheel_drag_n(
                cfg,
                map.veg_height_at(p[0], p[1]),
                map.veg_density_at(p[0], p[1]),
                2.0 * c.wheel_radius_m,
                load,
                v[0].hypot(v[1]),
            );
            if let Some(force) = against(v, f) {
                rb.add_force_at_point(force, centre, true);
                self.veg_forces = true;
            }
        }
        if let Some((force, at)) = chassis_drag(rb, c, map, cfg) {
            rb.add_force_at_point(force, at, true);
            self.veg_forces = true;
        }
    }

    /// The current state in the map frame; the wheels' contacts and spin are the last step's.
    pub fn state(&self, world: &SimWorld) -> CarState {
        CarState {
            contacts: self.contacts,
            steer_rad: self.steer_rad,
            wheel_spin_mps: self.wheel_spin_mps,
            ..chassis_state(world, self.chassis)
        }
    }

    /// The vehicle parameters.
    pub fn config(&self) -> &VehicleConfig {
        &self.cfg
    }
}
