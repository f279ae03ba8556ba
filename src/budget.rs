//! What a stage needs of the machine, estimated from the scenario before it starts: peak memory
//! and disk, so that a run which cannot fit is refused with one line (exit 2) instead of
//! exhausting memory or the disk hours later.
//!
//! The estimates are upper-bound style sums of the large buffers each stage holds (maps, samples,
//! step logs, CVaR maps, networks and their optimiser state, MPPI rollouts), not measurements;
//! they are meant to be within a small factor of the truth and to err high. A stage is refused
//! when its memory estimate exceeds the machine's total memory, or its disk estimate exceeds the
//! free space of the run folder's file system plus what the folder already holds (a resumed run
//! re-uses its files).

use std::path::Path;

use crate::config::Scenario;
use crate::dataset::{FeatureLayout, N_PRIOR_INPUTS};
use crate::error::{Error, Result};

/// A CLI command, for what it runs (a later stage runs the earlier ones where they are missing).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// `generate`.
    Generate,
    /// `learn` (and `generate` where its outputs are missing).
    Learn,
    /// `navigate` (and the earlier stages).
    Navigate,
    /// `run`: every stage.
    Run,
    /// `report`: reads CSVs only.
    Report,
}

impl Stage {
    /// The subcommand's name.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Generate => "generate",
            Stage::Learn => "learn",
            Stage::Navigate => "navigate",
            Stage::Run => "run",
            Stage::Report => "report",
        }
    }
}

/// Estimated peak memory and disk of one stage, in bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Need {
    /// Peak resident memory.
    pub memory: f64,
    /// Bytes written to the run folder.
    pub disk: f64,
}

const F32: f64 = 4.0;

fn nodes(size_m: f64, cell_m: f64) -> f64 {
    (size_m / cell_m + 1.0).powi(2)
}

/// The generate stage: every map in memory, each worker's physics heightfield and episode logs,
/// every sample (the dataset is assembled whole); on disk maps, samples and step logs.
pub fn generate(sc: &Scenario, threads: usize) -> Need {
    let t = &sc.terrain;
    let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
    let n_gen = (t.n_train + t.n_val + t.n_test) as f64;
    let map_nodes = nodes(t.size_m, t.cell_m);
    // Elevation, semantic type and vegetation height per node.
    let map_bytes = map_nodes * 9.0;
    let per_map = sc.trials.per_map as f64;
    let steps = sc.trials.time_limit_s / sc.sim.dt_s;
    let samples_per_trial = sc.trials.time_limit_s * sc.dataset.sample_hz;
    let sample_bytes = (layout.len() + N_PRIOR_INPUTS + 14) as f64 * F32;
    let samples = n_gen * per_map * samples_per_trial * sample_bytes;
    // A step log row in memory (the episode log) and on disk (15 f32, a trial id, contacts).
    let (step_mem, step_disk) = (96.0, 65.0);
    let workers = threads.max(1) as f64;
    // Each worker: a physics world with its heightfield (about 4 f32 per node with parry's
    // acceleration structure) and one trial's step log; each map in flight holds its trials' logs.
    let physics = workers * (map_nodes * 4.0 * F32 + steps * step_mem);
    let logs_in_flight = workers.min(n_gen) * per_map * steps * step_mem;
    Need {
        memory: n_gen * map_bytes + physics + logs_in_flight + 2.0 * samples,
        disk: n_gen * map_bytes + samples + n_gen * per_map * steps * step_disk,
    }
}

fn dense(params: &mut f64, widths: &mut f64, sizes: &[usize]) {
    for w in sizes.windows(2) {
        *params += (w[0] * w[1] + w[1]) as f64;
        *widths += w[1] as f64;
    }
}

/// The learn stage: the dataset and its prepared copy, and per worker one network with its
/// gradients, Adam moments, the best epoch's copy and the activations of a batch (and of a
/// 4096-sample evaluation chunk); on disk one model and one run file per training.
pub fn learn(sc: &Scenario, threads: usize) -> Need {
    let l = &sc.learning;
    let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
    let b = sc.dataset.n_bins;
    let d = l.latent_dim;
    let (mut params, mut widths) = (0.0, 0.0);
    let mut enc = vec![layout.len()];
    enc.extend(&l.encoder_hidden);
    enc.push(d);
    dense(&mut params, &mut widths, &enc);
    for _ in 0..4 {
        dense(&mut params, &mut widths, &[d, l.decoder_hidden, b]);
        dense(&mut params, &mut widths, &[d, l.scaler_hidden, 1]);
    }
    params += (l.flow_layers * (d + 2)) as f64;
    widths += (l.flow_layers * d) as f64;
    let t = &sc.terrain;
    let n_samples = (t.n_train + t.n_val + t.n_test) as f64
        * sc.trials.per_map as f64
        * sc.trials.time_limit_s
        * sc.dataset.sample_hz;
    let prepared = n_samples * (layout.len() + 8 * b + 4) as f64 * F32;
    let rows = l.batch_size.max(4096) as f64;
    // Weights, gradients, two Adam moments, the best copy and the autodiff graph's copies.
    let per_worker = params * F32 * 8.0 + rows * widths * F32 * 6.0;
    let jobs = crate::learn::jobs(l).len() as f64;
    let test_samples =
        t.n_test as f64 * sc.trials.per_map as f64 * sc.trials.time_limit_s * sc.dataset.sample_hz;
    Need {
        // The dataset as loaded (the generate stage's samples) plus its prepared copy.
        memory: n_samples * (layout.len() + N_PRIOR_INPUTS + 14) as f64 * F32
            + prepared
            + threads.max(1) as f64 * per_worker,
        // A model and a run file (test predictions of every evidential parameter) per training.
        disk: jobs * (params * F32 + test_samples * (4 * b + 8) as f64 * F32),
    }
}

/// The navigate stage: every CVaR map set of every source and navigation map in memory (and on
/// disk), the terrains, and per worker a physics world and MPPI's rollout buffers.
pub fn navigate(sc: &Scenario, threads: usize) -> Need {
    let n = &sc.navigation;
    let t = &sc.terrain;
    let maps = n.maps.min(t.n_test + sc.user_maps.len()) as f64;
    // An arena's maps have the arena's size, not the rock maps'.
    let cells = match &sc.arena {
        Some(a) => (a.size_x_m / n.cell_m).ceil() * (a.size_y_m / n.cell_m).ceil(),
        None => (t.size_m / n.cell_m).ceil().powi(2),
    };
    // Per slot: four CVaR values per alpha and the OOD flag; an evidential model's maps also
    // keep four learned weights, and one on the physics prior as many values of the prior's.
    let a = n.alphas.len() as f64;
    let per_slot: f64 = n
        .methods
        .iter()
        .map(|m| {
            let learned = crate::method::Method::parse(m.strip_suffix("+avoid").unwrap_or(m));
            let extra = learned.filter(|l| l.evidential()).map_or(0.0, |l| {
                16.0 + if l.prior() == crate::method::PriorKind::Physics {
                    16.0 * a
                } else {
                    0.0
                }
            });
            16.0 * a + 1.0 + extra
        })
        .sum();
    let sets = cells * n.n_yaw as f64 * per_slot;
    let sources = n.methods.len() as f64;
    let steps = (n.horizon_s / n.dt_s).ceil();
    // Controls, noise, states and costs of every rollout, twice (warm start and scratch).
    let mppi = n.rollouts as f64 * steps * 12.0 * F32 * 2.0;
    let map_nodes = nodes(t.size_m, t.cell_m);
    let workers = threads.max(1) as f64;
    let tasks = maps * n.pairs_per_map as f64 + n.tasks.len() as f64;
    let trials = tasks * sources * n.alphas.len() as f64;
    let log_rows = n.time_limit_s * n.replan_hz;
    // Building one source's CVaR maps on one map holds every pose's features twice (as
    // extracted and normalised), its prior inputs, the prior, target and output PMFs, and the
    // sample indices; one such build runs per worker.
    let poses = cells * n.n_yaw as f64;
    let f = FeatureLayout::new(&sc.dataset, &sc.vehicle).len() as f64;
    let b = sc.dataset.n_bins as f64;
    let build = poses * ((2.0 * f + N_PRIOR_INPUTS as f64 + 12.0 * b + 4.0) * F32 + 8.0);
    let builds = workers.min(sources * maps);
    Need {
        memory: maps * sets
            + maps * map_nodes * 9.0
            + builds * build
            + workers * (mppi + map_nodes * 4.0 * F32 + 4096.0 * 1024.0 * F32),
        // A log row: 22 floats in the trial file and about 200 characters in its CSV.
        disk: maps * sets + trials * log_rows * 300.0,
    }
}

/// What `stage` needs: the most memory of the stages it runs, the sum of their disk.
pub fn need(sc: &Scenario, stage: Stage, threads: usize) -> Need {
    let parts: Vec<Need> = match stage {
        Stage::Generate => vec![generate(sc, threads)],
        Stage::Learn => vec![generate(sc, threads), learn(sc, threads)],
        Stage::Navigate | Stage::Run => vec![
            generate(sc, threads),
            learn(sc, threads),
            navigate(sc, threads),
        ],
        Stage::Report => vec![],
    };
    parts.iter().fold(Need::default(), |a, p| Need {
        memory: a.memory.max(p.memory),
        disk: a.disk + p.disk,
    })
}

/// Refuses `need` when it exceeds `memory` (the machine's) or `disk` (free plus already held).
pub fn fits(need: Need, memory: f64, disk: f64) -> std::result::Result<(), String> {
    let gb = |b: f64| b / 1e9;
    if need.memory > memory {
        return Err(format!(
            "needs about {:.1} GB of memory; this machine has {:.1} GB (reduce the sizes or counts in the scenario)",
            gb(need.memory),
            gb(memory)
        ));
    }
    if need.disk > disk {
        return Err(format!(
            "needs about {:.1} GB of disk; {:.1} GB are free for the run folder (reduce the sizes or counts in the scenario)",
            gb(need.disk),
            gb(disk)
        ));
    }
    Ok(())
}

/// Bytes held by the files under `dir` (0 if it does not exist).
fn held(dir: &Path) -> f64 {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return 0.0;
    };
    rd.flatten()
        .map(|e| match e.file_type() {
            Ok(t) if t.is_dir() => held(&e.path()),
            Ok(t) if t.is_file() => e.metadata().map_or(0.0, |m| m.len() as f64),
            _ => 0.0,
        })
        .sum()
}

/// Free bytes on the file system that holds `out` (or its nearest existing ancestor).
fn free_disk(out: &Path) -> Option<f64> {
    let abs = std::path::absolute(out).ok()?;
    let existing = abs.ancestors().find(|p| p.exists())?;
    let existing = existing.canonicalize().ok()?;
    let disks = sysinfo::Disks::new_with_refreshed_list();
    disks
        .list()
        .iter()
        .filter(|d| existing.starts_with(d.mount_point()))
        .max_by_key(|d| d.mount_point().as_os_str().len())
        .map(|d| d.available_space() as f64)
}

/// Checks `stage` of `sc` against this machine before anything is written; `out` is the run
/// folder. Exit 2 (bad input naming the scenario) when it cannot fit.
pub fn check(sc: &Scenario, stage: Stage, out: &Path) -> Result<()> {
    if stage == Stage::Report {
        return Ok(());
    }
    let need = need(sc, stage, rayon::current_num_threads());
    let mut sys = sysinfo::System::new();
    sys.refresh_memory();
    let memory = match sys.total_memory() {
        0 => f64::INFINITY,
        m => m as f64,
    };
    let disk = free_disk(out).map_or(f64::INFINITY, |f| f + held(out));
    fits(need, memory, disk).map_err(|reason| Error::bad_input(&sc.source, reason))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(name: &str) -> Scenario {
        Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(name)).unwrap()
    }

    #[test]
    fn the_shipped_scenarios_fit_a_small_machine() {
        for f in [
            "scenarios/smoke.toml",
            "scenarios/quick.toml",
            "scenarios/paper.toml",
        ] {
            let n = need(&load(f), Stage::Run, 2);
            assert!(n.memory < 8e9, "{f}: {:.2} GB of memory", n.memory / 1e9);
            assert!(n.disk < 40e9, "{f}: {:.2} GB of disk", n.disk / 1e9);
            assert!(n.memory > 1e6 && n.disk > 1e6, "{f}: {n:?}");
        }
    }

    /// The estimates docs/reliability.md quotes for this map, at 1 and 2 threads.
    const DOC_GB_1_THREAD: f64 = 15.0;
    const DOC_GB_2_THREADS: f64 = 29.3;

    /// A 409.6 m map at 0.1 m on the smoke settings is refused on a 24 GB machine at 2 threads
    /// (measured against real peaks in `tests/reliability.rs`).
    #[test]
    fn a_map_too_large_for_the_machine_is_refused_with_the_sizes() {
        let mut sc = load("scenarios/smoke.toml");
        sc.terrain.size_m = 409.6;
        sc.terrain.cell_m = 0.1;
        let n = need(&sc, Stage::Navigate, 2);
        let e = fits(n, 24e9, f64::INFINITY).unwrap_err();
        assert!(
            e.starts_with("needs about ") && e.contains("this machine has 24.0 GB"),
            "{e}"
        );
        // The same map fits a machine with enough memory.
        assert!(fits(n, 1e15, f64::INFINITY).is_ok());
        // The estimate follows the thread count (docs/reliability.md quotes both).
        let one = need(&sc, Stage::Navigate, 1);
        let gb = |n: Need| (n.memory / 1e8).round() / 10.0;
        assert_eq!((gb(one), gb(n)), (DOC_GB_1_THREAD, DOC_GB_2_THREADS));
    }

    #[test]
    fn estimates_grow_with_what_they_count() {
        let sc = load("scenarios/smoke.toml");
        let base = need(&sc, Stage::Run, 2);
        let mut more = sc.clone();
        more.navigation.rollouts *= 100;
        assert!(need(&more, Stage::Run, 2).memory > base.memory);
        let mut more = sc.clone();
        more.trials.per_map *= 10;
        assert!(need(&more, Stage::Generate, 2).disk > need(&sc, Stage::Generate, 2).disk);
        assert_eq!(need(&sc, Stage::Report, 2), Need::default());
    }
}
