//! One run path per stage, sharded or not: the stage's inputs made sure of (the dataset, the
//! trainings), the library's stage run, then, without a shard, its report, stage record and
//! timings; a shard prints what it did and writes no aggregate.

use std::path::Path;
use std::time::Instant;

use super::print;
use super::progress::Bars;
use super::report::run_report;
use super::timings::{machine, write_timings};
use crate::bins::ParamBins;
use crate::budget::Stage;
use crate::config::Scenario;
use crate::dataset::{self, Dataset};
use crate::error::{Error, Result};
use crate::report;
use crate::shard::Shard;

/// `generate` (with `shard`, its maps only); `rerun`: a recording to write besides the
/// scenario's own.
pub(super) fn run_generate(
    sc: &Scenario,
    out: &Path,
    shard: Option<Shard>,
    rerun: Option<&Path>,
    bars: &Bars,
) -> Result<()> {
    let t0 = Instant::now();
    let summary = dataset::generate(sc, out, bars, shard)?;
    let t_sim = t0.elapsed().as_secs_f64();
    let (Some(d), None) = (&summary.dataset, shard) else {
        let did = print::maps_done(&summary);
        let shard = shard.expect("only a shard writes no index");
        print::shard_done("generate", shard, sc, out, &did, t0.elapsed().as_secs_f64());
        return Ok(());
    };
    let bins = ParamBins::from_config(&sc.dataset);
    let rep = report::write_dataset_report(out, d, &bins)?;
    if let Some(cal) = &d.calibration {
        let steps = dataset::Rig::of(sc).is_some_and(|r| !r.steps_m.is_empty());
        report::prior_report::write_calibration(
            &report::prior_report::calibration_dir(sc, out),
            cal,
            steps,
        )?;
    }
    let rerun_file = rerun
        .map(Path::to_path_buf)
        .or_else(|| sc.rerun.file.as_ref().map(|f| out.join(f)));
    if let Some(path) = &rerun_file {
        record_generate(sc, out, d, path)?;
    }
    let wall = t0.elapsed().as_secs_f64();
    let steps_per_s = if t_sim > 0.0 {
        summary.physics_steps as f64 / t_sim
    } else {
        0.0
    };
    let threads = rayon::current_num_threads();
    let note = format!(
        "{} trials run, {} physics steps, {steps_per_s:.0} steps/s on {threads} threads",
        summary.trials_run, summary.physics_steps,
    );
    let rows = [
        ("maps_and_trials", t_sim, note),
        ("total", wall, String::new()),
    ];
    write_timings(out, "generate", &rows, crate::budget::generate(sc, threads))?;
    let rerun_file = rerun_file.as_deref();
    print::generate(
        sc,
        out,
        (&summary, d),
        &rep,
        (wall, steps_per_s),
        rerun_file,
    );
    Ok(())
}

/// `learn` (with `shard`, its trainings only) on the dataset, made first where an unsharded
/// run finds it missing.
pub(super) fn run_learn(
    sc: &Scenario,
    out: &Path,
    shard: Option<Shard>,
    bars: &Bars,
) -> Result<()> {
    let d = stage_dataset(sc, out, shard, "learn", bars)?;
    let t0 = Instant::now();
    let o = crate::learn::learn(sc, out, &d, bars, shard)?;
    let t_train = t0.elapsed().as_secs_f64();
    if let Some(shard) = shard {
        let wall = t0.elapsed().as_secs_f64();
        print::shard_done("learn", shard, sc, out, &print::trainings_done(&o), wall);
        return Ok(());
    }
    let summary = report::write_learning_report(out, &o)?;
    crate::shard::finish(out, crate::learn::STAGE)?;
    let wall = t0.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    let note = format!(
        "{} trained, {} reused, on {threads} threads",
        o.trained,
        o.runs.len() - o.trained,
    );
    let rows = [("trainings", t_train, note), ("total", wall, String::new())];
    write_timings(out, "learn", &rows, crate::budget::learn(sc, threads))?;
    print::learn(sc, out, &o, &summary, wall);
    Ok(())
}

/// `navigate` (with `shard`, its units only) on the dataset and the trainings, made first where
/// an unsharded run finds them missing.
pub(super) fn run_navigate(
    sc: &Scenario,
    out: &Path,
    shard: Option<Shard>,
    bars: &Bars,
) -> Result<()> {
    let d = stage_dataset(sc, out, shard, "navigate", bars)?;
    crate::navigate::Terrains::of(sc, out, &d)?;
    ensure_learning(sc, out, &d, shard, bars)?;
    let t0 = Instant::now();
    // A shard makes no recordings (the unsharded run does).
    let rec = recorder().filter(|_| shard.is_none());
    let o = crate::navigate::navigate(sc, out, &d, bars, shard, rec)?;
    let t_trials = t0.elapsed().as_secs_f64();
    if let Some(shard) = shard {
        let wall = t0.elapsed().as_secs_f64();
        print::shard_done("navigate", shard, sc, out, &print::trials_done(&o), wall);
        return Ok(());
    }
    let summary = report::write_navigation_report(out, &o)?;
    report::verti_bench_report::write_for(sc, &out.join("navigation"))?;
    let wall = t0.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    let note = format!(
        "{} CVaR map sets built, {} trials run, {} reused, {} physics steps, {} recordings, on {threads} threads",
        o.maps_built,
        o.ran,
        o.results.len() - o.ran,
        o.physics_steps,
        o.recordings.len(),
    );
    let rows = [
        ("maps_and_trials", t_trials, note),
        ("total", wall, String::new()),
    ];
    write_timings(out, "navigate", &rows, crate::budget::navigate(sc, threads))?;
    print::navigate(sc, out, &o, &summary, wall);
    if sc.arena.is_some() {
        let arena = report::arena_report::write_arena_report(sc, out, &o.results)?;
        println!(
            "  arena (the paper's hardware experiment), {}/arena:",
            out.display()
        );
        print!("{arena}");
    }
    crate::shard::finish(out, crate::navigate::STAGE)?;
    print::navigate_files(&o);
    Ok(())
}

/// The whole suite on `sc`: every stage, each reusing what is finished, then the report.
pub(super) fn run_suite(sc: &Scenario, out: &Path, bars: &Bars) -> Result<()> {
    let t0 = Instant::now();
    run_generate(sc, out, None, None, bars)?;
    // Fail on impossible start-goal pairs now, not after the trainings.
    let d = ensure_dataset(sc, out, bars)?;
    crate::navigate::Terrains::of(sc, out, &d)?;
    drop(d);
    run_learn(sc, out, None, bars)?;
    run_navigate(sc, out, None, bars)?;
    run_report(sc, out)?;
    let wall = t0.elapsed().as_secs_f64();
    let rows = [("total", wall, "generate + learn + navigate + report".into())];
    let estimate = crate::budget::need(sc, Stage::Run, rayon::current_num_threads());
    write_timings(out, "run", &rows, estimate)?;
    // Again, now that timings.csv has the whole suite's time.
    report::results_page::write_results_page(sc, out, &machine())?;
    print::suite(sc, out, wall);
    Ok(())
}

/// The dataset report files `generate` writes beside the index.
const DATASET_REPORT: [&str; 6] = [
    "summary.csv",
    "episodes.csv",
    "endings.csv",
    "targets.csv",
    "target_bins.csv",
    "unevenness_hist.csv",
];

/// The calibration report files an arena's `generate` writes in `<out>/arena/`.
const ARENA_CALIBRATION_REPORT: [&str; 3] = [
    "vehicle_calibration.csv",
    "slope_calibration.csv",
    "vehicle_calibration.png",
];

/// The dataset a later stage works from: an `[import]` scenario's; for an unsharded run the
/// folder's ([`ensure_dataset`]); for a shard the folder's, complete, or an error naming what
/// is missing (the generate shards' maps, or the unsharded run that writes the index), never
/// made there.
fn stage_dataset(
    sc: &Scenario,
    out: &Path,
    shard: Option<Shard>,
    stage: &str,
    bars: &Bars,
) -> Result<Dataset> {
    if sc.import.is_some() {
        return dataset::load_imported(sc);
    }
    let Some(shard) = shard else {
        return ensure_dataset(sc, out, bars);
    };
    let fp = sc.data_fingerprint();
    dataset::Dataset::load(out, Some(fp)).map_err(|e| {
        let missing = dataset::missing_maps(sc, out);
        let n = crate::shard::record(out, dataset::GENERATE_STAGE).and_then(|r| r.shards);
        let at = format!("{stage} --shard {shard}");
        let (n_missing, n_maps) = (missing.len(), sc.n_maps());
        match (missing.is_empty(), n) {
            (false, Some(n)) => crate::shard::missing_error(
                out,
                &format!("{at} needs generate's maps"),
                "maps",
                n_maps,
                &missing,
                n,
                "run those generate shards, then `pietra generate` without --shard",
            ),
            (false, None)
                if missing
                    .iter()
                    .all(|(id, _)| dataset::samples_path(out, *id).exists()) =>
            {
                Error::bad_input(
                    out,
                    format!(
                        "{at}: the folder's maps were made by other settings ({n_missing} of {n_maps} do not match this scenario): use another --out, or run `pietra generate` to make them again"
                    ),
                )
            }
            (false, None) => Error::bad_input(
                out,
                format!(
                    "{at}: the dataset is not made ({n_missing} of {n_maps} maps missing): run `pietra generate` (or its shards, then without --shard) first"
                ),
            ),
            (true, _) => Error::bad_input(
                out,
                format!(
                    "{at}: every map is done but the dataset index is not ({e}): run `pietra generate` without --shard to write it"
                ),
            ),
        }
    })
}

/// The dataset of `sc` in `out`, verified (index checksum, every samples file against it, the
/// report's CSVs present); made or repaired first by `generate` (which reuses every map that
/// verifies and redoes the others) when anything is missing, damaged or of other settings.
fn ensure_dataset(sc: &Scenario, out: &Path, bars: &Bars) -> Result<Dataset> {
    let fp = sc.data_fingerprint();
    let arena_report = if sc.arena.is_some() {
        &ARENA_CALIBRATION_REPORT[..]
    } else {
        &[]
    };
    let report_missing = DATASET_REPORT
        .iter()
        .map(|f| format!("dataset/{f}"))
        .chain(arena_report.iter().map(|f| format!("arena/{f}")))
        .find(|f| !out.join(f).exists());
    match (dataset::Dataset::load(out, Some(fp)), report_missing) {
        (Ok(d), None) => return Ok(d),
        (Ok(_), Some(f)) => {
            eprintln!("note: redone: {f} is missing; completing the dataset")
        }
        (Err(e), _) if dataset::Dataset::index_fingerprint(out) == Some(fp) => {
            eprintln!("note: redone: {e}; repairing the dataset")
        }
        (Err(_), _) => {}
    }
    run_generate(sc, out, None, None, bars)?;
    dataset::Dataset::load(out, Some(fp))
}

/// The trainings `navigate` plans with, where a method needs them: an unsharded run runs
/// `learn` first when they are not all there (which reuses finished trainings); a shard refuses,
/// naming what is missing.
fn ensure_learning(
    sc: &Scenario,
    out: &Path,
    d: &Dataset,
    shard: Option<Shard>,
    bars: &Bars,
) -> Result<()> {
    let needs_models = sc.navigation.methods.iter().any(|m| {
        crate::navigate::nav_method(m).is_some_and(|(s, _)| {
            use crate::navigate::Source;
            // The oracle takes Vanilla's selected run where learning has one.
            matches!(s, Source::Model(_) | Source::Heads(_) | Source::Oracle)
        })
    });
    if !needs_models || learning_done(sc, out, d) {
        return Ok(());
    }
    let Some(shard) = shard else {
        return run_learn(sc, out, None, bars);
    };
    let missing = crate::learn::missing_trainings(sc, out, d)?;
    let stage = format!("navigate --shard {shard} needs learn's trainings");
    let n = crate::shard::record(out, crate::learn::STAGE).and_then(|r| r.shards);
    Err(match (missing.is_empty(), n) {
        (false, Some(n)) => crate::shard::missing_error(
            out,
            &stage,
            "trainings",
            crate::learn::jobs(&sc.learning).len(),
            &missing,
            n,
            "run those learn shards, then `pietra learn` without --shard",
        ),
        (false, None) => Error::bad_input(
            out,
            format!(
                "{stage}: {} are not done: run `pietra learn` (or its shards, then without --shard) first",
                missing.len()
            ),
        ),
        (true, _) => Error::bad_input(
            out,
            format!(
                "{stage}: every training is done but learning/runs.csv is not: run `pietra learn` without --shard to write it"
            ),
        ),
    })
}

/// Whether the learning stage's outputs for `sc` are all there (every run and model file of the
/// current settings, and a `runs.csv` of exactly the current trainings).
fn learning_done(sc: &Scenario, out: &Path, d: &Dataset) -> bool {
    use crate::learn::{fingerprint, job_fingerprint, jobs, model_file, run_key};
    let Ok(fp) = fingerprint(sc, d) else {
        // A prior that cannot be fitted: `learn` says why.
        return false;
    };
    let Ok(runs) = crate::storage::CsvFile::read(&out.join("learning/runs.csv")) else {
        return false;
    };
    let tabled: Option<std::collections::BTreeSet<String>> =
        runs.rows.iter().map(|r| run_key(&runs, r).ok()).collect();
    let keys: std::collections::BTreeSet<String> =
        jobs(&sc.learning).iter().map(|j| j.key()).collect();
    tabled.is_some_and(|t| t == keys)
        && keys.iter().all(|key| {
            crate::storage::Container::read(&model_file(out, key), "model")
                .is_ok_and(|c| c.fingerprint == job_fingerprint(fp, key))
        })
}

/// What writes the navigation recordings: Rerun's recorder, or none without the `rerun` feature.
fn recorder() -> Option<&'static dyn crate::navigate::TrialRecorder> {
    #[cfg(feature = "rerun")]
    return Some(&report::rerun::NavigationRecorder);
    #[cfg(not(feature = "rerun"))]
    None
}

#[cfg(feature = "rerun")]
fn record_generate(sc: &Scenario, out: &Path, d: &Dataset, path: &Path) -> Result<()> {
    let maps: Vec<usize> = if sc.rerun.maps.is_empty() {
        crate::config::Split::ALL
            .iter()
            .filter_map(|sp| d.index.splits.iter().position(|s| s == sp))
            .collect()
    } else {
        sc.rerun.maps.clone()
    };
    let rec = report::rerun::Recorder::create(path, "pietra-generate", d.index.fingerprint)?;
    for id in maps {
        if id >= d.index.splits.len() {
            return Err(Error::config(
                sc.source.display().to_string(),
                "rerun.maps",
                format!(
                    "map {id} does not exist (the scenario has {} maps)",
                    d.index.splits.len()
                ),
            ));
        }
        let map = dataset::load_map(out, id, Some(d.index.fingerprint))?;
        let prefix = format!("world/map_{id:03}");
        rec.log_terrain(&format!("{prefix}/terrain"), &map, 0.5)?;
        rec.log_trials(&prefix, d, id)?;
    }
    rec.finish(0)
}

#[cfg(not(feature = "rerun"))]
fn record_generate(_sc: &Scenario, _out: &Path, _d: &Dataset, path: &Path) -> Result<()> {
    Err(Error::bad_input(
        path,
        "this build has no Rerun support (built without the `rerun` feature)",
    ))
}
