//! Sharded runs: the smoke suite split into 3 shards per stage, run one after another
//! and two at a time, gives the unsharded run's files byte for byte; missing shards are named;
//! bad `--shard` values and folders of other settings are refused with exit 2.

use std::path::Path;
use std::process::{Command, Output, Stdio};

mod common;
use common::*;

fn shard_cmd(stage: &str, out: &Path, shard: &str) -> Command {
    let mut c = Command::new(bin());
    c.args([
        stage,
        "--scenario",
        "scenarios/smoke.toml",
        "--out",
        out.to_str().unwrap(),
        "--shard",
        shard,
    ])
    .current_dir(root())
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    c
}

fn shard(stage: &str, out: &Path, shard: &str) -> Output {
    shard_cmd(stage, out, shard).output().expect("binary runs")
}

/// Two shards of a stage at the same time on one folder.
fn two_at_once(stage: &str, out: &Path, a: &str, b: &str) {
    let pa = shard_cmd(stage, out, a).spawn().unwrap();
    let pb = shard_cmd(stage, out, b).spawn().unwrap();
    ok(&pa.wait_with_output().unwrap());
    ok(&pb.wait_with_output().unwrap());
}

#[test]
fn three_shards_give_the_unsharded_files_byte_for_byte() {
    let a = reference();
    let t = tempfile::tempdir().unwrap();
    let b = t.path().join("B");

    // generate: shards 1 and 3 at once; the aggregate then names the missing shard 2.
    two_at_once("generate", &b, "1/3", "3/3");
    let e = expect_exit_2(&stage("generate", &b), "shard 2/3 (map 1)");
    assert!(!e.contains("shard 1/3"), "{e}");
    assert!(
        !b.join("dataset/index.json").exists(),
        "a shard writes no index"
    );
    // A later stage's shard does not start the missing units: it names them.
    expect_exit_2(&shard("learn", &b, "1/3"), "shard 2/3 (map 1)");
    ok(&shard("generate", &b, "2/3"));
    expect_exit_2(&shard("learn", &b, "1/3"), "without --shard");
    ok(&stage("generate", &b));

    // learn: 2/3 alone, then 1/3 and 3/3 at once (after the aggregate refused without them).
    ok(&shard("learn", &b, "2/3"));
    assert!(
        !b.join("learning/runs.csv").exists(),
        "a shard writes no table"
    );
    expect_exit_2(&stage("learn", &b), "shard 1/3");
    expect_exit_2(&shard("navigate", &b, "1/3"), "shard 3/3");
    two_at_once("learn", &b, "1/3", "3/3");
    ok(&stage("learn", &b));

    // navigate: one shard after another.
    for k in ["3/3", "1/3"] {
        ok(&shard("navigate", &b, k));
    }
    expect_exit_2(&stage("navigate", &b), "shard 2/3");
    // A damaged trial of a finished shard: the unsharded run says one thing, the true one (the
    // shards must redo it), and no "redone ... running trial again" it will not do.
    let trial = std::fs::read_dir(b.join("navigation/trials"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|x| x == "bin"))
        .unwrap();
    let good = std::fs::read(&trial).unwrap();
    let mut bad = good.clone();
    let mid = bad.len() / 2;
    bad[mid] ^= 0xff;
    std::fs::write(&trial, &bad).unwrap();
    let e = expect_exit_2(&stage("navigate", &b), "shard 2/3");
    assert!(!e.contains("redone"), "{e}");
    std::fs::write(&trial, &good).unwrap();
    ok(&shard("navigate", &b, "2/3"));
    assert!(!b.join("navigation/trials.csv").exists());
    ok(&stage("navigate", &b));
    ok(&stage("report", &b));

    assert_same(&outputs(a), &outputs(&b), "3 shards per stage vs unsharded");
    let left: Vec<_> = std::fs::read_dir(&b)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with(".lock-"))
        .collect();
    assert!(left.is_empty(), "shard locks left: {left:?}");
}

#[test]
fn bad_shard_values_are_exit_2_naming_the_flag() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("x");
    for stage in ["generate", "learn", "navigate"] {
        for v in ["0/3", "4/3", "1/0", "0/0", "2", "a/3", "1/b", "1/3/3", " "] {
            expect_exit_2(&shard(stage, &out, v), "--shard");
        }
    }
    let o = shard_cmd("learn", &out, "slurm")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    expect_exit_2(&o, "SLURM_ARRAY_TASK_ID");
    assert!(!out.exists(), "nothing is written on a refused flag");
}

#[test]
fn slurm_takes_the_shard_from_the_job_array() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("s");
    let o = shard_cmd("generate", &out, "slurm")
        .env("SLURM_ARRAY_TASK_ID", "2")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .output()
        .unwrap();
    let s = ok(&o);
    assert!(s.contains("--shard 2/3") && s.contains("maps [1]"), "{s}");
    assert!(out.join("maps/map_001.bin").exists());
    assert!(!out.join("maps/map_000.bin").exists());
}

#[test]
fn a_shard_refuses_a_folder_made_by_other_settings() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("o");
    ok(&stage("generate", &out));
    // Other data settings: generate's shard refuses the folder's dataset.
    let text = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    let other = t.path().join("other.toml");
    std::fs::write(&other, text.replace("seed = 7", "seed = 8")).unwrap();
    let run_other = |stage: &str, scenario: &Path| {
        run(&[
            stage,
            "--scenario",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--shard",
            "1/2",
        ])
    };
    expect_exit_2(&run_other("generate", &other), "other settings");
    // A later stage's shard on those maps says that they are another scenario's, not missing.
    expect_exit_2(
        &run_other("learn", &other),
        "maps were made by other settings",
    );
    // Other learning settings: learn's shard refuses the folder its shards began.
    ok(&shard("learn", &out, "1/2"));
    let learn_other = t.path().join("learn-other.toml");
    std::fs::write(
        &learn_other,
        text.replace("max_epochs = 6", "max_epochs = 5"),
    )
    .unwrap();
    expect_exit_2(&run_other("learn", &learn_other), "scenario 'smoke'");
    // A grown sweep is not other settings: its shards work in the same folder.
    let grown = t.path().join("grown.toml");
    std::fs::write(&grown, text.replace("seeds = 2", "seeds = 3")).unwrap();
    ok(&run_other("learn", &grown));
}

#[test]
fn the_slurm_scripts_chain_the_stages_to_the_unsharded_bytes() {
    // A stand-in sbatch (tests/fake-slurm) runs each job at once, array tasks one by one.
    let t = tempfile::tempdir().unwrap();
    let b = t.path().join("B");
    let path = format!(
        "{}:{}",
        root().join("tests/fake-slurm").display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let o = Command::new("bash")
        .arg("scripts/slurm/submit-paper.sh")
        .current_dir(root())
        .env("PATH", path)
        .env("FAKE_SLURM_DIR", t.path().join("slurm"))
        .env("PIETRA", bin())
        .env("SCENARIO", "scenarios/smoke.toml")
        .env("OUT", &b)
        .env("GENERATE_TASKS", "2")
        .env("LEARN_TASKS", "5")
        .env("NAVIGATE_TASKS", "2")
        .output()
        .unwrap();
    let log = std::fs::read_to_string(t.path().join("slurm/log")).unwrap_or_default();
    let s = ok(&o);
    assert_eq!(s.matches("aggregate").count(), 3, "{s}\n{log}");
    assert!(log.contains("--shard 2/5"), "{log}");
    assert_same(
        &outputs(reference()),
        &outputs(&b),
        "SLURM scripts vs unsharded",
    );
}
