//! The navigation benchmark's power, from `navigation/trials.csv` alone: every pair of
//! sources on the tasks both drove (`navigation/paired.csv`: both succeed, only A, only B,
//! neither, and the two-sided exact sign test on the discordant tasks, per alpha and over all
//! alphas) and the headroom between the references (`navigation/headroom.csv`: the oracle's
//! success minus the terrain-blind floor's and minus the best prior's, per alpha).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use super::table::{Table, f};
use crate::error::{Error, Result};
use crate::method::is_reference;
use crate::storage::CsvFile;

/// A task: (alpha as written, map, pair).
type Task = (String, String, String);

/// Per method, whether it solved each task it drove.
pub struct Outcomes {
    by_method: BTreeMap<String, BTreeMap<Task, bool>>,
    /// The alphas as written, in ascending order.
    alphas: Vec<String>,
}

impl Outcomes {
    /// The outcomes of trials.csv `csv`.
    pub fn of(csv: &CsvFile) -> Result<Outcomes> {
        let (cm, ca, cmap, cp, cs) = (
            csv.col("method")?,
            csv.col("alpha")?,
            csv.col("map")?,
            csv.col("pair")?,
            csv.col("success")?,
        );
        let mut by_method: BTreeMap<String, BTreeMap<Task, bool>> = BTreeMap::new();
        let mut alphas: Vec<(f64, String)> = Vec::new();
        for (line, r) in csv.rows.iter().enumerate() {
            let ok = match r[cs].as_str() {
                "1" => true,
                "0" => false,
                v => {
                    return Err(Error::bad_input(
                        &csv.path,
                        format!("row {}: success is '{v}', not 0 or 1", line + 2),
                    ));
                }
            };
            let a = csv.num(&r[ca])?;
            if !alphas.iter().any(|(_, s)| *s == r[ca]) {
                alphas.push((a, r[ca].clone()));
            }
            let task = (r[ca].clone(), r[cmap].clone(), r[cp].clone());
            by_method.entry(r[cm].clone()).or_default().insert(task, ok);
        }
        alphas.sort_by(|x, y| x.0.total_cmp(&y.0));
        Ok(Outcomes {
            by_method,
            alphas: alphas.into_iter().map(|(_, s)| s).collect(),
        })
    }

    /// The paired counts of `a` against `b` on the tasks both drove at `alpha` (None: every
    /// alpha).
    pub fn paired(&self, a: &str, b: &str, alpha: Option<&str>) -> Paired {
        let empty = BTreeMap::new();
        let ta = self.by_method.get(a).unwrap_or(&empty);
        let tb = self.by_method.get(b).unwrap_or(&empty);
        let mut p = Paired::default();
        for (task, &x) in ta {
            if alpha.is_some_and(|al| task.0 != al) {
                continue;
            }
            let Some(&y) = tb.get(task) else { continue };
            p.tasks += 1;
            match (x, y) {
                (true, true) => p.both += 1,
                (true, false) => p.only_a += 1,
                (false, true) => p.only_b += 1,
                (false, false) => p.neither += 1,
            }
        }
        p
    }

    /// The success rate of `method` at `alpha` (None where it drove no task there).
    pub fn rate(&self, method: &str, alpha: &str) -> Option<f64> {
        let t = self.by_method.get(method)?;
        let v: Vec<bool> = t
            .iter()
            .filter(|(k, _)| k.0 == alpha)
            .map(|(_, &ok)| ok)
            .collect();
        (!v.is_empty()).then(|| v.iter().filter(|&&x| x).count() as f64 / v.len() as f64)
    }
}

/// Two sources' outcomes on the tasks both drove.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Paired {
    /// Tasks both drove.
    pub tasks: usize,
    /// Solved by both.
    pub both: usize,
    /// Solved by A only.
    pub only_a: usize,
    /// Solved by B only.
    pub only_b: usize,
    /// Solved by neither.
    pub neither: usize,
}

/// The two-sided exact sign test of `a` against `b` discordant tasks: twice the binomial(n,
/// 1/2) tail at min(a, b), at most 1 (1 with no discordant task). Summed in log space, so it
/// holds for any n.
pub fn sign_test(a: usize, b: usize) -> f64 {
    let n = a + b;
    if n == 0 {
        return 1.0;
    }
    // ln C(n, k) - n ln 2 for k = 0..=min(a, b).
    let mut terms = Vec::with_capacity(a.min(b) + 1);
    let mut ln_c = 0.0f64;
    for k in 0..=a.min(b) {
        if k > 0 {
            ln_c += ((n - k + 1) as f64).ln() - (k as f64).ln();
        }
        terms.push(ln_c - n as f64 * std::f64::consts::LN_2);
    }
    let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let tail = top.exp() * terms.iter().map(|t| (t - top).exp()).sum::<f64>();
    (2.0 * tail).min(1.0)
}

/// `p` to 4 significant digits: fixed point from 0.001 up, scientific below (0 as "0").
pub fn significant(p: f64) -> String {
    if p == 0.0 || !p.is_finite() {
        format!("{p}")
    } else if p >= 1e-3 {
        let decimals = (3 - p.log10().floor() as i32).max(0) as usize;
        format!("{p:.decimals$}")
    } else {
        format!("{p:.3e}")
    }
}

/// The columns of `navigation/paired.csv`.
pub const PAIRED_COLUMNS: [&str; 11] = [
    "a",
    "b",
    "a_reference",
    "b_reference",
    "alpha",
    "tasks",
    "both",
    "only_a",
    "only_b",
    "neither",
    "p_sign",
];

/// `navigation/paired.csv` and `navigation/headroom.csv` in `dir` from trials.csv `csv`, for the
/// methods of `order` the file has (every pair A before B in that order; rows per alpha, then
/// "all"). The headroom is written where the run has both references.
pub fn write_power(dir: &Path, csv: &CsvFile, order: &[String]) -> Result<()> {
    let o = Outcomes::of(csv)?;
    let present: Vec<&String> = order
        .iter()
        .filter(|m| o.by_method.contains_key(*m))
        .collect();
    let mut t = Table::new(&PAIRED_COLUMNS);
    for (i, a) in present.iter().enumerate() {
        for b in &present[i + 1..] {
            let alphas = o.alphas.iter().map(|x| Some(x.as_str())).chain([None]);
            for alpha in alphas {
                let p = o.paired(a, b, alpha);
                t.row(vec![
                    a.to_string(),
                    b.to_string(),
                    u8::from(is_reference(a)).to_string(),
                    u8::from(is_reference(b)).to_string(),
                    alpha.unwrap_or("all").to_string(),
                    p.tasks.to_string(),
                    p.both.to_string(),
                    p.only_a.to_string(),
                    p.only_b.to_string(),
                    p.neither.to_string(),
                    significant(sign_test(p.only_a, p.only_b)),
                ]);
            }
        }
    }
    t.write(&dir.join("paired.csv"))?;
    let names: BTreeSet<&str> = present.iter().map(|s| s.as_str()).collect();
    let path = dir.join("headroom.csv");
    if names.contains("Oracle") && names.contains("Terrain-blind") {
        headroom(&o, &names).write(&path)?;
    } else if path.exists() {
        // An earlier run's, with the references: it no longer describes these trials.
        std::fs::remove_file(&path).map_err(|e| Error::write(&path, e))?;
    }
    Ok(())
}

/// The columns of `navigation/headroom.csv`.
pub const HEADROOM_COLUMNS: [&str; 7] = [
    "alpha",
    "oracle_success_rate",
    "floor_success_rate",
    "best_prior",
    "best_prior_success_rate",
    "ceiling_minus_floor_points",
    "ceiling_minus_best_prior_points",
];

/// Per alpha: the oracle's, the floor's and the best prior's success rates and the headroom in
/// success points (100 x the difference of rates).
fn headroom(o: &Outcomes, names: &BTreeSet<&str>) -> Table {
    let mut t = Table::new(&HEADROOM_COLUMNS);
    for a in &o.alphas {
        let rate = |m: &str| o.rate(m, a).unwrap_or(f64::NAN);
        let (ceil, floor) = (rate("Oracle"), rate("Terrain-blind"));
        // The best prior; the first in this order on ties.
        let best = ["Physics prior", "Uniform prior"]
            .into_iter()
            .filter(|p| names.contains(p))
            .map(|p| (p, rate(p)))
            .fold(None, |acc: Option<(&str, f64)>, x| match acc {
                Some(b) if b.1 >= x.1 => Some(b),
                _ => Some(x),
            });
        let (bp, br) = best.unwrap_or(("none", f64::NAN));
        t.row(vec![
            a.clone(),
            f(ceil, 4),
            f(floor, 4),
            bp.to_string(),
            f(br, 4),
            f(100.0 * (ceil - floor), 1),
            f(100.0 * (ceil - br), 1),
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact tail, summed in rationals' place with integers (small n only).
    fn exact(a: usize, b: usize) -> f64 {
        let n = a + b;
        let c = |k: usize| (0..k).fold(1u128, |acc, i| acc * (n - i) as u128 / (i + 1) as u128);
        let tail: u128 = (0..=a.min(b)).map(c).sum();
        (2.0 * tail as f64 / 2f64.powi(n as i32)).min(1.0)
    }

    #[test]
    fn the_sign_test_is_the_exact_binomial_tail() {
        assert_eq!(sign_test(0, 0), 1.0);
        assert_eq!(sign_test(3, 3), 1.0);
        // 10 discordant, all one way: 2 / 2^10.
        assert!((sign_test(10, 0) - 2.0 / 1024.0).abs() < 1e-15);
        for (a, b) in [(11, 17), (36, 16), (6, 0), (0, 6), (47, 6), (1, 30)] {
            let (x, y) = (sign_test(a, b), exact(a, b));
            assert!((x - y).abs() <= 1e-12 * y, "{a} {b}: {x} vs {y}");
            assert_eq!(sign_test(a, b), sign_test(b, a));
        }
        // Large n stays finite, never NaN; a tail below f64's range is 0.
        assert_eq!(sign_test(1500, 0), 0.0);
        assert!(sign_test(150, 4) < 1e-30 && sign_test(150, 4) > 0.0);
        assert!((sign_test(600, 600) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn p_values_print_to_four_significant_digits() {
        assert_eq!(significant(1.0), "1.000");
        assert_eq!(significant(0.34494), "0.3449");
        assert_eq!(significant(0.0078126), "0.007813");
        assert_eq!(significant(2.1e-39), "2.100e-39");
        assert_eq!(significant(0.0), "0");
    }

    #[test]
    fn paired_counts_and_headroom_come_from_the_trials() {
        let mut rows = Vec::new();
        // Two alphas x 4 tasks; the oracle solves all, the floor the first, the prior two.
        for a in ["0.8", "0.4"] {
            for p in 0..4 {
                for (m, ok) in [
                    ("Oracle", true),
                    ("Terrain-blind", p == 0),
                    ("Physics prior", p < 2),
                ] {
                    rows.push(
                        [m, a, "20", &p.to_string(), if ok { "1" } else { "0" }]
                            .map(String::from)
                            .to_vec(),
                    );
                }
            }
        }
        let csv = CsvFile {
            path: "trials.csv".into(),
            header: ["method", "alpha", "map", "pair", "success"]
                .map(String::from)
                .to_vec(),
            rows,
        };
        let o = Outcomes::of(&csv).unwrap();
        assert_eq!(o.alphas, ["0.4", "0.8"]);
        let p = o.paired("Oracle", "Physics prior", None);
        assert_eq!(
            p,
            Paired {
                tasks: 8,
                both: 4,
                only_a: 4,
                only_b: 0,
                neither: 0
            }
        );
        assert_eq!(
            o.paired("Terrain-blind", "Physics prior", Some("0.4"))
                .only_b,
            1
        );
        let h = headroom(&o, &["Oracle", "Terrain-blind", "Physics prior"].into());
        assert_eq!(
            h.rows()[0],
            [
                "0.4",
                "1.0000",
                "0.2500",
                "Physics prior",
                "0.5000",
                "75.0",
                "50.0"
            ]
        );
        let mut bad = csv.clone();
        bad.rows[0][4] = "yes".into();
        assert!(Outcomes::of(&bad).is_err());
    }
}
