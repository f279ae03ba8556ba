//! Tables of the generate stage: `dataset/summary.csv`, `episodes.csv`, `endings.csv`,
//! `targets.csv`, `target_bins.csv`, and the unevenness figure.

use std::collections::BTreeMap;
use std::path::Path;

use super::figures::{draw_unevenness, unevenness_hist};
use super::schema::{DATASET_SUMMARY, UNEVENNESS_HIST, names};
use super::table::{Table, f};
use crate::bins::ParamBins;
use crate::config::Split;
use crate::dataset::{Dataset, percentile, target_stats};
use crate::error::Result;
use crate::sim::EndReason;

/// Names of the four traversability parameters as used in files.
pub const PARAM_NAMES: [&str; 4] = [
    "psi1_linear_traction",
    "psi2_angular_traction",
    "psi3_abs_roll",
    "psi4_abs_pitch",
];

/// One row of `summary.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitRow {
    /// Split.
    pub split: Split,
    /// Maps in the split.
    pub n_maps: usize,
    /// Episodes in the split.
    pub n_episodes: usize,
    /// Samples.
    pub n_samples: usize,
    /// ID samples.
    pub n_id: usize,
    /// OOD samples.
    pub n_ood: usize,
}

/// What was written, for the CLI to print.
#[derive(Debug, Clone)]
pub struct DatasetReport {
    /// Per-split counts.
    pub splits: Vec<SplitRow>,
    /// Episode endings per split.
    pub endings: BTreeMap<(Split, EndReason), usize>,
    /// The `targets.csv` table.
    pub targets: Table,
}

/// Writes the dataset tables and figure into `<out>/dataset/`; `bins` bins the targets.
pub fn write_dataset_report(out: &Path, d: &Dataset, bins: &ParamBins) -> Result<DatasetReport> {
    let dir = out.join("dataset");
    let splits = write_summary(&dir, d)?;
    let endings = write_episodes(&dir, d)?;
    write_endings(&dir, &endings)?;
    let targets = write_targets(&dir, d)?;
    write_target_bins(&dir, d, bins)?;
    write_unevenness(&dir, d)?;
    Ok(DatasetReport {
        splits,
        endings,
        targets,
    })
}

/// `summary.csv`: samples, ID and OOD per split, tau and the unevenness quantiles.
fn write_summary(dir: &Path, d: &Dataset) -> Result<Vec<SplitRow>> {
    let tau = d.index.tau_unevenness_m;
    let mut splits = Vec::new();
    let mut summary = Table::new(&names(&DATASET_SUMMARY));
    for sp in Split::ALL {
        let idx: Vec<usize> = (0..d.samples.len()).filter(|&i| d.split[i] == sp).collect();
        let n_id = idx.iter().filter(|&&i| d.is_id(i)).count();
        let mut u: Vec<f64> = idx
            .iter()
            .map(|&i| d.samples.unevenness[i] as f64)
            .collect();
        let (p50, p95) = if u.is_empty() {
            (f64::NAN, f64::NAN)
        } else {
            (percentile(&mut u, 50.0), percentile(&mut u, 95.0))
        };
        let row = SplitRow {
            split: sp,
            n_maps: d.index.splits.iter().filter(|s| **s == sp).count(),
            n_episodes: d.episodes.iter().filter(|e| e.split == sp).count(),
            n_samples: idx.len(),
            n_id,
            n_ood: idx.len() - n_id,
        };
        let frac = if idx.is_empty() {
            f64::NAN
        } else {
            row.n_ood as f64 / idx.len() as f64
        };
        summary.row(vec![
            sp.name().into(),
            row.n_maps.to_string(),
            row.n_episodes.to_string(),
            row.n_samples.to_string(),
            row.n_id.to_string(),
            row.n_ood.to_string(),
            f(frac, 4),
            f(tau, 5),
            f(p50, 5),
            f(p95, 5),
        ]);
        splits.push(row);
    }
    summary.write(&dir.join("summary.csv"))?;
    Ok(splits)
}

/// `episodes.csv`: one row per trial; returns the endings counted per split.
fn write_episodes(dir: &Path, d: &Dataset) -> Result<BTreeMap<(Split, EndReason), usize>> {
    let mut eps = Table::new(&[
        "map",
        "split",
        "trial",
        "end_reason",
        "duration_s",
        "steps",
        "n_samples",
        "steer_amplitude_deg",
        "steer_period_s",
        "steer_phase_rad",
    ]);
    let mut endings: BTreeMap<(Split, EndReason), usize> = BTreeMap::new();
    for e in &d.episodes {
        *endings.entry((e.split, e.end)).or_default() += 1;
        eps.row(vec![
            e.map.to_string(),
            e.split.name().into(),
            e.trial.to_string(),
            e.end.name().into(),
            f(e.duration_s, 2),
            e.steps.to_string(),
            e.n_samples.to_string(),
            f(e.driver.amplitude_rad.to_degrees(), 3),
            f(e.driver.period_s, 3),
            f(e.driver.phase_rad, 4),
        ]);
    }
    eps.write(&dir.join("episodes.csv"))?;
    Ok(endings)
}

/// `endings.csv`: each split's episode endings and their shares.
fn write_endings(dir: &Path, endings: &BTreeMap<(Split, EndReason), usize>) -> Result<()> {
    let mut end_t = Table::new(&["split", "end_reason", "count", "fraction"]);
    for sp in Split::ALL {
        let total: usize = endings
            .iter()
            .filter(|((s, _), _)| *s == sp)
            .map(|(_, c)| c)
            .sum();
        for r in EndReason::ALL {
            if let Some(c) = endings.get(&(sp, r)) {
                end_t.row(vec![
                    sp.name().into(),
                    r.name().into(),
                    c.to_string(),
                    f(*c as f64 / total as f64, 4),
                ]);
            }
        }
    }
    end_t.write(&dir.join("endings.csv"))?;
    Ok(())
}

/// `targets.csv`: the targets' quantiles per parameter and split.
fn write_targets(dir: &Path, d: &Dataset) -> Result<Table> {
    let mut targets = Table::new(&[
        "param", "split", "n", "mean", "std", "min", "p05", "p25", "p50", "p75", "p95", "max",
    ]);
    for t in target_stats(d) {
        let mut row = vec![
            PARAM_NAMES[t.param].into(),
            t.split.name().into(),
            t.n.to_string(),
            f(t.mean, 4),
            f(t.std, 4),
        ];
        row.extend(t.quantiles.iter().map(|q| f(*q, 4)));
        targets.row(row);
    }
    targets.write(&dir.join("targets.csv"))?;
    Ok(targets)
}

/// `target_bins.csv`: the targets' histograms on the bins.
fn write_target_bins(dir: &Path, d: &Dataset, bins: &ParamBins) -> Result<()> {
    let mut tb = Table::new(&["param", "split", "bin", "lo", "hi", "count"]);
    for (p, b) in bins.0.iter().enumerate() {
        for sp in Split::ALL {
            let mut counts = vec![0usize; b.n];
            for i in (0..d.samples.len())
                .filter(|&i| d.split[i] == sp && d.samples.mask[i] & (1 << p) != 0)
            {
                counts[b.index(d.samples.targets[4 * i + p] as f64)] += 1;
            }
            for (k, c) in counts.iter().enumerate() {
                let lo = b.lo + k as f64 * b.width();
                tb.row(vec![
                    PARAM_NAMES[p].into(),
                    sp.name().into(),
                    k.to_string(),
                    f(lo, 4),
                    f(lo + b.width(), 4),
                    c.to_string(),
                ]);
            }
        }
    }
    tb.write(&dir.join("target_bins.csv"))?;
    Ok(())
}

/// `unevenness_hist.csv` and `unevenness.png`: the paper's data-distribution figure.
fn write_unevenness(dir: &Path, d: &Dataset) -> Result<()> {
    let tau = d.index.tau_unevenness_m;
    let per_split: Vec<(Split, Vec<f64>)> = Split::ALL
        .iter()
        .map(|&sp| {
            (
                sp,
                (0..d.samples.len())
                    .filter(|&i| d.split[i] == sp)
                    .map(|i| d.samples.unevenness[i] as f64)
                    .collect(),
            )
        })
        .collect();
    let mut ht = Table::new(&names(&UNEVENNESS_HIST));
    for (name, n, bins) in unevenness_hist(&per_split, tau) {
        for (k, (lo, hi, dens)) in bins.into_iter().enumerate() {
            ht.row(vec![
                name.clone(),
                n.to_string(),
                k.to_string(),
                f(lo, 6),
                f(hi, 6),
                f(dens, 5),
            ]);
        }
    }
    ht.write(&dir.join("unevenness_hist.csv"))?;
    unevenness_figure_from_csv(dir, tau)?;
    Ok(())
}

/// Redraws `dataset/unevenness.png` from `unevenness_hist.csv` alone.
pub fn unevenness_figure_from_csv(dir: &Path, tau: f64) -> Result<()> {
    let p = dir.join("unevenness_hist.csv");
    let bad = |e: String| crate::error::Error::bad_input(&p, e);
    let mut r = csv::Reader::from_path(&p).map_err(|e| bad(format!("cannot read: {e}")))?;
    let mut hist: Vec<super::figures::SplitHist> = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| bad(e.to_string()))?;
        if rec.len() != 6 {
            return Err(bad(format!("a row has {} columns, expected 6", rec.len())));
        }
        let num = |i: usize| {
            rec[i]
                .parse::<f64>()
                .map_err(|_| bad(format!("'{}' is not a number", &rec[i])))
        };
        let (name, n) = (rec[0].to_string(), num(1)? as usize);
        if hist.last().is_none_or(|(s, _, _)| *s != name) {
            hist.push((name, n, Vec::new()));
        }
        let entry = (num(3)?, num(4)?, num(5)?);
        hist.last_mut().expect("pushed above").2.push(entry);
    }
    draw_unevenness(&dir.join("unevenness.png"), &hist, tau)
}
