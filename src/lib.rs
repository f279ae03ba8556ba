//! # pietra
//!
//! The reference open implementation of PIETRA (physics-informed evidential traversability
//! learning) as a simulation-and-benchmark harness. The foundations first, then the modules in
//! data-flow order; see `ARCHITECTURE.md` for the picture.
#![warn(missing_docs)]

// Foundations: errors, stop requests, the seed tree, the scenario and the files layer.
pub mod budget;
pub mod config;
pub mod error;
pub mod interrupt;
pub mod method;
pub mod npz;
pub mod rng;
pub mod shard;
pub mod storage;
// The data flow, stage by stage (ARCHITECTURE.md's picture).
pub mod bins;
pub mod cli;
pub mod dataset;
pub mod export;
pub mod learn;
pub mod loss;
pub mod model;
pub mod navigate;
pub mod plan;
pub mod prior;
pub mod report;
pub mod risk;
pub mod sim;
pub mod terrain;
pub mod train;
pub mod user_models;

pub use config::{Scenario, Split};
pub use error::{Error, Result};
