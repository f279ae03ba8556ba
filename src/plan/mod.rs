//! Risk-aware planning (paper sec. risk_aware_planning, eqs. cvar_dyn .. cvar_dyn_end): CVaR maps
//! (cells x yaw bins x four CVaR values) and an MPPI solver over the kinematic bicycle (eq.
//! bicycle) whose traction comes from the map's left-tail CVaR and whose roll / pitch
//! constraints use its right-tail CVaR.
//!
//! The closed-loop benchmark that drives the simulated car with these is `navigate`.

mod build;
mod cost_to_go;
mod cvar_map;
mod driver;
mod mppi;
pub mod noise;
mod trig;

pub use build::{MapGrid, MapInputs, MapModel, cvar_maps, map_inputs, maps_from_pmfs};
pub use cost_to_go::CostToGo;
pub use cvar_map::CvarMap;
pub use driver::{MppiDriver, PlanStep, PlanTrace};
pub use mppi::{Mppi, MppiConfig};
