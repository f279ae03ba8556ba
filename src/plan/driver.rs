//! MPPI as a [`Driver`] of the simulated car: it replans at a fixed rate of simulated time
//! (paper: 10 Hz), holds its command in between, logs the car at every replanning step, fails
//! the task when |roll| or |pitch| passes the attitude limit, and can trace its sampled rollouts
//! and chosen plans for recordings.

use super::cvar_map::CvarMap;
use super::mppi::Mppi;
use crate::sim::{CarState, Command, Driver};

/// The car and the command at one replanning step.
#[derive(Debug, Clone, Copy)]
pub struct PlanStep {
    /// Simulated time.
    pub t_s: f32,
    /// Chassis position (map frame).
    pub pos_m: [f32; 3],
    /// Roll, pitch, yaw.
    pub rpy_rad: [f32; 3],
    /// Forward speed (body frame).
    pub speed_mps: f32,
    /// Commanded speed.
    pub cmd_speed_mps: f32,
    /// Commanded steering angle.
    pub cmd_steer_rad: f32,
    /// The CVaR map's four values at the car's slot (cell and heading bin; NaN off the map):
    /// traction psi1, psi2, roll and pitch in radians.
    pub cvar: [f32; 4],
    /// The learned weight n_k / (n_k + n_prior) per parameter at the slot (NaN for a source
    /// without evidence).
    pub weight: [f32; 4],
    /// The physics prior's CVaR values at the slot (NaN for a source not on that prior).
    pub prior_cvar: [f32; 4],
}

/// Bit for bit: a missing value (NaN) equals itself, so a trial run twice compares equal.
impl PartialEq for PlanStep {
    fn eq(&self, other: &Self) -> bool {
        let bits = |s: &PlanStep| s.values().map(f32::to_bits);
        bits(self) == bits(other)
    }
}

impl PlanStep {
    /// The columns of a step row ([`PlanStep::values`]), as `navigation/logs/*.csv` heads them.
    pub const COLUMNS: [&'static str; 22] = [
        "t_s",
        "x_m",
        "y_m",
        "z_m",
        "roll_rad",
        "pitch_rad",
        "yaw_rad",
        "speed_mps",
        "cmd_speed_mps",
        "cmd_steer_rad",
        "cvar_psi1",
        "cvar_psi2",
        "cvar_roll_rad",
        "cvar_pitch_rad",
        "weight_psi1",
        "weight_psi2",
        "weight_psi3",
        "weight_psi4",
        "prior_cvar_psi1",
        "prior_cvar_psi2",
        "prior_cvar_roll_rad",
        "prior_cvar_pitch_rad",
    ];

    /// The step as a row of [`PlanStep::COLUMNS`].
    pub fn values(&self) -> [f32; 22] {
        let (p, r) = (self.pos_m, self.rpy_rad);
        let mut v = [0.0f32; 22];
        v[..10].copy_from_slice(&[
            self.t_s,
            p[0],
            p[1],
            p[2],
            r[0],
            r[1],
            r[2],
            self.speed_mps,
            self.cmd_speed_mps,
            self.cmd_steer_rad,
        ]);
        v[10..14].copy_from_slice(&self.cvar);
        v[14..18].copy_from_slice(&self.weight);
        v[18..22].copy_from_slice(&self.prior_cvar);
        v
    }

    /// Inverse of [`PlanStep::values`].
    pub fn from_values(v: &[f32; 22]) -> PlanStep {
        let four = |i: usize| [v[i], v[i + 1], v[i + 2], v[i + 3]];
        PlanStep {
            t_s: v[0],
            pos_m: [v[1], v[2], v[3]],
            rpy_rad: [v[4], v[5], v[6]],
            speed_mps: v[7],
            cmd_speed_mps: v[8],
            cmd_steer_rad: v[9],
            cvar: four(10),
            weight: four(14),
            prior_cvar: four(18),
        }
    }
}

/// What the planner considered at one replanning step (recordings only).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanTrace {
    /// Simulated time.
    pub t_s: f64,
    /// The chosen plan's path (x, y) after the update.
    pub plan: Vec<[f32; 2]>,
    /// Paths of a subset of the sampled rollouts.
    pub samples: Vec<Vec<[f32; 2]>>,
}

/// Drives the car towards `goal` with MPPI on `map`.
pub struct MppiDriver<'a> {
    mppi: Mppi,
    map: &'a CvarMap,
    goal: [f32; 2],
    period_s: f64,
    next_plan_s: f64,
    command: Command,
    /// (|roll|, |pitch|) limits.
    attitude_limit_rad: Option<(f64, f64)>,
    log: Vec<PlanStep>,
    trace_samples: usize,
    traces: Vec<PlanTrace>,
}

impl<'a> MppiDriver<'a> {
    /// A driver replanning every `period_s` of simulated time.
    pub fn new(mppi: Mppi, map: &'a CvarMap, goal: [f32; 2], period_s: f64) -> MppiDriver<'a> {
        MppiDriver {
            mppi,
            map,
            goal,
            period_s,
            next_plan_s: 0.0,
            command: Command::default(),
            attitude_limit_rad: None,
            log: Vec::new(),
            trace_samples: 0,
            traces: Vec::new(),
        }
    }

    /// Fails the task (see [`Driver::violated`]) when |roll| or |pitch| exceeds `limit_rad`.
    pub fn with_attitude_limit(mut self, limit_rad: f64) -> Self {
        self.attitude_limit_rad = Some((limit_rad, limit_rad));
        self
    }

    /// Fails the task when |roll| exceeds `roll_rad` or |pitch| exceeds `pitch_rad`.
    pub fn with_attitude_limits(mut self, roll_rad: f64, pitch_rad: f64) -> Self {
        self.attitude_limit_rad = Some((roll_rad, pitch_rad));
        self
    }

    /// Keeps, at every replanning step, the chosen plan and the first `n` sampled rollouts.
    pub fn with_trace(mut self, n: usize) -> Self {
        self.trace_samples = n.min(self.mppi.config().n_rollouts);
        self
    }

    /// The log, one entry per replanning step.
    pub fn log(&self) -> &[PlanStep] {
        &self.log
    }

    /// The traces (empty unless [`MppiDriver::with_trace`]).
    pub fn traces(&self) -> &[PlanTrace] {
        &self.traces
    }

    fn distance(&self, s: &CarState) -> f32 {
        (s.pos_m[0] as f32 - self.goal[0]).hypot(s.pos_m[1] as f32 - self.goal[1])
    }
}

impl Driver for MppiDriver<'_> {
    fn command(&mut self, t_s: f64, s: &CarState) -> Command {
        if t_s + 1e-9 >= self.next_plan_s {
            let state = [s.pos_m[0] as f32, s.pos_m[1] as f32, s.rpy_rad[2] as f32];
            let [v, delta] = self.mppi.solve(self.map, state, self.goal);
            self.command = Command {
                speed_mps: v as f64,
                steer_rad: delta as f64,
            };
            self.next_plan_s += self.period_s;
            let f = |a: [f64; 3]| [a[0] as f32, a[1] as f32, a[2] as f32];
            let slot = self.map.index(state[0], state[1], state[2]);
            let at = |g: &dyn Fn(usize) -> [f32; 4]| slot.map_or([f32::NAN; 4], g);
            self.log.push(PlanStep {
                t_s: t_s as f32,
                pos_m: f(s.pos_m),
                rpy_rad: f(s.rpy_rad),
                speed_mps: s.vel_body_mps[0] as f32,
                cmd_speed_mps: v,
                cmd_steer_rad: delta,
                cvar: at(&|i| self.map.at(i)),
                weight: at(&|i| self.map.weight_at(i)),
                prior_cvar: at(&|i| self.map.prior_at(i)),
            });
            if self.trace_samples > 0 {
                let mut samples = vec![Vec::new(); self.trace_samples];
                for (k, out) in samples.iter_mut().enumerate() {
                    self.mppi.sample_path(self.map, state, self.goal, k, out);
                }
                // The plan applied now is u0 followed by the shifted warm start.
                let mut controls = vec![[v, delta]];
                controls.extend_from_slice(self.mppi.nominal());
                controls.pop();
                let mut plan = Vec::new();
                self.mppi
                    .path_of(self.map, state, self.goal, &controls, &mut plan);
                self.traces.push(PlanTrace { t_s, plan, samples });
            }
        }
        self.command
    }

    fn done(&self, s: &CarState) -> bool {
        self.distance(s) <= self.mppi.config().goal_radius_m
    }

    fn violated(&self, s: &CarState) -> bool {
        self.attitude_limit_rad
            .is_some_and(|(r, p)| s.rpy_rad[0].abs() > r || s.rpy_rad[1].abs() > p)
    }
}
