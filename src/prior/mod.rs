//! Physics priors (paper sec. phys_prior_design) and the binning of traversability values
//! (MATH.md).

mod bins;
mod physics;

pub use bins::{Bins, ParamBins};
pub use physics::{PhysicsPrior, uniform_pmf};
