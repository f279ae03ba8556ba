//! The multibody car (RAPIER.md): the chassis is the free root of a reduced-coordinate
//! multibody; each corner has a prismatic suspension joint with a passive spring and damper, the
//! front corners a revolute steering knuckle driven by a position motor, and every wheel a
//! revolute joint driven by a torque-limited velocity motor. Ball wheels with Coulomb friction.
//!
//! The low-level controller is what a drive-by-wire UTV does: the speed command becomes
//! Ackermann wheel-speed targets tracked by each wheel's velocity loop, saturated at the motor's
//! torque limit (so steep rock slows the car down); the steering command is rate-limited and
//! split into Ackermann angles for the two front wheels.

use rapier3d::math::{Mat3, Rot3 as Quat, Vec3};
use rapier3d::prelude::*;

use super::vegetation;
use super::world::{CAR, GROUND, SimWorld, to_map, to_rapier};
use crate::config::{VegetationConfig, VehicleConfig};
use crate::terrain::{Map, Semantic};

/// A drive command: speed of the rear-axle centre (eq. bicycle's v) and bicycle steering angle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Commanded speed.
    pub speed_mps: f64,
    /// Commanded steering angle, positive to the left.
    pub steer_rad: f64,
}

/// The car's state in the map frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarState {
    /// Chassis reference point (centre of the box).
    pub pos_m: [f64; 3],
    /// Roll, pitch, yaw (ZYX Euler angles of body-to-map).
    pub rpy_rad: [f64; 3],
    /// Chassis velocity in the body frame (forward, left, up).
    pub vel_body_mps: [f64; 3],
    /// Angular velocity in the map frame; `[2]` is the yaw rate.
    pub angvel_map_rps: [f64; 3],
    /// Angle between the chassis up axis and the vertical.
    pub tilt_rad: f64,
    /// Wheel contact with the ground, bit i for wheel i (1 FL, 2 RL, 3 RR, 4 FR -> bits 0..3).
    pub contacts: u8,
    /// Current (rate-limited) bicycle steering angle.
    pub steer_rad: f64,
    /// Whether the chassis box touches the ground (high-centred on a rock or a face).
    pub body_contact: bool,
    /// Mean over the four wheels of the wheel's spin relative to the chassis times its radius:
    /// the ground speed the wheels would drive at without slip.
    pub wheel_spin_mps: f64,
}

impl CarState {
    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        self.pos_m
            .iter()
            .chain(&self.rpy_rad)
            .chain(&self.vel_body_mps)
            .chain(&self.angvel_map_rps)
            .all(|v| v.is_finite())
    }
}

/// Handles of one car inside a [`SimWorld`].
#[derive(Clone)]
pub struct Car {
    cfg: VehicleConfig,
    chassis: RigidBodyHandle,
    /// Wheel collider and wheel joint per wheel, order FL, RL, RR, FR (MATH.md numbering).
    wheel_colliders: [ColliderHandle; 4],
    /// Wheel bodies, same order.
    wheel_bodies: [RigidBodyHandle; 4],
    wheel_joints: [MultibodyJointHandle; 4],
    /// Steering joints of FL and FR.
    steer_joints: [MultibodyJointHandle; 2],
    steer_rad: f64,
    /// Whether vegetation forces were applied in the last step (they persist in rapier until
    /// reset).
    veg_forces: bool,
}

/// Wheel offsets in the body frame (forward, left) in MATH.md's order: FL, RL, RR, FR.
pub fn wheel_offsets(cfg: &VehicleConfig) -> [[f64; 2]; 4] {
    let (l, t) = (cfg.wheelbase_m / 2.0, cfg.track_m / 2.0);
    [[l, t], [-l, t], [-l, -t], [l, -t]]
}

/// The highest ground under the chassis centre and the wheels of a car at map pose
/// `(x, y, yaw)`, which both car models spawn above; `ground_h` gives the terrain height.
pub(super) fn highest_ground(
    cfg: &VehicleConfig,
    pose: [f64; 3],
    h: impl Fn(f64, f64) -> f64,
) -> f64 {
    let ([x, y, yaw], offsets) = (pose, wheel_offsets(cfg));
    let (c, s) = (yaw.cos(), yaw.sin());
    (offsets.iter())
        .map(|[f, l]| h(x + f * c - l * s, y + f * s + l * c))
        .fold(h(x, y), f64::max)
}

/// Map-frame rotation of a rapier rotation: C R C^T with C the frame change of `world.rs`.
fn map_rotation(q: Quat) -> Mat3 {
    let c = Mat3::from_cols(
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(0.0, -1.0, 0.0),
    );
    c * Mat3::from_quat(q) * c.transpose()
}

const STEER_STIFFNESS: f32 = 2_000.0;
const STEER_DAMPING: f32 = 90.0;

/// Inserts the chassis: a dynamic box of the car's size and mass at `pose`, never asleep.
fn spawn_chassis(
    pw: &mut PhysicsWorld,
    cfg: &VehicleConfig,
    pose: Pose,
    groups: InteractionGroups,
) -> RigidBodyHandle {
    let chassis = pw.bodies.insert(
        RigidBodyBuilder::dynamic()
            .pose(pose)
            .can_sleep(false)
            .build(),
    );
    let half = Vector::new(
        cfg.chassis_length_m as f32 / 2.0,
        cfg.chassis_height_m as f32 / 2.0,
        cfg.chassis_width_m as f32 / 2.0,
    );
    pw.colliders.insert_with_parent(
        ColliderBuilder::cuboid(half.x, half.y, half.z)
            .mass(cfg.chassis_mass_kg as f32)
            .friction(cfg.friction as f32)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .collision_groups(groups),
        chassis,
        &mut pw.bodies,
    );
    chassis
}

impl Car {
    /// Adds a car to `world`, at rest, with its wheels just above the terrain at map pose
    /// `(x, y, yaw)`; `ground_h` gives the terrain height at a map point.
    pub fn spawn(
        world: &mut SimWorld,
        cfg: &VehicleConfig,
        x_m: f64,
        y_m: f64,
        yaw_rad: f64,
        ground_h: impl Fn(f64, f64) -> f64,
    ) -> Car {
        let offsets = wheel_offsets(cfg);
        let top = highest_ground(cfg, [x_m, y_m, yaw_rad], ground_h);
        // Static geometry: box centre at clearance + half height; wheel centres at r.
        let centre_h = cfg.belly_clearance_m + cfg.chassis_height_m / 2.0;
        let wheel_y = (cfg.wheel_radius_m - centre_h) as f32;
        let z0 = top + centre_h + 0.03;
        let rot = Quat::from_rotation_y(yaw_rad as f32);
        let pw = &mut world.pw;
        let groups = InteractionGroups::new(CAR, GROUND, InteractionTestMode::And);

        let chassis = spawn_chassis(
            pw,
            cfg,
            Pose::from_parts(to_rapier(x_m, y_m, z0), rot),
            groups,
        );

        // Small links between chassis and wheel need mass and inertia of their own: 2 kg and
        // 0.02 kg m^2 on the 20 kg-wheel UTV, scaled with the wheel's mass (and its radius
        // squared for the inertia) for other cars (exactly the UTV's values for it).
        let scale = cfg.wheel_mass_kg / 20.0;
        let radius = cfg.wheel_radius_m / 0.33;
        let link_props = MassProperties::new(
            Vector::ZERO,
            (2.0 * scale) as f32,
            Vector::splat((0.02 * scale * radius * radius) as f32),
        );
        let g = 9.81f32;
        let sprung_per_corner = cfg.chassis_mass_kg as f32 * g / 4.0;
        let k = cfg.suspension_stiffness_n_per_m as f32;
        // The joint axis points down: q > 0 extends the wheel. The spring's rest position is set
        // so that the static load leaves q = 0 (wheel centre at `wheel_y`).
        let spring_rest = sprung_per_corner / k;
        let travel = cfg.suspension_travel_m as f32;

        let mut wheel_colliders = Vec::with_capacity(4);
        let mut wheel_bodies = Vec::with_capacity(4);
        let mut wheel_joints = Vec::with_capacity(4);
        let mut steer_joints = Vec::with_capacity(2);
        let mut susp_joints = Vec::with_capacity(4);
        let links = Links {
            chassis,
            origin: to_rapier(x_m, y_m, z0),
            rot,
            wheel_y,
            link_props,
            groups,
        };
        for (i, [f, l]) in offsets.into_iter().enumerate() {
            let c = links.corner(pw, cfg, i, [f, l], travel);
            susp_joints.push(c.suspension);
            steer_joints.extend(c.steering);
            wheel_colliders.push(c.collider);
            wheel_bodies.push(c.wheel);
            wheel_joints.push(c.wheel_joint);
        }
        let rot_damping = (0.1 * scale * radius * radius) as f32;
        set_damping(
            pw,
            cfg,
            (&susp_joints, &wheel_joints, &steer_joints),
            (k, spring_rest),
            rot_damping,
        );

        Car {
            cfg: cfg.clone(),
            chassis,
            wheel_colliders: wheel_colliders.try_into().expect("four wheels"),
            wheel_bodies: wheel_bodies.try_into().expect("four wheels"),
            wheel_joints: wheel_joints.try_into().expect("four wheels"),
            steer_joints: steer_joints.try_into().expect("two front wheels"),
            steer_rad: 0.0,
            veg_forces: false,
        }
    }

    /// Sets the vegetation drag (`sim::vegetation`) for the next step from the vegetation under
    /// each wheel and under the chassis' front. `run_episode` calls it only on maps with
    /// vegetation, so the rock benchmark is bit-identical.
    pub fn apply_vegetation(&mut self, world: &mut SimWorld, map: &Map, cfg: &VegetationConfig) {
        let bodies = &mut world.pw.bodies;
        if self.veg_forces {
            for h in self.wheel_bodies.iter().chain([&self.chassis]) {
                let rb = &mut bodies[*h];
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
            self.veg_forces = false;
        }
        let c = &self.cfg;
        let mass = c.chassis_mass_kg + 4.0 * c.wheel_mass_kg;
        let load = mass * 9.81 / 4.0;
        let d = 2.0 * c.wheel_radius_m;
        if let Some(mu) = c.vegetation_friction {
            // The tyre friction of the surface under each wheel centre (nearest cell).
            for (h, wc) in self.wheel_bodies.iter().zip(self.wheel_colliders) {
                let p = to_map(bodies[*h].translation());
                let on_veg = map.semantic_at(p[0], p[1]) == Semantic::Vegetation;
                let f = if on_veg { mu } else { c.friction } as f32;
                if let Some(col) = world.pw.colliders.get_mut(wc) {
                    col.set_friction(f);
                }
            }
        }
        for h in self.wheel_bodies {
            let rb = &mut bodies[h];
            let p = to_map(rb.translation());
            let v = to_map(rb.linvel());
            let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
            let f = vegetation::wheel_drag_n(
                cfg,
                map.veg_height_at(p[0], p[1]),
                map.veg_density_at(p[0], p[1]),
                d,
                load,
                speed,
            );
            if let Some(force) = against(v, f) {
                rb.add_force(force, true);
                self.veg_forces = true;
            }
        }
        let rb = &mut bodies[self.chassis];
        if let Some((force, at)) = chassis_drag(rb, c, map, cfg) {
            rb.add_force_at_point(force, at, true);
            self.veg_forces = true;
        }
    }

    /// Applies a command for the next step of length `dt_s`: rate-limited steering split into
    /// Ackermann angles, and Ackermann wheel-speed targets for the velocity loops.
    pub fn apply(&mut self, world: &mut SimWorld, cmd: Command, dt_s: f64) {
        let max = self.cfg.max_steer_deg.to_radians();
        let target = cmd.steer_rad.clamp(-max, max);
        let step = self.cfg.steer_rate_deg_s.to_radians() * dt_s;
        self.steer_rad += (target - self.steer_rad).clamp(-step, step);
        let (l, half_t) = (self.cfg.wheelbase_m, self.cfg.track_m / 2.0);
        let tan_d = self.steer_rad.tan();
        // Yaw rate of the kinematic bicycle about the rear-axle centre (eq. bicycle).
        let v = cmd.speed_mps.max(0.0);
        let omega = v * tan_d / l;
        // Front steering angles from the instantaneous centre of rotation at lateral distance
        // L / tan(delta) (left positive): the inner wheel turns more. Valid for either sign.
        let steer_l = (l * tan_d / (l - half_t * tan_d)).atan();
        let steer_r = (l * tan_d / (l + half_t * tan_d)).atan();
        // Wheel ground speeds from the instantaneous centre of rotation.
        let rear_l = v - omega * half_t;
        let rear_r = v + omega * half_t;
        let front_l = (rear_l * rear_l + (omega * l).powi(2)).sqrt() * rear_l.signum();
        let front_r = (rear_r * rear_r + (omega * l).powi(2)).sqrt() * rear_r.signum();
        let r = self.cfg.wheel_radius_m;
        let speeds = [front_l, rear_l, rear_r, front_r];
        let gain = self.cfg.wheel_speed_gain_nms as f32;
        let mbj = &mut world.pw.multibody_joints;
        for (h, s) in self.wheel_joints.iter().zip(speeds) {
            if let Some((mb, id)) = mbj.get_mut(*h)
                && let Some(link) = mb.link_mut(id)
            {
                link.joint
                    .data
                    .set_motor_velocity(JointAxis::AngX, (s / r) as f32, gain);
            }
        }
        for (h, a) in self.steer_joints.iter().zip([steer_l, steer_r]) {
            if let Some((mb, id)) = mbj.get_mut(*h)
                && let Some(link) = mb.link_mut(id)
            {
                link.joint.data.set_motor_position(
                    JointAxis::AngX,
                    a as f32,
                    STEER_STIFFNESS,
                    STEER_DAMPING,
                );
            }
        }
    }

    /// The current state in the map frame.
    pub fn state(&self, world: &SimWorld) -> CarState {
        let pw = &world.pw;
        let rb = &pw.bodies[self.chassis];
        let mut contacts = 0u8;
        for (i, wc) in self.wheel_colliders.iter().enumerate() {
            if pw
                .narrow_phase
                .contact_pair(*wc, world.ground)
                .is_some_and(|p| p.has_any_active_contact())
            {
                contacts |= 1 << i;
            }
        }
        let wc = rb.angvel();
        let wheel_spin_mps = self
            .wheel_bodies
            .iter()
            .map(|h| (pw.bodies[*h].angvel() - wc).length() as f64)
            .sum::<f64>()
            / 4.0
            * self.cfg.wheel_radius_m;
        CarState {
            contacts,
            steer_rad: self.steer_rad,
            wheel_spin_mps,
            ..chassis_state(world, self.chassis)
        }
    }

    /// The vehicle parameters.
    pub fn config(&self) -> &VehicleConfig {
        &self.cfg
    }
}
/// A horizontal drag of magnitude `f` against the map-frame velocity `v`, in rapier's frame.
pub(super) fn against(v: [f64; 3], f: f64) -> Option<Vector> {
    let s = (v[0] * v[0] + v[1] * v[1]).sqrt();
    (f > 0.0 && s > 1e-9).then(|| to_rapier(-f * v[0] / s, -f * v[1] / s, 0.0))
}

/// The vegetation's drag on the chassis `rb` of a car `c` (`sim::vegetation`): the force and
/// the point (the front face's centre) where it acts, in rapier's frame; none where nothing
/// stands above the belly.
pub(super) fn chassis_drag(
    rb: &RigidBody,
    c: &VehicleConfig,
    map: &Map,
    cfg: &VegetationConfig,
) -> Option<(Vector, Vector)> {
    let r = map_rotation(*rb.rotation());
    let centre = to_map(rb.translation());
    let half = c.chassis_length_m / 2.0;
    let front = [
        centre[0] + r.x_axis.x as f64 * half,
        centre[1] + r.x_axis.y as f64 * half,
        centre[2],
    ];
    let v = to_map(rb.linvel());
    let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
    let f = vegetation::chassis_drag_n(
        cfg,
        map.veg_height_at(front[0], front[1]),
        map.veg_density_at(front[0], front[1]),
        c.belly_clearance_m,
        c.chassis_width_m,
        speed,
    );
    against(v, f).map(|force| (force, to_rapier(front[0], front[1], front[2])))
}

/// The chassis's pose and motion in the map frame and whether its box touches the ground; no
/// wheel contacts, zero steering and wheel spin, for the car model to fill in.
pub(super) fn chassis_state(world: &SimWorld, chassis: RigidBodyHandle) -> CarState {
    let pw = &world.pw;
    let rb = &pw.bodies[chassis];
    let r = map_rotation(*rb.rotation());
    let (fwd, left, up) = (r.x_axis, r.y_axis, r.z_axis);
    let yaw = (fwd.y as f64).atan2(fwd.x as f64);
    let pitch = (-(fwd.z as f64)).clamp(-1.0, 1.0).asin();
    let roll = (left.z as f64).atan2(up.z as f64);
    let v = to_map(rb.linvel());
    let dot = |a: Vec3, b: [f64; 3]| a.x as f64 * b[0] + a.y as f64 * b[1] + a.z as f64 * b[2];
    let body_contact = rb.colliders().iter().any(|c| {
        pw.narrow_phase
            .contact_pair(*c, world.ground)
            .is_some_and(|p| p.has_any_active_contact())
    });
    CarState {
        pos_m: to_map(rb.translation()),
        rpy_rad: [roll, pitch, yaw],
        vel_body_mps: [dot(fwd, v), dot(left, v), dot(up, v)],
        angvel_map_rps: to_map(rb.angvel()),
        tilt_rad: (up.z as f64).clamp(-1.0, 1.0).acos(),
        contacts: 0,
        steer_rad: 0.0,
        body_contact,
        wheel_spin_mps: 0.0,
    }
}

/// What every corner's links share: the chassis they join, its pose, the wheel centres' height
/// in the body frame, the small links' mass properties and the collision groups.
struct Links {
    chassis: RigidBodyHandle,
    origin: Vector,
    rot: Quat,
    wheel_y: f32,
    link_props: MassProperties,
    groups: InteractionGroups,
}

/// One corner's handles: its suspension joint, its steering joint (front corners), the wheel's
/// collider, body and joint.
struct Corner {
    suspension: MultibodyJointHandle,
    steering: Option<MultibodyJointHandle>,
    collider: ColliderHandle,
    wheel: RigidBodyHandle,
    wheel_joint: MultibodyJointHandle,
}

impl Links {
    /// Adds corner `i` (at forward / left offset `[f, l]`) to the chassis tree: a prismatic
    /// suspension link with `travel` either side, a steering knuckle on the front corners, and
    /// the wheel on its velocity motor.
    fn corner(
        &self,
        pw: &mut PhysicsWorld,
        cfg: &VehicleConfig,
        i: usize,
        [f, l]: [f64; 2],
        travel: f32,
    ) -> Corner {
        let (chassis, rot, wheel_y, link_props, groups) = (
            self.chassis,
            self.rot,
            self.wheel_y,
            self.link_props,
            self.groups,
        );
        let mut steer = None;
        // Body offsets in rapier's body frame: forward = X, up = Y, left = -Z.
        let anchor = Vector::new(f as f32, wheel_y, -(l as f32));
        let world_anchor = self.origin + rot * anchor;
        let pose_at = Pose::from_parts(world_anchor, rot);
        let susp = pw.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(pose_at)
                .additional_mass_properties(link_props)
                .can_sleep(false)
                .build(),
        );
        let sj = PrismaticJointBuilder::new(Vector::NEG_Y)
            .local_anchor1(anchor)
            .limits([-travel, travel]);
        let sh = pw
            .multibody_joints
            .insert(chassis, susp, sj, true)
            .expect("a fresh link always joins the chassis tree");
        let front = i == 0 || i == 3;
        let hub = if front {
            let knuckle = pw.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(pose_at)
                    .additional_mass_properties(link_props)
                    .can_sleep(false)
                    .build(),
            );
            let max = cfg.max_steer_deg.to_radians() as f32;
            let kj = RevoluteJointBuilder::new(Vector::Y)
                .motor_position(0.0, STEER_STIFFNESS, STEER_DAMPING)
                .limits([-max * 1.2, max * 1.2]);
            let kh = pw
                .multibody_joints
                .insert(susp, knuckle, kj, true)
                .expect("knuckle joins the tree");
            steer = Some(kh);
            knuckle
        } else {
            susp
        };
        let wheel = pw.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(pose_at)
                .can_sleep(false)
                .build(),
        );
        let wc = pw.colliders.insert_with_parent(
            ColliderBuilder::ball(cfg.wheel_radius_m as f32)
                .mass(cfg.wheel_mass_kg as f32)
                .friction(cfg.friction as f32)
                // With the ground's friction at least the car's, `Min` makes each contact's
                // friction the wheel's own: the surface's under it (`apply_vegetation`).
                // With equal values, `Min` and rapier's default `Average` agree exactly.
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(groups),
            wheel,
            &mut pw.bodies,
        );
        // Rolling forward is a rotation about -Z (rapier body frame).
        let wj = RevoluteJointBuilder::new(Vector::NEG_Z)
            .motor_model(MotorModel::ForceBased)
            .motor_velocity(0.0, cfg.wheel_speed_gain_nms as f32)
            .motor_max_force(cfg.max_wheel_torque_nm as f32);
        let wh = pw
            .multibody_joints
            .insert(hub, wheel, wj, true)
            .expect("wheel joins the tree");
        Corner {
            suspension: sh,
            steering: steer,
            collider: wc,
            wheel,
            wheel_joint: wh,
        }
    }
}

/// The suspension's spring (rapier's implicit joint spring at stiffness `k` and rest position
/// `spring_rest`) and damper on each prismatic dof, `rot_damping` on the wheels' and knuckles'
/// free angular dofs, and no artificial damping on the chassis' free rotation.
fn set_damping(
    pw: &mut PhysicsWorld,
    cfg: &VehicleConfig,
    (susp_joints, wheel_joints, steer_joints): (
        &[MultibodyJointHandle],
        &[MultibodyJointHandle],
        &[MultibodyJointHandle],
    ),
    (k, spring_rest): (f32, f32),
    rot_damping: f32,
) {
    // Suspension spring (implicit, rapier's joint spring) and damper on each prismatic dof;
    // no artificial damping on the chassis' free rotation.
    let damping = cfg.suspension_damping_ns_per_m as f32;
    for sh in susp_joints {
        if let Some((mb, link_id)) = pw.multibody_joints.get_mut(*sh) {
            let dof = {
                let link = mb.link_mut(link_id).expect("link id from the joint set");
                link.joint.set_spring(0, k, spring_rest);
                link.assembly_id()
            };
            mb.damping_mut()[dof] = damping;
        }
    }
    // Rapier gives every free angular dof a default damping of 0.1 N m s. On the UTV's
    // wheels that is negligible (0.6 N m at 2 m/s against 300 N m) and is kept (its recorded
    // numbers); on a small car it would be a brake (1.3 N m at 1 m/s on the RC car, three
    // times its motor torque), so it is scaled like the links' inertia.
    for h in wheel_joints.iter().chain(steer_joints) {
        if let Some((mb, link_id)) = pw.multibody_joints.get_mut(*h) {
            let dof = mb
                .link(link_id)
                .expect("link id from the joint set")
                .assembly_id();
            mb.damping_mut()[dof] = rot_damping;
        }
    }
    if let Some((mb, _)) = pw.multibody_joints.get_mut(susp_joints[0]) {
        let d = mb.damping_mut();
        for i in 3..6 {
            d[i] = 0.0;
        }
        mb.set_self_contacts_enabled(false);
    }
}
