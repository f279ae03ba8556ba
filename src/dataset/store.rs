//! Files of the generate stage under `<out>/`: `maps/map_NNN.bin`, `dataset/map_NNN.bin`,
//! `trajectories/map_NNN.bin` (all [`Container`]s) and `dataset/index.json`.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use super::calibration::Calibration;
use super::features::{FeatureLayout, N_PRIOR_INPUTS};
use super::samples::Samples;
use crate::config::Split;
use crate::error::{Error, Result};
use crate::sim::{EndReason, Episode, SinusoidDriver, StepLog};
use crate::storage::{Container, Data};
use crate::terrain::{Map, Semantic, SpawnPose};

/// Version of the dataset's content (bump when features, targets or files change meaning).
pub const DATASET_VERSION: u32 = 1;

/// Path of map `id`'s elevation file.
pub fn map_path(out: &Path, id: usize) -> PathBuf {
    out.join("maps").join(format!("map_{id:03}.bin"))
}
/// Path of map `id`'s samples.
pub fn samples_path(out: &Path, id: usize) -> PathBuf {
    out.join("dataset").join(format!("map_{id:03}.bin"))
}
/// Path of map `id`'s step logs.
pub fn trajectories_path(out: &Path, id: usize) -> PathBuf {
    out.join("trajectories").join(format!("map_{id:03}.bin"))
}
/// Path of the dataset index.
pub fn index_path(out: &Path) -> PathBuf {
    out.join("dataset").join("index.json")
}
/// Path of an arena's vehicle calibration drives.
pub fn calibration_path(out: &Path) -> PathBuf {
    out.join("dataset").join("calibration.bin")
}

/// Writes an arena's calibration drives (the rows as the container's metadata: JSON numbers
/// round-trip an f64 exactly).
pub fn save_calibration(out: &Path, cal: &Calibration, fingerprint: u64) -> Result<()> {
    let meta = serde_json::to_value(cal).map_err(|e| Error::Internal(e.to_string()))?;
    Container::new("calibration", fingerprint, meta).write(&calibration_path(out))
}

/// Reads an arena's calibration drives; `fingerprint` (if given) must match the file's.
pub fn load_calibration(out: &Path, fingerprint: Option<u64>) -> Result<Calibration> {
    let path = calibration_path(out);
    let c = Container::read(&path, "calibration")?;
    if fingerprint.is_some_and(|f| f != c.fingerprint) {
        return Err(Error::bad_input(
            &path,
            "made by another scenario (fingerprint differs)",
        ));
    }
    serde_json::from_value(c.meta)
        .map_err(|e| Error::bad_input(&path, format!("corrupt calibration rows: {e}")))
}

#[derive(Serialize, Deserialize)]
struct MapMeta {
    id: usize,
    split: Split,
    nx: usize,
    ny: usize,
    cell_m: f64,
    spawns: Vec<SpawnPose>,
}

/// Writes a map file.
pub fn save_map(map: &Map, out: &Path, fingerprint: u64) -> Result<()> {
    let meta = MapMeta {
        id: map.id,
        split: map.split,
        nx: map.nx,
        ny: map.ny,
        cell_m: map.cell_m,
        spawns: map.spawns.clone(),
    };
    let mut c = Container::new(
        "map",
        fingerprint,
        serde_json::to_value(&meta).map_err(|e| Error::Internal(e.to_string()))?,
    );
    c.push(
        "elevation_m",
        map.ny,
        map.nx,
        Data::F32(map.elevation_m.clone()),
    );
    c.push(
        "semantic",
        map.ny,
        map.nx,
        Data::U8(map.semantic.iter().map(|s| *s as u8).collect()),
    );
    c.push(
        "veg_height_m",
        map.ny,
        map.nx,
        Data::F32(map.veg_height_m.clone()),
    );
    c.push(
        "veg_density",
        map.ny,
        map.nx,
        Data::F32(map.veg_density.clone()),
    );
    c.write(&map_path(out, map.id))
}

/// Reads map `id` from `out`; `fingerprint` (if given) must match the file's.
pub fn load_map(out: &Path, id: usize, fingerprint: Option<u64>) -> Result<Map> {
    let path = map_path(out, id);
    let c = Container::read(&path, "map")?;
    if fingerprint.is_some_and(|f| f != c.fingerprint) {
        return Err(Error::bad_input(
            &path,
            "made by another scenario (fingerprint differs)",
        ));
    }
    let meta: MapMeta = serde_json::from_value(c.meta.clone())
        .map_err(|e| Error::bad_input(&path, format!("corrupt metadata: {e}")))?;
    if meta.id != id || meta.nx < 2 || meta.ny < 2 || meta.cell_m.is_nan() || meta.cell_m <= 0.0 {
        return Err(Error::bad_input(&path, "corrupt map header"));
    }
    let n = Some(meta.ny);
    let semantic = c
        .u8s("semantic", n, meta.nx, &path)?
        .iter()
        .map(|&s| match s {
            0 => Ok(Semantic::Dirt),
            1 => Ok(Semantic::Vegetation),
            _ => Err(Error::bad_input(
                &path,
                format!("unknown semantic code {s}"),
            )),
        })
        .collect::<Result<Vec<_>>>()?;
    let map = Map {
        id,
        split: meta.split,
        nx: meta.nx,
        ny: meta.ny,
        cell_m: meta.cell_m,
        elevation_m: c.f32s("elevation_m", n, meta.nx, &path)?.to_vec(),
        semantic,
        veg_height_m: c.f32s("veg_height_m", n, meta.nx, &path)?.to_vec(),
        veg_density: c.f32s("veg_density", n, meta.nx, &path)?.to_vec(),
        spawns: meta.spawns,
    };
    if let Some((ix, iy)) = map.first_non_finite() {
        return Err(Error::bad_input(
            &path,
            format!("non-finite elevation at node ({ix}, {iy})"),
        ));
    }
    Ok(map)
}

/// One trial's outcome as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRecord {
    /// Map.
    pub map: usize,
    /// Split of the map.
    pub split: Split,
    /// Trial index.
    pub trial: usize,
    /// Why it ended.
    pub end: EndReason,
    /// Simulated duration.
    pub duration_s: f64,
    /// Physics steps.
    pub steps: usize,
    /// Driver parameters.
    pub driver: SinusoidDriver,
    /// Samples extracted.
    pub n_samples: usize,
}

#[derive(Serialize, Deserialize)]
struct SamplesMeta {
    version: u32,
    map: usize,
    split: Split,
    layout: FeatureLayout,
}

/// Writes map `map`'s samples and episode records, and its step logs.
pub fn save_samples(
    out: &Path,
    map: &Map,
    fingerprint: u64,
    layout: &FeatureLayout,
    s: &Samples,
    eps: &[(EpisodeRecord, Episode)],
) -> Result<()> {
    let n = s.len();
    let meta = SamplesMeta {
        version: DATASET_VERSION,
        map: map.id,
        split: map.split,
        layout: *layout,
    };
    let mut c = Container::new(
        "dataset-map",
        fingerprint,
        serde_json::to_value(&meta).map_err(|e| Error::Internal(e.to_string()))?,
    );
    c.push("trial", n, 1, Data::U32(s.trial.clone()));
    c.push("t_s", n, 1, Data::F32(s.t_s.clone()));
    c.push("pose", n, 6, Data::F32(s.pose.clone()));
    c.push("features", n, layout.len(), Data::F32(s.features.clone()));
    c.push("prior", n, N_PRIOR_INPUTS, Data::F32(s.prior.clone()));
    c.push("targets", n, 4, Data::F32(s.targets.clone()));
    c.push("mask", n, 1, Data::U8(s.mask.clone()));
    c.push("unevenness", n, 1, Data::F32(s.unevenness.clone()));
    push_episodes(&mut c, eps);
    let tc = trajectories_container(map.id, fingerprint, eps);
    // The trajectories first: the samples file marks the map as done.
    tc.write(&trajectories_path(out, map.id))?;
    c.write(&samples_path(out, map.id))
}

/// The episode records' columns of a samples container.
fn push_episodes(c: &mut Container, eps: &[(EpisodeRecord, Episode)]) {
    let ne = eps.len();
    let col = |f: fn(&EpisodeRecord) -> u32| eps.iter().map(|(r, _)| f(r)).collect();
    c.push(
        "ep_end",
        ne,
        1,
        Data::U8(eps.iter().map(|(r, _)| r.end as u8).collect()),
    );
    c.push("ep_steps", ne, 1, Data::U32(col(|r| r.steps as u32)));
    c.push("ep_samples", ne, 1, Data::U32(col(|r| r.n_samples as u32)));
    let f32s = eps.iter().flat_map(|(r, _)| {
        [
            r.duration_s as f32,
            r.driver.amplitude_rad as f32,
            r.driver.period_s as f32,
            r.driver.phase_rad as f32,
        ]
    });
    c.push("ep_f32", ne, 4, Data::F32(f32s.collect()));
}

/// Map `map`'s step logs: one row per physics step of every trial.
fn trajectories_container(
    map: usize,
    fingerprint: u64,
    eps: &[(EpisodeRecord, Episode)],
) -> Container {
    let mut trial = Vec::new();
    let mut vals = Vec::new();
    let mut contacts = Vec::new();
    for (r, e) in eps {
        for l in &e.log {
            trial.push(r.trial as u32);
            vals.extend_from_slice(&l.values());
            contacts.push(l.contacts);
        }
    }
    let mut tc = Container::new(
        "trajectories",
        fingerprint,
        serde_json::json!({"map": map, "columns": StepLog::COLUMNS}),
    );
    let ns = trial.len();
    tc.push("trial", ns, 1, Data::U32(trial));
    tc.push("log", ns, StepLog::COLUMNS.len(), Data::F32(vals));
    tc.push("contacts", ns, 1, Data::U8(contacts));
    tc
}

/// Checks map `id`'s step logs (`trajectories/map_NNN.bin`): a container of this scenario and
/// map whose rows are the `steps` physics steps its episode records count. A map is reused only
/// when this passes too.
pub fn verify_trajectories(out: &Path, id: usize, fingerprint: u64, steps: usize) -> Result<()> {
    let path = trajectories_path(out, id);
    let c = Container::read(&path, "trajectories")?;
    if c.fingerprint != fingerprint || c.meta["map"] != serde_json::json!(id) {
        return Err(Error::bad_input(
            &path,
            "made by another scenario or for another map",
        ));
    }
    let trial = c.u32s("trial", Some(steps), 1, &path)?;
    c.f32s("log", Some(steps), StepLog::COLUMNS.len(), &path)?;
    c.u8s("contacts", Some(steps), 1, &path)?;
    if trial.windows(2).any(|w| w[1] < w[0]) {
        return Err(Error::bad_input(&path, "trial ids are out of order"));
    }
    Ok(())
}

/// Reads map `id`'s samples and episode records; checks fingerprint, version and layout.
pub fn load_samples(
    out: &Path,
    id: usize,
    fingerprint: Option<u64>,
    layout: Option<&FeatureLayout>,
) -> Result<(Samples, Vec<EpisodeRecord>, Split, FeatureLayout)> {
    load_samples_summed(out, id, fingerprint, layout).map(|(s, e, sp, l, _)| (s, e, sp, l))
}

/// The checksum a samples file ends with, after [`load_samples`]'s checks.
pub fn samples_checksum(out: &Path, id: usize, fingerprint: u64) -> Result<u64> {
    load_samples_summed(out, id, Some(fingerprint), None).map(|r| r.4)
}

type Loaded = (Samples, Vec<EpisodeRecord>, Split, FeatureLayout, u64);

/// [`load_samples`] and the file's checksum (what the index records).
fn load_samples_summed(
    out: &Path,
    id: usize,
    fingerprint: Option<u64>,
    layout: Option<&FeatureLayout>,
) -> Result<Loaded> {
    let path = samples_path(out, id);
    let buf =
        std::fs::read(&path).map_err(|e| Error::bad_input(&path, format!("cannot read: {e}")))?;
    let c = Container::from_bytes(&buf, &path, "dataset-map")?;
    let checksum = u64::from_le_bytes(buf[buf.len() - 8..].try_into().expect("8 bytes"));
    if fingerprint.is_some_and(|f| f != c.fingerprint) {
        return Err(Error::bad_input(
            &path,
            "made by another scenario (fingerprint differs)",
        ));
    }
    let meta = samples_meta(&c, &path, id, layout)?;
    let trial = c.u32s("trial", None, 1, &path)?.to_vec();
    let n = Some(trial.len());
    let s = Samples {
        map: vec![id as u32; trial.len()],
        trial,
        t_s: c.f32s("t_s", n, 1, &path)?.to_vec(),
        pose: c.f32s("pose", n, 6, &path)?.to_vec(),
        features: c.f32s("features", n, meta.layout.len(), &path)?.to_vec(),
        prior: c.f32s("prior", n, N_PRIOR_INPUTS, &path)?.to_vec(),
        targets: c.f32s("targets", n, 4, &path)?.to_vec(),
        mask: c.u8s("mask", n, 1, &path)?.to_vec(),
        unevenness: c.f32s("unevenness", n, 1, &path)?.to_vec(),
    };
    if s.features
        .iter()
        .chain(&s.targets)
        .chain(&s.unevenness)
        .chain(&s.prior)
        .any(|v| !v.is_finite())
    {
        return Err(Error::bad_input(&path, "non-finite values in samples"));
    }
    let eps = episode_records(&c, &path, id, meta.split)?;
    Ok((s, eps, meta.split, meta.layout, checksum))
}

/// A samples container's metadata, checked against this build's version, map `id` and the
/// scenario's feature layout (where given).
fn samples_meta(
    c: &Container,
    path: &Path,
    id: usize,
    layout: Option<&FeatureLayout>,
) -> Result<SamplesMeta> {
    let meta: SamplesMeta = serde_json::from_value(c.meta.clone())
        .map_err(|e| Error::bad_input(path, format!("corrupt metadata: {e}")))?;
    if meta.version != DATASET_VERSION {
        return Err(Error::bad_input(
            path,
            format!(
                "dataset version {}, this build reads {DATASET_VERSION}",
                meta.version
            ),
        ));
    }
    if meta.map != id || layout.is_some_and(|l| *l != meta.layout) {
        return Err(Error::bad_input(
            path,
            "map id or feature layout does not match the scenario",
        ));
    }
    Ok(meta)
}

/// Map `id`'s episode records from its samples container.
fn episode_records(
    c: &Container,
    path: &Path,
    id: usize,
    split: Split,
) -> Result<Vec<EpisodeRecord>> {
    let ends = c.u8s("ep_end", None, 1, path)?;
    let ne = Some(ends.len());
    let steps = c.u32s("ep_steps", ne, 1, path)?;
    let ns = c.u32s("ep_samples", ne, 1, path)?;
    let f = c.f32s("ep_f32", ne, 4, path)?;
    let mut eps = Vec::with_capacity(ends.len());
    for i in 0..ends.len() {
        let end = EndReason::from_code(ends[i])
            .ok_or_else(|| Error::bad_input(path, format!("unknown end reason {}", ends[i])))?;
        eps.push(EpisodeRecord {
            map: id,
            split,
            trial: i,
            end,
            duration_s: f[4 * i] as f64,
            steps: steps[i] as usize,
            driver: SinusoidDriver {
                speed_mps: f64::NAN,
                amplitude_rad: f[4 * i + 1] as f64,
                period_s: f[4 * i + 2] as f64,
                phase_rad: f[4 * i + 3] as f64,
            },
            n_samples: ns[i] as usize,
        });
    }
    Ok(eps)
}

/// `dataset/index.json`: written last, it marks the dataset as complete.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Index {
    /// [`DATASET_VERSION`].
    pub version: u32,
    /// Scenario fingerprint.
    pub fingerprint: u64,
    /// Scenario name.
    pub scenario: String,
    /// Split of each map.
    pub splits: Vec<Split>,
    /// Feature layout.
    pub layout: FeatureLayout,
    /// ID threshold on unevenness (MATH.md: percentile of the training samples).
    pub tau_unevenness_m: f64,
    /// The percentile used.
    pub id_percentile: f64,
    /// The checksum of each map's samples file (`dataset/map_NNN.bin`), in map order: the
    /// index is tied to the content it summarises.
    pub samples_checksums: Vec<u64>,
    /// An arena's: the checksum of its vehicle calibration drives (`dataset/calibration.bin`).
    /// Absent for rock maps (whose index is then what it was before the calibration existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration_checksum: Option<u64>,
    /// FNV-1a of this index with this field at 0 ([`Index::content_checksum`]): an edited or
    /// damaged index is refused (and rebuilt by `generate`). Downstream files (trainings, and
    /// through them CVaR maps and trials) are tied to it.
    pub checksum: u64,
}

impl Index {
    /// The checksum of everything else in the index.
    pub fn content_checksum(&self) -> u64 {
        let mut c = self.clone();
        c.checksum = 0;
        crate::config::fnv1a64(serde_json::to_string(&c).unwrap_or_default().as_bytes())
    }

    /// Sets [`Index::checksum`].
    pub fn seal(mut self) -> Index {
        self.checksum = self.content_checksum();
        self
    }
}

/// The whole dataset of a run, loaded from `<out>/dataset/`.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The index.
    pub index: Index,
    /// All samples of all maps, in map order.
    pub samples: Samples,
    /// Split of each sample.
    pub split: Vec<Split>,
    /// All episode records, in map and trial order.
    pub episodes: Vec<EpisodeRecord>,
    /// An arena's vehicle calibration drives (None for rock maps and imported datasets).
    pub calibration: Option<Calibration>,
}

impl Dataset {
    /// Whether sample `i` is in distribution (unevenness <= tau).
    pub fn is_id(&self, i: usize) -> bool {
        self.samples.unevenness[i] as f64 <= self.index.tau_unevenness_m
    }

    /// Writes the index.
    pub fn write_index(out: &Path, index: &Index) -> Result<()> {
        let text =
            serde_json::to_string_pretty(index).map_err(|e| Error::Internal(e.to_string()))?;
        crate::storage::write_atomic(&index_path(out), text.as_bytes())
    }

    /// The fingerprint recorded in `<out>/dataset/index.json`, if that file exists and parses.
    pub fn index_fingerprint(out: &Path) -> Option<u64> {
        let text = std::fs::read_to_string(index_path(out)).ok()?;
        serde_json::from_str::<Index>(&text)
            .ok()
            .map(|i| i.fingerprint)
    }

    /// Loads the dataset of a finished `generate` run; `fingerprint` (if given) must match.
    pub fn load(out: &Path, fingerprint: Option<u64>) -> Result<Dataset> {
        let index = Index::read_checked(out, fingerprint)?;
        let mut samples = Samples::default();
        let mut split = Vec::new();
        let mut episodes = Vec::new();
        for (id, sp) in index.splits.iter().enumerate() {
            let (s, e, file_split, _, sum) =
                load_samples_summed(out, id, Some(index.fingerprint), Some(&index.layout))?;
            if sum != index.samples_checksums[id] {
                return Err(Error::bad_input(
                    samples_path(out, id),
                    "is not the file the index was made from (checksum differs)",
                ));
            }
            if file_split != *sp {
                return Err(Error::bad_input(
                    samples_path(out, id),
                    "split does not match the index",
                ));
            }
            split.extend(std::iter::repeat_n(*sp, s.len()));
            samples.extend(&s);
            episodes.extend(e);
        }
        let calibration = checked_calibration(out, &index)?;
        Ok(Dataset {
            index,
            samples,
            split,
            episodes,
            calibration,
        })
    }
}

impl Index {
    /// `dataset/index.json`, checked: its own checksum, its lists, this build's version and
    /// `fingerprint` (if given).
    fn read_checked(out: &Path, fingerprint: Option<u64>) -> Result<Index> {
        let ip = index_path(out);
        let text = std::fs::read_to_string(&ip).map_err(|e| {
            Error::bad_input(
                &ip,
                format!("cannot read dataset index (run `pietra generate` first): {e}"),
            )
        })?;
        let index: Index = serde_json::from_str(&text)
            .map_err(|e| Error::bad_input(&ip, format!("corrupt index: {e}")))?;
        if index.checksum != index.content_checksum() {
            return Err(Error::bad_input(
                &ip,
                "checksum mismatch: the index was edited or is corrupt",
            ));
        }
        if index.samples_checksums.len() != index.splits.len() {
            return Err(Error::bad_input(
                &ip,
                "the index lists a different number of maps and checksums",
            ));
        }
        if index.version != DATASET_VERSION {
            return Err(Error::bad_input(
                &ip,
                format!(
                    "dataset version {}, this build reads {DATASET_VERSION}",
                    index.version
                ),
            ));
        }
        if fingerprint.is_some_and(|f| f != index.fingerprint) {
            return Err(Error::bad_input(
                &ip,
                "made by another scenario (fingerprint differs): re-run `pietra generate`",
            ));
        }
        Ok(index)
    }
}

/// The calibration drive the index records, if any, checked against its checksum.
fn checked_calibration(out: &Path, index: &Index) -> Result<Option<Calibration>> {
    let Some(sum) = index.calibration_checksum else {
        return Ok(None);
    };
    let path = calibration_path(out);
    if crate::storage::file_checksum(&path, "calibration")? != sum {
        return Err(Error::bad_input(
            &path,
            "is not the file the index was made from (checksum differs)",
        ));
    }
    load_calibration(out, Some(index.fingerprint)).map(Some)
}
