//! Reliability: the reproductions of every hole the hostile-user probes found, each
//! asserting the exit code, the one-line message and that nothing wrong was reused or written;
//! then crash-resume, two processes on one folder, and an injected write failure.
//!
//! `A` is a finished `pietra run --scenario scenarios/smoke.toml`, made once and copied for each
//! test that damages something.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::*;

/// A copy of `A` in a fresh folder.
fn copy_of_reference() -> (tempfile::TempDir, PathBuf) {
    let a = reference();
    let t = tempfile::tempdir().unwrap();
    let b = t.path().join("B");
    let st = Command::new("cp")
        .args(["-a", a.to_str().unwrap(), b.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success());
    (t, b)
}

// ---------------------------------------------------------------- files a stage reuses (1-4)

#[test]
fn damaged_trajectories_are_redone_to_the_same_bytes() {
    let (_t, b) = copy_of_reference();
    let want = outputs(reference());
    let p = b.join("trajectories/map_002.bin");
    let good = std::fs::read(&p).unwrap();
    let damages: Vec<(&str, Option<Vec<u8>>)> = vec![
        ("truncated", Some(good[..good.len() / 2].to_vec())),
        ("zeroed", Some(vec![0u8; good.len()])),
        ("flipped", {
            let mut v = good.clone();
            let i = v.len() / 3;
            v[i] ^= 0x10;
            Some(v)
        }),
        ("deleted", None),
    ];
    for (what, bytes) in damages {
        match bytes {
            Some(v) => std::fs::write(&p, v).unwrap(),
            None => std::fs::remove_file(&p).unwrap(),
        }
        let text = ok(&stage("generate", &b));
        assert!(
            text.contains("trials run 3 (1 maps)"),
            "{what}: the map was not redone: {text}"
        );
        assert!(text.contains("redone: "), "{what}: not reported: {text}");
        assert_same(&want, &outputs(&b), what);
    }
}

#[test]
#[cfg(feature = "rerun")]
fn a_cut_or_empty_recording_is_recorded_again() {
    let (_t, b) = copy_of_reference();
    let dir = b.join("navigation/recordings");
    let rec: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "rrd"))
        .collect();
    assert!(!rec.is_empty(), "the smoke run writes recordings");
    for p in &rec {
        pietra::storage::verify_sidecar(p, 0).unwrap_err(); // tied to its trial, not to 0
        assert!(pietra::storage::sidecar_path(p).exists());
    }
    let full = std::fs::read(&rec[0]).unwrap();
    std::fs::write(&rec[0], &full[..1159.min(full.len() - 1)]).unwrap();
    std::fs::write(&rec[1], b"").unwrap();
    let text = ok(&stage("navigate", &b));
    assert!(text.contains("recording it again"), "{text}");
    // Recordings carry a fresh store id and timestamps, so their size varies a little.
    assert!(std::fs::read(&rec[0]).unwrap().len() > full.len() / 2);
    assert!(std::fs::metadata(&rec[1]).unwrap().len() > 1000);
    // No temporaries are left behind.
    for e in std::fs::read_dir(&dir).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!n.ends_with(".tmp"), "{n}");
    }
    // And a second run keeps them all.
    let text = ok(&stage("navigate", &b));
    assert!(!text.contains("recording it again"), "{text}");
}

#[test]
fn an_edited_index_is_refused_repaired_and_trains_nothing_from_it() {
    let (_t, b) = copy_of_reference();
    let want = outputs(reference());
    let p = b.join("dataset/index.json");
    let text = std::fs::read_to_string(&p).unwrap();
    let line = text
        .lines()
        .find(|l| l.contains("tau_unevenness_m"))
        .unwrap()
        .to_string();
    std::fs::write(&p, text.replace(&line, "  \"tau_unevenness_m\": 0.0001,")).unwrap();
    let out = ok(&stage("learn", &b));
    assert!(
        out.contains("index.json: checksum mismatch") && out.contains("redone"),
        "{out}"
    );
    // Rebuilt from the samples, and every training reused: their tie is the true content.
    assert!(out.contains("(0 run now"), "{out}");
    assert_same(&want, &outputs(&b), "after the edited index");
    // The index's checksum changes when the content does, so the trainings follow it.
    let index: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    assert_eq!(
        index["samples_checksums"].as_array().unwrap().len(),
        3,
        "one checksum per map"
    );
}

#[test]
fn a_corrupt_model_of_a_finished_training_is_retrained_to_the_same_bytes() {
    let (_t, b) = copy_of_reference();
    let want = outputs(reference());
    let models = b.join("learning/models");
    let p = std::fs::read_dir(&models)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().contains("PIETRA_"))
        .unwrap();
    let mut bytes = std::fs::read(&p).unwrap();
    let i = bytes.len() / 2;
    bytes[i] ^= 0x01;
    std::fs::write(&p, &bytes).unwrap();
    // `navigate` notices (it checks the learning stage first) and `learn` retrains it.
    let out = ok(&stage("navigate", &b));
    assert!(
        out.contains("redone: ") && out.contains("checksum mismatch") && out.contains("again"),
        "{out}"
    );
    assert!(
        out.contains("(1 run now"),
        "only the broken training reruns: {out}"
    );
    assert_same(&want, &outputs(&b), "after the corrupt model");
    // A corrupt CVaR map and a corrupt trial are redone, and reported.
    let cvar = std::fs::read_dir(b.join("navigation/cvar_maps"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    std::fs::write(&cvar, b"PIETRA01 junk").unwrap();
    let trial = std::fs::read_dir(b.join("navigation/trials"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let mut t = std::fs::read(&trial).unwrap();
    let n = t.len();
    t[n - 3] ^= 0xff;
    std::fs::write(&trial, t).unwrap();
    let out = ok(&stage("navigate", &b));
    assert!(out.contains("building the CVaR maps again"), "{out}");
    assert!(out.contains("running trial"), "{out}");
    assert_same(&want, &outputs(&b), "after the corrupt CVaR map and trial");
}

/// The numbers of the last "(N run now, M reused)" in a stage's console.
fn run_now_reused(o: &std::process::Output) -> (usize, usize) {
    let text = ok(o);
    let at = text.rfind(" run now, ").unwrap_or_else(|| panic!("{text}"));
    let n = text[..at].rsplit('(').next().unwrap().parse().unwrap();
    let rest = &text[at + " run now, ".len()..];
    let m = rest.split(' ').next().unwrap().parse().unwrap();
    (n, m)
}

/// The model each trial of a `trials.csv` planned with, in the file's order.
fn trial_models(out: &Path) -> Vec<String> {
    let csv = pietra::storage::CsvFile::read(&out.join("navigation/trials.csv")).unwrap();
    let k = csv.col("model").unwrap();
    csv.rows.iter().map(|r| r[k].clone()).collect()
}

#[test]
fn a_trainings_fingerprint_holds_what_it_depends_on_and_not_the_rest_of_the_sweep() {
    use pietra::learn::{fingerprint_with, job_fingerprint};
    let sc = pietra::Scenario::load(&root().join("scenarios/smoke.toml")).unwrap();
    let d = pietra::dataset::Dataset::load(reference(), Some(sc.data_fingerprint())).unwrap();
    let fp = |seed: u64, l: &pietra::config::LearningConfig, p: &pietra::config::PriorConfig| {
        fingerprint_with(seed, l, &d, p)
    };
    let (l, p, seed) = (&sc.learning, &sc.prior, sc.scenario.seed);
    let base = fp(seed, l, p);
    // The sweep's dimensions: a job's key names its own.
    let mut grown = l.clone();
    grown.methods.push("Vanilla".into());
    grown.lr.push(1e-5);
    grown.kappa.push(1.0);
    grown.w_ent.push(1e-5);
    grown.seeds += 3;
    grown.schedules = vec!["joint".into(), "heads_first".into()];
    assert_eq!(fp(seed, &grown, p), base);
    // What every training depends on.
    let mut other = l.clone();
    other.max_epochs += 1;
    assert_ne!(fp(seed, &other, p), base);
    let mut other = l.clone();
    other.batch_size *= 2;
    assert_ne!(fp(seed, &other, p), base);
    assert_ne!(fp(seed + 1, l, p), base);
    let mut prior = p.clone();
    prior.h_max_m *= 1.01;
    assert_ne!(fp(seed, l, &prior), base);
    // Each training's files: its own.
    assert_ne!(
        job_fingerprint(base, "PIETRA_lr1e-3_k0.1_e1e-4_s0"),
        job_fingerprint(base, "PIETRA_lr1e-3_k0.1_e1e-4_s1")
    );
}

#[test]
fn a_grown_sweep_trains_only_its_new_jobs_and_navigation_redoes_only_changed_models() {
    let (t, b) = copy_of_reference();
    let grown = PathBuf::from(smoke_variant(t.path(), "grown", |s| {
        s.replace("seeds = 2", "seeds = 3")
    }));
    // One more seed: the 6 new trainings only.
    assert_eq!(run_now_reused(&stage_on("learn", &grown, &b)), (6, 12));
    let before = trial_models(reference());
    let o = stage_on("navigate", &grown, &b);
    let after = trial_models(&b);
    // A trial is redone exactly where its method now plans with another model: the physics
    // prior's always stays.
    assert_eq!(before.len(), after.len());
    let changed = before.iter().zip(&after).filter(|(x, y)| x != y).count();
    assert!(changed < before.len());
    assert_eq!(run_now_reused(&o), (changed, before.len() - changed));
    // Back to two seeds, `navigate` alone: runs.csv holds other trainings than the scenario's,
    // so it learns first (every training reused), the changed methods' trials (whose files
    // the grown run replaced) run again, and the first run's tables come back to the byte.
    let smoke = root().join("scenarios/smoke.toml");
    let o = stage_on("navigate", &smoke, &b);
    assert!(ok(&o).contains("(0 run now, 12 reused)"), "{}", ok(&o));
    assert_eq!(run_now_reused(&o), (changed, before.len() - changed));
    for f in [
        "learning/runs.csv",
        "learning/table1.csv",
        "navigation/trials.csv",
    ] {
        assert!(
            std::fs::read(b.join(f)).unwrap() == std::fs::read(reference().join(f)).unwrap(),
            "{f} differs"
        );
    }
}

// ---------------------------------------------------------------- report (5)

#[test]
fn report_refuses_every_damaged_csv_with_file_line_and_column() {
    let (_t, b) = copy_of_reference();
    let runs = b.join("learning/runs.csv");
    let trials = b.join("navigation/trials.csv");
    let good_runs = std::fs::read_to_string(&runs).unwrap();
    let good_trials = std::fs::read_to_string(&trials).unwrap();
    let table1 = std::fs::read(b.join("learning/table1.md")).unwrap();
    let summary = std::fs::read(b.join("navigation/summary.csv")).unwrap();
    ok(&stage("report", &b));
    let lines = |s: &str| s.lines().map(String::from).collect::<Vec<_>>();
    let (rl, tl) = (lines(&good_runs), lines(&good_trials));
    let join = |v: &[String]| v.join("\n") + "\n";
    let col = |header: &str, name: &str| header.split(',').position(|c| c == name).unwrap();
    let set = |row: &str, i: usize, v: &str| {
        let mut c: Vec<&str> = row.split(',').collect();
        c[i] = v;
        c.join(",")
    };
    let (vi, si) = (col(&rl[0], "val_error"), col(&rl[0], "seed"));
    let (mi, ei, ai, ok_i) = (
        col(&tl[0], "method"),
        col(&tl[0], "end"),
        col(&tl[0], "alpha"),
        col(&tl[0], "success"),
    );
    let cases: Vec<(&Path, String, &str)> = vec![
        (&runs, join(&rl[..rl.len() - 1]), "trainings are missing"),
        (&runs, join(&rl[..1]), "trainings are missing"),
        (
            &runs,
            join(&[rl.clone(), vec![rl[1].clone()]].concat()),
            "is listed twice",
        ),
        (
            &runs,
            join(
                &[
                    vec![rl[0].clone(), set(&rl[1], col(&rl[0], "method"), "Bogus")],
                    rl[2..].to_vec(),
                ]
                .concat(),
            ),
            "column 'method': 'Bogus' is not one of",
        ),
        (
            &runs,
            join(&[vec![rl[0].clone(), set(&rl[1], vi, "-5")], rl[2..].to_vec()].concat()),
            "line 2, column 'val_error': -5 is outside",
        ),
        (
            &runs,
            join(
                &[
                    vec![rl[0].clone(), set(&rl[1], vi, "inf")],
                    rl[2..].to_vec(),
                ]
                .concat(),
            ),
            "column 'val_error': inf is outside",
        ),
        (
            &runs,
            join(
                &[
                    vec![rl[0].clone(), set(&rl[1], si, "1.5")],
                    rl[2..].to_vec(),
                ]
                .concat(),
            ),
            "column 'seed'",
        ),
        (&trials, join(&tl[..tl.len() - 1]), "trials are missing"),
        (
            &trials,
            join(&[tl.clone(), vec![tl[1].clone()]].concat()),
            "is listed twice",
        ),
        (
            &trials,
            join(
                &[
                    vec![tl[0].clone(), set(&tl[1], ei, "teleported")],
                    tl[2..].to_vec(),
                ]
                .concat(),
            ),
            "column 'end': 'teleported' is not one of",
        ),
        (
            &trials,
            join(
                &[
                    vec![tl[0].clone(), set(&tl[1], ai, "0.5")],
                    tl[2..].to_vec(),
                ]
                .concat(),
            ),
            "column 'alpha': '0.5' is not one of",
        ),
        (
            &trials,
            join(
                &[
                    vec![tl[0].clone(), set(&tl[1], ok_i, "2")],
                    tl[2..].to_vec(),
                ]
                .concat(),
            ),
            "column 'success': '2' is not one of",
        ),
        (
            &trials,
            join(
                &[
                    vec![tl[0].clone(), set(&tl[1], mi, "Teleport")],
                    tl[2..].to_vec(),
                ]
                .concat(),
            ),
            "column 'method'",
        ),
    ];
    let hist = b.join("dataset/unevenness_hist.csv");
    let good_hist = std::fs::read_to_string(&hist).unwrap();
    let hl = lines(&good_hist);
    let di = col(&hl[0], "density");
    let cases = [
        cases,
        vec![(
            hist.as_path(),
            join(&[vec![hl[0].clone(), set(&hl[1], di, "-1")], hl[2..].to_vec()].concat()),
            "line 2, column 'density': -1 is outside",
        )],
    ]
    .concat();
    for (path, text, needle) in cases {
        std::fs::write(b.join(path), text).unwrap();
        let o = stage("report", &b);
        let err = expect_exit_2(&o, needle);
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        assert!(err.contains(&name), "{err}");
        // Nothing was redrawn from the damaged file.
        assert_eq!(std::fs::read(b.join("learning/table1.md")).unwrap(), table1);
        assert_eq!(
            std::fs::read(b.join("navigation/summary.csv")).unwrap(),
            summary
        );
        std::fs::write(&runs, &good_runs).unwrap();
        std::fs::write(&trials, &good_trials).unwrap();
        std::fs::write(&hist, &good_hist).unwrap();
    }
}

// ---------------------------------------------------------------- concurrency (6)

#[test]
fn report_refuses_an_impossible_time_to_goal_and_an_unexplained_nan() {
    let (_t, b) = copy_of_reference();
    let (runs, trials) = (b.join("learning/runs.csv"), b.join("navigation/trials.csv"));
    let good_runs = std::fs::read_to_string(&runs).unwrap();
    let good_trials = std::fs::read_to_string(&trials).unwrap();
    let summary = std::fs::read(b.join("navigation/summary.csv")).unwrap();
    let evidence = std::fs::read(b.join("learning/evidence.csv")).unwrap();
    let goal = row_where(&good_trials, "end", "goal");
    let failed = row_where(&good_trials, "success", "0");
    let pietra = row_where(&good_runs, "method", "PIETRA");
    let vanilla = row_where(&good_runs, "method", "Vanilla");
    let t = |row, col, v| (trials.as_path(), set_cell(&good_trials, row, col, v));
    let r = |row, col, v| (runs.as_path(), set_cell(&good_runs, row, col, v));
    let cases = [
        (
            t(goal, "time_to_goal_s", "1000"),
            "column 'time_to_goal_s': 1000 is outside",
        ),
        (
            t(goal, "time_to_goal_s", "nan"),
            "a success needs a time to goal",
        ),
        (
            t(goal, "time_to_goal_s", "1.0"),
            "differs from the success's duration_s",
        ),
        (t(failed, "time_to_goal_s", "3.0"), "for a failed trial"),
        (
            t(goal, "duration_s", "1000"),
            "column 'duration_s': 1000 is outside",
        ),
        (
            r(pietra, "log_budget_offset", "nan"),
            "column 'log_budget_offset': nan is not finite",
        ),
        (
            r(pietra, "head_val_error", "inf"),
            "column 'head_val_error': inf is outside",
        ),
        (r(vanilla, "warmup_epochs", "nan"), "column 'warmup_epochs'"),
    ];
    for ((path, text), needle) in cases {
        std::fs::write(path, text).unwrap();
        let err = expect_exit_2(&stage("report", &b), needle);
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        assert!(err.contains(&name), "{err}");
        assert_eq!(
            std::fs::read(b.join("navigation/summary.csv")).unwrap(),
            summary
        );
        assert_eq!(
            std::fs::read(b.join("learning/evidence.csv")).unwrap(),
            evidence
        );
        std::fs::write(&runs, &good_runs).unwrap();
        std::fs::write(&trials, &good_trials).unwrap();
    }
    // The documented NaNs pass: a plain network's evidence.
    assert!(good_runs.lines().nth(vanilla + 1).unwrap().contains("nan"));
    ok(&stage("report", &b));
}

/// The budget's estimate follows the thread count in use and errs high by less than a stated
/// factor: every run writes its peak resident memory and the estimate into `timings.csv`. On a
/// 102.4 m smoke variant (the memory is the navigation stage's CVaR maps and physics worlds).
#[test]
fn the_memory_estimate_follows_the_threads_and_bounds_the_measured_peak() {
    const FACTOR: f64 = 2.5;
    let t = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    let big = text.replace("size_m = 24.0\n", "size_m = 102.4\n");
    assert_ne!(big, text);
    let sc = t.path().join("big.toml");
    std::fs::write(&sc, big).unwrap();
    let mut estimates = Vec::new();
    for threads in [1, 2] {
        let out = t.path().join(format!("t{threads}"));
        run_stage(sc.to_str().unwrap(), "run", &out, threads);
        let timings = std::fs::read_to_string(out.join("timings.csv")).unwrap();
        let row = row_where(&timings, "stage", "run");
        let line: Vec<&str> = timings.lines().nth(row + 1).unwrap().split(',').collect();
        let header: Vec<&str> = timings.lines().next().unwrap().split(',').collect();
        let cell = |c: &str| -> f64 {
            line[line.len() - header.len() + header.iter().position(|h| *h == c).unwrap()]
                .parse()
                .unwrap()
        };
        let (peak, est) = (cell("peak_rss_mb"), cell("estimated_mb"));
        assert!(
            peak <= est && est <= FACTOR * peak,
            "{threads} threads: measured {peak} MB, estimated {est} MB"
        );
        estimates.push(est);
    }
    assert!(estimates[1] > estimates[0], "{estimates:?}");
}

#[test]
fn two_processes_on_one_folder_never_fail_internally_or_corrupt_it() {
    let t = tempfile::tempdir().unwrap();
    let b = t.path().join("B");
    let spawn = || {
        Command::new(bin())
            .args([
                "run",
                "--scenario",
                "scenarios/smoke.toml",
                "--out",
                b.to_str().unwrap(),
            ])
            .current_dir(root())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let kids: Vec<_> = (0..3).map(|_| spawn()).collect();
    let mut codes = Vec::new();
    for k in kids {
        let o = k.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        let code = o.status.code();
        assert!(code == Some(0) || code == Some(2), "exit {code:?}: {err}");
        if code == Some(2) {
            // "by process N", or "by another process" when the holder has created the lock
            // but not yet written its pid into it (a race the three starts can hit).
            assert!(err.contains("run folder in use by"), "{err}");
        }
        codes.push(code);
    }
    assert!(codes.contains(&Some(0)), "one of them ran: {codes:?}");
    // Whatever was refused, finishing the run gives the reference's bytes.
    ok(&stage("run", &b));
    assert_same(&outputs(reference()), &outputs(&b), "after concurrent runs");
}

#[test]
fn duplicates_in_lists_are_refused_at_validation() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("out");
    let base = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    for (from, to, needle) in [
        (
            "[learning]\n",
            "[learning]\nmethods = [\"PIETRA\", \"PIETRA\"]\n",
            "learning.methods[1]: \"PIETRA\" is listed twice",
        ),
        (
            "alphas = [0.4]",
            "alphas = [0.4, 0.4]",
            "navigation.alphas[1]: 0.4 is listed twice",
        ),
    ] {
        let sc = t.path().join("dup.toml");
        std::fs::write(&sc, base.replace(from, to)).unwrap();
        let o = run(&[
            "run",
            "--scenario",
            sc.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        expect_exit_2(&o, needle);
        assert!(!out.exists());
    }
}

// ---------------------------------------------------------------- checked before writing (7-9)

#[test]
fn bad_settings_are_exit_2_with_the_key_before_anything_is_written() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sub/out");
    let base = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    // A flat user map far above any physical terrain.
    let row = vec!["1e30"; 200].join(",");
    std::fs::write(t.path().join("high.csv"), vec![row; 200].join("\n")).unwrap();
    let user =
        "[[user_map]]\npath = \"high.csv\"\ncell_m = 0.2\nheight_scale_m = 1.0\nsplit = \"test\"\n";
    let huge_lr = format!(
        "lr = [{}]",
        (1..=200)
            .map(|i| format!("{i}e-5"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let cases: Vec<(String, &str, &str)> = vec![
        (
            base.replace("alphas = [0.4]", "alphas = [0.4]\nmethods = []"),
            "run",
            "navigation.methods",
        ),
        (
            base.replace("[learning]\n", "[learning]\nmethods = []\n"),
            "learn",
            "learning.methods",
        ),
        (
            base.replace("n_test = 1", "n_test = 0"),
            "generate",
            "terrain.n_test",
        ),
        (
            base.replace("n_val = 1", "n_val = 0"),
            "generate",
            "terrain.n_val",
        ),
        (
            format!("{base}[dataset]\nid_percentile = 0\n"),
            "generate",
            "dataset.id_percentile",
        ),
        (
            format!("{base}[rerun]\nmaps = [99]\n"),
            "generate",
            "rerun.maps[0]",
        ),
        (format!("{base}{user}"), "generate", "physical bound"),
        (
            base.replace("size_m = 24.0", "size_m = 409.6\ncell_m = 0.1"),
            "run",
            "needs about",
        ),
        (
            base.replace("per_map = 3", "per_map = 1000000000"),
            "generate",
            "trials.per_map",
        ),
        (
            base.replace("n_train = 1", "n_train = 1000000000"),
            "generate",
            "terrain.n_train",
        ),
        (
            base.replace("seeds = 2", "seeds = 100000000"),
            "learn",
            "learning.seeds",
        ),
        (
            format!("{base}[dataset]\nn_bins = 100000000\n"),
            "learn",
            "dataset.n_bins",
        ),
        (
            base.replace("[learning]\n", "[learning]\nflow_layers = 100000000\n"),
            "learn",
            "learning.flow_layers",
        ),
        (
            base.replace("[learning]\n", "[learning]\ndecoder_hidden = 100000000\n"),
            "learn",
            "learning.decoder_hidden",
        ),
        (
            base.replace("[learning]\n", "[learning]\nscaler_hidden = 100000000\n"),
            "learn",
            "learning.scaler_hidden",
        ),
        (
            base.replace("encoder_hidden = [64, 64]", "encoder_hidden = [100000000]"),
            "learn",
            "learning.encoder_hidden[0]",
        ),
        (
            base.replace("[learning]\n", "[learning]\nlatent_dim = 100000000\n"),
            "learn",
            "learning.latent_dim",
        ),
        (
            base.replace("lr = [1e-3]", &huge_lr),
            "learn",
            "at most 100 values",
        ),
        (
            base.replace("alphas = [0.4]", "alphas = [0.4]\nrollouts = 100000000"),
            "run",
            "navigation.rollouts",
        ),
        (
            base.replace("alphas = [0.4]", "alphas = [0.4]\nn_yaw = 10000000"),
            "run",
            "navigation.n_yaw",
        ),
        (
            base.replace("pairs_per_map = 1", "pairs_per_map = 1000000000"),
            "run",
            "navigation.pairs_per_map",
        ),
        (
            base.replace("alphas = [0.4]", "alphas = [0.4]\nhorizon_s = 1000.0"),
            "run",
            "navigation.horizon_s",
        ),
        (
            format!("{base}[sim]\nsolver_iterations = 1000000000\n"),
            "generate",
            "sim.solver_iterations",
        ),
        (
            format!(
                "{base}[[user_map]]\npath = \"high.csv\"\ncell_m = 1000.0\nheight_scale_m = 1.0\nsplit = \"test\"\n"
            ),
            "generate",
            "user_map[0].cell_m",
        ),
    ];
    for (i, (text, cmd, needle)) in cases.iter().enumerate() {
        let sc = t.path().join(format!("case{i}.toml"));
        std::fs::write(&sc, text).unwrap();
        let o = run(&[
            cmd,
            "--scenario",
            sc.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        expect_exit_2(&o, needle);
        assert!(
            !out.exists() && !t.path().join("sub").exists(),
            "case {i} ({needle}) wrote files"
        );
    }
    // Arguments: too many threads, --rerun naming a folder, --out below a regular file.
    let sc = root().join("scenarios/smoke.toml");
    let sc = sc.to_str().unwrap();
    let o = run(&[
        "generate",
        "--scenario",
        sc,
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "100000",
    ]);
    expect_exit_2(&o, "--threads");
    let o = run(&[
        "generate",
        "--scenario",
        sc,
        "--out",
        out.to_str().unwrap(),
        "--rerun",
        t.path().to_str().unwrap(),
    ]);
    expect_exit_2(&o, "--rerun names a folder");
    std::fs::write(t.path().join("file"), b"x").unwrap();
    let below = t.path().join("file/out");
    let o = run(&[
        "generate",
        "--scenario",
        sc,
        "--out",
        below.to_str().unwrap(),
    ]);
    expect_exit_2(&o, "cannot create the run folder");
    assert!(!out.exists());
}

#[test]
fn a_dataset_whose_report_csvs_were_lost_is_completed_by_the_next_stage() {
    let (_t, b) = copy_of_reference();
    let want = outputs(reference());
    for f in ["summary.csv", "targets.csv", "unevenness_hist.csv"] {
        std::fs::remove_file(b.join("dataset").join(f)).unwrap();
    }
    let out = ok(&stage("learn", &b));
    assert!(out.contains("completing the dataset"), "{out}");
    assert_same(&want, &outputs(&b), "after the lost dataset CSVs");
}

// ---------------------------------------------------------------- crash, write failure

#[test]
fn killing_the_suite_anywhere_then_rerunning_gives_the_same_bytes() {
    let t = tempfile::tempdir().unwrap();
    let b = t.path().join("B");
    let mut interrupted = 0;
    for ms in [300u64, 900, 1800, 3000, 4500, 6500] {
        let mut k = Command::new(bin())
            .args([
                "run",
                "--scenario",
                "scenarios/smoke.toml",
                "--out",
                b.to_str().unwrap(),
            ])
            .current_dir(root())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(ms));
        // Still running: this kill interrupts it (SIGKILL).
        if k.try_wait().unwrap().is_none() {
            k.kill().unwrap();
            interrupted += 1;
        }
        k.wait().unwrap();
    }
    assert!(
        interrupted > 0,
        "no kill interrupted a run: the test tested nothing"
    );
    ok(&stage("run", &b));
    assert_same(&outputs(reference()), &outputs(&b), "after kills");
}

#[test]
fn a_failed_write_is_one_clear_line_and_the_next_run_recovers() {
    let t = tempfile::tempdir().unwrap();
    let b = t.path().join("B");
    let args = [
        "run",
        "--scenario",
        "scenarios/smoke.toml",
        "--out",
        b.to_str().unwrap(),
    ];
    #[allow(unused_mut)]
    let mut targets = vec![
        "trajectories/map_001",
        "learning/models/",
        "navigation/trials/",
    ];
    #[cfg(feature = "rerun")]
    targets.push("recordings/");
    for target in targets {
        let o = run_env(&args, &[("PIETRA_FAIL_WRITE", target)]);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(1), "{target}: {err}");
        let last = err.trim_end().lines().last().unwrap_or("").to_string();
        assert!(
            last.starts_with("error: cannot write ") && last.contains("No space left on device"),
            "{target}: {err}"
        );
        // No temporary is left anywhere.
        let leftover = Command::new("find")
            .args([b.to_str().unwrap(), "-name", "*.tmp"])
            .output()
            .unwrap();
        assert!(leftover.stdout.is_empty(), "{target}: {:?}", leftover);
    }
    ok(&run(&args));
    assert_same(&outputs(reference()), &outputs(&b), "after failed writes");
}
