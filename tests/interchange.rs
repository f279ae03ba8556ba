//! Interchange: `pietra export` round trips (the npz arrays read back equal the
//! dataset bit for bit; the safetensors model read back predicts the exported PMFs bit for bit),
//! and a user's dataset in the same layout trains (the smoke dataset exported and imported
//! trains to the same runs.csv bytes), with one-line errors naming the array.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use pietra::config::Split;
use pietra::export::{NpyArray, NpyData, read_model_safetensors, read_npz, write_npz};

mod common;
use common::*;

/// The smoke suite's generate + learn, then `pietra export` (made once per test binary).
fn exported() -> &'static Path {
    static A: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &A.get_or_init(|| {
        let t = tempfile::tempdir().unwrap();
        let a = t.path().join("A");
        ok(&stage("generate", &a));
        ok(&stage("learn", &a));
        let s = ok(&stage("export", &a));
        assert!(s.contains("PIETRA"), "{s}");
        (t, a)
    })
    .1
}

fn scenario() -> pietra::Scenario {
    pietra::Scenario::load(&root().join("scenarios/smoke.toml")).unwrap()
}

fn f32s(a: &NpyArray) -> &[f32] {
    match &a.data {
        NpyData::F32(v) => v,
        other => panic!("not f32: {other:?}"),
    }
}

#[test]
fn the_npz_arrays_are_the_dataset_bit_for_bit() {
    let a = exported();
    let sc = scenario();
    let d = pietra::dataset::Dataset::load(a, Some(sc.data_fingerprint())).unwrap();
    let s = &d.samples;
    let f = d.index.layout.len();
    let mut seen = 0;
    for sp in Split::ALL {
        let arrays = read_npz(&a.join(format!("export/dataset/{}.npz", sp.name()))).unwrap();
        let idx: Vec<usize> = (0..s.len()).filter(|&i| d.split[i] == sp).collect();
        let n = idx.len() as u64;
        seen += idx.len();
        let feats = &arrays["features"];
        assert_eq!(
            feats.shape,
            vec![
                n,
                3,
                d.index.layout.n_long as u64,
                d.index.layout.n_lat as u64
            ]
        );
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let want: Vec<f32> = idx
            .iter()
            .flat_map(|&i| s.features[i * f..(i + 1) * f].to_vec())
            .collect();
        assert_eq!(bits(f32s(feats)), bits(&want), "{sp:?} features");
        let want: Vec<f32> = idx
            .iter()
            .flat_map(|&i| s.targets[i * 4..i * 4 + 4].to_vec())
            .collect();
        assert_eq!(
            bits(f32s(&arrays["targets"])),
            bits(&want),
            "{sp:?} targets"
        );
        let want: Vec<f32> = idx.iter().map(|&i| s.unevenness[i]).collect();
        assert_eq!(bits(f32s(&arrays["unevenness"])), bits(&want));
        let NpyData::Bool(mask) = &arrays["mask"].data else {
            panic!("mask is bool")
        };
        let want: Vec<bool> = idx
            .iter()
            .flat_map(|&i| (0..4).map(move |k| s.mask[i] & (1 << k) != 0))
            .collect();
        assert_eq!(mask, &want);
        let NpyData::Bool(is_id) = &arrays["is_id"].data else {
            panic!("is_id is bool")
        };
        assert_eq!(is_id, &idx.iter().map(|&i| d.is_id(i)).collect::<Vec<_>>());
        let NpyData::U32(map) = &arrays["map_id"].data else {
            panic!("map_id is u32")
        };
        assert_eq!(map, &idx.iter().map(|&i| s.map[i]).collect::<Vec<_>>());
        // The physics prior's PMFs sum to 1.
        for row in f32s(&arrays["prior_pmf"]).chunks(12) {
            assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        }
    }
    assert_eq!(seen, s.len());
    // Exporting again gives the same bytes.
    let before = std::fs::read(a.join("export/dataset/test.npz")).unwrap();
    let t = tempfile::tempdir().unwrap();
    let b = t.path().join("B");
    std::process::Command::new("cp")
        .args(["-a", a.to_str().unwrap(), b.to_str().unwrap()])
        .status()
        .unwrap();
    ok(&stage("export", &b));
    assert_eq!(
        before,
        std::fs::read(b.join("export/dataset/test.npz")).unwrap()
    );
}

#[test]
fn an_exported_model_read_back_predicts_the_exported_pmfs_bit_for_bit() {
    let a = exported();
    let sc = scenario();
    let d = pietra::dataset::Dataset::load(a, Some(sc.data_fingerprint())).unwrap();
    let bins = pietra::bins::ParamBins::from_config(&sc.dataset);
    let prior = pietra::prior::fit_prior(&sc, &d).unwrap().prior;
    let phys = pietra::prior::PhysicsPrior::new(&prior, bins);
    let data = pietra::train::Prepared::new(&d, &bins, &phys);
    for m in ["PIETRA", "EVORA", "PI", "Vanilla"] {
        let side: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(a.join(format!("export/models/{m}.json"))).unwrap(),
        )
        .unwrap();
        let cfg: pietra::model::NetConfig = serde_json::from_value(side["net"].clone()).unwrap();
        let path = a.join(format!("export/models/{m}.safetensors"));
        let (net, norm) =
            read_model_safetensors(&std::fs::read(&path).unwrap(), &cfg, &path).unwrap();
        assert_eq!(norm.0.len(), cfg.n_features);
        // The sidecar carries the same normalisation as the tensors.
        let side_mean: Vec<f32> = serde_json::from_value(side["norm_mean"].clone()).unwrap();
        let side_std: Vec<f32> = serde_json::from_value(side["norm_std"].clone()).unwrap();
        assert_eq!((side_mean, side_std), norm);
        let method = pietra::learn::method_by_name(m).unwrap();
        let t = pietra::train::Trained::from_net(method, net, cfg);
        let p = pietra::train::predict(&t, &data, &data.test);
        let want = read_npz(&a.join(format!("export/predictions/{m}.npz"))).unwrap();
        let want = f32s(&want["pmf"]);
        assert_eq!(p.pmf.len(), want.len());
        assert!(
            p.pmf
                .iter()
                .zip(want)
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "{m}: the re-imported model predicts other PMFs"
        );
    }
}

/// A scenario that imports `dir`, written into `t`.
fn import_scenario(t: &Path, dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/smoke.toml")).unwrap();
    let p = t.join("import.toml");
    std::fs::write(
        &p,
        format!("{text}\n[import]\ndataset = \"{}\"\n", dir.display()),
    )
    .unwrap();
    p
}

#[test]
fn the_exported_dataset_imported_trains_to_the_same_runs() {
    let a = exported();
    let t = tempfile::tempdir().unwrap();
    let sc = import_scenario(t.path(), &a.join("export/dataset"));
    let out = t.path().join("I");
    ok(&stage_on("learn", &sc, &out));
    for f in ["runs.csv", "table1.csv", "table2.csv"] {
        assert_eq!(
            std::fs::read(a.join("learning").join(f)).unwrap(),
            std::fs::read(out.join("learning").join(f)).unwrap(),
            "{f}"
        );
    }
    // The stages that need the simulator refuse an imported dataset.
    expect_exit_2(&stage_on("navigate", &sc, &out), "import");
    // Another scenario seed: every training's random stream starts from it, so none is reused
    // (an imported dataset's fingerprint is its content's, which has no seed in it).
    let text = std::fs::read_to_string(&sc).unwrap();
    assert!(text.contains("seed = 7\n"));
    std::fs::write(&sc, text.replacen("seed = 7\n", "seed = 8\n", 1)).unwrap();
    let o = ok(&stage_on("learn", &sc, &out));
    assert!(o.contains("(12 run now, 0 reused)"), "{o}");
}

/// A change to one split's arrays.
type Damage = dyn Fn(&mut Vec<(String, NpyArray)>);

#[test]
fn a_damaged_import_is_one_line_naming_the_array() {
    let a = exported();
    let src = a.join("export/dataset");
    let cases: Vec<(&str, Box<Damage>, &str)> = vec![
        (
            "missing array",
            Box::new(|v| v.retain(|(n, _)| n != "unevenness")),
            "'unevenness'",
        ),
        (
            "NaN feature",
            Box::new(|v| {
                let f = &mut v.iter_mut().find(|(n, _)| n == "features").unwrap().1;
                if let NpyData::F32(x) = &mut f.data {
                    x[5] = f32::NAN;
                }
            }),
            "'features': non-finite",
        ),
        (
            "wrong shape",
            Box::new(|v| {
                let f = &mut v.iter_mut().find(|(n, _)| n == "targets").unwrap().1;
                f.shape = vec![f.shape[0] * 2, 2];
            }),
            "'targets': shape",
        ),
        (
            "wrong dtype",
            Box::new(|v| {
                let f = &mut v.iter_mut().find(|(n, _)| n == "mask").unwrap().1;
                let NpyData::Bool(b) = &f.data else { panic!() };
                f.data = NpyData::F32(b.iter().map(|&x| x as u8 as f32).collect());
            }),
            "'mask': dtype float32",
        ),
        (
            "target out of range",
            Box::new(|v| {
                let f = &mut v.iter_mut().find(|(n, _)| n == "targets").unwrap().1;
                if let NpyData::F32(x) = &mut f.data {
                    x[0] = 1.5;
                }
            }),
            "outside the bins' range",
        ),
        (
            "not a PMF",
            Box::new(|v| {
                let f = &mut v.iter_mut().find(|(n, _)| n == "prior_pmf").unwrap().1;
                if let NpyData::F32(x) = &mut f.data {
                    x[0] += 0.5;
                }
            }),
            "'prior_pmf': row 0",
        ),
        (
            "no present targets",
            Box::new(|v| {
                let f = &mut v.iter_mut().find(|(n, _)| n == "mask").unwrap().1;
                if let NpyData::Bool(x) = &mut f.data {
                    x.iter_mut().for_each(|m| *m = false);
                }
            }),
            "'mask': no present targets for psi1",
        ),
        (
            "one parameter without targets",
            Box::new(|v| {
                let f = &mut v.iter_mut().find(|(n, _)| n == "mask").unwrap().1;
                if let NpyData::Bool(x) = &mut f.data {
                    x.iter_mut().skip(2).step_by(4).for_each(|m| *m = false);
                }
            }),
            "'mask': no present targets for psi3",
        ),
        (
            "float64 beyond float32",
            Box::new(|v| {
                let f = &mut v.iter_mut().find(|(n, _)| n == "unevenness").unwrap().1;
                if let NpyData::F32(x) = &f.data {
                    let mut y: Vec<f64> = x.iter().map(|&u| u as f64).collect();
                    y[1] = 1e300;
                    f.data = NpyData::F64(y);
                }
            }),
            "'unevenness': value 1e300 at flat index 1 overflows float32",
        ),
    ];
    for (what, damage, needle) in cases {
        let t = tempfile::tempdir().unwrap();
        let dir = t.path().join("data");
        std::fs::create_dir_all(&dir).unwrap();
        for sp in ["train", "val", "test"] {
            let mut arrays: Vec<(String, NpyArray)> = read_npz(&src.join(format!("{sp}.npz")))
                .unwrap()
                .into_iter()
                .collect();
            if sp == "val" {
                damage(&mut arrays);
            }
            let refs: Vec<(&str, NpyArray)> = arrays
                .iter()
                .map(|(n, a)| (n.as_str(), a.clone()))
                .collect();
            write_npz(&dir.join(format!("{sp}.npz")), &refs).unwrap();
        }
        let sc = import_scenario(t.path(), &dir);
        let out = t.path().join("o");
        let e = expect_exit_2(&stage_on("learn", &sc, &out), needle);
        assert!(e.contains("val.npz"), "{what}: {e}");
        assert!(!out.join("learning").exists(), "{what}: nothing trained");
    }
    // A missing split file.
    let t = tempfile::tempdir().unwrap();
    let sc = import_scenario(t.path(), t.path());
    expect_exit_2(&stage_on("learn", &sc, &t.path().join("o")), "train.npz");
}
