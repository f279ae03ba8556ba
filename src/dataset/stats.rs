//! Statistics of a dataset: the percentile rule and per-target summaries.

use super::store::Dataset;
use crate::config::Split;

/// Linear-interpolation percentile (NumPy's default) of `v`, `q` in [0, 100]; sorts `v`.
pub fn percentile(v: &mut [f64], q: f64) -> f64 {
    assert!(!v.is_empty(), "percentile of no values");
    v.sort_by(|a, b| a.total_cmp(b));
    let pos = q / 100.0 * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

/// Summary of one target over one split.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetStats {
    /// Parameter index 0..3 (psi1..psi4).
    pub param: usize,
    /// Split.
    pub split: Split,
    /// Samples with this target present.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Standard deviation.
    pub std: f64,
    /// Min, 5th, 25th, 50th, 75th, 95th percentile, max.
    pub quantiles: [f64; 7],
}

/// Per-parameter, per-split statistics of the (unmasked) targets.
pub fn target_stats(d: &Dataset) -> Vec<TargetStats> {
    let mut out = Vec::new();
    for param in 0..4 {
        for split in Split::ALL {
            let mut v: Vec<f64> = (0..d.samples.len())
                .filter(|&i| d.split[i] == split && d.samples.mask[i] & (1 << param) != 0)
                .map(|i| d.samples.targets[4 * i + param] as f64)
                .collect();
            if v.is_empty() {
                continue;
            }
            let n = v.len();
            let mean = v.iter().sum::<f64>() / n as f64;
            let std = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
            let mut q = [0.0; 7];
            for (k, p) in [0.0, 5.0, 25.0, 50.0, 75.0, 95.0, 100.0]
                .into_iter()
                .enumerate()
            {
                q[k] = percentile(&mut v, p);
            }
            out.push(TargetStats {
                param,
                split,
                n,
                mean,
                std,
                quantiles: q,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_matches_numpy_linear() {
        let mut v = vec![4.0, 1.0, 3.0, 2.0];
        assert_eq!(percentile(&mut v, 50.0), 2.5);
        assert_eq!(percentile(&mut v, 0.0), 1.0);
        assert_eq!(percentile(&mut v, 100.0), 4.0);
        assert!((percentile(&mut v, 25.0) - 1.75).abs() < 1e-12);
    }
}
