//! ARCHITECTURE.md's invariants that the source text shows, checked on `src/` (each file's code
//! before its `#[cfg(test)] mod tests`): who touches the filesystem, who imports the physics
//! engine and the tensor library, which way the imports go, and who reads the clock.

use std::path::{Path, PathBuf};

mod common;
use common::root;

/// Every `.rs` file under `src/` as (path relative to `src/`, code without its test module).
fn sources() -> Vec<(String, String)> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<(String, String)>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(base, &p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let text = std::fs::read_to_string(&p).unwrap();
                let code = match text.find("#[cfg(test)]\nmod tests") {
                    Some(i) => text[..i].to_string(),
                    None => text,
                };
                let rel = p
                    .strip_prefix(base)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.push((rel, code));
            }
        }
    }
    let src = root().join("src");
    let mut out = Vec::new();
    walk(&src, &src, &mut out);
    assert!(out.len() > 40, "src/ has its modules");
    out
}

/// The files (relative to `src/`) whose code contains `needle`, outside those `allowed` says.
fn offenders(needle: &str, allowed: impl Fn(&str) -> bool) -> Vec<String> {
    sources()
        .into_iter()
        .filter(|(path, code)| !allowed(path) && code.contains(needle))
        .map(|(path, _)| path)
        .collect()
}

#[test]
fn only_the_files_modules_touch_the_filesystem() {
    let allowed = |p: &str| {
        p.starts_with("report/")
            || p.ends_with("/files.rs")
            || [
                "storage.rs",
                "npz.rs",
                "shard.rs",
                "budget.rs",
                "cli.rs",
                "export.rs",
                "config/mod.rs",
                "dataset/store.rs",
                "dataset/import.rs",
                "terrain/import.rs",
            ]
            .contains(&p)
    };
    // The search finds what it looks for (storage writes files).
    assert!(offenders("std::fs", |_| false).contains(&"storage.rs".to_string()));
    for needle in ["std::fs", "fs::", "File::"] {
        assert_eq!(offenders(needle, allowed), Vec::<String>::new(), "{needle}");
    }
    // The benchmarks' domain code does not even ask whether a path exists.
    let domain = |p: &str| !p.ends_with("/domain.rs");
    for needle in [".exists()", ".is_file()", ".is_dir()", "Path"] {
        assert_eq!(offenders(needle, domain), Vec::<String>::new(), "{needle}");
    }
}

#[test]
fn only_sim_imports_the_physics_engine_only_the_learning_code_burn_and_only_external_tract() {
    let sim = |p: &str| p.starts_with("sim/");
    for needle in ["rapier3d", "parry3d"] {
        assert_eq!(offenders(needle, sim), Vec::<String>::new(), "{needle}");
    }
    let learning = |p: &str| p.starts_with("model/") || p.starts_with("train/") || p == "loss.rs";
    assert_eq!(offenders("burn::", learning), Vec::<String>::new());
    // The ONNX runtime sits behind `external` (the `onnx` feature).
    let external = |p: &str| p.starts_with("external/");
    assert_eq!(offenders("tract_onnx", external), Vec::<String>::new());
    assert!(offenders("tract_onnx", |_| false).contains(&"external/tract.rs".to_string()));
}

#[test]
fn imports_go_one_way() {
    // (importer prefix, what it must not import)
    let rules: [(&[&str], &str); 6] = [
        // The domain layers never reach up to the stages, the reports or the CLI.
        (
            &[
                "terrain/", "sim/", "prior/", "risk.rs", "loss.rs", "model/", "plan/", "rng.rs",
            ],
            "crate::bench",
        ),
        (
            &[
                "terrain/", "sim/", "prior/", "risk.rs", "loss.rs", "model/", "plan/", "train/",
                "dataset/", "bench/",
            ],
            "crate::report",
        ),
        (
            &["dataset/", "bench/", "report/", "storage.rs", "shard.rs"],
            "crate::export",
        ),
        (
            &["storage.rs", "npz.rs", "error.rs", "rng.rs"],
            "crate::shard",
        ),
        (
            &[
                "terrain/", "sim/", "prior/", "model/", "train/", "plan/", "dataset/", "bench/",
                "report/",
            ],
            "crate::cli",
        ),
        (&["storage.rs"], "crate::dataset"),
    ];
    for (importers, target) in rules {
        let bad: Vec<String> = sources()
            .into_iter()
            .filter(|(p, code)| importers.iter().any(|i| p.starts_with(i)) && code.contains(target))
            .map(|(p, _)| p)
            .collect();
        assert_eq!(bad, Vec::<String>::new(), "{target}");
    }
}

#[test]
fn the_domain_code_takes_typed_parts_not_the_scenario() {
    // The computing layers take the parts of a scenario they read (the vehicle, the planner's
    // settings, the prior's limits...); only the constructors of those parts (`Drive::of`,
    // `Collection::of`, `Rig::of`) and the prior fit's adapter see a whole `Scenario`.
    let domain = |p: &str| {
        ["sim/", "plan/", "train/", "model/", "prior/", "terrain/"]
            .iter()
            .any(|d| p.starts_with(d))
            && p != "terrain/import.rs"
            || ["loss.rs", "risk.rs", "method.rs", "rng.rs"].contains(&p)
            || p.ends_with("/domain.rs")
            || [
                "dataset/collect.rs",
                "dataset/calibration.rs",
                "dataset/features.rs",
                "dataset/samples.rs",
                "dataset/stats.rs",
            ]
            .contains(&p)
    };
    let allowed = [
        "pub fn of(sc: &'a Scenario)",
        "pub fn fit_prior(sc: &Scenario, d: &Dataset)",
    ];
    let mut bad = Vec::new();
    let mut seen = 0;
    for (path, code) in sources().into_iter().filter(|(p, _)| domain(p)) {
        seen += 1;
        let mut in_use = false;
        for (i, line) in code.lines().enumerate() {
            let t = line.trim_start();
            // `use` declarations (over several lines too) only name the type.
            if t.starts_with("use ") || t.starts_with("pub use ") {
                in_use = true;
            }
            if in_use {
                in_use = !line.contains(';');
                continue;
            }
            if t.starts_with("//") || !line.contains("Scenario") {
                continue;
            }
            if !allowed.iter().any(|a| line.contains(a)) {
                bad.push(format!("{path}:{}: {}", i + 1, line.trim()));
            }
        }
    }
    assert!(seen > 30, "the domain files were found ({seen})");
    assert!(
        bad.is_empty(),
        "domain code reading a whole Scenario:\n{}",
        bad.join("\n")
    );
}

#[test]
fn only_the_cli_reads_the_clock() {
    let cli = |p: &str| p == "cli.rs" || p == "main.rs";
    for needle in [
        "Instant::now",
        "SystemTime",
        "thread_rng",
        "from_entropy",
        "rand::rng()",
    ] {
        assert_eq!(offenders(needle, cli), Vec::<String>::new(), "{needle}");
    }
}
