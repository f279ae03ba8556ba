//! The paper's claims, each checked on a run's CSVs: the learning benchmark's (Tables 1 and 2,
//! the binned errors) and the navigation benchmark's, or the arena's. Each row states the claim,
//! the rule it is checked by, the measured numbers and whether it holds; a claim whose rows are
//! missing from the run (a method not trained, no ID test sample) is "not measured".

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::error::Result;
use crate::storage::CsvFile;

/// One checked claim.
struct Claim {
    text: &'static str,
    measured: String,
    holds: Option<bool>,
}

/// `path` without the rows of the methods in `exclude` (the user models: the claims are the
/// paper's, about its methods).
fn read_without(path: &Path, exclude: &[String]) -> Result<CsvFile> {
    let mut csv = CsvFile::read(path)?;
    let cm = csv.col("method")?;
    csv.rows.retain(|r| !exclude.contains(&r[cm]));
    Ok(csv)
}

/// A table CSV's `column` by its `method` column.
fn by_method(csv: &CsvFile, column: &str) -> Result<BTreeMap<String, f64>> {
    let (cm, cv) = (csv.col("method")?, csv.col(column)?);
    let mut m = BTreeMap::new();
    for r in &csv.rows {
        m.insert(r[cm].clone(), csv.num(&r[cv])?);
    }
    Ok(m)
}

/// Looks up the finite values of `names` in `m`; None when any is missing or NaN.
fn values(m: &BTreeMap<String, f64>, names: &[&str]) -> Option<Vec<f64>> {
    names
        .iter()
        .map(|n| m.get(*n).copied().filter(|v| v.is_finite()))
        .collect()
}

/// Why [`values`] found nothing: the named methods this run lacks, or has without a value.
fn missing(m: &BTreeMap<String, f64>, names: &[&str]) -> String {
    let (absent, empty): (Vec<&str>, Vec<&str>) = names
        .iter()
        .filter(|n| !m.get(**n).is_some_and(|v| v.is_finite()))
        .partition(|n| !m.contains_key(**n));
    match (absent.is_empty(), empty.is_empty()) {
        (false, true) => format!("not in this run: {}", absent.join(", ")),
        (true, false) => format!("no value: {}", empty.join(", ")),
        (false, false) => format!(
            "not in this run: {}; no value: {}",
            absent.join(", "),
            empty.join(", ")
        ),
        (true, true) => "-".into(),
    }
}

/// Strictly increasing.
fn ascending(v: &[f64]) -> bool {
    v.windows(2).all(|w| w[0] < w[1])
}

fn listed(names: &[&str], v: &[f64], digits: usize) -> String {
    names
        .iter()
        .zip(v)
        .map(|(n, x)| format!("{n} {x:.digits$}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The learning claims from `learning/table1.csv`, `table2.csv` and `binned.csv`.
fn learning_claims(dir: &Path, exclude: &[String]) -> Result<Vec<Claim>> {
    let t1 = read_without(&dir.join("table1.csv"), exclude)?;
    let t2 = read_without(&dir.join("table2.csv"), exclude)?;
    let mut out = Vec::new();
    let mut best = Vec::new();
    let mut holds = Some(true);
    for split in ["overall", "id", "ood"] {
        let m = by_method(&t1, &format!("{split}_mean"))?;
        let finite: Vec<(&String, &f64)> = m.iter().filter(|(_, v)| v.is_finite()).collect();
        let Some((name, v)) = finite.iter().min_by(|a, b| a.1.total_cmp(b.1)) else {
            continue;
        };
        best.push(format!("{split}: {name} {v:.3}"));
        match m.get("PIETRA").filter(|p| p.is_finite()) {
            Some(p) => holds = holds.map(|h| h && *p <= **v),
            None => holds = None,
        }
    }
    out.push(Claim {
        text: "PIETRA has the lowest test error overall, ID and OOD (Table 1, all rows)",
        measured: format!("lowest {}", best.join("; ")),
        holds,
    });
    let id = by_method(&t1, "id_mean")?;
    let pair = values(&id, &["PIETRA", "PI"]);
    out.push(Claim {
        text: "PI is about PIETRA on ID (within 10 %)",
        measured: match &pair {
            Some(v) => listed(&["PIETRA", "PI"], v, 3),
            None if !(id.contains_key("PIETRA") && id.contains_key("PI")) => {
                missing(&id, &["PIETRA", "PI"])
            }
            None => "no ID test sample".into(),
        },
        holds: pair.map(|v| (v[0] - v[1]).abs() <= 0.1 * v[0].min(v[1])),
    });
    let overall = by_method(&t1, "overall_mean")?;
    let priors = super::PRIOR_ROWS;
    let p = values(&overall, &priors);
    out.push(Claim {
        text: "The physics prior's error is below the uniform prior's (overall)",
        measured: p
            .as_ref()
            .map_or_else(|| missing(&overall, &priors), |v| listed(&priors, v, 3)),
        holds: p.map(|v| ascending(&v)),
    });
    let abl = ["PP+UPI", "PP", "Phys-if-OOD", "EVORA"];
    let t2_overall = by_method(&t2, "overall_mean")?;
    out.push(ablation_claim(&t2_overall, &abl));
    out.push(far_ood_claim(&dir.join("binned.csv"))?);
    let names = ["PIETRA", "PI", "Vanilla", "EVORA"];
    let t1_std = by_method(&t1, "overall_std")?;
    let sd = values(&t1_std, &names);
    let mean = values(&overall, &names);
    let holds = sd
        .as_ref()
        .zip(mean.as_ref())
        .map(|(s, m)| s.iter().zip(m).all(|(s, m)| *s <= 0.05 * m));
    out.push(Claim {
        text: "The std over seeds is small (paper: 0.01-0.02; rule: at most 5 % of the mean, overall)",
        measured: sd
            .as_ref()
            .map_or_else(|| missing(&t1_std, &names), |v| listed(&names, v, 3)),
        holds,
    });
    Ok(out)
}

/// The ablation order on Table 2's rows `abl`: on all of them, or where some are not in the run
/// (the arena trains PIETRA and EVORA only) on the order of those present, at least two, with
/// the absent ones named.
fn ablation_claim(t2_overall: &BTreeMap<String, f64>, abl: &[&str]) -> Claim {
    let text = "Ablation order PIETRA (PP+UPI) < PP < Phys-if-OOD < EVORA (Table 2, overall)";
    if let Some(v) = values(t2_overall, abl) {
        return Claim {
            text,
            measured: listed(abl, &v, 3),
            holds: Some(ascending(&v)),
        };
    }
    let present: Vec<&str> = abl
        .iter()
        .copied()
        .filter(|n| t2_overall.get(*n).is_some_and(|v| v.is_finite()))
        .collect();
    let v = values(t2_overall, &present).unwrap_or_default();
    Claim {
        text,
        measured: match present.len() >= 2 {
            true => format!(
                "on the rows present: {} ({})",
                listed(&present, &v, 3),
                missing(t2_overall, abl)
            ),
            false => missing(t2_overall, abl),
        },
        holds: (present.len() >= 2).then(|| ascending(&v)),
    }
}

/// In the most uneven bin of `binned.csv`, PIETRA is nearer the physics prior than the uniform
/// one, EVORA nearer the uniform prior than the physics one, and the uniform prior's error is
/// above the physics prior's.
fn far_ood_claim(path: &Path) -> Result<Claim> {
    let csv = CsvFile::read(path)?;
    let (cm, cb, ce) = (csv.col("method")?, csv.col("bin")?, csv.col("error_mean")?);
    let last = csv
        .rows
        .iter()
        .map(|r| csv.num(&r[cb]))
        .collect::<Result<Vec<f64>>>()?
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max);
    let mut m = BTreeMap::new();
    for r in &csv.rows {
        if csv.num(&r[cb])? == last {
            m.insert(r[cm].clone(), csv.num(&r[ce])?);
        }
    }
    let names = ["PIETRA", "Physics prior", "EVORA", "Uniform prior"];
    let v = values(&m, &names);
    Ok(Claim {
        text: "Far OOD, PIETRA falls back to the physics prior and EVORA to the uniform prior, whose error is the higher (most uneven bin of binned.csv: each nearer its own prior, uniform prior above physics prior)",
        measured: v
            .as_ref()
            .map_or_else(|| missing(&m, &names), |v| listed(&names, v, 3)),
        holds: v.map(|v| {
            (v[0] - v[1]).abs() < (v[0] - v[3]).abs()
                && (v[2] - v[3]).abs() < (v[2] - v[1]).abs()
                && v[3] > v[1]
        }),
    })
}

/// Success rates by (method, alpha) of `navigation/summary.csv`.
fn success(path: &Path, exclude: &[String]) -> Result<BTreeMap<String, BTreeMap<String, f64>>> {
    by_alpha(path, exclude, "success_rate")
}

/// Column `column` by (method, alpha) of `navigation/summary.csv`, the references left out.
fn by_alpha(
    path: &Path,
    exclude: &[String],
    column: &str,
) -> Result<BTreeMap<String, BTreeMap<String, f64>>> {
    let csv = read_without(path, exclude)?;
    let (cm, ca, cs) = (csv.col("method")?, csv.col("alpha")?, csv.col(column)?);
    let mut by_alpha: BTreeMap<String, BTreeMap<String, f64>> = BTreeMap::new();
    // The references are never ranked among the methods.
    for r in csv
        .rows
        .iter()
        .filter(|r| !crate::method::is_reference(&r[cm]))
    {
        by_alpha
            .entry(format!("alpha {}", r[ca]))
            .or_default()
            .insert(r[cm].clone(), csv.num(&r[cs])?);
    }
    Ok(by_alpha)
}

/// A navigation claim over every alpha: `rule` on the named methods' success rates.
fn nav_claim(
    text: &'static str,
    by_alpha: &BTreeMap<String, BTreeMap<String, f64>>,
    names: &[&str],
    rule: impl Fn(&[f64], &BTreeMap<String, f64>) -> bool,
) -> Claim {
    let mut measured = Vec::new();
    let mut holds = Some(true);
    for (alpha, m) in by_alpha {
        match values(m, names) {
            Some(v) => {
                measured.push(format!("{alpha}: {}", listed(names, &v, 2)));
                holds = holds.map(|h| h && rule(&v, m));
            }
            None => {
                measured.push(format!("{alpha}: {}", missing(m, names)));
                holds = None;
            }
        }
    }
    Claim {
        text,
        measured: measured.join("; "),
        holds,
    }
}

/// The navigation claims from `navigation/summary.csv`.
fn navigation_claims(path: &Path, exclude: &[String]) -> Result<Vec<Claim>> {
    let s = success(path, exclude)?;
    let mut best = Vec::new();
    let mut holds = Some(true);
    for (alpha, m) in &s {
        let (Some(p), Some((name, top))) = (
            m.get("PIETRA"),
            m.iter()
                .filter(|(n, _)| *n != "PIETRA")
                .max_by(|a, b| a.1.total_cmp(b.1)),
        ) else {
            holds = None;
            continue;
        };
        best.push(format!(
            "{alpha}: PIETRA {p:.2}, best other {name} {top:.2}"
        ));
        holds = holds.map(|h| h && p >= top);
    }
    Ok(vec![
        Claim {
            text: "PIETRA has the highest navigation success (every alpha; ties count)",
            measured: best.join("; "),
            holds,
        },
        time_claim(&by_alpha(path, exclude, "time_to_goal_mean")?),
        nav_claim(
            "PIETRA avoiding OOD terrain succeeds more than EVORA (every alpha)",
            &s,
            &["PIETRA+avoid", "EVORA"],
            |v, _| v[0] > v[1],
        ),
        nav_claim(
            "Vanilla < PI < physics prior in navigation success (every alpha)",
            &s,
            &["Vanilla", "PI", "Physics prior"],
            |v, _| ascending(v),
        ),
    ])
}

/// PIETRA's mean time to goal over its successful trials is the shortest of the methods with
/// successes, at every alpha (not measured at an alpha where PIETRA has none).
fn time_claim(t: &BTreeMap<String, BTreeMap<String, f64>>) -> Claim {
    let mut measured = Vec::new();
    let mut holds = Some(true);
    for (alpha, m) in t {
        let others = m
            .iter()
            .filter(|(n, v)| *n != "PIETRA" && v.is_finite())
            .min_by(|a, b| a.1.total_cmp(b.1));
        match (m.get("PIETRA").filter(|v| v.is_finite()), others) {
            (Some(p), Some((name, best))) => {
                measured.push(format!(
                    "{alpha}: PIETRA {p:.1} s, fastest other {name} {best:.1} s"
                ));
                holds = holds.map(|h| h && p <= best);
            }
            _ => {
                measured.push(format!("{alpha}: no successful PIETRA trial or no other"));
                holds = None;
            }
        }
    }
    Claim {
        text: "PIETRA reaches the goal fastest (mean time to goal of the successful trials, every alpha; ties count)",
        measured: measured.join("; "),
        holds,
    }
}

/// The arena claims from `arena/summary.csv` (the paper's hardware experiment: PIETRA 19/20,
/// EVORA 17/20, physics prior 16/20).
fn arena_claims(path: &Path) -> Result<Vec<Claim>> {
    let csv = CsvFile::read(path)?;
    let mut m = BTreeMap::new();
    m.insert("success rate".to_string(), by_method(&csv, "success_rate")?);
    Ok(vec![nav_claim(
        "Arena: PIETRA succeeds more than EVORA, EVORA more than the physics prior",
        &m,
        &["Physics prior", "EVORA", "PIETRA"],
        |v, _| ascending(v),
    )])
}

/// The claims section of `results.md` from the CSVs of `out` that exist (empty without them),
/// on the paper's methods: the rows of the user models in `exclude` are left out.
pub fn claims_section(out: &Path, exclude: &[String]) -> Result<String> {
    let mut claims = Vec::new();
    let learning = out.join("learning");
    if learning.join("table1.csv").exists() && learning.join("binned.csv").exists() {
        claims.extend(learning_claims(&learning, exclude)?);
    }
    let nav = out.join("navigation/summary.csv");
    if nav.exists() {
        claims.extend(navigation_claims(&nav, exclude)?);
    }
    let arena = out.join("arena/summary.csv");
    if arena.exists() {
        claims.extend(arena_claims(&arena)?);
    }
    if claims.is_empty() {
        return Ok(String::new());
    }
    let mut s = String::from(
        "## The paper's claims on this run\n\nEach claim of the paper checked by the stated rule on the tables above (`pietra report`, `report::claims`); \"not measured\" where the run lacks the rows.\n\n| claim | measured | holds |\n|---|---|---|\n",
    );
    for c in claims {
        let holds = match c.holds {
            Some(true) => "holds",
            Some(false) => "does not hold",
            None => "not measured",
        };
        let _ = writeln!(s, "| {} | {} | {holds} |", c.text, c.measured);
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TABLE_HEAD: &str = "method,overall_mean,overall_std,id_mean,id_std,ood_mean,ood_std";

    fn write(dir: &Path, name: &str, text: &str) {
        std::fs::create_dir_all(dir.join(name).parent().unwrap()).unwrap();
        std::fs::write(dir.join(name), text).unwrap();
    }

    #[test]
    fn each_claim_is_checked_by_its_rule() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path();
        write(
            d,
            "learning/table1.csv",
            &format!(
                "{TABLE_HEAD}\nPIETRA,0.5,0.01,0.10,0,0.6,0\nPI,0.7,0.2,0.105,0,0.8,0\nVanilla,0.7,0.01,0.2,0,0.8,0\nEVORA,1.2,0.01,0.1,0,1.3,0\nPhysics prior,0.6,0,0.3,0,0.65,0\nUniform prior,3.1,0,3.4,0,3.1,0\n"
            ),
        );
        write(
            d,
            "learning/table2.csv",
            &format!(
                "{TABLE_HEAD}\nPP+UPI,0.5,0,0,0,0,0\nPP,0.55,0,0,0,0,0\nPhys-if-OOD,0.58,0,0,0,0,0\nEVORA,1.2,0,0,0,0,0\n"
            ),
        );
        write(
            d,
            "learning/binned.csv",
            "method,bin,error_mean\nPIETRA,0,0.1\nPIETRA,1,0.9\nPhysics prior,1,1.0\nEVORA,1,2.9\nUniform prior,1,3.0\n",
        );
        write(
            d,
            "navigation/summary.csv",
            "method,alpha,success_rate,time_to_goal_mean\nPIETRA,0.4,0.5,45.0\nPIETRA+avoid,0.4,0.2,50.0\nEVORA,0.4,0.3,nan\nPI,0.4,0.4,44.0\nVanilla,0.4,0.4,47.0\nPhysics prior,0.4,0.5,46.0\nOracle,0.4,0.9,40.0\nTerrain-blind,0.4,0.1,41.0\n",
        );
        let s = claims_section(d, &[]).unwrap();
        let row = |start: &str| -> String {
            s.lines()
                .find(|l| l.starts_with(&format!("| {start}")))
                .unwrap_or_else(|| panic!("no row {start}: {s}"))
                .to_string()
        };
        assert!(row("PIETRA has the lowest").ends_with("| holds |"), "{s}");
        assert!(row("PI is about PIETRA").ends_with("| holds |"));
        assert!(row("The physics prior's").ends_with("| holds |"));
        assert!(row("Ablation order").ends_with("| holds |"));
        assert!(row("Far OOD").ends_with("| holds |"));
        // PI's std 0.2 is 29 % of its mean.
        assert!(row("The std over seeds").ends_with("| does not hold |"));
        // A tie with the physics prior counts as best.
        assert!(row("PIETRA has the highest").ends_with("| holds |"));
        assert!(row("PIETRA avoiding").ends_with("| does not hold |"));
        // Vanilla = PI is not strictly below.
        assert!(row("Vanilla < PI").ends_with("| does not hold |"));
        // PI is faster than PIETRA; the references (never ranked) are faster still.
        let time = row("PIETRA reaches the goal fastest");
        assert!(time.contains("fastest other PI 44.0 s") && time.ends_with("| does not hold |"));
        // Far OOD: each method nearer its prior, but the uniform prior below the physics prior
        // fails the second half.
        write(
            d,
            "learning/binned.csv",
            "method,bin,error_mean\nPIETRA,1,0.9\nPhysics prior,1,1.0\nEVORA,1,0.8\nUniform prior,1,0.75\n",
        );
        let far = claims_section(d, &[]).unwrap();
        assert!(
            far.contains("uniform prior above physics prior) | PIETRA 0.900"),
            "{far}"
        );
        assert!(
            far.lines()
                .any(|l| l.starts_with("| Far OOD") && l.ends_with("| does not hold |"))
        );
        // The ablation order on the rows present (the arena has no PP or UPI).
        write(
            d,
            "learning/table2.csv",
            &format!(
                "{TABLE_HEAD}\nPP+UPI,0.5,0,0,0,0,0\nPhys-if-OOD,0.58,0,0,0,0,0\nEVORA,1.2,0,0,0,0,0\n"
            ),
        );
        let abl = claims_section(d, &[]).unwrap();
        assert!(
            abl.lines().any(|l| l.starts_with("| Ablation order")
                && l.contains("on the rows present: PP+UPI 0.500, Phys-if-OOD 0.580, EVORA 1.200 (not in this run: PP)")
                && l.ends_with("| holds |")),
            "{abl}"
        );
        // Without ID samples the ID claim is not measured.
        let id_nan = std::fs::read_to_string(d.join("learning/table1.csv"))
            .unwrap()
            .replace(",0.10,0,", ",nan,nan,");
        write(d, "learning/table1.csv", &id_nan);
        let s = claims_section(d, &[]).unwrap();
        assert!(s.contains("| no ID test sample | not measured |"), "{s}");
        // A run without a method names it (the arena has no PI, Vanilla or ablations).
        let no_pi: String = id_nan
            .lines()
            .filter(|l| !l.starts_with("PI,"))
            .map(|l| format!("{l}\n"))
            .collect();
        write(d, "learning/table1.csv", &no_pi);
        let s = claims_section(d, &[]).unwrap();
        let row = |start: &str| {
            s.lines()
                .find(|l| l.starts_with(&format!("| {start}")))
                .unwrap_or_else(|| panic!("no row {start}: {s}"))
                .to_string()
        };
        assert!(
            row("PI is about PIETRA")
                .ends_with("| not in this run: PI; no value: PIETRA | not measured |"),
            "{s}"
        );
        assert!(
            row("The std over seeds").ends_with("| not in this run: PI | not measured |"),
            "{s}"
        );
    }
}
