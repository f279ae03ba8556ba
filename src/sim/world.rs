//! `SimWorld` owns the rapier sets (through rapier's `PhysicsWorld`) and the ground collider.

use rapier3d::prelude::*;

use crate::config::SimConfig;
use crate::terrain::Map;

/// Collision group of the ground.
pub(crate) const GROUND: Group = Group::GROUP_1;
/// Collision group of the car's wheels and chassis (they collide with the ground only).
pub(crate) const CAR: Group = Group::GROUP_2;

/// A physics world holding one heightfield terrain; cars are added to it.
pub struct SimWorld {
    pub(crate) pw: PhysicsWorld,
    pub(crate) ground: ColliderHandle,
    /// Simulated time since creation.
    pub time_s: f64,
    steps: u64,
}

/// A copy of the world that steps on exactly as the original does: rapier's sets and the
/// contact state (narrow phase, islands, broad phase) are copied; its pipelines hold only
/// per-step workspace (rapier's own note) and start fresh. Proven by
/// `sim::episode::tests::a_cloned_stepper_steps_on_to_the_bit`.
impl Clone for SimWorld {
    fn clone(&self) -> SimWorld {
        let w = &self.pw;
        SimWorld {
            pw: PhysicsWorld {
                gravity: w.gravity,
                integration_parameters: w.integration_parameters,
                physics_pipeline: Default::default(),
                collision_pipeline: Default::default(),
                islands: w.islands.clone(),
                broad_phase: w.broad_phase.clone(),
                narrow_phase: w.narrow_phase.clone(),
                bodies: w.bodies.clone(),
                colliders: w.colliders.clone(),
                impulse_joints: w.impulse_joints.clone(),
                multibody_joints: w.multibody_joints.clone(),
                soft_bodies: w.soft_bodies.clone(),
                ccd_solver: w.ccd_solver.clone(),
            },
            ground: self.ground,
            time_s: self.time_s,
            steps: self.steps,
        }
    }
}

/// Map-frame vector to rapier frame.
#[inline]
pub(crate) fn to_rapier(x: f64, y: f64, z: f64) -> Vector {
    Vector::new(x as f32, z as f32, -y as f32)
}

/// Rapier-frame vector to the map frame.
#[inline]
pub(crate) fn to_map(v: Vector) -> [f64; 3] {
    [v.x as f64, -v.z as f64, v.y as f64]
}

/// The ground collider of `map`: a rapier heightfield with `FIX_INTERNAL_EDGES` (RAPIER.md) whose
/// tyre-ground friction is `friction`, colliding with the car only.
pub fn ground_collider(map: &Map, friction: f64) -> Collider {
    // Heights: rows along rapier Z (= -map y), columns along X, column-major. Row r sits at
    // rapier z = -size_y + r * cell, i.e. map row iy = ny - 1 - r.
    let (nx, ny) = (map.nx, map.ny);
    let mut data = vec![0.0f32; nx * ny];
    for c in 0..nx {
        for r in 0..ny {
            data[r + c * ny] = map.node(c, ny - 1 - r);
        }
    }
    let heights = parry3d::utils::Array2::new(ny, nx, data);
    let (sx, sy) = (map.size_x_m() as f32, map.size_y_m() as f32);
    ColliderBuilder::heightfield_with_flags(
        heights,
        Vector::new(sx, 1.0, sy),
        HeightFieldFlags::FIX_INTERNAL_EDGES,
    )
    .translation(Vector::new(sx / 2.0, 0.0, -sy / 2.0))
    .friction(friction as f32)
    .collision_groups(InteractionGroups::new(
        GROUND,
        CAR,
        InteractionTestMode::And,
    ))
    .build()
}

impl SimWorld {
    /// Builds a world with `map` as a heightfield (with `FIX_INTERNAL_EDGES`, RAPIER.md) whose
    /// tyre-ground friction is `friction`.
    pub fn new(map: &Map, sim: &SimConfig, friction: f64) -> SimWorld {
        let mut pw = PhysicsWorld::new();
        pw.gravity = Vector::new(0.0, -9.81, 0.0);
        pw.integration_parameters.dt = sim.dt_s as f32;
        pw.integration_parameters.num_solver_iterations = sim.solver_iterations;
        let ground = pw.colliders.insert(ground_collider(map, friction));
        SimWorld {
            pw,
            ground,
            time_s: 0.0,
            steps: 0,
        }
    }

    /// Advances the physics by one step of `sim.dt_s`.
    pub fn step(&mut self) {
        self.pw.step();
        self.steps += 1;
        self.time_s = self.steps as f64 * self.pw.integration_parameters.dt as f64;
    }

    /// The rapier world, read-only: for diagnostics such as contact forces (a contact pair's
    /// `total_impulse` over the step) and joint states.
    pub fn physics(&self) -> &PhysicsWorld {
        &self.pw
    }

    /// Physics steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The step length.
    pub fn dt_s(&self) -> f64 {
        self.pw.integration_parameters.dt as f64
    }
}
