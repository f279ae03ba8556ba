//! MPPI's rollouts in lockstep: eight sampled rollouts stepped side by side as
//! structure-of-arrays lanes, in AVX2's registers where the CPU has them, bit for bit the single
//! rollout of [`Mppi::rollout_cost`].

use super::*;

impl Mppi {
    /// The costs of the first `out.len()` sampled rollouts (a multiple of [`LANES`]), eight at
    /// a time, in AVX2's eight-wide registers where the CPU has them: the same operations in
    /// the same order either way (no fused multiply-adds), so the same bits.
    pub(super) fn rollouts_lockstep(
        &self,
        map: &CvarMap,
        state: [f32; 3],
        goal: [f32; 2],
        out: &mut [f32],
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { self.rollouts_avx2(map, state, goal, out) };
        }
        self.rollouts_baseline(map, state, goal, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn rollouts_avx2(&self, map: &CvarMap, state: [f32; 3], goal: [f32; 2], out: &mut [f32]) {
        self.rollouts_baseline(map, state, goal, out)
    }

    #[inline(always)]
    fn rollouts_baseline(&self, map: &CvarMap, state: [f32; 3], goal: [f32; 2], out: &mut [f32]) {
        for (i, c) in out.chunks_exact_mut(LANES).enumerate() {
            self.rollout_lanes::<LANES>(map, state, goal, i * LANES, c);
        }
    }

    /// The costs of sampled rollouts `k0 .. k0 + L` into `out`, stepped in lockstep as
    /// structure-of-arrays lanes: per step, a scalar pass per lane does what branches (goal,
    /// map lookup, constraints) and gathers (CVaR cells, controls), then the bicycle update runs
    /// as branch-free loops over the lanes, which the compiler turns into vector instructions.
    /// Each lane does exactly the operations of [`Mppi::step`] in the same order (no fused
    /// multiply-adds, IEEE square root and division), so the costs are bit for bit
    /// [`Mppi::rollout_cost`]'s (`lockstep_rollouts_cost_exactly_what_single_rollouts_cost`).
    #[inline(always)]
    pub(super) fn rollout_lanes<const L: usize>(
        &self,
        map: &CvarMap,
        state: [f32; 3],
        goal: [f32; 2],
        k0: usize,
        out: &mut [f32],
    ) {
        let (c, h) = (&self.cfg, self.cfg.horizon);
        let k = Consts::new(c, map);
        let s0 = Lane::new(state);
        let (mut x, mut y, mut th) = ([s0.x; L], [s0.y; L], [s0.th; L]);
        let (mut sn, mut cs, mut cost) = ([s0.sn; L], [s0.cs; L], [0.0f32; L]);
        let mut done = [false; L];
        let nom = &self.nominal;
        let eps = &self.eps[k0 * h..(k0 + L) * h];
        for t in 0..h {
            let (mut d2, mut g) = ([0.0f32; L], [0.0f32; L]);
            for l in 0..L {
                let (dx, dy) = (x[l] - goal[0], y[l] - goal[1]);
                d2[l] = dx * dx + dy * dy;
            }
            match &self.field {
                None => {
                    for l in 0..L {
                        g[l] = d2[l].sqrt();
                    }
                }
                Some(f) => g = f.at_lanes(&x, &y),
            }
            // Branches and gathers, lane by lane; `act` marks the lanes that step on.
            let mut act = [false; L];
            let (mut p1, mut p2, mut v, mut delta) = ([0.0f32; L], [0.0; L], [0.0; L], [0.0; L]);
            let mut ood = [false; L];
            for l in 0..L {
                if done[l] {
                    continue;
                }
                if d2[l] <= k.r2 {
                    (out[l], done[l]) = (cost[l], true);
                    continue;
                }
                let look = if t == 0 { &k.on_map } else { &k.look };
                let Some(i) = look.index(x[l], y[l], th[l]) else {
                    (out[l], done[l]) = (cost[l] + self.violation(t, g[l]), true);
                    continue;
                };
                let [a, b, roll, pitch] = map.at(i);
                if t > 0 && (roll > c.roll_max_rad || pitch > c.pitch_max_rad) {
                    (out[l], done[l]) = (cost[l] + self.violation(t, g[l]), true);
                    continue;
                }
                let e = eps[l * h + t];
                (v[l], delta[l]) = (nom[t][0] + e[0], nom[t][1] + e[1]);
                (p1[l], p2[l], ood[l], act[l]) = (a, b, map.ood[i] != 0, true);
            }
            if !act.contains(&true) {
                return;
            }
            // The bicycle update of `step`, lane-parallel; inactive lanes are left as they are.
            let mut tn = [0.0f32; L];
            for l in 0..L {
                tn[l] = tan_poly(delta[l]);
            }
            for l in 0..L {
                if act[l] && delta[l].abs() > TAN_POLY_MAX {
                    tn[l] = delta[l].tan();
                }
            }
            let mut dth = [0.0f32; L];
            for l in 0..L {
                dth[l] = k.turn * p2[l] * v[l] * tn[l];
            }
            let (mut sd, mut cd) = ([0.0f32; L], [0.0f32; L]);
            for l in 0..L {
                (sd[l], cd[l]) = sin_cos_poly(dth[l]);
            }
            for l in 0..L {
                if act[l] && dth[l].abs() > SIN_COS_POLY_MAX {
                    (sd[l], cd[l]) = dth[l].sin_cos();
                }
            }
            for l in 0..L {
                let dist = c.dt_s * p1[l] * v[l];
                let nsn = sn[l] * cd[l] + cs[l] * sd[l];
                let ncs = cs[l] * cd[l] - sn[l] * sd[l];
                let step = cost[l] + (k.step_cost + k.dist_cost * g[l]);
                let step = if ood[l] { step + k.ood_cost } else { step };
                if act[l] {
                    x[l] += dist * cs[l];
                    y[l] += dist * sn[l];
                    th[l] += dth[l];
                    (sn[l], cs[l], cost[l]) = (nsn, ncs, step);
                }
            }
        }
        for l in 0..L {
            if !done[l] {
                out[l] = cost[l] + self.cost_to_go(x[l], y[l], goal);
            }
        }
    }
}
