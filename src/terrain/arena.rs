//! The vegetation-and-ramp arena of the paper's hardware experiment (docs/arena.md;
//! `config::ArenaConfig`). Seeded per map:
//!
//! - every arena: a flat concrete floor (dirt, elevation 0);
//! - a training or validation arena (`Split::Train`, `Split::Val`): `turf_patches` turf
//!   rectangles (vegetation of `turf_height_m`, density `turf_density`) away from the start;
//! - a test arena: the obstacle band `band_x_m x band_y_m`. On `ramp_y_m`, a skateboard ramp
//!   along x: up slope (`ramp_slope_length_m`), a flat top, down slope, vertical sides (one
//!   heightfield cell). The rest of the band is turf with bushes: discs of radius
//!   `bush_radius_m`, height `h` (drawn per arena from `bush_height_m`, each bush within +-20 %)
//!   and stem density `bush_stem_density`, placed until they cover `bush_cover` (drawn per
//!   arena) of the bush area.
//!
//! The map's `veg_height_m` and `veg_density` hold what the physics needs; the elevation is the
//! ground (the camera's view, ground plus vegetation, is `Map::perceived_height_at`).

use rand::RngExt;
use std::f64::consts::PI;

use super::grid::{Map, Semantic, SpawnPose};
use crate::config::{ArenaConfig, Split};
use crate::rng::{self, Stage};

/// What a test arena was drawn with (for the trial tables).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArenaDraw {
    /// The arena's nominal bush height.
    pub bush_height_m: f64,
    /// The share of the bush area the bushes cover (as drawn).
    pub bush_cover: f64,
}

/// The bush height and cover of arena `id` (the same numbers [`generate_arena`] uses).
pub fn arena_draw(cfg: &ArenaConfig, seed: u64, id: usize) -> ArenaDraw {
    let mut r = rng::stream(seed, Stage::Terrain, id as u64);
    let u = |r: &mut rng::Rng, [a, b]: [f64; 2]| if b > a { r.random_range(a..=b) } else { a };
    ArenaDraw {
        bush_height_m: u(&mut r, cfg.bush_height_m),
        bush_cover: u(&mut r, cfg.bush_cover),
    }
}

/// The ramp's height at `x` (0 outside its run along x), for a point on its lateral extent.
pub fn ramp_profile(cfg: &ArenaConfig, x: f64) -> f64 {
    let [x0, x1] = cfg.band_x_m;
    let (h, l) = (cfg.ramp_height_m, cfg.ramp_slope_length_m);
    if x < x0 || x > x1 {
        0.0
    } else if x < x0 + l {
        h * (x - x0) / l
    } else if x > x1 - l {
        h * (x1 - x) / l
    } else {
        h
    }
}

/// Generates arena `id` of `split` with `n_spawns` start poses for the manual drives.
pub fn generate_arena(
    cfg: &ArenaConfig,
    seed: u64,
    id: usize,
    split: Split,
    n_spawns: usize,
) -> Map {
    let nx = (cfg.size_x_m / cfg.cell_m).round() as usize + 1;
    let ny = (cfg.size_y_m / cfg.cell_m).round() as usize + 1;
    let mut map = Map::flat(id, split, nx, ny, cfg.cell_m);
    let draw = arena_draw(cfg, seed, id);
    // Bushes and patches come from a stream of their own after the two draws.
    let mut r = rng::stream(seed, Stage::Terrain, (id as u64) | 1 << 40);
    if split == Split::Test {
        ramp_and_turf(cfg, &mut map);
        place_bushes(cfg, &mut map, &draw, &mut r);
    } else {
        turf_patches(cfg, &mut map, &mut r);
    }
    map.spawns = arena_spawns(cfg, seed, id, n_spawns);
    map
}

/// Node `i`'s position.
fn node_xy(map: &Map, i: usize) -> (f64, f64) {
    (
        (i % map.nx) as f64 * map.cell_m,
        (i / map.nx) as f64 * map.cell_m,
    )
}

/// Makes node `i` vegetation of height `h` and density `rho`.
fn set_veg(map: &mut Map, i: usize, h: f64, rho: f64) {
    map.semantic[i] = Semantic::Vegetation;
    map.veg_height_m[i] = h as f32;
    map.veg_density[i] = rho as f32;
}

/// Whether `y` lies across the ramp's band.
fn in_ramp(cfg: &ArenaConfig, y: f64) -> bool {
    (cfg.ramp_y_m[0]..=cfg.ramp_y_m[1]).contains(&y)
}

/// The test arena's obstacle band: the ramp across its rows, turf everywhere else in it.
fn ramp_and_turf(cfg: &ArenaConfig, map: &mut Map) {
    for i in 0..map.nx * map.ny {
        let (x, y) = node_xy(map, i);
        if !cfg.in_band(x, y) {
            continue;
        }
        if in_ramp(cfg, y) {
            map.elevation_m[i] = ramp_profile(cfg, x) as f32;
        } else {
            set_veg(map, i, cfg.turf_height_m, cfg.turf_density);
        }
    }
}

/// Bushes on the band's turf: discs until the drawn cover is reached (or a bounded number of
/// tries).
fn place_bushes(cfg: &ArenaConfig, map: &mut Map, draw: &ArenaDraw, r: &mut rng::Rng) {
    let (nx, ny, cell) = (map.nx, map.ny, map.cell_m);
    let bush_nodes = (0..nx * ny)
        .filter(|&i| {
            let (x, y) = node_xy(map, i);
            cfg.in_band(x, y) && !in_ramp(cfg, y)
        })
        .count();
    let want = (draw.bush_cover * bush_nodes as f64).round() as usize;
    let mut covered = 0usize;
    let mut tries = 0;
    while covered < want && tries < 10_000 {
        tries += 1;
        let (x0, x1) = (cfg.band_x_m[0], cfg.band_x_m[1]);
        let (y0, y1) = (cfg.band_y_m[0], cfg.band_y_m[1]);
        let cx = r.random_range(x0..=x1);
        let cy = r.random_range(y0..=y1);
        let rad = r.random_range(cfg.bush_radius_m[0]..=cfg.bush_radius_m[1]);
        let h = draw.bush_height_m * r.random_range(0.8..=1.2);
        if in_ramp(cfg, cy) {
            continue;
        }
        let (ix0, ix1) = (
            ((cx - rad) / cell).floor().max(0.0) as usize,
            (((cx + rad) / cell).ceil() as usize).min(nx - 1),
        );
        let (iy0, iy1) = (
            ((cy - rad) / cell).floor().max(0.0) as usize,
            (((cy + rad) / cell).ceil() as usize).min(ny - 1),
        );
        for iy in iy0..=iy1 {
            for ix in ix0..=ix1 {
                let (x, y) = (ix as f64 * cell, iy as f64 * cell);
                let i = iy * nx + ix;
                let inside = (x - cx).powi(2) + (y - cy).powi(2) <= rad * rad;
                if inside && cfg.in_band(x, y) && !in_ramp(cfg, y) {
                    if map.veg_height_m[i] as f64 <= cfg.turf_height_m {
                        covered += 1;
                    }
                    let top = (map.veg_height_m[i] as f64).max(h);
                    set_veg(map, i, top, cfg.bush_stem_density);
                }
            }
        }
    }
}

/// A training arena's turf patches, kept off the start.
fn turf_patches(cfg: &ArenaConfig, map: &mut Map, r: &mut rng::Rng) {
    for _ in 0..cfg.turf_patches {
        let w = r.random_range(cfg.turf_patch_m[0]..=cfg.turf_patch_m[1]);
        let h = r.random_range(cfg.turf_patch_m[0]..=cfg.turf_patch_m[1]);
        let x0 = r.random_range(0.0..=(cfg.size_x_m - w).max(0.0));
        let y0 = r.random_range(0.0..=(cfg.size_y_m - h).max(0.0));
        for i in 0..map.nx * map.ny {
            let (x, y) = node_xy(map, i);
            let near_start = (x - cfg.start_m[0]).abs() < 0.5 && (y - cfg.start_m[1]).abs() < 0.5;
            if (x0..=x0 + w).contains(&x) && (y0..=y0 + h).contains(&y) && !near_start {
                set_veg(map, i, cfg.turf_height_m, cfg.turf_density);
            }
        }
    }
}

/// Start poses of the manual drives: the arena's start for the first, then seeded poses on
/// the floor at least `drive_margin_m` inside the bounds and outside the obstacle band.
pub fn arena_spawns(cfg: &ArenaConfig, seed: u64, id: usize, n: usize) -> Vec<SpawnPose> {
    let mut r = rng::stream(seed, Stage::Spawn, id as u64);
    let m = cfg.drive_margin_m;
    let mut out = vec![SpawnPose {
        x_m: cfg.start_m[0],
        y_m: cfg.start_m[1],
        yaw_rad: cfg.start_yaw_deg.to_radians(),
    }];
    while out.len() < n {
        let x = r.random_range(m..=cfg.size_x_m - m);
        let y = r.random_range(m..=cfg.size_y_m - m);
        let yaw = r.random_range(-PI..PI);
        if !cfg.in_band(x, y) {
            out.push(SpawnPose {
                x_m: x,
                y_m: y,
                yaw_rad: yaw,
            });
        }
    }
    out.truncate(n);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> ArenaConfig {
        ArenaConfig::default()
    }

    #[test]
    fn a_test_arena_has_the_ramp_and_bushes_a_training_arena_only_turf() {
        let c = cfg();
        let test = generate_arena(&c, 3, 7, Split::Test, 4);
        let train = generate_arena(&c, 3, 0, Split::Train, 4);
        assert_eq!((test.nx, test.ny), (97, 81));
        assert!((test.size_x_m() - 9.6).abs() < 1e-9 && (test.size_y_m() - 8.0).abs() < 1e-9);
        // The ramp: its top at the band's middle, zero outside, on the ramp's lateral extent.
        let mid = 0.5 * (c.band_x_m[0] + c.band_x_m[1]);
        let ramp_y = 0.5 * (c.ramp_y_m[0] + c.ramp_y_m[1]);
        assert!((test.height_at(mid, ramp_y) - c.ramp_height_m).abs() < 1e-6);
        assert!(test.height_at(2.0, ramp_y).abs() < 1e-9);
        assert!(
            (test.height_at(c.band_x_m[0] + 0.45, ramp_y) - 0.5 * c.ramp_height_m).abs() < 1e-6,
            "half way up the slope"
        );
        assert!(
            test.height_at(mid, 2.0).abs() < 1e-9,
            "no ramp under the bushes"
        );
        assert!((c.ramp_angle_deg() - 15.52).abs() < 0.05);
        // Bushes: taller than turf, inside the band only; none on the ramp.
        let draw = arena_draw(&c, 3, 7);
        let tall: Vec<usize> = (0..test.nx * test.ny)
            .filter(|&i| test.veg_height_m[i] as f64 > c.turf_height_m + 1e-6)
            .collect();
        assert!(!tall.is_empty());
        for &i in &tall {
            let (x, y) = ((i % test.nx) as f64 * 0.1, (i / test.nx) as f64 * 0.1);
            assert!(c.in_band(x, y) && !(c.ramp_y_m[0]..=c.ramp_y_m[1]).contains(&y));
            let h = test.veg_height_m[i] as f64;
            assert!(h >= 0.8 * draw.bush_height_m - 1e-6 && h <= 1.2 * draw.bush_height_m + 1e-6);
            assert_eq!(
                test.veg_density[i] as f64,
                c.bush_stem_density as f32 as f64
            );
        }
        // Cover close to the drawn share.
        let bush_area = (0..test.nx * test.ny)
            .filter(|&i| {
                let (x, y) = ((i % test.nx) as f64 * 0.1, (i / test.nx) as f64 * 0.1);
                c.in_band(x, y) && !(c.ramp_y_m[0]..=c.ramp_y_m[1]).contains(&y)
            })
            .count();
        let cover = tall.len() as f64 / bush_area as f64;
        assert!(
            (cover - draw.bush_cover).abs() < 0.05,
            "{cover} vs {}",
            draw.bush_cover
        );
        // The training arena: flat, turf only, and the start on the floor.
        assert!(train.elevation_m.iter().all(|&h| h == 0.0));
        assert!(train.has_vegetation());
        assert!(
            train
                .veg_height_m
                .iter()
                .all(|&h| h == 0.0 || h as f64 == c.turf_height_m as f32 as f64)
        );
        assert_eq!(
            train.semantic_at(c.start_m[0], c.start_m[1]),
            Semantic::Dirt
        );
        assert_eq!(test.semantic_at(c.goal_m[0], c.goal_m[1]), Semantic::Dirt);
    }

    #[test]
    fn arenas_are_seeded_and_differ_between_test_maps() {
        let c = cfg();
        assert_eq!(
            generate_arena(&c, 5, 3, Split::Test, 2),
            generate_arena(&c, 5, 3, Split::Test, 2)
        );
        let (a, b) = (arena_draw(&c, 5, 3), arena_draw(&c, 5, 4));
        assert_ne!(a, b);
        for id in 0..50 {
            let d = arena_draw(&c, 5, id);
            assert!((c.bush_height_m[0]..=c.bush_height_m[1]).contains(&d.bush_height_m));
            assert!((c.bush_cover[0]..=c.bush_cover[1]).contains(&d.bush_cover));
        }
        let s = arena_spawns(&c, 5, 0, 6);
        assert_eq!(s.len(), 6);
        assert_eq!((s[0].x_m, s[0].y_m), (c.start_m[0], c.start_m[1]));
        assert!(s.iter().all(|p| !c.in_band(p.x_m, p.y_m)));
    }
}
