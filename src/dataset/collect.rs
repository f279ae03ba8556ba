//! The data-collection trials: the maps a scenario generates and the drive of each trial on
//! them (the paper's sinusoids on rock maps, "manual" waypoint drives on arenas), with their
//! episode records and samples. Nothing here reads a [`Scenario`] or a file: the functions take
//! a [`Collection`], the parts they need; the `generate` stage runs them and stores the results.

use super::features::FeatureLayout;
use super::samples::{Samples, episode_samples};
use super::store::EpisodeRecord;
use crate::config::{
    ArenaConfig, DatasetConfig, Scenario, SimConfig, Split, TerrainConfig, TrialConfig,
    VehicleConfig,
};
use crate::rng::{self, Stage};
use crate::sim::{Driver, Episode, SinusoidDriver, WaypointDriver, run_episode};
use crate::terrain::{Map, generate_arena, generate_map};

/// What the data collection reads of a scenario: the terrain generator (or the arena), the
/// trials, the car and its physics, the sample extraction and the seed. [`Collection::of`]
/// takes them from a scenario.
#[derive(Debug, Clone, Copy)]
pub struct Collection<'a> {
    /// The rock-map generator and the split sizes.
    pub terrain: &'a TerrainConfig,
    /// The arena (every generated map is one; the trials are waypoint drives).
    pub arena: Option<&'a ArenaConfig>,
    /// The data-collection trials.
    pub trials: &'a TrialConfig,
    /// The car.
    pub vehicle: &'a VehicleConfig,
    /// Physics stepping.
    pub sim: &'a SimConfig,
    /// Sample extraction.
    pub dataset: &'a DatasetConfig,
    /// The scenario's seed.
    pub seed: u64,
}

impl<'a> Collection<'a> {
    /// The parts of scenario `sc`.
    pub fn of(sc: &'a Scenario) -> Collection<'a> {
        Collection {
            terrain: &sc.terrain,
            arena: sc.arena.as_ref(),
            trials: &sc.trials,
            vehicle: &sc.vehicle,
            sim: &sc.sim,
            dataset: &sc.dataset,
            seed: sc.scenario.seed,
        }
    }

    /// How many maps are generated (training, validation and test; user maps come after).
    pub fn n_generated(&self) -> usize {
        self.terrain.n_train + self.terrain.n_val + self.terrain.n_test
    }

    /// The split of generated map `id` (None past the generated maps).
    pub fn split_of(&self, id: usize) -> Option<Split> {
        let t = self.terrain;
        if id < t.n_train {
            Some(Split::Train)
        } else if id < t.n_train + t.n_val {
            Some(Split::Val)
        } else if id < self.n_generated() {
            Some(Split::Test)
        } else {
            None
        }
    }
}

/// Generated map `id` (a rock map, or an arena; None past the generated maps): the map
/// `generate` makes, from the seed alone.
pub fn generated_map(c: &Collection, id: usize) -> Option<Map> {
    let split = c.split_of(id)?;
    Some(match c.arena {
        Some(a) => generate_arena(a, c.seed, id, split, c.trials.per_map),
        None => generate_map(c.terrain, c.seed, id, split, c.trials.per_map),
    })
}

/// The random stream of trial `trial` on map `map_id` (its driver's draws).
fn trial_stream(seed: u64, map_id: usize, trial: usize) -> rng::Rng {
    rng::stream(seed, Stage::Trial, (map_id as u64) << 32 | trial as u64)
}

/// The sinusoidal drive of trial `trial` on rock map `map_id`: the one `generate` runs there.
pub fn trial_sinusoid(c: &Collection, map_id: usize, trial: usize) -> SinusoidDriver {
    SinusoidDriver::draw(c.trials, &mut trial_stream(c.seed, map_id, trial))
}

/// Trial `trial` of `map`: its drive (the paper's sinusoid on rock maps, the "manual" waypoint
/// drive on arenas), its episode record and its samples.
pub fn collect_trial(c: &Collection, map: &Map, trial: usize) -> (EpisodeRecord, Episode, Samples) {
    let layout = FeatureLayout::new(c.dataset, c.vehicle);
    let mut r = trial_stream(c.seed, map.id, trial);
    // Arenas' waypoint drives are recorded with NaN sinusoid parameters.
    let (mut sinusoid, mut waypoints);
    let (driver, drawn): (&mut dyn Driver, SinusoidDriver) = match c.arena {
        None => {
            sinusoid = SinusoidDriver::draw(c.trials, &mut r);
            let drawn = sinusoid;
            (&mut sinusoid, drawn)
        }
        Some(a) => {
            waypoints = WaypointDriver::new(
                [a.size_x_m, a.size_y_m],
                a.drive_margin_m,
                a.drive_speed_mps,
                c.vehicle.max_steer_deg,
                r,
            );
            let none = SinusoidDriver {
                speed_mps: f64::NAN,
                amplitude_rad: f64::NAN,
                period_s: f64::NAN,
                phase_rad: f64::NAN,
            };
            (&mut waypoints, none)
        }
    };
    let ep = run_episode(map, c.vehicle, c.sim, c.trials, map.spawns[trial], driver);
    let s = episode_samples(map, trial as u32, &ep, &layout, c.dataset, c.vehicle);
    let rec = EpisodeRecord {
        map: map.id,
        split: map.split,
        trial,
        end: ep.end,
        duration_s: ep.duration_s,
        steps: ep.log.len(),
        driver: drawn,
        n_samples: s.len(),
    };
    (rec, ep, s)
}
