//! What each stage prints when it is done: where it wrote, what it did, the headline numbers.

use std::path::Path;

use crate::config::{Scenario, Split};
use crate::dataset::{Dataset, GenerateSummary};
use crate::learn::LearnOutcome;
use crate::navigate::NavOutcome;
use crate::report;
use crate::shard::Shard;
use crate::sim::EndReason;

/// `generate`'s summary: maps and trials, the ID threshold, the splits, the endings and the
/// targets.
pub(super) fn generate(
    sc: &Scenario,
    out: &Path,
    (s, d): (&GenerateSummary, &Dataset),
    rep: &report::DatasetReport,
    (wall, steps_per_s): (f64, f64),
    rerun: Option<&Path>,
) {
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

/// A shard's one line: what it did, and that the unsharded run writes the aggregates.
pub(super) fn shard_done(
    stage: &str,
    shard: Shard,
    sc: &Scenario,
    out: &Path,
    did: &str,
    wall: f64,
) {
    println!(
        "pietra {stage} --shard {shard}: scenario '{}' -> {}{did}; wall {wall:.1} s",
        sc.scenario.name,
        out.display(),
    );
    let what = match stage {
        "generate" => "no index or report",
        "learn" => "no tables",
        _ => "no tables or recordings",
    };
    println!("  {what} written: run `pietra {stage}` without --shard once every shard is done");
}

/// What a generate shard did.
pub(super) fn maps_done(s: &GenerateSummary) -> String {
    format!(
        ": maps {:?}; {} made, {} trials run, {} physics steps",
        s.maps, s.maps_made, s.trials_run, s.physics_steps
    )
}

/// What a learn shard did.
pub(super) fn trainings_done(o: &LearnOutcome) -> String {
    format!(
        "/learning: {} trainings ({} run now, {} reused)",
        o.runs.len(),
        o.trained,
        o.runs.len() - o.trained
    )
}

/// What a navigate shard did.
pub(super) fn trials_done(o: &NavOutcome) -> String {
    format!(
        "/navigation: {} trials ({} run now, {} reused), {} CVaR map sets built",
        o.results.len(),
        o.ran,
        o.results.len() - o.ran,
        o.maps_built
    )
}

/// `learn`'s summary: the trainings and the selected points' test errors.
pub(super) fn learn(sc: &Scenario, out: &Path, o: &LearnOutcome, summary: &str, wall: f64) {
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
}

/// `navigate`'s summary: the trials and the success table.
pub(super) fn navigate(sc: &Scenario, out: &Path, o: &NavOutcome, summary: &str, wall: f64) {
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
}

/// The end of `navigate`'s summary: the recordings and the files written.
pub(super) fn navigate_files(o: &NavOutcome) {
    for r in &o.recordings {
        println!("  Rerun recording: {}", r.display());
    }
    println!(
        "  wrote trials.csv, summary.csv, paired.csv, headroom.csv, navigation.png, cvar_maps.csv, logs/, trials/, cvar_maps/, oracle/"
    );
}

/// `run`'s closing lines: where the tables, figures and recordings are.
pub(super) fn suite(sc: &Scenario, out: &Path, wall: f64) {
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
}

/// `export`'s summary: the folder, the splits' sizes and the models.
pub(super) fn export(sc: &Scenario, s: &crate::export::ExportSummary) {
    println!(
        "pietra export: scenario '{}' -> {}: dataset ({} / {} / {} samples in train / val / test .npz), models {}; see {}/README.md",
        sc.scenario.name,
        s.dir.display(),
        s.samples[0],
        s.samples[1],
        s.samples[2],
        if s.models.is_empty() {
            "none (no learning/runs.csv: run `pietra learn` first to export them)".to_string()
        } else {
            s.models.join(", ")
        },
        s.dir.display()
    );
}
