//! A user's own dataset (`[import] dataset`): `train.npz`, `val.npz` and `test.npz` in the
//! layout `pietra export` writes, checked array by array (presence, dtype, shape, finiteness,
//! target ranges of the bins, PMFs) with one-line errors naming the file and the array, and
//! turned into the [`Dataset`] the learning stage trains on.
//!
//! Required per split: `features` `[n, 3, H, W]`, `prior_inputs` `[n, 18]`, `targets`
//! `[n, 4]`, `mask` `[n, 4]` (bool or uint8 0/1), `unevenness` `[n]`; optional: `map_id`,
//! `trial` (uint32 or int64 `[n]`), `t_s` `[n]`, `pose` `[n, 6]`, and `prior_pmf` `[n, 4, B]`
//! and `is_id` `[n]` (checked, not used: the physics prior is computed from `prior_inputs`,
//! and ID is unevenness <= tau, tau the scenario's percentile of the training unevenness).
//! Floats may be float32 or float64 (stored as f32).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::features::{FeatureLayout, N_CHANNELS, N_PRIOR_INPUTS, PriorInputs};
use super::samples::Samples;
use super::stats::percentile;
use super::store::{DATASET_VERSION, Dataset, Index};
use crate::bins::ParamBins;
use crate::config::{Scenario, Split};
use crate::error::{Error, Result};
use crate::npz::{NpyArray, NpyData, read_npz};

/// The folder an `[import]` scenario names, resolved against the scenario file.
pub fn import_dir(sc: &Scenario) -> Option<PathBuf> {
    sc.import.as_ref().map(|i| sc.resolve(&i.dataset))
}

struct Split1<'a> {
    path: &'a Path,
    arrays: BTreeMap<String, NpyArray>,
}

impl Split1<'_> {
    fn bad(&self, name: &str, why: impl std::fmt::Display) -> Error {
        Error::bad_input(self.path, format!("array '{name}': {why}"))
    }

    fn get(&self, name: &str) -> Result<&NpyArray> {
        self.arrays
            .get(name)
            .ok_or_else(|| Error::bad_input(self.path, format!("lacks the array '{name}'")))
    }

    fn shape(&self, name: &str, a: &NpyArray, want: &[Option<u64>]) -> Result<()> {
        let ok = a.shape.len() == want.len()
            && a.shape
                .iter()
                .zip(want)
                .all(|(s, w)| w.is_none_or(|w| *s == w));
        if ok {
            return Ok(());
        }
        let want: Vec<String> = want
            .iter()
            .map(|w| w.map_or("_".into(), |v| v.to_string()))
            .collect();
        Err(self.bad(
            name,
            format!("shape {:?}, expected [{}]", a.shape, want.join(", ")),
        ))
    }

    /// A float array of the given shape as f32, every value finite.
    fn floats(&self, name: &str, want: &[Option<u64>]) -> Result<Vec<f32>> {
        let a = self.get(name)?;
        self.shape(name, a, want)?;
        let v: Vec<f32> = match &a.data {
            NpyData::F32(v) => v.clone(),
            NpyData::F64(v) => {
                if let Some(i) = v
                    .iter()
                    .position(|x| x.is_finite() && x.abs() > f32::MAX as f64)
                {
                    return Err(self.bad(
                        name,
                        format!(
                            "value {:e} at flat index {i} overflows float32 (largest {:e})",
                            v[i],
                            f32::MAX
                        ),
                    ));
                }
                v.iter().map(|&x| x as f32).collect()
            }
            other => {
                return Err(self.bad(
                    name,
                    format!("dtype {}, expected float32 or float64", other.dtype_name()),
                ));
            }
        };
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(self.bad(name, format!("non-finite value {} at flat index {i}", v[i])));
        }
        Ok(v)
    }

    fn flags(&self, name: &str, want: &[Option<u64>]) -> Result<Vec<bool>> {
        let a = self.get(name)?;
        self.shape(name, a, want)?;
        match &a.data {
            NpyData::Bool(v) => Ok(v.clone()),
            NpyData::U8(v) => match v.iter().position(|&x| x > 1) {
                Some(i) => Err(self.bad(
                    name,
                    format!("value {} at flat index {i} is not 0 or 1", v[i]),
                )),
                None => Ok(v.iter().map(|&x| x == 1).collect()),
            },
            other => Err(self.bad(
                name,
                format!("dtype {}, expected bool or uint8", other.dtype_name()),
            )),
        }
    }

    fn ids(&self, name: &str, n: u64) -> Result<Option<Vec<u32>>> {
        let Some(a) = self.arrays.get(name) else {
            return Ok(None);
        };
        self.shape(name, a, &[Some(n)])?;
        match &a.data {
            NpyData::U32(v) => Ok(Some(v.clone())),
            NpyData::I64(v) => v
                .iter()
                .map(|&x| {
                    u32::try_from(x)
                        .map_err(|_| self.bad(name, format!("value {x} is not in 0..2^32")))
                })
                .collect::<Result<_>>()
                .map(Some),
            other => Err(self.bad(
                name,
                format!("dtype {}, expected uint32 or int64", other.dtype_name()),
            )),
        }
    }
}

/// Reads and checks the imported dataset of `sc`.
pub fn load_imported(sc: &Scenario) -> Result<Dataset> {
    let dir = import_dir(sc).expect("an [import] scenario");
    if !dir.is_dir() {
        return Err(Error::config(
            sc.source.display().to_string(),
            "import.dataset",
            format!("{} is not a folder", dir.display()),
        ));
    }
    let bins = ParamBins::from_config(&sc.dataset);
    let mut samples = Samples::default();
    let mut split = Vec::new();
    let mut layout: Option<(u64, u64)> = None;
    let mut hash = crate::config::fnv1a64(b"pietra-import");
    for sp in Split::ALL {
        let path = dir.join(format!("{}.npz", sp.name()));
        if !path.exists() {
            return Err(Error::bad_input(
                &path,
                format!(
                    "missing: an imported dataset needs train.npz, val.npz and test.npz in {}",
                    dir.display()
                ),
            ));
        }
        let bytes_sum = crate::config::fnv1a64(
            &std::fs::read(&path)
                .map_err(|e| Error::bad_input(&path, format!("cannot read: {e}")))?,
        );
        hash = hash.rotate_left(7) ^ bytes_sum;
        let s = Split1 {
            path: &path,
            arrays: read_npz(&path)?,
        };
        let part = read_split(&s, sc, &bins, &mut layout)?;
        samples.extend(&part);
        split.extend(std::iter::repeat_n(sp, part.map.len()));
    }
    let (h, w) = layout.expect("three splits read");
    let mut train_u: Vec<f64> = samples
        .unevenness
        .iter()
        .zip(&split)
        .filter(|(_, s)| **s == Split::Train)
        .map(|(&u, _)| u as f64)
        .collect();
    let tau = percentile(&mut train_u, sc.dataset.id_percentile);
    Ok(Dataset {
        index: imported_index(sc, hash, (h, w), tau),
        samples,
        split,
        episodes: Vec::new(),
        calibration: None,
    })
}

/// One split's arrays, checked, as samples; `layout` is the patch size of the first split,
/// which every later one must share.
fn read_split(
    s: &Split1,
    sc: &Scenario,
    bins: &ParamBins,
    layout: &mut Option<(u64, u64)>,
) -> Result<Samples> {
    let fa = s.get("features")?;
    if fa.shape.len() != 4 || fa.shape[1] != N_CHANNELS as u64 {
        return Err(s.bad(
            "features",
            format!("shape {:?}, expected [n, {N_CHANNELS}, H, W]", fa.shape),
        ));
    }
    let (n, h, w) = (fa.shape[0], fa.shape[2], fa.shape[3]);
    if n == 0 {
        return Err(s.bad("features", "no samples (every split needs some)"));
    }
    match *layout {
        None => *layout = Some((h, w)),
        Some(l) if l != (h, w) => {
            return Err(s.bad(
                "features",
                format!("patch {h} x {w}, but train.npz has {} x {}", l.0, l.1),
            ));
        }
        _ => {}
    }
    let features = s.floats(
        "features",
        &[Some(n), Some(N_CHANNELS as u64), Some(h), Some(w)],
    )?;
    let prior = s.floats("prior_inputs", &[Some(n), Some(N_PRIOR_INPUTS as u64)])?;
    if let Some((r, e)) = prior
        .chunks_exact(N_PRIOR_INPUTS)
        .enumerate()
        .find_map(|(r, row)| PriorInputs::check_row(row).err().map(|e| (r, e)))
    {
        return Err(s.bad("prior_inputs", format!("row {r}: {e}")));
    }
    let targets = s.floats("targets", &[Some(n), Some(4)])?;
    let mask = s.flags("mask", &[Some(n), Some(4)])?;
    let unevenness = s.floats("unevenness", &[Some(n)])?;
    if let Some(i) = unevenness.iter().position(|&u| u < 0.0) {
        return Err(s.bad(
            "unevenness",
            format!("negative value {} at index {i}", unevenness[i]),
        ));
    }
    check_targets(s, &targets, &mask, bins)?;
    if s.arrays.contains_key("prior_pmf") {
        check_prior_pmf(s, n, sc.dataset.n_bins as u64)?;
    }
    if s.arrays.contains_key("is_id") {
        s.flags("is_id", &[Some(n)])?;
    }
    let t_s = match s.arrays.contains_key("t_s") {
        true => s.floats("t_s", &[Some(n)])?,
        false => vec![0.0; n as usize],
    };
    let pose = match s.arrays.contains_key("pose") {
        true => s.floats("pose", &[Some(n), Some(6)])?,
        false => vec![0.0; 6 * n as usize],
    };
    Ok(Samples {
        map: s.ids("map_id", n)?.unwrap_or_else(|| vec![0; n as usize]),
        trial: s.ids("trial", n)?.unwrap_or_else(|| vec![0; n as usize]),
        t_s,
        pose,
        features,
        prior,
        targets,
        mask: mask.chunks(4).map(mask_bits).collect(),
        unevenness,
    })
}

/// A sample's four presence flags as the bit mask `Samples` stores (bit k: psi_{k+1}).
fn mask_bits(m: &[bool]) -> u8 {
    m.iter()
        .enumerate()
        .fold(0u8, |acc, (k, &on)| acc | ((on as u8) << k))
}

/// Every parameter has a present target somewhere in the split (a split without one would
/// train without supervision, or validate or test on nothing), and every present target lies
/// in its bins' range (the harness bins them; MATH.md).
fn check_targets(s: &Split1, targets: &[f32], mask: &[bool], bins: &ParamBins) -> Result<()> {
    for k in 0..4 {
        if !mask.iter().skip(k).step_by(4).any(|&m| m) {
            return Err(s.bad(
                "mask",
                format!("no present targets for psi{} (every entry is false)", k + 1),
            ));
        }
    }
    for (j, (&t, &m)) in targets.iter().zip(mask).enumerate() {
        let k = j % 4;
        let r = &bins.0[k];
        if m && !(r.lo..=r.hi).contains(&(t as f64)) {
            return Err(s.bad(
                "targets",
                format!(
                    "psi{} = {t} at sample {} is outside the bins' range [{}, {}] ([dataset] theta_max_deg sets the attitude range)",
                    k + 1,
                    j / 4,
                    r.lo,
                    r.hi
                ),
            ));
        }
    }
    Ok(())
}

/// The optional `prior_pmf` array: `[n, 4, B]`, every row a PMF.
fn check_prior_pmf(s: &Split1, n: u64, b: u64) -> Result<()> {
    let p = s.floats("prior_pmf", &[Some(n), Some(4), Some(b)])?;
    for (r, row) in p.chunks(b as usize).enumerate() {
        let sum: f64 = row.iter().map(|&x| x as f64).sum();
        if row.iter().any(|&x| x < 0.0) || (sum - 1.0).abs() > 1e-4 {
            return Err(s.bad(
                "prior_pmf",
                format!(
                    "row {} (sample {}, parameter {}) is not a PMF (sum {sum:.6})",
                    r,
                    r / 4,
                    r % 4 + 1
                ),
            ));
        }
    }
    Ok(())
}

/// The index of an imported dataset: its content hash, its patch layout and tau.
fn imported_index(sc: &Scenario, hash: u64, (h, w): (u64, u64), tau: f64) -> Index {
    Index {
        version: DATASET_VERSION,
        fingerprint: hash,
        scenario: sc.scenario.name.clone(),
        splits: Vec::new(),
        layout: FeatureLayout {
            n_long: h as usize,
            n_lat: w as usize,
            cell_m: sc.dataset.patch_cell_m,
            footprint_length_m: sc.vehicle.footprint_length_m,
            footprint_width_m: sc.vehicle.footprint_width_m,
        },
        tau_unevenness_m: tau,
        id_percentile: sc.dataset.id_percentile,
        samples_checksums: Vec::new(),
        calibration_checksum: None,
        checksum: 0,
    }
    .seal()
}
