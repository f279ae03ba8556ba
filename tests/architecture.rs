//! ARCHITECTURE.md's invariants that the source text shows, checked on `src/` (each file's code
//! with its `#[cfg(test)]` modules cut out): who touches the filesystem, who imports the physics
//! engine and the tensor library, which way the imports go (no cycle between the top-level
//! modules), and who reads the clock.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

mod common;
use common::root;

/// `text` without its `#[cfg(test)]` modules (each cut from its attribute to its closing brace;
/// the code after one is kept). Braces inside strings and comments are not told apart, which
/// the test modules of `src/` do not need.
fn without_tests(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(i) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..i]);
        let after = &rest[i..];
        let Some(open) = after.find('{') else {
            out.push_str(after);
            return out;
        };
        let semi = after.find(';').unwrap_or(after.len());
        if !after[..open].contains("mod ") || semi < open {
            // An attribute on something else than an inline module (or on `mod x;`): kept,
            // search on.
            out.push_str(&after[..1]);
            rest = &after[1..];
            continue;
        }
        let mut depth = 0usize;
        let mut end = after.len();
        for (j, c) in after[open..].char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = open + j + 1;
                        break;
                    }
                }
                _ => {}
            }
        }
        rest = &after[end..];
    }
    out.push_str(rest);
    out
}

/// The top-level modules of the crate that `code` names: `crate::m` anywhere and every
/// `m` of a grouped `use crate::{m, n::x, ...}`; line comments skipped.
fn imports(code: &str) -> BTreeSet<String> {
    let code: String = code
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n");
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = BTreeSet::new();
    for (i, _) in code.match_indices("crate::") {
        let after = &code[i + "crate::".len()..];
        if let Some(group) = after.strip_prefix('{') {
            // Nested groups (`a::{b, c}`) hold items of `a`, not modules of the crate; the
            // group ends at its own closing brace.
            let mut depth = 0i32;
            let mut item = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => {
                        let m = ident(item.trim());
                        if !m.is_empty() && m != "self" {
                            out.insert(m);
                        }
                        break;
                    }
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        let m = ident(item.trim());
                        if !m.is_empty() && m != "self" {
                            out.insert(m);
                        }
                        item.clear();
                    }
                    _ if depth == 0 => item.push(c),
                    _ => {}
                }
            }
        } else {
            let m = ident(after);
            if !m.is_empty() {
                out.insert(m);
            }
        }
    }
    out
}

/// The top-level module a file of `src/` belongs to (`learn/mod.rs` -> `learn`, `rng.rs` ->
/// `rng`).
fn module_of(path: &str) -> String {
    match path.split_once('/') {
        Some((dir, _)) => dir.to_string(),
        None => path.trim_end_matches(".rs").to_string(),
    }
}

/// Every `.rs` file under `src/` as (path relative to `src/`, code without its test modules).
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
                let rel = p
                    .strip_prefix(base)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.push((rel, without_tests(&text)));
            }
        }
    }
    let src = root().join("src");
    let mut out = Vec::new();
    walk(&src, &src, &mut out);
    assert!(out.len() > 40, "src/ has its modules");
    out
}

#[test]
fn the_source_reader_keeps_code_after_a_test_module_and_sees_grouped_imports() {
    // Before: everything after the first test module was dropped, and `use crate::{a, b}`
    // named no module.
    let text = "fn a() {}\n#[cfg(test)]\nmod tests {\n    fn t() { if x { y() } }\n}\n\
                pub mod tensor {\n    use crate::cli;\n}\n#[cfg(test)]\nmod more { fn m() {} }\n";
    let code = without_tests(text);
    assert!(
        code.contains("fn a()") && code.contains("pub mod tensor"),
        "{code}"
    );
    assert!(
        !code.contains("fn t()") && !code.contains("fn m()"),
        "{code}"
    );
    assert!(imports(&code).contains("cli"));
    // An attribute on an item that is not a module keeps the item.
    let kept = without_tests("#[cfg(test)]\nfn helper() { crate::report::x(); }\n");
    assert!(imports(&kept).contains("report"), "{kept}");
    let grouped = imports("use crate::{\n    report::{self, Table},\n    cli, self,\n};\n");
    assert_eq!(
        grouped,
        BTreeSet::from(["report".to_string(), "cli".to_string()])
    );
    assert!(imports("// use crate::cli;\nlet x = 1;").is_empty());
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
            || p.starts_with("storage/")
            || p.starts_with("cli/")
            || p.ends_with("/files.rs")
            || [
                "npz.rs",
                "shard.rs",
                "budget.rs",
                "export.rs",
                "config/mod.rs",
                "config/verti_bench.rs",
                "dataset/store.rs",
                "dataset/import.rs",
                "terrain/import.rs",
            ]
            .contains(&p)
    };
    // The search finds what it looks for (storage writes files).
    assert!(offenders("std::fs", |_| false).contains(&"storage/mod.rs".to_string()));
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
fn only_sim_imports_the_physics_engine_only_the_learning_code_burn_and_only_user_models_tract() {
    let sim = |p: &str| p.starts_with("sim/");
    for needle in ["rapier3d", "parry3d"] {
        assert_eq!(offenders(needle, sim), Vec::<String>::new(), "{needle}");
    }
    let learning =
        |p: &str| p.starts_with("model/") || p.starts_with("train/") || p == "loss/tensor.rs";
    assert_eq!(offenders("burn::", learning), Vec::<String>::new());
    // The ONNX runtime sits behind `user_models` (the `onnx` feature).
    let user_models = |p: &str| p.starts_with("user_models/");
    assert_eq!(offenders("tract_onnx", user_models), Vec::<String>::new());
    assert!(offenders("tract_onnx", |_| false).contains(&"user_models/tract.rs".to_string()));
}

/// The computing layers, by path prefix under `src/`.
const DOMAIN: &[&str] = &[
    "terrain/", "sim/", "bins.rs", "prior/", "risk.rs", "loss/", "model/", "plan/", "rng.rs",
];

/// Which modules may not import which: (importers, by path prefix under `src/`; the module
/// they must not import).
fn rules() -> Vec<(Vec<&'static str>, &'static str)> {
    let with = |extra: &[&'static str]| [DOMAIN, extra].concat();
    vec![
        // The domain layers never reach up to the stages, the reports or the CLI.
        (DOMAIN.to_vec(), "learn"),
        (DOMAIN.to_vec(), "navigate"),
        (
            with(&["train/", "dataset/", "learn/", "navigate/"]),
            "report",
        ),
        (
            vec![
                "dataset/",
                "learn/",
                "navigate/",
                "report/",
                "train/",
                "storage/",
                "shard.rs",
            ],
            "export",
        ),
        (vec!["storage/", "npz.rs", "error.rs", "rng.rs"], "shard"),
        (
            with(&["train/", "dataset/", "learn/", "navigate/", "report/"]),
            "cli",
        ),
        (vec!["storage/", "bins.rs"], "dataset"),
        (vec!["bins.rs"], "prior"),
    ]
}

/// The files of `sources` that break a rule of [`rules`], as "path -> module".
fn broken_rules(sources: &[(String, String)]) -> Vec<String> {
    let mut bad = Vec::new();
    for (importers, target) in rules() {
        for (p, code) in sources {
            if importers.iter().any(|i| p.starts_with(i)) && imports(code).contains(target) {
                bad.push(format!("{p} -> {target}"));
            }
        }
    }
    bad
}

#[test]
fn imports_go_one_way() {
    assert_eq!(broken_rules(&sources()), Vec::<String>::new());
    // The rules catch what they forbid: a grouped import, and the training code reaching for
    // the exporter (a rule that once left `train` out).
    let case = |p: &str, code: &str| broken_rules(&[(p.to_string(), code.to_string())]);
    assert_eq!(
        case("plan/x.rs", "use crate::{risk, navigate::Drive};"),
        ["plan/x.rs -> navigate"]
    );
    assert_eq!(
        case("train/x.rs", "let e = crate::export::x();"),
        ["train/x.rs -> export"]
    );
    assert!(case("cli/x.rs", "use crate::{learn, navigate};").is_empty());
}

/// The import graph between top-level modules: module -> (module it imports -> the files that
/// do).
fn module_graph(sources: &[(String, String)]) -> BTreeMap<String, BTreeMap<String, Vec<String>>> {
    let mut g: BTreeMap<String, BTreeMap<String, Vec<String>>> = BTreeMap::new();
    for (p, code) in sources {
        let from = module_of(p);
        for to in imports(code) {
            if to != from {
                g.entry(from.clone())
                    .or_default()
                    .entry(to)
                    .or_default()
                    .push(p.clone());
            }
        }
    }
    g
}

/// A cycle of `g`, as the modules along it (the first repeated at the end), if it has one.
fn a_cycle(g: &BTreeMap<String, BTreeMap<String, Vec<String>>>) -> Option<Vec<String>> {
    fn visit(
        g: &BTreeMap<String, BTreeMap<String, Vec<String>>>,
        m: &str,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|x| x == m) {
            let mut cycle = path[i..].to_vec();
            cycle.push(m.to_string());
            return Some(cycle);
        }
        if done.contains(m) {
            return None;
        }
        path.push(m.to_string());
        for next in g.get(m).into_iter().flat_map(|e| e.keys()) {
            if let Some(c) = visit(g, next, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(m.to_string());
        None
    }
    let mut done = BTreeSet::new();
    g.keys()
        .find_map(|m| visit(g, m, &mut Vec::new(), &mut done))
}

#[test]
fn no_import_cycle_between_top_level_modules() {
    let g = module_graph(&sources());
    assert!(g.len() > 15, "the graph has the modules ({})", g.len());
    if let Some(c) = a_cycle(&g) {
        let ties: Vec<String> = c
            .windows(2)
            .map(|w| format!("{} -> {} ({})", w[0], w[1], g[&w[0]][&w[1]].join(", ")))
            .collect();
        panic!("an import cycle: {}", ties.join("; "));
    }
    // The search finds a cycle where there is one (the one `dataset` and `prior` had).
    let case = [
        (
            "dataset/import.rs".to_string(),
            "use crate::prior::ParamBins;".to_string(),
        ),
        (
            "prior/fit.rs".to_string(),
            "use crate::{dataset::Dataset, rng};".to_string(),
        ),
    ];
    let c = a_cycle(&module_graph(&case)).expect("a cycle");
    assert_eq!(c, ["dataset", "prior", "dataset"]);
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
            || p.starts_with("loss/")
            || ["risk.rs", "method.rs", "rng.rs", "bins.rs"].contains(&p)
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
    let cli = |p: &str| p.starts_with("cli/") || p == "main.rs";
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

/// The files ARCHITECTURE.md names under "Files over 600 lines of code" (paths under `src/`).
fn named_large_files() -> Vec<String> {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let start = text
        .find("Files over 600 lines of code")
        .expect("ARCHITECTURE.md lists the large files");
    text[start..]
        .lines()
        .skip(1)
        .take_while(|l| l.starts_with("- ") || l.starts_with("  "))
        .filter_map(|l| l.strip_prefix("- `src/"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_string)
        .collect()
}

#[test]
fn no_file_over_600_lines_of_code_but_those_architecture_md_names() {
    let named = named_large_files();
    assert!(!named.is_empty(), "the list was found");
    let sizes: BTreeMap<String, usize> = sources()
        .into_iter()
        .map(|(p, code)| (p, code.lines().count()))
        .collect();
    let over: Vec<String> = sizes
        .iter()
        .filter(|(p, n)| **n > 600 && !named.contains(p))
        .map(|(p, n)| format!("{p}: {n} lines"))
        .collect();
    assert!(over.is_empty(), "over 600 lines, not named: {over:?}");
    // A name that no longer needs its line (or no longer exists) is taken off the list.
    for p in &named {
        assert!(
            sizes.get(p).is_some_and(|&n| n > 600),
            "{p} is named but not over 600 lines"
        );
    }
}
