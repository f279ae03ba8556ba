//! Helpers shared by the integration tests that run the binary.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_pietra")
}

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn run_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(bin());
    c.args(args).current_dir(root());
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("binary runs")
}

pub fn run(args: &[&str]) -> Output {
    run_env(args, &[])
}

/// Every deterministic output file by relative path: all of them except wall-clock timings
/// (`timings.csv` and `results.md`, whose last section quotes them) and the lock. The Rerun
/// recordings are among them: their ids come from the run, not from the clock.
pub fn outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(base: &Path, d: &Path, m: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(base).unwrap().to_string_lossy().to_string();
            if p.is_dir() {
                walk(base, &p, m);
            } else if !(rel == "timings.csv" || rel == "results.md" || rel == ".lock") {
                m.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut m = BTreeMap::new();
    walk(dir, dir, &mut m);
    m
}

pub fn assert_same(a: &BTreeMap<String, Vec<u8>>, b: &BTreeMap<String, Vec<u8>>, what: &str) {
    let ka: Vec<_> = a.keys().collect();
    let kb: Vec<_> = b.keys().collect();
    assert_eq!(ka, kb, "{what}: different files");
    for (k, v) in a {
        assert!(b[k] == *v, "{what}: {k} differs");
    }
}

/// `pietra <stage>` on the smoke scenario into `out`.
pub fn stage(stage: &str, out: &Path) -> Output {
    run(&[
        stage,
        "--scenario",
        "scenarios/smoke.toml",
        "--out",
        out.to_str().unwrap(),
    ])
}

/// `pietra <stage>` on the scenario file `scenario` into `out` (its exit status unchecked).
pub fn stage_on(stage: &str, scenario: &Path, out: &Path) -> Output {
    run(&[
        stage,
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

/// `pietra <stage>` on `scenario` into `out` with `threads` threads; it must succeed.
pub fn run_stage(scenario: &str, stage: &str, out: &Path, threads: usize) -> Output {
    let o = run(&[
        stage,
        "--scenario",
        scenario,
        "--out",
        out.to_str().unwrap(),
        "--threads",
        &threads.to_string(),
    ]);
    assert!(
        o.status.success(),
        "{stage} on {scenario} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// [`run_stage`] on the smoke scenario.
pub fn smoke_stage(stage: &str, out: &Path, threads: usize) -> Output {
    run_stage("scenarios/smoke.toml", stage, out, threads)
}

/// [`run_stage`] on the arena smoke scenario.
pub fn arena_stage(stage: &str, out: &Path, threads: usize) -> Output {
    run_stage("scenarios/arena_smoke.toml", stage, out, threads)
}

/// The output of a run that must succeed.
pub fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Exit 2, one line naming `needle`.
pub fn expect_exit_2(o: &Output, needle: &str) -> String {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(err.contains(needle), "stderr should name '{needle}': {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    err
}

/// The finished smoke suite `pietra run` (made once per test binary).
pub fn reference() -> &'static Path {
    static A: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &A.get_or_init(|| {
        let t = tempfile::tempdir().unwrap();
        let a = t.path().join("A");
        ok(&stage("run", &a));
        (t, a)
    })
    .1
}

/// `csv` (a CSV file's text, header first) with the cell of data row `row` (0 = the line after
/// the header) in column `col` set to `value`.
pub fn set_cell(csv: &str, row: usize, col: &str, value: &str) -> String {
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let c = lines[0]
        .split(',')
        .position(|h| h == col)
        .unwrap_or_else(|| panic!("no column {col}"));
    let mut cells: Vec<&str> = lines[row + 1].split(',').collect();
    cells[c] = value;
    lines[row + 1] = cells.join(",");
    lines.join("\n") + "\n"
}

/// The first data row (0-based) of `csv` whose column `col` is `value`.
pub fn row_where(csv: &str, col: &str, value: &str) -> usize {
    let mut lines = csv.lines();
    let c = lines
        .next()
        .unwrap()
        .split(',')
        .position(|h| h == col)
        .unwrap_or_else(|| panic!("no column {col}"));
    lines
        .position(|l| l.split(',').nth(c) == Some(value))
        .unwrap_or_else(|| panic!("no row with {col} = {value}"))
}

/// `smoke.toml` with `edit` applied, written to `dir/name.toml`.
pub fn smoke_variant(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> String {
    let text = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, edit(text)).unwrap();
    p.to_string_lossy().to_string()
}

/// A CSV file's header and rows, as strings.
pub fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(p).unwrap();
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (h, rows)
}
