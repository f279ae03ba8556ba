//! From drives to samples and the physics prior: `[dataset]`, `[prior]`, `[import]`, with their
//! checks.

use serde::{Deserialize, Serialize};

use super::{CalibrationConfig, Check, bounds};
use crate::error::Result;

/// `[dataset]`: turning trajectories into samples (MATH.md: bins, targets, ID/OOD).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DatasetConfig {
    /// Samples per second of simulated time along each trajectory.
    pub sample_hz: f64,
    /// Samples start after this long (the car accelerating from rest is not terrain slip).
    pub warmup_s: f64,
    /// Targets are averaged over a window of this length centred on the sample.
    pub smooth_window_s: f64,
    /// Length (along the heading) of the yaw-aligned feature patch: footprint plus margin.
    pub patch_length_m: f64,
    /// Width of the feature patch.
    pub patch_width_m: f64,
    /// Cell size of the feature patch.
    pub patch_cell_m: f64,
    /// Bins per traversability parameter (paper: B = 12).
    pub n_bins: usize,
    /// Upper end of the |roll| and |pitch| range (MATH.md: 45 degrees).
    pub theta_max_deg: f64,
    /// psi2 is masked when the commanded yaw rate is below this (rad/s).
    pub min_yaw_rate_cmd: f64,
    /// Percentile of training unevenness that separates ID from OOD (paper: 50).
    pub id_percentile: f64,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        Self {
            sample_hz: 5.0,
            warmup_s: 2.0,
            smooth_window_s: 0.5,
            patch_length_m: 4.0,
            patch_width_m: 2.4,
            patch_cell_m: 0.2,
            n_bins: 12,
            theta_max_deg: 45.0,
            min_yaw_rate_cmd: 0.05,
            id_percentile: 50.0,
        }
    }
}

/// `[prior]`: the physics priors (paper, Learning Benchmark: 30 and 15 degrees, w_unif = 0.2).
/// The three limits are *fitted* by default, as the paper fits its own ("based on the training
/// data and vehicle characteristics"; `prior::fit`): with `fit = "train"` the slope limits are
/// the grid values whose prior has the lowest mean EMD2 on the training split's ID samples
/// (rock maps; `h_max_m` keeps its value there: the rock maps have no vegetation), and on an
/// arena all three come from its vehicle calibration drive (`dataset::calibration`), since the
/// arena's flat training drives cannot show slope or tall vegetation. `fit = "none"` uses the
/// values below as they are. `w_unif` is never fitted (the paper fixes it at 0.2).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PriorConfig {
    /// Slope at which the linear-traction prior reaches zero (eq. dirt_traction_prior); the
    /// value used with `fit = "none"`.
    pub s_max_linear_deg: f64,
    /// Slope at which the angular-traction prior reaches zero.
    pub s_max_angular_deg: f64,
    /// Vegetation height at which the traction prior reaches zero (eq. veg_traction_prior; the
    /// paper's arena value).
    pub h_max_m: f64,
    /// Weight of the uniform PMF mixed into the prior (eq. phys_prior_with_uniform_baseline).
    pub w_unif: f64,
    /// How the limits are set: "train" (fitted, see above), "calibration" (rock maps: the two
    /// slope limits fitted to a ramp calibration drive, `[prior.calibration]`), "validated"
    /// (rock maps: both fits, the one with the lower error on the validation split's OOD
    /// samples kept) or "none" (the values above).
    pub fit: String,
    /// The rock-map car's ramp calibration drive for `fit = "calibration"` or `"validated"`
    /// (`dataset::calibration`; its vegetation heights are unused: rock maps have none).
    #[serde(skip_serializing_if = "CalibrationConfig::is_default")]
    pub calibration: CalibrationConfig,
    /// The grid of slope limits the fit searches (degrees, each in (0, 90]; default 1 to 90 in
    /// steps of 1: 90 means traction reaches zero only on a vertical face).
    pub s_max_grid_deg: Vec<f64>,
    /// The grid of vegetation-height limits the fit searches (metres, positive; default 0.01
    /// to 1.00 in steps of 0.01).
    pub h_max_grid_m: Vec<f64>,
}

impl Default for PriorConfig {
    fn default() -> Self {
        Self {
            s_max_linear_deg: 30.0,
            s_max_angular_deg: 15.0,
            h_max_m: 0.2,
            w_unif: 0.2,
            fit: "train".into(),
            calibration: CalibrationConfig::default(),
            s_max_grid_deg: (1..=90).map(f64::from).collect(),
            h_max_grid_m: (1..=100).map(|i| f64::from(i) / 100.0).collect(),
        }
    }
}

/// The four numbers that define a physics prior (the fitted ones where `[prior] fit` fits):
/// what the learning fingerprint and the reports carry. Serialised with the field names and
/// order of [`PriorConfig`]'s, so a `fit = "none"` run keeps the fingerprints of the runs made
/// before the fit existed.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct PriorValues {
    /// [`PriorConfig::s_max_linear_deg`].
    pub s_max_linear_deg: f64,
    /// [`PriorConfig::s_max_angular_deg`].
    pub s_max_angular_deg: f64,
    /// [`PriorConfig::h_max_m`].
    pub h_max_m: f64,
    /// [`PriorConfig::w_unif`].
    pub w_unif: f64,
}

/// The smallest prior limit, in its unit (degrees, metres): for the values and their grids.
pub const MIN_LIMIT: f64 = 1e-3;

impl PriorConfig {
    /// The prior's four numbers.
    pub fn values(&self) -> PriorValues {
        PriorValues {
            s_max_linear_deg: self.s_max_linear_deg,
            s_max_angular_deg: self.s_max_angular_deg,
            h_max_m: self.h_max_m,
            w_unif: self.w_unif,
        }
    }

    /// Whether the limits are fitted (`fit` other than "none").
    pub fn fitted(&self) -> bool {
        self.fit != "none"
    }

    /// Whether a rock-map fit needs the ramp calibration drive (`fit = "calibration"` or
    /// `"validated"`).
    pub fn needs_calibration(&self) -> bool {
        self.fit == "calibration" || self.fit == "validated"
    }
}

/// `[import]`: a user's own dataset.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ImportConfig {
    /// The folder with `train.npz`, `val.npz` and `test.npz` (relative to the scenario file).
    pub dataset: String,
}

impl super::Scenario {
    /// The `[dataset]` checks.
    pub(super) fn validate_dataset(&self, c: &Check) -> Result<()> {
        let v = &self.vehicle;
        let d = &self.dataset;
        c.positive("dataset.sample_hz", d.sample_hz)?;
        c.non_negative("dataset.warmup_s", d.warmup_s)?;
        c.non_negative("dataset.smooth_window_s", d.smooth_window_s)?;
        c.positive("dataset.patch_length_m", d.patch_length_m)?;
        c.positive("dataset.patch_width_m", d.patch_width_m)?;
        c.positive("dataset.patch_cell_m", d.patch_cell_m)?;
        if d.patch_length_m < v.footprint_length_m || d.patch_width_m < v.footprint_width_m {
            return Err(c.err(
                "dataset.patch_length_m",
                "the feature patch must cover the footprint",
            ));
        }
        if d.patch_length_m / d.patch_cell_m > 200.0 || d.patch_width_m / d.patch_cell_m > 200.0 {
            return Err(c.err(
                "dataset.patch_cell_m",
                "too fine: more than 200 cells along a patch side",
            ));
        }
        c.count("dataset.n_bins", d.n_bins, 2, bounds::BINS)?;
        c.within("dataset.theta_max_deg", d.theta_max_deg, 1.0, 90.0)?;
        c.positive("dataset.min_yaw_rate_cmd", d.min_yaw_rate_cmd)?;
        c.within("dataset.id_percentile", d.id_percentile, 0.0, 100.0)?;
        if d.id_percentile <= 0.0 {
            return Err(c.err(
                "dataset.id_percentile",
                "must be > 0 (at 0 no training sample is in distribution)",
            ));
        }
        Ok(())
    }

    /// The `[prior]` checks.
    pub(super) fn validate_prior(&self, c: &Check) -> Result<()> {
        let p = &self.prior;
        c.within(
            "prior.s_max_linear_deg",
            p.s_max_linear_deg,
            MIN_LIMIT,
            90.0,
        )?;
        c.within(
            "prior.s_max_angular_deg",
            p.s_max_angular_deg,
            MIN_LIMIT,
            90.0,
        )?;
        c.within("prior.h_max_m", p.h_max_m, MIN_LIMIT, bounds::H_MAX_M)?;
        c.within("prior.w_unif", p.w_unif, 0.0, 1.0)?;
        self.validate_prior_fit(c)?;
        Ok(())
    }

    /// `[prior] fit` and its grids.
    pub(super) fn validate_prior_fit(&self, c: &Check) -> Result<()> {
        let p = &self.prior;
        if !["train", "calibration", "validated", "none"].contains(&p.fit.as_str()) {
            return Err(c.err(
                "prior.fit",
                format!(
                    "must be \"train\", \"calibration\", \"validated\" or \"none\", got \"{}\"",
                    p.fit
                ),
            ));
        }
        if p.needs_calibration() {
            if self.arena.is_some() {
                return Err(c.err(
                    "prior.fit",
                    "an arena's limits always come from its calibration drive: use \"train\"",
                ));
            }
            self.validate_calibration(c, "prior.calibration", &p.calibration)?;
        }
        for (key, grid, hi, unit) in [
            ("prior.s_max_grid_deg", &p.s_max_grid_deg, 90.0, "degrees"),
            ("prior.h_max_grid_m", &p.h_max_grid_m, bounds::H_MAX_M, "m"),
        ] {
            if grid.is_empty() {
                return Err(c.err(key, "needs at least one value"));
            }
            if grid.len() > bounds::PRIOR_GRID_VALUES {
                return Err(c.err(
                    key,
                    format!(
                        "at most {} values, got {}",
                        bounds::PRIOR_GRID_VALUES,
                        grid.len()
                    ),
                ));
            }
            // The grids take the bounds of the values they fit.
            for (i, &v) in grid.iter().enumerate() {
                if !(v >= MIN_LIMIT && v <= hi) {
                    return Err(c.err(
                        &format!("{key}[{i}]"),
                        format!("must be in [{MIN_LIMIT}, {hi}] {unit}, got {v}"),
                    ));
                }
            }
            c.distinct(key, grid)?;
            if let Some(i) = grid.windows(2).position(|w| w[1] < w[0]) {
                return Err(c.err(
                    &format!("{key}[{}]", i + 1),
                    format!(
                        "the grid must be ascending: {} after {}",
                        grid[i + 1],
                        grid[i]
                    ),
                ));
            }
        }
        // Only an arena has vegetation to fit h_max_m to: a grid set elsewhere would be ignored.
        if self.arena.is_none() && p.h_max_grid_m != PriorConfig::default().h_max_grid_m {
            return Err(c.err(
                "prior.h_max_grid_m",
                "only an arena's prior fits h_max_m (to its vegetation calibration drive); this scenario has no [arena], so the grid would be ignored: remove it",
            ));
        }
        Ok(())
    }

    /// The `[import]` checks.
    pub(super) fn validate_import(&self, c: &Check) -> Result<()> {
        if let Some(i) = &self.import {
            if i.dataset.trim().is_empty() {
                return Err(c.err("import.dataset", "must name a folder"));
            }
            if self.arena.is_some() {
                return Err(c.err(
                    "import",
                    "an imported dataset and [arena] exclude each other (the arena is simulated)",
                ));
            }
        }
        Ok(())
    }
}
