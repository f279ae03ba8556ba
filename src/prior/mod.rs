//! Physics priors (paper sec. phys_prior_design) and the binning of traversability values
//! (MATH.md).

mod bins;
pub mod fit;
mod physics;

pub use bins::{Bins, ParamBins};
pub use fit::{FitCurve, Limit, PriorFit, fit_limits, fit_prior};
pub use physics::{PhysicsPrior, uniform_pmf};
