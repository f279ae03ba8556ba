//! `results.md` in the run folder: the headline tables of a run, written by `pietra report` from
//! the run's CSVs alone (dataset summary, the physics prior and its fit, Tables 1 and 2, the
//! navigation summary with its Verti-Bench difficulties, the arena summary) and, in its last section, where they came from (the
//! build's commit, the machine, the stages' wall times). Everything above that section is a
//! function of the CSVs; the committed `docs/results/*.md` pages are such files.

use std::fmt::Write as _;
use std::path::Path;

use crate::config::Scenario;
use crate::error::Result;
use crate::learn::selected_points;
use crate::method::Method;
use crate::storage::{CsvFile, write_atomic};

/// The heading of the page's last section, the only one that depends on the machine and the
/// build rather than on the CSVs.
pub const PROVENANCE: &str = "## Where these numbers come from";

/// The commit the binary was built from (`git rev-parse --short=12 HEAD` at build time,
/// "unknown" outside a git checkout).
pub const COMMIT: &str = env!("PIETRA_COMMIT");

/// The machine facts `results.md` records.
#[derive(Debug, Clone, Default)]
pub struct Machine {
    /// The CPU model name.
    pub cpu: String,
    /// Logical CPUs.
    pub cpus: usize,
}

/// A Markdown table of `csv`'s columns `cols` (renamed `names`), rows filtered by `keep`.
fn md_table(
    csv: &CsvFile,
    cols: &[&str],
    names: &[&str],
    keep: impl Fn(&[String]) -> bool,
) -> Result<String> {
    let idx = cols
        .iter()
        .map(|c| csv.col(c))
        .collect::<Result<Vec<usize>>>()?;
    let mut s = format!(
        "| {} |\n|{}\n",
        names.join(" | "),
        "---|".repeat(names.len())
    );
    for r in csv.rows.iter().filter(|r| keep(r)) {
        let cells: Vec<&str> = idx.iter().map(|&i| r[i].as_str()).collect();
        let _ = writeln!(s, "| {} |", cells.join(" | "));
    }
    Ok(s)
}

/// `mean +- std` cells of a table CSV, three decimals; the mean alone for a row of one
/// deterministic model (`single`: a prior or a user's model), whose std is 0 by construction.
/// A trained method's row shows its std over seeds even where it rounds to 0.000.
fn pm(csv: &CsvFile, r: &[String], stem: &str, single: bool) -> Result<String> {
    let (m, s) = (
        csv.num(&r[csv.col(&format!("{stem}_mean"))?])?,
        csv.num(&r[csv.col(&format!("{stem}_std"))?])?,
    );
    Ok(if m.is_nan() {
        "-".to_string()
    } else if (single && s == 0.0) || s.is_nan() {
        format!("{m:.3}")
    } else {
        format!("{m:.3} +- {s:.3}")
    })
}

/// A learning table (Table 1 or 2) from its CSV: the mean of four overall / ID / OOD and the
/// seeds learned; the scenario's user models are marked external.
fn learning_table(path: &Path, sc: &Scenario) -> Result<String> {
    let csv = CsvFile::read(path)?;
    let mut s =
        String::from("| method | overall | ID | OOD | seeds learned |\n|---|---|---|---|---|\n");
    let (cm, cl, cn) = (
        csv.col("method")?,
        csv.col("seeds_learned")?,
        csv.col("n_seeds")?,
    );
    for r in &csv.rows {
        let learned = if r[cl] == "nan" || r[cl].is_empty() {
            "-".to_string()
        } else {
            format!("{} / {}", r[cl], r[cn])
        };
        let external = sc.models.iter().any(|m| m.name == r[cm]);
        let single = external || super::PRIOR_ROWS.contains(&r[cm].as_str());
        let _ = writeln!(
            s,
            "| {}{} | {} | {} | {} | {learned} |",
            r[cm],
            if external { " (external)" } else { "" },
            pm(&csv, r, "overall", single)?,
            pm(&csv, r, "id", single)?,
            pm(&csv, r, "ood", single)?
        );
    }
    Ok(s)
}

/// The physics prior's section: its numbers, how they were set, and its error per split.
fn prior_section(dir: &Path, sc: &Scenario) -> Result<String> {
    let priors = CsvFile::read(&dir.join("priors.csv"))?;
    let mut s = String::from("## Physics prior\n\n");
    let how = if sc.prior.fitted() {
        let source = if sc.arena.is_some() {
            "the vehicle calibration drive"
        } else {
            "the training split's ID samples"
        };
        format!("fitted to {source} (`learning/prior_fit.csv`)")
    } else {
        "the scenario's values (`fit = \"none\"`)".to_string()
    };
    s.push_str(&format!("Limits {how}:\n\n"));
    s.push_str(&md_table(
        &priors,
        &["s_max_linear_deg", "s_max_angular_deg", "h_max_m", "w_unif"],
        &[
            "s_max linear (deg)",
            "s_max angular (deg)",
            "h_max (m)",
            "w_unif",
        ],
        |r| r[0] == "Physics prior",
    )?);
    let pe = dir.join("prior_errors.csv");
    if pe.exists() {
        let e = CsvFile::read(&pe)?;
        s.push_str("\nIts mean EMD2 per split (`learning/prior_errors.csv`; psi3 and psi4 do not depend on the limits):\n\n");
        s.push_str(&md_table(
            &e,
            &[
                "prior",
                "split",
                "subset",
                "n_samples",
                "psi1",
                "psi2",
                "psi3",
                "psi4",
                "mean",
            ],
            &[
                "limits",
                "split",
                "samples",
                "n",
                "psi1",
                "psi2",
                "psi3",
                "psi4",
                "mean of 4",
            ],
            |r| r[2] != "ood",
        )?);
    }
    Ok(s)
}

/// Each method's selected sweep point (the tables' rule, [`selected_points`] on `runs.csv`): its
/// settings and schedule, its seeds' mean validation EMD2, and its best-validated seed (the one
/// the navigation benchmark drives with), in the order the methods appear in the file.
fn selected_section(path: &Path) -> Result<String> {
    let runs = CsvFile::read(path)?;
    let c = |name: &str| runs.col(name);
    let (cl, ck, ce, cv, cs) = (
        c("lr")?,
        c("kappa")?,
        c("w_ent")?,
        c("val_error")?,
        c("seed")?,
    );
    let csch = c("schedule").ok();
    let mut points: Vec<(String, Vec<usize>)> = selected_points(&runs)?.into_iter().collect();
    points.sort_by_key(|(_, rows)| rows[0]);
    let mut s = String::from(
        "## Selected points

Each method's sweep point with the lowest mean validation EMD2 over its seeds (`learning/runs.csv`; the tables above are its seeds), and the best-validated seed, which the navigation benchmark drives with. The schedule applies to the evidential methods only.

| method | lr | kappa | entropy weight | schedule | seeds | mean validation EMD2 | best seed |\n|---|---|---|---|---|---|---|---|\n",
    );
    for (name, rows) in points {
        let vals = rows
            .iter()
            .map(|&i| runs.num(&runs.rows[i][cv]))
            .collect::<Result<Vec<f64>>>()?;
        let mean = vals.iter().sum::<f64>() / vals.len() as f64;
        // The first seed with the lowest validation error, as the navigation benchmark picks.
        let best = (0..vals.len()).fold(0, |b, j| if vals[j] < vals[b] { j } else { b });
        let r = &runs.rows[rows[0]];
        let evidential = Method::parse(&name).is_some_and(|m| m.evidential());
        let schedule = match csch {
            Some(i) if evidential => r[i].as_str(),
            None if evidential => "joint",
            _ => "-",
        };
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {schedule} | {} | {mean:.5} | {} |",
            r[cl],
            r[ck],
            r[ce],
            rows.len(),
            runs.rows[rows[best]][cs]
        );
    }
    Ok(s)
}

/// The navigation summary: success rate and time to goal per method and alpha, failures.
fn navigation_section(path: &Path) -> Result<String> {
    let csv = CsvFile::read(path)?;
    let mut s = String::from(
        "## Navigation\n\n`navigation/summary.csv`: success rate, time to goal of the successful trials (s), and the failures.\n\n",
    );
    s.push_str(&md_table(
        &csv,
        &[
            "method",
            "alpha",
            "n_trials",
            "success_rate",
            "time_to_goal_mean",
            "time_to_goal_std",
            "n_stuck",
            "n_time_limit",
            "n_attitude_limit",
            "n_left_map",
            "n_rollover",
            "reference",
        ],
        &[
            "method",
            "alpha",
            "trials",
            "success rate",
            "time to goal",
            "std",
            "stuck",
            "time limit",
            "attitude limit",
            "left map",
            "rollover",
            "reference",
        ],
        |_| true,
    )?);
    let dir = path.parent().unwrap_or(Path::new("."));
    if dir.join("verti_bench.csv").exists() {
        s.push_str(&super::verti_bench_report::results_section(dir)?);
    }
    s.push_str(&power_section(dir)?);
    Ok(s)
}

/// The benchmark's power: the headroom between the references per alpha
/// (`navigation/headroom.csv`, where the run has both) and every pair of sources over all
/// alphas (`navigation/paired.csv`).
fn power_section(dir: &Path) -> Result<String> {
    let mut s = String::new();
    let headroom = dir.join("headroom.csv");
    if headroom.exists() {
        s.push_str("\n### Headroom\n\n`navigation/headroom.csv`: success rates of the ceiling (Oracle), the floor (Terrain-blind) and the best prior, and the differences in success points.\n\n");
        s.push_str(&md_table(
            &CsvFile::read(&headroom)?,
            &super::paired::HEADROOM_COLUMNS,
            &[
                "alpha",
                "oracle",
                "floor",
                "best prior",
                "its success",
                "oracle - floor",
                "oracle - best prior",
            ],
            |_| true,
        )?);
    }
    let paired = dir.join("paired.csv");
    if paired.exists() {
        let csv = CsvFile::read(&paired)?;
        let ca = csv.col("alpha")?;
        s.push_str("\n### Paired tasks\n\n`navigation/paired.csv`, over all alphas: tasks both drove, solved by both, by A only, by B only, by neither, and the two-sided exact sign test on the discordant tasks (per alpha in the file).\n\n");
        s.push_str(&md_table(
            &csv,
            &[
                "a", "b", "tasks", "both", "only_a", "only_b", "neither", "p_sign",
            ],
            &[
                "A",
                "B",
                "tasks",
                "both",
                "only A",
                "only B",
                "neither",
                "p (sign test)",
            ],
            |r| r[ca] == "all",
        )?);
    }
    s.push_str(&diagnostics_section(dir)?);
    Ok(s)
}

/// The stuck causes, the AUROC of the CVaR values as warnings of an immobilisation, and the
/// hand-over along the paths, where the run has them.
fn diagnostics_section(dir: &Path) -> Result<String> {
    let mut s = String::new();
    let causes = dir.join("stuck_causes.csv");
    if causes.exists() {
        let csv = CsvFile::read(&causes)?;
        let cn = csv.col("n_trials")?;
        s.push_str("\n### Why trials end stuck\n\n`navigation/stuck_causes.csv` (the causes with at least one trial; rules in docs/navigation.md): the mean body contact share, wheel spin, footprint unevenness, slope under the car and steepest face ahead of a front wheel at the stuck pose.\n\n");
        s.push_str(&md_table(
            &csv,
            &[
                "method",
                "cause",
                "n_trials",
                "body_contact_mean",
                "wheel_spin_mps_mean",
                "unevenness_m_mean",
                "slope_deg_mean",
                "face_deg_mean",
            ],
            &[
                "method",
                "cause",
                "trials",
                "body contact",
                "wheel spin (m/s)",
                "unevenness (m)",
                "slope (deg)",
                "face (deg)",
            ],
            |r| r[cn] != "0",
        )?);
    }
    let au = dir.join("stuck_auroc.csv");
    if au.exists() {
        s.push_str("\n### Do the CVaR values warn of an immobilisation\n\n`navigation/stuck_auroc.csv`: AUROC of each CVaR risk (1 - traction, roll, pitch) on the replanning steps of the 3 s before each immobilisation against as many steps of the source's successful trials (0.5: no warning).\n\n");
        s.push_str(&md_table(
            &CsvFile::read(&au)?,
            &[
                "method",
                "n_stuck",
                "n_warning_steps",
                "auroc_psi1",
                "auroc_psi2",
                "auroc_psi3",
                "auroc_psi4",
            ],
            &[
                "method",
                "stuck",
                "warning steps",
                "psi1",
                "psi2",
                "roll",
                "pitch",
            ],
            |_| true,
        )?);
    }
    let ho = dir.join("handover.csv");
    if ho.exists() {
        let csv = CsvFile::read(&ho)?;
        let cw = csv.col("weight_psi1_mean")?;
        s.push_str("\n### Hand-over along the paths\n\n`navigation/handover.csv` (the evidential sources): the learned weight n / (n + n_prior) per parameter along the driven paths, and the share of the path where the CVaR differs from the physics prior's by more than 0.05 traction or 2 degrees.\n\n");
        s.push_str(&md_table(
            &csv,
            &[
                "method",
                "alpha",
                "n_trials",
                "weight_psi1_mean",
                "weight_psi2_mean",
                "weight_psi3_mean",
                "weight_psi4_mean",
                "frac_cvar_off_prior",
            ],
            &[
                "method",
                "alpha",
                "trials",
                "w psi1",
                "w psi2",
                "w roll",
                "w pitch",
                "off prior",
            ],
            |r| r[cw] != "nan",
        )?);
    }
    Ok(s)
}

/// The arena summary.
fn arena_section(path: &Path) -> Result<String> {
    let csv = CsvFile::read(path)?;
    let mut s = String::from("## Arena\n\n`arena/summary.csv`:\n\n");
    s.push_str(&md_table(
        &csv,
        &[
            "method",
            "n_trials",
            "n_success",
            "success_rate",
            "time_to_goal_mean",
            "time_to_goal_std",
            "n_stuck",
            "n_time_limit",
            "n_out_of_bounds",
            "n_roll_violation",
            "share_vegetation",
            "share_ramp",
            "share_floor",
        ],
        &[
            "method",
            "trials",
            "successes",
            "success rate",
            "time to goal",
            "std",
            "stuck",
            "time limit",
            "out of bounds",
            "roll",
            "vegetation",
            "ramp",
            "floor",
        ],
        |_| true,
    )?);
    Ok(s)
}

/// The page's last section: commit, machine, and the stages' wall times from `timings.csv`.
fn provenance(out: &Path, machine: &Machine) -> Result<String> {
    let mut s = format!(
        "{PROVENANCE}\n\nBuilt from commit `{COMMIT}`; run on {} ({} logical CPUs).\n",
        machine.cpu, machine.cpus
    );
    let t = out.join("timings.csv");
    if t.exists() {
        let csv = CsvFile::read(&t)?;
        s.push_str("\nWall times (`timings.csv`; they differ between runs and machines). A stage whose units were reused from earlier or sharded invocations says so in its note; only this invocation's time is counted:\n\n| stage | wall (s) | note |\n|---|---|---|\n");
        let (cs, cw, cn) = (csv.col("stage")?, csv.col("wall_s")?, csv.col("note")?);
        let cwhat = csv.col("what")?;
        for r in csv.rows.iter().filter(|r| r[cwhat] == "total") {
            // A total's note, or else the notes of its stage's parts (trained / reused units).
            let note = if r[cn].is_empty() {
                csv.rows
                    .iter()
                    .filter(|q| q[cs] == r[cs] && q[cwhat] != "total" && !q[cn].is_empty())
                    .map(|q| q[cn].as_str())
                    .collect::<Vec<_>>()
                    .join("; ")
            } else {
                r[cn].clone()
            };
            let _ = writeln!(s, "| {} | {} | {note} |", r[cs], r[cw]);
        }
    }
    Ok(s)
}

/// Writes `results.md` in `out` from the CSVs there (the sections whose CSVs exist).
pub fn write_results_page(sc: &Scenario, out: &Path, machine: &Machine) -> Result<()> {
    let mut page = format!(
        "# Results: {name}\n\nScenario `{name}` (seed {seed}). Written by `pietra report` from this run folder's CSVs; every number below is in them.\n\n",
        name = sc.scenario.name,
        seed = sc.scenario.seed
    );
    let summary = out.join("dataset/summary.csv");
    if summary.exists() {
        let csv = CsvFile::read(&summary)?;
        page.push_str("## Dataset\n\n`dataset/summary.csv`:\n\n");
        page.push_str(&md_table(
            &csv,
            &[
                "split",
                "n_maps",
                "n_episodes",
                "n_samples",
                "n_id",
                "n_ood",
                "ood_fraction",
                "tau_unevenness_m",
            ],
            &[
                "split",
                "maps",
                "episodes",
                "samples",
                "ID",
                "OOD",
                "OOD share",
                "tau (m)",
            ],
            |_| true,
        )?);
        page.push('\n');
    }
    let learning = out.join("learning");
    if learning.join("table1.csv").exists() {
        page.push_str(&prior_section(&learning, sc)?);
        page.push_str("\n## Table 1: learning benchmark\n\nTest EMD2 of the expected PMF, mean of the four parameters, mean +- std over the seeds of each method's selected sweep point (`learning/table1.csv`, `table1.md` beside the paper's numbers). Seeds learned: validation ID median log evidence >= ln(2 n_prior) and validation EMD2 <= 80 % of the method's prior's.\n\n");
        page.push_str(&learning_table(&learning.join("table1.csv"), sc)?);
        page.push_str("\n## Table 2: ablation\n\n");
        page.push_str(&learning_table(&learning.join("table2.csv"), sc)?);
        page.push('\n');
        if learning.join("runs.csv").exists() {
            page.push_str(&selected_section(&learning.join("runs.csv"))?);
            page.push('\n');
        }
    }
    let nav = out.join("navigation/summary.csv");
    if nav.exists() {
        page.push_str(&navigation_section(&nav)?);
        page.push('\n');
    }
    let arena = out.join("arena/summary.csv");
    if arena.exists() {
        page.push_str(&arena_section(&arena)?);
        page.push('\n');
    }
    // The user models' rows (and their `+avoid` methods) are not the paper's claims.
    let users: Vec<String> = (sc.known_nav_methods().into_iter())
        .filter(|m| sc.user_nav_method(m).is_some())
        .collect();
    let claims = super::claims::claims_section(out, &users)?;
    if !claims.is_empty() {
        page.push_str(&claims);
        page.push('\n');
    }
    page.push_str(&provenance(out, machine)?);
    write_atomic(&out.join("results.md"), page.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stage_total_without_a_note_shows_its_parts_notes() {
        let t = tempfile::tempdir().unwrap();
        std::fs::write(
            t.path().join("timings.csv"),
            "stage,what,wall_s,note,peak_rss_mb,estimated_mb\nlearn,trainings,1.913,\"0 trained, 420 reused, on 2 threads\",,\nlearn,total,2.315,,315.1,703.2\nrun,total,9.000,generate + learn,,\n",
        )
        .unwrap();
        let m = Machine {
            cpu: "cpu".into(),
            cpus: 2,
        };
        let s = provenance(t.path(), &m).unwrap();
        assert!(
            s.contains("| learn | 2.315 | 0 trained, 420 reused, on 2 threads |\n"),
            "{s}"
        );
        assert!(s.contains("| run | 9.000 | generate + learn |\n"), "{s}");
        assert!(!s.contains("| trainings"), "{s}");
    }

    #[test]
    fn the_selected_points_are_the_tables_with_their_schedule_and_best_seed() {
        let t = tempfile::tempdir().unwrap();
        let path = t.path().join("runs.csv");
        std::fs::write(
            &path,
            "method,lr,kappa,w_ent,seed,val_error,schedule\n\
             PIETRA,1e-3,0.5,1e-5,0,0.30,joint\nPIETRA,1e-3,0.5,1e-5,1,0.10,joint\n\
             PIETRA,1e-3,0.5,1e-5,0,0.12,heads_first\nPIETRA,1e-3,0.5,1e-5,1,0.11,heads_first\n\
             Vanilla,1e-4,0,0,0,0.20,joint\nVanilla,1e-4,0,0,1,0.20,joint\n",
        )
        .unwrap();
        let s = selected_section(&path).unwrap();
        // PIETRA: heads first has the lower mean (0.115 against 0.2) though joint has the best
        // single seed; its best seed is 1. Vanilla's tie goes to the first seed; no schedule.
        let pietra = "| PIETRA | 1e-3 | 0.5 | 1e-5 | heads_first | 2 | 0.11500 | 1 |\n";
        let vanilla = "| Vanilla | 1e-4 | 0 | 0 | - | 2 | 0.20000 | 0 |\n";
        assert!(s.contains(pietra) && s.contains(vanilla), "{s}");
        assert!(s.find(pietra) < s.find(vanilla), "file order: {s}");
    }

    #[test]
    fn a_trained_rows_spread_shows_even_where_it_rounds_to_zero_and_a_priors_does_not() {
        let t = tempfile::tempdir().unwrap();
        let path = t.path().join("table1.csv");
        std::fs::write(
            &path,
            "method,overall_mean,overall_std,id_mean,id_std,ood_mean,ood_std,seeds_learned,n_seeds\n\
             PI,0.3102,0.0000,0.0579,0.0003,0.3347,0.0000,nan,nan\n\
             Physics prior,0.3675,0.0000,0.1982,0.0000,0.3840,0.0000,nan,nan\n\
             PIETRA,0.2936,0.0055,0.0566,0.0006,0.3166,0.0060,5,5\n",
        )
        .unwrap();
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let sc = Scenario::load(&dir.join("scenarios/smoke.toml")).unwrap();
        let s = learning_table(&path, &sc).unwrap();
        assert!(
            s.contains("| PI | 0.310 +- 0.000 | 0.058 +- 0.000 | 0.335 +- 0.000 | - |\n"),
            "{s}"
        );
        assert!(
            s.contains("| Physics prior | 0.367 | 0.198 | 0.384 | - |\n"),
            "{s}"
        );
        assert!(
            s.contains("| PIETRA | 0.294 +- 0.005 | 0.057 +- 0.001 | 0.317 +- 0.006 | 5 / 5 |\n"),
            "{s}"
        );
    }
}
