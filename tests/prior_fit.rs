//! The physics prior fitted to the vehicle and its data (`[prior] fit`), the arena's vehicle
//! calibration drive, and NatPN's fixed warm-up: `fit = "none"` with the plateau warm-up
//! reproduces the smoke outputs made before either existed, the fitted prior is the one every
//! table names, `report` checks the fit's and the calibration's CSVs, bad `[prior]` values are
//! refused with their key.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use common::{expect_exit_2, ok, outputs, reference, root, run, smoke_variant};

fn fnv(bytes: &[u8]) -> u64 {
    pietra::config::fnv1a64(bytes)
}

/// A CSV's text restricted by a manifest rule: `keep=N` its first N columns, then `drop=A,B`
/// without the named ones (names from the kept header).
fn columns(text: &str, rule: &str) -> String {
    let mut keep = usize::MAX;
    let mut drop: Vec<&str> = Vec::new();
    for part in rule.split(' ') {
        if let Some(n) = part.strip_prefix("keep=") {
            keep = n.parse().unwrap();
        } else if let Some(names) = part.strip_prefix("drop=") {
            drop = names.split(',').collect();
        }
    }
    let header: Vec<&str> = text.lines().next().unwrap().split(',').take(keep).collect();
    let cols: Vec<usize> = (0..header.len())
        .filter(|&i| !drop.contains(&header[i]))
        .collect();
    text.lines()
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            cols.iter().map(|&i| c[i]).collect::<Vec<_>>().join(",") + "\n"
        })
        .collect()
}

/// A container file's bytes without what its fingerprint decides: the fingerprint field
/// (after the magic, the format version and the kind) zeroed, the checksum that ends the file
/// dropped. The files whose fingerprint changed by design compare their content so.
fn without_fingerprint(bytes: &[u8]) -> Vec<u8> {
    let kind_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let at = 16 + kind_len;
    let mut b = bytes[..bytes.len() - 8].to_vec();
    b[at..at + 8].fill(0);
    b
}

#[test]
fn fit_none_with_the_plateau_warm_up_reproduces_the_smoke_outputs_made_before_the_fit() {
    let t = tempfile::tempdir().unwrap();
    let sc = smoke_variant(t.path(), "smoke", |s| {
        s.replace("[learning]\n", "[learning]\nwarmup = \"plateau\"\n")
            .replace("[terrain]\n", "[terrain]\ntest_scale = 1.5\n")
            .replace(
                "[navigation]\n",
                "[navigation]\nnoise_sampler = \"ziggurat\"\ncost_to_go = \"straight\"\nmethods = [\"PIETRA\", \"PIETRA+avoid\", \"EVORA\", \"PI\", \"Vanilla\", \"Physics prior\"]\n",
            )
            + "\n[prior]\nfit = \"none\"\n\n[sim]\ncar = \"multibody\"\n"
    });
    // (The car and the sampler of that code, too.)
    // Over a fitted run's folder: its fit's table and figure go with it.
    let out = t.path().join("out");
    copy_dir(reference(), &out);
    assert!(out.join("learning/prior_fit.csv").exists());
    ok(&run(&[
        "run",
        "--scenario",
        &sc,
        "--out",
        out.to_str().unwrap(),
    ]));
    let now = outputs(&out);
    assert!(!out.join("learning/prior_fit.csv").exists());
    assert!(!out.join("learning/prior_fit.png").exists());
    let manifest = std::fs::read_to_string(root().join("tests/data/smoke_outputs.fnv")).unwrap();
    let mut before: BTreeMap<String, Option<(u64, String)>> = BTreeMap::new();
    for l in manifest.lines().filter(|l| !l.starts_with('#')) {
        let mut parts = l.splitn(3, ' ');
        let (h, p) = (parts.next().unwrap(), parts.next().unwrap().to_string());
        let rule = parts.next().unwrap_or("").to_string();
        let entry = (h != "-").then(|| (u64::from_str_radix(h, 16).unwrap(), rule));
        before.insert(p, entry);
    }
    assert_eq!(before.len(), 76);
    for (path, want) in &before {
        let bytes = now.get(path).unwrap_or_else(|| panic!("{path} is missing"));
        let Some((want, rule)) = want else {
            continue;
        };
        let got = if rule.is_empty() {
            fnv(bytes)
        } else if rule == "nofp" {
            fnv(&without_fingerprint(bytes))
        } else {
            fnv(columns(&String::from_utf8(bytes.clone()).unwrap(), rule).as_bytes())
        };
        assert_eq!(
            got, *want,
            "{path} differs from the output made before the fit"
        );
    }
    // (The recordings, reproducible now, were not in the manifest; the references' files are
    // the copied folder's, whose run had the default methods.)
    let reference_files = |k: &str| {
        ["Oracle", "Terrain-blind", "navigation/oracle/"]
            .iter()
            .any(|r| k.contains(r))
    };
    let added: Vec<&String> = now
        .keys()
        .filter(|k| !before.contains_key(*k) && !k.starts_with("navigation/recordings/"))
        .filter(|k| !reference_files(k))
        .collect();
    assert_eq!(
        added,
        [
            "learning/prior_errors.csv",
            "navigation/handover.csv",
            "navigation/paired.csv",
            "navigation/stuck_auroc.csv",
            "navigation/stuck_causes.csv",
        ],
        "new files"
    );
}

#[test]
fn the_smoke_prior_is_fitted_on_training_data_and_every_table_names_it() {
    let a = reference();
    let fit = std::fs::read_to_string(a.join("learning/prior_fit.csv")).unwrap();
    let mut lines = fit.lines();
    assert_eq!(
        lines.next(),
        Some("parameter,value,train_emd2,selected,source,n_rows")
    );
    let mut chosen = BTreeMap::new();
    let mut per_param: BTreeMap<String, usize> = BTreeMap::new();
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        *per_param.entry(c[0].into()).or_default() += 1;
        assert_eq!(c[4], "train");
        if c[3] == "1" {
            chosen.insert(c[0].to_string(), c[1].to_string());
        }
    }
    // The two slope limits over the default 1-90 degree grid; h_max is not fitted on rock maps.
    assert_eq!(per_param.len(), 2);
    assert!(per_param.values().all(|&n| n == 90));
    let priors = std::fs::read_to_string(a.join("learning/priors.csv")).unwrap();
    let head: Vec<&str> = priors.lines().next().unwrap().split(',').collect();
    let phys: Vec<&str> = priors
        .lines()
        .find(|l| l.starts_with("Physics prior"))
        .unwrap()
        .split(',')
        .collect();
    let col = |n: &str| phys[head.iter().position(|h| *h == n).unwrap()];
    assert_eq!(col("s_max_linear_deg"), chosen["s_max_linear_deg"]);
    assert_eq!(col("s_max_angular_deg"), chosen["s_max_angular_deg"]);
    assert_eq!(col("h_max_m"), "0.2");
    assert_eq!(col("w_unif"), "0.2");
    assert!(a.join("learning/prior_fit.png").exists());
    // evidence.csv: the heads' and the prior's validation errors beside each training's, the
    // prior's the same for every seed of a method and the physics prior's (fitted) for PIETRA.
    let ev = pietra::storage::CsvFile::read(&a.join("learning/evidence.csv")).unwrap();
    let (cm, ch, cp, cv) = (
        ev.col("method").unwrap(),
        ev.col("head_val_error").unwrap(),
        ev.col("prior_val_error").unwrap(),
        ev.col("val_error").unwrap(),
    );
    for r in &ev.rows {
        let (h, p, v) = (
            ev.num(&r[ch]).unwrap(),
            ev.num(&r[cp]).unwrap(),
            ev.num(&r[cv]).unwrap(),
        );
        assert!(h.is_finite() && h >= 0.0, "{r:?}");
        match r[cm].as_str() {
            "PI" | "Vanilla" => assert!(p.is_nan() && (h - v).abs() < 1e-5, "{r:?}"),
            _ => assert!(p.is_finite() && p > 0.0, "{r:?}"),
        }
    }
    let prior_of = |m: &str| -> Vec<String> {
        ev.rows
            .iter()
            .filter(|r| r[cm] == m)
            .map(|r| r[cp].clone())
            .collect()
    };
    for m in ["PIETRA", "PP", "EVORA", "UPI"] {
        let v = prior_of(m);
        assert!(v.iter().all(|x| *x == v[0]), "{m}: {v:?}");
    }
    assert_eq!(prior_of("PIETRA")[0], prior_of("PP")[0]);
    assert_eq!(prior_of("EVORA")[0], prior_of("UPI")[0]);
    // The exported sidecars carry the same prior.
    let e = tempfile::tempdir().unwrap();
    let b = e.path().join("A");
    copy_dir(a, &b);
    ok(&run(&[
        "export",
        "--scenario",
        "scenarios/smoke.toml",
        "--out",
        b.to_str().unwrap(),
    ]));
    let side: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(b.join("export/models/PIETRA.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(
        side["physics_prior"]["s_max_linear_deg"]
            .as_f64()
            .unwrap()
            .to_string(),
        chosen["s_max_linear_deg"]
    );
    assert_eq!(side["prior_fit"], "train");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let q = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &q);
        } else if p.file_name().unwrap() != ".lock" {
            std::fs::copy(&p, &q).unwrap();
        }
    }
}

#[test]
fn report_refuses_a_prior_fit_that_did_not_select_its_minimum() {
    let t = tempfile::tempdir().unwrap();
    let b = t.path().join("B");
    copy_dir(reference(), &b);
    let p = b.join("learning/prior_fit.csv");
    let text = std::fs::read_to_string(&p).unwrap();
    // Move the selection of the first curve to its first row (1 degree: not the minimum).
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let param = lines[1].split(',').next().unwrap().to_string();
    for l in lines.iter_mut().skip(1) {
        let mut c: Vec<String> = l.split(',').map(String::from).collect();
        if c[0] == param {
            c[3] = "0".into();
            *l = c.join(",");
        }
    }
    let mut c: Vec<String> = lines[1].split(',').map(String::from).collect();
    c[3] = "1".into();
    lines[1] = c.join(",");
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let o = run(&[
        "report",
        "--scenario",
        "scenarios/smoke.toml",
        "--out",
        b.to_str().unwrap(),
    ]);
    let err = expect_exit_2(&o, "prior_fit.csv");
    assert!(
        err.contains("line 2") && err.contains("lower train_emd2"),
        "{err}"
    );

    // A priors.csv whose physics prior is not the fitted one.
    copy_dir(reference(), &b);
    let p = b.join("learning/priors.csv");
    let text = std::fs::read_to_string(&p).unwrap();
    let bad: String = text
        .lines()
        .map(|l| {
            if l.starts_with("Physics prior") {
                let mut c: Vec<&str> = l.split(',').collect();
                let n = c.len();
                c[n - 4] = "30";
                c.join(",")
            } else {
                l.to_string()
            }
        })
        .map(|l| l + "\n")
        .collect();
    std::fs::write(&p, bad).unwrap();
    let o = run(&[
        "report",
        "--scenario",
        "scenarios/smoke.toml",
        "--out",
        b.to_str().unwrap(),
    ]);
    expect_exit_2(&o, "s_max_linear_deg");
}

#[test]
fn bad_prior_settings_exit_2_naming_the_key_and_write_nothing() {
    let t = tempfile::tempdir().unwrap();
    for (i, (body, key)) in [
        ("fit = \"validation\"", "prior.fit"),
        ("s_max_grid_deg = []", "prior.s_max_grid_deg"),
        ("s_max_grid_deg = [-5.0, 10.0]", "prior.s_max_grid_deg[0]"),
        ("h_max_grid_m = [0.0]", "prior.h_max_grid_m[0]"),
        (
            "fit = \"validated\"\n[prior.calibration]\nslopes_deg = []",
            "prior.calibration.slopes_deg",
        ),
        (
            "fit = \"calibration\"\n[prior.calibration]\nduration_s = 0.5",
            "prior.calibration.duration_s",
        ),
        (
            "fit = \"calibration\"\n[prior.calibration]\nstep_heights_m = [0.1, 0.0]",
            "prior.calibration.step_heights_m[1]",
        ),
        (
            "fit = \"validated\"\n[prior.calibration]\nstep_heights_m = [0.2, nan]",
            "prior.calibration.step_heights_m[1]",
        ),
        (
            "fit = \"validated\"\n[prior.calibration]\nstep_heights_m = [0.2, 0.2]",
            "prior.calibration.step_heights_m[1]",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let sc = smoke_variant(t.path(), &format!("bad{i}"), |s| {
            s + "\n[prior]\n" + body + "\n"
        });
        let out = t.path().join(format!("out{i}"));
        let o = run(&["run", "--scenario", &sc, "--out", out.to_str().unwrap()]);
        expect_exit_2(&o, key);
        assert!(!out.exists(), "{key}: the run wrote {}", out.display());
    }
}

#[test]
fn report_messages_name_the_changed_grid_value_the_missing_models_and_a_readable_bound() {
    let t = tempfile::tempdir().unwrap();
    let report = |b: &Path| {
        run(&[
            "report",
            "--scenario",
            "scenarios/smoke.toml",
            "--out",
            b.to_str().unwrap(),
        ])
    };
    // One grid value changed: the line, the value and the grid's own value are named.
    let b = t.path().join("B1");
    copy_dir(reference(), &b);
    let p = b.join("learning/prior_fit.csv");
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, common::set_cell(&text, 4, "value", "5.5")).unwrap();
    let err = expect_exit_2(&report(&b), "prior_fit.csv");
    assert!(
        err.contains("line 6") && err.contains("5.5 is not the scenario's grid value 5"),
        "{err}"
    );
    // An external.csv in a run whose scenario has no [[models]].
    let b = t.path().join("B2");
    copy_dir(reference(), &b);
    std::fs::write(b.join("learning/external.csv"), "method\nMyNet\n").unwrap();
    let err = expect_exit_2(&report(&b), "external.csv");
    assert!(err.contains("the scenario has no user models"), "{err}");
    // A range whose end is f64::MAX prints it in exponent form, not as 309 digits.
    let b = t.path().join("B3");
    copy_dir(reference(), &b);
    let p = b.join("learning/runs.csv");
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, common::set_cell(&text, 0, "val_error", "-1")).unwrap();
    let err = expect_exit_2(&report(&b), "runs.csv");
    assert!(err.contains("outside [0, 1.7976931348623157e308]"), "{err}");
}

#[test]
fn report_checks_prior_errors_and_the_fits_counts_before_it_writes_anything() {
    let t = tempfile::tempdir().unwrap();
    let report = |b: &Path| {
        run(&[
            "report",
            "--scenario",
            "scenarios/smoke.toml",
            "--out",
            b.to_str().unwrap(),
        ])
    };
    let pe = "learning/prior_errors.csv";
    let text = std::fs::read_to_string(reference().join(pe)).unwrap();
    let fit = std::fs::read_to_string(reference().join("learning/prior_fit.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let fitted = common::row_where(&text, "prior", "fitted");
    // (file, its damaged text, what the one line names)
    let cases: Vec<(&str, String, &str)> = vec![
        (pe, common::set_cell(&text, 0, "psi1", "hello"), "'hello'"),
        (
            pe,
            common::set_cell(&text, 0, "n_samples", "-7"),
            "n_samples",
        ),
        (
            pe,
            common::set_cell(&text, 0, "mean", "nan"),
            "column 'mean'",
        ),
        (
            pe,
            common::set_cell(&text, 0, "psi3", "nan"),
            "column 'mean'",
        ),
        (
            pe,
            common::set_cell(&text, 0, "n_samples", "3"),
            "n_samples",
        ),
        (
            pe,
            common::set_cell(&text, fitted, "s_max_linear_deg", "31"),
            "the fitted limits have",
        ),
        (
            pe,
            lines[..lines.len() - 1].join("\n") + "\n",
            "are missing",
        ),
        (pe, format!("{text}{}\n", lines[1]), "listed twice"),
        (
            "learning/prior_fit.csv",
            common::set_cell(&fit, 0, "n_rows", "99999"),
            "the train rows number",
        ),
        (
            "learning/prior_fit.csv",
            common::set_cell(&fit, 0, "source", "calibration"),
            "fitted on 'train' rows",
        ),
        (pe, columns(&text, "drop=psi2"), "column 'psi2' is missing"),
    ];
    // What report redraws: none of it may be written when a check fails.
    let drawn = [
        "dataset/unevenness.png",
        "learning/table1.md",
        "learning/binned.png",
        "navigation/summary.csv",
        "navigation/navigation.png",
        "results.md",
    ];
    for (i, (file, bad, needle)) in cases.into_iter().enumerate() {
        let b = t.path().join(format!("B{i}"));
        copy_dir(reference(), &b);
        std::fs::write(b.join(file), &bad).unwrap();
        for d in drawn {
            std::fs::remove_file(b.join(d)).unwrap();
        }
        let err = expect_exit_2(&report(&b), file.rsplit('/').next().unwrap());
        assert!(err.contains(needle), "case {i}: {err}");
        let written: Vec<&str> = drawn.into_iter().filter(|d| b.join(d).exists()).collect();
        assert!(
            written.is_empty(),
            "case {i}: {written:?} written before the check"
        );
    }
}

/// The rows of a CSV as maps from column name to value.
fn rows_of(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            head.iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

/// The step drives of the validated smoke variant (0.1, 0.28 and 0.4 m at 2 m/s): the car
/// climbs the two lower steps and stalls at the 0.4 m one, losing more speed the taller the step;
/// a wheel's slope input is at most the closed form atan(h / 2r) of central differences one
/// wheel radius either side of it, and reaches it. Returns the number of rows.
fn step_rows_are_the_prior_inputs_of_the_step(out: &Path) -> usize {
    let rows = rows_of(&out.join("dataset/step_calibration.csv"));
    let r_wheel = pietra::config::VehicleConfig::default().wheel_radius_m;
    let mut lowest = Vec::new();
    for h in ["0.1", "0.28", "0.4"] {
        let drive: Vec<&BTreeMap<String, String>> =
            rows.iter().filter(|r| r["height_m"] == h).collect();
        assert!(!drive.is_empty(), "no rows at {h} m");
        let climbed = h != "0.4";
        assert!(
            drive
                .iter()
                .all(|r| r["climbed"] == if climbed { "1" } else { "0" }),
            "{h}"
        );
        let closed = (h.parse::<f64>().unwrap() / (2.0 * r_wheel))
            .atan()
            .to_degrees();
        let slopes: Vec<f64> = drive
            .iter()
            .flat_map(|r| (1..=4).map(|w| r[&format!("slope_w{w}_deg")].parse::<f64>().unwrap()))
            .collect();
        let top = slopes.iter().cloned().fold(0.0, f64::max);
        assert!(top <= closed + 1e-3, "{h} m: {top} above {closed}");
        if climbed {
            assert!(top > closed - 1e-3, "{h} m: {top} never reaches {closed}");
        }
        let psi: Vec<f64> = drive.iter().map(|r| r["psi1"].parse().unwrap()).collect();
        lowest.push(psi.iter().cloned().fold(1.0, f64::min));
    }
    assert!(
        lowest[0] > 0.8 && lowest[1] < lowest[0] && lowest[2] < 0.5,
        "{lowest:?}"
    );
    rows.len()
}

#[test]
fn a_validated_prior_keeps_the_fit_with_the_lower_validation_ood_error() {
    let t = tempfile::tempdir().unwrap();
    let cal_section = "\n[prior.calibration]\nslopes_deg = [0.0, 10.0, 20.0, 30.0, 40.0]\nstep_heights_m = [0.1, 0.28, 0.4]\n";
    let sc = smoke_variant(t.path(), "validated", |s| {
        s + "\n[prior]\nfit = \"validated\"" + cal_section
    });
    let out = t.path().join("out");
    let o = out.to_str().unwrap();
    ok(&run(&["generate", "--scenario", &sc, "--out", o]));
    // The rock-map car's ramp drive: every slope once, progress falling to nothing on the
    // steepest ramp (the car climbs about 28 degrees; docs/learning.md).
    let ramps = rows_of(&out.join("dataset/slope_calibration.csv"));
    let slopes: Vec<&str> = ramps.iter().map(|r| r["slope_deg"].as_str()).collect();
    assert_eq!(slopes, ["0", "10", "20", "30", "40"]);
    let psi1: Vec<f64> = ramps.iter().map(|r| r["psi1"].parse().unwrap()).collect();
    assert!(psi1[0] > 0.9 && psi1[4] < 0.1, "{psi1:?}");
    let steps = step_rows_are_the_prior_inputs_of_the_step(&out);
    ok(&run(&["learn", "--scenario", &sc, "--out", o]));
    let l = out.join("learning");
    let cands = rows_of(&l.join("prior_source.csv"));
    assert_eq!(cands.len(), 2);
    assert_eq!(
        (cands[0]["source"].as_str(), cands[1]["source"].as_str()),
        ("train", "calibration")
    );
    let score = |r: &BTreeMap<String, String>| r["val_ood_mean"].parse::<f64>().unwrap();
    let want = usize::from(score(&cands[1]) < score(&cands[0]));
    for (k, c) in cands.iter().enumerate() {
        assert_eq!(c["chosen"], if k == want { "1" } else { "0" }, "{cands:?}");
        let mean = 0.5
            * (c["val_ood_psi1"].parse::<f64>().unwrap()
                + c["val_ood_psi2"].parse::<f64>().unwrap());
        assert!((mean - score(c)).abs() < 2e-6, "{c:?}");
    }
    // The chosen candidate is the prior every table names, fitted on its own rows.
    let chosen = &cands[want];
    let fit = rows_of(&l.join("prior_fit.csv"));
    assert!(fit.iter().all(|r| r["source"] == chosen["source"]));
    let n_ramps = ramps.len().to_string();
    // The linear limit's rows: the ramps' straight drives and the step drives' samples.
    let n_linear = (ramps.len() + steps).to_string();
    let counts_are_the_calibrations = |fit: &[BTreeMap<String, String>]| {
        fit.iter().all(|r| {
            r["source"] == "calibration"
                && r["n_rows"]
                    == if r["parameter"] == "s_max_linear_deg" {
                        n_linear.as_str()
                    } else {
                        n_ramps.as_str()
                    }
        })
    };
    if chosen["source"] == "calibration" {
        assert!(counts_are_the_calibrations(&fit), "{fit:?}");
    }
    let priors = rows_of(&l.join("priors.csv"));
    let phys = priors
        .iter()
        .find(|r| r["method"] == "Physics prior")
        .unwrap();
    for k in ["s_max_linear_deg", "s_max_angular_deg"] {
        assert_eq!(phys[k], chosen[k], "{k}");
    }
    // prior_errors.csv has both candidates, and the chosen one's errors are the fitted prior's.
    let errs = rows_of(&l.join("prior_errors.csv"));
    let pick = |p: &str| -> Vec<String> {
        errs.iter()
            .filter(|r| r["prior"] == p)
            .map(|r| format!("{}/{}/{}", r["split"], r["subset"], r["mean"]))
            .collect()
    };
    let name = format!("candidate_{}", chosen["source"]);
    assert_eq!(pick(&name), pick("fitted"));
    assert_eq!(pick("candidate_train").len(), 9);
    assert_eq!(pick("candidate_calibration").len(), 9);
    ok(&run(&["report", "--scenario", &sc, "--out", o]));
    assert!(out.join("dataset/vehicle_calibration.png").exists());
    // Other calibration settings than the dataset's: learn refuses to fit to the old drive.
    let other = smoke_variant(t.path(), "validated_other", |s| {
        s + "\n[prior]\nfit = \"validated\"\n[prior.calibration]\nslopes_deg = [0.0, 20.0]\n"
    });
    expect_exit_2(
        &run(&["learn", "--scenario", &other, "--out", o]),
        "prior.calibration",
    );
    let other_steps = smoke_variant(t.path(), "validated_other_steps", |s| {
        s + "\n[prior]\nfit = \"validated\"\n[prior.calibration]\nslopes_deg = [0.0, 10.0, 20.0, 30.0, 40.0]\nstep_heights_m = [0.1]\n"
    });
    expect_exit_2(
        &run(&["learn", "--scenario", &other_steps, "--out", o]),
        "prior.calibration",
    );
    // A calibration fit alone: both slope limits from the calibration rows.
    let cal = smoke_variant(t.path(), "calibrated", |s| {
        s + "\n[prior]\nfit = \"calibration\"" + cal_section
    });
    ok(&run(&["learn", "--scenario", &cal, "--out", o]));
    let fit = rows_of(&l.join("prior_fit.csv"));
    assert!(counts_are_the_calibrations(&fit), "{fit:?}");
    assert!(!l.join("prior_source.csv").exists());
}
