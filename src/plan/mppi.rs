//! MPPI over the kinematic bicycle with CVaR dynamics and constraints (MATH.md, "MPPI"):
//! sampled control perturbations, rollouts through the CVaR map, exponential weights
//! `w_k = exp(-(S_k - min S) / lambda)`, update `u <- u + sum_k w_k eps_k`, clipping to the
//! bounds, and a shifted warm start. `Mppi` holds only the warm start, its RNG and scratch
//! buffers: a solve allocates nothing.

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use super::cvar_map::CvarMap;
use crate::rng::Rng;

/// Solver settings (paper: 1024 rollouts, 5 s horizon of 0.1 s steps, v in [0, 1] m/s,
/// |delta| <= 30 degrees, roll and pitch limits 30 degrees).
#[derive(Debug, Clone, PartialEq)]
pub struct MppiConfig {
    /// Sampled rollouts per solve.
    pub n_rollouts: usize,
    /// Steps per rollout.
    pub horizon: usize,
    /// Step length.
    pub dt_s: f32,
    /// Speed bound.
    pub v_max: f32,
    /// Steering bound.
    pub delta_max_rad: f32,
    /// Wheelbase of the bicycle.
    pub wheelbase_m: f32,
    /// Noise standard deviation of the speed and steering perturbations.
    pub noise_std: [f32; 2],
    /// Correlation of consecutive perturbations (AR(1) noise). White noise (0) averages out over
    /// a 50-step horizon, so no rollout explores slowing down or holding a turn; correlated
    /// noise keeps the per-step spread and lets whole manoeuvres be sampled.
    pub noise_correlation: f32,
    /// Temperature of the exponential weights (seconds of cost).
    pub lambda: f32,
    /// The goal counts as reached within this distance.
    pub goal_radius_m: f32,
    /// Limit on the right-tail CVaR of |roll|.
    pub roll_max_rad: f32,
    /// Limit on the right-tail CVaR of |pitch|.
    pub pitch_max_rad: f32,
    /// Cost of a rollout that violates a constraint or leaves the map (it stops there).
    pub violation_cost: f32,
    /// Weight of the distance-to-goal term per second.
    pub distance_weight: f32,
    /// Extra cost per second spent in cells flagged OOD (0: no OOD avoidance).
    pub ood_cost: f32,
    /// Rollouts must keep this distance from the map's edges (a step outside is a violation).
    pub bounds_margin_m: f32,
}

impl Default for MppiConfig {
    /// The paper's settings; weights of the cost terms are ours (MATH.md leaves them open).
    fn default() -> Self {
        MppiConfig {
            n_rollouts: 1024,
            horizon: 50,
            dt_s: 0.1,
            v_max: 1.0,
            delta_max_rad: 30f32.to_radians(),
            wheelbase_m: 2.3,
            noise_std: [0.3, 0.3],
            noise_correlation: 0.9,
            lambda: 0.5,
            goal_radius_m: 1.5,
            roll_max_rad: 30f32.to_radians(),
            pitch_max_rad: 30f32.to_radians(),
            violation_cost: 1000.0,
            distance_weight: 0.1,
            ood_cost: 0.0,
            bounds_margin_m: 0.0,
        }
    }
}

impl MppiConfig {
    /// The solver of a scenario's `[navigation]` section, with the vehicle's wheelbase.
    pub fn from_scenario(
        n: &crate::config::NavigationConfig,
        v: &crate::config::VehicleConfig,
        ood_avoidance: bool,
    ) -> MppiConfig {
        MppiConfig {
            n_rollouts: n.rollouts,
            horizon: ((n.horizon_s / n.dt_s).round() as usize).max(1),
            dt_s: n.dt_s as f32,
            v_max: n.v_max_mps as f32,
            delta_max_rad: n.delta_max_deg.to_radians() as f32,
            wheelbase_m: v.wheelbase_m as f32,
            noise_std: [n.noise_std[0] as f32, n.noise_std[1] as f32],
            noise_correlation: n.noise_correlation as f32,
            lambda: n.lambda as f32,
            goal_radius_m: n.goal_radius_m as f32,
            roll_max_rad: n.attitude_limit_deg.to_radians() as f32,
            pitch_max_rad: n.attitude_limit_deg.to_radians() as f32,
            violation_cost: n.violation_cost as f32,
            distance_weight: n.distance_weight as f32,
            ood_cost: if ood_avoidance {
                n.ood_cost as f32
            } else {
                0.0
            },
            bounds_margin_m: n.bounds_margin_m as f32,
        }
    }
}

/// The solver: warm start, RNG and scratch memory.
pub struct Mppi {
    cfg: MppiConfig,
    /// Nominal controls `[horizon][2]` (speed, steering).
    nominal: Vec<[f32; 2]>,
    /// The nominal the last solve sampled around (before its update), for [`Mppi::sample_path`].
    sampled_nominal: Vec<[f32; 2]>,
    /// Perturbations `[rollout][step][2]` after clipping.
    eps: Vec<[f32; 2]>,
    costs: Vec<f32>,
    rng: Rng,
}

impl Mppi {
    /// A solver whose noise comes from `seed`.
    pub fn new(cfg: MppiConfig, seed: u64) -> Mppi {
        let nominal = vec![[cfg.v_max * 0.5, 0.0]; cfg.horizon];
        let sampled_nominal = nominal.clone();
        let eps = vec![[0.0; 2]; cfg.n_rollouts * cfg.horizon];
        let costs = vec![0.0; cfg.n_rollouts];
        Mppi {
            cfg,
            nominal,
            sampled_nominal,
            eps,
            costs,
            rng: Rng::seed_from_u64(seed),
        }
    }

    /// The settings.
    pub fn config(&self) -> &MppiConfig {
        &self.cfg
    }

    /// The current nominal control sequence.
    pub fn nominal(&self) -> &[[f32; 2]] {
        &self.nominal
    }

    /// Cost of the control sequence `u(t)` from `state` (x, y, yaw) towards `goal`, and whether
    /// it stayed feasible. The same rules the sampled rollouts are scored with.
    pub fn rollout_cost(
        &self,
        map: &CvarMap,
        state: [f32; 3],
        goal: [f32; 2],
        u: impl Fn(usize) -> [f32; 2],
    ) -> (f32, bool) {
        self.rollout(map, state, goal, u, |_, _| {})
    }

    /// The rollout of [`Mppi::rollout_cost`], calling `visit(x, y)` at every state it reaches.
    #[inline(always)]
    fn rollout(
        &self,
        map: &CvarMap,
        state: [f32; 3],
        goal: [f32; 2],
        u: impl Fn(usize) -> [f32; 2],
        mut visit: impl FnMut(f32, f32),
    ) -> (f32, bool) {
        let c = &self.cfg;
        let look = Lookup::new(map, c.bounds_margin_m);
        let r2 = c.goal_radius_m * c.goal_radius_m;
        let step_cost = c.dt_s;
        let dist_cost = c.dt_s * c.distance_weight;
        let ood_cost = c.dt_s * c.ood_cost;
        let turn = c.dt_s / c.wheelbase_m;
        let [mut x, mut y, mut th] = state;
        let mut cost = 0.0f32;
        visit(x, y);
        let on_map = Lookup::new(map, 0.0);
        for t in 0..c.horizon {
            let (dx, dy) = (x - goal[0], y - goal[1]);
            let d2 = dx * dx + dy * dy;
            if d2 <= r2 {
                return (cost, true);
            }
            // The start is where the car is: constraints apply to the states the controls reach.
            let slot = if t == 0 {
                on_map.index(x, y, th)
            } else {
                look.index(x, y, th)
            };
            let Some(i) = slot else {
                return (cost + self.violation(t, d2.sqrt()), false);
            };
            let [p1, p2, roll, pitch] = map.at(i);
            if t > 0 && (roll > c.roll_max_rad || pitch > c.pitch_max_rad) {
                return (cost + self.violation(t, d2.sqrt()), false);
            }
            let [v, delta] = u(t);
            // eq. bicycle with psi1, psi2 replaced by their left-tail CVaR.
            let (s, co) = th.sin_cos();
            let dist = c.dt_s * p1 * v;
            x += dist * co;
            y += dist * s;
            th += turn * p2 * v * delta.tan();
            cost += step_cost + dist_cost * d2.sqrt();
            if map.ood[i] != 0 {
                cost += ood_cost;
            }
            visit(x, y);
        }
        let d = (x - goal[0]).hypot(y - goal[1]);
        // Cost-to-go: the remaining distance at full speed.
        let ctg = if d <= c.goal_radius_m {
            0.0
        } else {
            d / c.v_max
        };
        (cost + ctg, true)
    }

    /// Cost of a rollout that breaks a constraint at step `t`, `d` from the goal: it stops
    /// there for the rest of the horizon (time and distance terms), still owes the cost-to-go,
    /// and pays `violation_cost` scaled by the share of the horizon left. So a feasible rollout
    /// beats any violating one, a later violation beats an earlier one, and among violating
    /// rollouts progress still counts (no uniform weights when every sample violates).
    #[inline(always)]
    fn violation(&self, t: usize, d: f32) -> f32 {
        let c = &self.cfg;
        let left = (c.horizon - t) as f32;
        left * c.dt_s * (1.0 + c.distance_weight * d)
            + d / c.v_max
            + c.violation_cost * left / c.horizon as f32
    }

    /// The path `(x, y)` of sampled rollout `k` of the last solve, into `out` (cleared first),
    /// up to where it ended. For recordings; allocates only if `out` must grow.
    pub fn sample_path(
        &self,
        map: &CvarMap,
        state: [f32; 3],
        goal: [f32; 2],
        k: usize,
        out: &mut Vec<[f32; 2]>,
    ) {
        out.clear();
        let h = self.cfg.horizon;
        let (nom, eps) = (&self.sampled_nominal, &self.eps[k * h..(k + 1) * h]);
        self.rollout(
            map,
            state,
            goal,
            |t| [nom[t][0] + eps[t][0], nom[t][1] + eps[t][1]],
            |x, y| out.push([x, y]),
        );
    }

    /// The path of a control sequence (e.g. the plan chosen by the last solve) into `out`.
    pub fn path_of(
        &self,
        map: &CvarMap,
        state: [f32; 3],
        goal: [f32; 2],
        controls: &[[f32; 2]],
        out: &mut Vec<[f32; 2]>,
    ) {
        out.clear();
        let last = controls.len().saturating_sub(1);
        self.rollout(
            map,
            state,
            goal,
            |t| controls.get(t).copied().unwrap_or(controls[last]),
            |x, y| out.push([x, y]),
        );
    }

    /// One MPPI iteration from `state` towards `goal`; returns the control to apply now and
    /// shifts the warm start by one step.
    pub fn solve(&mut self, map: &CvarMap, state: [f32; 3], goal: [f32; 2]) -> [f32; 2] {
        let (k_n, h) = (self.cfg.n_rollouts, self.cfg.horizon);
        let (vmax, dmax) = (self.cfg.v_max, self.cfg.delta_max_rad);
        let [sv, sd] = self.cfg.noise_std;
        let a = self.cfg.noise_correlation;
        let b = (1.0 - a * a).max(0.0).sqrt();
        for k in 0..k_n {
            let (mut n0, mut n1) = (0.0f32, 0.0f32);
            for t in 0..h {
                let (z0, z1): (f32, f32) = (
                    StandardNormal.sample(&mut self.rng),
                    StandardNormal.sample(&mut self.rng),
                );
                // AR(1): stationary with unit variance.
                (n0, n1) = if t == 0 {
                    (z0, z1)
                } else {
                    (a * n0 + b * z0, a * n1 + b * z1)
                };
                let [v0, d0] = self.nominal[t];
                // Store the perturbation that survives clipping, so the update stays in bounds.
                let v = (v0 + sv * n0).clamp(0.0, vmax);
                let d = (d0 + sd * n1).clamp(-dmax, dmax);
                self.eps[k * h + t] = [v - v0, d - d0];
            }
        }
        self.sampled_nominal.copy_from_slice(&self.nominal);
        for k in 0..k_n {
            let (nom, eps) = (&self.nominal, &self.eps[k * h..(k + 1) * h]);
            let (cost, _) = self.rollout_cost(map, state, goal, |t| {
                [nom[t][0] + eps[t][0], nom[t][1] + eps[t][1]]
            });
            self.costs[k] = cost;
        }
        let min = self.costs.iter().copied().fold(f32::INFINITY, f32::min);
        let lambda = self.cfg.lambda;
        let mut total = 0.0f64;
        for c in self.costs.iter_mut() {
            *c = (-(*c - min) / lambda).exp();
            total += *c as f64;
        }
        for t in 0..h {
            let (mut dv, mut dd) = (0.0f64, 0.0f64);
            for k in 0..k_n {
                let w = self.costs[k] as f64 / total;
                dv += w * self.eps[k * h + t][0] as f64;
                dd += w * self.eps[k * h + t][1] as f64;
            }
            let [v0, d0] = self.nominal[t];
            self.nominal[t] = [
                (v0 + dv as f32).clamp(0.0, vmax),
                (d0 + dd as f32).clamp(-dmax, dmax),
            ];
        }
        let u0 = self.nominal[0];
        self.nominal.rotate_left(1);
        let last = self.nominal[h - 2];
        self.nominal[h - 1] = last;
        u0
    }
}

/// Cell and heading-bin lookup with the reciprocals precomputed (the rollout's inner loop).
pub(super) struct Lookup {
    inv_cell: f32,
    lo: f32,
    hi_x: f32,
    hi_y: f32,
    nx: usize,
    ny: usize,
    n_yaw: usize,
    yaw_scale: f32,
}

impl Lookup {
    #[inline(always)]
    pub(super) fn new(map: &CvarMap, margin: f32) -> Lookup {
        Lookup {
            inv_cell: (1.0 / map.cell_m) as f32,
            lo: margin,
            hi_x: map.size_x_m() as f32 - margin,
            hi_y: map.size_y_m() as f32 - margin,
            nx: map.nx,
            ny: map.ny,
            n_yaw: map.n_yaw,
            yaw_scale: map.n_yaw as f32 / std::f32::consts::TAU,
        }
    }

    /// The slot of [`CvarMap::index`], `None` within the margin of an edge or off the map.
    #[inline(always)]
    pub(super) fn index(&self, x: f32, y: f32, yaw: f32) -> Option<usize> {
        if !(x >= self.lo && y >= self.lo && x < self.hi_x && y < self.hi_y) {
            return None;
        }
        let (ix, iy) = ((x * self.inv_cell) as usize, (y * self.inv_cell) as usize);
        if ix >= self.nx || iy >= self.ny {
            return None;
        }
        let b = (yaw * self.yaw_scale).round().rem_euclid(self.n_yaw as f32) as usize;
        let k = if b >= self.n_yaw { 0 } else { b };
        Some((iy * self.nx + ix) * self.n_yaw + k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Drives the bicycle of the map itself (the planner's own model) in closed loop at 10 Hz.
    fn drive(
        map: &CvarMap,
        start: [f32; 3],
        goal: [f32; 2],
        seed: u64,
        max_s: f32,
    ) -> (Vec<[f32; 3]>, bool) {
        let mut m = Mppi::new(MppiConfig::default(), seed);
        let c = m.config().clone();
        let mut s = start;
        let mut path = vec![s];
        for _ in 0..(max_s / c.dt_s) as usize {
            if (s[0] - goal[0]).hypot(s[1] - goal[1]) <= c.goal_radius_m {
                return (path, true);
            }
            let [v, d] = m.solve(map, s, goal);
            let i = map.index(s[0], s[1], s[2]).expect("on the map");
            let [p1, p2, ..] = map.at(i);
            s = [
                s[0] + c.dt_s * p1 * v * s[2].cos(),
                s[1] + c.dt_s * p1 * v * s[2].sin(),
                s[2] + c.dt_s * p2 * v * d.tan() / c.wheelbase_m,
            ];
            path.push(s);
        }
        (path, false)
    }

    #[test]
    fn reaches_a_goal_on_flat_ground_at_full_speed() {
        let map = CvarMap::uniform(100, 100, 0.5, 13, [1.0, 1.0, 0.0, 0.0]);
        let (path, ok) = drive(&map, [5.0, 5.0, 0.5], [40.0, 30.0], 1, 80.0);
        assert!(ok, "did not reach the goal; ended at {:?}", path.last());
        // About 43 m at up to 1 m/s: well under a minute if it keeps near full speed.
        assert!(
            (path.len() as f32) * 0.1 < 60.0,
            "took {} s",
            path.len() as f32 * 0.1
        );
    }

    #[test]
    fn goes_around_a_region_whose_cvar_roll_exceeds_the_limit() {
        let mut map = CvarMap::uniform(100, 100, 0.5, 13, [1.0, 1.0, 0.05, 0.05]);
        // Off-centre: a symmetric disc dead ahead is a local minimum for any planner with a
        // 5 m horizon and a straight-line cost-to-go (the car stops at its edge; README).
        let (cx, cy, r) = (25.0f32, 22.5f32, 6.0f32);
        for iy in 0..100 {
            for ix in 0..100 {
                let (x, y) = ((ix as f32 + 0.5) * 0.5, (iy as f32 + 0.5) * 0.5);
                if (x - cx).hypot(y - cy) < r {
                    map.set_cell(ix, iy, [1.0, 1.0, 40f32.to_radians(), 0.05]);
                }
            }
        }
        let (path, ok) = drive(&map, [8.0, 25.0, 0.0], [42.0, 25.0], 2, 120.0);
        assert!(ok, "did not reach the goal; ended at {:?}", path.last());
        let closest = path
            .iter()
            .map(|s| (s[0] - cx).hypot(s[1] - cy))
            .fold(f32::INFINITY, f32::min);
        assert!(
            closest >= r - 0.25,
            "entered the forbidden region (closest approach {closest} m)"
        );
    }

    #[test]
    fn the_plan_never_takes_an_infeasible_route_when_a_feasible_one_exists() {
        // A wall of high pitch across the map except a gap: the optimised nominal plan must be
        // feasible under the solver's own rules.
        let mut map = CvarMap::uniform(80, 80, 0.5, 13, [1.0, 1.0, 0.0, 0.0]);
        for iy in 0..80 {
            if !(60..70).contains(&iy) {
                for ix in 40..44 {
                    map.set_cell(ix, iy, [1.0, 1.0, 0.0, 45f32.to_radians()]);
                }
            }
        }
        let mut m = Mppi::new(MppiConfig::default(), 3);
        let (state, goal) = ([15.0f32, 20.0, 0.0], [30.0f32, 20.0]);
        for _ in 0..30 {
            m.solve(&map, state, goal);
        }
        let nom = m.nominal().to_vec();
        let (_, feasible) = m.rollout_cost(&map, state, goal, |t| nom[t]);
        assert!(feasible, "the nominal plan crosses the wall");
    }

    #[test]
    fn feasible_beats_violating_and_a_later_violation_beats_an_earlier_one() {
        let mut map = CvarMap::uniform(60, 20, 0.5, 13, [1.0, 1.0, 0.0, 0.0]);
        for iy in 0..20 {
            for ix in 30..32 {
                map.set_cell(ix, iy, [1.0, 1.0, 1.0, 0.0]); // a wall at x = 15..16 m
            }
        }
        let m = Mppi::new(MppiConfig::default(), 0);
        let goal = [29.0f32, 5.0];
        // Full speed from x = 11 hits the wall after ~4 s; from x = 13 after ~2 s.
        let (late, ok_late) = m.rollout_cost(&map, [11.0, 5.0, 0.0], goal, |_| [1.0, 0.0]);
        let (early, ok_early) = m.rollout_cost(&map, [13.0, 5.0, 0.0], goal, |_| [1.0, 0.0]);
        assert!(!ok_late && !ok_early);
        assert!(early > late, "early {early} vs late {late}");
        // Standing still in front of the wall is feasible and beats both.
        let (stay, ok) = m.rollout_cost(&map, [11.0, 5.0, 0.0], goal, |_| [0.0, 0.0]);
        assert!(ok && stay < late, "stay {stay} vs late {late}");
        // The start cell itself is never a violation: the car is where it is.
        let (_, ok_start) = m.rollout_cost(&map, [15.2, 5.0, 0.0], goal, |_| [0.0, 0.0]);
        assert!(!ok_start, "standing on the wall stays on the wall at t = 1");
        let inside = m
            .rollout_cost(&map, [15.2, 5.0, 0.0], goal, |_| [1.0, 0.0])
            .0;
        assert!(
            inside
                < m.rollout_cost(&map, [15.2, 5.0, 0.0], goal, |_| [0.0, 0.0])
                    .0
        );
    }

    #[test]
    fn solves_are_deterministic_for_a_seed() {
        let map = CvarMap::uniform(60, 60, 0.5, 13, [0.8, 0.9, 0.0, 0.0]);
        let run = |seed| {
            let mut m = Mppi::new(MppiConfig::default(), seed);
            (0..5)
                .map(|_| m.solve(&map, [5.0, 5.0, 0.0], [25.0, 20.0]))
                .collect::<Vec<_>>()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }
}
