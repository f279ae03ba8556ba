//! # pietra
//!
//! The reference open implementation of PIETRA (physics-informed evidential traversability
//! learning) as a simulation-and-benchmark harness. Modules are listed in data-flow order; see
//! `ARCHITECTURE.md` for the picture.
#![warn(missing_docs)]

pub mod config;
pub mod error;
pub mod interrupt;
pub mod method;
pub mod rng;
pub mod sim;
pub mod terrain;

pub use config::{Scenario, Split};
pub use error::{Error, Result};
pub mod bench;
pub mod budget;
pub mod cli;
pub mod dataset;
pub mod export;
pub mod external;
pub mod loss;
pub mod model;
pub mod npz;
pub mod plan;
pub mod prior;
pub mod report;
pub mod risk;
pub mod shard;
pub mod storage;
pub mod train;
