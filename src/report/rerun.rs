//! Rerun recordings (`.rrd` files, open them with the Rerun viewer). Behind the `rerun` feature.
//!
//! Entity layout: `world` carries Z-up view coordinates; `world/map_NNN/terrain` is the terrain
//! mesh (static, coloured by height); `world/map_NNN/trial_TT/path` all samples of a trial
//! coloured by linear traction (static); `world/map_NNN/trial_TT/car` the car on the
//! `sim_time` timeline, coloured by the traction at that time.

use re_sdk::{RecordingStream, RecordingStreamBuilder};
use re_sdk_types::archetypes::{Mesh3D, Points3D, ViewCoordinates};
use re_sdk_types::components::Color;
use std::path::Path;

use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::terrain::Map;

/// An open recording.
pub struct Recorder {
    rec: RecordingStream,
    path: std::path::PathBuf,
}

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
    /// Creates the file (and its folder).
    pub fn create(path: &Path, app: &'static str) -> Result<Recorder> {
        if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(d).map_err(|e| Error::write(d, e))?;
        }
        let rec = RecordingStreamBuilder::new(app)
            .save(path)
            .map_err(|e| rr_err(path, e))?;
        rec.log_static("world", &ViewCoordinates::RIGHT_HAND_Z_UP())
            .map_err(|e| rr_err(path, e))?;
        Ok(Recorder {
            rec,
            path: path.to_path_buf(),
        })
    }

    /// The underlying stream, for stages that log more.
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// Logs `map` as a static mesh, downsampled to about `step_m`.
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
                pos.push([
                    (ix as f64 * map.cell_m) as f32,
                    (iy as f64 * map.cell_m) as f32,
                    h,
                ]);
                col.push(height_colour((h - lo) as f64 / span));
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
        self.rec
            .log_static(entity, &mesh)
            .map_err(|e| rr_err(&self.path, e))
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
            self.rec
                .log_static(format!("{ent}/path"), &path)
                .map_err(|e| rr_err(&self.path, e))?;
            for &i in &ii {
                self.rec.set_duration_secs("sim_time", s.t_s[i] as f64);
                let car = Points3D::new([p(i)])
                    .with_colors([c(i)])
                    .with_radii([0.6f32]);
                self.rec
                    .log(format!("{ent}/car"), &car)
                    .map_err(|e| rr_err(&self.path, e))?;
            }
        }
        Ok(())
    }

    /// Flushes everything to disk.
    pub fn finish(self) -> Result<()> {
        self.rec.flush_blocking().map_err(|e| rr_err(&self.path, e))
    }
}
