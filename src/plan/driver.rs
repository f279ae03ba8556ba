//! MPPI as a [`Driver`] of the simulated car: it replans at a fixed rate of simulated time
//! (paper: 10 Hz) and holds its command in between.

use super::cvar_map::CvarMap;
use super::mppi::Mppi;
use crate::sim::{CarState, Command, Driver};

/// Drives the car towards `goal` with MPPI on `map`.
pub struct MppiDriver<'a> {
    mppi: Mppi,
    map: &'a CvarMap,
    goal: [f32; 2],
    period_s: f64,
    next_plan_s: f64,
    command: Command,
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
        }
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
        }
        self.command
    }

    fn done(&self, s: &CarState) -> bool {
        self.distance(s) <= self.mppi.config().goal_radius_m
    }
}
