//! End-to-end tests of the real binary on the smoke scenario: outputs, determinism across runs
//! and thread counts, resumption, and bad input.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::{arena_stage, bin, outputs, read_csv, root, run, run_stage, smoke_stage};

fn generate(out: &Path, threads: usize) -> Output {
    smoke_stage("generate", out, threads)
}

/// The dataset stage's output files, by relative path.
fn dataset_outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    for sub in ["dataset", "maps", "trajectories"] {
        for e in std::fs::read_dir(dir.join(sub)).unwrap() {
            let p = e.unwrap().path();
            m.insert(
                format!("{sub}/{}", p.file_name().unwrap().to_string_lossy()),
                std::fs::read(&p).unwrap(),
            );
        }
    }
    m
}

#[test]
fn smoke_generate_end_to_end_is_deterministic_across_runs_and_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    generate(&a, 1);
    generate(&b, 2);
    let (oa, ob) = (dataset_outputs(&a), dataset_outputs(&b));
    assert!(
        oa.len() >= 3 + 3 + 3 + 7,
        "files: {:?}",
        oa.keys().collect::<Vec<_>>()
    );
    for (k, v) in &oa {
        assert!(ob.get(k) == Some(v), "{k} differs between 1 and 2 threads");
    }
    assert_eq!(oa.keys().collect::<Vec<_>>(), ob.keys().collect::<Vec<_>>());

    // Public columns.
    let (h, rows) = read_csv(&a.join("dataset/summary.csv"));
    for col in ["split", "n_samples", "n_id", "n_ood"] {
        assert!(h.iter().any(|c| c == col), "summary.csv lacks {col}");
    }
    assert_eq!(
        rows.iter().map(|r| r[0].as_str()).collect::<Vec<_>>(),
        ["train", "val", "test"]
    );
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    for r in &rows {
        let (n, id, ood): (usize, usize, usize) = (
            r[col("n_samples")].parse().unwrap(),
            r[col("n_id")].parse().unwrap(),
            r[col("n_ood")].parse().unwrap(),
        );
        assert!(n > 0 && id + ood == n);
    }
    let (h, rows) = read_csv(&a.join("dataset/episodes.csv"));
    for c in ["map", "split", "trial", "end_reason", "duration_s"] {
        assert!(h.iter().any(|x| x == c), "episodes.csv lacks {c}");
    }
    assert_eq!(rows.len(), 9);

    // The targets are not degenerate (a broken simulator gives traction 1 and roll 0 always).
    let d = pietra::dataset::Dataset::load(&a, None).unwrap();
    let t = &d.samples.targets;
    let psi1: Vec<f32> = t.chunks(4).map(|c| c[0]).collect();
    let roll_max = t.chunks(4).map(|c| c[2]).fold(0.0f32, f32::max);
    let mean = psi1.iter().sum::<f32>() / psi1.len() as f32;
    let std = (psi1.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / psi1.len() as f32).sqrt();
    assert!(std > 0.01, "psi1 barely varies: std {std}");
    assert!(roll_max.to_degrees() > 1.0, "roll never exceeds 1 degree");
    assert!(d.samples.features.iter().all(|v| v.is_finite()));
}

#[test]
fn rerun_skips_finished_maps_and_redoes_corrupt_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    generate(&a, 2);
    let before = dataset_outputs(&a);
    let o = generate(&a, 2);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("maps made 0 / reused 3; trials run 0"),
        "{text}"
    );
    assert_eq!(dataset_outputs(&a), before);
    // A corrupt samples file is noticed and the map's trials run again, to the same bytes.
    let p = a.join("dataset/map_001.bin");
    let mut bytes = std::fs::read(&p).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xff;
    std::fs::write(&p, bytes).unwrap();
    let o = generate(&a, 2);
    assert!(String::from_utf8_lossy(&o.stdout).contains("trials run 3 (1 maps)"));
    assert!(String::from_utf8_lossy(&o.stderr).contains("checksum"));
    assert_eq!(dataset_outputs(&a), before);
}

fn expect_bad_input(args: &[&str], needle: &str, out: &Path) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "args {args:?}: stderr {err}");
    assert!(err.contains(needle), "stderr should name '{needle}': {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(
        !out.exists(),
        "{} was written despite the error",
        out.display()
    );
}

#[test]
fn bad_input_gives_one_line_exit_2_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let base = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    let cases: &[(&str, &str, &str)] = &[
        ("unknown", "[sim]\nwarp_drive = true\n", "warp_drive"),
        ("negative", "", "terrain.size_m"),
        ("zero", "", "trials.per_map"),
        ("nan", "[dataset]\nsample_hz = nan\n", "dataset.sample_hz"),
        (
            "missing_map",
            "[[user_map]]\npath = \"no_such_map.csv\"\ncell_m = 0.1\nheight_scale_m = 1.0\nsplit = \"test\"\n",
            "no_such_map.csv",
        ),
    ];
    for (name, extra, needle) in cases {
        let text = match *name {
            "negative" => base.replace("size_m = 24.0", "size_m = -24.0"),
            "zero" => base.replace("per_map = 3", "per_map = 0"),
            _ => format!("{base}{extra}"),
        };
        let sc = tmp.path().join(format!("{name}.toml"));
        std::fs::write(&sc, text).unwrap();
        expect_bad_input(
            &["generate", "--scenario", sc.to_str().unwrap(), "--out", o],
            needle,
            &out,
        );
    }
    // A map file with a NaN.
    let csv = tmp.path().join("nan_map.csv");
    let row = vec!["0.0"; 200].join(",");
    let mut grid: Vec<String> = vec![row.clone(); 200];
    grid[17] = row.replacen("0.0", "NaN", 1);
    std::fs::write(&csv, grid.join("\n")).unwrap();
    let sc = tmp.path().join("nanmap.toml");
    std::fs::write(&sc, format!("{base}[[user_map]]\npath = \"nan_map.csv\"\ncell_m = 0.2\nheight_scale_m = 1.0\nsplit = \"test\"\n")).unwrap();
    expect_bad_input(
        &["generate", "--scenario", sc.to_str().unwrap(), "--out", o],
        "row 18, column 1",
        &out,
    );
    // A missing scenario file.
    expect_bad_input(
        &["generate", "--scenario", "scenarios/none.toml", "--out", o],
        "none.toml",
        &out,
    );
}

#[test]
fn corrupt_dataset_file_is_refused_with_its_name() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    generate(&a, 2);
    let p = a.join("dataset/map_002.bin");
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() - 100]).unwrap();
    let e = pietra::dataset::Dataset::load(&a, None).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("map_002.bin"), "{e}");
    std::fs::remove_file(a.join("dataset/index.json")).unwrap();
    let e = pietra::dataset::Dataset::load(&a, None).unwrap_err();
    assert!(e.to_string().contains("index.json"), "{e}");
}

#[cfg(feature = "rerun")]
#[test]
fn rerun_recording_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let rrd = tmp.path().join("gen.rrd");
    let o = run(&[
        "generate",
        "--scenario",
        "scenarios/smoke.toml",
        "--out",
        out.to_str().unwrap(),
        "--rerun",
        rrd.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&rrd).unwrap();
    assert_eq!(&bytes[..4], b"RRF2", "not a Rerun file");
    // The same recording to the byte from a second run (ids from the run, not the clock).
    let again = tmp.path().join("again.rrd");
    let o = run(&[
        "generate",
        "--scenario",
        "scenarios/smoke.toml",
        "--out",
        out.to_str().unwrap(),
        "--rerun",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::read(&again).unwrap() == bytes,
        "the recordings differ"
    );
    // Three terrain meshes (about 2,400 vertices each) and nine trials.
    assert!(
        bytes.len() > 50_000,
        "recording is only {} bytes",
        bytes.len()
    );
    // Rerun's own decoder (the one its viewer loads files with) reads the file to its end: the
    // recording's info first, then one chunk per entity.
    use re_sdk::external::re_log_types::LogMsg;
    let msgs: Vec<LogMsg> = re_log_encoding::DecoderApp::decode_eager(bytes.as_slice())
        .expect("an RRD stream")
        .collect::<Result<_, _>>()
        .expect("every message decodes");
    assert!(
        matches!(msgs.first(), Some(LogMsg::SetStoreInfo(_))),
        "{msgs:?}"
    );
    let chunks = msgs
        .iter()
        .filter(|m| matches!(m, LogMsg::ArrowMsg(..)))
        .count();
    assert!(chunks >= 3 + 9, "{chunks} chunks");
    assert!(msgs.iter().all(|m| m.store_id() == msgs[0].store_id()));
    footer_indexes_the_chunks(&bytes, &msgs);
    // A damaged file is refused by the same decoder: the check above can fail.
    let mut bad = bytes.clone();
    let mid = bad.len() / 2;
    bad.truncate(mid);
    let read = re_log_encoding::DecoderApp::decode_eager(bad.as_slice())
        .map(|it| it.collect::<Result<Vec<LogMsg>, _>>());
    assert!(
        !matches!(read, Ok(Ok(ref m)) if m.len() == msgs.len()),
        "a truncated recording decoded whole"
    );
}

/// The recording `bytes` (decoded as `msgs`) has Rerun's footer: one manifest, of the one
/// recording, that lists every chunk of the stream in order, static or not as the chunk is,
/// with the schema's columns in name order (what makes the footer's bytes reproducible).
fn footer_indexes_the_chunks(bytes: &[u8], msgs: &[re_sdk::external::re_log_types::LogMsg]) {
    use re_sdk::external::arrow::array::{Array, BooleanArray, FixedSizeBinaryArray};
    use re_sdk::external::re_log_types::LogMsg;
    let footer = pietra::report::rerun::read_footer(bytes)
        .expect("a valid footer")
        .expect("the recording has a footer");
    assert_eq!(footer.manifests.len(), 1);
    let (store, m) = footer.manifests.iter().next().unwrap();
    assert_eq!(Some(store), msgs.first().map(|x| x.store_id()));
    let chunks: Vec<_> = msgs
        .iter()
        .filter_map(|x| match x {
            LogMsg::ArrowMsg(_, a) => Some(re_sdk::log::Chunk::from_arrow_msg(a).expect("a chunk")),
            _ => None,
        })
        .collect();
    let col = |name: &str| {
        m.data
            .column_by_name(name)
            .unwrap_or_else(|| panic!("{name}"))
    };
    let ids = col("chunk_id")
        .as_any()
        .downcast_ref::<FixedSizeBinaryArray>()
        .expect("chunk ids");
    assert_eq!(ids.len(), chunks.len());
    let statics = col("chunk_is_static")
        .as_any()
        .downcast_ref::<BooleanArray>()
        .expect("static flags");
    for (i, c) in chunks.iter().enumerate() {
        assert_eq!(ids.value(i), c.id().as_u128().to_be_bytes(), "chunk {i}");
        assert_eq!(statics.value(i), c.is_static(), "chunk {i}");
    }
    let names: Vec<&str> = m
        .sorbet_schema
        .fields()
        .iter()
        .map(|f| f.name().as_str())
        .collect();
    assert!(names.windows(2).all(|w| w[0] <= w[1]), "{names:?}");
}

/// Rerun's own verifier, `rerun rrd verify`, on `files`: the CLI at `PIETRA_RERUN_CLI` (CI
/// installs the `rerun-sdk` of the version the build pins and sets it), or `rerun` on the
/// path; without either the check is reported as not run, except under CI, where it fails.
fn rerun_verify(files: &[PathBuf]) {
    let cli = std::env::var("PIETRA_RERUN_CLI").unwrap_or_else(|_| "rerun".into());
    let version = Command::new(&cli).arg("--version").output().ok();
    let Some(version) = version.filter(|o| o.status.success()) else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must provide `rerun` (PIETRA_RERUN_CLI)"
        );
        eprintln!("rerun rrd verify not run: no `rerun` CLI (set PIETRA_RERUN_CLI)");
        return;
    };
    let lock = std::fs::read_to_string(root().join("Cargo.lock")).unwrap();
    let at = lock
        .find("name = \"re_sdk\"\nversion = \"")
        .expect("re_sdk in Cargo.lock");
    let pinned = lock[at..].split('"').nth(3).unwrap();
    let text = String::from_utf8_lossy(&version.stdout).to_string();
    assert!(
        text.starts_with(&format!("rerun-cli {pinned} ")),
        "the CLI is not the pinned SDK's {pinned}: {text}"
    );
    let o = Command::new(&cli)
        .args(["rrd", "verify"])
        .args(files)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "rerun rrd verify: {err}");
    assert!(
        err.contains(&format!("{} files verified without error", files.len()))
            || (files.len() == 1 && err.contains("1 file verified without error")),
        "{err}"
    );
}

/// The `.rrd` files under `dir`, sorted.
fn recordings_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "rrd"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_recording_passes_rerun_rrd_verify() {
    let tmp = tempfile::tempdir().unwrap();
    let (s, a) = (tmp.path().join("s"), tmp.path().join("a"));
    let gen_rrd = tmp.path().join("gen.rrd");
    let o = run(&[
        "generate",
        "--scenario",
        "scenarios/smoke.toml",
        "--out",
        s.to_str().unwrap(),
        "--rerun",
        gen_rrd.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    navigate(&s, 2);
    arena_stage("navigate", &a, 2);
    let mut files = vec![gen_rrd];
    files.extend(recordings_in(&s.join("navigation/recordings")));
    files.extend(recordings_in(&a.join("navigation/recordings")));
    assert_eq!(files.len(), 1 + 8 + 3, "{files:?}");
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        let msgs: Vec<re_sdk::external::re_log_types::LogMsg> =
            re_log_encoding::DecoderApp::decode_eager(bytes.as_slice())
                .expect("an RRD stream")
                .collect::<Result<_, _>>()
                .expect("every message decodes");
        footer_indexes_the_chunks(&bytes, &msgs);
    }
    rerun_verify(&files);
}

fn learn(out: &Path, threads: usize) -> Output {
    smoke_stage("learn", out, threads)
}

#[test]
fn smoke_learn_end_to_end_is_deterministic_resumable_and_names_its_methods() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    learn(&a, 1);
    learn(&b, 2);
    let files = [
        "runs.csv",
        "table1.csv",
        "table2.csv",
        "table1.md",
        "table2.md",
        "evidence.csv",
        "binned.csv",
        "auroc.csv",
        "calibration.csv",
    ];
    for f in files {
        let (x, y) = (
            std::fs::read(a.join("learning").join(f)).unwrap(),
            std::fs::read(b.join("learning").join(f)).unwrap(),
        );
        assert!(x == y, "learning/{f} differs between 1 and 2 threads");
    }
    // Same seeds: identical weights, whatever the thread count.
    for e in std::fs::read_dir(a.join("learning/models")).unwrap() {
        let p = e.unwrap().path();
        let q = b.join("learning/models").join(p.file_name().unwrap());
        assert!(
            std::fs::read(&p).unwrap() == std::fs::read(&q).unwrap(),
            "{} differs",
            p.display()
        );
    }
    // The smoke test split has no ID sample and Phys-if-OOD no sum of four: the Markdown tables
    // say "-" there, never "NaN".
    for f in ["table1.md", "table2.md"] {
        let md = std::fs::read_to_string(a.join("learning").join(f)).unwrap();
        assert!(
            md.contains("| - |") && !md.contains("NaN"),
            "learning/{f}:\n{md}"
        );
    }
    let (h, rows) = read_csv(&a.join("learning/table1.csv"));
    assert_eq!(
        h,
        [
            "method",
            "overall_mean",
            "overall_std",
            "id_mean",
            "id_std",
            "ood_mean",
            "ood_std",
            "overall_sum_mean",
            "overall_sum_std",
            "id_sum_mean",
            "id_sum_std",
            "ood_sum_mean",
            "ood_sum_std",
            "psi1_mean",
            "psi2_mean",
            "psi3_mean",
            "psi4_mean",
            "seeds_learned",
            "n_seeds",
        ]
    );
    // The sum of four is four times the mean of four (every parameter has test targets), and
    // the per-parameter means average to the mean of four.
    for r in &rows {
        let v = |i: usize| r[i].parse::<f64>().unwrap();
        assert!((v(7) - 4.0 * v(1)).abs() < 1e-3, "{r:?}");
        assert!(
            ((v(13) + v(14) + v(15) + v(16)) / 4.0 - v(1)).abs() < 1e-3,
            "{r:?}"
        );
    }
    // Seeds learned: for the evidential rows only, and never more than the seeds.
    for r in &rows {
        let evidential = r[0] == "PIETRA" || r[0] == "EVORA";
        assert_eq!(r[17] != "nan", evidential, "{r:?}");
        if evidential {
            assert!(r[17].parse::<usize>().unwrap() <= r[18].parse::<usize>().unwrap());
        }
    }
    // evidence.csv: one row per training with its documented columns, `learned` by its rule.
    let (h, ev) = read_csv(&a.join("learning/evidence.csv"));
    assert_eq!(
        h[..11],
        [
            "method",
            "lr",
            "kappa",
            "w_ent",
            "seed",
            "train_log_n_median",
            "val_id_log_n_median",
            "test_id_log_n_median",
            "test_ood_log_n_median",
            "val_error",
            "learned"
        ]
    );
    assert_eq!(ev.len(), 12);
    for r in &ev {
        let plain = r[0] == "PI" || r[0] == "Vanilla";
        assert_eq!(r[6] == "nan", plain, "{r:?}");
        if !plain {
            // Learned: evidence at least ln(2 n_prior) and an error at most 80 % of the prior's.
            let num = |name: &str| -> f64 {
                r[h.iter().position(|c| c == name).unwrap()]
                    .parse()
                    .unwrap()
            };
            let ok = num("val_id_log_n_median") >= 24f64.ln()
                && num("val_error") <= 0.8 * num("prior_val_error");
            assert_eq!(r[10], if ok { "1" } else { "0" }, "{r:?}");
        }
    }
    assert_eq!(
        rows.iter().map(|r| r[0].as_str()).collect::<Vec<_>>(),
        [
            "PIETRA",
            "PI",
            "Vanilla",
            "EVORA",
            "Physics prior",
            "Uniform prior"
        ]
    );
    let (_, rows) = read_csv(&a.join("learning/table2.csv"));
    assert_eq!(
        rows.iter().map(|r| r[0].as_str()).collect::<Vec<_>>(),
        ["PP+UPI", "UPI", "PP", "Phys-if-OOD", "EVORA"]
    );
    // Every trained method beats the uniform prior on the test maps.
    let (_, rows) = read_csv(&a.join("learning/table1.csv"));
    let uniform: f64 = rows[5][1].parse().unwrap();
    for r in &rows[..4] {
        let v: f64 = r[1].parse().unwrap();
        assert!(
            v < uniform,
            "{} ({v}) does not beat the uniform prior ({uniform})",
            r[0]
        );
    }
    // A second run trains nothing and writes the same tables.
    let o = learn(&a, 2);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("(0 run now, 12 reused)"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    for f in files {
        assert!(
            std::fs::read(a.join("learning").join(f)).unwrap()
                == std::fs::read(b.join("learning").join(f)).unwrap()
        );
    }
    // Model files load; a corrupt or truncated one is refused with its name.
    let models: Vec<PathBuf> = std::fs::read_dir(a.join("learning/models"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(models.len(), 12);
    let (net, cfg, meta) = pietra::model::load_model(&models[0], None).unwrap();
    assert_eq!(cfg.n_bins, 12);
    assert!(meta["method"].is_string());
    drop(net);
    let mut bytes = std::fs::read(&models[0]).unwrap();
    let n = bytes.len();
    bytes[n / 3] ^= 0x40;
    std::fs::write(&models[0], &bytes).unwrap();
    let e = pietra::model::load_model(&models[0], None).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(
        e.to_string()
            .contains(models[0].file_name().unwrap().to_str().unwrap()),
        "{e}"
    );
    std::fs::write(&models[1], &std::fs::read(&models[1]).unwrap()[..n / 2]).unwrap();
    assert!(pietra::model::load_model(&models[1], None).is_err());
}

#[test]
fn a_schedule_sweep_adds_heads_first_trainings_and_keeps_the_joint_ones_bit_for_bit() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    learn(&a, 2);
    let text = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    let swept = tmp.path().join("swept.toml");
    let schedules = "schedules = [\"joint\", \"heads_first\", \"heads_first_whitened\"]\n";
    std::fs::write(
        &swept,
        text.replace("[learning]\n", &format!("[learning]\n{schedules}")),
    )
    .unwrap();
    let sc = swept.to_str().unwrap();
    common::run_stage(sc, "learn", &b, 2);
    common::ok(&common::stage_on("report", &swept, &b));
    let (ha, ra) = read_csv(&a.join("learning/runs.csv"));
    let (hb, rb) = read_csv(&b.join("learning/runs.csv"));
    assert_eq!(ha, hb);
    let col = |n: &str| ha.iter().position(|h| h == n).unwrap();
    let (cm, cs) = (col("method"), col("schedule"));
    let evidential = |m: &str| ["PIETRA", "EVORA", "UPI", "PP"].contains(&m);
    // Every evidential method three times, the plain networks once.
    for m in ["PIETRA", "EVORA", "PI", "Vanilla", "UPI", "PP"] {
        let n = |rows: &[Vec<String>]| rows.iter().filter(|r| r[cm] == m).count();
        let k = if evidential(m) { 3 } else { 1 };
        assert_eq!(n(&rb), k * n(&ra), "{m}");
    }
    // The joint trainings are the run's without schedules, cell for cell.
    let joint: Vec<&Vec<String>> = rb.iter().filter(|r| r[cs] == "joint").collect();
    assert_eq!(joint.len(), ra.len());
    for r in &ra {
        assert!(joint.contains(&r), "joint row differs: {r:?}");
    }
    let heads: Vec<&Vec<String>> = rb.iter().filter(|r| r[cs] == "heads_first").collect();
    assert!(heads.iter().all(|r| evidential(&r[cm])) && !heads.is_empty());
    assert!(
        b.join("learning/models/PIETRA_lr1e-3_k0.1_e1e-4_s0_hfw.bin")
            .exists()
    );
}

#[test]
fn learn_repairs_a_corrupt_dataset_file_before_training_on_it() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    generate(&a, 2);
    let before = dataset_outputs(&a);
    let p = a.join("dataset/map_001.bin");
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    let o = learn(&a, 2);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("redone: ") && err.contains("map_001.bin") && err.contains("corrupt"),
        "{err}"
    );
    // The map's trials ran again, to the same bytes, before any training.
    assert!(String::from_utf8_lossy(&o.stdout).contains("trials run 3 (1 maps)"));
    assert_eq!(dataset_outputs(&a), before);
    assert!(a.join("learning/runs.csv").exists());
}

#[test]
fn a_user_csv_map_joins_its_split() {
    let tmp = tempfile::tempdir().unwrap();
    // A 30 m x 30 m gentle slope at 0.2 m, with one ridge, as a fourth (test) map.
    let n = 151;
    let rows: Vec<String> = (0..n)
        .map(|r| {
            (0..n)
                .map(|c| {
                    format!(
                        "{:.3}",
                        0.02 * c as f64 * 0.2 + if (70..75).contains(&r) { 0.15 } else { 0.0 }
                    )
                })
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect();
    std::fs::write(tmp.path().join("mine.csv"), rows.join("\n")).unwrap();
    let base = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    let sc = tmp.path().join("user.toml");
    std::fs::write(&sc, format!("{base}\n[[user_map]]\npath = \"mine.csv\"\ncell_m = 0.2\nheight_scale_m = 1.0\nsplit = \"test\"\n")).unwrap();
    let out = tmp.path().join("out");
    let o = run(&[
        "generate",
        "--scenario",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = pietra::dataset::load_map(&out, 3, None).unwrap();
    assert_eq!((m.nx, m.ny, m.split), (151, 151, pietra::Split::Test));
    // Row 0 of the file is the northern edge; the ridge (file rows 70..75) sits at y = (150 - r) * 0.2.
    assert!((m.height_at(10.0, (150.0 - 72.0) * 0.2) - (0.02 * 10.0 + 0.15)).abs() < 1e-4);
    let (_, rows) = read_csv(&out.join("dataset/summary.csv"));
    assert_eq!(
        rows[2][1], "2",
        "the test split has the generated map and the user map"
    );
    let (_, eps) = read_csv(&out.join("dataset/episodes.csv"));
    assert_eq!(
        eps.iter().filter(|r| r[0] == "3").count(),
        3,
        "three trials on the user map"
    );
}

#[test]
fn report_redraws_figures_and_tables_from_the_csvs_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    learn(&a, 2);
    let files = [
        "dataset/unevenness.png",
        "learning/table1.csv",
        "learning/table1.md",
        "learning/table2.csv",
        "learning/table2.md",
        "learning/evidence.csv",
        "learning/binned.png",
    ];
    let before: Vec<Vec<u8>> = files
        .iter()
        .map(|f| std::fs::read(a.join(f)).unwrap())
        .collect();
    for f in files {
        std::fs::remove_file(a.join(f)).unwrap();
    }
    // The binary data is not needed: remove it to prove it.
    for d in ["maps", "trajectories", "learning/runs", "learning/models"] {
        std::fs::remove_dir_all(a.join(d)).unwrap();
    }
    let o = run(&[
        "report",
        "--scenario",
        "scenarios/smoke.toml",
        "--out",
        a.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (f, b) in files.iter().zip(before) {
        assert!(
            std::fs::read(a.join(f)).unwrap() == b,
            "{f} differs when redrawn from the CSVs"
        );
    }
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = run(&[
        "report",
        "--scenario",
        "scenarios/smoke.toml",
        "--out",
        empty.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn no_arguments_runs_the_default_suite_on_scenarios_quick_toml() {
    // The default wiring, on a smoke-sized stand-in for quick.toml (the real one takes minutes).
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(tmp.path().join("scenarios")).unwrap();
    let smoke = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    std::fs::write(
        tmp.path().join("scenarios/quick.toml"),
        smoke.replace("name = \"smoke\"", "name = \"quick\""),
    )
    .unwrap();
    let o = Command::new(bin())
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "results/quick/dataset/summary.csv",
        "results/quick/learning/table1.csv",
        "results/quick/learning/binned.png",
        "results/quick/navigation/summary.csv",
        "results/quick/navigation/navigation.png",
    ] {
        assert!(
            tmp.path().join(f).exists(),
            "{f} missing after `pietra` with no arguments"
        );
    }
}

fn navigate(out: &Path, threads: usize) -> Output {
    smoke_stage("navigate", out, threads)
}

/// The navigation outputs that must be byte-identical: CSVs, logs, figure, recordings.
fn nav_outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    for f in [
        "trials.csv",
        "summary.csv",
        "cvar_maps.csv",
        "navigation.png",
        "paired.csv",
        "headroom.csv",
    ] {
        m.insert(
            f.to_string(),
            std::fs::read(dir.join("navigation").join(f)).unwrap(),
        );
    }
    for sub in ["logs", "recordings"] {
        for e in std::fs::read_dir(dir.join("navigation").join(sub)).unwrap() {
            let p = e.unwrap().path();
            m.insert(
                format!("{sub}/{}", p.file_name().unwrap().to_string_lossy()),
                std::fs::read(&p).unwrap(),
            );
        }
    }
    m
}

#[test]
fn smoke_navigate_end_to_end_is_deterministic_resumable_and_names_its_methods() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    // From nothing: navigate runs generate and learn first.
    navigate(&a, 1);
    navigate(&b, 2);
    let (na, nb) = (nav_outputs(&a), nav_outputs(&b));
    assert_eq!(
        na.len(),
        6 + 8 + 16,
        "six tables/figures, eight trial logs, eight recordings and their sidecars"
    );
    for (k, v) in &na {
        assert!(nb[k] == *v, "{k} differs between 1 and 2 threads");
    }

    let (h, rows) = read_csv(&a.join("navigation/summary.csv"));
    for c in [
        "method",
        "alpha",
        "n_trials",
        "success_rate",
        "time_to_goal_mean",
        "time_to_goal_std",
        "n_attitude_limit",
        "n_stuck",
        "n_left_map",
        "n_time_limit",
    ] {
        assert!(h.iter().any(|x| x == c), "summary.csv lacks {c}");
    }
    let methods: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(
        methods,
        [
            "PIETRA",
            "PIETRA+avoid",
            "EVORA",
            "PI",
            "Vanilla",
            "Physics prior",
            "Oracle",
            "Terrain-blind"
        ]
    );
    // The references are marked, the methods not.
    let cref = h.iter().position(|c| c == "reference").unwrap();
    for r in &rows {
        let is_ref = r[0] == "Oracle" || r[0] == "Terrain-blind";
        assert_eq!(r[cref], if is_ref { "1" } else { "0" }, "{r:?}");
    }
    let (th, trials) = read_csv(&a.join("navigation/trials.csv"));
    assert_eq!(trials.len(), 8);
    paired_csv_is_the_recount_of_the_trials(&a);
    let col = |n: &str| th.iter().position(|c| c == n).unwrap();
    for r in &trials {
        let ok = r[col("success")] == "1";
        assert_eq!(ok, r[col("end")] == "goal");
        // A success ends within the goal radius; its time to goal is its duration.
        if ok {
            assert!(r[col("final_distance_m")].parse::<f64>().unwrap() <= 2.0 + 1e-3);
            assert_eq!(r[col("time_to_goal_s")], r[col("duration_s")]);
        }
        assert!(r[col("max_roll_deg")].parse::<f64>().unwrap() <= 30.0 + 1.0);
    }
    // Summary counts add up.
    for r in &rows {
        let n: usize = r[2].parse().unwrap();
        let ok: usize = r[h.iter().position(|c| c == "n_success").unwrap()]
            .parse()
            .unwrap();
        let fails: usize = h
            .iter()
            .enumerate()
            .filter(|(_, c)| c.starts_with("n_") && *c != "n_trials" && *c != "n_success")
            .map(|(i, _)| r[i].parse::<usize>().unwrap())
            .sum();
        assert_eq!(ok + fails, n, "{r:?}");
    }
    // One recording per method by default, each with its checksum sidecar.
    let recs: Vec<_> = std::fs::read_dir(a.join("navigation/recordings"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "rrd"))
        .collect();
    assert!(
        recs.iter()
            .all(|p| pietra::storage::sidecar_path(p).exists())
    );
    assert_eq!(recs.len(), 8, "{recs:?}");
    assert!(
        recs.iter()
            .all(|p| std::fs::metadata(p).unwrap().len() > 10_000)
    );

    // Resumption: nothing re-runs, outputs identical; a corrupt trial file is redone.
    let o = navigate(&a, 2);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("0 run now, 8 reused"), "{text}");
    assert!(nav_outputs(&a) == na);
    let trial = a.join("navigation/trials/EVORA_a0.4_m002_p00.bin");
    let mut bytes = std::fs::read(&trial).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xff;
    std::fs::write(&trial, bytes).unwrap();
    let o = navigate(&a, 2);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("1 run now, 7 reused"), "{text}");
    assert!(nav_outputs(&a) == na);

    // `report` redraws summary, figure and the paired tables from trials.csv alone.
    let redrawn = [
        "summary.csv",
        "navigation.png",
        "paired.csv",
        "headroom.csv",
    ];
    for f in redrawn {
        std::fs::remove_file(a.join("navigation").join(f)).unwrap();
    }
    std::fs::remove_dir_all(a.join("navigation/trials")).unwrap();
    let o = run(&[
        "report",
        "--scenario",
        "scenarios/smoke.toml",
        "--out",
        a.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in redrawn {
        assert!(
            std::fs::read(a.join("navigation").join(f)).unwrap() == na[f],
            "{f} differs when redrawn"
        );
    }
}

#[test]
fn bad_navigation_settings_give_one_line_exit_2_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let base = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    let cases: &[(&str, &str, &str)] = &[
        (
            "method",
            "methods = [\"PIETRA\", \"Magic\"]\n",
            "navigation.methods[1]",
        ),
        ("alpha", "alphas = [0.0]\n", "navigation.alphas"),
        ("far", "", "navigation.pair_distance_m"),
        (
            "steer",
            "delta_max_deg = 80.0\n",
            "navigation.delta_max_deg",
        ),
        (
            "margin",
            "bounds_margin_m = 0.5\n",
            "navigation.bounds_margin_m",
        ),
        (
            "record",
            "[[navigation.record]]\nmethod = \"PI\"\nalpha = 0.9\nmap = 2\npair = 0\n",
            "navigation.record[0]",
        ),
        (
            "record a task that is not there",
            "[[navigation.record]]\nmethod = \"PI\"\nalpha = 0.4\nmap = 2\npair = 1\n",
            "navigation.record[0]: pair 1 does not exist on map 2",
        ),
        (
            "task on a training map",
            "[[navigation.task]]\nmap = 0\nstart = [5.0, 12.0]\ngoal = [19.0, 12.0]\n",
            "navigation.task[0].map: map 0 is not a navigated test map",
        ),
        (
            "task off the map",
            "[[navigation.task]]\nmap = 2\nstart = [5.0, 12.0]\ngoal = [30.0, 12.0]\n",
            "navigation.task[0].goal: (30, 12) is off map 2",
        ),
        (
            "task at the edge",
            "[[navigation.task]]\nmap = 2\nstart = [1.0, 12.0]\ngoal = [19.0, 12.0]\n",
            "navigation.task[0].start: (1, 12) is off map 2 or within navigation.bounds_margin_m",
        ),
        (
            "task whose goal is its start",
            "[[navigation.task]]\nmap = 2\nstart = [5.0, 12.0]\ngoal = [5.5, 12.0]\n",
            "navigation.task[0].goal: is 0.5 m from the start",
        ),
        (
            "task heading nan",
            "[[navigation.task]]\nmap = 2\nstart = [5.0, 12.0]\ngoal = [19.0, 12.0]\nyaw_deg = nan\n",
            "navigation.task[0].yaw_deg",
        ),
        (
            "task with an unknown key",
            "[[navigation.task]]\nmap = 2\nstart = [5.0, 12.0]\ngoal = [19.0, 12.0]\nspeed = 3\n",
            "unknown field `speed`",
        ),
        (
            "task with a missing goal",
            "[[navigation.task]]\nmap = 2\nstart = [5.0, 12.0]\n",
            "missing field `goal`",
        ),
    ];
    for (name, extra, needle) in cases {
        let text = match *name {
            "far" => base.replace("pair_distance_m = 14.0", "pair_distance_m = 40.0"),
            "alpha" => base.replace("alphas = [0.4]", "alphas = [0.0]"),
            _ if extra.starts_with("[[") => format!("{base}{extra}"),
            _ => base.replace("[navigation]\n", &format!("[navigation]\n{extra}")),
        };
        let sc = tmp.path().join(format!("{name}.toml"));
        std::fs::write(&sc, text).unwrap();
        expect_bad_input(
            &["navigate", "--scenario", sc.to_str().unwrap(), "--out", o],
            needle,
            &out,
        );
    }
}

#[test]
fn impossible_start_goal_pairs_stop_the_suite_before_any_training() {
    // Valid settings, but no smooth enough footprint exists on the test map: found after
    // generate (it depends on the terrain), reported before learn spends anything.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let base = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    let sc = tmp.path().join("rough.toml");
    std::fs::write(
        &sc,
        base.replace(
            "[navigation]\n",
            "[navigation]\npair_unevenness_factor = 0.001\n",
        ),
    )
    .unwrap();
    let o = run(&[
        "run",
        "--scenario",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("pair_unevenness_factor"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(out.join("dataset/index.json").exists());
    assert!(
        !out.join("learning").exists(),
        "learn ran before the pairs were checked"
    );
}

#[test]
fn scenario_tasks_are_driven_after_the_seeded_pairs_from_their_start_heading() {
    // No seeded pairs: the scenario's two tasks on the test map are the benchmark, in file
    // order; the first starts at its own heading, the second facing its goal.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let base = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    let text = base.replace(
        "pairs_per_map = 1\n",
        "pairs_per_map = 0\nmethods = [\"Physics prior\", \"Terrain-blind\"]\n",
    ) + "[[navigation.task]]\nmap = 2\nstart = [5.0, 12.0]\ngoal = [19.0, 12.0]\nyaw_deg = 10.0\n"
        + "[[navigation.task]]\nmap = 2\nstart = [18.0, 6.0]\ngoal = [8.0, 12.0]\n";
    let sc = tmp.path().join("tasks.toml");
    std::fs::write(&sc, text).unwrap();
    let o = run(&[
        "navigate",
        "--scenario",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (h, rows) = read_csv(&out.join("navigation/trials.csv"));
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let ends: Vec<String> = rows
        .iter()
        .map(|r| {
            [
                "method",
                "pair",
                "start_x_m",
                "start_y_m",
                "goal_x_m",
                "goal_y_m",
            ]
            .map(|c| r[col(c)].clone())
            .join(" ")
        })
        .collect();
    assert_eq!(
        ends,
        [
            "Physics prior 0 5.000 12.000 19.000 12.000",
            "Terrain-blind 0 5.000 12.000 19.000 12.000",
            "Physics prior 1 18.000 6.000 8.000 12.000",
            "Terrain-blind 1 18.000 6.000 8.000 12.000",
        ]
    );
    // The first log row is the start pose: the task's heading, or the goal's bearing.
    let first_yaw = |pair: usize| -> f64 {
        let (lh, lr) = read_csv(&out.join(format!(
            "navigation/logs/Physics-prior_a0.4_m002_p{pair:02}.csv"
        )));
        lr[0][lh.iter().position(|c| c == "yaw_rad").unwrap()]
            .parse()
            .unwrap()
    };
    assert!((first_yaw(0) - 10f64.to_radians()).abs() < 1e-3);
    assert!((first_yaw(1) - (6f64).atan2(-10.0)).abs() < 1e-3);
    // report's checks accept the tasks' pair indices.
    let o = run(&[
        "report",
        "--scenario",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // (A task on a cliff is refused after generate: tests/verti_bench.rs.)
}

/// `navigation/paired.csv` of run `dir` equals a recount from its trials.csv here and the one
/// `scripts/paired_tasks.py --csv` makes: counts exactly, the sign test's p to its 4 printed digits.
fn paired_csv_is_the_recount_of_the_trials(dir: &Path) {
    let (th, trials) = read_csv(&dir.join("navigation/trials.csv"));
    let col = |n: &str| th.iter().position(|c| c == n).unwrap();
    let mut methods: Vec<String> = Vec::new();
    let mut solved: BTreeMap<(String, String, String, String), bool> = BTreeMap::new();
    for r in &trials {
        if !methods.contains(&r[col("method")]) {
            methods.push(r[col("method")].clone());
        }
        let g = |n: &str| r[col(n)].clone();
        let key = (g("method"), g("alpha"), g("map"), g("pair"));
        solved.insert(key, r[col("success")] == "1");
    }
    let (ph, paired) = read_csv(&dir.join("navigation/paired.csv"));
    let pc = |n: &str| ph.iter().position(|c| c == n).unwrap();
    let n = methods.len();
    assert_eq!(
        paired.len(),
        n * (n - 1) / 2 * 2,
        "one alpha and 'all' per pair"
    );
    for r in &paired {
        let (a, b, alpha) = (&r[pc("a")], &r[pc("b")], &r[pc("alpha")]);
        let mut c = [0usize; 5]; // tasks, both, only a, only b, neither
        for ((m, al, map, pair), &x) in &solved {
            if m != a || (alpha != "all" && al != alpha) {
                continue;
            }
            let Some(&y) = solved.get(&(b.clone(), al.clone(), map.clone(), pair.clone())) else {
                continue;
            };
            c[0] += 1;
            c[match (x, y) {
                (true, true) => 1,
                (true, false) => 2,
                (false, true) => 3,
                (false, false) => 4,
            }] += 1;
        }
        let got = ["tasks", "both", "only_a", "only_b", "neither"]
            .map(|k| r[pc(k)].parse::<usize>().unwrap());
        assert_eq!(got, c, "{r:?}");
        assert_eq!(c[0], 1, "the smoke run drives one task per method");
    }
    let py = Command::new("python3")
        .arg(root().join("scripts/paired_tasks.py"))
        .arg(dir)
        .arg("--csv")
        .output()
        .expect("python3 runs scripts/paired_tasks.py");
    assert!(
        py.status.success(),
        "{}",
        String::from_utf8_lossy(&py.stderr)
    );
    let text = String::from_utf8(py.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), ph.join(","));
    for (r, line) in paired.iter().zip(lines.by_ref()) {
        let cells: Vec<&str> = line.split(',').collect();
        let p = r.len() - 1;
        assert_eq!(
            cells[..p],
            r[..p].iter().map(String::as_str).collect::<Vec<_>>()
        );
        let (x, y): (f64, f64) = (cells[p].parse().unwrap(), r[p].parse().unwrap());
        // paired.csv prints 4 significant digits.
        assert!((x - y).abs() <= 5e-4 * x.abs(), "{line} vs {r:?}");
    }
    assert_eq!(lines.next(), None, "the script prints as many rows");
}

#[test]
fn the_multibody_scenario_is_quick_with_the_multibody_car_and_ziggurat_normals_only() {
    use pietra::config::{CarModel, NoiseSampler};
    let quick = pietra::Scenario::load(&root().join("scenarios/quick.toml")).unwrap();
    let old = pietra::Scenario::load(&root().join("scenarios/quick_multibody.toml")).unwrap();
    assert_eq!(old.sim.car, CarModel::Multibody);
    assert_eq!(old.navigation.noise_sampler, NoiseSampler::Ziggurat);
    assert_eq!(quick.sim.car, CarModel::BallCast);
    assert_eq!(quick.navigation.noise_sampler, NoiseSampler::BoxMuller);
    // Its own run folder, and nothing else differs.
    assert_ne!(old.scenario.name, quick.scenario.name);
    let mut f = old.clone();
    f.scenario.name = quick.scenario.name.clone();
    f.sim.car = CarModel::BallCast;
    f.navigation.noise_sampler = NoiseSampler::BoxMuller;
    assert_eq!(
        serde_json::to_value(&f).unwrap(),
        serde_json::to_value(&quick).unwrap()
    );
}

#[test]
fn the_former_car_and_sampler_on_the_smoke_suite_are_deterministic_across_threads() {
    // Smoke with the multibody car and ziggurat normals, from nothing on 1 and 2 threads: every
    // output the same bytes; the trials differ from the default smoke run's.
    let tmp = tempfile::tempdir().unwrap();
    let smoke = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    let old = smoke
        .replace(
            "[navigation]\n",
            "[navigation]\nnoise_sampler = \"ziggurat\"\n",
        )
        .replace("[trials]\n", "[sim]\ncar = \"multibody\"\n\n[trials]\n");
    assert!(old.contains("ziggurat") && old.contains("multibody"));
    let file = tmp.path().join("old.toml");
    std::fs::write(&file, old).unwrap();
    let f = file.to_str().unwrap();
    let (a, b, d) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("d"),
    );
    run_stage(f, "run", &a, 1);
    run_stage(f, "run", &b, 2);
    let (oa, ob) = (outputs(&a), outputs(&b));
    assert!(oa.contains_key("navigation/trials.csv") && oa.len() > 20);
    common::assert_same(
        &oa,
        &ob,
        "the former defaults' smoke run on 1 and 2 threads",
    );
    smoke_stage("navigate", &d, 2);
    let trials = |dir: &Path| std::fs::read(dir.join("navigation/trials.csv")).unwrap();
    assert_ne!(
        trials(&a),
        trials(&d),
        "the former car and sampler left the trials as the default's"
    );
}

#[test]
fn every_committed_scenario_loads() {
    // Every scenario file under scenarios/ parses and validates, but verti_bench.toml where the
    // Verti-Bench clone it names is absent: then its one error is that folder.
    let mut files = Vec::new();
    let mut dirs = vec![root().join("scenarios")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 30, "{} scenario files", files.len());
    for f in &files {
        match pietra::Scenario::load(f) {
            Ok(sc) => assert!(!sc.scenario.name.is_empty(), "{}", f.display()),
            Err(e) if f.ends_with("scenarios/verti_bench.toml") => {
                assert!(
                    e.to_string()
                        .contains("cannot list Verti-Bench configurations"),
                    "{}: {e}",
                    f.display()
                )
            }
            Err(e) => panic!("{}: {e}", f.display()),
        }
    }
}
