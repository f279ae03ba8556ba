//! A ball swept down a line onto the map's surface as rapier's heightfield triangulates it: the
//! ball-cast car's wheels (`sim::ball_car`). Pure geometry in the map frame, in f64; every
//! vertex, edge and face near the sweep is tested exactly, so the first touch is the one parry's
//! shape cast finds (within 2 mm on 3,200 sweeps along rock-map drives: `examples/raycast_car.rs`),
//! at a twentieth of its cost.

use crate::terrain::Map;

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `b + s a`.
fn axpy(s: f64, a: V3, b: V3) -> V3 {
    [b[0] + s * a[0], b[1] + s * a[1], b[2] + s * a[2]]
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The first touch of a ball of radius `r` whose centre moves from `c0` along the unit `a`, on
/// the vertex `p`: the distance moved and the touched point.
fn touch_vertex(c0: V3, a: V3, r: f64, p: V3) -> Option<(f64, V3)> {
    let w = sub(p, c0);
    let t = dot(w, a);
    let d2 = dot(w, w) - t * t;
    (d2 <= r * r).then(|| (t - (r * r - d2).sqrt(), p))
}

/// The same on the inside of the segment from `p` to `q` (its ends are vertices).
fn touch_edge(c0: V3, a: V3, r: f64, p: V3, q: V3) -> Option<(f64, V3)> {
    let e = sub(q, p);
    let ee = dot(e, e);
    let w = sub(c0, p);
    let perp = |v: V3| axpy(-dot(v, e) / ee, e, v);
    let (wp, ap) = (perp(w), perp(a));
    let (qa, qb, qc) = (dot(ap, ap), dot(ap, wp), dot(wp, wp) - r * r);
    let disc = qb * qb - qa * qc;
    if qa < 1e-12 || disc < 0.0 {
        return None;
    }
    let s = (-qb - disc.sqrt()) / qa;
    let u = dot(axpy(s, a, w), e) / ee;
    (0.0..=1.0).contains(&u).then(|| (s, axpy(u, e, p)))
}

/// The same on the inside of the triangle `t` (counter-clockwise seen from above).
fn touch_face(c0: V3, a: V3, r: f64, t: [V3; 3]) -> Option<(f64, V3)> {
    let n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
    let n = {
        let l = dot(n, n).sqrt();
        [n[0] / l, n[1] / l, n[2] / l]
    };
    let an = dot(a, n);
    if an > -1e-9 {
        return None;
    }
    let s = (r - dot(sub(c0, t[0]), n)) / an;
    let q = axpy(-r, n, axpy(s, a, c0));
    let side = |u: V3, v: V3| (v[0] - u[0]) * (q[1] - u[1]) - (v[1] - u[1]) * (q[0] - u[0]);
    (side(t[0], t[1]) >= 0.0 && side(t[1], t[2]) >= 0.0 && side(t[2], t[0]) >= 0.0)
        .then_some((s, q))
}

/// Where a ball of radius `r`, swept from `c0` along the unit `a` for at most `max` (map frame),
/// first touches the map's surface as rapier's heightfield triangulates it (each cell cut along
/// the diagonal from its (ix, iy) node to its (ix + 1, iy + 1) node): the distance swept, the
/// ground point and the outward unit normal there; none within `max`. The distance is negative
/// where the ball at the start already overlaps the surface (the first touch lies behind the
/// start). A downward sweep skips
/// the cells wholly below the ball's lowest point: nothing in them is touched within `max`.
pub fn sweep_ball(m: &Map, c0: V3, a: V3, r: f64, max: f64) -> Option<(f64, V3, V3)> {
    let c1 = axpy(max, a, c0);
    let cell = m.cell_m;
    let range = |i: usize, n: usize| {
        let lo = ((c0[i].min(c1[i]) - r) / cell).floor().max(0.0) as usize;
        let hi = (((c0[i].max(c1[i]) + r) / cell).ceil().max(0.0) as usize).min(n - 1);
        (lo, hi)
    };
    let ((x0, x1), (y0, y1)) = (range(0, m.nx), range(1, m.ny));
    // A feature below the ball's lowest point along the sweep could only be touched past
    // `max`; with the sweep pointing up (a car on its roof) nothing is skipped.
    let lowest = if a[2] < 0.0 {
        c1[2] - r
    } else {
        f64::NEG_INFINITY
    };
    let node = |ix: usize, iy: usize| [ix as f64 * cell, iy as f64 * cell, m.node(ix, iy) as f64];
    let mut best: Option<(f64, V3)> = None;
    let mut keep = |h: Option<(f64, V3)>| {
        if let Some((s, p)) = h
            && s <= max
            && best.is_none_or(|(b, _)| s < b)
        {
            best = Some((s, p));
        }
    };
    for iy in y0..=y1 {
        for ix in x0..=x1 {
            let (ex, ny) = ((ix + 1).min(x1), (iy + 1).min(y1));
            let top = [(ix, iy), (ex, iy), (ix, ny), (ex, ny)]
                .map(|(i, j)| m.node(i, j))
                .into_iter()
                .fold(f32::NEG_INFINITY, f32::max);
            if (top as f64) < lowest {
                continue;
            }
            let p = node(ix, iy);
            keep(touch_vertex(c0, a, r, p));
            if ix < x1 {
                keep(touch_edge(c0, a, r, p, node(ix + 1, iy)));
            }
            if iy < y1 {
                keep(touch_edge(c0, a, r, p, node(ix, iy + 1)));
            }
            if ix < x1 && iy < y1 {
                let (e, ne, n) = (node(ix + 1, iy), node(ix + 1, iy + 1), node(ix, iy + 1));
                keep(touch_edge(c0, a, r, p, ne));
                keep(touch_face(c0, a, r, [p, e, ne]));
                keep(touch_face(c0, a, r, [p, ne, n]));
            }
        }
    }
    let (s, p) = best?;
    let n = sub(axpy(s, a, c0), p);
    let l = dot(n, n).sqrt().max(1e-12);
    Some((s, p, [n[0] / l, n[1] / l, n[2] / l]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Split;

    /// A plane z = gx x + gy y sampled on a grid of `n` x `n` nodes 0.1 m apart.
    fn plane(n: usize, gx: f64, gy: f64) -> Map {
        let mut m = Map::flat(0, Split::Train, n, n, 0.1);
        for iy in 0..n {
            for ix in 0..n {
                m.elevation_m[iy * n + ix] = (gx * ix as f64 * 0.1 + gy * iy as f64 * 0.1) as f32;
            }
        }
        m
    }

    #[test]
    fn a_ball_dropped_on_a_plane_touches_it_where_the_closed_form_says() {
        // A ball of radius r dropped straight down from height h above the plane's point under
        // it touches after h - r / cos(slope), at the foot of the normal through its centre.
        for (gx, gy) in [(0.0, 0.0), (0.3, 0.0), (-0.2, 0.45), (0.6, -0.6)] {
            let m = plane(61, gx, gy);
            let (x, y, h, r) = (3.03, 2.96, 1.0, 0.33);
            let z = gx * x + gy * y + h;
            let (s, p, n) =
                sweep_ball(&m, [x, y, z], [0.0, 0.0, -1.0], r, 2.0).expect("the plane is hit");
            let norm = (1.0 + gx * gx + gy * gy).sqrt();
            // The heights are stored in f32: within 1e-6 of the exact plane.
            let expect_s = h - r * norm;
            assert!((s - expect_s).abs() < 1e-6, "{s} vs {expect_s}");
            let want_n = [-gx / norm, -gy / norm, 1.0 / norm];
            for k in 0..3 {
                assert!(
                    (n[k] - want_n[k]).abs() < 1e-6,
                    "normal {n:?} vs {want_n:?}"
                );
            }
            let centre = [x, y, z - s];
            for k in 0..3 {
                assert!((p[k] - (centre[k] - r * want_n[k])).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn nothing_is_touched_beyond_the_sweep_and_an_overlapping_start_touches_behind_it() {
        let m = plane(31, 0.0, 0.0);
        assert!(sweep_ball(&m, [1.5, 1.5, 1.0], [0.0, 0.0, -1.0], 0.3, 0.69).is_none());
        assert!(sweep_ball(&m, [1.5, 1.5, 1.0], [0.0, 0.0, -1.0], 0.3, 0.71).is_some());
        // Started 0.1 m above the ground, the ball already overlaps it: the touch lies 0.2 m
        // behind the start (a wheel jammed into the ground at its suspension's top).
        let (s, _, n) = sweep_ball(&m, [1.5, 1.5, 0.1], [0.0, 0.0, -1.0], 0.3, 0.5).unwrap();
        assert!(
            (s + 0.2).abs() < 1e-6 && (n[2] - 1.0).abs() < 1e-12,
            "{s} {n:?}"
        );
    }

    #[test]
    fn a_spike_is_met_by_its_vertex_and_a_ridge_by_its_edge() {
        // One node raised 0.5 m: a ball coming down beside it (0.1 m off in x) meets the spike's
        // tip at the distance where the tip lies on its surface.
        let mut m = plane(31, 0.0, 0.0);
        m.elevation_m[15 * 31 + 15] = 0.5;
        let (x, y, z, r) = (1.6, 1.5, 2.0, 0.3);
        let (s, p, _) = sweep_ball(&m, [x, y, z], [0.0, 0.0, -1.0], r, 3.0).expect("hit");
        let expect = z - 0.5 - (r * r - 0.01f64).sqrt();
        assert!((s - expect).abs() < 1e-9, "{s} vs {expect}");
        assert!((p[0] - 1.5).abs() < 1e-12 && (p[2] - 0.5).abs() < 1e-12);
        // A ridge along x (row iy = 15 raised): the ball 0.05 m off in y meets its edge.
        let mut m = plane(31, 0.0, 0.0);
        for ix in 0..31 {
            m.elevation_m[15 * 31 + ix] = 0.5;
        }
        let (s, p, n) = sweep_ball(&m, [1.52, 1.55, z], [0.0, 0.0, -1.0], r, 3.0).expect("hit");
        let expect = z - 0.5 - (r * r - 0.0025f64).sqrt();
        assert!((s - expect).abs() < 1e-9, "{s} vs {expect}");
        assert!((p[1] - 1.5).abs() < 1e-12 && n[1] > 0.0);
    }

    #[test]
    fn on_a_rock_map_it_finds_what_parrys_shape_cast_finds() {
        use crate::sim::world::{ground_collider, to_map, to_rapier};
        use rapier3d::parry::query::{ShapeCastOptions, cast_shapes};
        use rapier3d::parry::shape::Ball;
        use rapier3d::prelude::*;
        let cfg = crate::config::TerrainConfig {
            size_m: 20.0,
            spawn_margin_m: 4.0,
            test_scale: 2.0,
            ..Default::default()
        };
        let m = crate::terrain::generate_map(&cfg, 3, 0, Split::Test, 1);
        let ground = ground_collider(&m, 0.8);
        let (r, max) = (0.33, 0.6);
        let (mut found, mut worst) = (0, 0.0f64);
        for i in 0..400 {
            // Tops on a lattice over the map, axes tilted up to ~17 degrees.
            let (x, y) = (2.0 + (i % 20) as f64 * 0.81, 2.0 + (i / 20) as f64 * 0.79);
            let z = m.height_at(x, y) + 0.5 + 0.1 * (i % 3) as f64;
            let t = 0.3 * ((i * 7) % 11) as f64 / 10.0 - 0.15;
            let a = [t, -0.5 * t, -1.0];
            let l = (a[0] * a[0] + a[1] * a[1] + 1.0f64).sqrt();
            let a = [a[0] / l, a[1] / l, a[2] / l];
            let ours = sweep_ball(&m, [x, y, z], a, r, max);
            let options = ShapeCastOptions {
                max_time_of_impact: max as f32,
                stop_at_penetration: true,
                compute_impact_geometry_on_penetration: true,
                ..ShapeCastOptions::default()
            };
            let theirs = cast_shapes(
                &Pose::from_translation(to_rapier(x, y, z)),
                to_rapier(a[0], a[1], a[2]),
                &Ball::new(r as f32),
                ground.position(),
                Vector::ZERO,
                ground.shape(),
                options,
            )
            .unwrap();
            match (ours, theirs) {
                (Some((s, _, _)), Some(hit)) => {
                    // Parry stops at an overlap at the start (0), where ours reports how far
                    // behind the start the touch lies.
                    let s = s.max(0.0);
                    found += 1;
                    worst = worst.max((s - hit.time_of_impact as f64).abs());
                }
                (None, None) => {}
                (o, t) => panic!(
                    "sweep {i} at {:?}: ours {o:?}, parry's {:?}",
                    [x, y, z],
                    t.map(|h| to_map(*ground.position() * h.witness2))
                ),
            }
        }
        assert!(found > 300, "only {found} of 400 sweeps hit the ground");
        eprintln!("{found} hits, largest difference {worst:e} m");
        assert!(worst < 3e-3, "largest difference in distance {worst} m");
    }
}
