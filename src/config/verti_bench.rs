//! `[verti_bench]`: worlds of Verti-Bench (RobotiXX/verti_bench, MIT licence) as user maps, and
//! their start-goal pairs as navigation tasks.
//!
//! A Verti-Bench folder (`envs/data/BenchMaps/sampled_maps` of a clone) holds, per world `N`,
//! the heightmap `Worlds/N.bmp` (8-bit greyscale, 129 x 129) and one configuration
//! `Configs/Final/configN_<difficulty>.yaml`: `terrain` (`length` and `width`, the half sizes
//! Verti-Bench gives Chrono; `min_height`, `max_height`; `difficulty`) and `positions` (the
//! start-goal pairs, x and y in metres from the world's centre). Verti-Bench builds Chrono's
//! rigid terrain from the BMP in 8 m patches of 9 pixels, so a pixel is 1 m and the world spans
//! `2 length - 1` metres; the first pixel row is its northern edge, a pixel's grey level `g`
//! (0 to 255) the height `min_height + g / 255 (max_height - min_height)` (Chrono's `AddPatch`).
//! Each world becomes a `[[user_map]]` with that cell and height scale (the constant
//! `min_height` dropped), after the scenario's own user maps; each pair a `[[navigation.task]]`
//! on it, moved to the map's frame (origin at its south-west corner). The configuration's
//! friction patches, rocks and trees are not used (docs/verti_bench.md says why).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::{Scenario, TaskConfig, UserMapConfig};
use crate::error::{Error, Result};

/// `[verti_bench]`: which worlds of a Verti-Bench folder join the scenario.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VertiBenchConfig {
    /// The folder with `Worlds/` and `Configs/Final/` (relative to the scenario file).
    pub folder: String,
    /// World numbers; empty: every world of the folder whose difficulty is listed.
    #[serde(default)]
    pub worlds: Vec<usize>,
    /// Difficulties kept ("low", "mid", "high"); empty: all.
    #[serde(default)]
    pub difficulty: Vec<String>,
    /// The split the worlds join (default "test").
    #[serde(default = "test_split")]
    pub split: String,
    /// Start-goal pairs of each world navigated, the first ones of its configuration (default
    /// all: Verti-Bench gives 10).
    #[serde(default = "all_tasks")]
    pub tasks_per_world: usize,
}

fn test_split() -> String {
    "test".into()
}

fn all_tasks() -> usize {
    usize::MAX
}

/// The part of a world's configuration the harness reads (other keys are ignored).
#[derive(Debug, Clone, Deserialize)]
struct WorldConfig {
    terrain: WorldTerrain,
    #[serde(default)]
    positions: Vec<WorldPair>,
}

#[derive(Debug, Clone, Deserialize)]
struct WorldTerrain {
    length: f64,
    width: f64,
    min_height: f64,
    max_height: f64,
    difficulty: String,
}

#[derive(Debug, Clone, Deserialize)]
struct WorldPair {
    start: Vec<f64>,
    goal: Vec<f64>,
}

/// One world of a Verti-Bench folder, read and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// The world's number.
    pub number: usize,
    /// Its heightmap.
    pub bmp: PathBuf,
    /// Its configuration.
    pub config: PathBuf,
    /// `terrain.difficulty`.
    pub difficulty: String,
    /// Metres per pixel: `(2 length - 1) / (pixels - 1)`.
    pub cell_m: f64,
    /// `max_height - min_height`.
    pub height_range_m: f64,
    /// The start-goal pairs in the map's frame (origin at the south-west corner).
    pub pairs: Vec<([f64; 2], [f64; 2])>,
}

/// The configuration files of the worlds in `folder`, by world number: every
/// `Configs/Final/config<n>_<difficulty>.yaml` (the folder is listed once).
fn configurations(folder: &Path) -> Result<BTreeMap<usize, Vec<PathBuf>>> {
    let dir = folder.join("Configs").join("Final");
    let entries = std::fs::read_dir(&dir).map_err(|e| {
        Error::bad_input(&dir, format!("cannot list Verti-Bench configurations: {e}"))
    })?;
    let mut by_world: BTreeMap<usize, Vec<PathBuf>> = BTreeMap::new();
    for p in entries.filter_map(|e| e.ok().map(|e| e.path())) {
        let Some(f) = p.file_name().and_then(|f| f.to_str()) else {
            continue;
        };
        let number = f
            .strip_prefix("config")
            .and_then(|r| r.strip_suffix(".yaml"))
            .and_then(|r| r.split_once('_'))
            .and_then(|(n, _)| n.parse().ok());
        if let Some(n) = number {
            by_world.entry(n).or_default().push(p);
        }
    }
    by_world.values_mut().for_each(|v| v.sort());
    Ok(by_world)
}

/// The one configuration file of world `n` among `configs` (from `configurations(folder)`).
fn config_of(configs: &BTreeMap<usize, Vec<PathBuf>>, folder: &Path, n: usize) -> Result<PathBuf> {
    let dir = folder.join("Configs").join("Final");
    let prefix = format!("config{n}_");
    match configs.get(&n).map(Vec::as_slice).unwrap_or_default() {
        [one] => Ok(one.clone()),
        [] => Err(Error::bad_input(
            &dir,
            format!("world {n} has no configuration ({prefix}<difficulty>.yaml)"),
        )),
        more => Err(Error::bad_input(
            &dir,
            format!(
                "world {n} has {} configurations ({prefix}*.yaml): keep one",
                more.len()
            ),
        )),
    }
}

/// Reads world `n` of `folder`: its configuration's terrain and pairs, checked, and its
/// heightmap's size (the pixels themselves are read with the map, `terrain::import`).
pub fn read_world(folder: &Path, n: usize) -> Result<World> {
    let config = config_of(&configurations(folder)?, folder, n)?;
    read_world_at(folder, n, config)
}

/// Reads world `n` of `folder` with its configuration file `config`.
fn read_world_at(folder: &Path, n: usize, config: PathBuf) -> Result<World> {
    let text = std::fs::read_to_string(&config)
        .map_err(|e| Error::bad_input(&config, format!("cannot read: {e}")))?;
    let w: WorldConfig = serde_saphyr::from_str(&text)
        .map_err(|e| Error::bad_input(&config, one_line(&e.to_string())))?;
    let t = &w.terrain;
    for (k, v) in [
        ("terrain.length", t.length),
        ("terrain.width", t.width),
        ("terrain.min_height", t.min_height),
        ("terrain.max_height", t.max_height),
    ] {
        if !v.is_finite() {
            return Err(Error::bad_input(
                &config,
                format!("{k} is not a finite number ({v})"),
            ));
        }
    }
    if !(t.length > 0.5 && t.width > 0.5) {
        return Err(Error::bad_input(
            &config,
            format!(
                "terrain.length and terrain.width must exceed 0.5 m, got {} and {}",
                t.length, t.width
            ),
        ));
    }
    if t.max_height < t.min_height {
        return Err(Error::bad_input(
            &config,
            format!(
                "terrain.max_height ({}) is below terrain.min_height ({})",
                t.max_height, t.min_height
            ),
        ));
    }
    let bmp = folder.join("Worlds").join(format!("{n}.bmp"));
    let (px, py) = image::image_dimensions(&bmp).map_err(|e| {
        Error::bad_input(
            &bmp,
            format!("not a readable BMP: {}", one_line(&e.to_string())),
        )
    })?;
    if px != py || px < 2 {
        return Err(Error::bad_input(
            &bmp,
            format!("a world's heightmap is square, got {px} x {py} pixels"),
        ));
    }
    let cell_m = (2.0 * t.length - 1.0) / (px - 1) as f64;
    let (half_x, half_y) = (t.length - 0.5, t.width - 0.5);
    if (half_x - half_y).abs() > 1e-9 {
        return Err(Error::bad_input(
            &config,
            format!(
                "terrain.length ({}) and terrain.width ({}) differ: the heightmap is square",
                t.length, t.width
            ),
        ));
    }
    let mut pairs = Vec::with_capacity(w.positions.len());
    for (i, p) in w.positions.iter().enumerate() {
        let mut ends = [[0.0f64; 2]; 2];
        for (k, (end, v)) in [("start", &p.start), ("goal", &p.goal)]
            .into_iter()
            .enumerate()
        {
            if v.len() < 2 || !v[..2].iter().all(|x| x.is_finite()) {
                return Err(Error::bad_input(
                    &config,
                    format!("positions[{i}].{end} must start with a finite x and y, got {v:?}"),
                ));
            }
            ends[k] = [v[0] + half_x, v[1] + half_y];
        }
        pairs.push((ends[0], ends[1]));
    }
    Ok(World {
        number: n,
        bmp,
        config,
        difficulty: t.difficulty.clone(),
        cell_m,
        height_range_m: t.max_height - t.min_height,
        pairs,
    })
}

/// A multi-line parser message on one line.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

impl Scenario {
    /// Adds the worlds of `[verti_bench]` (folder relative to `base`) as user maps after the
    /// scenario's own, and their pairs as navigation tasks; a world that cannot be read is
    /// refused with its file and what is wrong.
    pub(super) fn expand_verti_bench(&mut self, base: &Path, file: &str) -> Result<()> {
        let Some(v) = self.verti_bench.clone() else {
            return Ok(());
        };
        if v.tasks_per_world == 0 {
            return Err(Error::config(
                file,
                "verti_bench.tasks_per_world",
                "must be at least 1",
            ));
        }
        let folder = base.join(&v.folder);
        let configs = configurations(&folder)?;
        let numbers = if v.worlds.is_empty() {
            configs.keys().copied().collect()
        } else {
            v.worlds.clone()
        };
        let n_generated = self.terrain.n_train + self.terrain.n_val + self.terrain.n_test;
        let mut kept = 0;
        for n in numbers {
            let w = read_world_at(&folder, n, config_of(&configs, &folder, n)?)?;
            if !v.difficulty.is_empty() && !v.difficulty.contains(&w.difficulty) {
                if !v.worlds.is_empty() {
                    return Err(Error::config(
                        file,
                        "verti_bench.worlds",
                        format!(
                            "world {n} is \"{}\", not one of verti_bench.difficulty {:?}",
                            w.difficulty, v.difficulty
                        ),
                    ));
                }
                continue;
            }
            let map = n_generated + self.user_maps.len();
            // The path as user maps take it: relative to the scenario file.
            let rel = Path::new(&v.folder).join("Worlds").join(format!("{n}.bmp"));
            self.user_maps.push(UserMapConfig {
                path: rel.to_string_lossy().into_owned(),
                cell_m: w.cell_m,
                height_scale_m: w.height_range_m,
                split: v.split.clone(),
            });
            for &(start, goal) in w.pairs.iter().take(v.tasks_per_world) {
                self.navigation.tasks.push(TaskConfig {
                    map,
                    start,
                    goal,
                    yaw_deg: None,
                });
            }
            self.verti_bench_worlds.push((map, w.difficulty.clone()));
            kept += 1;
        }
        if kept == 0 {
            return Err(Error::config(
                file,
                "verti_bench",
                format!(
                    "no world of {} matches (worlds {:?}, difficulty {:?})",
                    folder.display(),
                    v.worlds,
                    v.difficulty
                ),
            ));
        }
        Ok(())
    }
}
