//! Terrain features of a pose: the yaw-aligned footprint patch that the networks read, the
//! unevenness that defines ID/OOD, and the per-wheel inputs of the physics priors.

use crate::config::{DatasetConfig, VehicleConfig};
use crate::sim::wheel_offsets;
use crate::terrain::{Map, Semantic};

/// Number of channels of the feature patch: elevation relative to the footprint mean,
/// vegetation indicator, vegetation height.
pub const N_CHANNELS: usize = 3;

/// Length of the physics-prior input vector, see [`PriorInputs`].
pub const N_PRIOR_INPUTS: usize = 18;

/// The fixed grid in the robot frame on which the patch is resampled.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FeatureLayout {
    /// Cells along the heading.
    pub n_long: usize,
    /// Cells across the heading.
    pub n_lat: usize,
    /// Cell size.
    pub cell_m: f64,
    /// Footprint length (cells whose centre lies inside the footprint define its mean and
    /// unevenness).
    pub footprint_length_m: f64,
    /// Footprint width.
    pub footprint_width_m: f64,
}

impl FeatureLayout {
    /// The layout a scenario asks for.
    pub fn new(d: &DatasetConfig, v: &VehicleConfig) -> FeatureLayout {
        FeatureLayout {
            n_long: (d.patch_length_m / d.patch_cell_m).round().max(1.0) as usize,
            n_lat: (d.patch_width_m / d.patch_cell_m).round().max(1.0) as usize,
            cell_m: d.patch_cell_m,
            footprint_length_m: v.footprint_length_m,
            footprint_width_m: v.footprint_width_m,
        }
    }

    /// Cells per channel.
    pub fn cells(&self) -> usize {
        self.n_long * self.n_lat
    }

    /// Length of a feature vector (channel-major: channel, then row along the heading, then
    /// column across it from left to right).
    pub fn len(&self) -> usize {
        N_CHANNELS * self.cells()
    }

    /// Whether the layout is empty (never, for a validated scenario).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Body-frame offset (forward, left) of cell `(i, j)`; row 0 is the rear, column 0 the left.
    #[inline]
    pub fn offset(&self, i: usize, j: usize) -> (f64, f64) {
        let f = (i as f64 + 0.5 - self.n_long as f64 / 2.0) * self.cell_m;
        let l = (self.n_lat as f64 / 2.0 - j as f64 - 0.5) * self.cell_m;
        (f, l)
    }

    /// Whether cell `(i, j)` lies inside the footprint.
    #[inline]
    pub fn in_footprint(&self, i: usize, j: usize) -> bool {
        let (f, l) = self.offset(i, j);
        self.in_footprint_at(f, l)
    }

    /// Whether the body-frame offset `(f, l)` of a cell lies inside the footprint.
    #[inline]
    pub fn in_footprint_at(&self, f: f64, l: f64) -> bool {
        f.abs() <= self.footprint_length_m / 2.0 + 1e-9
            && l.abs() <= self.footprint_width_m / 2.0 + 1e-9
    }
}

/// Fills `out` (length `layout.len()`) with the patch at pose `(x, y, yaw)` and returns the
/// unevenness: the standard deviation of elevation over the footprint cells (MATH.md).
pub fn extract_patch(
    map: &Map,
    layout: &FeatureLayout,
    x_m: f64,
    y_m: f64,
    yaw_rad: f64,
    out: &mut [f32],
) -> f64 {
    debug_assert_eq!(out.len(), layout.len());
    let (c, s) = (yaw_rad.cos(), yaw_rad.sin());
    let cells = layout.cells();
    let (mut sum, mut sum2, mut n) = (0.0f64, 0.0f64, 0usize);
    for i in 0..layout.n_long {
        // `offset(i, j)` split into its two coordinates, the row's computed once.
        let f = layout.offset(i, 0).0;
        for j in 0..layout.n_lat {
            let l = layout.offset(0, j).1;
            let (px, py) = (x_m + f * c - l * s, y_m + f * s + l * c);
            let (h, semantic, veg_h) = map.perceive(px, py);
            let k = i * layout.n_lat + j;
            out[k] = h as f32;
            out[cells + k] = if semantic == Semantic::Vegetation {
                1.0
            } else {
                0.0
            };
            out[2 * cells + k] = veg_h as f32;
            if layout.in_footprint_at(f, l) {
                sum += h;
                sum2 += h * h;
                n += 1;
            }
        }
    }
    let mean = sum / n.max(1) as f64;
    for v in &mut out[..cells] {
        *v = (*v as f64 - mean) as f32;
    }
    (sum2 / n.max(1) as f64 - mean * mean).max(0.0).sqrt()
}

/// Inputs of the physics priors at a pose (MATH.md wheel numbering 1 FL, 2 RL, 3 RR, 4 FR).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PriorInputs {
    /// Absolute terrain slope along the heading under each wheel.
    pub slope_rad: [f32; 4],
    /// Terrain height under each wheel.
    pub height_m: [f32; 4],
    /// Vegetation height under each wheel.
    pub veg_height_m: [f32; 4],
    /// Wheel distances d_14, d_23 (roll pairs) and d_12, d_43 (pitch pairs).
    pub pair_dist_m: [f32; 4],
    /// Footprint ratios of dirt and vegetation.
    pub semantic_ratio: [f32; 2],
}

impl PriorInputs {
    /// The names of [`PriorInputs::to_array`]'s entries (wheels 1..4 as in MATH.md).
    pub const NAMES: [&'static str; N_PRIOR_INPUTS] = [
        "slope_rad_w1",
        "slope_rad_w2",
        "slope_rad_w3",
        "slope_rad_w4",
        "height_m_w1",
        "height_m_w2",
        "height_m_w3",
        "height_m_w4",
        "veg_height_m_w1",
        "veg_height_m_w2",
        "veg_height_m_w3",
        "veg_height_m_w4",
        "pair_dist_m_d14",
        "pair_dist_m_d23",
        "pair_dist_m_d12",
        "pair_dist_m_d43",
        "dirt_ratio",
        "vegetation_ratio",
    ];

    /// Flattened: slope, height, vegetation height, pair distances, ratios.
    pub fn to_array(&self) -> [f32; N_PRIOR_INPUTS] {
        let mut a = [0.0; N_PRIOR_INPUTS];
        a[0..4].copy_from_slice(&self.slope_rad);
        a[4..8].copy_from_slice(&self.height_m);
        a[8..12].copy_from_slice(&self.veg_height_m);
        a[12..16].copy_from_slice(&self.pair_dist_m);
        a[16..18].copy_from_slice(&self.semantic_ratio);
        a
    }

    /// Why `a` (one flattened row, [`N_PRIOR_INPUTS`] values) is not a sample's prior inputs,
    /// if it is not: every value finite, the slopes in [0, pi/2] rad (absolute angles), the
    /// vegetation heights at least 0, the pair distances above 0, the two semantic ratios in
    /// [0, 1] and summing to 1 (within 1e-4). The message names the value at fault.
    pub fn check_row(a: &[f32]) -> std::result::Result<(), String> {
        if a.len() != N_PRIOR_INPUTS {
            return Err(format!(
                "has {} values, a row of prior inputs has {N_PRIOR_INPUTS}",
                a.len()
            ));
        }
        let bad =
            |i: usize, want: &str| Err(format!("{} = {} must be {want}", Self::NAMES[i], a[i]));
        for (i, &v) in a.iter().enumerate() {
            let ok = match i {
                _ if !v.is_finite() => return bad(i, "finite"),
                0..4 => (0.0..=std::f32::consts::FRAC_PI_2).contains(&v),
                8..12 => v >= 0.0,
                12..16 => v > 0.0,
                16..18 => (0.0..=1.0).contains(&v),
                _ => true,
            };
            if !ok {
                let want = match i {
                    0..4 => "in [0, pi/2] (an absolute slope, rad)",
                    8..12 => "at least 0 (m)",
                    12..16 => "above 0 (m)",
                    _ => "in [0, 1]",
                };
                return bad(i, want);
            }
        }
        let sum = a[16] + a[17];
        if (sum - 1.0).abs() > 1e-4 {
            return Err(format!(
                "dirt_ratio + vegetation_ratio = {sum} must be 1 (the footprint's shares)"
            ));
        }
        Ok(())
    }

    /// Inverse of [`PriorInputs::to_array`].
    pub fn from_slice(a: &[f32]) -> PriorInputs {
        let four = |o: usize| [a[o], a[o + 1], a[o + 2], a[o + 3]];
        PriorInputs {
            slope_rad: four(0),
            height_m: four(4),
            veg_height_m: four(8),
            pair_dist_m: four(12),
            semantic_ratio: [a[16], a[17]],
        }
    }
}

/// The prior inputs at pose `(x, y, yaw)`, from what the robot perceives (the elevation with the
/// vegetation's top, `Map::perceived_height_at`): slopes are central differences over one wheel
/// radius either side along the heading; the semantic ratios come from the footprint cells.
pub fn prior_inputs(
    map: &Map,
    layout: &FeatureLayout,
    v: &VehicleConfig,
    x_m: f64,
    y_m: f64,
    yaw_rad: f64,
) -> PriorInputs {
    let (c, s) = (yaw_rad.cos(), yaw_rad.sin());
    let mut p = PriorInputs {
        slope_rad: [0.0; 4],
        height_m: [0.0; 4],
        veg_height_m: [0.0; 4],
        pair_dist_m: [0.0; 4],
        semantic_ratio: [0.0; 2],
    };
    for (i, [f, l]) in wheel_offsets(v).into_iter().enumerate() {
        let (wx, wy) = (x_m + f * c - l * s, y_m + f * s + l * c);
        p.slope_rad[i] = map
            .perceived_slope_along(wx, wy, c, s, v.wheel_radius_m)
            .abs() as f32;
        p.height_m[i] = map.perceived_height_at(wx, wy) as f32;
        p.veg_height_m[i] = map.veg_height_at(wx, wy) as f32;
    }
    p.pair_dist_m = [
        v.track_m as f32,
        v.track_m as f32,
        v.wheelbase_m as f32,
        v.wheelbase_m as f32,
    ];
    let (mut veg, mut n) = (0usize, 0usize);
    for i in 0..layout.n_long {
        let f = layout.offset(i, 0).0;
        for j in 0..layout.n_lat {
            let l = layout.offset(0, j).1;
            if layout.in_footprint_at(f, l) {
                n += 1;
                if map.semantic_at(x_m + f * c - l * s, y_m + f * s + l * c) == Semantic::Vegetation
                {
                    veg += 1;
                }
            }
        }
    }
    let r_veg = veg as f32 / n.max(1) as f32;
    p.semantic_ratio = [1.0 - r_veg, r_veg];
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Split;

    #[test]
    fn plane_has_zero_unevenness_and_known_slope() {
        let (n, cell) = (201, 0.1);
        let mut m = Map::flat(0, Split::Train, n, n, cell);
        for iy in 0..n {
            for ix in 0..n {
                m.elevation_m[iy * n + ix] = (0.2 * ix as f64 * cell) as f32;
            }
        }
        let (d, v) = (DatasetConfig::default(), VehicleConfig::default());
        let lay = FeatureLayout::new(&d, &v);
        assert_eq!((lay.n_long, lay.n_lat), (20, 12));
        let mut out = vec![0.0; lay.len()];
        // Heading north: the slope (along x) is across the car.
        let u = extract_patch(&m, &lay, 10.0, 10.0, std::f64::consts::FRAC_PI_2, &mut out);
        // A tilted plane is not level: across the car the footprint cells sit at lateral offsets
        // +-0.1 .. +-0.9 m, so the std of their heights is 0.2 * sqrt(mean of squares).
        let expect = 0.2 * ((0.01f64 + 0.09 + 0.25 + 0.49 + 0.81) / 5.0).sqrt();
        assert!((u - expect).abs() < 1e-4, "{u} vs {expect}");
        let p = prior_inputs(&m, &lay, &v, 10.0, 10.0, 0.0);
        for s in p.slope_rad {
            assert!((s as f64 - 0.2f64.atan()).abs() < 1e-5);
        }
        let p = prior_inputs(&m, &lay, &v, 10.0, 10.0, std::f64::consts::FRAC_PI_2);
        for s in p.slope_rad {
            assert!(s.abs() < 1e-5);
        }
        assert_eq!(p.semantic_ratio, [1.0, 0.0]);
        // Left wheels (1, 2) are to the west when heading north: lower on this plane.
        assert!(p.height_m[0] < p.height_m[3]);
        assert_eq!(PriorInputs::from_slice(&p.to_array()), p);
    }

    #[test]
    fn a_poses_prior_inputs_pass_their_check_and_out_of_range_values_do_not() {
        // Every pose of a rough vegetated map gives a valid row.
        let sc = crate::Scenario::parse("[scenario]\nname = \"t\"\nseed = 1\n", "t.toml").unwrap();
        let c = crate::dataset::Collection::of(&sc);
        let m = crate::dataset::generated_map(&c, 0).expect("a generated map");
        let (d, v) = (DatasetConfig::default(), VehicleConfig::default());
        let lay = FeatureLayout::new(&d, &v);
        for k in 0..200 {
            let (x, y) = (3.0 + (k % 20) as f64, 3.0 + (k / 20) as f64 * 2.0);
            let row = prior_inputs(&m, &lay, &v, x, y, k as f64 * 0.7).to_array();
            assert_eq!(PriorInputs::check_row(&row), Ok(()), "pose {k}");
        }
        let good = prior_inputs(&m, &lay, &v, 5.0, 5.0, 0.3).to_array();
        let refused = |i: usize, v: f32, names: &str| {
            let mut a = good;
            a[i] = v;
            let e = PriorInputs::check_row(&a).expect_err("refused");
            assert!(e.contains(names), "{e}");
        };
        refused(0, -0.1, "slope_rad_w1");
        refused(3, 2.0, "slope_rad_w4");
        refused(5, f32::NAN, "finite");
        refused(9, -0.01, "veg_height_m_w2");
        refused(12, 0.0, "pair_dist_m_d14");
        refused(16, 1.5, "dirt_ratio");
        refused(17, 3.0, "vegetation_ratio");
        refused(17, f32::INFINITY, "finite");
        let mut a = good;
        (a[16], a[17]) = (0.5, 0.2);
        assert!(
            PriorInputs::check_row(&a)
                .unwrap_err()
                .contains("must be 1")
        );
        assert!(PriorInputs::check_row(&good[..17]).is_err());
    }
}
