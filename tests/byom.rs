//! A user's own model in the benchmark (`[[models]]`, docs/byom.md). Without torch: the smoke
//! run's Vanilla, exported by `pietra export`, is written here as an ONNX graph (with prost and
//! tract-onnx's protobuf types) and benchmarked as a user model; its table row, CVaR maps and
//! trials must equal Vanilla's. Broken models (wrong shapes, NaN outputs, a missing file, a
//! wrong output name) must each exit 2 naming the file.
#![cfg(feature = "onnx")]

mod common;

use common::*;
use prost::Message;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use tract_onnx::pb;

/// ONNX graphs of the exported MLPs (`PietraNet`'s tensor names).
mod onnx {
    use super::*;

    fn dim(d: Option<i64>) -> pb::tensor_shape_proto::Dimension {
        use pb::tensor_shape_proto::dimension::Value;
        pb::tensor_shape_proto::Dimension {
            value: Some(match d {
                Some(n) => Value::DimValue(n),
                None => Value::DimParam("N".into()),
            }),
            ..Default::default()
        }
    }

    /// A graph value: f32 (type 1) with `dims` (None: the symbolic batch).
    pub fn value(name: &str, dims: &[Option<i64>]) -> pb::ValueInfoProto {
        value_typed(name, dims, 1)
    }

    pub fn value_typed(name: &str, dims: &[Option<i64>], elem_type: i32) -> pb::ValueInfoProto {
        pb::ValueInfoProto {
            name: name.into(),
            r#type: Some(pb::TypeProto {
                value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                    elem_type,
                    shape: Some(pb::TensorShapeProto {
                        dim: dims.iter().map(|&d| dim(d)).collect(),
                    }),
                })),
                ..Default::default()
            }),
            ..Default::default()
        }
    }

    pub fn tensor(name: &str, dims: &[usize], v: Vec<f32>) -> pb::TensorProto {
        pb::TensorProto {
            name: name.into(),
            dims: dims.iter().map(|&d| d as i64).collect(),
            data_type: 1,
            float_data: v,
            ..Default::default()
        }
    }

    pub fn ints(name: &str, v: Vec<i64>) -> pb::TensorProto {
        pb::TensorProto {
            name: name.into(),
            dims: vec![v.len() as i64],
            data_type: 7,
            int64_data: v,
            ..Default::default()
        }
    }

    fn attr_i(name: &str, i: i64) -> pb::AttributeProto {
        pb::AttributeProto {
            name: name.into(),
            r#type: 2,
            i,
            ..Default::default()
        }
    }

    pub fn node(op: &str, inputs: &[&str], output: &str, attrs: Vec<(&str, i64)>) -> pb::NodeProto {
        pb::NodeProto {
            op_type: op.into(),
            name: format!("{op}_{output}"),
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.into()],
            attribute: attrs.into_iter().map(|(n, i)| attr_i(n, i)).collect(),
            ..Default::default()
        }
    }

    /// A graph's model bytes (opset 13).
    pub fn model(g: pb::GraphProto) -> Vec<u8> {
        pb::ModelProto {
            ir_version: 8,
            opset_import: vec![pb::OperatorSetIdProto {
                domain: String::new(),
                version: 13,
            }],
            producer_name: "pietra tests".into(),
            graph: Some(g),
            ..Default::default()
        }
        .encode_to_vec()
    }

    /// How to bend the exported Vanilla into a test case.
    #[derive(Default, Clone, Copy)]
    pub struct Variant {
        /// Declare the input one feature wider than the data.
        pub wide_input: bool,
        /// Multiply the PMFs by NaN.
        pub nan: bool,
        /// Name the output `probs` instead of `pmf`.
        pub misnamed: bool,
        /// Also output a constant `log_evidence` (an evidential model).
        pub log_evidence: Option<f32>,
        /// Output twice the softmax (rows that sum to 2).
        pub doubled: bool,
        /// Declare the input float64.
        pub double: bool,
    }

    /// The ONNX graph of an exported plain network (`models/<M>.safetensors`): the raw
    /// features normalised with `norm_mean` / `norm_std`, the encoder, the four decoders, a
    /// softmax per parameter.
    pub fn from_safetensors(bytes: &[u8], n_bins: usize, v: Variant) -> Vec<u8> {
        let st = safetensors::SafeTensors::deserialize(bytes).unwrap();
        let get = |n: &str| -> (Vec<usize>, Vec<f32>) {
            let t = st.tensor(n).unwrap();
            let data = t
                .data()
                .chunks(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect();
            (t.shape().to_vec(), data)
        };
        let mut init = Vec::new();
        let mut nodes = Vec::new();
        let (_, mean) = get("norm_mean");
        let f = mean.len();
        init.push(tensor("norm_mean", &[f], mean));
        init.push(tensor("norm_std", &[f], get("norm_std").1));
        nodes.push(node("Sub", &["features", "norm_mean"], "centred", vec![]));
        nodes.push(node("Div", &["centred", "norm_std"], "x", vec![]));
        // A stack of `Gemm` (+ `Relu` between) from `input`; returns the last output's name.
        let mut mlp = |prefix: &str, input: &str, init: &mut Vec<pb::TensorProto>| -> String {
            let mut cur = input.to_string();
            let mut i = 0;
            while st.tensor(&format!("{prefix}.layers.{i}.weight")).is_ok() {
                let (ws, w) = get(&format!("{prefix}.layers.{i}.weight"));
                let (bs, b) = get(&format!("{prefix}.layers.{i}.bias"));
                let (wn, bn) = (format!("{prefix}.w{i}"), format!("{prefix}.b{i}"));
                init.push(tensor(&wn, &ws, w));
                init.push(tensor(&bn, &bs, b));
                let out = format!("{prefix}.h{i}");
                nodes.push(node("Gemm", &[&cur, &wn, &bn], &out, vec![("transB", 1)]));
                cur = out;
                i += 1;
                if st.tensor(&format!("{prefix}.layers.{i}.weight")).is_ok() {
                    let r = format!("{cur}.relu");
                    nodes.push(node("Relu", &[&cur], &r, vec![]));
                    cur = r;
                }
            }
            cur
        };
        let z = mlp("encoder", "x", &mut init);
        let logits: Vec<String> = (0..4)
            .map(|k| mlp(&format!("decoders.{k}"), &z, &mut init))
            .collect();
        let refs: Vec<&str> = logits.iter().map(|s| s.as_str()).collect();
        nodes.push(node("Concat", &refs, "logits", vec![("axis", 1)]));
        init.push(ints("shape", vec![-1, 4, n_bins as i64]));
        nodes.push(node("Reshape", &["logits", "shape"], "logits3", vec![]));
        let pmf_name = if v.misnamed { "probs" } else { "pmf" };
        if v.nan || v.doubled {
            nodes.push(node("Softmax", &["logits3"], "soft", vec![("axis", 2)]));
            let factor = if v.nan { f32::NAN } else { 2.0 };
            init.push(tensor("factor", &[1], vec![factor]));
            nodes.push(node("Mul", &["soft", "factor"], pmf_name, vec![]));
        } else {
            nodes.push(node("Softmax", &["logits3"], pmf_name, vec![("axis", 2)]));
        }
        let b = n_bins as i64;
        let mut outputs = vec![value(pmf_name, &[None, Some(4), Some(b)])];
        if let Some(c) = v.log_evidence {
            // A constant per parameter, through the latent so that it has the batch's rows.
            let d = st.tensor("decoders.0.layers.0.weight").unwrap().shape()[1];
            init.push(tensor("ev.w", &[4, d], vec![0.0; 4 * d]));
            init.push(tensor("ev.b", &[4], vec![c; 4]));
            nodes.push(node(
                "Gemm",
                &[&z, "ev.w", "ev.b"],
                "log_evidence",
                vec![("transB", 1)],
            ));
            outputs.push(value("log_evidence", &[None, Some(4)]));
        }
        let width = f as i64 + i64::from(v.wide_input);
        model(pb::GraphProto {
            name: "user-model".into(),
            node: nodes,
            initializer: init,
            input: vec![value_typed(
                "features",
                &[None, Some(width)],
                if v.double { 11 } else { 1 },
            )],
            output: outputs,
            ..Default::default()
        })
    }
}

/// The smoke suite's generate + learn + navigate and `pietra export` (made once).
fn exported() -> &'static Path {
    static A: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &A.get_or_init(|| {
        let t = tempfile::tempdir().unwrap();
        let a = t.path().join("A");
        for s in ["generate", "learn", "navigate", "export"] {
            ok(&stage(s, &a));
        }
        (t, a)
    })
    .1
}

fn read_in(dir: &Path, p: &str) -> String {
    std::fs::read_to_string(dir.join(p)).unwrap()
}

/// The exported Vanilla as ONNX bytes.
fn vanilla_onnx(v: onnx::Variant) -> Vec<u8> {
    let st = std::fs::read(exported().join("export/models/Vanilla.safetensors")).unwrap();
    onnx::from_safetensors(&st, 12, v)
}

/// The smoke scenario with `models` (TOML `[[models]]` tables) and `methods` as
/// `navigation.methods`, written into `dir`.
fn scenario_with(dir: &Path, models: &str, methods: &[&str]) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    let list: Vec<String> = methods.iter().map(|m| format!("\"{m}\"")).collect();
    let text = text.replace(
        "[navigation]\n",
        &format!("[navigation]\nmethods = [{}]\n", list.join(", ")),
    );
    let p = dir.join("byom.toml");
    std::fs::write(&p, format!("{text}\n{models}")).unwrap();
    p
}

/// A copy of the exported run folder (so each test changes its own).
fn copy_run(to: &Path) {
    let from = exported();
    for e in walk(from) {
        let rel = e.strip_prefix(from).unwrap();
        if rel.starts_with("export") {
            continue;
        }
        let dst = to.join(rel);
        std::fs::create_dir_all(dst.parent().unwrap()).unwrap();
        std::fs::copy(&e, &dst).unwrap();
    }
}

fn walk(d: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn vanilla_as_a_user_model_gets_vanillas_rows_maps_and_trials() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("run");
    copy_run(&out);
    std::fs::write(
        t.path().join("vanilla.onnx"),
        vanilla_onnx(Default::default()),
    )
    .unwrap();
    let sc = scenario_with(
        t.path(),
        "[[models]]\nname = \"MyVanilla\"\nonnx = \"vanilla.onnx\"\nkind = \"pmf\"\n",
        &["Vanilla", "MyVanilla"],
    );
    for s in ["learn", "navigate", "report"] {
        ok(&stage_on(s, &sc, &out));
    }
    let read = |p: &str| std::fs::read_to_string(out.join(p)).unwrap();
    // The learning tables: one row, marked external in the .md; its errors are those of the
    // exported Vanilla seed (to the CSV's rounding: the PMFs agree to 1e-6).
    let md = read("learning/table1.md");
    assert!(md.contains("| MyVanilla (external) |"), "{md}");
    assert!(read("learning/table2.md").contains("| MyVanilla (external) |"));
    assert!(read("learning/table1.csv").contains("\nMyVanilla,"));
    let side: serde_json::Value =
        serde_json::from_str(&read_in(exported(), "export/models/Vanilla.json")).unwrap();
    let key = side["key"].as_str().unwrap().to_string();
    let seed = key.rsplit_once("_s").unwrap().1.to_string();
    let runs = read("learning/runs.csv");
    let header: Vec<&str> = runs.lines().next().unwrap().split(',').collect();
    let run_row: Vec<&str> = runs
        .lines()
        .skip(1)
        .find(|l| {
            let c: Vec<&str> = l.split(',').collect();
            c[0] == "Vanilla" && c[header.iter().position(|h| *h == "seed").unwrap()] == seed
        })
        .unwrap()
        .split(',')
        .collect();
    let ext = read("learning/external.csv");
    let eh: Vec<&str> = ext.lines().next().unwrap().split(',').collect();
    let er: Vec<&str> = ext.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(
        (er[0], er[eh.iter().position(|h| *h == "kind").unwrap()]),
        ("MyVanilla", "pmf")
    );
    for (mine, theirs) in [
        ("overall", "test_overall"),
        ("id", "test_id"),
        ("ood", "test_ood"),
        ("overall_sum", "test_sum_overall"),
        ("psi1", "test_psi1"),
        ("psi4", "test_psi4"),
    ] {
        let a: f64 = er[eh.iter().position(|h| *h == mine).unwrap()]
            .parse()
            .unwrap();
        let b: f64 = run_row[header.iter().position(|h| *h == theirs).unwrap()]
            .parse()
            .unwrap();
        // (The smoke test map's samples are all OOD: both ID errors are NaN.)
        assert!(
            (a - b).abs() <= 2e-5 || a.is_nan() && b.is_nan(),
            "{mine}: {a} vs Vanilla's {b}"
        );
    }
    assert!(read("learning/binned.csv").contains("MyVanilla,"));
    assert!(read("learning/calibration.csv").contains("MyVanilla,"));
    // The closed loop: the same CVaR-map statistics as Vanilla's, byte for byte, and the same
    // trial (ending, time, path; all but the model key) and step log to float rounding.
    let rows = |file: &str, m: &str| -> Vec<String> {
        read(file)
            .lines()
            .filter(|l| l.starts_with(&format!("{m},")))
            .map(|l| {
                let rest = l.split_once(',').unwrap().1;
                match file {
                    // Without the model column (the model's key differs).
                    "navigation/trials.csv" => {
                        let mut c: Vec<&str> = rest.split(',').collect();
                        c.remove(16);
                        c.join(",")
                    }
                    _ => rest.to_string(),
                }
            })
            .collect()
    };
    for file in ["navigation/trials.csv", "navigation/cvar_maps.csv"] {
        assert_eq!(rows(file, "MyVanilla").len(), 1, "{file}");
    }
    assert_eq!(
        rows("navigation/cvar_maps.csv", "MyVanilla"),
        rows("navigation/cvar_maps.csv", "Vanilla")
    );
    // The trial: the same ending and cause, its numbers within 1 % (the last float bits of the
    // PMFs below may steer MPPI a hair differently, as the step logs show).
    let (a, b) = (
        rows("navigation/trials.csv", "MyVanilla").remove(0),
        rows("navigation/trials.csv", "Vanilla").remove(0),
    );
    for (x, y) in a.split(',').zip(b.split(',')) {
        match (x.parse::<f64>(), y.parse::<f64>()) {
            (Ok(u), Ok(v)) if u.is_finite() || v.is_finite() => {
                assert!(
                    (u - v).abs() <= 0.01 * v.abs().max(1.0),
                    "{a}\nvs Vanilla's\n{b}"
                );
            }
            _ => assert_eq!(x, y, "{a}\nvs Vanilla's\n{b}"),
        }
    }
    let (mine, theirs) = (
        read("navigation/logs/MyVanilla_a0.4_m002_p00.csv"),
        read("navigation/logs/Vanilla_a0.4_m002_p00.csv"),
    );
    // The PMFs differ in the last float bits (tract's kernels are not burn's), so MPPI's
    // choices may too: the logs must have the same steps and agree closely, not bit for bit.
    assert_eq!(mine.lines().count(), theirs.lines().count());
    let worst = mine
        .lines()
        .zip(theirs.lines())
        .skip(1)
        .flat_map(|(a, b)| {
            let nums = |l: &str| -> Vec<f64> { l.split(',').map(|v| v.parse().unwrap()).collect() };
            nums(a)
                .into_iter()
                .zip(nums(b))
                // NaN in both (no weights, no prior values) is agreement.
                .map(|(x, y)| {
                    if x.is_nan() && y.is_nan() {
                        0.0
                    } else {
                        (x - y).abs()
                    }
                })
                .collect::<Vec<_>>()
        })
        .fold(0.0f64, f64::max);
    println!("largest step-log difference from Vanilla's: {worst}");

    // Contact with the rocks amplifies a command's last digits: at the smoke test map's scale
    // of 1.3 the logs agree to 0.09 (speed, m/s) at worst, the trial's numbers to 1 %.
    assert!(worst <= 0.15, "the step logs differ by up to {worst}");
    assert!(read("navigation/summary.csv").contains("MyVanilla,"));
    // `results.md` lists it, marked external; the paper's claims are about the paper's methods.
    let page = read("results.md");
    assert!(page.contains("| MyVanilla (external) |"), "{page}");
    let claims = page.split("## The paper's claims").nth(1).unwrap();
    assert!(!claims.contains("MyVanilla"), "{claims}");
}

#[test]
fn a_user_models_pmfs_equal_the_built_in_models_to_float_rounding() {
    use pietra::user_models::UserModel;
    let a = exported();
    let sc = pietra::Scenario::load(&root().join("scenarios/smoke.toml")).unwrap();
    let d = pietra::dataset::Dataset::load(a, Some(sc.data_fingerprint())).unwrap();
    let bins = pietra::bins::ParamBins::from_config(&sc.dataset);
    let prior = pietra::prior::fit_prior(&sc, &d).unwrap().prior;
    let phys = pietra::prior::PhysicsPrior::new(&prior, bins);
    let data = pietra::train::Prepared::new(&d, &bins, &phys);
    let shape = pietra::learn::feature_shape(&d, 12);
    let m = UserModel::from_bytes(
        Path::new("vanilla.onnx"),
        &vanilla_onnx(Default::default()),
        pietra::config::ModelKind::Pmf,
        shape,
    )
    .unwrap();
    let got = pietra::learn::predict_user(&m, &d, &data, &data.test).unwrap();
    let want = pietra::export::read_npz(&a.join("export/predictions/Vanilla.npz")).unwrap();
    let want: Vec<f32> = match &want["pmf"].data {
        pietra::export::NpyData::F32(v) => v.clone(),
        _ => panic!("pmf is f32"),
    };
    assert_eq!(got.pmf.len(), want.len());
    let worst = got
        .pmf
        .iter()
        .zip(&want)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max);
    println!("largest test-PMF difference from the built-in Vanilla's: {worst:e}");
    assert!(worst <= 1e-6, "largest PMF difference {worst}");
    assert!(got.log_evidence.iter().all(|v| v.is_nan()));
    // An evidential variant: the posterior with the physics prior, as PIETRA's is.
    let ev = UserModel::from_bytes(
        Path::new("ev.onnx"),
        &vanilla_onnx(onnx::Variant {
            log_evidence: Some(2.0),
            ..Default::default()
        }),
        pietra::config::ModelKind::Evidential,
        shape,
    )
    .unwrap();
    let p = pietra::learn::predict_user(&ev, &d, &data, &data.test).unwrap();
    let (b, n) = (12usize, 2f64.exp());
    for (r, &i) in data.test.iter().enumerate().take(50) {
        for k in 0..4 {
            let at = (r * 4 + k) * b;
            let pr = &data.prior[(i * 4 + k) * b..(i * 4 + k + 1) * b];
            for (j, &q) in pr.iter().enumerate() {
                let want = (b as f64 * q as f64 + n * got.pmf[at + j] as f64) / (b as f64 + n);
                assert!((p.pmf[at + j] as f64 - want).abs() < 1e-6);
            }
        }
        assert!((p.log_evidence[r] - 2.0).abs() < 1e-6);
    }
    // Samples go through in chunks over the pool: the same with one thread and with two.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| pietra::learn::predict_user(&m, &d, &data, &data.test).unwrap());
    let bits = |p: &pietra::user_models::UserPrediction| -> Vec<u32> {
        p.pmf
            .iter()
            .chain(&p.log_evidence)
            .map(|v| v.to_bits())
            .collect()
    };
    assert_eq!(bits(&one), bits(&got));
}

#[test]
fn a_broken_user_model_is_refused_naming_its_file() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("run");
    copy_run(&out);
    let cases: [(&str, onnx::Variant, &str, &str); 6] = [
        (
            "doubled.onnx",
            onnx::Variant {
                doubled: true,
                ..Default::default()
            },
            "pmf",
            "not 1 (within 0.0001)",
        ),
        (
            "double.onnx",
            onnx::Variant {
                double: true,
                ..Default::default()
            },
            "pmf",
            "must be float32",
        ),
        (
            "wide.onnx",
            onnx::Variant {
                wide_input: true,
                ..Default::default()
            },
            "pmf",
            "has shape [N, ",
        ),
        (
            "nan.onnx",
            onnx::Variant {
                nan: true,
                ..Default::default()
            },
            "pmf",
            "must be finite",
        ),
        (
            "misnamed.onnx",
            onnx::Variant {
                misnamed: true,
                ..Default::default()
            },
            "pmf",
            "has no output \"pmf\"",
        ),
        (
            "plain.onnx",
            Default::default(),
            "evidential",
            "has no output \"log_evidence\"",
        ),
    ];
    for (file, v, kind, needle) in cases {
        std::fs::write(t.path().join(file), vanilla_onnx(v)).unwrap();
        let sc = scenario_with(
            t.path(),
            &format!("[[models]]\nname = \"Mine\"\nonnx = \"{file}\"\nkind = \"{kind}\"\n"),
            &["Vanilla"],
        );
        let err = expect_exit_2(&stage_on("learn", &sc, &out), file);
        assert!(err.contains(needle), "{file}: {err}");
    }
    // A missing file, and one that is not ONNX at all.
    std::fs::write(t.path().join("junk.onnx"), b"not a model").unwrap();
    for (file, needle) in [("absent.onnx", "cannot read"), ("junk.onnx", "not an ONNX")] {
        let sc = scenario_with(
            t.path(),
            &format!("[[models]]\nname = \"Mine\"\nonnx = \"{file}\"\nkind = \"pmf\"\n"),
            &["Vanilla"],
        );
        let err = expect_exit_2(&stage_on("learn", &sc, &out), file);
        assert!(err.contains(needle), "{file}: {err}");
    }
    // Nothing half-written: the tables are those of the run without the model.
    assert!(!out.join("learning/external.csv").exists());
    // `pietra run` checks the files before it simulates anything.
    let sc = scenario_with(
        t.path(),
        "[[models]]\nname = \"Mine\"\nonnx = \"wide.onnx\"\nkind = \"pmf\"\n",
        &["Vanilla"],
    );
    let fresh = t.path().join("fresh");
    expect_exit_2(&stage_on("run", &sc, &fresh), "wide.onnx");
    assert!(!fresh.join("maps").exists());
}

#[test]
fn an_onnx_path_that_is_not_a_regular_file_is_refused_without_reading_it() {
    // A FIFO blocked `learn` for ever (holding the run's lock) and /dev/zero read until memory
    // ran out: both, and a folder, are refused at once, with one line naming the file.
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("run");
    copy_run(&out);
    let fifo = t.path().join("pipe.onnx");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    std::os::unix::fs::symlink("/dev/zero", t.path().join("zero.onnx")).unwrap();
    std::fs::create_dir(t.path().join("folder.onnx")).unwrap();
    for (file, needle) in [
        ("pipe.onnx", "not a regular file"),
        ("zero.onnx", "not a regular file"),
        ("folder.onnx", "is a folder"),
    ] {
        let sc = scenario_with(
            t.path(),
            &format!("[[models]]\nname = \"Mine\"\nonnx = \"{file}\"\nkind = \"pmf\"\n"),
            &["Vanilla"],
        );
        let mut child = std::process::Command::new(common::bin())
            .args([
                "learn",
                "--scenario",
                sc.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .stderr(std::process::Stdio::piped())
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let start = std::time::Instant::now();
        while child.try_wait().unwrap().is_none() {
            if start.elapsed() > std::time::Duration::from_secs(60) {
                child.kill().unwrap();
                panic!("{file}: learn still runs after 60 s");
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        let o = child.wait_with_output().unwrap();
        let err = expect_exit_2(&o, file);
        assert!(err.contains(needle), "{file}: {err}");
    }
}

#[test]
fn a_user_models_name_and_navigation_use_are_checked_with_the_scenario() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("run");
    let cases = [
        (
            "[[models]]\nname = \"PIETRA\"\nonnx = \"m.onnx\"\nkind = \"pmf\"\n",
            vec!["Vanilla"],
            "models[0].name",
        ),
        (
            "[[models]]\nname = \"a b\"\nonnx = \"m.onnx\"\nkind = \"pmf\"\n",
            vec!["Vanilla"],
            "models[0].name",
        ),
        (
            "[[models]]\nname = \"M\"\nonnx = \"m.onnx\"\nkind = \"pmf\"\n[[models]]\nname = \"M\"\nonnx = \"n.onnx\"\nkind = \"pmf\"\n",
            vec!["Vanilla"],
            "models.name[1]",
        ),
        (
            "[[models]]\nname = \"M\"\nonnx = \"m.onnx\"\nkind = \"pmf\"\n",
            vec!["M+avoid"],
            "navigation.methods[0]",
        ),
        // Names whose files would collide with another method's (case-insensitively).
        (
            "[[models]]\nname = \"Physics-prior\"\nonnx = \"m.onnx\"\nkind = \"pmf\"\n",
            vec!["Vanilla"],
            "share its files with \"Physics prior\"",
        ),
        (
            "[[models]]\nname = \"PIETRA-avoid\"\nonnx = \"m.onnx\"\nkind = \"pmf\"\n",
            vec!["Vanilla"],
            "share its files with \"PIETRA+avoid\"",
        ),
        (
            "[[models]]\nname = \"pietra\"\nonnx = \"m.onnx\"\nkind = \"pmf\"\n",
            vec!["Vanilla"],
            "share its files with \"PIETRA\"",
        ),
        (
            "[[models]]\nname = \"U\"\nonnx = \"m.onnx\"\nkind = \"evidential\"\n[[models]]\nname = \"U-avoid\"\nonnx = \"n.onnx\"\nkind = \"pmf\"\n",
            vec!["Vanilla"],
            "models[0].name: \"U+avoid\" would share its files with \"U-avoid\"",
        ),
        (
            "[[models]]\nname = \"M\"\nonnx = \"m.onnx\"\nkind = \"logits\"\n",
            vec!["Vanilla"],
            "unknown variant `logits`",
        ),
    ];
    for (models, methods, needle) in cases {
        let sc = scenario_with(t.path(), models, &methods);
        expect_exit_2(&stage_on("learn", &sc, &out), needle);
    }
}

#[test]
fn the_example_scenario_is_the_quick_one_with_a_user_model() {
    let quick = pietra::Scenario::load(&root().join("scenarios/quick.toml")).unwrap();
    let byom = pietra::Scenario::load(&root().join("scenarios/examples/byom.toml")).unwrap();
    // The same run folder, data and trainings: the example reuses the quick suite's.
    assert_eq!(byom.scenario.name, quick.scenario.name);
    assert_eq!(byom.data_fingerprint(), quick.data_fingerprint());
    assert_eq!(
        serde_json::to_value(&byom.learning).unwrap(),
        serde_json::to_value(&quick.learning).unwrap()
    );
    // Every built-in navigation method it keeps has the quick suite's trials: the navigation
    // settings differ only by the user model.
    let (mut a, b) = (byom.navigation.clone(), quick.navigation.clone());
    assert_eq!(a.methods.pop().as_deref(), Some("MyNet"));
    assert_eq!(
        serde_json::to_value(&a).unwrap(),
        serde_json::to_value(&b).unwrap()
    );
    assert_eq!(byom.models.len(), 1);
    assert_eq!(
        pietra::navigate::fingerprint(&byom.navigation, 1),
        pietra::navigate::fingerprint(&quick.navigation, 1)
    );
}

/// An evidential model with no evidence anywhere: a uniform `pmf` and `log_evidence` -30 for
/// `f` features, so its posterior is the physics prior itself.
fn no_evidence_onnx(f: usize, n_bins: usize) -> Vec<u8> {
    use onnx::*;
    let b = n_bins;
    model(pb::GraphProto {
        name: "no-evidence".into(),
        node: vec![
            node("Gemm", &["features", "w", "c"], "zero", vec![("transB", 1)]),
            node("Reshape", &["zero", "shape"], "zero3", vec![]),
            node("Softmax", &["zero3"], "pmf", vec![("axis", 2)]),
            node(
                "Gemm",
                &["features", "we", "ce"],
                "log_evidence",
                vec![("transB", 1)],
            ),
        ],
        initializer: vec![
            tensor("w", &[4 * b, f], vec![0.0; 4 * b * f]),
            tensor("c", &[4 * b], vec![0.0; 4 * b]),
            ints("shape", vec![-1, 4, b as i64]),
            tensor("we", &[4, f], vec![0.0; 4 * f]),
            tensor("ce", &[4], vec![-30.0; 4]),
        ],
        input: vec![value("features", &[None, Some(f as i64)])],
        output: vec![
            value("pmf", &[None, Some(4), Some(b as i64)]),
            value("log_evidence", &[None, Some(4)]),
        ],
        ..Default::default()
    })
}

#[test]
fn in_the_arena_a_model_without_evidence_drives_as_the_physics_prior() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("run");
    let base = root().join("scenarios/arena_smoke.toml");
    let sc0 = pietra::Scenario::load(&base).unwrap();
    // The feature width of the arena's patches (the layout the dataset will have).
    let layout = pietra::dataset::FeatureLayout::new(&sc0.dataset, &sc0.vehicle);
    std::fs::write(
        t.path().join("none.onnx"),
        no_evidence_onnx(layout.len(), sc0.dataset.n_bins),
    )
    .unwrap();
    let text = std::fs::read_to_string(&base).unwrap().replace(
        "methods = [\"PIETRA\", \"EVORA\", \"Physics prior\"]",
        "methods = [\"PIETRA\", \"EVORA\", \"Physics prior\", \"None\", \"None+avoid\"]",
    );
    let sc = t.path().join("arena_byom.toml");
    std::fs::write(
        &sc,
        format!(
            "{text}\n[[models]]\nname = \"None\"\nonnx = \"none.onnx\"\nkind = \"evidential\"\n"
        ),
    )
    .unwrap();
    ok(&stage_on("run", &sc, &out));
    let trials = std::fs::read_to_string(out.join("arena/trials.csv")).unwrap();
    let of = |m: &str| -> Vec<String> {
        trials
            .lines()
            .filter(|l| l.starts_with(&format!("{m},")))
            .map(|l| l.split_once(',').unwrap().1.to_string())
            .collect()
    };
    assert_eq!(of("None").len(), 2);
    // Nothing is below the lowest training evidence: avoidance changes nothing.
    assert_eq!(of("None+avoid"), of("None"), "{trials}");
    // The posterior is the prior (to float rounding: tract's against burn's arithmetic).
    // The cost-to-go sums the whole map, so rounding anywhere reaches the path: the same
    // ending and route, times and lengths within 2 %.
    let cols = |l: &str| l.split(',').map(String::from).collect::<Vec<_>>();
    for (a, b) in of("None").iter().zip(of("Physics prior")) {
        let (a, b) = (cols(a), cols(&b));
        // trial,map,bush_height_m,bush_cover,success,end,time_to_goal_s,path_length_m,route
        assert_eq!(a[..6], b[..6], "{trials}");
        assert_eq!(a[8], b[8], "route: {trials}");
        for k in [6, 7] {
            let (x, y): (f64, f64) = (a[k].parse().unwrap(), b[k].parse().unwrap());
            assert!((x - y).abs() <= 0.02 * y.abs().max(1.0), "{trials}");
        }
    }
    let summary = std::fs::read_to_string(out.join("arena/summary.csv")).unwrap();
    assert!(
        summary.contains("\nNone,") && summary.contains("\nNone+avoid,"),
        "{summary}"
    );
    let auroc = std::fs::read_to_string(out.join("learning/auroc.csv")).unwrap();
    assert!(auroc.contains("\nNone,"), "{auroc}");
}

#[test]
fn an_evidential_user_models_posterior_is_pietras() {
    use rand::{RngExt, SeedableRng};
    // pietra::model::posterior with log q = 0, no budget and the log scales carrying log n is
    // beta = B p_prior + n p: what `combine` computes from a user model's outputs.
    let (n, b) = (64usize, 12usize);
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let pmf_of = |r: &mut rand_chacha::ChaCha8Rng| -> Vec<f32> {
        (0..n * 4)
            .flat_map(|_| {
                let v: Vec<f32> = (0..b).map(|_| r.random_range(0.01f32..1.0)).collect();
                let s: f32 = v.iter().sum();
                v.into_iter().map(move |x| x / s)
            })
            .collect()
    };
    let (p, prior) = (pmf_of(&mut r), pmf_of(&mut r));
    // Low, middle and high evidence, and past the clamp at both ends.
    let log_n: Vec<f32> = (0..n * 4)
        .map(|i| [-40.0, -3.0, 0.0, 2.5, 9.0, 40.0][i % 6] + r.random_range(-0.5f32..0.5))
        .collect();
    let got = pietra::user_models::combine(&p, Some(&log_n), &prior, b);
    let dev = pietra::model::device(false);
    let t3 = |v: &[f32]| {
        burn::tensor::Tensor::<3>::from_data(
            burn::tensor::TensorData::new(v.to_vec(), [n, 4, b]),
            &dev,
        )
    };
    let beta = pietra::model::posterior(
        t3(&p),
        pietra::model::tensor1(vec![0.0; n], &dev),
        Some(pietra::model::tensor2(log_n.clone(), n, 4, &dev)),
        t3(&prior),
        b as f64,
        0.0,
    );
    let beta = pietra::model::values(beta);
    for (row, want) in beta.chunks(b).enumerate() {
        let s: f32 = want.iter().sum();
        for (j, &x) in want.iter().enumerate() {
            let (g, w) = (got.pmf[row * b + j], x / s);
            assert!(
                (g - w).abs() < 1e-6,
                "row {row} bin {j}: {g} vs PIETRA's {w}"
            );
        }
    }
    for (i, v) in got.log_evidence.iter().enumerate() {
        let mean = log_n[i * 4..i * 4 + 4]
            .iter()
            .map(|&x| x as f64)
            .sum::<f64>()
            / 4.0;
        assert!((*v as f64 - mean.clamp(-30.0, 30.0)).abs() < 1e-5);
    }
}

/// A linear PMF model over `f` features: `pmf = softmax(W x + c)` per parameter, with a batch
/// of `batch` rows (None: symbolic). `batch_mean` adds a tenth of the batch's summed logits to every row (a
/// model whose rows depend on their neighbours); `blow_up` routes the features through a
/// `[N, f, 10^6]` tensor first (a shape that implies terabytes).
fn linear_onnx(f: usize, b: usize, batch: Option<i64>, batch_mean: bool, blow_up: bool) -> Vec<u8> {
    use onnx::*;
    let w: Vec<f32> = (0..4 * b * f)
        .map(|i| ((i * 7 % 11) as f32 - 5.0) * 0.01)
        .collect();
    let mut nodes = Vec::new();
    let mut init = vec![
        tensor("w", &[4 * b, f], w),
        tensor("c", &[4 * b], vec![0.0; 4 * b]),
        ints("shape", vec![-1, 4, b as i64]),
    ];
    let mut x = "features";
    if blow_up {
        init.push(ints("col", vec![-1, f as i64, 1]));
        init.push(ints("wide", vec![1, 1, 1_000_000]));
        init.push(ints("last", vec![2]));
        nodes.push(node("Reshape", &["features", "col"], "x3", vec![]));
        nodes.push(node("Expand", &["x3", "wide"], "huge", vec![]));
        nodes.push(node(
            "ReduceSum",
            &["huge", "last"],
            "x_back",
            vec![("keepdims", 0)],
        ));
        x = "x_back";
    }
    nodes.push(node("Gemm", &[x, "w", "c"], "logits", vec![("transB", 1)]));
    let mut logits = "logits";
    if batch_mean {
        init.push(ints("rows", vec![0]));
        init.push(tensor("tenth", &[1], vec![0.1]));
        nodes.push(node(
            "ReduceSum",
            &["logits", "rows"],
            "sum",
            vec![("keepdims", 1)],
        ));
        nodes.push(node("Mul", &["sum", "tenth"], "share", vec![]));
        nodes.push(node("Add", &["logits", "share"], "shifted", vec![]));
        logits = "shifted";
    }
    nodes.push(node("Reshape", &[logits, "shape"], "logits3", vec![]));
    nodes.push(node("Softmax", &["logits3"], "pmf", vec![("axis", 2)]));
    model(pb::GraphProto {
        name: "linear".into(),
        node: nodes,
        initializer: init,
        input: vec![value("features", &[batch, Some(f as i64)])],
        output: vec![value("pmf", &[batch, Some(4), Some(b as i64)])],
        ..Default::default()
    })
}

#[test]
fn a_model_too_large_batch_dependent_or_nan_is_refused_before_anything_is_simulated() {
    // A fixed batch of 10^12 rows aborted the process allocating its padded input; a model
    // whose rows move with their neighbours gave other test errors at every batch size; NaN
    // outputs were found only after generate and every training. All three are refused on
    // loading, before a map is made, with one line naming the file.
    let t = tempfile::tempdir().unwrap();
    let sc0 = pietra::Scenario::load(&root().join("scenarios/smoke.toml")).unwrap();
    let f = pietra::dataset::FeatureLayout::new(&sc0.dataset, &sc0.vehicle).len();
    let b = sc0.dataset.n_bins;
    let files: [(&str, Vec<u8>, &str); 5] = [
        (
            "huge_batch.onnx",
            linear_onnx(f, b, Some(1_000_000_000_000), false, false),
            "fixed batch of 1000000000000 rows: at most 65536",
        ),
        (
            "huge_tensor.onnx",
            linear_onnx(f, b, None, false, true),
            "more than 1 GiB",
        ),
        (
            "batch_mean.onnx",
            linear_onnx(f, b, None, true, false),
            "must depend on that row alone",
        ),
        (
            "batch_mean_fixed.onnx",
            linear_onnx(f, b, Some(64), true, false),
            "must depend on that row alone",
        ),
        (
            "nan.onnx",
            vanilla_onnx(onnx::Variant {
                nan: true,
                ..Default::default()
            }),
            "synthetic sample 0 (the batch run on loading), parameter 0 holds NaN",
        ),
    ];
    for (file, bytes, needle) in files {
        std::fs::write(t.path().join(file), bytes).unwrap();
        let sc = scenario_with(
            t.path(),
            &format!("[[models]]\nname = \"Mine\"\nonnx = \"{file}\"\nkind = \"pmf\"\n"),
            &["Vanilla"],
        );
        for s in ["learn", "run"] {
            let fresh = t.path().join(format!("fresh_{s}"));
            let err = expect_exit_2(&stage_on(s, &sc, &fresh), file);
            assert!(err.contains(needle), "{file}: {err}");
            assert!(!fresh.join("maps").exists() && !fresh.join("dataset").exists());
        }
    }
    // The same linear model without the batch mean passes, with a symbolic and a fixed batch
    // (of 1, where no row has a neighbour, too).
    for batch in [None, Some(64), Some(1)] {
        let m = pietra::user_models::UserModel::from_bytes(
            Path::new("linear.onnx"),
            &linear_onnx(f, b, batch, false, false),
            pietra::config::ModelKind::Pmf,
            pietra::learn::feature_shape_of(
                &pietra::dataset::FeatureLayout::new(&sc0.dataset, &sc0.vehicle),
                b,
            ),
        );
        assert!(m.is_ok(), "{batch:?}: {:?}", m.err());
    }
}

#[test]
fn report_checks_every_external_csv_cell_and_refuses_a_replaced_models_row() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("run");
    copy_run(&out);
    let onnx = t.path().join("vanilla.onnx");
    std::fs::write(&onnx, vanilla_onnx(Default::default())).unwrap();
    let sc = scenario_with(
        t.path(),
        "[[models]]\nname = \"MyVanilla\"\nonnx = \"vanilla.onnx\"\nkind = \"pmf\"\n",
        &["Vanilla", "MyVanilla"],
    );
    for s in ["learn", "navigate", "report"] {
        ok(&stage_on(s, &sc, &out));
    }
    let p = out.join("learning/external.csv");
    let good = std::fs::read_to_string(&p).unwrap();
    for (col, value, needle) in [
        ("overall", "nan", "column 'overall'"),
        ("kind", "evidential", "but models[0] is a pmf model"),
        ("onnx_fnv1a64", "zzzz", "is not 16 hex digits"),
        ("val_log_n_median", "1.5", "must be nan for a PMF model"),
        // The smoke test split has no ID sample.
        (
            "id",
            "0.5",
            "must be nan: the test split has no such sample",
        ),
    ] {
        std::fs::write(&p, common::set_cell(&good, 0, col, value)).unwrap();
        let err = expect_exit_2(&stage_on("report", &sc, &out), "external.csv");
        assert!(err.contains(needle), "{col} = {value}: {err}");
    }
    std::fs::write(&p, &good).unwrap();
    // The model file replaced: navigate redoes its maps and trials, and report refuses the
    // learning row of the old file until learn has run again.
    let sc0 = pietra::Scenario::load(&root().join("scenarios/smoke.toml")).unwrap();
    let layout = pietra::dataset::FeatureLayout::new(&sc0.dataset, &sc0.vehicle);
    std::fs::write(
        &onnx,
        linear_onnx(layout.len(), sc0.dataset.n_bins, None, false, false),
    )
    .unwrap();
    ok(&stage_on("navigate", &sc, &out));
    let err = expect_exit_2(&stage_on("report", &sc, &out), "onnx_fnv1a64");
    assert!(err.contains("run `pietra learn` again"), "{err}");
    ok(&stage_on("learn", &sc, &out));
    ok(&stage_on("report", &sc, &out));
}
