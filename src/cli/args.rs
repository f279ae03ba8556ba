//! The command line's definitions (clap): the commands, their flags, and how an argument list
//! is parsed into them.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

use crate::config::Scenario;
use crate::error::{Error, Result};

/// `pietra`: the PIETRA simulation-and-benchmark harness.
#[derive(Debug, Parser)]
#[command(name = "pietra", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub(super) command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub(super) enum Command {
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
pub(super) struct LearnArgs {
    #[command(flatten)]
    pub(super) common: Common,
}

#[derive(Debug, Args, Clone)]
pub(super) struct StageArgs {
    #[command(flatten)]
    pub(super) common: Common,
    /// Do only shard K of N of this stage's units (K/N, 1-based; or `slurm`: from
    /// SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT), writing no aggregate; a run without
    /// --shard then writes the tables.
    #[arg(long, value_name = "K/N|slurm")]
    pub(super) shard: Option<String>,
}

#[derive(Debug, Args, Clone)]
pub(super) struct Common {
    /// Scenario file describing the run.
    #[arg(long, default_value = "scenarios/quick.toml")]
    pub(super) scenario: PathBuf,
    /// Output folder (default: results/<scenario name>).
    #[arg(long)]
    pub(super) out: Option<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub(super) threads: Option<usize>,
}

#[derive(Debug, Args, Clone)]
pub(super) struct GenerateArgs {
    #[command(flatten)]
    pub(super) common: Common,
    /// Also write a Rerun recording (.rrd) of terrain and trajectories to this file.
    #[arg(long)]
    pub(super) rerun: Option<PathBuf>,
    /// Do only shard K of N of the maps (K/N, 1-based; or `slurm`), writing no index or
    /// report; a run without --shard then writes them.
    #[arg(long, value_name = "K/N|slurm")]
    pub(super) shard: Option<String>,
}

impl Command {
    /// The flags every command has.
    pub(super) fn common(&self) -> &Common {
        match self {
            Command::Generate(a) => &a.common,
            Command::Learn(a) | Command::Navigate(a) => &a.common,
            Command::Run(a) | Command::Report(a) | Command::Export(a) => &a.common,
        }
    }
}

/// The arguments parsed; an error is bad input, its first line.
pub(super) fn parse_args<I, T>(args: I) -> Result<Cli>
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
pub(super) fn default_out(sc: &Scenario) -> PathBuf {
    PathBuf::from("results").join(&sc.scenario.name)
}
