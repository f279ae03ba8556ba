//! CVaR maps of a terrain map for a trained model (or for the physics prior alone): the same
//! yaw-aligned features as training at every cell centre and heading bin, batched inference,
//! then the CVaR of each predicted PMF at each risk level (paper sec. impl_details: "feature
//! patches are obtained in a sliding-window fashion with a fixed number of yaw angles").

use rayon::prelude::*;

use super::cvar_map::CvarMap;
use crate::config::VehicleConfig;
use crate::dataset::{FeatureLayout, N_PRIOR_INPUTS, extract_patch, prior_inputs};
use crate::prior::PhysicsPrior;
use crate::terrain::Map;
use crate::train::{Prepared, Trained, predict};

/// What to evaluate on the map.
pub struct MapModel<'a> {
    /// The trained model, or `None` for a prior itself (the physics prior unless `uniform`).
    pub trained: Option<&'a Trained>,
    /// With `trained` None: the uniform prior (the same PMF everywhere) instead of the physics
    /// prior.
    pub uniform: bool,
    /// Training-split normalisation (mean, std) of the features.
    pub norm: &'a (Vec<f32>, Vec<f32>),
    /// Cells whose latent log-density is below this count as OOD (None: no flags).
    pub ood_log_q: Option<f64>,
}

/// One CVaR map per risk level in `alphas`, on a grid of `cell_m` cells covering `terrain`, with
/// `n_yaw` heading bins (`grid` = (`cell_m`, `n_yaw`), as [`map_inputs`] takes it). Cells are
/// evaluated in parallel; the result does not depend on the thread count.
pub fn cvar_maps(
    terrain: &Map,
    model: &MapModel,
    layout: &FeatureLayout,
    vehicle: &VehicleConfig,
    phys: &PhysicsPrior,
    (cell_m, n_yaw): (f64, usize),
    alphas: &[f32],
) -> Vec<CvarMap> {
    let nx = (terrain.size_x_m() / cell_m).floor() as usize;
    let ny = (terrain.size_y_m() / cell_m).floor() as usize;
    let f = layout.len();
    let b = phys.n_bins();
    if model.trained.is_none() && model.uniform {
        let u = crate::prior::uniform_pmf(b);
        let pmf: Vec<f32> = (0..nx * ny * n_yaw * 4).flat_map(|_| u.clone()).collect();
        return alphas
            .iter()
            .map(|&a| CvarMap::from_pmfs(nx, ny, cell_m, n_yaw, &pmf, &phys.bins, a))
            .collect();
    }
    let inputs = map_inputs(terrain, layout, vehicle, phys, (cell_m, n_yaw), model.norm);
    let grid = inputs.grid;
    let Some(t) = model.trained else {
        return maps_from_pmfs(grid, &inputs.prior, phys, alphas, None);
    };
    // A posterior on the physics prior keeps the prior's own CVaR values beside its own.
    let prior_maps = (t.method.prior() == crate::method::PriorKind::Physics)
        .then(|| maps_from_pmfs(grid, &inputs.prior, phys, alphas, None));
    let data = Prepared::unlabelled(inputs.x, f, inputs.prior, b, model.norm.clone());
    let idx: Vec<usize> = (0..inputs.n).collect();
    let p = predict(t, &data, &idx);
    let mut maps = maps_from_pmfs(
        grid,
        &p.pmf,
        phys,
        alphas,
        model.ood_log_q.zip(Some(p.log_q.as_slice())),
    );
    let weight: Vec<f32> = match t.method.evidential() {
        true => p.log_n.iter().map(|&l| learned_weight(l, b)).collect(),
        false => Vec::new(),
    };
    for (i, m) in maps.iter_mut().enumerate() {
        m.weight = weight.clone();
        if let Some(pm) = &prior_maps {
            m.prior_values = pm[i].values.clone();
        }
    }
    maps
}

/// The posterior's weight on the network's PMF, n / (n + n_prior), of log evidence `log_n`
/// against the prior's `n_prior` pseudo-counts (one per bin), computed as a logistic so that
/// it stays finite at either clamp (+-30).
pub fn learned_weight(log_n: f32, n_prior: usize) -> f32 {
    let z = log_n as f64 - (n_prior as f64).ln();
    (1.0 / (1.0 + (-z).exp())) as f32
}

/// The cell grid of a map's CVaR maps.
#[derive(Debug, Clone, Copy)]
pub struct MapGrid {
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Cell size.
    pub cell_m: f64,
    /// Heading bins.
    pub n_yaw: usize,
}

/// What a model is fed at every (cell, heading) slot of a map, slot `(iy * nx + ix) * n_yaw +
/// k`: the features (normalised with `norm`; raw with the identity) and the physics prior.
pub struct MapInputs {
    /// Slots.
    pub n: usize,
    /// The grid.
    pub grid: MapGrid,
    /// Features `[n, F]`.
    pub x: Vec<f32>,
    /// Physics-prior PMFs `[n, 4, B]`.
    pub prior: Vec<f32>,
}

/// The features and physics-prior PMFs of every cell centre of `terrain` at `n_yaw` headings
/// (`grid` = (cell size, heading bins)), row by row in parallel, each row written in place.
pub fn map_inputs(
    terrain: &Map,
    layout: &FeatureLayout,
    vehicle: &VehicleConfig,
    phys: &PhysicsPrior,
    (cell_m, n_yaw): (f64, usize),
    norm: &(Vec<f32>, Vec<f32>),
) -> MapInputs {
    let nx = (terrain.size_x_m() / cell_m).floor() as usize;
    let ny = (terrain.size_y_m() / cell_m).floor() as usize;
    let f = layout.len();
    let b = phys.n_bins();
    let (mean, std) = norm;
    let n = nx * ny * n_yaw;
    let mut x = vec![0.0f32; n * f];
    let mut prior_inputs_all = vec![0.0f32; n * N_PRIOR_INPUTS];
    if n > 0 {
        x.par_chunks_mut(nx * n_yaw * f)
            .zip(prior_inputs_all.par_chunks_mut(nx * n_yaw * N_PRIOR_INPUTS))
            .enumerate()
            .for_each(|(iy, (feats, pri))| {
                for ix in 0..nx {
                    let (x, y) = ((ix as f64 + 0.5) * cell_m, (iy as f64 + 0.5) * cell_m);
                    for k in 0..n_yaw {
                        let yaw = k as f64 * std::f64::consts::TAU / n_yaw as f64;
                        let slot = ix * n_yaw + k;
                        let row = &mut feats[slot * f..(slot + 1) * f];
                        extract_patch(terrain, layout, x, y, yaw, row);
                        for ((v, m), s) in row.iter_mut().zip(mean).zip(std) {
                            *v = (*v - m) / s;
                        }
                        pri[slot * N_PRIOR_INPUTS..(slot + 1) * N_PRIOR_INPUTS].copy_from_slice(
                            &prior_inputs(terrain, layout, vehicle, x, y, yaw).to_array(),
                        );
                    }
                }
            });
    }
    let mut prior = vec![0.0f32; n * 4 * b];
    phys.pmfs_batch(&prior_inputs_all, &mut prior);
    MapInputs {
        n,
        grid: MapGrid {
            nx,
            ny,
            cell_m,
            n_yaw,
        },
        x,
        prior,
    }
}

/// One CVaR map per risk level of the slots' PMFs (`[n, 4, B]`); with `ood` = (threshold,
/// per-slot scores) a slot scoring below the threshold is flagged OOD.
pub fn maps_from_pmfs(
    g: MapGrid,
    pmf: &[f32],
    phys: &PhysicsPrior,
    alphas: &[f32],
    ood: Option<(f64, &[f32])>,
) -> Vec<CvarMap> {
    alphas
        .iter()
        .map(|&a| {
            let mut m = CvarMap::from_pmfs(g.nx, g.ny, g.cell_m, g.n_yaw, pmf, &phys.bins, a);
            if let Some((th, score)) = ood {
                m.ood = score.iter().map(|&q| u8::from((q as f64) < th)).collect();
            }
            m
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bins::ParamBins;
    use crate::config::{DatasetConfig, PriorConfig, Split};
    use crate::risk::{cvar_left, cvar_right};

    #[test]
    fn physics_prior_map_of_flat_ground_has_the_hand_computed_cvar() {
        let terrain = Map::flat(0, Split::Test, 101, 101, 0.1); // 10 m x 10 m
        let (d, v) = (DatasetConfig::default(), VehicleConfig::default());
        let layout = FeatureLayout::new(&d, &v);
        let bins = ParamBins::from_config(&d);
        let phys = PhysicsPrior::new(&PriorConfig::default(), bins);
        let norm = (vec![0.0; layout.len()], vec![1.0; layout.len()]);
        let mm = MapModel {
            trained: None,
            uniform: false,
            norm: &norm,
            ood_log_q: None,
        };
        let maps = cvar_maps(&terrain, &mm, &layout, &v, &phys, (1.0, 13), &[1.0, 0.4]);
        assert_eq!((maps[0].nx, maps[0].ny, maps[0].n_yaw), (10, 10, 13));
        // Flat ground: 0.2 uniform + 0.8 on the top traction bin / the zero attitude bin.
        let mut p = vec![0.2f32 / 12.0; 12];
        p[11] += 0.8;
        let mut q = vec![0.2f32 / 12.0; 12];
        q[0] += 0.8;
        for (m, a) in maps.iter().zip([1.0f32, 0.4]) {
            let want = [
                cvar_left(&p, &bins.0[0].centres(), a),
                cvar_left(&p, &bins.0[1].centres(), a),
                cvar_right(&q, &bins.0[2].centres(), a),
                cvar_right(&q, &bins.0[3].centres(), a),
            ];
            for slot in 0..m.nx * m.ny * m.n_yaw {
                for (got, w) in m.at(slot).iter().zip(&want) {
                    assert!((got - w).abs() < 1e-6);
                }
            }
        }
        // alpha = 1 is the mean: 0.2 * 0.5 + 0.8 * (23 / 24).
        assert!((maps[0].at(0)[0] - (0.1 + 0.8 * 23.0 / 24.0)).abs() < 1e-5);
        // The uniform prior: the same CVaR everywhere, that of the uniform PMF.
        let um = MapModel {
            uniform: true,
            ..mm
        };
        let maps = cvar_maps(&terrain, &um, &layout, &v, &phys, (1.0, 13), &[0.4]);
        let u = vec![1.0f32 / 12.0; 12];
        let want = [
            cvar_left(&u, &bins.0[0].centres(), 0.4),
            cvar_left(&u, &bins.0[1].centres(), 0.4),
            cvar_right(&u, &bins.0[2].centres(), 0.4),
            cvar_right(&u, &bins.0[3].centres(), 0.4),
        ];
        for slot in 0..maps[0].nx * maps[0].ny * maps[0].n_yaw {
            assert_eq!(maps[0].at(slot), want);
        }
    }

    #[test]
    fn a_posterior_map_keeps_its_weights_and_the_priors_own_values() {
        use crate::model::{EvidentialNet, NetConfig};
        use crate::train::{Method, Trained};
        use rand::SeedableRng;
        let mut terrain = Map::flat(0, Split::Test, 61, 61, 0.1); // 6 m x 6 m
        for (i, h) in terrain.elevation_m.iter_mut().enumerate() {
            *h = 0.05 * ((i % 61) as f32 * 0.3).sin();
        }
        let (d, v) = (DatasetConfig::default(), VehicleConfig::default());
        let layout = FeatureLayout::new(&d, &v);
        let phys = PhysicsPrior::new(&PriorConfig::default(), ParamBins::from_config(&d));
        let norm = (vec![0.0; layout.len()], vec![1.0; layout.len()]);
        let cfg = NetConfig {
            n_features: layout.len(),
            encoder_hidden: vec![16],
            latent_dim: 4,
            decoder_hidden: 8,
            n_bins: 12,
            flow_layers: 2,
            scaler_hidden: 8,
            log_budget_offset: 0.0,
        };
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let net = EvidentialNet::new(&cfg, &mut r, &crate::model::device(false));
        let alphas = [0.4f32, 0.8];
        let grid = (1.0, 13);
        let prior_only = MapModel {
            trained: None,
            uniform: false,
            norm: &norm,
            ood_log_q: None,
        };
        let want = cvar_maps(&terrain, &prior_only, &layout, &v, &phys, grid, &alphas);
        for method in [Method::Pietra, Method::Evora, Method::Vanilla] {
            let t = Trained::from_net(method, net.clone(), cfg.clone());
            let mm = MapModel {
                trained: Some(&t),
                ..prior_only
            };
            let maps = cvar_maps(&terrain, &mm, &layout, &v, &phys, grid, &alphas);
            for (m, w) in maps.iter().zip(&want) {
                // PIETRA's "prior-only" values are the physics prior source's, bit for bit.
                match method {
                    Method::Pietra => assert_eq!(m.prior_values, w.values),
                    _ => assert!(m.prior_values.is_empty()),
                }
                // The weights: one per slot and parameter in (0, 1) for the evidential ones.
                match method.evidential() {
                    true => {
                        assert_eq!(m.weight.len(), m.values.len());
                        assert!(m.weight.iter().all(|&x| x > 0.0 && x < 1.0));
                    }
                    false => assert!(m.weight.is_empty()),
                }
            }
        }
        // The weight is n / (n + n_prior), finite at the clamps.
        assert!((learned_weight(12f32.ln(), 12) - 0.5).abs() < 1e-6);
        assert!((learned_weight(24f32.ln(), 12) - 2.0 / 3.0).abs() < 1e-6);
        assert_eq!(learned_weight(30.0, 12), 1.0);
        assert!(learned_weight(-30.0, 12) > 0.0);
    }
}
