//! From an episode's step log to samples: pose, features, prior inputs, targets and masks.

use super::features::{FeatureLayout, N_PRIOR_INPUTS, extract_patch, prior_inputs};
use crate::config::{DatasetConfig, VehicleConfig};
use crate::sim::{Episode, StepLog};
use crate::terrain::Map;

/// Bit of the target mask for each parameter psi1..psi4 (set = target present).
pub const MASK_ALL: u8 = 0b1111;

/// The samples of one or more maps, stored column-wise.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Samples {
    /// Map of each sample.
    pub map: Vec<u32>,
    /// Trial of each sample.
    pub trial: Vec<u32>,
    /// Simulated time of each sample.
    pub t_s: Vec<f32>,
    /// Pose (x, y, z, roll, pitch, yaw), 6 per sample.
    pub pose: Vec<f32>,
    /// Feature patch, `layout.len()` per sample.
    pub features: Vec<f32>,
    /// Physics-prior inputs, [`N_PRIOR_INPUTS`] per sample.
    pub prior: Vec<f32>,
    /// Targets psi1..psi4, 4 per sample.
    pub targets: Vec<f32>,
    /// Target mask bits (bit k set: psi_{k+1} is present).
    pub mask: Vec<u8>,
    /// Footprint unevenness (std of elevation).
    pub unevenness: Vec<f32>,
}

impl Samples {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.map.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }

    /// Appends all samples of `other`.
    pub fn extend(&mut self, other: &Samples) {
        self.map.extend_from_slice(&other.map);
        self.trial.extend_from_slice(&other.trial);
        self.t_s.extend_from_slice(&other.t_s);
        self.pose.extend_from_slice(&other.pose);
        self.features.extend_from_slice(&other.features);
        self.prior.extend_from_slice(&other.prior);
        self.targets.extend_from_slice(&other.targets);
        self.mask.extend_from_slice(&other.mask);
        self.unevenness.extend_from_slice(&other.unevenness);
    }
}

/// Window averages of the log around a sample time.
struct Window {
    v_fwd: f64,
    v_cmd: f64,
    yaw_rate: f64,
    yaw_rate_cmd: f64,
    abs_roll: f64,
    abs_pitch: f64,
}

fn window(log: &[StepLog], lo: usize, hi: usize, wheelbase_m: f64) -> Window {
    let n = (hi - lo) as f64;
    let mut w = Window {
        v_fwd: 0.0,
        v_cmd: 0.0,
        yaw_rate: 0.0,
        yaw_rate_cmd: 0.0,
        abs_roll: 0.0,
        abs_pitch: 0.0,
    };
    for s in &log[lo..hi] {
        w.v_fwd += s.vel_body_mps[0] as f64;
        w.v_cmd += s.cmd_speed_mps as f64;
        w.yaw_rate += s.angvel_rps[2] as f64;
        w.yaw_rate_cmd += s.cmd_speed_mps as f64 * (s.cmd_steer_rad as f64).tan() / wheelbase_m;
        w.abs_roll += (s.rpy_rad[0] as f64).abs();
        w.abs_pitch += (s.rpy_rad[1] as f64).abs();
    }
    for v in [
        &mut w.v_fwd,
        &mut w.v_cmd,
        &mut w.yaw_rate,
        &mut w.yaw_rate_cmd,
        &mut w.abs_roll,
        &mut w.abs_pitch,
    ] {
        *v /= n;
    }
    w
}

/// Extracts the samples of one episode (map `map.id`, trial `trial`).
///
/// Samples are taken every `1 / sample_hz` seconds from `warmup_s` on, while the smoothing
/// window fits inside the log. Targets (MATH.md): psi1 = mean forward speed / mean commanded
/// speed, psi2 = mean yaw rate / mean commanded yaw rate (masked when the latter is below
/// `min_yaw_rate_cmd`), psi3 = mean |roll|, psi4 = mean |pitch|, each over the window and clipped
/// to its range. An immobilised car repeats one footprint with psi1 = 0 for the whole stuck
/// time; only the first sample after immobilisation began is kept, so the dataset records the
/// event once instead of weighting it by the detection time.
pub fn episode_samples(
    map: &Map,
    trial: u32,
    ep: &Episode,
    layout: &FeatureLayout,
    d: &DatasetConfig,
    v: &VehicleConfig,
) -> Samples {
    let mut out = Samples::default();
    let Some(first) = ep.log.first() else {
        return out;
    };
    let dt = first.t_s as f64; // log[k].t = (k + 1) dt
    let half = (d.smooth_window_s / 2.0 / dt).round() as usize;
    let period = 1.0 / d.sample_hz;
    let theta_max = d.theta_max_deg.to_radians();
    let mut feat = vec![0.0f32; layout.len()];
    let mut stuck_sample_taken = false;
    let mut k = 0usize;
    loop {
        let t = d.warmup_s + k as f64 * period;
        k += 1;
        let idx = (t / dt).round() as isize - 1;
        if idx < 0 {
            continue;
        }
        let idx = idx as usize;
        if idx + half >= ep.log.len() {
            break;
        }
        if let Some(since) = ep.stuck_since_s
            && t >= since
        {
            if stuck_sample_taken {
                break;
            }
            stuck_sample_taken = true;
        }
        let lo = idx.saturating_sub(half);
        let w = window(&ep.log, lo, idx + half + 1, v.wheelbase_m);
        let s = &ep.log[idx];
        let (x, y, yaw) = (s.pos_m[0] as f64, s.pos_m[1] as f64, s.rpy_rad[2] as f64);
        let u = extract_patch(map, layout, x, y, yaw, &mut feat);
        let p = prior_inputs(map, layout, v, x, y, yaw);
        let psi1 = if w.v_cmd > 1e-6 {
            (w.v_fwd / w.v_cmd).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let (psi2, mut mask) = if w.yaw_rate_cmd.abs() >= d.min_yaw_rate_cmd {
            ((w.yaw_rate / w.yaw_rate_cmd).clamp(0.0, 1.0), MASK_ALL)
        } else {
            (0.0, MASK_ALL & !0b10)
        };
        if w.v_cmd <= 1e-6 {
            mask &= !0b01;
        }
        out.map.push(map.id as u32);
        out.trial.push(trial);
        out.t_s.push(t as f32);
        out.pose.extend_from_slice(&[
            s.pos_m[0],
            s.pos_m[1],
            s.pos_m[2],
            s.rpy_rad[0],
            s.rpy_rad[1],
            s.rpy_rad[2],
        ]);
        out.features.extend_from_slice(&feat);
        out.prior.extend_from_slice(&p.to_array());
        out.targets.extend_from_slice(&[
            psi1 as f32,
            psi2 as f32,
            w.abs_roll.min(theta_max) as f32,
            w.abs_pitch.min(theta_max) as f32,
        ]);
        out.mask.push(mask);
        out.unevenness.push(u as f32);
    }
    debug_assert_eq!(out.prior.len(), out.len() * N_PRIOR_INPUTS);
    out
}
