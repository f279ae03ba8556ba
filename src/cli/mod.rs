//! The command line: parse, validate once, run a stage, report. Split the way its concerns
//! are: `args` (the clap definitions), this file (dispatch: the checks before a stage and the
//! thread pool), `stages` (one run path per stage, sharded or not), `report`, `print`,
//! `progress` (the bars) and `timings` (the only place besides the bars that reads the clock).

mod args;
mod print;
mod progress;
mod report;
mod stages;
mod timings;

pub use args::Cli;

use clap::Parser;
use std::path::PathBuf;

use crate::budget::Stage;
use crate::config::Scenario;
use crate::dataset::Progress;
use crate::error::{Error, Result};
use crate::shard::Shard;
use args::{Command, Common, default_out, parse_args};
use progress::Bars;
use stages::{run_generate, run_learn, run_navigate, run_suite};

/// Runs the command the arguments name (`args[0]` is the program's name), exactly as the
/// `pietra` executable does but returning its error instead of printing it: what the Python
/// package's `pietra.run` calls. A bad argument is bad input (exit code 2). `observer`, if
/// any, is told every phase's progress as the progress bars are.
pub fn run_args<I, T>(args: I, observer: Option<&dyn Progress>) -> Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    run(parse_args(args)?, observer)
}

/// The run folder the arguments name: `--out`, else `results/<scenario name>` (the scenario is
/// loaded for its name); None for a command without one.
pub fn out_of_args<I, T>(args: I) -> Result<Option<PathBuf>>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = parse_args(args)?;
    let Some(c) = cli.command.as_ref().map(Command::common) else {
        return Ok(None);
    };
    Ok(Some(match &c.out {
        Some(o) => o.clone(),
        None => default_out(&Scenario::load(&c.scenario)?),
    }))
}

/// Parses the arguments, runs the command, prints errors; returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    match run(cli, None) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}

/// The most worker threads `--threads` accepts (documented in the README).
pub const MAX_THREADS: usize = 256;

/// Runs the command on `--threads` workers: a pool of its own, so every call honours its
/// count (and `timings.csv` records it), else the global pool (all cores).
fn run(cli: Cli, observer: Option<&dyn Progress>) -> Result<()> {
    let threads = cli.command.as_ref().and_then(|c| c.common().threads);
    let bars = Bars::new(observer);
    let Some(n) = threads else {
        return dispatch(cli, &bars);
    };
    if n == 0 || n > MAX_THREADS {
        return Err(Error::config(
            "<arguments>",
            "--threads",
            format!("must be between 1 and {MAX_THREADS}, got {n}"),
        ));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| Error::Internal(format!("cannot start {n} worker threads: {e}")))?;
    pool.install(|| dispatch(cli, &bars))
}

/// The command, after the checks that come before any stage ([`setup`]).
fn dispatch(cli: Cli, bars: &Bars) -> Result<()> {
    // No subcommand: the default suite, every stage that exists so far, on quick.toml.
    let Some(cmd) = cli.command else {
        let common = Common {
            scenario: "scenarios/quick.toml".into(),
            out: None,
            threads: None,
        };
        let (sc, out, _lock) = setup(&common, Stage::Run, None)?;
        return run_suite(&sc, &out, bars);
    };
    match cmd {
        Command::Generate(a) => {
            if let Some(r) = a.rerun.as_ref().filter(|r| r.is_dir()) {
                return Err(Error::bad_input(
                    r,
                    "--rerun names a folder; give the .rrd file to write",
                ));
            }
            let shard = parse_shard(a.shard.as_deref())?;
            if shard.is_some() && a.rerun.is_some() {
                return Err(Error::config(
                    "<arguments>",
                    "--rerun",
                    "a recording draws every map: give it to the run without --shard",
                ));
            }
            let (sc, out, _lock) = setup(&a.common, Stage::Generate, shard)?;
            run_generate(&sc, &out, shard, a.rerun.as_deref(), bars)
        }
        Command::Learn(a) => {
            let shard = parse_shard(a.shard.as_deref())?;
            let (sc, out, _lock) = setup(&a.common, Stage::Learn, shard)?;
            run_learn(&sc, &out, shard, bars)
        }
        Command::Navigate(a) => {
            let shard = parse_shard(a.shard.as_deref())?;
            let (sc, out, _lock) = setup(&a.common, Stage::Navigate, shard)?;
            run_navigate(&sc, &out, shard, bars)
        }
        Command::Run(a) => {
            let (sc, out, _lock) = setup(&a.common, Stage::Run, None)?;
            run_suite(&sc, &out, bars)
        }
        Command::Report(a) => {
            let (sc, out, _lock) = setup(&a.common, Stage::Report, None)?;
            report::run_report(&sc, &out)
        }
        Command::Export(a) => {
            let (sc, out, _lock) = setup(&a.common, Stage::Report, None)?;
            let s = crate::export::export(&sc, &out)?;
            print::export(&sc, &s);
            Ok(())
        }
    }
}

/// `--shard`, checked (exit 2 naming the flag on a bad value).
fn parse_shard(v: Option<&str>) -> Result<Option<Shard>> {
    v.map(Shard::parse).transpose()
}

/// Validates the arguments and the scenario, checks that the stage fits the machine, and locks
/// the run folder (a shard shares it with the stage's other shards); nothing is written before
/// all of that has passed.
fn setup(
    c: &Common,
    stage: Stage,
    shard: Option<Shard>,
) -> Result<(Scenario, PathBuf, crate::storage::RunLock)> {
    let sc = Scenario::load(&c.scenario)?;
    if sc.import.is_some() && matches!(stage, Stage::Generate | Stage::Navigate | Stage::Run) {
        return Err(Error::config(
            sc.source.display().to_string(),
            "import",
            format!(
                "this scenario trains on an imported dataset: `pietra {}` needs the simulator; use `pietra learn`, `report` or `export`",
                stage.name()
            ),
        ));
    }
    let out = c.out.clone().unwrap_or_else(|| default_out(&sc));
    if out.exists() && !out.is_dir() {
        return Err(Error::bad_input(&out, "--out exists and is not a folder"));
    }
    if matches!(stage, Stage::Navigate | Stage::Run) {
        sc.check_navigation_models()?;
    }
    if matches!(stage, Stage::Learn | Stage::Navigate | Stage::Run) && sc.import.is_none() {
        // The user models' files are checked, and run on a synthetic batch, before minutes of
        // simulation and training, not after.
        let layout = crate::dataset::FeatureLayout::new(&sc.dataset, &sc.vehicle);
        let shape = crate::learn::feature_shape_of(&layout, sc.dataset.n_bins);
        crate::user_models::files::load_user_models(&sc, shape)?;
    }
    crate::budget::check(&sc, stage, &out)?;
    let lock = match shard {
        Some(s) => s.lock(&out, stage.name())?,
        None => crate::storage::RunLock::acquire(&out)?,
    };
    Ok((sc, out, lock))
}
