//! Binning of a traversability parameter (MATH.md, "Traversability parameters and bins"):
//! B equal-width bins on [lo, hi]; bin b covers [lo + b w, lo + (b + 1) w), the last bin is
//! closed, values outside the range go to the nearest end bin, and a bin's value is its centre.

use crate::config::DatasetConfig;

/// Equal-width bins on `[lo, hi]`. Proven by `bins::tests::edges_and_out_of_range_values`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bins {
    /// Lower end of the range.
    pub lo: f64,
    /// Upper end of the range.
    pub hi: f64,
    /// Number of bins B.
    pub n: usize,
}

impl Bins {
    /// `n` bins on `[lo, hi]`; `lo < hi` and `n >= 1`.
    pub fn new(lo: f64, hi: f64, n: usize) -> Bins {
        debug_assert!(lo < hi && n >= 1);
        Bins { lo, hi, n }
    }

    /// Bin width.
    pub fn width(&self) -> f64 {
        (self.hi - self.lo) / self.n as f64
    }

    /// Index of the bin holding `v` (nearest end bin outside the range; NaN goes to bin 0).
    #[inline]
    pub fn index(&self, v: f64) -> usize {
        let b = ((v - self.lo) / self.width()).floor();
        if b >= 0.0 {
            (b as usize).min(self.n - 1)
        } else {
            0
        }
    }

    /// Centre of bin `b`.
    #[inline]
    pub fn centre(&self, b: usize) -> f64 {
        self.lo + (b as f64 + 0.5) * self.width()
    }

    /// All bin centres as f32 (the `values` argument of the CVaR functions).
    pub fn centres(&self) -> Vec<f32> {
        (0..self.n).map(|b| self.centre(b) as f32).collect()
    }

    /// The one-hot PMF of `v` (the indicator operator of eqs. dirt_traction_prior .. attitude_prior).
    pub fn one_hot(&self, v: f64) -> Vec<f32> {
        let mut p = vec![0.0; self.n];
        p[self.index(v)] = 1.0;
        p
    }
}

/// The bins of the four traversability parameters psi1..psi4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamBins(pub [Bins; 4]);

impl ParamBins {
    /// Traction on [0, 1], |roll| and |pitch| on [0, theta_max] (MATH.md), B bins each.
    pub fn from_config(d: &DatasetConfig) -> ParamBins {
        let t = d.theta_max_deg.to_radians();
        ParamBins([
            Bins::new(0.0, 1.0, d.n_bins),
            Bins::new(0.0, 1.0, d.n_bins),
            Bins::new(0.0, t, d.n_bins),
            Bins::new(0.0, t, d.n_bins),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_and_out_of_range_values() {
        let b = Bins::new(0.0, 1.0, 12);
        assert_eq!(b.index(0.0), 0);
        assert_eq!(b.index(1.0 / 12.0), 1);
        assert_eq!(b.index(1.0), 11, "last bin is closed");
        assert_eq!(b.index(1.7), 11);
        assert_eq!(b.index(-0.2), 0);
        assert!((b.centre(0) - 1.0 / 24.0).abs() < 1e-12);
        assert_eq!(b.one_hot(0.5).iter().sum::<f32>(), 1.0);
        assert_eq!(b.one_hot(0.5)[6], 1.0);
    }
}
