//! # pietra
//!
//! The reference open implementation of PIETRA (physics-informed evidential traversability
//! learning) as a simulation-and-benchmark harness. Modules are listed in data-flow order; see
//! `ARCHITECTURE.md` for the picture.
#![warn(missing_docs)]

pub mod config;
pub mod error;
pub mod rng;
pub mod terrain;
pub mod sim;

pub use config::{Scenario, Split};
pub use error::{Error, Result};
