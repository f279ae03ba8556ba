//! The vehicle simulator: a car on a rapier3d heightfield, either the multibody car (`car`) or
//! the ball-cast car (`ball_car`, its wheels swept by `sweep`). This is the only module
//! that imports rapier. Frames: the map frame is x east, y north, z up; rapier's is Y up, and
//! the two are related by `rapier (X, Y, Z) = map (x, z, -y)` (a proper rotation).

mod ball_car;
mod car;
pub mod checks;
mod episode;
mod sweep;
pub mod vegetation;
mod world;

pub use ball_car::BallCar;
pub use car::{Car, CarState, Command, wheel_offsets};
pub use episode::{
    Driver, EndReason, Episode, SinusoidDriver, StepLog, Stepper, WaypointDriver, run_episode,
};
pub use sweep::sweep_ball;
pub use world::{SimWorld, ground_collider};
