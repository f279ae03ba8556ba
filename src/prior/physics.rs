//! The physics priors of the paper (sec. phys_prior_design), pure functions of the per-sample
//! prior inputs that the dataset stores ([`PriorInputs`]):
//!
//! - eq. dirt_traction_prior: `(1/4) sum_i 1( clip((s_max - s_i) / s_max, 0, 1) )` for psi1 and
//!   psi2, each with its own `s_max` (30 and 15 degrees in the paper's simulation);
//! - eq. veg_traction_prior: the same with vegetation heights `h_i` and `h_max`;
//! - eq. attitude_prior: `(1/2) sum_{(i,j)} 1( |arctan((h_i - h_j) / d_ij)| )` over the roll pairs
//!   (1,4), (2,3) for psi3 and the pitch pairs (1,2), (4,3) for psi4. The absolute value is ours:
//!   psi3 and psi4 are |roll| and |pitch| (MATH.md), so the sign of the height difference does not
//!   matter; the indicator would otherwise send every negative angle to bin 0;
//! - eq. phys_prior_with_uniform_baseline: `w_unif * uniform + (1 - w_unif) * sum_s r_s p_s`.
//!
//! Wheel numbering (MATH.md): 1 front-left, 2 rear-left, 3 rear-right, 4 front-right, stored at
//! indices 0..3.

use crate::bins::ParamBins;
use crate::config::PriorConfig;
use crate::dataset::{N_PRIOR_INPUTS, PriorInputs};

/// Everything the priors need: the scenario's `[prior]` values and the bins.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicsPrior {
    /// Maximum slope for linear traction.
    pub s_max_linear_rad: f64,
    /// Maximum slope for angular traction.
    pub s_max_angular_rad: f64,
    /// Vegetation height at which traction reaches zero.
    pub h_max_m: f64,
    /// Weight of the uniform PMF mixed in.
    pub w_unif: f64,
    /// Bins of psi1..psi4.
    pub bins: ParamBins,
}

/// Roll pairs (1,4), (2,3) and pitch pairs (1,2), (4,3), as indices and as slots of
/// `PriorInputs::pair_dist_m` (d14, d23, d12, d43).
const ROLL_PAIRS: [(usize, usize, usize); 2] = [(0, 3, 0), (1, 2, 1)];
const PITCH_PAIRS: [(usize, usize, usize); 2] = [(0, 1, 2), (3, 2, 3)];

impl PhysicsPrior {
    /// The prior of a scenario.
    pub fn new(cfg: &PriorConfig, bins: ParamBins) -> PhysicsPrior {
        PhysicsPrior {
            s_max_linear_rad: cfg.s_max_linear_deg.to_radians(),
            s_max_angular_rad: cfg.s_max_angular_deg.to_radians(),
            h_max_m: cfg.h_max_m,
            w_unif: cfg.w_unif,
            bins,
        }
    }

    /// Bins per parameter.
    pub fn n_bins(&self) -> usize {
        self.bins.0[0].n
    }

    /// eq. dirt_traction_prior for parameter `k` (0 or 1) added into `out` with weight `w`.
    fn add_dirt_traction(&self, x: &PriorInputs, k: usize, w: f64, out: &mut [f32]) {
        let s_max = if k == 0 {
            self.s_max_linear_rad
        } else {
            self.s_max_angular_rad
        };
        for &s in &x.slope_rad {
            let v = ((s_max - s as f64) / s_max).clamp(0.0, 1.0);
            out[self.bins.0[k].index(v)] += (w / 4.0) as f32;
        }
    }

    /// eq. veg_traction_prior for parameter `k` (0 or 1) added into `out` with weight `w`.
    fn add_veg_traction(&self, x: &PriorInputs, k: usize, w: f64, out: &mut [f32]) {
        for &h in &x.veg_height_m {
            let v = ((self.h_max_m - h as f64) / self.h_max_m).clamp(0.0, 1.0);
            out[self.bins.0[k].index(v)] += (w / 4.0) as f32;
        }
    }

    /// eq. attitude_prior for parameter `k` (2 roll, 3 pitch) added into `out` with weight `w`.
    fn add_attitude(&self, x: &PriorInputs, k: usize, w: f64, out: &mut [f32]) {
        let pairs = if k == 2 { ROLL_PAIRS } else { PITCH_PAIRS };
        for (i, j, d) in pairs {
            let angle = ((x.height_m[i] as f64 - x.height_m[j] as f64) / x.pair_dist_m[d] as f64)
                .atan()
                .abs();
            out[self.bins.0[k].index(angle)] += (w / 2.0) as f32;
        }
    }

    /// The prior PMFs of psi1..psi4 for one sample, written into `out` (`4 * B` values,
    /// parameter-major). eq. phys_prior_with_uniform_baseline. Proven by `prior::physics::tests`
    /// (`flat_ground`, `fifteen_degree_slope`, `half_vegetation_footprint`, `batch_equals_single`)
    /// and the proptest `every_prior_sums_to_one`.
    pub fn pmfs_into(&self, x: &PriorInputs, out: &mut [f32]) {
        let b = self.n_bins();
        debug_assert_eq!(out.len(), 4 * b);
        for (k, o) in out.chunks_exact_mut(b).enumerate() {
            self.param_pmf_into(x, k, o);
        }
    }

    /// The prior PMF of parameter `k` (0..4: psi1..psi4) for one sample, written into `out`
    /// (`B` values): the `k`-th block of [`PhysicsPrior::pmfs_into`], bit for bit. The prior
    /// fit (`prior::fit`) evaluates only the parameter it fits.
    pub fn param_pmf_into(&self, x: &PriorInputs, k: usize, out: &mut [f32]) {
        let b = self.n_bins();
        debug_assert_eq!(out.len(), b);
        let unif = (self.w_unif / b as f64) as f32;
        out.iter_mut().for_each(|v| *v = unif);
        let rest = 1.0 - self.w_unif;
        let (r_dirt, r_veg) = (x.semantic_ratio[0] as f64, x.semantic_ratio[1] as f64);
        if k < 2 {
            if r_dirt > 0.0 {
                self.add_dirt_traction(x, k, rest * r_dirt, out);
            }
            if r_veg > 0.0 {
                self.add_veg_traction(x, k, rest * r_veg, out);
            }
        } else {
            // The attitude prior is the same formula for both semantic types, so sum_s r_s p_s
            // is p.
            self.add_attitude(x, k, rest * (r_dirt + r_veg), out);
        }
    }

    /// The prior PMFs for one sample as four vectors.
    pub fn pmfs(&self, x: &PriorInputs) -> [Vec<f32>; 4] {
        let b = self.n_bins();
        let mut all = vec![0.0; 4 * b];
        self.pmfs_into(x, &mut all);
        std::array::from_fn(|k| all[k * b..(k + 1) * b].to_vec())
    }

    /// Batched: `inputs` holds `n` flattened [`PriorInputs`] ([`N_PRIOR_INPUTS`] each), `out`
    /// receives `[n, 4, B]`. Proven equal to [`PhysicsPrior::pmfs_into`] by
    /// `prior::physics::tests::batch_equals_single`.
    pub fn pmfs_batch(&self, inputs: &[f32], out: &mut [f32]) {
        let b = self.n_bins();
        debug_assert_eq!(inputs.len() % N_PRIOR_INPUTS, 0);
        debug_assert_eq!(out.len(), inputs.len() / N_PRIOR_INPUTS * 4 * b);
        for (x, o) in inputs
            .chunks_exact(N_PRIOR_INPUTS)
            .zip(out.chunks_exact_mut(4 * b))
        {
            self.pmfs_into(&PriorInputs::from_slice(x), o);
        }
    }
}

/// The uniform prior (EVORA's): `1 / B` in every bin.
pub fn uniform_pmf(n_bins: usize) -> Vec<f32> {
    vec![1.0 / n_bins as f32; n_bins]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{DatasetConfig, PriorConfig};
    use proptest::prelude::*;

    fn prior() -> PhysicsPrior {
        PhysicsPrior::new(
            &PriorConfig::default(),
            ParamBins::from_config(&DatasetConfig::default()),
        )
    }

    fn flat() -> PriorInputs {
        PriorInputs {
            slope_rad: [0.0; 4],
            height_m: [0.0; 4],
            veg_height_m: [0.0; 4],
            pair_dist_m: [1.5, 1.5, 2.3, 2.3],
            semantic_ratio: [1.0, 0.0],
        }
    }

    fn expect(pmf: &[f32], mass: &[(usize, f32)]) {
        for (b, &v) in pmf.iter().enumerate() {
            let want = 0.2 / 12.0
                + mass
                    .iter()
                    .filter(|(k, _)| *k == b)
                    .map(|(_, m)| 0.8 * m)
                    .sum::<f32>();
            assert!((v - want).abs() < 1e-6, "bin {b}: {v} vs {want} ({pmf:?})");
        }
    }

    #[test]
    fn flat_ground() {
        let p = prior().pmfs(&flat());
        expect(&p[0], &[(11, 1.0)]); // traction 1 -> last bin (closed)
        expect(&p[1], &[(11, 1.0)]);
        expect(&p[2], &[(0, 1.0)]); // roll 0 -> first bin
        expect(&p[3], &[(0, 1.0)]);
    }

    fn on_slope(deg: f32) -> [Vec<f32>; 4] {
        // All wheels on a slope along the heading, front higher.
        let s = deg.to_radians();
        let hf = 2.3 * s.tan();
        prior().pmfs(&PriorInputs {
            slope_rad: [s; 4],
            height_m: [hf, 0.0, 0.0, hf],
            ..flat()
        })
    }

    #[test]
    fn fifteen_degree_slope() {
        // 15 degrees puts linear traction at (30 - 15) / 30 = 0.5, exactly the edge between bins
        // 5 and 6, and angular traction at 0 (bin 0); pitch 15 degrees is the edge of bins 3 and
        // 4 (3.75 degree bins). Either side of an edge is the equation's answer up to rounding.
        let p = on_slope(15.0);
        let mass =
            |pmf: &Vec<f32>, bins: &[usize]| bins.iter().map(|&b| pmf[b] - 0.2 / 12.0).sum::<f32>();
        assert!((mass(&p[0], &[5, 6]) - 0.8).abs() < 1e-6);
        expect(&p[1], &[(0, 1.0)]);
        expect(&p[2], &[(0, 1.0)]);
        assert!((mass(&p[3], &[3, 4]) - 0.8).abs() < 1e-6);
        // Either side of the edge, the bins are unambiguous.
        let p = on_slope(14.0);
        expect(&p[0], &[(6, 1.0)]); // 0.533 * 12 = 6.4
        expect(&p[1], &[(0, 1.0)]); // 0.067 * 12 = 0.8
        expect(&p[3], &[(3, 1.0)]); // 14 / 3.75 = 3.7
        let p = on_slope(16.0);
        expect(&p[0], &[(5, 1.0)]); // 0.467 * 12 = 5.6
        expect(&p[1], &[(0, 1.0)]); // clipped at 0
        expect(&p[3], &[(4, 1.0)]); // 16 / 3.75 = 4.3
    }

    #[test]
    fn half_vegetation_footprint() {
        // Flat, half dirt half vegetation 0.06 m tall under every wheel: vegetation traction
        // (0.2 - 0.06) / 0.2 = 0.7 -> bin 8 (8.4), dirt traction 1 -> bin 11, mixed 50 / 50.
        let x = PriorInputs {
            veg_height_m: [0.06; 4],
            semantic_ratio: [0.5, 0.5],
            ..flat()
        };
        let p = prior().pmfs(&x);
        expect(&p[0], &[(11, 0.5), (8, 0.5)]);
        expect(&p[1], &[(11, 0.5), (8, 0.5)]);
        expect(&p[2], &[(0, 1.0)]);
    }

    #[test]
    fn wheels_disagreeing_split_the_mass() {
        // One roll pair sees 10 degrees (bin 2), the other 0: half the mass each.
        let h = 1.5 * 10f32.to_radians().tan();
        let x = PriorInputs {
            height_m: [h, 0.0, 0.0, 0.0],
            ..flat()
        };
        let p = prior().pmfs(&x);
        expect(&p[2], &[(2, 0.5), (0, 0.5)]);
    }

    #[test]
    fn batch_equals_single() {
        let pr = prior();
        let xs = [
            flat(),
            PriorInputs {
                slope_rad: [0.1, 0.2, 0.3, 0.4],
                height_m: [0.3, -0.1, 0.05, 0.2],
                veg_height_m: [0.0, 0.05, 0.3, 0.1],
                semantic_ratio: [0.3, 0.7],
                ..flat()
            },
        ];
        let flat_in: Vec<f32> = xs.iter().flat_map(|x| x.to_array()).collect();
        let mut out = vec![0.0; 2 * 48];
        pr.pmfs_batch(&flat_in, &mut out);
        for (i, x) in xs.iter().enumerate() {
            let mut one = vec![0.0; 48];
            pr.pmfs_into(x, &mut one);
            assert_eq!(&out[i * 48..(i + 1) * 48], &one[..]);
        }
    }

    proptest! {
        #[test]
        fn every_prior_sums_to_one(slope in proptest::array::uniform4(0.0f32..1.2), h in proptest::array::uniform4(-1.0f32..1.0),
                                   veg in proptest::array::uniform4(0.0f32..0.5), r in 0.0f32..1.0) {
            let x = PriorInputs { slope_rad: slope, height_m: h, veg_height_m: veg, pair_dist_m: [1.5, 1.5, 2.3, 2.3], semantic_ratio: [1.0 - r, r] };
            for pmf in prior().pmfs(&x) {
                let s: f32 = pmf.iter().sum();
                prop_assert!((s - 1.0).abs() < 1e-5, "sum {}", s);
                prop_assert!(pmf.iter().all(|&v| v >= 0.2 / 12.0 - 1e-7));
            }
        }
    }
}
