//! The simulated car and its drives: `[vehicle]`, `[sim]` with `[sim.vegetation]`, `[trials]`,
//! with their checks.

use serde::{Deserialize, Serialize};

use super::{Check, bounds};
use crate::error::Result;

/// The largest tyre-ground friction coefficient a scenario may set: racing tyres on dry
/// asphalt reach about 1.7; beyond 2 the car climbs walls and flips on any obstacle.
pub const MAX_FRICTION: f64 = 2.0;

/// `[vehicle]`: a side-by-side UTV-like car (SIM_PROBE.md's car that worked).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleConfig {
    /// Footprint length used for features and unevenness (paper: 3.4 m).
    pub footprint_length_m: f64,
    /// Footprint width (paper: 1.8 m).
    pub footprint_width_m: f64,
    /// Distance between front and rear axles.
    pub wheelbase_m: f64,
    /// Distance between left and right wheel centres.
    pub track_m: f64,
    /// Wheel radius.
    pub wheel_radius_m: f64,
    /// Chassis box length.
    pub chassis_length_m: f64,
    /// Chassis box width.
    pub chassis_width_m: f64,
    /// Chassis box height.
    pub chassis_height_m: f64,
    /// Chassis (sprung) mass.
    pub chassis_mass_kg: f64,
    /// Mass of each wheel.
    pub wheel_mass_kg: f64,
    /// Ground clearance of the chassis box at rest.
    pub belly_clearance_m: f64,
    /// Suspension spring rate per corner.
    pub suspension_stiffness_n_per_m: f64,
    /// Suspension damping per corner.
    pub suspension_damping_ns_per_m: f64,
    /// Suspension travel either side of the static position.
    pub suspension_travel_m: f64,
    /// Torque limit of each wheel motor (the drive is torque-limited: steep rock slows it).
    pub max_wheel_torque_nm: f64,
    /// Gain of each wheel's velocity loop (torque per rad/s of wheel-speed error).
    pub wheel_speed_gain_nms: f64,
    /// Tyre-ground Coulomb friction coefficient (on dirt: the rock maps, the arena's floor and
    /// ramp).
    pub friction: f64,
    /// Tyre friction on vegetation cells (the turf under the stems), set per wheel each step
    /// from the cell under the wheel (docs/arena.md). Absent: `friction` everywhere.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vegetation_friction: Option<f64>,
    /// Steering limit (paper: 30 degrees).
    pub max_steer_deg: f64,
    /// Steering actuator rate limit.
    pub steer_rate_deg_s: f64,
}

impl Default for VehicleConfig {
    fn default() -> Self {
        Self {
            footprint_length_m: 3.4,
            footprint_width_m: 1.8,
            wheelbase_m: 2.3,
            track_m: 1.5,
            wheel_radius_m: 0.33,
            chassis_length_m: 3.4,
            chassis_width_m: 1.6,
            chassis_height_m: 0.4,
            chassis_mass_kg: 600.0,
            wheel_mass_kg: 20.0,
            belly_clearance_m: 0.33,
            suspension_stiffness_n_per_m: 25_000.0,
            suspension_damping_ns_per_m: 2_000.0,
            suspension_travel_m: 0.2,
            max_wheel_torque_nm: 300.0,
            wheel_speed_gain_nms: 400.0,
            friction: 0.8,
            vegetation_friction: None,
            max_steer_deg: 30.0,
            steer_rate_deg_s: 90.0,
        }
    }
}

impl VehicleConfig {
    /// Half the footprint's diagonal: how far the car reaches from its centre.
    pub fn half_diagonal_m(&self) -> f64 {
        0.5 * (self.footprint_length_m.powi(2) + self.footprint_width_m.powi(2)).sqrt()
    }

    /// The paper's hardware car (section "Hardware Experiments"): a 0.33 m x 0.25 m RC car with
    /// 0.15 m wheels and Ackermann steering, the same multibody model rescaled. The paper gives
    /// only the size and the wheel diameter; the rest are typical of a 1/10-scale electric truck
    /// (docs/arena.md): 2.8 kg in all, a 1 cm static sag, about half-critical damping, 0.4 N m
    /// per wheel (a 540-size motor through a 10:1 reduction, shared by four wheels), tyre friction
    /// 0.7 (rubber on dry concrete, 0.6-0.85: Engineering ToolBox, "Friction and friction
    /// coefficients"), and the paper's 30 degree steering limit.
    pub fn rc_car() -> VehicleConfig {
        VehicleConfig {
            footprint_length_m: 0.33,
            footprint_width_m: 0.25,
            // Wheel centres: the 0.15 m wheels end at the footprint's edges.
            wheelbase_m: 0.18,
            track_m: 0.2,
            wheel_radius_m: 0.075,
            chassis_length_m: 0.3,
            chassis_width_m: 0.15,
            chassis_height_m: 0.06,
            chassis_mass_kg: 2.5,
            wheel_mass_kg: 0.08,
            belly_clearance_m: 0.05,
            // 2.5 kg * 9.81 / 4 = 6.1 N per corner over 1 cm.
            suspension_stiffness_n_per_m: 600.0,
            // Critical damping 2 sqrt(k m) = 39 N s/m per corner; about half of it.
            suspension_damping_ns_per_m: 20.0,
            suspension_travel_m: 0.02,
            max_wheel_torque_nm: 0.4,
            wheel_speed_gain_nms: 0.1,
            friction: 0.7,
            vegetation_friction: None,
            max_steer_deg: 30.0,
            steer_rate_deg_s: 180.0,
        }
    }
}

/// `[sim]`: physics stepping.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Physics time step (DESIGN.md: 100 Hz or more).
    pub dt_s: f64,
    /// Rapier solver iterations (TGS substeps) per step. Rapier's default of 4 under-resolves
    /// tyre friction at high drive torque (on a 25 degree climb the car makes 1.53 m/s against
    /// 1.79 m/s with 16, the converged value); 8 is within 3 % of converged (docs/simulator.md).
    pub solver_iterations: usize,
    /// The car model: `"ball_cast"` (the default: one rigid chassis on four swept-ball
    /// suspensions, `sim::BallCar`) or `"multibody"` (rapier's reduced-coordinate multibody,
    /// `sim::Car`, the default until the ball-cast car passed the same tests; several times
    /// slower, docs/performance.md). docs/simulator.md, "Car models".
    #[serde(skip_serializing_if = "CarModel::is_multibody")]
    pub car: CarModel,
    /// `[sim.vegetation]`: how vegetation resists the car (`sim::vegetation`).
    pub vegetation: VegetationConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt_s: 0.01,
            solver_iterations: 8,
            car: CarModel::BallCast,
            vegetation: VegetationConfig::default(),
        }
    }
}

/// `sim.car`: which car model the simulator steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CarModel {
    /// The multibody car (`sim::Car`): chassis, suspension links, steering knuckles and wheels
    /// jointed in one reduced-coordinate multibody.
    Multibody,
    /// The ball-cast car (`sim::BallCar`): one rigid chassis; swept-ball wheels, springs and
    /// tyres as impulses on it. The default.
    #[default]
    BallCast,
}

impl CarModel {
    /// Whether this is the multibody car, the one every run before the setting drove (left out
    /// of the data fingerprint's key, so that those runs' outputs keep their fingerprints and a
    /// run of the default ball-cast car never reuses them).
    pub fn is_multibody(&self) -> bool {
        *self == CarModel::Multibody
    }
}

/// `[sim.vegetation]`: the vegetation resistance model (docs/arena.md; `sim::vegetation`).
/// Stems under a wheel bend as it rolls over them and push back; stems taller than the belly
/// clearance also press on the chassis. Zero wherever the density is zero (every rock map).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct VegetationConfig {
    /// Wheel drag at full density and vegetation as tall as the wheel, as a share of the
    /// wheel's static load (dimensionless; grows with `(min(h, d) / d)^2`, d the wheel diameter).
    pub wheel_drag: f64,
    /// Chassis drag per square metre of stems above the belly clearance across the chassis
    /// width, at full density (N/m^2).
    pub chassis_drag_n_per_m2: f64,
    /// Speed over which the drag builds up from zero (tanh(|v| / this)), so a car at rest
    /// feels no force.
    pub speed_scale_mps: f64,
}

impl Default for VegetationConfig {
    /// The first, uncalibrated coefficients. The shipped arena scenarios set the calibrated
    /// ones (0.45 and 135 N/m^2 for the ball-cast car, 0.6143 and 184.3 for the multibody car:
    /// docs/arena.md, "Vegetation drag"; `cargo run --release
    /// --example vegetation_drag`); the defaults stay as they were because `[sim]` enters the
    /// data fingerprint, and the rock maps, which have no vegetation, keep their bytes.
    fn default() -> Self {
        Self {
            wheel_drag: 1.0,
            chassis_drag_n_per_m2: 300.0,
            speed_scale_mps: 0.05,
        }
    }
}

/// `[trials]`: the data-collection drives (paper: 20 per map, 2 m/s, sinusoidal steering).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrialConfig {
    /// Trials per map.
    pub per_map: usize,
    /// Speed command.
    pub speed_mps: f64,
    /// Episode time limit.
    pub time_limit_s: f64,
    /// Range of the steering amplitude, drawn per trial.
    pub steer_amplitude_deg: [f64; 2],
    /// Range of the steering period, drawn per trial.
    pub steer_period_s: [f64; 2],
    /// Below this forward speed the car counts as not moving.
    pub stuck_speed_mps: f64,
    /// Not moving for this long (after the warm-up) ends the episode as stuck.
    pub stuck_time_s: f64,
    /// Tilt (angle of the chassis up axis from vertical) that counts as a rollover.
    pub rollover_deg: f64,
    /// The episode ends as "left map" when the footprint comes this close to the edge.
    pub edge_margin_m: f64,
}

impl Default for TrialConfig {
    fn default() -> Self {
        Self {
            per_map: 20,
            speed_mps: 2.0,
            time_limit_s: 25.0,
            steer_amplitude_deg: [5.0, 30.0],
            steer_period_s: [4.0, 12.0],
            stuck_speed_mps: 0.2,
            stuck_time_s: 3.0,
            rollover_deg: 60.0,
            edge_margin_m: 0.5,
        }
    }
}

impl super::Scenario {
    /// The `[vehicle]` checks.
    pub(super) fn validate_vehicle(&self, c: &Check) -> Result<()> {
        let v = &self.vehicle;
        for (k, x) in [
            ("vehicle.footprint_length_m", v.footprint_length_m),
            ("vehicle.footprint_width_m", v.footprint_width_m),
            ("vehicle.wheelbase_m", v.wheelbase_m),
            ("vehicle.track_m", v.track_m),
            ("vehicle.wheel_radius_m", v.wheel_radius_m),
            ("vehicle.chassis_length_m", v.chassis_length_m),
            ("vehicle.chassis_width_m", v.chassis_width_m),
            ("vehicle.chassis_height_m", v.chassis_height_m),
            ("vehicle.chassis_mass_kg", v.chassis_mass_kg),
            ("vehicle.wheel_mass_kg", v.wheel_mass_kg),
            ("vehicle.belly_clearance_m", v.belly_clearance_m),
            (
                "vehicle.suspension_stiffness_n_per_m",
                v.suspension_stiffness_n_per_m,
            ),
            ("vehicle.suspension_travel_m", v.suspension_travel_m),
            ("vehicle.max_wheel_torque_nm", v.max_wheel_torque_nm),
            ("vehicle.wheel_speed_gain_nms", v.wheel_speed_gain_nms),
            ("vehicle.friction", v.friction),
            ("vehicle.steer_rate_deg_s", v.steer_rate_deg_s),
        ] {
            c.positive(k, x)?;
        }
        c.within("vehicle.friction", v.friction, 0.0, MAX_FRICTION)?;
        if let Some(mu) = v.vegetation_friction {
            c.positive("vehicle.vegetation_friction", mu)?;
            c.within("vehicle.vegetation_friction", mu, 0.0, MAX_FRICTION)?;
        }
        c.non_negative(
            "vehicle.suspension_damping_ns_per_m",
            v.suspension_damping_ns_per_m,
        )?;
        c.within("vehicle.max_steer_deg", v.max_steer_deg, 0.0, 60.0)?;
        if v.wheelbase_m > v.footprint_length_m || v.track_m > v.footprint_width_m {
            return Err(c.err("vehicle.wheelbase_m", "wheels must lie inside the footprint (wheelbase <= footprint length, track <= footprint width)"));
        }
        Ok(())
    }

    /// The `[sim]` checks.
    pub(super) fn validate_sim(&self, c: &Check) -> Result<()> {
        let s = &self.sim;
        c.within("sim.dt_s", s.dt_s, 1e-4, 0.01)?;
        c.count(
            "sim.solver_iterations",
            s.solver_iterations,
            1,
            bounds::SOLVER_ITERATIONS,
        )?;
        c.within(
            "sim.vegetation.wheel_drag",
            s.vegetation.wheel_drag,
            0.0,
            100.0,
        )?;
        c.within(
            "sim.vegetation.chassis_drag_n_per_m2",
            s.vegetation.chassis_drag_n_per_m2,
            0.0,
            1e6,
        )?;
        c.within(
            "sim.vegetation.speed_scale_mps",
            s.vegetation.speed_scale_mps,
            1e-4,
            10.0,
        )?;
        Ok(())
    }

    /// The `[trials]` checks (the trial count is with the maps').
    pub(super) fn validate_trials(&self, c: &Check) -> Result<()> {
        let v = &self.vehicle;
        let tr = &self.trials;
        c.positive("trials.speed_mps", tr.speed_mps)?;
        c.positive("trials.time_limit_s", tr.time_limit_s)?;
        c.within(
            "trials.time_limit_s",
            tr.time_limit_s,
            0.0,
            bounds::TIME_LIMIT_S,
        )?;
        c.range(
            "trials.steer_amplitude_deg",
            tr.steer_amplitude_deg,
            0.0,
            v.max_steer_deg,
        )?;
        c.range("trials.steer_period_s", tr.steer_period_s, 1e-3, 1e6)?;
        c.positive("trials.stuck_speed_mps", tr.stuck_speed_mps)?;
        c.positive("trials.stuck_time_s", tr.stuck_time_s)?;
        c.within("trials.rollover_deg", tr.rollover_deg, 1.0, 180.0)?;
        c.non_negative("trials.edge_margin_m", tr.edge_margin_m)?;
        Ok(())
    }
}
