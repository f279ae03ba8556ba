//! The vehicle simulator: rapier3d's multibody car on a heightfield. This is the only module
//! that imports rapier. Frames: the map frame is x east, y north, z up; rapier's is Y up, and
//! the two are related by `rapier (X, Y, Z) = map (x, z, -y)` (a proper rotation).

mod car;
pub mod checks;
mod episode;
pub mod vegetation;
mod world;

pub use car::{Car, CarState, Command, wheel_offsets};
pub use episode::{
    Driver, EndReason, Episode, SinusoidDriver, StepLog, Stepper, WaypointDriver, run_episode,
};
pub use world::{SimWorld, ground_collider};
