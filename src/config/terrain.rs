//! The scenario's maps: `[terrain]` (the rock-map generator), `[arena]` with
//! `[arena.calibration]` (the paper's hardware arena and its vehicle calibration drive) and
//! `[[user_map]]`, with their checks.

use serde::{Deserialize, Serialize};

use super::{Check, Split, bounds};
use crate::error::Result;

/// `[terrain]`: the rock-map generator (SIM_PROBE.md gives the defaults).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainConfig {
    /// Side of the square map (paper: 50 m).
    pub size_m: f64,
    /// Grid spacing of the elevation map.
    pub cell_m: f64,
    /// Number of generated training maps (paper: 10).
    pub n_train: usize,
    /// Number of generated validation maps (paper: 10).
    pub n_val: usize,
    /// Number of generated test maps (paper: 10).
    pub n_test: usize,
    /// Elevation multiplier of the test maps, inducing the distribution shift. The default,
    /// 1.3, is the scale whose test split on the paper protocol has the ID share the paper's own
    /// Table 1 and 2 imply (docs/dataset.md, "The test shift the paper's numbers imply").
    pub test_scale: f64,
    /// Number of long sinusoids in the rolling ground.
    pub ground_waves: usize,
    /// Wavelength range of the ground sinusoids.
    pub ground_wavelength_m: [f64; 2],
    /// Amplitude range of the ground sinusoids.
    pub ground_amplitude_m: [f64; 2],
    /// Standard deviation of the fine smooth texture.
    pub texture_std_m: f64,
    /// Lattice spacing of the fine texture.
    pub texture_lattice_m: f64,
    /// Boulder density range (per square metre); the density varies smoothly across the map.
    pub rock_density_per_m2: [f64; 2],
    /// Lattice spacing of the density variation (clustered fields and sparse areas).
    pub density_lattice_m: f64,
    /// Boulder radius range; drawn skewed to small (log-uniform).
    pub rock_radius_m: [f64; 2],
    /// Ratio of minor to major axis of a boulder's footprint.
    pub rock_aspect: [f64; 2],
    /// Boulder height as a fraction of its radius.
    pub rock_height_ratio: [f64; 2],
    /// Clamp of boulder heights.
    pub rock_height_m: [f64; 2],
    /// Radius of the rock-free pad around each spawn point.
    pub spawn_pad_m: f64,
    /// Spawn points keep this distance from the map edge.
    pub spawn_margin_m: f64,
}

impl Default for TerrainConfig {
    fn default() -> Self {
        Self {
            size_m: 50.0,
            cell_m: 0.1,
            n_train: 10,
            n_val: 10,
            n_test: 10,
            test_scale: 1.3,
            ground_waves: 3,
            ground_wavelength_m: [12.0, 35.0],
            ground_amplitude_m: [0.05, 0.10],
            texture_std_m: 0.03,
            texture_lattice_m: 0.4,
            rock_density_per_m2: [0.04, 0.10],
            density_lattice_m: 12.0,
            rock_radius_m: [0.3, 1.5],
            rock_aspect: [0.6, 1.0],
            rock_height_ratio: [0.15, 0.45],
            rock_height_m: [0.1, 0.8],
            spawn_pad_m: 3.0,
            spawn_margin_m: 8.0,
        }
    }
}

/// `[arena]`: the paper's indoor arena (section "Hardware Experiments"; docs/arena.md). A
/// 9.6 m x 8 m concrete floor; across it, between a fixed start and goal, an obstacle band:
/// bushes on turf across the direct line, a skateboard ramp (up slope, top, down slope,
/// vertical sides) to one side of it, and open floor only near the arena's bounds, so the
/// car chooses between the vegetation (shortest), the ramp (a small detour) and the floor (the
/// long way, near the bounds). Training and validation arenas are floor with turf patches
/// only. (`scenarios/arena_ramp_centre.toml` puts the ramp on the direct line instead.)
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ArenaConfig {
    /// Extent along x (paper: 9.6 m).
    pub size_x_m: f64,
    /// Extent along y (paper: 8 m).
    pub size_y_m: f64,
    /// Grid spacing (paper: the 0.1 m elevation map).
    pub cell_m: f64,
    /// Fixed start of every navigation trial (map frame).
    pub start_m: [f64; 2],
    /// Heading at the start, degrees counter-clockwise from east.
    pub start_yaw_deg: f64,
    /// Fixed goal.
    pub goal_m: [f64; 2],
    /// The obstacle band's extent along x (ramp and bushes).
    pub band_x_m: [f64; 2],
    /// The obstacle band's extent along y; the floor outside it (towards the bounds) is the
    /// long way round.
    pub band_y_m: [f64; 2],
    /// The ramp's extent along y (inside the band); bushes fill the rest of the band.
    pub ramp_y_m: [f64; 2],
    /// The ramp's height.
    pub ramp_height_m: f64,
    /// Length (along x) of the up slope; the down slope is as long, the top fills the rest.
    pub ramp_slope_length_m: f64,
    /// Bush height on a test arena, drawn uniformly per arena (each bush varies +-20 % about
    /// it); the range spans short and tall against the 0.15 m wheel.
    pub bush_height_m: [f64; 2],
    /// Share of the bush bands covered by bushes, drawn uniformly per test arena.
    pub bush_cover: [f64; 2],
    /// Bush radius range.
    pub bush_radius_m: [f64; 2],
    /// Stem density inside a bush (`sim::vegetation`).
    pub bush_stem_density: f64,
    /// Turf height.
    pub turf_height_m: f64,
    /// Turf stem density.
    pub turf_density: f64,
    /// Turf patches on a training or validation arena (rectangles, seeded).
    pub turf_patches: usize,
    /// Side range of a turf patch.
    pub turf_patch_m: [f64; 2],
    /// The manual drives: speed range of the smooth random speed command.
    pub drive_speed_mps: [f64; 2],
    /// The manual drives: waypoints are drawn this far inside the bounds.
    pub drive_margin_m: f64,
    /// `[arena.calibration]`: the vehicle calibration drive (`dataset::calibration`) that the
    /// arena's prior limits are fitted to.
    pub calibration: CalibrationConfig,
}

/// `[arena.calibration]`: the vehicle calibration drive of an arena (`dataset::calibration`):
/// the arena's car at the arena's command speeds over uniform vegetation patches and straight
/// ramps.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationConfig {
    /// Vegetation heights of the patches (default 0 to 0.4 m in steps of 0.02 m: 21 heights,
    /// spanning short and tall against the 0.15 m wheel).
    pub heights_m: Vec<f64>,
    /// Slopes of the ramps (default 0 to 40 degrees in steps of 2).
    pub slopes_deg: Vec<f64>,
    /// Steering angle of the turning drives that measure angular traction.
    pub steer_deg: f64,
    /// Length of each drive; its quantities are means after `dataset.warmup_s`.
    pub duration_s: f64,
    /// Rock maps only: heights of the steps the car drives straight up (default 0.02 to 0.50 m
    /// in steps of 0.02: 25 heights, up to half again the 0.33 m wheel radius; empty: ramps
    /// only). An arena's drives have no steps.
    #[serde(skip_serializing_if = "is_default_steps")]
    pub step_heights_m: Vec<f64>,
}

/// The default step heights of a rock-map calibration drive.
fn default_steps() -> Vec<f64> {
    (1..=25).map(|i| f64::from(i) / 50.0).collect()
}

/// Whether `v` is the default step grid (left out of serialised scenarios, so fingerprints of
/// scenarios that predate the step drive keep their value).
fn is_default_steps(v: &[f64]) -> bool {
    v == default_steps().as_slice()
}

impl CalibrationConfig {
    /// Whether every setting is the default's (left out of serialised scenarios).
    pub fn is_default(&self) -> bool {
        *self == CalibrationConfig::default()
    }
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            heights_m: (0..=20).map(|i| f64::from(i) / 50.0).collect(),
            slopes_deg: (0..=20).map(|i| f64::from(2 * i)).collect(),
            steer_deg: 10.0,
            duration_s: 6.0,
            step_heights_m: default_steps(),
        }
    }
}

impl Default for ArenaConfig {
    fn default() -> Self {
        Self {
            size_x_m: 9.6,
            size_y_m: 8.0,
            cell_m: 0.1,
            start_m: [1.0, 4.0],
            start_yaw_deg: 0.0,
            goal_m: [8.6, 4.0],
            band_x_m: [3.6, 6.0],
            band_y_m: [1.2, 6.8],
            ramp_y_m: [5.2, 6.4],
            // A 0.25 m ramp over 0.9 m: 15.5 degree slopes.
            ramp_height_m: 0.25,
            ramp_slope_length_m: 0.9,
            bush_height_m: [0.05, 0.35],
            bush_cover: [0.3, 0.9],
            bush_radius_m: [0.15, 0.3],
            bush_stem_density: 0.8,
            turf_height_m: 0.02,
            turf_density: 0.9,
            turf_patches: 4,
            turf_patch_m: [1.0, 2.5],
            drive_speed_mps: [0.4, 1.2],
            drive_margin_m: 0.8,
            calibration: CalibrationConfig::default(),
        }
    }
}

impl ArenaConfig {
    /// The ramp's slope angle.
    pub fn ramp_angle_deg(&self) -> f64 {
        (self.ramp_height_m / self.ramp_slope_length_m)
            .atan()
            .to_degrees()
    }

    /// Whether `(x, y)` lies inside the obstacle band.
    pub fn in_band(&self, x: f64, y: f64) -> bool {
        (self.band_x_m[0]..=self.band_x_m[1]).contains(&x)
            && (self.band_y_m[0]..=self.band_y_m[1]).contains(&y)
    }
}

/// `[[user_map]]`: an elevation map a user brings.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UserMapConfig {
    /// Path of the file, relative to the scenario file.
    pub path: String,
    /// Grid spacing of the file's samples.
    pub cell_m: f64,
    /// Metres per unit: for CSV a multiplier of the values, for PNG the height of value 65535,
    /// for BMP the height of grey level 255.
    pub height_scale_m: f64,
    /// Which split the map joins: "train", "val" or "test".
    pub split: String,
}

impl super::Scenario {
    /// The `[terrain]` checks.
    pub(super) fn validate_terrain(&self, c: &Check) -> Result<()> {
        let t = &self.terrain;
        c.positive("terrain.size_m", t.size_m)?;
        c.positive("terrain.cell_m", t.cell_m)?;
        if t.size_m / t.cell_m < 16.0 || t.size_m / t.cell_m > 4096.0 {
            return Err(c.err(
                "terrain.cell_m",
                "size_m / cell_m must be between 16 and 4096 cells",
            ));
        }
        c.positive("terrain.test_scale", t.test_scale)?;
        for (k, n) in [
            ("terrain.n_train", t.n_train),
            ("terrain.n_val", t.n_val),
            ("terrain.n_test", t.n_test),
        ] {
            c.count(k, n, 0, bounds::MAPS_PER_SPLIT)?;
        }
        c.range(
            "terrain.ground_wavelength_m",
            t.ground_wavelength_m,
            1e-3,
            1e6,
        )?;
        c.range(
            "terrain.ground_amplitude_m",
            t.ground_amplitude_m,
            0.0,
            100.0,
        )?;
        c.non_negative("terrain.texture_std_m", t.texture_std_m)?;
        c.positive("terrain.texture_lattice_m", t.texture_lattice_m)?;
        c.range(
            "terrain.rock_density_per_m2",
            t.rock_density_per_m2,
            0.0,
            10.0,
        )?;
        c.positive("terrain.density_lattice_m", t.density_lattice_m)?;
        c.range("terrain.rock_radius_m", t.rock_radius_m, 1e-3, 100.0)?;
        c.range("terrain.rock_aspect", t.rock_aspect, 1e-3, 1.0)?;
        c.range("terrain.rock_height_ratio", t.rock_height_ratio, 0.0, 10.0)?;
        c.range("terrain.rock_height_m", t.rock_height_m, 0.0, 100.0)?;
        c.non_negative("terrain.spawn_pad_m", t.spawn_pad_m)?;
        c.non_negative("terrain.spawn_margin_m", t.spawn_margin_m)?;
        let half_car = self.vehicle.half_diagonal_m();
        if t.spawn_margin_m < half_car + self.trials.edge_margin_m {
            return Err(c.err(
                "terrain.spawn_margin_m",
                format!(
                    "must be at least {:.2} m so a spawned car is inside the map",
                    half_car + self.trials.edge_margin_m
                ),
            ));
        }
        if 2.0 * t.spawn_margin_m >= t.size_m {
            return Err(c.err(
                "terrain.spawn_margin_m",
                "leaves no room for spawn points (2 x margin >= size_m)",
            ));
        }
        Ok(())
    }

    /// The maps of the scenario: `[[user_map]]`, one map per split at least, `trials.per_map`, `rerun.maps`.
    pub(super) fn validate_maps(&self, c: &Check) -> Result<()> {
        let t = &self.terrain;
        let tr = &self.trials;
        for (i, u) in self.user_maps.iter().enumerate() {
            c.within(&format!("user_map[{i}].cell_m"), u.cell_m, 1e-3, 10.0)?;
            c.positive(&format!("user_map[{i}].height_scale_m"), u.height_scale_m)?;
            if Split::parse(&u.split).is_none() {
                return Err(c.err(
                    &format!("user_map[{i}].split"),
                    format!(
                        "must be \"train\", \"val\" or \"test\", got \"{}\"",
                        u.split
                    ),
                ));
            }
            let lower = u.path.to_ascii_lowercase();
            if ![".csv", ".png", ".bmp"].iter().any(|e| lower.ends_with(e)) {
                return Err(c.err(
                    &format!("user_map[{i}].path"),
                    "must end in .csv, .png or .bmp",
                ));
            }
        }
        if self.n_maps() == 0 {
            return Err(c.err("terrain.n_train", "the scenario has no maps"));
        }
        if t.n_train == 0 && !self.user_maps.iter().any(|u| u.split == "train") {
            return Err(c.err("terrain.n_train", "at least one training map is needed (the ID threshold comes from training samples)"));
        }
        if t.n_val == 0 && !self.user_maps.iter().any(|u| u.split == "val") {
            return Err(c.err(
                "terrain.n_val",
                "at least one validation map is needed (early stopping and model selection use it)",
            ));
        }
        if t.n_test == 0 && !self.user_maps.iter().any(|u| u.split == "test") {
            return Err(c.err(
                "terrain.n_test",
                "at least one test map is needed (the tables and the navigation benchmark use it)",
            ));
        }
        c.count("trials.per_map", tr.per_map, 1, bounds::TRIALS_PER_MAP)?;
        for (i, &m) in self.rerun.maps.iter().enumerate() {
            if m >= self.n_maps() {
                return Err(c.err(
                    &format!("rerun.maps[{i}]"),
                    format!(
                        "map {m} does not exist (the scenario has {} maps, 0 to {})",
                        self.n_maps(),
                        self.n_maps() - 1
                    ),
                ));
            }
        }
        Ok(())
    }

    pub(super) fn validate_arena(&self, c: &Check, a: &ArenaConfig) -> Result<()> {
        c.within("arena.size_x_m", a.size_x_m, 1.0, 1000.0)?;
        c.within("arena.size_y_m", a.size_y_m, 1.0, 1000.0)?;
        c.within("arena.cell_m", a.cell_m, 0.01, 1.0)?;
        for (k, n) in [
            ("arena.size_x_m", a.size_x_m),
            ("arena.size_y_m", a.size_y_m),
        ] {
            if n / a.cell_m > 4096.0 || n / a.cell_m < 16.0 {
                return Err(c.err(k, "must hold between 16 and 4096 cells of arena.cell_m"));
            }
        }
        c.range("arena.band_x_m", a.band_x_m, 0.0, a.size_x_m)?;
        c.range("arena.band_y_m", a.band_y_m, 0.0, a.size_y_m)?;
        c.range("arena.ramp_y_m", a.ramp_y_m, a.band_y_m[0], a.band_y_m[1])?;
        c.within("arena.ramp_height_m", a.ramp_height_m, 0.0, 5.0)?;
        c.positive("arena.ramp_slope_length_m", a.ramp_slope_length_m)?;
        if 2.0 * a.ramp_slope_length_m > a.band_x_m[1] - a.band_x_m[0] {
            return Err(c.err(
                "arena.ramp_slope_length_m",
                format!(
                    "two slopes of {} m do not fit the {} m band (arena.band_x_m)",
                    a.ramp_slope_length_m,
                    a.band_x_m[1] - a.band_x_m[0]
                ),
            ));
        }
        if a.ramp_angle_deg() > 30.0 {
            return Err(c.err(
                "arena.ramp_height_m",
                format!(
                    "a {} m ramp over {} m is {:.1} degrees, steeper than the 30 degrees a skateboard ramp (and the car) allows",
                    a.ramp_height_m,
                    a.ramp_slope_length_m,
                    a.ramp_angle_deg()
                ),
            ));
        }
        c.range("arena.bush_height_m", a.bush_height_m, 0.0, 2.0)?;
        c.range("arena.bush_cover", a.bush_cover, 0.0, 1.0)?;
        c.range("arena.bush_radius_m", a.bush_radius_m, a.cell_m, 5.0)?;
        c.within("arena.bush_stem_density", a.bush_stem_density, 0.0, 1.0)?;
        c.within("arena.turf_height_m", a.turf_height_m, 0.0, 1.0)?;
        c.within("arena.turf_density", a.turf_density, 0.0, 1.0)?;
        c.count("arena.turf_patches", a.turf_patches, 0, 1000)?;
        c.range("arena.turf_patch_m", a.turf_patch_m, a.cell_m, 1000.0)?;
        c.range("arena.drive_speed_mps", a.drive_speed_mps, 0.05, 20.0)?;
        c.within(
            "arena.drive_margin_m",
            a.drive_margin_m,
            0.0,
            0.45 * a.size_x_m.min(a.size_y_m),
        )?;
        for (k, p) in [("arena.start_m", a.start_m), ("arena.goal_m", a.goal_m)] {
            c.within(k, p[0], 0.0, a.size_x_m)?;
            c.within(k, p[1], 0.0, a.size_y_m)?;
            if a.in_band(p[0], p[1]) {
                return Err(c.err(
                    k,
                    format!(
                        "({}, {}) is inside the obstacle band (ramp and bushes): start and goal must be on the floor",
                        p[0], p[1]
                    ),
                ));
            }
        }
        self.validate_arena_task(c, a)?;
        c.finite("arena.start_yaw_deg", a.start_yaw_deg)?;
        self.validate_calibration(c, "arena.calibration", &a.calibration)
    }

    /// The fixed start-goal task is a task: start and goal at least the bounds margin from the
    /// arena's edge (or the car leaves the arena at once), the car's footprint clear of the
    /// obstacle band at both, and the goal farther from the start than the goal radius (or
    /// every trial is a success at its first step).
    fn validate_arena_task(&self, c: &Check, a: &ArenaConfig) -> Result<()> {
        let margin = self.navigation.bounds_margin_m;
        let half_car = self.vehicle.half_diagonal_m();
        for (k, p) in [("arena.start_m", a.start_m), ("arena.goal_m", a.goal_m)] {
            let edge = p[0].min(p[1]).min(a.size_x_m - p[0]).min(a.size_y_m - p[1]);
            if edge < margin {
                return Err(c.err(
                    k,
                    format!(
                        "({}, {}) is {edge} m from the arena's edge, within navigation.bounds_margin_m ({margin} m): the car would leave the arena at once",
                        p[0], p[1]
                    ),
                ));
            }
            let dx = (a.band_x_m[0] - p[0]).max(p[0] - a.band_x_m[1]).max(0.0);
            let dy = (a.band_y_m[0] - p[1]).max(p[1] - a.band_y_m[1]).max(0.0);
            if dx.hypot(dy) < half_car {
                return Err(c.err(
                    k,
                    format!(
                        "({}, {}) is {:.3} m from the obstacle band, less than half the car's footprint diagonal ({half_car:.3} m): the car would start or end in the obstacles",
                        p[0],
                        p[1],
                        dx.hypot(dy)
                    ),
                ));
            }
        }
        let d = (a.goal_m[0] - a.start_m[0]).hypot(a.goal_m[1] - a.start_m[1]);
        if d <= self.navigation.goal_radius_m {
            return Err(c.err(
                "arena.goal_m",
                format!(
                    "is {d} m from arena.start_m, within navigation.goal_radius_m ({} m): every trial would end at the goal at once",
                    self.navigation.goal_radius_m
                ),
            ));
        }
        Ok(())
    }

    /// The step heights of `[prior.calibration]`: at most a grid's length, each in (0, 2] m,
    /// distinct; an arena's `[arena.calibration]` keeps the default (it drives no steps).
    fn validate_steps(&self, c: &Check, at: &str, cal: &CalibrationConfig) -> Result<()> {
        let key = format!("{at}.step_heights_m");
        let key = key.as_str();
        if self.arena.is_some() && !is_default_steps(&cal.step_heights_m) {
            return Err(c.err(
                key,
                "an arena's calibration drives no steps (its floor has none): leave it out",
            ));
        }
        let grid = &cal.step_heights_m;
        if grid.len() > bounds::GRID_VALUES {
            return Err(c.err(
                key,
                format!("at most {} values, got {}", bounds::GRID_VALUES, grid.len()),
            ));
        }
        for (i, &v) in grid.iter().enumerate() {
            let k = format!("{key}[{i}]");
            c.within(&k, v, 0.0, 2.0)?;
            if v <= 0.0 {
                return Err(c.err(&k, "must be above 0: a step of no height is flat ground"));
            }
        }
        c.distinct(key, grid)
    }

    /// `[arena.calibration]` or `[prior.calibration]` (`at`).
    pub(super) fn validate_calibration(
        &self,
        c: &Check,
        at: &str,
        cal: &CalibrationConfig,
    ) -> Result<()> {
        for (key, grid, hi) in [
            (format!("{at}.heights_m"), &cal.heights_m, 2.0),
            (format!("{at}.slopes_deg"), &cal.slopes_deg, 60.0),
        ] {
            let key = key.as_str();
            if grid.is_empty() {
                return Err(c.err(key, "needs at least one value"));
            }
            if grid.len() > bounds::GRID_VALUES {
                return Err(c.err(
                    key,
                    format!("at most {} values, got {}", bounds::GRID_VALUES, grid.len()),
                ));
            }
            for (i, &v) in grid.iter().enumerate() {
                c.within(&format!("{key}[{i}]"), v, 0.0, hi)?;
            }
            c.distinct(key, grid)?;
        }
        c.within(
            &format!("{at}.steer_deg"),
            cal.steer_deg,
            1.0,
            self.vehicle.max_steer_deg,
        )?;
        self.validate_steps(c, at, cal)?;
        let key = format!("{at}.duration_s");
        c.within(&key, cal.duration_s, 1.0, 60.0)?;
        if cal.duration_s <= self.dataset.warmup_s {
            return Err(c.err(
                &key,
                format!(
                    "must be longer than dataset.warmup_s ({} s): its quantities are means after it",
                    self.dataset.warmup_s
                ),
            ));
        }
        Ok(())
    }
}
