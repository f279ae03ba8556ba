//! Verti-Bench worlds: the committed world (scenarios/verti_bench_ci) through every stage, its
//! pairs as tasks in the map's frame, and bad worlds refused with the file and what is wrong.

mod common;

use std::path::{Path, PathBuf};

use common::{expect_exit_2, ok, read_csv, root, run};

/// A copy of the committed Verti-Bench folder and of the CI scenario pointing at it, in `dir`.
fn copy_fixture(dir: &Path) -> (PathBuf, PathBuf) {
    let from = root().join("scenarios/verti_bench_ci");
    let to = dir.join("vb");
    for sub in ["Worlds", "Configs/Final"] {
        std::fs::create_dir_all(to.join(sub)).unwrap();
        for e in std::fs::read_dir(from.join(sub)).unwrap() {
            let p = e.unwrap().path();
            std::fs::copy(&p, to.join(sub).join(p.file_name().unwrap())).unwrap();
        }
    }
    let sc = std::fs::read_to_string(root().join("scenarios/verti_bench_smoke.toml"))
        .unwrap()
        .replace("folder = \"verti_bench_ci\"", "folder = \"vb\"");
    let path = dir.join("vb.toml");
    std::fs::write(&path, sc).unwrap();
    (to, path)
}

#[test]
fn the_committed_world_runs_every_stage_with_its_pairs_as_tasks() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    ok(&run(&[
        "run",
        "--scenario",
        "scenarios/verti_bench_smoke.toml",
        "--out",
        out.to_str().unwrap(),
    ]));
    // World 11 is 129 x 129 pixels of 1 m, 4.8 m from its lowest to its highest pixel.
    let w = pietra::config::read_world(&root().join("scenarios/verti_bench_ci"), 11).unwrap();
    assert_eq!((w.cell_m, w.height_range_m, w.pairs.len()), (1.0, 4.8, 10));
    assert_eq!(w.difficulty, "low");
    // Its first pair, (60, 0) to (-60, 0) from the world's centre, in the map's frame.
    let (h, rows) = read_csv(&out.join("navigation/trials.csv"));
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    assert_eq!(rows.len(), 2 * 8, "two tasks, eight methods");
    for r in &rows {
        assert_eq!(
            r[col("map")],
            "2",
            "the world follows the two generated maps"
        );
        let ends: Vec<f64> = ["start_x_m", "start_y_m", "goal_x_m", "goal_y_m"]
            .map(|c| r[col(c)].parse().unwrap())
            .to_vec();
        let want = if r[col("pair")] == "0" {
            [124.0, 64.0, 4.0, 64.0]
        } else {
            [
                w.pairs[1].0[0],
                w.pairs[1].0[1],
                w.pairs[1].1[0],
                w.pairs[1].1[1],
            ]
        };
        for (a, b) in ends.iter().zip(want) {
            assert!((a - b).abs() < 1e-3, "{r:?}: {ends:?} against {want:?}");
        }
    }
    // Success per method and difficulty (`navigation/verti_bench.csv`): low, then all, each a
    // recount of trials.csv.
    let (dh, drows) = read_csv(&out.join("navigation/verti_bench.csv"));
    assert_eq!(
        dh,
        [
            "method",
            "alpha",
            "difficulty",
            "n_worlds",
            "n_trials",
            "n_success",
            "success_rate"
        ]
    );
    assert_eq!(drows.len(), 8 * 2);
    for pair in drows.chunks(2) {
        let m = &pair[0][0];
        let solved = rows
            .iter()
            .filter(|r| &r[col("method")] == m && r[col("success")] == "1")
            .count();
        for (r, d) in pair.iter().zip(["low", "all"]) {
            assert_eq!(
                r[..6],
                [m.as_str(), "0.4", d, "1", "2", &solved.to_string()]
            );
        }
        // The results page has the same counts, one row per method and alpha.
        let page = std::fs::read_to_string(out.join("results.md")).unwrap();
        let cell = format!("{} ({solved}/2)", pair[0][6]);
        let row = format!("| {m} | 0.4 | {cell} | {cell} |");
        assert!(page.contains(&row), "results.md lacks {row}");
    }
    // The map is the heightmap, north row first: its elevations span the world's range.
    let map = pietra::dataset::load_map(&out, 2, None).unwrap();
    assert_eq!((map.nx, map.ny, map.cell_m), (129, 129, 1.0));
    let (lo, hi) = map
        .elevation_m
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    assert!(lo >= 0.0 && hi <= 4.8 + 1e-5 && hi - lo > 1.0, "{lo} {hi}");
    let grid = pietra::terrain::read_bmp_grid(&w.bmp).unwrap();
    let (ix, r) = (17, 5); // any pixel: column 17 of the fifth row from the north
    let want = grid.rows[r][ix] * 4.8;
    let got = map.elevation_m[(128 - r) * 129 + ix] as f64;
    assert!((got - want).abs() < 1e-5, "{got} against {want}");
}

/// `vb.toml` of `dir` after `edit` of the fixture: refused with exit 2 and one line naming
/// `needle`.
fn refused(name: &str, edit: impl FnOnce(&Path, &Path), needle: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let (vb, sc) = copy_fixture(tmp.path());
    edit(&vb, &sc);
    let out = tmp.path().join("out");
    let o = run(&[
        "run",
        "--scenario",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = expect_exit_2(&o, needle);
    assert!(
        !out.join("learning").exists(),
        "{name}: trained before refusing: {err}"
    );
}

fn edit_config(vb: &Path, f: impl FnOnce(String) -> String) {
    let p = vb.join("Configs/Final/config11_low.yaml");
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, f(text)).unwrap();
}

#[test]
fn bad_worlds_and_tasks_are_refused_with_the_file_and_the_fault() {
    refused(
        "a corrupt BMP",
        |vb, _| {
            let p = vb.join("Worlds/11.bmp");
            let b = std::fs::read(&p).unwrap();
            std::fs::write(&p, &b[..b.len() / 2]).unwrap();
        },
        "11.bmp: corrupt BMP",
    );
    refused(
        "not a BMP",
        |vb, _| std::fs::write(vb.join("Worlds/11.bmp"), b"P5 129 129 255\n").unwrap(),
        "11.bmp: not a readable BMP",
    );
    refused(
        "a colour pixel",
        |vb, _| {
            let p = vb.join("Worlds/11.bmp");
            let mut img = image::open(&p).unwrap().to_rgb8();
            img.put_pixel(3, 2, image::Rgb([10, 200, 30]));
            img.save_with_format(&p, image::ImageFormat::Bmp).unwrap();
        },
        "pixel at row 3, column 4 is (10, 200, 30), not grey",
    );
    refused(
        "a missing configuration",
        |vb, _| std::fs::remove_file(vb.join("Configs/Final/config11_low.yaml")).unwrap(),
        "world 11 has no configuration",
    );
    refused(
        "malformed YAML",
        |vb, _| edit_config(vb, |t| t.replacen("terrain: {", "terrain: [{", 1)),
        "config11_low.yaml",
    );
    refused(
        "a missing key",
        |vb, _| edit_config(vb, |t| t.replacen("max_height: 4.8, ", "", 1)),
        "max_height",
    );
    refused(
        "heights upside down",
        |vb, _| edit_config(vb, |t| t.replacen("max_height: 4.8", "max_height: -1.0", 1)),
        "config11_low.yaml: terrain.max_height (-1) is below terrain.min_height (0)",
    );
    refused(
        "a pair without a y",
        |vb, _| {
            edit_config(vb, |t| {
                t.replacen("start: [60.0, 0.0, 1.0]", "start: [60.0]", 1)
            })
        },
        "positions[0].start must start with a finite x and y",
    );
    refused(
        "a world of another difficulty",
        |_, sc| {
            let t = std::fs::read_to_string(sc).unwrap();
            std::fs::write(
                sc,
                t.replace("worlds = [11]", "worlds = [11]\ndifficulty = [\"high\"]"),
            )
            .unwrap();
        },
        "verti_bench.worlds: world 11 is \"low\"",
    );
    // A task off the map: found where the world is loaded, before anything trains.
    refused(
        "a task off the map",
        |vb, _| {
            edit_config(vb, |t| {
                t.replacen("start: [60.0, 0.0, 1.0]", "start: [70.0, 0.0, 1.0]", 1)
            })
        },
        "navigation.task[0].start: (134, 64) is off map 2",
    );
    // A task on a cliff: the heightmap made a 255-level step under the first start.
    refused(
        "a task on a cliff",
        |vb, _| {
            let p = vb.join("Worlds/11.bmp");
            let mut img = image::open(&p).unwrap().to_rgb8();
            for r in 0..129 {
                for c in 0..129 {
                    let v = if c >= 124 { 255 } else { 0 };
                    img.put_pixel(c, r, image::Rgb([v, v, v]));
                }
            }
            img.save_with_format(&p, image::ImageFormat::Bmp).unwrap();
            edit_config(vb, |t| t.replacen("max_height: 4.8", "max_height: 16.0", 1));
        },
        "navigation.task[0].start: (124, 64) on map 2 tilts the car",
    );
}
