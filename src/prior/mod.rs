//! Physics priors and the binning of traversability values (MATH.md).

mod bins;

pub use bins::{Bins, ParamBins};
