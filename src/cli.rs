//! The command line: parse, validate once, run a stage, report. Timing and progress bars live
//! here (the library never reads the clock).

use clap::{Args, Parser, Subcommand};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use crate::budget::Stage;
use crate::config::{Scenario, Split};
use crate::dataset::{self, GenerateSummary, Progress};
use crate::error::{Error, Result};
use crate::prior::ParamBins;
use crate::report::{self, Table};
use crate::shard::Shard;
use crate::sim::EndReason;
use crate::storage::CsvFile;

/// `pietra`: the PIETRA simulation-and-benchmark harness.
#[derive(Debug, Parser)]
#[command(name = "pietra", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Stage 1: rock maps, driving trials in the simulator, and the traversability dataset.
    Generate(GenerateArgs),
    /// Stage 2: the learning benchmark (runs `generate` first if the dataset is missing).
    Learn(StageArgs),
    /// Stage 3: closed-loop navigation on the test maps with MPPI (runs the earlier stages first
    /// where their outputs are missing).
    Navigate(StageArgs),
    /// The whole suite: generate -> learn -> navigate -> report, reusing finished work.
    Run(LearnArgs),
    /// Redraws every figure and table from the CSVs in the run folder alone.
    Report(LearnArgs),
    /// Writes <out>/export/: the dataset as .npz per split, the selected models as
    /// .safetensors with JSON sidecars, their test PMFs, a PyTorch module and a README.
    Export(LearnArgs),
}

#[derive(Debug, Args, Clone)]
struct LearnArgs {
    #[command(flatten)]
    common: Common,
}

#[derive(Debug, Args, Clone)]
struct StageArgs {
    #[command(flatten)]
    common: Common,
    /// Do only shard K of N of this stage's units (K/N, 1-based; or `slurm`: from
    /// SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT), writing no aggregate; a run without
    /// --shard then writes the tables.
    #[arg(long, value_name = "K/N|slurm")]
    shard: Option<String>,
}

#[derive(Debug, Args, Clone)]
struct Common {
    /// Scenario file describing the run.
    #[arg(long, default_value = "scenarios/quick.toml")]
    scenario: PathBuf,
    /// Output folder (default: results/<scenario name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Debug, Args, Clone)]
struct GenerateArgs {
    #[command(flatten)]
    common: Common,
    /// Also write a Rerun recording (.rrd) of terrain and trajectories to this file.
    #[arg(long)]
    rerun: Option<PathBuf>,
    /// Do only shard K of N of the maps (K/N, 1-based; or `slurm`), writing no index or
    /// report; a run without --shard then writes them.
    #[arg(long, value_name = "K/N|slurm")]
    shard: Option<String>,
}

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

/// The arguments parsed; an error is bad input, its first line.
fn parse_args<I, T>(args: I) -> Result<Cli>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    Cli::try_parse_from(args).map_err(|e| {
        let text = e.render().to_string();
        let first = text
            .lines()
            .next()
            .unwrap_or("")
            .trim_start_matches("error: ");
        Error::config("<arguments>", "arguments", first.to_string())
    })
}

/// `results/<scenario name>`: the run folder without `--out`.
fn default_out(sc: &Scenario) -> PathBuf {
    PathBuf::from("results").join(&sc.scenario.name)
}

impl Command {
    fn common(&self) -> &Common {
        match self {
            Command::Generate(a) => &a.common,
            Command::Learn(a) | Command::Navigate(a) => &a.common,
            Command::Run(a) | Command::Report(a) | Command::Export(a) => &a.common,
        }
    }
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
            match shard {
                Some(s) => run_generate_shard(&sc, &out, s, bars),
                None => run_generate(&sc, &out, a.rerun.as_deref(), bars),
            }
        }
        Command::Learn(a) => {
            let shard = parse_shard(a.shard.as_deref())?;
            let (sc, out, _lock) = setup(&a.common, Stage::Learn, shard)?;
            match shard {
                Some(s) => run_learn_shard(&sc, &out, s, bars),
                None => run_learn(&sc, &out, bars),
            }
        }
        Command::Navigate(a) => {
            let shard = parse_shard(a.shard.as_deref())?;
            let (sc, out, _lock) = setup(&a.common, Stage::Navigate, shard)?;
            match shard {
                Some(s) => run_navigate_shard(&sc, &out, s, bars),
                None => run_navigate(&sc, &out, bars),
            }
        }
        Command::Run(a) => {
            let (sc, out, _lock) = setup(&a.common, Stage::Run, None)?;
            run_suite(&sc, &out, bars)
        }
        Command::Report(a) => {
            let (sc, out, _lock) = setup(&a.common, Stage::Report, None)?;
            run_report(&sc, &out)
        }
        Command::Export(a) => {
            let (sc, out, _lock) = setup(&a.common, Stage::Report, None)?;
            let s = crate::export::export(&sc, &out)?;
            println!(
                "pietra export: scenario '{}' -> {}: dataset ({} / {} / {} samples in train / val / test .npz), models {}; see {}/README.md",
                sc.scenario.name,
                s.dir.display(),
                s.samples[0],
                s.samples[1],
                s.samples[2],
                if s.models.is_empty() {
                    "none (no learning/runs.csv: run `pietra learn` first to export them)"
                        .to_string()
                } else {
                    s.models.join(", ")
                },
                s.dir.display()
            );
            Ok(())
        }
    }
}

/// The most worker threads `--threads` accepts (documented in the README).
pub const MAX_THREADS: usize = 256;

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
        let shape = crate::bench::learning::feature_shape_of(&layout, sc.dataset.n_bins);
        crate::external::files::load_user_models(&sc, shape)?;
    }
    crate::budget::check(&sc, stage, &out)?;
    let lock = match shard {
        Some(s) => s.lock(&out, stage.name())?,
        None => crate::storage::RunLock::acquire(&out)?,
    };
    Ok((sc, out, lock))
}

/// Progress bars, one per phase; hidden when stderr is not a terminal. An observer, if any, is
/// told everything the bars are.
struct Bars<'a> {
    multi: MultiProgress,
    bars: Mutex<HashMap<String, ProgressBar>>,
    observer: Option<&'a dyn Progress>,
}

impl<'a> Bars<'a> {
    fn new(observer: Option<&'a dyn Progress>) -> Bars<'a> {
        let target = if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        Bars {
            multi: MultiProgress::with_draw_target(target),
            bars: Mutex::new(HashMap::new()),
            observer,
        }
    }
}

impl Progress for Bars<'_> {
    fn begin(&self, phase: &str, total: u64) {
        if let Some(o) = self.observer {
            o.begin(phase, total);
        }
        let b = self.multi.add(ProgressBar::new(total));
        let style = ProgressStyle::with_template(
            "{prefix:>8} [{bar:36}] {pos}/{len} {elapsed_precise} ETA {eta}",
        )
        .map(|s| s.progress_chars("=> "));
        if let Ok(s) = style {
            b.set_style(s);
        }
        b.set_prefix(phase.to_string());
        self.bars
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .insert(phase.to_string(), b);
    }
    fn advance(&self, phase: &str, n: u64) {
        if let Some(o) = self.observer {
            o.advance(phase, n);
        }
        if let Some(b) = self
            .bars
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(phase)
        {
            b.inc(n);
        }
    }
    fn note(&self, msg: &str) {
        if let Some(o) = self.observer {
            o.note(msg);
        }
        let _ = self.multi.println(format!("note: {msg}"));
        if self.multi.is_hidden() {
            eprintln!("note: {msg}");
        }
    }
    fn end(&self, phase: &str) {
        if let Some(o) = self.observer {
            o.end(phase);
        }
        if let Some(b) = self
            .bars
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .remove(phase)
        {
            b.finish_and_clear();
        }
    }
}

/// Replaces the rows of `stage` in `<out>/timings.csv`, keeping the other stages' rows. The
/// `total` row also carries the process's peak resident memory so far (`peak_rss_mb`, Linux's
/// VmHWM; `nan` elsewhere) and the stage's budget estimate at the thread count in use
/// (`estimated_mb`, see `budget`), so every run measures the estimate.
fn write_timings(
    out: &Path,
    stage: &str,
    rows: &[(&str, f64, String)],
    estimate: crate::budget::Need,
) -> Result<()> {
    let path = out.join("timings.csv");
    let header = [
        "stage",
        "what",
        "wall_s",
        "note",
        "peak_rss_mb",
        "estimated_mb",
    ];
    let mut t = Table::new(&header);
    if let Ok(mut r) = csv::Reader::from_path(&path) {
        for rec in r.records().flatten() {
            if (rec.len() == 4 || rec.len() == header.len()) && &rec[0] != stage {
                let mut row: Vec<String> = rec.iter().map(|s| s.to_string()).collect();
                row.resize(header.len(), String::new());
                t.row(row);
            }
        }
    }
    let mb = |b: f64| format!("{:.1}", b / 1e6);
    for (what, s, note) in rows {
        let (peak, est) = match *what {
            "total" => (mb(peak_rss_bytes()), mb(estimate.memory)),
            _ => (String::new(), String::new()),
        };
        t.row(vec![
            stage.to_string(),
            what.to_string(),
            format!("{s:.3}"),
            note.clone(),
            peak,
            est,
        ]);
    }
    t.write(&path)
}

/// This process's peak resident memory so far (Linux: VmHWM of /proc/self/status), NaN where
/// the system does not say.
fn peak_rss_bytes() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
            let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kb * 1024.0)
        })
        .unwrap_or(f64::NAN)
}

fn run_generate(sc: &Scenario, out: &Path, rerun: Option<&Path>, bars: &Bars) -> Result<()> {
    let t0 = Instant::now();
    let summary: GenerateSummary = dataset::generate(sc, out, bars)?;
    let t_sim = t0.elapsed().as_secs_f64();
    let bins = ParamBins::from_config(&sc.dataset);
    let rep = report::write_dataset_report(out, &summary.dataset, &bins)?;
    if let Some(cal) = &summary.dataset.calibration {
        report::prior_report::write_calibration(&out.join("arena"), cal)?;
    }
    let rerun_file = rerun
        .map(Path::to_path_buf)
        .or_else(|| sc.rerun.file.as_ref().map(|f| out.join(f)));
    if let Some(path) = &rerun_file {
        record_generate(sc, out, &summary.dataset, path)?;
    }
    let wall = t0.elapsed().as_secs_f64();
    let steps_per_s = if t_sim > 0.0 {
        summary.physics_steps as f64 / t_sim
    } else {
        0.0
    };
    write_timings(
        out,
        "generate",
        &[
            (
                "maps_and_trials",
                t_sim,
                format!(
                    "{} trials run, {} physics steps, {:.0} steps/s on {} threads",
                    summary.trials_run,
                    summary.physics_steps,
                    steps_per_s,
                    rayon::current_num_threads()
                ),
            ),
            ("total", wall, String::new()),
        ],
        crate::budget::generate(sc, rayon::current_num_threads()),
    )?;
    print_generate(
        sc,
        out,
        &summary,
        &rep,
        wall,
        steps_per_s,
        rerun_file.as_deref(),
    );
    Ok(())
}

/// The ID threshold recorded in `<out>/dataset/summary.csv`.
fn tau_from_summary(out: &Path) -> Result<f64> {
    let summary = CsvFile::read(&out.join("dataset/summary.csv"))?;
    let col = summary.col("tau_unevenness_m")?;
    let row = summary
        .rows
        .first()
        .ok_or_else(|| Error::bad_input(&summary.path, "no rows"))?;
    summary.num(&row[col])
}

fn run_report(sc: &Scenario, out: &Path) -> Result<()> {
    // Every CSV is checked before anything is redrawn.
    let imported = sc.import.is_some();
    if !imported
        && (out.join("dataset/unevenness_hist.csv").exists()
            || out.join("learning/runs.csv").exists())
    {
        report::validate::dataset_csvs(sc, &out.join("dataset"))?;
    }
    // The calibration drive before the learning tables (the prior's fit counts its rows).
    let calibrated = sc.arena.is_some() && out.join("arena/vehicle_calibration.csv").exists();
    if calibrated {
        report::validate::calibration_csvs(sc, &out.join("arena"))?;
    }
    if out.join("learning/runs.csv").exists() {
        let dir = out.join("learning");
        report::validate::runs_csv(sc, &dir)?;
        report::validate::priors_csv(sc, &dir)?;
        report::validate::external_csv(sc, &dir)?;
        report::validate::binned_csv(sc, &dir)?;
    }
    if out.join("navigation/trials.csv").exists() {
        report::validate::trials_csv(sc, &out.join("navigation"))?;
    }
    if out.join("arena/trials.csv").exists() {
        report::validate::arena_trials_csv(sc, &out.join("arena"))?;
    }
    report::validate::timings_csv(out)?;
    let mut done = Vec::new();
    if out.join("dataset/unevenness_hist.csv").exists() {
        let tau = tau_from_summary(out)?;
        report::unevenness_figure_from_csv(&out.join("dataset"), tau)?;
        done.push("dataset/unevenness.png");
    }
    if out.join("learning/runs.csv").exists() {
        let tau = if imported {
            dataset::load_imported(sc)?.index.tau_unevenness_m
        } else {
            tau_from_summary(out)?
        };
        report::tables_from_csv(&out.join("learning"), sc.dataset.n_bins)?;
        report::evidence_from_csv(&out.join("learning"), sc.dataset.n_bins)?;
        report::binned_figure_from_csv(&out.join("learning"), tau)?;
        if sc.prior.fitted() {
            report::prior_report::prior_fit_figure_from_csv(&out.join("learning"))?;
            done.push("learning/prior_fit.png");
        }
        done.extend([
            "learning/evidence.csv",
            "learning/table1.csv",
            "learning/table1.md",
            "learning/table2.csv",
            "learning/table2.md",
            "learning/binned.png",
        ]);
    }
    if out.join("navigation/trials.csv").exists() {
        report::summary_from_csv(&out.join("navigation"), &sc.known_nav_methods())?;
        done.extend(["navigation/summary.csv", "navigation/navigation.png"]);
    }
    if calibrated {
        report::prior_report::calibration_figure_from_csv(&out.join("arena"))?;
        done.push("arena/vehicle_calibration.png");
    }
    if out.join("arena/trials.csv").exists() {
        report::arena_report::summary_from_csv(&out.join("arena"), &sc.known_nav_methods())?;
        done.extend(["arena/summary.csv", "arena/arena.png"]);
    }
    if done.is_empty() {
        return Err(Error::bad_input(
            out,
            "nothing to report: no dataset/unevenness_hist.csv, learning/runs.csv or navigation/trials.csv (run `pietra run` first)",
        ));
    }
    report::results_page::write_results_page(sc, out, &machine())?;
    done.push("results.md");
    println!(
        "pietra report: redrew from the CSVs in {}: {}",
        out.display(),
        done.join(", ")
    );
    Ok(())
}

/// The machine a run ran on, for `results.md`: the CPU model (Linux's /proc/cpuinfo) and the
/// logical CPUs.
fn machine() -> report::results_page::Machine {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "an unknown CPU".into());
    report::results_page::Machine {
        cpu,
        cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
    }
}

/// The whole suite on `sc`: every stage, each reusing what is finished, then the report.
fn run_suite(sc: &Scenario, out: &Path, bars: &Bars) -> Result<()> {
    let t0 = Instant::now();
    run_generate(sc, out, None, bars)?;
    // Fail on impossible start-goal pairs now, not after the trainings.
    let d = ensure_dataset(sc, out, bars)?;
    crate::bench::navigation::maps_and_pairs(sc, out, &d)?;
    drop(d);
    run_learn(sc, out, bars)?;
    run_navigate(sc, out, bars)?;
    run_report(sc, out)?;
    let wall = t0.elapsed().as_secs_f64();
    write_timings(
        out,
        "run",
        &[("total", wall, "generate + learn + navigate + report".into())],
        crate::budget::need(sc, Stage::Run, rayon::current_num_threads()),
    )?;
    // Again, now that timings.csv has the whole suite's time.
    report::results_page::write_results_page(sc, out, &machine())?;
    println!("suite '{}' done in {wall:.1} s:", sc.scenario.name);
    println!(
        "  tables   {0}/learning/table1.md, {0}/learning/table2.md, {0}/navigation/summary.csv",
        out.display()
    );
    println!(
        "  figures  {0}/dataset/unevenness.png, {0}/learning/binned.png, {0}/navigation/navigation.png",
        out.display()
    );
    println!("  Rerun    {}/navigation/recordings/*.rrd", out.display());
    if sc.arena.is_some() {
        println!(
            "  arena    {0}/arena/trials.csv, {0}/arena/summary.csv, {0}/arena/arena.png",
            out.display()
        );
    }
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

/// The dataset of `sc` in `out`, verified (index checksum, every samples file against it, the
/// report's CSVs present); made or repaired first by `generate` (which reuses every map that
/// verifies and redoes the others) when anything is missing, damaged or of other settings.
fn ensure_dataset(sc: &Scenario, out: &Path, bars: &Bars) -> Result<dataset::Dataset> {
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
    run_generate(sc, out, None, bars)?;
    dataset::Dataset::load(out, Some(fp))
}

fn run_learn(sc: &Scenario, out: &Path, bars: &Bars) -> Result<()> {
    let d = if sc.import.is_some() {
        dataset::load_imported(sc)?
    } else {
        ensure_dataset(sc, out, bars)?
    };
    let t0 = Instant::now();
    let o = crate::bench::learning::learn(sc, out, &d, bars, None)?;
    let t_train = t0.elapsed().as_secs_f64();
    let summary = report::write_learning_report(out, &o)?;
    crate::shard::finish(out, crate::bench::learning::STAGE)?;
    let wall = t0.elapsed().as_secs_f64();
    write_timings(
        out,
        "learn",
        &[
            (
                "trainings",
                t_train,
                format!(
                    "{} trained, {} reused, on {} threads",
                    o.trained,
                    o.runs.len() - o.trained,
                    rayon::current_num_threads()
                ),
            ),
            ("total", wall, String::new()),
        ],
        crate::budget::learn(sc, rayon::current_num_threads()),
    )?;
    println!(
        "pietra learn: scenario '{}' -> {}/learning",
        sc.scenario.name,
        out.display()
    );
    println!(
        "  {} trainings ({} run now, {} reused); wall {:.1} s",
        o.runs.len(),
        o.trained,
        o.runs.len() - o.trained,
        wall
    );
    println!("  test EMD2 of the selected point per method (mean +- std over seeds):");
    print!("{summary}");
    println!(
        "  wrote runs.csv, table1.csv/.md, table2.csv/.md, binned.csv, binned.png, auroc.csv, calibration.csv, runs/, models/"
    );
    Ok(())
}

/// Whether the learning stage's outputs for `sc` are all there (every run and model file of the
/// current settings, and a `runs.csv` of exactly the current trainings): if not, `navigate`
/// runs `learn` first (which reuses finished trainings).
fn learning_done(sc: &Scenario, out: &Path, d: &dataset::Dataset) -> bool {
    use crate::bench::learning::{fingerprint, job_fingerprint, jobs, model_file, run_key};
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
fn recorder() -> Option<&'static dyn crate::bench::navigation::TrialRecorder> {
    #[cfg(feature = "rerun")]
    return Some(&report::rerun::NavigationRecorder);
    #[cfg(not(feature = "rerun"))]
    None
}

fn run_navigate(sc: &Scenario, out: &Path, bars: &Bars) -> Result<()> {
    let d = ensure_dataset(sc, out, bars)?;
    crate::bench::navigation::maps_and_pairs(sc, out, &d)?;
    let needs_models = sc.navigation.methods.iter().any(|m| {
        crate::bench::navigation::nav_method(m)
            .is_some_and(|(s, _)| matches!(s, crate::bench::navigation::Source::Model(_)))
    });
    if needs_models && !learning_done(sc, out, &d) {
        run_learn(sc, out, bars)?;
    }
    let t0 = Instant::now();
    let o = crate::bench::navigation::navigate(sc, out, &d, bars, None, recorder())?;
    let t_trials = t0.elapsed().as_secs_f64();
    let summary = report::write_navigation_report(out, &o)?;
    let wall = t0.elapsed().as_secs_f64();
    write_timings(
        out,
        "navigate",
        &[
            (
                "maps_and_trials",
                t_trials,
                format!(
                    "{} CVaR map sets built, {} trials run, {} reused, {} physics steps, {} recordings, on {} threads",
                    o.maps_built,
                    o.ran,
                    o.results.len() - o.ran,
                    o.physics_steps,
                    o.recordings.len(),
                    rayon::current_num_threads()
                ),
            ),
            ("total", wall, String::new()),
        ],
        crate::budget::navigate(sc, rayon::current_num_threads()),
    )?;
    println!(
        "pietra navigate: scenario '{}' -> {}/navigation",
        sc.scenario.name,
        out.display()
    );
    println!(
        "  {} trials ({} run now, {} reused), {} CVaR map sets built; wall {:.1} s",
        o.results.len(),
        o.ran,
        o.results.len() - o.ran,
        o.maps_built,
        wall
    );
    print!("{summary}");
    if sc.arena.is_some() {
        let arena = report::arena_report::write_arena_report(sc, out, &o.results)?;
        println!(
            "  arena (the paper's hardware experiment), {}/arena:",
            out.display()
        );
        print!("{arena}");
    }
    crate::shard::finish(out, crate::bench::navigation::STAGE)?;
    for r in &o.recordings {
        println!("  Rerun recording: {}", r.display());
    }
    println!(
        "  wrote trials.csv, summary.csv, navigation.png, cvar_maps.csv, logs/, trials/, cvar_maps/"
    );
    Ok(())
}

/// Shard `shard` of `generate`: its maps' units, no index and no report.
fn run_generate_shard(sc: &Scenario, out: &Path, shard: Shard, bars: &Bars) -> Result<()> {
    let t0 = Instant::now();
    let s = dataset::generate_shard(sc, out, bars, shard)?;
    println!(
        "pietra generate --shard {shard}: scenario '{}' -> {}: maps {:?}; {} made, {} trials run, {} physics steps; wall {:.1} s",
        sc.scenario.name,
        out.display(),
        s.maps,
        s.maps_made,
        s.trials_run,
        s.physics_steps,
        t0.elapsed().as_secs_f64()
    );
    println!(
        "  no index or report written: run `pietra generate` without --shard once every shard is done"
    );
    Ok(())
}

/// The dataset a shard of a later stage works from: complete, or an error naming what is
/// missing (the generate shards' maps, or the unsharded run that writes the index); never made
/// here.
fn shard_dataset(sc: &Scenario, out: &Path, shard: Shard, stage: &str) -> Result<dataset::Dataset> {
    if sc.import.is_some() {
        return dataset::load_imported(sc);
    }
    let fp = sc.data_fingerprint();
    match dataset::Dataset::load(out, Some(fp)) {
        Ok(d) => Ok(d),
        Err(e) => {
            let missing = dataset::missing_maps(sc, out);
            let n = crate::shard::record(out, dataset::GENERATE_STAGE).and_then(|r| r.shards);
            Err(match (missing.is_empty(), n) {
                (false, Some(n)) => crate::shard::missing_error(
                    out,
                    &format!("{stage} --shard {shard} needs generate's maps"),
                    "maps",
                    sc.n_maps(),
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
                            "{stage} --shard {shard}: the folder's maps were made by other settings ({} of {} do not match this scenario): use another --out, or run `pietra generate` to make them again",
                            missing.len(),
                            sc.n_maps()
                        ),
                    )
                }
                (false, None) => Error::bad_input(
                    out,
                    format!(
                        "{stage} --shard {shard}: the dataset is not made ({} of {} maps missing): run `pietra generate` (or its shards, then without --shard) first",
                        missing.len(),
                        sc.n_maps()
                    ),
                ),
                (true, _) => Error::bad_input(
                    out,
                    format!(
                        "{stage} --shard {shard}: every map is done but the dataset index is not ({e}): run `pietra generate` without --shard to write it"
                    ),
                ),
            })
        }
    }
}

/// Shard `shard` of `learn`: its trainings, no tables.
fn run_learn_shard(sc: &Scenario, out: &Path, shard: Shard, bars: &Bars) -> Result<()> {
    let d = shard_dataset(sc, out, shard, "learn")?;
    let t0 = Instant::now();
    let o = crate::bench::learning::learn(sc, out, &d, bars, Some(shard))?;
    println!(
        "pietra learn --shard {shard}: scenario '{}' -> {}/learning: {} trainings ({} run now, {} reused); wall {:.1} s",
        sc.scenario.name,
        out.display(),
        o.runs.len(),
        o.trained,
        o.runs.len() - o.trained,
        t0.elapsed().as_secs_f64()
    );
    println!("  no tables written: run `pietra learn` without --shard once every shard is done");
    Ok(())
}

/// Shard `shard` of `navigate`: its CVaR-map sets and their trials, no tables or recordings.
fn run_navigate_shard(sc: &Scenario, out: &Path, shard: Shard, bars: &Bars) -> Result<()> {
    let d = shard_dataset(sc, out, shard, "navigate")?;
    crate::bench::navigation::maps_and_pairs(sc, out, &d)?;
    let needs_models = sc.navigation.methods.iter().any(|m| {
        crate::bench::navigation::nav_method(m)
            .is_some_and(|(s, _)| matches!(s, crate::bench::navigation::Source::Model(_)))
    });
    if needs_models && !learning_done(sc, out, &d) {
        let missing = crate::bench::learning::missing_trainings(sc, out, &d)?;
        let stage = format!("navigate --shard {shard} needs learn's trainings");
        let n = crate::shard::record(out, crate::bench::learning::STAGE).and_then(|r| r.shards);
        return Err(match (missing.is_empty(), n) {
            (false, Some(n)) => crate::shard::missing_error(
                out,
                &stage,
                "trainings",
                crate::bench::learning::jobs(&sc.learning).len(),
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
        });
    }
    let t0 = Instant::now();
    // A shard makes no recordings (the unsharded run does).
    let o = crate::bench::navigation::navigate(sc, out, &d, bars, Some(shard), None)?;
    println!(
        "pietra navigate --shard {shard}: scenario '{}' -> {}/navigation: {} trials ({} run now, {} reused), {} CVaR map sets built; wall {:.1} s",
        sc.scenario.name,
        out.display(),
        o.results.len(),
        o.ran,
        o.results.len() - o.ran,
        o.maps_built,
        t0.elapsed().as_secs_f64()
    );
    println!(
        "  no tables or recordings written: run `pietra navigate` without --shard once every shard is done"
    );
    Ok(())
}

#[cfg(feature = "rerun")]
fn record_generate(sc: &Scenario, out: &Path, d: &dataset::Dataset, path: &Path) -> Result<()> {
    let maps: Vec<usize> = if sc.rerun.maps.is_empty() {
        Split::ALL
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
fn record_generate(_sc: &Scenario, _out: &Path, _d: &dataset::Dataset, path: &Path) -> Result<()> {
    Err(Error::bad_input(
        path,
        "this build has no Rerun support (built without the `rerun` feature)",
    ))
}

fn print_generate(
    sc: &Scenario,
    out: &Path,
    s: &GenerateSummary,
    rep: &report::DatasetReport,
    wall: f64,
    steps_per_s: f64,
    rerun: Option<&Path>,
) {
    let d = &s.dataset;
    println!(
        "pietra generate: scenario '{}' -> {}",
        sc.scenario.name,
        out.display()
    );
    println!(
        "  maps made {} / reused {}; trials run {} ({} maps), {} physics steps at {:.0} steps/s; wall {:.1} s",
        s.maps_made,
        d.index.splits.len() - s.maps_made,
        s.trials_run,
        s.maps_simulated,
        s.physics_steps,
        steps_per_s,
        wall
    );
    println!(
        "  ID threshold tau = {:.4} m (p{} of training unevenness)",
        d.index.tau_unevenness_m, d.index.id_percentile
    );
    println!(
        "  {:<6} {:>5} {:>8} {:>8} {:>8} {:>8} {:>6}",
        "split", "maps", "episodes", "samples", "ID", "OOD", "OOD%"
    );
    for r in &rep.splits {
        let pct = if r.n_samples > 0 {
            100.0 * r.n_ood as f64 / r.n_samples as f64
        } else {
            f64::NAN
        };
        println!(
            "  {:<6} {:>5} {:>8} {:>8} {:>8} {:>8} {:>6.1}",
            r.split.name(),
            r.n_maps,
            r.n_episodes,
            r.n_samples,
            r.n_id,
            r.n_ood,
            pct
        );
    }
    print!("  endings:");
    for sp in Split::ALL {
        let parts: Vec<String> = EndReason::ALL
            .iter()
            .filter_map(|e| {
                rep.endings
                    .get(&(sp, *e))
                    .map(|c| format!("{} {c}", e.name()))
            })
            .collect();
        if !parts.is_empty() {
            print!("  {}: {}", sp.name(), parts.join(", "));
        }
    }
    println!();
    println!("  targets (mean / p05 / p50 / p95):");
    for row in rep.targets.rows() {
        println!(
            "    {:<22} {:<5} n={:<7} {} / {} / {} / {}",
            row[0], row[1], row[2], row[3], row[6], row[8], row[10]
        );
    }
    println!(
        "  wrote {0}/dataset/ (summary.csv, episodes.csv, endings.csv, targets.csv, target_bins.csv, unevenness.png, index.json, map_*.bin), {0}/maps/, {0}/trajectories/, {0}/timings.csv",
        out.display()
    );
    if let Some(p) = rerun {
        println!("  Rerun recording: {}", p.display());
    }
}
