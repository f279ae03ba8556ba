//! MPPI over the kinematic bicycle with CVaR dynamics and constraints (MATH.md, "MPPI"):
//! sampled control perturbations, rollouts through the CVaR map, exponential weights
//! `w_k = exp(-(S_k - min S) / lambda)`, update `u <- u + sum_k w_k eps_k`, clipping to the
//! bounds, and a shifted warm start. `Mppi` holds only the warm start, its RNG and scratch
//! buffers: a solve allocates nothing.

use rand::SeedableRng;

use super::cost_to_go::CostToGo;
use super::cvar_map::{CvarMap, Lookup};
use super::noise;
use super::trig::{
    SIN_COS_POLY_MAX, TAN_POLY_MAX, sin_cos_poly, sin_cos_small, tan_poly, tan_small,
};
use crate::config::NoiseSampler;
use crate::rng::Rng;

#[cfg(target_arch = "x86_64")]
mod lanes_avx2;
mod lockstep;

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
    /// How the perturbations' standard normals are drawn.
    pub noise_sampler: NoiseSampler,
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
            noise_sampler: NoiseSampler::BoxMuller,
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
            pitch_max_rad: n.pitch_limit_deg().to_radians() as f32,
            violation_cost: n.violation_cost as f32,
            distance_weight: n.distance_weight as f32,
            ood_cost: if ood_avoidance {
                n.ood_cost as f32
            } else {
                0.0
            },
            bounds_margin_m: n.bounds_margin_m as f32,
            noise_sampler: n.noise_sampler,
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
    /// The solve's standard normal draws, `[rollout][step][2]` (speed, steering).
    z: Vec<f32>,
    /// The last solve's rollout costs, and their exponential weights.
    costs: Vec<f32>,
    weights: Vec<f32>,
    /// The perturbations of the rollouts being scored, lane-major (`[2][horizon][2][8]`).
    lanes: Vec<f32>,
    /// Weighted perturbation sum per step (f64).
    update: Vec<[f64; 2]>,
    rng: Rng,
    /// The cost-to-go field (None: the straight-line distance).
    field: Option<CostToGo>,
}

impl Mppi {
    /// A solver whose noise comes from `seed`.
    pub fn new(cfg: MppiConfig, seed: u64) -> Mppi {
        let nominal = vec![[cfg.v_max * 0.5, 0.0]; cfg.horizon];
        let sampled_nominal = nominal.clone();
        let eps = vec![[0.0; 2]; cfg.n_rollouts * cfg.horizon];
        let costs = vec![0.0; cfg.n_rollouts];
        let weights = costs.clone();
        let lanes = vec![0.0; 2 * LANES * 2 * cfg.horizon];
        let update = vec![[0.0; 2]; cfg.horizon];
        let z = vec![0.0; 2 * cfg.n_rollouts * cfg.horizon];
        Mppi {
            cfg,
            nominal,
            sampled_nominal,
            eps,
            z,
            costs,
            weights,
            lanes,
            update,
            rng: Rng::seed_from_u64(seed),
            field: None,
        }
    }

    /// Plans with the cost-to-go `field` (metres at full speed, towards this solver's goal)
    /// in place of the straight-line distance: in the distance term, the terminal cost and the
    /// violation's cost.
    pub fn with_cost_to_go(mut self, field: CostToGo) -> Self {
        self.field = Some(field);
        self
    }

    /// The remaining distance at `(x, y)`, `d` from the goal: `d`, or the field's value.
    #[inline(always)]
    fn togo(&self, x: f32, y: f32, d: f32) -> f32 {
        match &self.field {
            None => d,
            Some(f) => f.at(x, y),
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
        let k = Consts::new(&self.cfg, map);
        let mut s = Lane::new(state);
        visit(s.x, s.y);
        for t in 0..self.cfg.horizon {
            if let Some(end) = self.step(&k, map, goal, t, &mut s, &u) {
                return end;
            }
            visit(s.x, s.y);
        }
        (s.cost + self.cost_to_go(s.x, s.y, goal), true)
    }

    /// One step of a rollout from `s` at step `t`: `Some((cost, feasible))` if the rollout ends
    /// here (goal, violation, off the map), else the state and cost advance.
    #[inline(always)]
    fn step(
        &self,
        k: &Consts,
        map: &CvarMap,
        goal: [f32; 2],
        t: usize,
        s: &mut Lane,
        u: &impl Fn(usize) -> [f32; 2],
    ) -> Option<(f32, bool)> {
        let c = &self.cfg;
        let (dx, dy) = (s.x - goal[0], s.y - goal[1]);
        let d2 = dx * dx + dy * dy;
        if d2 <= k.r2 {
            return Some((s.cost, true));
        }
        // The start is where the car is: constraints apply to the states the controls reach.
        let slot = if t == 0 {
            k.on_map.index(s.x, s.y, s.th)
        } else {
            k.look.index(s.x, s.y, s.th)
        };
        let g = self.togo(s.x, s.y, d2.sqrt());
        let Some(i) = slot else {
            return Some((s.cost + self.violation(t, g), false));
        };
        let [p1, p2, roll, pitch] = map.at(i);
        if t > 0 && (roll > c.roll_max_rad || pitch > c.pitch_max_rad) {
            return Some((s.cost + self.violation(t, g), false));
        }
        let [v, delta] = u(t);
        // eq. bicycle with psi1, psi2 replaced by their left-tail CVaR.
        let dist = c.dt_s * p1 * v;
        s.x += dist * s.cs;
        s.y += dist * s.sn;
        let dth = k.turn * p2 * v * tan_small(delta);
        s.th += dth;
        let (sd, cd) = sin_cos_small(dth);
        (s.sn, s.cs) = (s.sn * cd + s.cs * sd, s.cs * cd - s.sn * sd);
        s.cost += k.step_cost + k.dist_cost * g;
        if map.ood[i] != 0 {
            s.cost += k.ood_cost;
        }
        None
    }

    /// Cost-to-go at the end of the horizon: the remaining distance (straight or the field's)
    /// at full speed.
    #[inline(always)]
    fn cost_to_go(&self, x: f32, y: f32, goal: [f32; 2]) -> f32 {
        let d = (x - goal[0]).hypot(y - goal[1]);
        if d <= self.cfg.goal_radius_m {
            0.0
        } else {
            self.togo(x, y, d) / self.cfg.v_max
        }
    }

    /// Cost of a rollout that breaks a constraint at step `t`, `d` from the goal (straight or
    /// the field's): it stops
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
        let h = self.cfg.horizon;
        let (vmax, dmax) = (self.cfg.v_max, self.cfg.delta_max_rad);
        self.sampled_nominal.copy_from_slice(&self.nominal);
        self.sample_and_score(map, state, goal);
        let min = self.costs.iter().copied().fold(f32::INFINITY, f32::min);
        let lambda = self.cfg.lambda;
        let mut total = 0.0f64;
        for (w, c) in self.weights.iter_mut().zip(&self.costs) {
            *w = (-(*c - min) / lambda).exp();
            total += *w as f64;
        }
        self.accumulate(total);
        for (n, du) in self.nominal.iter_mut().zip(&self.update) {
            *n = [
                (n[0] + du[0] as f32).clamp(0.0, vmax),
                (n[1] + du[1] as f32).clamp(-dmax, dmax),
            ];
        }
        let u0 = self.nominal[0];
        self.nominal.rotate_left(1);
        if h >= 2 {
            self.nominal[h - 1] = self.nominal[h - 2];
        }
        u0
    }

    /// The weighted sum of the perturbations into `update`, rollout by rollout in order (the
    /// weights over `total`), in AVX2's registers where the CPU has them (the same f64
    /// products and sums, so the same bits).
    fn accumulate(&mut self, total: f64) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { self.accumulate_avx2(total) };
        }
        self.accumulate_with(total)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn accumulate_avx2(&mut self, total: f64) {
        self.accumulate_with(total)
    }

    #[inline(always)]
    fn accumulate_with(&mut self, total: f64) {
        let h = self.cfg.horizon;
        self.update.fill([0.0; 2]);
        for (k, &w) in self.weights.iter().enumerate() {
            let w = w as f64 / total;
            if w < 1e-12 {
                continue; // exp underflow: contributes nothing at f32 precision
            }
            for (acc, e) in self.update.iter_mut().zip(&self.eps[k * h..(k + 1) * h]) {
                acc[0] += w * e[0] as f64;
                acc[1] += w * e[1] as f64;
            }
        }
    }

    /// The AR(1) filter's settings of this solver.
    fn perturb(&self) -> Perturb {
        let a = self.cfg.noise_correlation;
        Perturb {
            a,
            b: (1.0 - a * a).max(0.0).sqrt(),
            std: self.cfg.noise_std,
            max: [self.cfg.v_max, self.cfg.delta_max_rad],
        }
    }
}

/// Rollouts stepped side by side.
const LANES: usize = 8;
/// Rollouts drawn, filtered and scored together (two chunks of [`LANES`], stepped in turn).
const GROUP: usize = 2 * LANES;

/// The perturbations' AR(1) filter and clipping.
struct Perturb {
    /// Correlation of consecutive draws, and `sqrt(1 - a^2)`.
    a: f32,
    b: f32,
    /// Standard deviations of speed and steering.
    std: [f32; 2],
    /// Speed bound and steering bound.
    max: [f32; 2],
}

impl Perturb {
    /// The perturbations `eps` (`[L][horizon]`) of the draws `z` (`[L][horizon][2]`) around
    /// `nominal`: AR(1), stationary with unit variance, scaled, and stored as what survives
    /// clipping to the bounds, so the update stays in bounds; also lane-major into `lanes`
    /// (`[horizon][2][L]`, for the rollouts' vector loads).
    #[inline(always)]
    fn filter<const L: usize>(
        &self,
        z: &[f32],
        eps: &mut [[f32; 2]],
        lanes: &mut [f32],
        nominal: &[[f32; 2]],
    ) {
        self.filter_from::<L>(z, eps, lanes, nominal, 0, ([0.0; L], [0.0; L]));
    }

    /// [`Perturb::filter`] from step `t0` on, `n` the filter's state after step `t0 - 1`
    /// (unused when `t0` is 0).
    #[inline(always)]
    fn filter_from<const L: usize>(
        &self,
        z: &[f32],
        eps: &mut [[f32; 2]],
        lanes: &mut [f32],
        nominal: &[[f32; 2]],
        t0: usize,
        n: ([f32; L], [f32; L]),
    ) {
        let (a, b, [sv, sd], [vmax, dmax]) = (self.a, self.b, self.std, self.max);
        let (h, (mut n0, mut n1)) = (nominal.len(), n);
        for (t, &[v0, d0]) in nominal.iter().enumerate().skip(t0) {
            for l in 0..L {
                let (z0, z1) = (z[2 * (l * h + t)], z[2 * (l * h + t) + 1]);
                (n0[l], n1[l]) = if t == 0 {
                    (z0, z1)
                } else {
                    (a * n0[l] + b * z0, a * n1[l] + b * z1)
                };
                let v = (v0 + sv * n0[l]).clamp(0.0, vmax);
                let d = (d0 + sd * n1[l]).clamp(-dmax, dmax);
                eps[l * h + t] = [v - v0, d - d0];
                (lanes[2 * L * t + l], lanes[2 * L * t + L + l]) = (v - v0, d - d0);
            }
        }
    }
}

/// Per-solve constants of the rollout.
struct Consts {
    look: Lookup,
    on_map: Lookup,
    r2: f32,
    step_cost: f32,
    dist_cost: f32,
    ood_cost: f32,
    turn: f32,
}

impl Consts {
    #[inline(always)]
    fn new(c: &MppiConfig, map: &CvarMap) -> Consts {
        Consts {
            look: Lookup::new(map, c.bounds_margin_m),
            on_map: Lookup::new(map, 0.0),
            r2: c.goal_radius_m * c.goal_radius_m,
            step_cost: c.dt_s,
            dist_cost: c.dt_s * c.distance_weight,
            ood_cost: c.dt_s * c.ood_cost,
            turn: c.dt_s / c.wheelbase_m,
        }
    }
}

/// The state of one rollout: pose, the heading's sine and cosine (followed by exact small
/// rotations, no sin / cos per step: a step turns by at most dt v_max tan(delta_max) / L), cost.
#[derive(Clone, Copy)]
struct Lane {
    x: f32,
    y: f32,
    th: f32,
    sn: f32,
    cs: f32,
    cost: f32,
}

impl Lane {
    #[inline(always)]
    fn new([x, y, th]: [f32; 3]) -> Lane {
        let (sn, cs) = th.sin_cos();
        Lane {
            x,
            y,
            th,
            sn,
            cs,
            cost: 0.0,
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// Drives the bicycle of the map itself (the planner's own model) in closed loop at 10 Hz.
    pub(crate) fn drive(
        map: &CvarMap,
        start: [f32; 3],
        goal: [f32; 2],
        seed: u64,
        max_s: f32,
    ) -> (Vec<[f32; 3]>, bool) {
        drive_with(
            Mppi::new(MppiConfig::default(), seed),
            map,
            start,
            goal,
            max_s,
        )
    }

    /// [`drive`] with the solver `m`.
    pub(crate) fn drive_with(
        mut m: Mppi,
        map: &CvarMap,
        start: [f32; 3],
        goal: [f32; 2],
        max_s: f32,
    ) -> (Vec<[f32; 3]>, bool) {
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
    fn lockstep_rollouts_cost_exactly_what_single_rollouts_cost() {
        lockstep_matches_single(false);
        lockstep_matches_single(true);
    }

    fn lockstep_matches_single(with_field: bool) {
        let mut map = CvarMap::uniform(60, 60, 0.5, 13, [0.8, 0.9, 0.1, 0.1]);
        for iy in 20..40 {
            for ix in 25..30 {
                map.set_cell(ix, iy, [0.4, 0.5, 0.7, 0.1]);
            }
        }
        // OOD cells on the way (the OOD cost's branch).
        for (i, o) in map.ood.iter_mut().enumerate() {
            *o = u8::from(i % 7 < 3);
        }
        let cfg = MppiConfig {
            n_rollouts: 1000, // not a multiple of the lanes
            ood_cost: 2.0,
            bounds_margin_m: 1.0,
            ..MppiConfig::default()
        };
        let goal = [25.0f32, 16.0];
        let field = CostToGo::grid(&map, goal, cfg.roll_max_rad, cfg.pitch_max_rad, 1.0);
        let mut m = Mppi::new(cfg, 11);
        if with_field {
            m = m.with_cost_to_go(field);
        }
        assert!(m.lanes_ok(&map), "the AVX2 scan serves this map");
        // From open ground, from inside the margin, from headings many turns around (the
        // lookup's scalar wrap), from the goal.
        let states = [
            [5.0f32, 14.0, 0.2],
            [0.6, 14.0, 0.0],
            [5.0, 14.0, -40.0],
            [24.5, 16.2, 3.0],
        ];
        for state in states {
            for _ in 0..3 {
                m.solve(&map, state, goal);
            }
            // Recompute the costs both ways after changing the perturbations. Some
            // rollouts get steering beyond the polynomials' ranges (the library fallbacks),
            // speeds above v_max (turns of more than 0.1 rad a step) and several turns.
            let h = m.cfg.horizon;
            for k in (0..1000).step_by(5) {
                for t in (k % 3..h).step_by(3) {
                    m.eps[k * h + t][1] += if k % 2 == 0 { 0.9 } else { -0.7 };
                    m.eps[k * h + t][0] += 2.0;
                }
            }
            let mut lanes = vec![0.0f32; 992];
            for k0 in (0..992).step_by(8) {
                m.rollout_lanes::<8>(&map, state, goal, k0, &mut lanes[k0..k0 + 8]);
            }
            // The solve's scoring: AVX2's registers where the CPU has them.
            m.score_eps(&map, state, goal);
            for (k, got) in lanes.iter().enumerate() {
                let (nom, eps) = (&m.nominal, &m.eps[k * h..(k + 1) * h]);
                let want = m
                    .rollout_cost(&map, state, goal, |t| {
                        [nom[t][0] + eps[t][0], nom[t][1] + eps[t][1]]
                    })
                    .0;
                assert_eq!(got.to_bits(), want.to_bits(), "rollout {k} from {state:?}");
                let fast = m.costs[k];
                assert_eq!(fast.to_bits(), want.to_bits(), "scored {k} from {state:?}");
            }
        }
    }

    #[test]
    fn a_solve_scores_each_rollout_as_the_single_rollout_does() {
        // The solve's own pipeline (draws, filter, lane-major perturbations, scoring by
        // groups): every cost is the single rollout's of the perturbations it drew.
        let mut map = CvarMap::uniform(60, 60, 0.5, 13, [0.8, 0.9, 0.1, 0.1]);
        for iy in 10..30 {
            for ix in 14..16 {
                map.set_cell(ix, iy, [0.4, 0.5, 0.7, 0.1]);
            }
        }
        for n_rollouts in [1000, 1024, 13] {
            let cfg = MppiConfig {
                n_rollouts,
                ..MppiConfig::default()
            };
            let mut m = Mppi::new(cfg, 5);
            let (state, goal) = ([5.0f32, 10.0, 0.1], [25.0f32, 16.0]);
            for _ in 0..3 {
                m.solve(&map, state, goal);
                let (nom, h) = (&m.sampled_nominal, m.cfg.horizon);
                let mut ended = 0;
                for (k, c) in m.costs.iter().enumerate() {
                    let eps = &m.eps[k * h..(k + 1) * h];
                    let (want, ok) = m.rollout_cost(&map, state, goal, |t| {
                        [nom[t][0] + eps[t][0], nom[t][1] + eps[t][1]]
                    });
                    ended += usize::from(!ok);
                    assert_eq!(c.to_bits(), want.to_bits(), "{n_rollouts}: rollout {k}");
                }
                assert!(n_rollouts < 100 || ended > 0, "some rollouts meet the wall");
            }
        }
    }

    #[test]
    fn the_perturbations_are_the_interleaved_draws_of_the_seed() {
        // The sampler draws all of a solve's normals before filtering them; the perturbations
        // must be exactly those of drawing and filtering step by step (for the ziggurat, the
        // stream every result so far was made with), also on the second solve around a moved
        // nominal.
        for sampler in [NoiseSampler::Ziggurat, NoiseSampler::BoxMuller] {
            perturbations_are_the_draws_of_the_seed(sampler);
        }
    }

    fn perturbations_are_the_draws_of_the_seed(sampler: NoiseSampler) {
        use rand_distr::{Distribution, StandardNormal};
        let map = CvarMap::uniform(60, 60, 0.5, 13, [0.8, 0.9, 0.0, 0.0]);
        let cfg = MppiConfig {
            noise_sampler: sampler,
            ..MppiConfig::default()
        };
        let mut m = Mppi::new(cfg.clone(), 11);
        let mut rng = Rng::seed_from_u64(11);
        let (k_n, h) = (cfg.n_rollouts, cfg.horizon);
        let [sv, sd] = cfg.noise_std;
        let a = cfg.noise_correlation;
        let b = (1.0 - a * a).max(0.0).sqrt();
        for _ in 0..2 {
            let nominal = m.nominal.clone();
            m.solve(&map, [5.0, 5.0, 0.0], [25.0, 20.0]);
            // Box-Muller: the pairs of the stream's 64-bit words in order (the whole solve's).
            let mut bm = vec![0.0f32; 2 * k_n * h];
            if sampler == NoiseSampler::BoxMuller {
                noise::fill_box_muller(&mut rng, &mut bm);
            }
            let mut next = bm.into_iter();
            for k in 0..k_n {
                let (mut n0, mut n1) = (0.0f32, 0.0f32);
                for (t, &[v0, d0]) in nominal.iter().enumerate() {
                    let [z0, z1]: [f32; 2] = match sampler {
                        NoiseSampler::Ziggurat => [
                            StandardNormal.sample(&mut rng),
                            StandardNormal.sample(&mut rng),
                        ],
                        NoiseSampler::BoxMuller => [next.next().unwrap(), next.next().unwrap()],
                    };
                    (n0, n1) = if t == 0 {
                        (z0, z1)
                    } else {
                        (a * n0 + b * z0, a * n1 + b * z1)
                    };
                    let v = (v0 + sv * n0).clamp(0.0, cfg.v_max);
                    let d = (d0 + sd * n1).clamp(-cfg.delta_max_rad, cfg.delta_max_rad);
                    let e = m.eps[k * h + t];
                    assert_eq!(
                        [e[0].to_bits(), e[1].to_bits()],
                        [(v - v0).to_bits(), (d - d0).to_bits()],
                        "{sampler:?} rollout {k} step {t}"
                    );
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_filter_is_the_scalar_filter_to_the_bit() {
        if !std::is_x86_feature_detected!("avx2") {
            return;
        }
        use rand::RngExt;
        let mut r = Rng::seed_from_u64(3);
        for h in [0, 1, 3, 4, 7, 50] {
            let p = Mppi::new(MppiConfig::default(), 1).perturb();
            // Draws past 4 sigma and controls at the bounds (the clamps' both sides).
            let z: Vec<f32> = (0..16 * h).map(|_| r.random_range(-6.0f32..6.0)).collect();
            let nominal: Vec<[f32; 2]> = (0..h)
                .map(|t| [(t % 3) as f32 * 0.5, (t % 5) as f32 * 0.2 - 0.4])
                .collect();
            let (mut e1, mut e2) = (vec![[0.0f32; 2]; 8 * h], vec![[0.0f32; 2]; 8 * h]);
            let (mut l1, mut l2) = (vec![0.0f32; 16 * h], vec![0.0f32; 16 * h]);
            p.filter::<8>(&z, &mut e1, &mut l1, &nominal);
            // SAFETY: the CPU has AVX2, checked above.
            unsafe { p.filter8_avx2(&z, &mut e2, &mut l2, &nominal) };
            let bits = |e: &[[f32; 2]]| e.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&e1), bits(&e2), "horizon {h}");
            let bits = |l: &[f32]| l.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&l1), bits(&l2), "horizon {h}");
        }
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
