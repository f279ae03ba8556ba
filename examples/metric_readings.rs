//! The uniform and physics priors' test EMD2 under candidate readings of the paper's metric
//! (issue 10, section 2): a model-free check of how our targets compare with the paper's.
//!
//! `cargo run --release --example metric_readings -- SCENARIO OUT [OUT_PER_STEP]`
//!
//! Readings: the error averaged ("mean of 4") or summed ("sum of 4") over psi1..psi4; roll and
//! pitch as |angle| on [0, theta_max] (ours, the paper's text) or signed on
//! [-theta_max, theta_max]; targets averaged over our 0.5 s window (the dataset in OUT) or taken
//! per step (the dataset in OUT_PER_STEP, made by the same scenario with
//! `[dataset] smooth_window_s = 0`). The signed angle of a sample is the sign of the roll or
//! pitch at the sample's instant times the target (exact per step; for the window, the
//! window's mean |angle| with the instant's sign). The signed physics prior is eq.
//! attitude_prior without our absolute value; its sign convention (which wheel minus which)
//! is the one with the lower error on the *training* split. Nothing is written.

use std::path::Path;

use pietra::bins::{Bins, ParamBins};
use pietra::config::{Scenario, Split};
use pietra::dataset::{Dataset, PriorInputs};
use pietra::loss::emd2;
use pietra::prior::{PhysicsPrior, uniform_pmf};

const ROLL_PAIRS: [(usize, usize, usize); 2] = [(0, 3, 0), (1, 2, 1)];
const PITCH_PAIRS: [(usize, usize, usize); 2] = [(0, 1, 2), (3, 2, 3)];

/// Per sample and parameter: the target's bin and the two priors' PMFs.
struct Reading {
    bins: [Bins; 4],
    /// Target bin per sample and parameter (None where masked).
    target: Vec<[Option<usize>; 4]>,
    /// Physics-prior PMF per sample, `[4 * B]`.
    prior: Vec<Vec<f32>>,
}

fn signed_attitude(
    x: &PriorInputs,
    pairs: &[(usize, usize, usize); 2],
    sign: f64,
    b: &Bins,
    w_unif: f64,
) -> Vec<f32> {
    let mut p = vec![(w_unif / b.n as f64) as f32; b.n];
    for &(i, j, d) in pairs {
        let a = sign * ((x.height_m[i] - x.height_m[j]) as f64 / x.pair_dist_m[d] as f64).atan();
        p[b.index(a)] += ((1.0 - w_unif) / 2.0) as f32;
    }
    p
}

fn reading(d: &Dataset, sc: &Scenario, signed: bool, signs: [f64; 2]) -> Reading {
    let base = ParamBins::from_config(&sc.dataset);
    // The prior the learning stage uses (fitted where `[prior] fit` fits).
    let prior = pietra::prior::fit_prior(sc, d).expect("the prior fits on this dataset");
    let phys = PhysicsPrior::new(&prior.prior, base);
    let t = sc.dataset.theta_max_deg.to_radians();
    let n_bins = sc.dataset.n_bins;
    let mut bins = base.0;
    if signed {
        bins[2] = Bins::new(-t, t, n_bins);
        bins[3] = Bins::new(-t, t, n_bins);
    }
    let s = &d.samples;
    let mut target = Vec::with_capacity(s.len());
    let mut prior = Vec::with_capacity(s.len());
    for i in 0..s.len() {
        let mut tb = [None; 4];
        for (k, slot) in tb.iter_mut().enumerate() {
            if s.mask[i] & (1 << k) == 0 {
                continue;
            }
            let mut v = s.targets[i * 4 + k] as f64;
            if signed && k >= 2 {
                let instant = s.pose[i * 6 + 3 + (k - 2)] as f64;
                v *= if instant < 0.0 { -1.0 } else { 1.0 };
            }
            *slot = Some(bins[k].index(v));
        }
        target.push(tb);
        let x = PriorInputs::from_slice(&s.prior[i * 18..(i + 1) * 18]);
        let mut p: Vec<f32> = phys.pmfs(&x).concat();
        if signed {
            let b = n_bins;
            let w = sc.prior.w_unif;
            p[2 * b..3 * b].copy_from_slice(&signed_attitude(
                &x,
                &ROLL_PAIRS,
                signs[0],
                &bins[2],
                w,
            ));
            p[3 * b..4 * b].copy_from_slice(&signed_attitude(
                &x,
                &PITCH_PAIRS,
                signs[1],
                &bins[3],
                w,
            ));
        }
        prior.push(p);
    }
    Reading {
        bins,
        target,
        prior,
    }
}

/// Per-parameter mean error over the samples `keep` selects, of the uniform prior and of the
/// physics prior.
fn per_param(r: &Reading, keep: impl Fn(usize) -> bool) -> [[f64; 4]; 2] {
    let mut sum = [[0.0f64; 4]; 2];
    let mut n = [0usize; 4];
    for (i, tb) in r.target.iter().enumerate() {
        if !keep(i) {
            continue;
        }
        for k in 0..4 {
            let Some(bin) = tb[k] else { continue };
            let b = r.bins[k].n;
            let y = {
                let mut y = vec![0.0f32; b];
                y[bin] = 1.0;
                y
            };
            sum[0][k] += emd2(&uniform_pmf(b), &y) as f64;
            sum[1][k] += emd2(&r.prior[i][k * b..(k + 1) * b], &y) as f64;
            n[k] += 1;
        }
    }
    let mut out = [[f64::NAN; 4]; 2];
    for j in 0..2 {
        for k in 0..4 {
            if n[k] > 0 {
                out[j][k] = sum[j][k] / n[k] as f64;
            }
        }
    }
    out
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: metric_readings SCENARIO OUT [OUT_PER_STEP]");
        std::process::exit(2);
    }
    let run = || -> pietra::error::Result<()> {
        let sc = Scenario::load(Path::new(&args[0]))?;
        let mut sets = vec![("0.5 s window", Dataset::load(Path::new(&args[1]), None)?)];
        if let Some(p) = args.get(2) {
            sets.push(("per step", Dataset::load(Path::new(p), None)?));
        }
        println!(
            "| targets | roll, pitch | prior | aggregation | overall | ID | OOD | psi1 | psi2 | psi3 | psi4 |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|");
        for (window, d) in &sets {
            let train = |i: usize| d.split[i] == Split::Train && d.is_id(i);
            // The signed prior's convention, chosen on the training split.
            let mut signs = [1.0, 1.0];
            for k in 0..2 {
                let err = |s: f64| {
                    let mut sg = signs;
                    sg[k] = s;
                    per_param(&reading(d, &sc, true, sg), train)[1][2 + k]
                };
                if err(-1.0) < err(1.0) {
                    signs[k] = -1.0;
                }
            }
            for signed in [false, true] {
                let r = reading(d, &sc, signed, signs);
                let test = |i: usize| d.split[i] == Split::Test;
                let sel = [
                    per_param(&r, test),
                    per_param(&r, |i| test(i) && d.is_id(i)),
                    per_param(&r, |i| test(i) && !d.is_id(i)),
                ];
                for (j, prior) in ["uniform", "physics"].iter().enumerate() {
                    for (agg, f) in [("mean of 4", 0.25), ("sum of 4", 1.0)] {
                        let v = |s: &[[f64; 4]; 2]| s[j].iter().sum::<f64>() * f;
                        println!(
                            "| {window} | {} | {prior} | {agg} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
                            if signed { "signed" } else { "absolute" },
                            v(&sel[0]),
                            v(&sel[1]),
                            v(&sel[2]),
                            sel[0][j][0],
                            sel[0][j][1],
                            sel[0][j][2],
                            sel[0][j][3],
                        );
                    }
                }
            }
            eprintln!("{window}: signed-prior convention (roll, pitch) = {signs:?}");
        }
        Ok(())
    };
    if let Err(e) = run() {
        eprintln!("metric_readings: {e}");
        std::process::exit(e.exit_code());
    }
}
