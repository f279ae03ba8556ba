//! The navigation stage's run over its plan's units: the CVaR-map sets (cached or built), the
//! trials (reused or run, one per rayon task, each written as it finishes), the recordings, and
//! the merge of reused and fresh results.

use rayon::prelude::*;
use std::collections::BTreeSet;

use super::domain::*;
use super::files::*;
use super::plan::{Plan, SetBuilder, Sources};
use super::trial::{Trial, TrialResult, load_trial, save_trial, trial_path};
use super::{NavOutcome, Recording, STAGE, TrialRecorder};
use crate::dataset::Progress;
use crate::error::{Error, Result};
use crate::plan::{CvarMap, PlanTrace};

/// The CVaR-map sets of this invocation's units, in unit order, and how many were built now.
struct Sets {
    units: Vec<(Source, usize)>,
    sets: Vec<MapSet>,
    built: usize,
}

impl Sets {
    /// The CVaR map a trial plans on (its source's on its map, at its alpha).
    fn cvar_map(&self, alphas: &[f64], s: Source, t: &Trial) -> &CvarMap {
        let i = self
            .units
            .iter()
            .position(|c| *c == (s, t.map_id))
            .expect("every trial's source and map have a CVaR map set");
        let a = alphas
            .iter()
            .position(|&a| a == t.alpha)
            .expect("trial alphas come from the scenario");
        &self.sets[i].maps[a]
    }
}

/// The trials of this invocation: those reused (None where a trial is to run) and the indices
/// of those to run, and the trials to record.
struct Todo {
    loaded: Vec<Option<TrialResult>>,
    run: Vec<usize>,
    record: Vec<Trial>,
}

/// One trial to record: everything its re-run needs.
struct RecordJob<'a> {
    task: TrialTask<'a>,
    tie: u64,
}

impl Plan<'_> {
    /// Runs the plan: every unit's CVaR-map set and trials (reusing what verifies), the
    /// recordings (with a `recorder` and no shard), and the merged results.
    pub fn run(
        &self,
        progress: &dyn Progress,
        recorder: Option<&dyn TrialRecorder>,
    ) -> Result<NavOutcome> {
        crate::shard::begin(self.out, STAGE, self.name, self.fp, self.shard)?;
        let mut todo = self.trials_to_run(progress)?;
        if recorder.is_some() && self.shard.is_none() {
            todo.record = self.recordings_to_make(progress);
        }
        let sets = self.cvar_map_sets(progress)?;
        let (fresh, physics_steps) = self.run_todo(&todo, &sets, recorder, progress)?;
        let ran = fresh.len();
        let results = merged(todo.loaded, fresh);
        if let Some(rec) = recorder {
            let not_run: Vec<&Trial> = todo
                .record
                .iter()
                .filter(|r| !todo.run.iter().any(|&i| self.trials[i] == **r))
                .collect();
            self.record_trials(&not_run, &sets, &results, rec)?;
        }
        Ok(NavOutcome {
            map_stats: self.map_stats(&sets),
            recordings: todo
                .record
                .iter()
                .map(|t| recording_path(self.out, t))
                .collect(),
            results,
            ran,
            maps_built: sets.built,
            physics_steps,
            methods: self.methods.clone(),
        })
    }

    /// Every unit's CVaR-map set: the cached file when it verifies, else built from the
    /// selected model (or a prior) and written.
    fn cvar_map_sets(&self, progress: &dyn Progress) -> Result<Sets> {
        let n = self.drive.navigation;
        let src = &self.sources;
        let alphas32: Vec<f32> = n.alphas.iter().map(|&a| a as f32).collect();
        let units: Vec<(Source, usize)> = src
            .units
            .iter()
            .enumerate()
            .filter(|(i, _)| self.shard.is_none_or(|s| s.owns(*i)))
            .map(|(_, c)| *c)
            .collect();
        let path = |s: Source, m: usize| cvar_path(self.out, &src.label(s), m);
        let cached: Vec<Option<MapSet>> = units
            .par_iter()
            .map(|&(s, m)| {
                let p = path(s, m);
                match load_mapset(&p, &src.keys[&s], n.alphas.len(), n.cell_m, src.fps[&s]) {
                    Ok(set) => Some(set),
                    Err(e) => {
                        if p.exists() {
                            progress.note(&format!("redone: {e}; building the CVaR maps again"));
                        }
                        None
                    }
                }
            })
            .collect();
        let need: BTreeSet<Source> = units
            .iter()
            .zip(&cached)
            .filter(|(_, c)| c.is_none())
            .map(|((s, _), _)| *s)
            .collect();
        let builder = SetBuilder::new(
            (self.out, self.d),
            self.drive,
            (src, &self.prior),
            (&need, true),
        )?;
        let built = cached.iter().filter(|c| c.is_none()).count();
        progress.begin("cvar maps", built as u64);
        let sets: Vec<MapSet> = units
            .par_iter()
            .zip(cached)
            .map(|(&(s, m), c)| -> Result<MapSet> {
                if let Some(c) = c {
                    return Ok(c);
                }
                crate::interrupt::check()?;
                let set = builder.build(s, &self.terrains.maps[&m], &alphas32)?;
                crate::interrupt::check()?;
                save_mapset(&path(s, m), &set, &src.keys[&s], &n.alphas, src.fps[&s])?;
                progress.advance("cvar maps", 1);
                Ok(set)
            })
            .collect::<Result<_>>()?;
        progress.end("cvar maps");
        Ok(Sets { units, sets, built })
    }

    /// What every (source, map) set of CVaR maps says (`cvar_maps.csv`).
    fn map_stats(&self, sets: &Sets) -> Vec<MapStat> {
        let n = self.drive.navigation;
        let limit = n.attitude_limit_deg.to_radians() as f32;
        sets.units
            .iter()
            .zip(&sets.sets)
            .flat_map(|((s, m), set)| map_stats(self.sources.label(*s), *m, set, &n.alphas, limit))
            .collect()
    }

    /// Trial `t`'s task: its terrain, pair and CVaR map.
    fn task<'b>(&'b self, t: &'b Trial, sets: &'b Sets) -> TrialTask<'b> {
        let (source, avoid) = self.sources.nav_of(t);
        TrialTask {
            trial: t,
            terrain: &self.terrains.maps[&t.map_id],
            cmap: sets.cvar_map(&self.drive.navigation.alphas, source, t),
            pair: self.terrains.pairs[&t.map_id][t.pair],
            avoid,
            model_key: self.sources.key_of(t),
            layout: &self.d.index.layout,
        }
    }

    /// What a recording of trial `t` needs.
    fn record_job<'b>(&'b self, t: &'b Trial, sets: &'b Sets) -> RecordJob<'b> {
        let n = self.drive.navigation;
        RecordJob {
            task: self.task(t, sets),
            tie: recording_tie(t, self.sources.fp_of(t), n.record_rollouts),
        }
    }

    /// Of this invocation's trials: those already done (their files verify) and those to run.
    /// The unsharded run of a sharded stage refuses the shards' gaps; then a note for each
    /// trial whose file did not verify (it is run again).
    fn trials_to_run(&self, progress: &dyn Progress) -> Result<Todo> {
        let (loaded, redone) = finished_trials(self.out, &self.trials, &self.sources);
        let run: Vec<usize> = (0..self.trials.len())
            .filter(|&i| loaded[i].is_none())
            .collect();
        if self.shard.is_none() {
            self.refuse_sharded_gaps(&run)?;
        }
        // Only now: a trial the shards must redo is not run here.
        for note in &redone {
            progress.note(note);
        }
        Ok(Todo {
            loaded,
            run,
            record: Vec::new(),
        })
    }

    /// The unsharded run of a sharded stage refuses to run the shards' missing trials itself.
    fn refuse_sharded_gaps(&self, todo: &[usize]) -> Result<()> {
        let out = self.out;
        let Some(n) = crate::shard::sharded(out, STAGE, self.fp).filter(|_| !todo.is_empty())
        else {
            return Ok(());
        };
        let all = &self.trials;
        let missing: Vec<(usize, String)> = todo
            .iter()
            .map(|&i| (self.sources.unit_of(&all[i]), all[i].key()))
            .collect();
        Err(crate::shard::missing_error(
            out,
            STAGE,
            "trials",
            all.len(),
            &missing,
            n,
            &format!(
                "run those `navigate --shard K/{n}` again, or remove {} to run them here",
                crate::shard::record_path(out, STAGE).display()
            ),
        ))
    }

    /// The chosen trials whose recordings are missing or do not verify.
    fn recordings_to_make(&self, progress: &dyn Progress) -> Vec<Trial> {
        let rollouts = self.drive.navigation.record_rollouts;
        self.specs
            .iter()
            .map(|r| Trial {
                method: r.method.clone(),
                alpha: r.alpha,
                map_id: r.map,
                pair: r.pair,
            })
            // A recording is kept only when it matches its checksum sidecar and was made from
            // this trial.
            .filter(|t| {
                let path = recording_path(self.out, t);
                let tie = recording_tie(t, self.sources.fp_of(t), rollouts);
                match crate::storage::verify_sidecar(&path, tie) {
                    Ok(()) => false,
                    Err(e) => {
                        if path.exists() {
                            progress.note(&format!("redone: {e}; recording it again"));
                        }
                        true
                    }
                }
            })
            .collect()
    }

    /// Runs the trials to run, one per rayon task, each written as it finishes; a trial to
    /// record is traced and recorded as it runs (tracing only observes). Returns the new
    /// results by index and the physics steps they took.
    fn run_todo(
        &self,
        todo: &Todo,
        sets: &Sets,
        recorder: Option<&dyn TrialRecorder>,
        progress: &dyn Progress,
    ) -> Result<(Vec<(usize, TrialResult)>, u64)> {
        let (drive, n) = (&self.drive, self.drive.navigation);
        progress.begin("trials", todo.run.len() as u64);
        let fresh: Vec<(usize, TrialResult, u64)> = todo
            .run
            .par_iter()
            .map(|&i| -> Result<(usize, TrialResult, u64)> {
                let t = &self.trials[i];
                let record = todo.record.iter().position(|r| r == t);
                let trace = if record.is_some() {
                    n.record_rollouts
                } else {
                    0
                };
                crate::interrupt::check()?;
                let (r, traces) = run_trial(drive, &self.task(t, sets), trace);
                // An interrupted trial ended early: it is not written (a rerun runs it again).
                crate::interrupt::check()?;
                save_trial(&trial_path(self.out, t), &r, self.sources.fp_of(t))?;
                if let (Some(k), Some(rec)) = (record, recorder) {
                    let job = self.record_job(&todo.record[k], sets);
                    self.write_job(&job, &r, &traces, rec)?;
                }
                progress.advance("trials", 1);
                let steps = (r.duration_s as f64 / drive.sim.dt_s).round() as u64;
                Ok((i, r, steps))
            })
            .collect::<Result<_>>()?;
        progress.end("trials");
        let steps = fresh.iter().map(|f| f.2).sum();
        Ok((fresh.into_iter().map(|(i, r, _)| (i, r)).collect(), steps))
    }

    /// Recordings of chosen trials that were not run now: each trial again with tracing,
    /// checked against its stored result in `results` (a trial is deterministic), and written.
    fn record_trials(
        &self,
        not_run: &[&Trial],
        sets: &Sets,
        results: &[TrialResult],
        recorder: &dyn TrialRecorder,
    ) -> Result<()> {
        let n = self.drive.navigation;
        not_run
            .par_iter()
            .map(|t| -> Result<()> {
                let job = self.record_job(t, sets);
                crate::interrupt::check()?;
                let (r, traces) = run_trial(&self.drive, &job.task, n.record_rollouts);
                crate::interrupt::check()?;
                let stored = results.iter().find(|x| x.trial == **t);
                if stored.is_some_and(|s| s.end != r.end || s.log != r.log) {
                    return Err(Error::Internal(format!(
                        "trial {} gave a different result when run again for its recording",
                        t.key()
                    )));
                }
                self.write_job(&job, &r, &traces, recorder)
            })
            .collect()
    }

    /// Writes job `j`'s recording (at [`recording_path`]) from its trial's result and traces.
    fn write_job(
        &self,
        j: &RecordJob<'_>,
        r: &TrialResult,
        traces: &[PlanTrace],
        recorder: &dyn TrialRecorder,
    ) -> Result<()> {
        let rec = Recording {
            terrain: j.task.terrain,
            cmap: j.task.cmap,
            result: r,
            traces,
            goal_radius_m: self.drive.navigation.goal_radius_m,
            tie: j.tie,
        };
        recorder.record(&recording_path(self.out, j.task.trial), &rec)
    }
}

/// The trials' results in trial order: those loaded from disk, with the ones run now (by
/// index) in their empty places.
fn merged(
    mut loaded: Vec<Option<TrialResult>>,
    fresh: Vec<(usize, TrialResult)>,
) -> Vec<TrialResult> {
    for (i, r) in fresh {
        loaded[i] = Some(r);
    }
    loaded.into_iter().flatten().collect()
}

/// The trials of `all` already done in `out` (their files verify), None for the others; and a
/// note for each trial whose file exists but does not verify (it is run again).
fn finished_trials(
    out: &std::path::Path,
    all: &[Trial],
    src: &Sources,
) -> (Vec<Option<TrialResult>>, Vec<String>) {
    let checked: Vec<(Option<TrialResult>, Option<String>)> = all
        .par_iter()
        .map(|t| {
            let path = trial_path(out, t);
            match load_trial(&path, t, src.key_of(t), src.fp_of(t)) {
                Ok(r) => (Some(r), None),
                Err(e) => {
                    let note = path
                        .exists()
                        .then(|| format!("redone: {e}; running trial {} again", t.key()));
                    (None, note)
                }
            }
        })
        .collect();
    let notes = checked.iter().filter_map(|(_, n)| n.clone()).collect();
    (checked.into_iter().map(|(r, _)| r).collect(), notes)
}
