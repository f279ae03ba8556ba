//! Rerun recordings (`.rrd` files, open them with the Rerun viewer). Behind the `rerun` feature.
//!
//! Entity layout: `world` carries Z-up view coordinates; `world/map_NNN/terrain` is the terrain
//! mesh (static, coloured by height); `world/map_NNN/trial_TT/path` all samples of a trial
//! coloured by linear traction (static); `world/map_NNN/trial_TT/car` the car on the
//! `sim_time` timeline, coloured by the traction at that time.

use re_sdk::external::arrow::datatypes::Schema;
use re_sdk::external::re_log_encoding::{Encoder, RrdFooter};
use re_sdk::log::{Chunk, ChunkId, RowId};
use re_sdk::{RecordingStream, RecordingStreamBuilder, SerializedComponentBatch, TimePoint};
use re_sdk_types::archetypes::{
    Boxes3D, Image, LineStrips3D, Mesh3D, Points3D, TextDocument, ViewCoordinates,
};
use re_sdk_types::components::{Color, RotationQuat};
use re_sdk_types::datatypes::Quaternion;
use std::collections::BTreeMap;
use std::path::Path;

use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::navigate::trial::TrialResult;
use crate::plan::{CvarMap, PlanTrace};
use crate::terrain::Map;

/// An open recording. It is built in memory and written by [`Recorder::finish`] in one atomic
/// write with a checksum sidecar, so a kill or a full disk never leaves a partial `.rrd` that a
/// later run would keep (and no file-writer thread can hang on a full disk).
///
/// Its bytes are reproducible: the recording id comes from what the recording shows (`seed`),
/// the automatic `log_time` timeline is off, and every row and chunk id is a counter (with
/// `seed`) instead of the SDK's clock-and-random ids; the rows are gathered per entity and sent
/// as one chunk each, in entity order, when the recording is finished.
pub struct Recorder {
    rec: RecordingStream,
    storage: re_sdk::sink::MemorySinkStorage,
    path: std::path::PathBuf,
    seed: u64,
    /// The ids handed out and the rows so far, per (entity, static).
    rows: std::sync::Mutex<(u64, Rows)>,
}

/// The rows gathered per (entity, static).
type Rows = BTreeMap<(String, bool), Vec<Row>>;

/// One logged row: its id, time and components.
type Row = (RowId, TimePoint, Vec<SerializedComponentBatch>);

fn rr_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::write(path, std::io::Error::other(e.to_string()))
}

/// Colour of a value in [0, 1]: red (0) through yellow to green (1).
pub fn traction_colour(v: f64) -> Color {
    let v = v.clamp(0.0, 1.0);
    let (r, g) = if v < 0.5 {
        (1.0, 2.0 * v)
    } else {
        (2.0 * (1.0 - v), 1.0)
    };
    Color::from_rgb((r * 230.0) as u8, (g * 200.0) as u8, 40)
}

fn height_colour(t: f64) -> Color {
    // Brown (low) to light grey (high): reads as terrain.
    let t = t.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * t) as u8;
    Color::from_rgb(lerp(110.0, 225.0), lerp(85.0, 220.0), lerp(60.0, 210.0))
}

impl Recorder {
    /// Starts a recording that [`Recorder::finish`] writes to `path`; `seed` identifies what it
    /// shows (the same seed and the same logs give the same bytes).
    pub fn create(path: &Path, app: &'static str, seed: u64) -> Result<Recorder> {
        let (rec, storage) = RecordingStreamBuilder::new(app)
            .recording_id(format!("{app}-{seed:016x}"))
            .memory()
            .map_err(|e| rr_err(path, e))?;
        rec.set_log_time_enabled(false);
        rec.set_log_tick_enabled(false);
        let r = Recorder {
            rec,
            storage,
            path: path.to_path_buf(),
            seed,
            rows: std::sync::Mutex::new((0, BTreeMap::new())),
        };
        r.log_static("world", &ViewCoordinates::RIGHT_HAND_Z_UP())?;
        Ok(r)
    }

    /// Adds a row of `archetype` at `entity` (static, or at the thread's current time).
    fn add(&self, entity: &str, archetype: &dyn re_sdk::AsComponents, is_static: bool) {
        let time = if is_static {
            TimePoint::default()
        } else {
            self.rec.now()
        };
        let mut rows = self.rows.lock().unwrap_or_else(|p| p.into_inner());
        let (next, by_entity) = &mut *rows;
        // Ids ordered by the counter (their time part), unique to the recording by its seed.
        let id = ((*next as u128) << 64) | self.seed as u128;
        *next += 1;
        let row = (
            RowId::from_u128(id),
            time,
            archetype.as_serialized_batches(),
        );
        by_entity
            .entry((entity.to_string(), is_static))
            .or_default()
            .push(row);
    }

    /// The underlying stream, for stages that log more.
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// Logs `map` as a static mesh, downsampled to about `step_m`: the ground coloured by height,
    /// vegetation at the top of its stems in green (darker the taller).
    pub fn log_terrain(&self, entity: &str, map: &Map, step_m: f64) -> Result<()> {
        let stride = ((step_m / map.cell_m).round() as usize).max(1);
        let xs: Vec<usize> = (0..map.nx).step_by(stride).collect();
        let ys: Vec<usize> = (0..map.ny).step_by(stride).collect();
        let (lo, hi) = map
            .elevation_m
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), &h| (a.min(h), b.max(h)));
        let span = (hi - lo).max(1e-6) as f64;
        let mut pos = Vec::with_capacity(xs.len() * ys.len());
        let mut col = Vec::with_capacity(xs.len() * ys.len());
        for &iy in &ys {
            for &ix in &xs {
                let h = map.node(ix, iy);
                let i = iy * map.nx + ix;
                let veg = map.semantic[i] == crate::terrain::Semantic::Vegetation;
                // Vegetation at the top of its stems, green (darker the taller); the ground by
                // height.
                let top = if veg { h + map.veg_height_m[i] } else { h };
                pos.push([
                    (ix as f64 * map.cell_m) as f32,
                    (iy as f64 * map.cell_m) as f32,
                    top,
                ]);
                col.push(if veg {
                    let t = (map.veg_height_m[i] as f64 / 0.4).clamp(0.0, 1.0);
                    Color::from_rgb(
                        (150.0 - 120.0 * t) as u8,
                        (210.0 - 110.0 * t) as u8,
                        (140.0 - 110.0 * t) as u8,
                    )
                } else {
                    height_colour((h - lo) as f64 / span)
                });
            }
        }
        let nx = xs.len() as u32;
        let mut tris = Vec::new();
        for j in 0..ys.len() as u32 - 1 {
            for i in 0..nx - 1 {
                let a = j * nx + i;
                tris.push([a, a + 1, a + nx + 1]);
                tris.push([a, a + nx + 1, a + nx]);
            }
        }
        let mesh = Mesh3D::new(pos)
            .with_vertex_colors(col)
            .with_triangle_indices(tris);
        self.log_static(entity, &mesh)
    }

    /// Logs every trial of `map_id` from the dataset's samples, coloured by linear traction.
    pub fn log_trials(&self, prefix: &str, d: &Dataset, map_id: usize) -> Result<()> {
        let s = &d.samples;
        let idx: Vec<usize> = (0..s.len())
            .filter(|&i| s.map[i] as usize == map_id)
            .collect();
        let mut trials: Vec<u32> = idx.iter().map(|&i| s.trial[i]).collect();
        trials.dedup();
        for t in trials {
            let ii: Vec<usize> = idx.iter().copied().filter(|&i| s.trial[i] == t).collect();
            let p = |i: usize| [s.pose[6 * i], s.pose[6 * i + 1], s.pose[6 * i + 2]];
            let c = |i: usize| traction_colour(s.targets[4 * i] as f64);
            let ent = format!("{prefix}/trial_{t:02}");
            let path = Points3D::new(ii.iter().map(|&i| p(i)))
                .with_colors(ii.iter().map(|&i| c(i)))
                .with_radii([0.12f32]);
            self.log_static(&format!("{ent}/path"), &path)?;
            for &i in &ii {
                self.rec.set_duration_secs("sim_time", s.t_s[i] as f64);
                let car = Points3D::new([p(i)])
                    .with_colors([c(i)])
                    .with_radii([0.6f32]);
                self.log(&format!("{ent}/car"), &car)?;
            }
        }
        Ok(())
    }

    /// Logs `archetype` at `entity` on the current time.
    pub fn log(&self, entity: &str, archetype: &impl re_sdk::AsComponents) -> Result<()> {
        self.add(entity, archetype, false);
        Ok(())
    }

    /// Logs `archetype` at `entity` as static.
    pub fn log_static(&self, entity: &str, archetype: &impl re_sdk::AsComponents) -> Result<()> {
        self.add(entity, archetype, true);
        Ok(())
    }

    /// Sends the gathered rows (one chunk per entity), encodes the recording and writes it
    /// atomically with its checksum sidecar, tied to `tie` (what it was made from; see
    /// [`crate::storage::verify_sidecar`]).
    pub fn finish(self, tie: u64) -> Result<()> {
        let (_, by_entity) = self.rows.into_inner().unwrap_or_else(|p| p.into_inner());
        for ((entity, _), rows) in by_entity {
            // The chunk's id: its first row's, marked in the top bit.
            let first = rows.first().map_or(0, |r| r.0.as_u128());
            let mut b = Chunk::builder_with_id(ChunkId::from_u128(first | 1 << 127), entity);
            for (id, time, batches) in rows {
                b = b.with_serialized_batches(id, time, batches);
            }
            self.rec
                .send_chunk(b.build().map_err(|e| rr_err(&self.path, e))?);
        }
        self.rec
            .flush_blocking()
            .map_err(|e| rr_err(&self.path, e))?;
        let bytes = encode(self.storage.take(), self.seed).map_err(|e| rr_err(&self.path, e))?;
        crate::storage::write_with_sidecar(&self.path, &bytes, tie)
    }
}

/// The `.rrd` bytes of `msgs`, reproducibly and with the footer Rerun's tools verify: the
/// store-info message's id from `seed` (the SDK stamps it with the clock); the footer is the
/// SDK's own manifest of these bytes ([`sdk_footer`]) with its recording schema's columns in name
/// order (the SDK lists them in hash-map order, which changes from one process to the next).
fn encode(mut msgs: Vec<re_sdk::log::LogMsg>, seed: u64) -> std::result::Result<Vec<u8>, String> {
    use re_sdk::external::re_log_types::external::re_tuid::Tuid;
    for m in &mut msgs {
        if let re_sdk::log::LogMsg::SetStoreInfo(info) = m {
            info.row_id = Tuid::from_u128(seed as u128);
        }
    }
    let footer = sdk_footer(&msgs)?;
    let mut e = Encoder::local().map_err(|e| e.to_string())?;
    e.do_not_emit_footer();
    for m in &msgs {
        e.append(m).map_err(|e| e.to_string())?;
    }
    // SAFETY (not memory safety: the footer must describe the stream it closes): `footer` is
    // the manifest the SDK built for these very messages, encoded by the same encoder in the
    // same order, so its chunk ids, byte offsets and sizes are this stream's; only the order of
    // its schema's columns differs, which the format leaves unspecified.
    #[allow(unsafe_code)]
    unsafe { e.finish_with_custom_footer(&footer) }.map_err(|e| e.to_string())?;
    e.into_inner().map_err(|e| e.to_string())
}

/// The SDK's footer for `msgs`, its recording schemas' columns sorted by name.
fn sdk_footer(msgs: &[re_sdk::log::LogMsg]) -> std::result::Result<RrdFooter, String> {
    let mut e = Encoder::local().map_err(|e| e.to_string())?;
    for m in msgs {
        e.append(m).map_err(|e| e.to_string())?;
    }
    e.finish().map_err(|e| e.to_string())?;
    let bytes = e.into_inner().map_err(|e| e.to_string())?;
    let mut footer = read_footer(&bytes)?.ok_or("the SDK wrote no footer")?;
    for m in footer.manifests.values_mut() {
        let mut fields: Vec<_> = m.sorbet_schema.fields().iter().cloned().collect();
        fields.sort_by(|a, b| a.name().cmp(b.name()));
        m.sorbet_schema = Schema::new_with_metadata(fields, m.sorbet_schema.metadata().clone());
    }
    Ok(footer)
}

/// The footer of the `.rrd` bytes `bytes` (None for a file without one), decoded as Rerun's
/// tools read it: the stream footer at the end points at the RRD footer, whose checksum must
/// match.
pub fn read_footer(bytes: &[u8]) -> std::result::Result<Option<RrdFooter>, String> {
    use re_sdk::external::re_log_encoding::{Decodable, StreamFooter, ToApplication};
    let n = StreamFooter::ENCODED_SIZE_BYTES;
    let Some(tail) = bytes.len().checked_sub(n).map(|k| &bytes[k..]) else {
        return Ok(None);
    };
    let Ok(sf) = StreamFooter::from_rrd_bytes(tail) else {
        return Ok(None);
    };
    let entry = sf
        .entries
        .first()
        .ok_or("a stream footer without entries")?;
    let span = entry.rrd_footer_byte_span_from_start_excluding_header;
    let payload = usize::try_from(span.start)
        .ok()
        .zip(usize::try_from(span.start + span.len).ok())
        .and_then(|(a, b)| bytes.get(a..b))
        .ok_or("the footer's span lies outside the file")?;
    if StreamFooter::compute_crc(payload) != entry.crc_excluding_header {
        return Err("the footer's checksum does not match".into());
    }
    let t = re_protos::log_msg::v1alpha1::RrdFooter::from_rrd_bytes(payload)
        .map_err(|e| e.to_string())?;
    t.to_application(()).map(Some).map_err(|e| e.to_string())
}

/// The quaternion `[x, y, z, w]` of ZYX Euler angles (roll, pitch, yaw).
fn quat_from_rpy([r, p, y]: [f32; 3]) -> [f32; 4] {
    let ((sr, cr), (sp, cp), (sy, cy)) = (
        (r / 2.0).sin_cos(),
        (p / 2.0).sin_cos(),
        (y / 2.0).sin_cos(),
    );
    [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]
}

/// The CVaR of psi1 at heading bin `k` as an RGB image, north up.
fn cvar_image(m: &CvarMap, k: usize) -> Image {
    let mut px = Vec::with_capacity(m.nx * m.ny * 3);
    for row in 0..m.ny {
        let iy = m.ny - 1 - row;
        for ix in 0..m.nx {
            let v = m.at((iy * m.nx + ix) * m.n_yaw + k)[0];
            let c = traction_colour(v as f64).to_array();
            px.extend_from_slice(&c[..3]);
        }
    }
    Image::from_rgb24(px, [m.nx as u32, m.ny as u32])
}

/// The navigation stage's recorder: [`record_navigation`] for every trial it is asked to record.
pub struct NavigationRecorder;

impl crate::navigate::TrialRecorder for NavigationRecorder {
    fn record(&self, path: &Path, r: &crate::navigate::Recording<'_>) -> Result<()> {
        record_navigation(
            path,
            r.terrain,
            r.cmap,
            r.result,
            r.traces,
            r.goal_radius_m,
            r.tie,
        )
    }
}

/// A recording of one navigation trial: terrain, start and goal, the car's pose over simulated
/// time, the CVaR map of psi1 at the car's heading bin, and MPPI's sampled rollouts and chosen
/// plan at every replanning step.
///
/// Entities: `world/terrain`, `world/start`, `world/goal`, `world/path` (static), `world/car`,
/// `world/mppi/samples`, `world/mppi/plan` (on `sim_time`), `cvar/psi1` (image, re-logged when
/// the heading bin changes), `info` (the trial's outcome as text).
pub fn record_navigation(
    path: &Path,
    terrain: &Map,
    cmap: &CvarMap,
    r: &TrialResult,
    traces: &[PlanTrace],
    goal_radius_m: f64,
    tie: u64,
) -> Result<()> {
    let rec = Recorder::create(path, "pietra-navigate", tie)?;
    // Arenas at their map resolution (bushes and the ramp are a few cells wide).
    let step = if terrain.has_vegetation() {
        terrain.cell_m
    } else {
        0.5
    };
    rec.log_terrain("world/terrain", terrain, step)?;
    log_trial_static(&rec, terrain, r, goal_radius_m)?;
    log_trial_steps(&rec, terrain, cmap, r, traces)?;
    rec.finish(tie)
}

/// A point `0.3 m` above the terrain at (`x`, `y`).
fn lift(terrain: &Map, x: f32, y: f32) -> [f32; 3] {
    [x, y, terrain.height_at(x as f64, y as f64) as f32 + 0.3]
}

/// A trial's static entities: its start, goal ring, driven path and outcome text.
fn log_trial_static(
    rec: &Recorder,
    terrain: &Map,
    r: &TrialResult,
    goal_radius_m: f64,
) -> Result<()> {
    let lift = |x: f32, y: f32| lift(terrain, x, y);
    let (s, g) = (r.pair.start, r.pair.goal);
    rec.log_static(
        "world/start",
        &Points3D::new([lift(s[0] as f32, s[1] as f32)])
            .with_colors([Color::from_rgb(40, 90, 230)])
            .with_radii([0.5f32]),
    )?;
    let ring: Vec<[f32; 3]> = (0..=48)
        .map(|i| {
            let a = i as f64 / 48.0 * std::f64::consts::TAU;
            lift(
                (g[0] + goal_radius_m * a.cos()) as f32,
                (g[1] + goal_radius_m * a.sin()) as f32,
            )
        })
        .collect();
    rec.log_static(
        "world/goal",
        &LineStrips3D::new([ring]).with_colors([Color::from_rgb(40, 200, 60)]),
    )?;
    let driven: Vec<[f32; 3]> = r.log.iter().map(|p| lift(p.pos_m[0], p.pos_m[1])).collect();
    rec.log_static(
        "world/path",
        &LineStrips3D::new([driven]).with_colors([Color::from_rgb(30, 30, 30)]),
    )?;
    rec.log_static(
        "info",
        &TextDocument::new(format!(
            "{} alpha {} map {} pair {}: {} after {:.1} s, path {:.1} m, max roll {:.1} deg, max pitch {:.1} deg, model {}",
            r.trial.method,
            r.trial.alpha,
            r.trial.map_id,
            r.trial.pair,
            r.end.name(),
            r.duration_s,
            r.path_length_m,
            r.max_roll_deg,
            r.max_pitch_deg,
            r.model_key
        )),
    )?;
    Ok(())
}

/// A trial's entities on `sim_time`: the car, the CVaR map at its heading bin, MPPI's samples
/// and plan.
fn log_trial_steps(
    rec: &Recorder,
    terrain: &Map,
    cmap: &CvarMap,
    r: &TrialResult,
    traces: &[PlanTrace],
) -> Result<()> {
    let lift = |x: f32, y: f32| lift(terrain, x, y);
    let mut last_bin = usize::MAX;
    for (i, p) in r.log.iter().enumerate() {
        rec.stream().set_duration_secs("sim_time", p.t_s as f64);
        let q = quat_from_rpy(p.rpy_rad);
        rec.log(
            "world/car",
            &Boxes3D::from_centers_and_half_sizes([p.pos_m], [[1.7f32, 0.9, 0.4]])
                .with_quaternions([RotationQuat(Quaternion::from_xyzw(q))])
                .with_colors([Color::from_rgb(230, 120, 30)]),
        )?;
        if let Some(slot) = cmap.index(p.pos_m[0], p.pos_m[1], p.rpy_rad[2]) {
            let bin = slot % cmap.n_yaw;
            if bin != last_bin {
                rec.log("cvar/psi1", &cvar_image(cmap, bin))?;
                last_bin = bin;
            }
        }
        if let Some(t) = traces.get(i) {
            let lifted = |v: &[[f32; 2]]| v.iter().map(|q| lift(q[0], q[1])).collect::<Vec<_>>();
            rec.log(
                "world/mppi/samples",
                &LineStrips3D::new(t.samples.iter().map(|v| lifted(v)))
                    .with_colors([Color::from_unmultiplied_rgba(120, 120, 220, 110)]),
            )?;
            rec.log(
                "world/mppi/plan",
                &LineStrips3D::new([lifted(&t.plan)])
                    .with_colors([Color::from_rgb(220, 30, 200)])
                    .with_radii([0.08f32]),
            )?;
        }
    }
    Ok(())
}
