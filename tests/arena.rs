//! The vegetation-and-ramp arena: the vegetation prior on arena features, the arena
//! smoke scenario's generate and learn stages end to end (byte-identical at 1 and 2 threads),
//! and bad arena settings.

use std::collections::BTreeMap;
use std::path::Path;

use pietra::Split;
use pietra::bins::ParamBins;
use pietra::config::{ArenaConfig, Scenario};
use pietra::dataset::{FeatureLayout, prior_inputs};
use pietra::prior::PhysicsPrior;
use pietra::terrain::{Semantic, arena_draw, generate_arena};

mod common;
use common::{arena_stage, expect_exit_2, root, row_where, run, set_cell};

/// `pietra report` on the arena smoke scenario's folder `out`.
fn arena_report(out: &Path) -> std::process::Output {
    run(&[
        "report",
        "--scenario",
        "scenarios/arena_smoke.toml",
        "--out",
        out.to_str().unwrap(),
    ])
}

/// CSV, Markdown and figure outputs by relative path.
fn arena_outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    for sub in ["dataset", "learning", "arena"] {
        for e in std::fs::read_dir(dir.join(sub)).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            if p.is_file()
                && (name.ends_with(".csv")
                    || name.ends_with(".md")
                    || name.ends_with(".png")
                    || name == "calibration.bin")
            {
                m.insert(format!("{sub}/{name}"), std::fs::read(&p).unwrap());
            }
        }
    }
    m
}

#[test]
fn a_pose_in_a_bush_gives_the_vegetation_traction_prior() {
    let sc = Scenario::load(&root().join("scenarios/arena.toml")).unwrap();
    let a: &ArenaConfig = sc.arena.as_ref().unwrap();
    let layout = FeatureLayout::new(&sc.dataset, &sc.vehicle);
    let bins = ParamBins::from_config(&sc.dataset);
    let phys = PhysicsPrior::new(&sc.prior, bins);
    // Find a test arena and a pose whose whole footprint is bush.
    for id in 3..23 {
        let map = generate_arena(a, sc.scenario.seed, id, Split::Test, 1);
        let draw = arena_draw(a, sc.scenario.seed, id);
        for iy in 0..map.ny {
            for ix in 0..map.nx {
                let (x, y) = (ix as f64 * map.cell_m, iy as f64 * map.cell_m);
                let p = prior_inputs(&map, &layout, &sc.vehicle, x, y, 0.0);
                if p.semantic_ratio[1] < 1.0 || p.veg_height_m.iter().any(|&h| h < 0.05) {
                    continue;
                }
                assert_eq!(map.semantic_at(x, y), Semantic::Vegetation);
                // psi1's PMF: the uniform share everywhere, plus (1 - w_unif) / 4 per wheel at
                // the bin of clip((h_max - h_i) / h_max): eq. veg_traction_prior.
                let pmf = &phys.pmfs(&p)[0];
                let b = sc.dataset.n_bins;
                let mut want = vec![(sc.prior.w_unif / b as f64) as f32; b];
                for &h in &p.veg_height_m {
                    let v = ((sc.prior.h_max_m - h as f64) / sc.prior.h_max_m).clamp(0.0, 1.0);
                    want[bins.0[0].index(v)] += ((1.0 - sc.prior.w_unif) / 4.0) as f32;
                }
                for k in 0..b {
                    assert!(
                        (pmf[k] - want[k]).abs() < 1e-6,
                        "bin {k}: {pmf:?} vs {want:?}"
                    );
                }
                // The camera sees the bush's top; the wheels roll on the floor under it.
                assert!(map.height_at(x, y).abs() < 1e-9);
                assert!(map.perceived_height_at(x, y) > 0.8 * draw.bush_height_m - 1e-6);
                return;
            }
        }
    }
    panic!("no test arena has a pose whose footprint is all bush");
}

#[test]
fn arena_smoke_generate_and_learn_are_byte_identical_at_1_and_2_threads() {
    let t = tempfile::tempdir().unwrap();
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    let g = arena_stage("generate", &a, 1);
    let text = String::from_utf8_lossy(&g.stdout);
    assert!(text.contains("maps made 4 / reused 0"), "{text}");
    arena_stage("learn", &a, 1);
    arena_stage("generate", &b, 2);
    arena_stage("learn", &b, 2);
    let (oa, ob) = (arena_outputs(&a), arena_outputs(&b));
    assert_eq!(oa.keys().collect::<Vec<_>>(), ob.keys().collect::<Vec<_>>());
    for (k, v) in &oa {
        assert!(ob[k] == *v, "{k} differs between 1 and 2 threads");
    }
    // The test arenas' drives meet the bushes and the ramp: their samples are mostly OOD, the
    // training arena's (flat floor and turf) mostly ID.
    let summary = std::fs::read_to_string(a.join("dataset/summary.csv")).unwrap();
    let frac = |split: &str| -> f64 {
        let line = summary.lines().find(|l| l.starts_with(split)).unwrap();
        line.split(',').nth(6).unwrap().parse().unwrap()
    };
    assert!(frac("test") > frac("train"), "{summary}");
    // And `report` redraws the learning tables from the CSVs.
    let before = std::fs::read(a.join("learning/table1.md")).unwrap();
    let o = arena_report(&a);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(a.join("learning/table1.md")).unwrap(), before);

    // The calibration drive: every (height, speed) and (slope, speed) once, ratios in [0, 1],
    // and the prior fitted to it (all three limits, from the calibration rows).
    let veg = std::fs::read_to_string(a.join("arena/vehicle_calibration.csv")).unwrap();
    assert_eq!(veg.lines().count(), 1 + 4 * 3, "{veg}");
    let fit = std::fs::read_to_string(a.join("learning/prior_fit.csv")).unwrap();
    for key in ["s_max_linear_deg", "s_max_angular_deg", "h_max_m"] {
        let sel: Vec<&str> = fit
            .lines()
            .filter(|l| l.starts_with(&format!("{key},")) && l.split(',').nth(3) == Some("1"))
            .collect();
        assert_eq!(sel.len(), 1, "{key}: {fit}");
        assert!(
            sel[0].ends_with(",calibration,12") || sel[0].ends_with(",calibration,9"),
            "{}",
            sel[0]
        );
    }
    // `report` refuses a damaged calibration file with its line and column.
    let p = a.join("arena/vehicle_calibration.csv");
    let mut lines: Vec<String> = veg.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[3].split(',').map(String::from).collect();
    cells[4] = "1.5".into();
    lines[3] = cells.join(",");
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let o = arena_report(&a);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("vehicle_calibration.csv") && err.contains("line 4") && err.contains("psi1"),
        "{err}"
    );
    // A missing row is named too.
    lines.remove(3);
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let o = arena_report(&a);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("vegetation drive"), "{err}");
}

#[test]
fn bad_arena_settings_exit_2_with_the_key() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("out");
    let base = std::fs::read_to_string(root().join("scenarios/arena_smoke.toml")).unwrap();
    let arena = |extra: &str| base.replace("[arena]\n", &format!("[arena]\n{extra}"));
    let friction = |v: &str| {
        base.replace(
            "vegetation_friction = 0.35\n",
            &format!("vegetation_friction = {v}\n"),
        )
    };
    for (extra, text, needle) in [
        (
            "ramp 0.8",
            arena("ramp_height_m = 0.8\n"),
            "arena.ramp_height_m",
        ),
        (
            "cover -0.2",
            arena("bush_cover = [-0.2, 0.5]\n"),
            "arena.bush_cover",
        ),
        (
            "density -1",
            arena("bush_stem_density = -1.0\n"),
            "arena.bush_stem_density",
        ),
        (
            "goal in band",
            arena("goal_m = [4.8, 2.0]\n"),
            "arena.goal_m",
        ),
        (
            "slopes 2 m",
            arena("ramp_slope_length_m = 2.0\n"),
            "arena.ramp_slope_length_m",
        ),
        (
            "turf mu -0.1",
            friction("-0.1"),
            "vehicle.vegetation_friction",
        ),
        (
            "turf mu nan",
            friction("nan"),
            "vehicle.vegetation_friction",
        ),
        (
            "start on the edge",
            arena("start_m = [0.0, 4.0]\n"),
            "arena.start_m: (0, 4) is 0 m from the arena's edge",
        ),
        (
            "goal near the edge",
            arena("goal_m = [9.5, 4.0]\n"),
            "within navigation.bounds_margin_m",
        ),
        (
            "goal at the start",
            arena("goal_m = [1.0, 4.0]\n"),
            "arena.goal_m: is 0 m from arena.start_m, within navigation.goal_radius_m",
        ),
        (
            "start touching the band",
            arena("start_m = [3.4, 4.0]\n"),
            "less than half the car's footprint diagonal",
        ),
        (
            "turf mu 1e9",
            friction("1e9"),
            "vehicle.vegetation_friction: must be in [0, 2]",
        ),
        (
            "tyre mu 1e9",
            base.replace("friction = 0.7\n", "friction = 1e9\n"),
            "vehicle.friction: must be in [0, 2]",
        ),
        (
            "no calibration heights",
            base.replace("heights_m = [0.0, 0.1, 0.2, 0.3]", "heights_m = []"),
            "arena.calibration.heights_m",
        ),
        (
            "a task on an arena",
            format!(
                "{base}\n[[navigation.task]]\nmap = 2\nstart = [1.0, 4.0]\ngoal = [8.6, 4.0]\n"
            ),
            "navigation.task: an arena's task is arena.start_m and arena.goal_m",
        ),
        (
            "steps on an arena",
            base.replace(
                "duration_s = 3.0",
                "duration_s = 3.0\nstep_heights_m = [0.05]",
            ),
            "arena.calibration.step_heights_m: an arena's calibration drives no steps",
        ),
        (
            "calibration shorter than the start-up cut",
            base.replace("duration_s = 3.0", "duration_s = 1.5"),
            "arena.calibration.duration_s",
        ),
    ] {
        assert_ne!(text, base, "{extra}: the scenario did not change");
        let sc = t.path().join("bad.toml");
        std::fs::write(&sc, text).unwrap();
        let o = run(&[
            "generate",
            "--scenario",
            sc.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra}: {err}");
        assert!(err.contains(needle), "{extra}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(!out.exists());
    }
}

#[test]
fn the_arena_suite_runs_end_to_end_and_report_redraws_its_summary() {
    let t = tempfile::tempdir().unwrap();
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    arena_stage("run", &a, 1);
    arena_stage("run", &b, 2);
    let read = |d: &Path, f: &str| std::fs::read(d.join("arena").join(f)).unwrap();
    for f in ["trials.csv", "summary.csv", "arena.png", "paths.png"] {
        assert!(
            read(&a, f) == read(&b, f),
            "arena/{f} differs between 1 and 2 threads"
        );
    }
    let trials = String::from_utf8(read(&a, "trials.csv")).unwrap();
    let mut lines = trials.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for c in [
        "method",
        "trial",
        "bush_height_m",
        "bush_cover",
        "success",
        "end",
        "time_to_goal_s",
        "path_length_m",
        "route",
        "max_roll_deg",
        "max_pitch_deg",
    ] {
        assert!(header.contains(&c), "trials.csv lacks {c}: {header:?}");
    }
    let col = |n: &str| header.iter().position(|c| *c == n).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // Every method on the same two arenas, with the arena's own bush draws.
    assert_eq!(rows.len(), 2 * 3);
    for r in &rows {
        assert!(["PIETRA", "EVORA", "Physics prior"].contains(&r[col("method")]));
        assert!(["vegetation", "ramp", "floor"].contains(&r[col("route")]));
        assert_eq!(r[col("success")] == "1", r[col("end")] == "success");
        let h: f64 = r[col("bush_height_m")].parse().unwrap();
        assert!((0.05..=0.35).contains(&h));
    }
    let summary = String::from_utf8(read(&a, "summary.csv")).unwrap();
    assert!(summary.starts_with(
        "method,n_trials,success_rate,time_to_goal_mean,time_to_goal_std,n_out_of_bounds,n_roll_violation,n_pitch_violation,n_stuck,n_time_limit,share_vegetation,share_ramp,share_floor"
    ));
    // A damaged arena/trials.csv is refused before anything is redrawn.
    let bad = trials.replacen(",1,success,", ",1,teleported,", 1);
    if bad != trials {
        std::fs::write(a.join("arena/trials.csv"), &bad).unwrap();
        let o = arena_report(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("column 'end': 'teleported'"), "{err}");
    }
    let dropped: String = trials
        .lines()
        .take(rows.len())
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(a.join("arena/trials.csv"), &dropped).unwrap();
    let o = arena_report(&a);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("trials are missing"), "{err}");
    // Impossible values are refused as in navigation/trials.csv, against the scenario.
    // A successful trial's row (the smoke arena's trials may all succeed).
    let stuck = row_where(&trials, "success", "1");
    let failed = set_cell(&trials, stuck, "success", "0");
    let last = rows.len().to_string();
    let cases = [
        (
            set_cell(&trials, stuck, "time_to_goal_s", "nan"),
            "a success needs a time to goal",
        ),
        (
            set_cell(&trials, stuck, "ood_fraction", "1.5"),
            "column 'ood_fraction': 1.5 is outside",
        ),
        (
            set_cell(&trials, stuck, "ood_fraction", "-0.5"),
            "column 'ood_fraction': -0.5",
        ),
        (
            set_cell(&trials, stuck, "final_distance_m", "-1"),
            "column 'final_distance_m': -1",
        ),
        (
            set_cell(&trials, stuck, "final_distance_m", "inf"),
            "column 'final_distance_m': inf",
        ),
        (
            set_cell(&trials, stuck, "bush_height_m", "50"),
            "column 'bush_height_m': 50 is outside",
        ),
        (set_cell(&trials, stuck, "trial", &last), "column 'trial'"),
        (
            set_cell(&failed, stuck, "end", "stuck"),
            "for a failed trial",
        ),
    ];
    for (text, needle) in cases {
        std::fs::write(a.join("arena/trials.csv"), &text).unwrap();
        let o = arena_report(&a);
        let err = expect_exit_2(&o, needle);
        assert!(err.contains("trials.csv"), "{err}");
        assert_eq!(String::from_utf8(read(&a, "summary.csv")).unwrap(), summary);
    }
    std::fs::write(a.join("arena/trials.csv"), &trials).unwrap();
    std::fs::remove_file(a.join("arena/summary.csv")).unwrap();
    let o = arena_report(&a);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8(read(&a, "summary.csv")).unwrap(), summary);
}
