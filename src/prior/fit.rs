//! Fitting the physics prior's limits to the vehicle and its data, the paper's procedure
//! (sec. sim_learning_results: "Based on the training data and vehicle characteristics, we tune
//! the max slopes for linear and angular traction ... with w_unif = 0.2"; sec. hw_results: "we
//! empirically tune the maximum dirt slope s_max ... and the maximum vegetation height h_max").
//!
//! Each limit governs one traversability parameter's prior: `s_max_linear_deg` psi1's and
//! `s_max_angular_deg` psi2's (eq. dirt_traction_prior), `h_max_m` the vegetation traction prior
//! (eq. veg_traction_prior), fitted to psi1. For each limit, [`fit_curve`] evaluates the prior's
//! mean EMD2 against the measured values of its parameter at every value of a grid, everything
//! else fixed (`w_unif` included), and selects the grid's argmin (the first value on ties). The
//! rows are the training split's ID samples on rock maps ([`training_rows`]) and the calibration
//! drives ([`crate::dataset::Calibration`]: an arena's, or a rock-map car's ramps); test data
//! never enter, and validation data only to choose between the training and the calibration
//! fit (`fit = "validated"`, on the validation split's OOD samples).
//! The result is a plain function of those rows: the same bytes on every machine.

use super::physics::PhysicsPrior;
use crate::bins::ParamBins;
use crate::config::{PriorConfig, Scenario, Split};
use crate::dataset::{Calibration, Dataset, N_PRIOR_INPUTS, PriorInputs};
use crate::error::{Result, Setting};
use crate::loss::emd2;

/// A prior limit that [`fit_curve`] can fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// `s_max_linear_deg`, fitted to psi1.
    SlopeLinear,
    /// `s_max_angular_deg`, fitted to psi2.
    SlopeAngular,
    /// `h_max_m`, fitted to psi1 on vegetation.
    VegHeight,
}

impl Limit {
    /// The `[prior]` key of the limit (the `parameter` column of `prior_fit.csv`).
    pub fn key(self) -> &'static str {
        match self {
            Limit::SlopeLinear => "s_max_linear_deg",
            Limit::SlopeAngular => "s_max_angular_deg",
            Limit::VegHeight => "h_max_m",
        }
    }

    /// The traversability parameter (0-based: psi1 = 0) whose prior the limit sets.
    pub fn param(self) -> usize {
        match self {
            Limit::SlopeAngular => 1,
            Limit::SlopeLinear | Limit::VegHeight => 0,
        }
    }

    /// `cfg` with the limit set to `v`.
    pub fn set(self, cfg: &PriorConfig, v: f64) -> PriorConfig {
        let mut c = cfg.clone();
        match self {
            Limit::SlopeLinear => c.s_max_linear_deg = v,
            Limit::SlopeAngular => c.s_max_angular_deg = v,
            Limit::VegHeight => c.h_max_m = v,
        }
        c
    }

    /// The limit's value in `cfg`.
    pub fn get(self, cfg: &PriorConfig) -> f64 {
        match self {
            Limit::SlopeLinear => cfg.s_max_linear_deg,
            Limit::SlopeAngular => cfg.s_max_angular_deg,
            Limit::VegHeight => cfg.h_max_m,
        }
    }
}

/// One measured value of a parameter with the prior inputs where it was measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitRow {
    /// The prior inputs of the sample (or calibration drive).
    pub inputs: PriorInputs,
    /// The measured value of the limit's parameter.
    pub target: f64,
}

/// One limit's fit: the prior's mean EMD2 on the rows at every grid value.
#[derive(Debug, Clone, PartialEq)]
pub struct FitCurve {
    /// The limit.
    pub limit: Limit,
    /// Where the rows came from: "train" (training split, ID samples) or "calibration".
    pub source: &'static str,
    /// Rows the mean runs over.
    pub n_rows: usize,
    /// The grid.
    pub values: Vec<f64>,
    /// Mean EMD2 of the limit's parameter at each grid value.
    pub emd2: Vec<f64>,
    /// Index of the selected value: the lowest mean EMD2, the first on ties.
    pub selected: usize,
}

impl FitCurve {
    /// The selected value.
    pub fn value(&self) -> f64 {
        self.values[self.selected]
    }
}

/// The prior a scenario uses and, where it was fitted, the curves that chose it.
#[derive(Debug, Clone, PartialEq)]
pub struct PriorFit {
    /// The `[prior]` settings with the fitted limits in place (the scenario's own values for
    /// `fit = "none"`).
    pub prior: PriorConfig,
    /// One curve per fitted limit (none for `fit = "none"`).
    pub curves: Vec<FitCurve>,
    /// For `fit = "validated"`: both candidates, the training fit first, with their error on
    /// the validation split's OOD samples; the chosen one is `prior` (empty otherwise).
    pub candidates: Vec<Candidate>,
}

/// One candidate source of a `fit = "validated"` prior.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// "train" or "calibration".
    pub source: &'static str,
    /// The prior fitted to that source.
    pub prior: PriorConfig,
    /// Its [`prior_errors`] on every split and subset.
    pub errors: Vec<PriorError>,
    /// Whether the rule chose it.
    pub chosen: bool,
}

impl Candidate {
    /// Its error on the validation split's OOD samples.
    pub fn val_ood(&self) -> &PriorError {
        self.errors
            .iter()
            .find(|x| x.split == Split::Val && x.subset == "ood")
            .expect("prior_errors has every split and subset")
    }

    /// The rule's score: the mean EMD2 of psi1 and psi2 on the validation OOD samples.
    pub fn score(&self) -> f64 {
        let v = self.val_ood();
        0.5 * (v.psi[0] + v.psi[1])
    }
}

/// The mean EMD2 of `prior`'s PMF for parameter `k` against the rows' values (f32 arithmetic
/// per row, as the learning metrics; the mean in f64, in row order).
pub fn mean_emd2(prior: &PhysicsPrior, k: usize, rows: &[FitRow]) -> f64 {
    let b = prior.n_bins();
    let (mut pmf, mut y) = (vec![0.0f32; b], vec![0.0f32; b]);
    let mut sum = 0.0f64;
    for r in rows {
        prior.param_pmf_into(&r.inputs, k, &mut pmf);
        y.iter_mut().for_each(|v| *v = 0.0);
        y[prior.bins.0[k].index(r.target)] = 1.0;
        sum += emd2(&pmf, &y) as f64;
    }
    sum / rows.len().max(1) as f64
}

/// Fits `limit` on `rows` over `grid`, every other setting as in `base`.
pub fn fit_curve(
    base: &PriorConfig,
    bins: ParamBins,
    limit: Limit,
    grid: &[f64],
    rows: &[FitRow],
    source: &'static str,
) -> FitCurve {
    let emd2: Vec<f64> = grid
        .iter()
        .map(|&v| {
            mean_emd2(
                &PhysicsPrior::new(&limit.set(base, v), bins),
                limit.param(),
                rows,
            )
        })
        .collect();
    let selected = (0..emd2.len()).fold(0, |best, i| if emd2[i] < emd2[best] { i } else { best });
    FitCurve {
        limit,
        source,
        n_rows: rows.len(),
        values: grid.to_vec(),
        emd2,
        selected,
    }
}

/// The rows of parameter `k` on the training split's ID samples that have a target.
pub fn training_rows(d: &Dataset, k: usize) -> Vec<FitRow> {
    let s = &d.samples;
    (0..s.len())
        .filter(|&i| d.split[i] == Split::Train && d.is_id(i) && s.mask[i] & (1 << k) != 0)
        .map(|i| FitRow {
            inputs: PriorInputs::from_slice(&s.prior[i * N_PRIOR_INPUTS..(i + 1) * N_PRIOR_INPUTS]),
            target: s.targets[i * 4 + k] as f64,
        })
        .collect()
}

/// The rows of `limit` on the calibration drives: the ramps' psi1 (straight drives) and the
/// step drives' samples on a step (rock maps) for the linear limit, the ramps' psi2 (turning
/// drives, at the slope along the heading they drove) for the angular one, all on dirt; the
/// vegetation patches' psi1 (arenas).
pub fn calibration_rows(cal: &Calibration, limit: Limit) -> Vec<FitRow> {
    let wheels = |slope_deg: [f64; 4], veg_m: f64, veg: bool| PriorInputs {
        slope_rad: slope_deg.map(|s| s.to_radians() as f32),
        height_m: [0.0; 4],
        veg_height_m: [veg_m as f32; 4],
        pair_dist_m: [1.0; 4],
        semantic_ratio: if veg { [0.0, 1.0] } else { [1.0, 0.0] },
    };
    let inputs = |slope_deg: f64, veg_m: f64, veg: bool| wheels([slope_deg; 4], veg_m, veg);
    match limit {
        Limit::SlopeLinear => cal
            .slope
            .iter()
            .map(|r| FitRow {
                inputs: inputs(r.slope_deg, 0.0, false),
                target: r.psi1,
            })
            .chain(cal.step.iter().map(|r| FitRow {
                inputs: wheels(r.slope_deg, 0.0, false),
                target: r.psi1,
            }))
            .collect(),
        Limit::SlopeAngular => cal
            .slope
            .iter()
            .map(|r| FitRow {
                inputs: inputs(r.psi2_heading_slope_deg, 0.0, false),
                target: r.psi2,
            })
            .collect(),
        Limit::VegHeight => cal
            .veg
            .iter()
            .map(|r| FitRow {
                inputs: inputs(0.0, r.height_m, true),
                target: r.psi1,
            })
            .collect(),
    }
}

/// The physics prior of `sc` on the dataset `d`: the scenario's `[prior]` for `fit = "none"`;
/// for `fit = "train"` the two slope limits fitted on the training split's ID samples (rock
/// maps, imported datasets), or all three limits on the arena's calibration drives. Each limit
/// is fitted with the ones before it in place (slopes first; a parameter's prior depends on
/// its own limits only, so on the shipped data the order does not matter).
pub fn fit_prior(sc: &Scenario, d: &Dataset) -> Result<PriorFit> {
    let bins = ParamBins::from_config(&sc.dataset);
    let stale = match (&d.calibration, crate::dataset::Rig::of(sc)) {
        (Some(c), Some(rig)) => c.key != rig.key(),
        _ => false,
    };
    if stale {
        return Err(Setting::new(
            "prior.calibration",
            "the dataset's calibration drive was made with other settings (run `pietra generate`)",
        )
        .in_file(&sc.source));
    }
    fit_limits(&sc.prior, bins, sc.arena.is_some(), d).map_err(|e| e.in_file(&sc.source))
}

/// [`fit_prior`] on the typed parts: the scenario's `[prior]` (`base`), the bins, whether the
/// scenario is an arena's (its limits are fitted to its calibration drive, which `d` must
/// hold) and the dataset. On rock maps `fit = "calibration"` fits the two slope limits to the
/// ramp calibration drive `d` holds, and `fit = "validated"` fits both ways and keeps the
/// prior with the lower mean EMD2 of psi1 and psi2 on the validation split's OOD samples (the
/// training fit on ties; docs/learning.md).
pub fn fit_limits(
    base: &PriorConfig,
    bins: ParamBins,
    arena: bool,
    d: &Dataset,
) -> Result<PriorFit, Setting> {
    if !base.fitted() {
        return Ok(PriorFit {
            prior: base.clone(),
            curves: Vec::new(),
            candidates: Vec::new(),
        });
    }
    let cal = || {
        d.calibration.as_ref().ok_or_else(|| {
            Setting::new(
                "prior.fit",
                format!(
                    "{} fitted to a calibration drive, which this dataset lacks (run `pietra generate`)",
                    if arena { "an arena's limits are" } else { "this prior's limits are" }
                ),
            )
        })
    };
    const SLOPES: [Limit; 2] = [Limit::SlopeLinear, Limit::SlopeAngular];
    let from_cal = |c: &Calibration, limits: &[Limit]| -> Plan {
        limits
            .iter()
            .map(|&l| (l, calibration_rows(c, l), "calibration"))
            .collect()
    };
    let from_train = || -> Plan {
        SLOPES
            .iter()
            .map(|&l| (l, training_rows(d, l.param()), "train"))
            .collect()
    };
    if arena {
        let all = [Limit::SlopeLinear, Limit::SlopeAngular, Limit::VegHeight];
        return fit_plan(base, bins, from_cal(cal()?, &all));
    }
    match base.fit.as_str() {
        "calibration" => fit_plan(base, bins, from_cal(cal()?, &SLOPES)),
        "validated" => {
            let fits = [
                fit_plan(base, bins, from_train())?,
                fit_plan(base, bins, from_cal(cal()?, &SLOPES))?,
            ];
            Ok(choose_by_validation(fits, bins, d))
        }
        _ => fit_plan(base, bins, from_train()),
    }
}

/// The limits to fit, each with its rows and their source, in order.
type Plan = Vec<(Limit, Vec<FitRow>, &'static str)>;

/// Fits the limits of `plan` in order, each with the ones before it in place.
fn fit_plan(base: &PriorConfig, bins: ParamBins, plan: Plan) -> Result<PriorFit, Setting> {
    let mut prior = base.clone();
    let mut curves = Vec::new();
    for (limit, rows, source) in plan {
        if rows.is_empty() {
            return Err(Setting::new(
                "prior.fit",
                format!(
                    "no {} row has a psi{} value to fit {} to (set fit = \"none\")",
                    if source == "train" {
                        "training ID"
                    } else {
                        "calibration"
                    },
                    limit.param() + 1,
                    limit.key()
                ),
            ));
        }
        let grid = match limit {
            Limit::VegHeight => &base.h_max_grid_m,
            _ => &base.s_max_grid_deg,
        };
        let c = fit_curve(&prior, bins, limit, grid, &rows, source);
        prior = limit.set(&prior, c.value());
        curves.push(c);
    }
    Ok(PriorFit {
        prior,
        curves,
        candidates: Vec::new(),
    })
}

/// The rule of `fit = "validated"`: of the training fit and the calibration fit (in that
/// order), the one whose prior has the lower mean EMD2 of psi1 and psi2 on the validation
/// split's OOD samples, the first on ties (a NaN score, no such sample, loses to a number).
fn choose_by_validation(fits: [PriorFit; 2], bins: ParamBins, d: &Dataset) -> PriorFit {
    let mut cands: Vec<Candidate> = fits
        .iter()
        .zip(["train", "calibration"])
        .map(|(f, source)| Candidate {
            source,
            prior: f.prior.clone(),
            errors: prior_errors(&PhysicsPrior::new(&f.prior, bins), d),
            chosen: false,
        })
        .collect();
    let k = usize::from(
        cands[1].score() < cands[0].score()
            || cands[0].score().is_nan() && !cands[1].score().is_nan(),
    );
    cands[k].chosen = true;
    let [a, b] = fits;
    let mut chosen = if k == 0 { a } else { b };
    chosen.candidates = cands;
    chosen
}

/// The subsets [`prior_errors`] reports per split: all samples, the ID ones, the OOD ones.
pub const SUBSETS: [&str; 3] = ["all", "id", "ood"];

/// The physics prior's error on one subset of one split: mean EMD2 per parameter over the
/// samples with a target (NaN where none has one).
#[derive(Debug, Clone, PartialEq)]
pub struct PriorError {
    /// The split.
    pub split: Split,
    /// "all", "id" or "ood".
    pub subset: &'static str,
    /// Samples in the subset.
    pub n_samples: usize,
    /// Mean EMD2 of psi1..psi4.
    pub psi: [f64; 4],
}

impl PriorError {
    /// The mean of the parameters' errors (those with a target).
    pub fn mean(&self) -> f64 {
        let v: Vec<f64> = self.psi.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return f64::NAN;
        }
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// The error of `prior` on every split of `d`, all samples and the ID and OOD ones: how far
/// the prior is from the data before any learning (reported for the scenario's and the fitted
/// limits; never used to choose).
pub fn prior_errors(prior: &PhysicsPrior, d: &Dataset) -> Vec<PriorError> {
    let s = &d.samples;
    let b = prior.n_bins();
    let mut pmf = vec![0.0f32; 4 * b];
    let mut y = vec![0.0f32; b];
    // Per sample and parameter: the EMD2, NaN where masked.
    let err: Vec<[f32; 4]> = (0..s.len())
        .map(|i| {
            let x = PriorInputs::from_slice(&s.prior[i * N_PRIOR_INPUTS..(i + 1) * N_PRIOR_INPUTS]);
            prior.pmfs_into(&x, &mut pmf);
            std::array::from_fn(|k| {
                if s.mask[i] & (1 << k) == 0 {
                    return f32::NAN;
                }
                y.iter_mut().for_each(|v| *v = 0.0);
                y[prior.bins.0[k].index(s.targets[i * 4 + k] as f64)] = 1.0;
                emd2(&pmf[k * b..(k + 1) * b], &y)
            })
        })
        .collect();
    let mut out = Vec::new();
    for split in Split::ALL {
        for subset in SUBSETS {
            let keep = |i: usize| {
                d.split[i] == split
                    && match subset {
                        "id" => d.is_id(i),
                        "ood" => !d.is_id(i),
                        _ => true,
                    }
            };
            let idx: Vec<usize> = (0..s.len()).filter(|&i| keep(i)).collect();
            let psi = std::array::from_fn(|k| {
                let v: Vec<f64> = idx
                    .iter()
                    .map(|&i| err[i][k] as f64)
                    .filter(|x| x.is_finite())
                    .collect();
                if v.is_empty() {
                    f64::NAN
                } else {
                    v.iter().sum::<f64>() / v.len() as f64
                }
            });
            out.push(PriorError {
                split,
                subset,
                n_samples: idx.len(),
                psi,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DatasetConfig;
    use rand::RngExt;

    fn bins() -> ParamBins {
        ParamBins::from_config(&DatasetConfig::default())
    }

    fn dirt(slope_deg: f64) -> PriorInputs {
        PriorInputs {
            slope_rad: [slope_deg.to_radians() as f32; 4],
            height_m: [0.0; 4],
            veg_height_m: [0.0; 4],
            pair_dist_m: [1.5, 1.5, 2.3, 2.3],
            semantic_ratio: [1.0, 0.0],
        }
    }

    /// Rows whose traction follows eq. dirt_traction_prior with limit `s_true` exactly, at
    /// slopes spread over 0-60 degrees.
    fn synthetic(s_true: f64, n: usize) -> Vec<FitRow> {
        let mut r = crate::rng::stream(3, crate::rng::Stage::Train, s_true as u64);
        (0..n)
            .map(|_| {
                let inputs = dirt(r.random_range(0.0..60.0));
                // The prior's own arithmetic (the slope as stored, in f32).
                let (s, lim) = (inputs.slope_rad[0] as f64, f64::to_radians(s_true));
                FitRow {
                    inputs,
                    target: ((lim - s) / lim).clamp(0.0, 1.0),
                }
            })
            .collect()
    }

    /// The mean EMD2 at one limit, by hand in f64: the prior's cumulative mass against the
    /// target's step.
    fn reference(limit_deg: f64, rows: &[FitRow]) -> f64 {
        let b = bins().0[0];
        let mut sum = 0.0;
        for r in rows {
            let s = r.inputs.slope_rad[0] as f64;
            let v = ((limit_deg.to_radians() - s) / limit_deg.to_radians()).clamp(0.0, 1.0);
            let mut p = [0.2 / 12.0; 12];
            p[b.index(v)] += 0.8;
            let t = b.index(r.target);
            let (mut cp, mut e) = (0.0, 0.0);
            for (j, pj) in p.iter().enumerate() {
                cp += pj;
                let y = if j >= t { 1.0 } else { 0.0 };
                e += (cp - y) * (cp - y);
            }
            sum += e;
        }
        sum / rows.len() as f64
    }

    #[test]
    fn the_fit_finds_a_known_slope_limit_and_moves_with_it() {
        let grid: Vec<f64> = (1..=90).map(f64::from).collect();
        for s_true in [20.0, 37.0, 61.0] {
            for limit in [Limit::SlopeLinear, Limit::SlopeAngular] {
                let rows = synthetic(s_true, 2000);
                let c = fit_curve(
                    &PriorConfig::default(),
                    bins(),
                    limit,
                    &grid,
                    &rows,
                    "train",
                );
                assert_eq!(c.value(), s_true, "{limit:?}");
                // The selection is the curve's argmin, first on ties.
                let min = c.emd2.iter().copied().fold(f64::INFINITY, f64::min);
                assert_eq!(c.emd2[c.selected], min);
                assert!(c.emd2[..c.selected].iter().all(|&e| e > min));
                // The curve is the mean EMD2 (checked against an f64 reference).
                for i in [0, 29, c.selected, 89] {
                    let want = reference(grid[i], &rows);
                    assert!(
                        (c.emd2[i] - want).abs() < 1e-5,
                        "{i}: {} vs {want}",
                        c.emd2[i]
                    );
                }
            }
        }
    }

    #[test]
    fn the_vegetation_limit_is_fitted_on_vegetation_rows() {
        // Traction falling to zero at 0.23 m: the fit on a 0.01 m grid finds 0.23.
        let h_true = 0.23;
        let rows: Vec<FitRow> = (0..=40)
            .map(|i| {
                let h = f64::from(i) / 100.0;
                FitRow {
                    inputs: PriorInputs {
                        veg_height_m: [h as f32; 4],
                        semantic_ratio: [0.0, 1.0],
                        ..dirt(0.0)
                    },
                    target: ((h_true - (h as f32) as f64) / h_true).clamp(0.0, 1.0),
                }
            })
            .collect();
        let grid = PriorConfig::default().h_max_grid_m;
        let c = fit_curve(
            &PriorConfig::default(),
            bins(),
            Limit::VegHeight,
            &grid,
            &rows,
            "calibration",
        );
        assert_eq!(c.value(), h_true);
        assert_eq!(c.n_rows, 41);
    }

    #[test]
    fn ties_go_to_the_first_grid_value() {
        // Flat ground: every limit gives the same prior, so every grid value ties.
        let rows: Vec<FitRow> = (0..10)
            .map(|_| FitRow {
                inputs: dirt(0.0),
                target: 0.95,
            })
            .collect();
        let c = fit_curve(
            &PriorConfig::default(),
            bins(),
            Limit::SlopeLinear,
            &[40.0, 10.0, 70.0],
            &rows,
            "train",
        );
        assert_eq!(c.selected, 0);
        assert!(c.emd2.iter().all(|&e| e == c.emd2[0]));
    }
}
