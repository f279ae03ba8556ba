//! Traces the evidence race of one training of the learning benchmark, epoch by epoch.
//!
//! `cargo run --release --example evidence_trace -- SCENARIO OUT KEY...`: trains the jobs
//! whose key (as in `learning/runs/`, e.g. `PIETRA_lr1e-4_k0.1_e1e-4_s0`) starts with one of
//! the KEYs, on the dataset in `OUT/dataset/`, exactly as `pietra learn` does (same random
//! stream, same weights), and prints one CSV row per epoch: the validation EMD2 of the
//! posterior and of the softmax heads alone, the median / min / max log evidence of the
//! training samples before the clamp, the validation samples' 10th percentile and median log
//! evidence and their share below n_prior (the low-evidence tail), in the flow phases the mean log-density they monitor
//! (training latents in the warm-up, validation latents in the fine-tuning), the validation
//! EMD2 per parameter of the posterior and of the heads, the median log evidence scale per
//! parameter, and for each loss term (data, physics, entropy) its value and the L2 norm of its
//! gradient in the heads, the encoder, the flow and the scaler (on the first 1,024 training
//! samples as one batch). With `[learning] schedule = "heads_first"` the rows of the heads'
//! phase come first (phase "heads"), then the warm-up on the normalised latent. Nothing is
//! written.

use std::path::Path;

use pietra::bins::ParamBins;
use pietra::config::Scenario;
use pietra::dataset::Dataset;
use pietra::learn::{job_rng, jobs, net_config, train_config};
use pietra::model::PARAM_GROUPS;
use pietra::prior::PhysicsPrior;
use pietra::train::{EpochTrace, LOSS_TERMS, Prepared, train_traced};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 3 {
        eprintln!("usage: evidence_trace SCENARIO OUT KEY...");
        std::process::exit(2);
    }
    let run = || -> pietra::error::Result<()> {
        let sc = Scenario::load(Path::new(&args[0]))?;
        let d = Dataset::load(Path::new(&args[1]), Some(sc.data_fingerprint()))?;
        let bins = ParamBins::from_config(&sc.dataset);
        let phys = PhysicsPrior::new(&pietra::prior::fit_prior(&sc, &d)?.prior, bins);
        let data = Prepared::new(&d, &bins, &phys);
        let net_cfg = net_config(&sc.learning, &data);
        let mut head = String::from(
            "job,phase,epoch,val,val_heads,log_n_median,log_n_min,log_n_max,val_log_n_p10,val_log_n_median,val_share_below_prior,flow_log_q",
        );
        for k in 1..=4 {
            head.push_str(&format!(",val_psi{k},val_heads_psi{k}"));
        }
        for k in 1..=4 {
            head.push_str(&format!(",log_scale_psi{k}"));
        }
        for t in LOSS_TERMS {
            head.push_str(&format!(",{t}_value"));
            for g in PARAM_GROUPS {
                head.push_str(&format!(",{t}_grad_{g}"));
            }
        }
        println!("{head}");
        for job in jobs(&sc.learning) {
            let key = job.key();
            if !args[2..].iter().any(|k| key.starts_with(k.as_str())) {
                continue;
            }
            let cfg = train_config(&sc.learning, &job);
            let mut print = |t: EpochTrace| {
                let [med, min, max] = t.log_n_train;
                let [p10, vmed, below] = t.log_n_val;
                let mut row = format!(
                    "{key},{},{},{:.5},{:.5},{med:.2},{min:.2},{max:.2},{p10:.2},{vmed:.2},{below:.4},{:.3}",
                    t.phase, t.epoch, t.val, t.val_heads, t.flow_log_q
                );
                for k in 0..4 {
                    row.push_str(&format!(",{:.5},{:.5}", t.val_psi[k], t.val_heads_psi[k]));
                }
                for v in t.log_scale_median {
                    row.push_str(&format!(",{v:.3}"));
                }
                for (norms, value) in t.grads {
                    row.push_str(&format!(",{value:.6}"));
                    for g in norms {
                        row.push_str(&format!(",{g:.4e}"));
                    }
                }
                println!("{row}");
            };
            let mut r = job_rng(sc.scenario.seed, &job);
            let t = train_traced(job.method, &cfg, &net_cfg, &data, &mut r, Some(&mut print));
            eprintln!(
                "{key}: validation {:.5}, warm-up {} epochs (median log n after it {:.2}), budget offset {:.2}",
                t.best_val, t.warmup_epochs, t.warmup_log_n_median, t.net_config.log_budget_offset
            );
        }
        Ok(())
    };
    if let Err(e) = run() {
        eprintln!("evidence_trace: {e}");
        std::process::exit(e.exit_code());
    }
}
