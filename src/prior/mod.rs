//! Physics priors (paper sec. phys_prior_design): the PMF per sample, parameter and batch, and
//! the fit of their limits.

pub mod fit;
mod physics;

pub use fit::{FitCurve, Limit, PriorFit, fit_limits, fit_prior};
pub use physics::{PhysicsPrior, uniform_pmf};
