//! MPPI's rollouts in lockstep: eight sampled rollouts stepped side by side as
//! structure-of-arrays lanes, in AVX2's registers where the CPU has them, bit for bit the single
//! rollout of [`Mppi::rollout_cost`].

use super::*;

impl Mppi {
    /// Draws, filters and scores every rollout of a solve into `costs`, a group of up to
    /// [`GROUP`] rollouts at a time (their draws, perturbations and lanes stay in the L1 cache):
    /// groups are taken in rollout order, so the draws are the stream's in order, the same
    /// numbers as drawing the whole solve's at once. A group of eight or sixteen is stepped in
    /// AVX2's registers where the CPU has them ([`Mppi::rollouts8_avx2`]), else as arrays the
    /// compiler vectorises ([`Mppi::rollout_lanes`]); the remainder (under eight) one rollout at
    /// a time. The same operations in the same order every way, so the same bits.
    pub(super) fn sample_and_score(&mut self, map: &CvarMap, state: [f32; 3], goal: [f32; 2]) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") && self.lanes_ok(map) {
            // SAFETY: the CPU has AVX2 and `lanes_ok` holds, checked just above.
            return unsafe { self.sample_and_score_avx2(map, state, goal) };
        }
        self.sample_and_score_with(map, state, goal, false)
    }

    /// Whether the AVX2 rollouts may serve `map` ([`Lookup::lanes_ok`] for both lookups) and
    /// this solver's field ([`CostToGo::lanes_ok`]).
    pub(super) fn lanes_ok(&self, map: &CvarMap) -> bool {
        let k = Consts::new(&self.cfg, map);
        let field_ok = self.field.as_ref().is_none_or(CostToGo::lanes_ok);
        k.look.lanes_ok(map) && k.on_map.lanes_ok(map) && field_ok
    }

    /// [`Mppi::sample_and_score`] compiled for AVX2.
    ///
    /// # Safety
    /// The CPU must have AVX2, and [`Mppi::lanes_ok`] must hold for `map`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn sample_and_score_avx2(&mut self, map: &CvarMap, state: [f32; 3], goal: [f32; 2]) {
        self.sample_and_score_with(map, state, goal, true)
    }

    /// [`Mppi::sample_and_score`]; `avx2`: the CPU has AVX2 and [`Mppi::lanes_ok`] holds.
    #[inline(always)]
    fn sample_and_score_with(
        &mut self,
        map: &CvarMap,
        state: [f32; 3],
        goal: [f32; 2],
        avx2: bool,
    ) {
        let (k_n, h, p) = (self.cfg.n_rollouts, self.cfg.horizon, self.perturb());
        let mut k0 = 0;
        while k0 < k_n {
            let n = group_len(k_n - k0);
            let z = &mut self.z[2 * k0 * h..2 * (k0 + n) * h];
            match self.cfg.noise_sampler {
                NoiseSampler::Ziggurat => noise::fill_ziggurat(&mut self.rng, z),
                NoiseSampler::BoxMuller => noise::fill_box_muller(&mut self.rng, z),
            }
            let (z, nom) = (&self.z[2 * k0 * h..2 * (k0 + n) * h], &self.nominal);
            let eps = &mut self.eps[k0 * h..(k0 + n) * h];
            if n >= LANES {
                let (w, w2) = (LANES * h.max(1), 2 * LANES * h.max(1));
                let chunks = eps.chunks_exact_mut(w).zip(z.chunks_exact(w2));
                for ((eps, z), lanes) in chunks.zip(self.lanes.chunks_exact_mut(w2)) {
                    #[cfg(target_arch = "x86_64")]
                    if avx2 {
                        // SAFETY: `avx2` is the callers' word that the CPU has AVX2.
                        unsafe { p.filter8_avx2(z, eps, lanes, nom) };
                        continue;
                    }
                    p.filter::<LANES>(z, eps, lanes, nom);
                }
            } else {
                let lanes = &mut self.lanes[..2 * h];
                for (eps, z) in eps
                    .chunks_exact_mut(h.max(1))
                    .zip(z.chunks_exact(2 * h.max(1)))
                {
                    p.filter::<1>(z, eps, lanes, nom);
                }
            }
            self.score_group(map, state, goal, k0..k0 + n, avx2);
            k0 += n;
        }
    }

    /// The costs of the sampled rollouts `group` (one group) into `costs[group]`; `avx2`: the
    /// CPU has AVX2 and [`Mppi::lanes_ok`] holds.
    #[inline(always)]
    fn score_group(
        &mut self,
        map: &CvarMap,
        state: [f32; 3],
        goal: [f32; 2],
        group: std::ops::Range<usize>,
        avx2: bool,
    ) {
        let (mut costs, k0) = (std::mem::take(&mut self.costs), group.start);
        if avx2 {
            self.score::<true>(map, state, goal, k0, &mut costs[group]);
        } else {
            self.score::<false>(map, state, goal, k0, &mut costs[group]);
        }
        self.costs = costs;
    }

    /// The costs of sampled rollouts `k0 ..` into `out` (a group of [`GROUP`], [`LANES`] or
    /// fewer), from the perturbations in `eps` and, for a group of eight or more, in `lanes`.
    /// `AVX2`: the CPU has AVX2 and [`Mppi::lanes_ok`] holds for `map`.
    #[inline(always)]
    fn score<const AVX2: bool>(
        &self,
        map: &CvarMap,
        state: [f32; 3],
        goal: [f32; 2],
        k0: usize,
        out: &mut [f32],
    ) {
        let n = out.len();
        #[cfg(target_arch = "x86_64")]
        if AVX2 && n >= LANES {
            let lanes = &self.lanes;
            // SAFETY: `AVX2` is the callers' word that the CPU has AVX2 and `lanes_ok` holds.
            unsafe {
                if n == GROUP {
                    self.rollouts8_avx2::<2>(map, state, goal, k0, lanes, out);
                } else {
                    self.rollouts8_avx2::<1>(map, state, goal, k0, lanes, out);
                }
            }
            return;
        }
        if n >= LANES {
            for (i, c) in out.chunks_exact_mut(LANES).enumerate() {
                self.rollout_lanes::<LANES>(map, state, goal, k0 + i * LANES, c);
            }
            return;
        }
        let h = self.cfg.horizon;
        for (k, c) in (k0..).zip(out.iter_mut()) {
            let (nom, eps) = (&self.nominal, &self.eps[k * h..(k + 1) * h]);
            *c = self
                .rollout_cost(map, state, goal, |t| {
                    [nom[t][0] + eps[t][0], nom[t][1] + eps[t][1]]
                })
                .0;
        }
    }

    /// The costs of every sampled rollout from the perturbations in `eps` as they are (the
    /// lanes rebuilt from them), into `costs`: [`Mppi::sample_and_score`]'s scoring without
    /// the draws, for tests that change the perturbations.
    #[cfg(test)]
    pub(super) fn score_eps(&mut self, map: &CvarMap, state: [f32; 3], goal: [f32; 2]) {
        let (k_n, h) = (self.cfg.n_rollouts, self.cfg.horizon);
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::is_x86_feature_detected!("avx2") && self.lanes_ok(map);
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        let mut k0 = 0;
        while k0 < k_n {
            let n = group_len(k_n - k0);
            for r in 0..n / LANES * LANES {
                let (c, l) = (r / LANES, r % LANES);
                for t in 0..h {
                    let e = self.eps[(k0 + r) * h + t];
                    let at = c * 2 * LANES * h + 2 * LANES * t;
                    (self.lanes[at + l], self.lanes[at + LANES + l]) = (e[0], e[1]);
                }
            }
            self.score_group(map, state, goal, k0..k0 + n, avx2);
            k0 += n;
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
                let at = LaneAt {
                    t,
                    l,
                    pose: [x[l], y[l], th[l]],
                    d2: d2[l],
                    g: g[l],
                    cost: cost[l],
                };
                match self.scan_one(&k, map, eps, at) {
                    Scan::End(end) => (out[l], done[l]) = (end, true),
                    Scan::Go(s) => {
                        (p1[l], p2[l], v[l], delta[l]) = (s.p1, s.p2, s.v, s.delta);
                        (ood[l], act[l]) = (s.ood, true);
                    }
                }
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

    /// [`Mppi::step`]'s tests for one lane that has not ended: the rollout's cost if it ends at
    /// this step (goal, off the map, a limit broken), else what its bicycle update needs.
    #[inline(always)]
    pub(super) fn scan_one(&self, k: &Consts, map: &CvarMap, eps: &[[f32; 2]], at: LaneAt) -> Scan {
        let (c, t, [x, y, th]) = (&self.cfg, at.t, at.pose);
        if at.d2 <= k.r2 {
            return Scan::End(at.cost);
        }
        let look = if t == 0 { &k.on_map } else { &k.look };
        let Some(i) = look.index(x, y, th) else {
            return Scan::End(at.cost + self.violation(t, at.g));
        };
        let [p1, p2, roll, pitch] = map.at(i);
        if t > 0 && (roll > c.roll_max_rad || pitch > c.pitch_max_rad) {
            return Scan::End(at.cost + self.violation(t, at.g));
        }
        let (nom, e) = (self.nominal[t], eps[at.l * c.horizon + t]);
        Scan::Go(Gather {
            p1,
            p2,
            v: nom[0] + e[0],
            delta: nom[1] + e[1],
            ood: map.ood[i] != 0,
        })
    }
}

/// How many of the `left` rollouts still to score the next group holds: [`GROUP`], [`LANES`],
/// or all of them when under eight.
fn group_len(left: usize) -> usize {
    match left {
        r if r >= GROUP => GROUP,
        r if r >= LANES => LANES,
        r => r,
    }
}

/// One lane at one step, for [`Mppi::scan_one`].
pub(super) struct LaneAt {
    /// The step and the lane (its perturbations are `eps[l * horizon..]`).
    pub(super) t: usize,
    pub(super) l: usize,
    /// Position and heading, squared distance to the goal, remaining distance (straight or the
    /// field's), cost so far.
    pub(super) pose: [f32; 3],
    pub(super) d2: f32,
    pub(super) g: f32,
    pub(super) cost: f32,
}

/// What [`Mppi::scan_one`] finds.
pub(super) enum Scan {
    /// The rollout ends here with this cost.
    End(f32),
    /// It steps on.
    Go(Gather),
}

/// A stepping lane's CVaR values of the two tractions, controls and OOD flag.
pub(super) struct Gather {
    pub(super) p1: f32,
    pub(super) p2: f32,
    pub(super) v: f32,
    pub(super) delta: f32,
    pub(super) ood: bool,
}
