//! Why a trial ended stuck: what the simulator shows over the immobilisation window (the last
//! `stuck_time_s` before the ending: the chassis on the ground, the wheels spinning or blocked,
//! how many wheels touch) and the terrain at the stuck pose (footprint unevenness, the slope
//! under the car, the steepest face just ahead of the leading wheels, vegetation in and ahead
//! of the footprint). One cause per stuck trial, by the first rule that holds, in this order:
//!
//! 1. `body_on_ground`: the chassis box touches the ground in at least half the window's steps
//!    (high-centred on a rock, or the nose against a face);
//! 2. `bush_drag`: vegetation at least `BUSH_M` tall in the footprint or 1 m ahead of it (no rock
//!    map has any);
//! 3. `wheel_spin`: the wheels turn at a mean `SPIN_MPS` or more of ground speed while the car
//!    stands: traction-limited, on a slope or a face the tyres cannot grip;
//! 4. `face`: the wheels barely turn against a face at least `FACE_DEG` steep (the simulator's
//!    car climbs 30 degrees and slides at 35, docs/simulator.md) within 0.5 m ahead of a
//!    leading wheel: the motors' torque cannot lift the wheel;
//! 5. `wheel_off_ground`: fewer than 3.5 wheels touch on average (a wheel hangs);
//! 6. `other`.

use crate::config::VehicleConfig;
use crate::dataset::{FeatureLayout, extract_patch};
use crate::sim::{StepLog, wheel_offsets};
use crate::terrain::Map;

/// The chassis touches in at least this share of the window's steps: `body_on_ground`.
pub const BODY_SHARE: f64 = 0.5;
/// Vegetation this tall (m) in or ahead of the footprint: `bush_drag`.
pub const BUSH_M: f64 = 0.1;
/// Mean wheel spin speed (m/s) at or above which a standing car's wheels are `wheel_spin`.
pub const SPIN_MPS: f64 = 0.3;
/// A face this steep (degrees) ahead of a leading wheel: `face`.
pub const FACE_DEG: f64 = 30.0;

/// The causes, in the order the rules are tried.
pub const CAUSES: [&str; 6] = [
    "body_on_ground",
    "bush_drag",
    "wheel_spin",
    "face",
    "wheel_off_ground",
    "other",
];

/// What a stuck trial shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StuckCause {
    /// Index into [`CAUSES`].
    pub cause: u8,
    /// Share of the window's steps with the chassis on the ground.
    pub body_contact: f32,
    /// Mean wheel spin speed over the window (m/s).
    pub wheel_spin_mps: f32,
    /// Mean number of wheels touching the ground.
    pub wheels_touching: f32,
    /// Footprint unevenness at the stuck pose (m, the dataset's measure).
    pub unevenness_m: f32,
    /// Slope under the car at the stuck pose: the terrain's tilt between the four wheels
    /// (degrees).
    pub slope_deg: f32,
    /// The steepest face within 0.5 m ahead of a leading wheel (degrees, uphill positive).
    pub face_deg: f32,
    /// The tallest vegetation in the footprint or 1 m ahead (m).
    pub vegetation_m: f32,
    /// When the immobilisation began (s): the start of the window.
    pub since_s: f32,
}

impl StuckCause {
    /// The cause's name.
    pub fn name(&self) -> &'static str {
        CAUSES[self.cause as usize]
    }

    /// The numbers, in [`StuckCause::COLUMNS`] order (the cause apart).
    pub fn values(&self) -> [f32; 8] {
        [
            self.body_contact,
            self.wheel_spin_mps,
            self.wheels_touching,
            self.unevenness_m,
            self.slope_deg,
            self.face_deg,
            self.vegetation_m,
            self.since_s,
        ]
    }

    /// Inverse of [`StuckCause::values`] with the cause index.
    pub fn from_values(cause: u8, v: &[f32; 8]) -> Option<StuckCause> {
        ((cause as usize) < CAUSES.len()).then_some(StuckCause {
            cause,
            body_contact: v[0],
            wheel_spin_mps: v[1],
            wheels_touching: v[2],
            unevenness_m: v[3],
            slope_deg: v[4],
            face_deg: v[5],
            vegetation_m: v[6],
            since_s: v[7],
        })
    }

    /// The trials.csv columns of [`StuckCause::values`].
    pub const COLUMNS: [&'static str; 8] = [
        "stuck_body_contact",
        "stuck_wheel_spin_mps",
        "stuck_wheels_touching",
        "stuck_unevenness_m",
        "stuck_slope_deg",
        "stuck_face_deg",
        "stuck_vegetation_m",
        "stuck_since_s",
    ];
}

/// The cause of a stuck ending from the episode's step log `log` (its last `window_s` seconds)
/// on `map`, for the car `vehicle` (`layout`: the dataset's footprint).
pub fn diagnose(
    log: &[StepLog],
    window_s: f64,
    map: &Map,
    vehicle: &VehicleConfig,
    layout: &FeatureLayout,
) -> Option<StuckCause> {
    let last = log.last()?;
    let from = last.t_s as f64 - window_s;
    let w: Vec<&StepLog> = log.iter().filter(|s| s.t_s as f64 >= from).collect();
    let n = w.len().max(1) as f64;
    let body = w.iter().filter(|s| s.body_contact).count() as f64 / n;
    let spin = w.iter().map(|s| s.wheel_spin_mps as f64).sum::<f64>() / n;
    let touching = w
        .iter()
        .map(|s| s.contacts.count_ones() as f64)
        .sum::<f64>()
        / n;
    let (x, y, yaw) = (
        last.pos_m[0] as f64,
        last.pos_m[1] as f64,
        last.rpy_rad[2] as f64,
    );
    let mut patch = vec![0.0f32; layout.len()];
    let unevenness = extract_patch(map, layout, x, y, yaw, &mut patch);
    let t = Terrain::at(map, vehicle, (x, y, yaw));
    let cause = if body >= BODY_SHARE {
        0
    } else if t.vegetation >= BUSH_M {
        1
    } else if spin >= SPIN_MPS {
        2
    } else if t.face_deg >= FACE_DEG {
        3
    } else if touching < 3.5 {
        4
    } else {
        5
    };
    Some(StuckCause {
        cause,
        body_contact: body as f32,
        wheel_spin_mps: spin as f32,
        wheels_touching: touching as f32,
        unevenness_m: unevenness as f32,
        slope_deg: t.slope_deg as f32,
        face_deg: t.face_deg as f32,
        vegetation_m: t.vegetation as f32,
        since_s: from as f32,
    })
}

/// The terrain around a pose.
struct Terrain {
    slope_deg: f64,
    face_deg: f64,
    vegetation: f64,
}

impl Terrain {
    fn at(map: &Map, v: &VehicleConfig, (x, y, yaw): (f64, f64, f64)) -> Terrain {
        let (c, s) = (yaw.cos(), yaw.sin());
        let to_map = |f: f64, l: f64| (x + f * c - l * s, y + f * s + l * c);
        let wheels = wheel_offsets(v);
        let h: Vec<f64> = wheels
            .iter()
            .map(|o| {
                let (px, py) = to_map(o[0], o[1]);
                map.height_at(px, py)
            })
            .collect();
        // FL, RL, RR, FR: along the car front minus rear, across left minus right.
        let along = ((h[0] + h[3]) - (h[1] + h[2])) / (2.0 * v.wheelbase_m);
        let across = ((h[0] + h[1]) - (h[2] + h[3])) / (2.0 * v.track_m);
        let slope_deg = along.hypot(across).atan().to_degrees();
        // The steepest 0.1 m rise within 0.5 m ahead of each front wheel's contact point.
        let mut face = f64::NEG_INFINITY;
        for o in [wheels[0], wheels[3]] {
            for k in 0..5 {
                let d0 = o[0] + 0.1 * k as f64;
                let (ax, ay) = to_map(d0, o[1]);
                let (bx, by) = to_map(d0 + 0.1, o[1]);
                let rise = map.height_at(bx, by) - map.height_at(ax, ay);
                face = face.max((rise / 0.1).atan().to_degrees());
            }
        }
        let mut vegetation = 0.0f64;
        let (half_l, half_w) = (v.footprint_length_m / 2.0, v.footprint_width_m / 2.0);
        let steps = |a: f64, b: f64| {
            let n = ((b - a) / 0.2).ceil() as usize;
            (0..=n).map(move |i| a + (b - a) * i as f64 / n.max(1) as f64)
        };
        for f in steps(-half_l, half_l + 1.0) {
            for l in steps(-half_w, half_w) {
                let (px, py) = to_map(f, l);
                vegetation = vegetation.max(map.veg_height_at(px, py));
            }
        }
        Terrain {
            slope_deg,
            face_deg: face,
            vegetation,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{DatasetConfig, Split};

    fn step(t: f32, body: bool, spin: f32, contacts: u8) -> StepLog {
        StepLog {
            t_s: t,
            pos_m: [10.0, 10.0, 0.5],
            rpy_rad: [0.0, 0.0, 0.0],
            vel_body_mps: [0.0; 3],
            angvel_rps: [0.0; 3],
            cmd_speed_mps: 1.0,
            cmd_steer_rad: 0.0,
            contacts,
            body_contact: body,
            wheel_spin_mps: spin,
        }
    }

    fn log(body: bool, spin: f32, contacts: u8) -> Vec<StepLog> {
        (0..600)
            .map(|i| step(i as f32 * 0.01, body && i >= 50, spin, contacts))
            .collect()
    }

    #[test]
    fn each_rule_names_its_cause_in_order() {
        let v = VehicleConfig::default();
        let layout = FeatureLayout::new(&DatasetConfig::default(), &v);
        let flat = Map::flat(0, Split::Test, 101, 101, 0.2); // 20 m
        let d = |l: &[StepLog], m: &Map| diagnose(l, 5.0, m, &v, &layout).unwrap();
        // On the ground from t = 0.5 s: all of the last 5 s.
        let c = d(&log(true, 0.0, 15), &flat);
        assert_eq!((c.name(), c.body_contact), ("body_on_ground", 1.0));
        assert_eq!(c.slope_deg, 0.0);
        assert!(c.unevenness_m.abs() < 1e-6);
        assert_eq!(d(&log(false, 0.5, 15), &flat).name(), "wheel_spin");
        assert_eq!(d(&log(false, 0.0, 15), &flat).name(), "other");
        assert_eq!(
            d(&log(false, 0.0, 0b0111), &flat).name(),
            "wheel_off_ground"
        );
        // A 0.3 m step 0.2 m ahead of the front wheels: a vertical face.
        let mut step_map = flat.clone();
        let x_face = 10.0 + v.wheelbase_m / 2.0 + 0.2;
        for iy in 0..101 {
            for ix in 0..101 {
                if ix as f64 * 0.2 >= x_face {
                    step_map.elevation_m[iy * 101 + ix] = 0.3;
                }
            }
        }
        let c = d(&log(false, 0.0, 15), &step_map);
        assert_eq!(c.name(), "face");
        assert!(c.face_deg > 45.0, "{}", c.face_deg);
        // Spinning wheels at the same face are traction, not the face.
        assert_eq!(d(&log(false, 0.5, 15), &step_map).name(), "wheel_spin");
        // Vegetation ahead of the car.
        let mut bush = flat.clone();
        for i in 0..bush.veg_height_m.len() {
            bush.veg_height_m[i] = 0.8;
        }
        assert_eq!(d(&log(false, 0.0, 15), &bush).name(), "bush_drag");
        assert_eq!(d(&log(true, 0.0, 15), &bush).name(), "body_on_ground");
        // Round trip of the stored numbers.
        let c = d(&log(false, 0.5, 15), &step_map);
        assert_eq!(StuckCause::from_values(c.cause, &c.values()), Some(c));
        assert_eq!(StuckCause::from_values(6, &c.values()), None);
    }
}
