//! The physics prior's fit and an arena's calibration drives, as tables and figures:
//! `learning/prior_fit.csv` + `prior_fit.png` (the mean EMD2 of each fitted limit over its
//! grid), `learning/prior_errors.csv` (the prior's error per split with the scenario's and the
//! fitted limits), `arena/vehicle_calibration.csv`, `arena/slope_calibration.csv` and
//! `arena/vehicle_calibration.png`. The figures are drawn from the CSVs, by the stages and by
//! `pietra report` through the same functions.

use std::path::Path;

use super::figures::{Panel, draw_panels};
use super::table::{Table, f};
use crate::config::PriorConfig;
use crate::dataset::Calibration;
use crate::error::Result;
use crate::prior::PriorFit;
use crate::prior::fit::PriorError;
use crate::storage::CsvFile;

/// The columns of `learning/prior_fit.csv`.
pub const PRIOR_FIT_COLUMNS: [&str; 6] = [
    "parameter",
    "value",
    "train_emd2",
    "selected",
    "source",
    "n_rows",
];

/// Writes `learning/prior_fit.csv` and its figure; for a prior that was not fitted, none (an
/// earlier run's are removed, so no fit is shown beside a prior that did not come from it).
pub fn write_prior_fit(dir: &Path, fit: &PriorFit) -> Result<()> {
    if fit.curves.is_empty() {
        for f in ["prior_fit.csv", "prior_fit.png"] {
            let p = dir.join(f);
            if p.exists() {
                std::fs::remove_file(&p).map_err(|e| crate::error::Error::write(&p, e))?;
            }
        }
        return Ok(());
    }
    let mut t = Table::new(&PRIOR_FIT_COLUMNS);
    for c in &fit.curves {
        for (i, (&v, &e)) in c.values.iter().zip(&c.emd2).enumerate() {
            t.row(vec![
                c.limit.key().to_string(),
                format!("{v}"),
                f(e, 6),
                u8::from(i == c.selected).to_string(),
                c.source.to_string(),
                c.n_rows.to_string(),
            ]);
        }
    }
    t.write(&dir.join("prior_fit.csv"))?;
    write_prior_source(dir, fit)?;
    prior_fit_figure_from_csv(dir)
}

/// The columns of `learning/prior_source.csv`.
pub const PRIOR_SOURCE_COLUMNS: [&str; 8] = [
    "source",
    "s_max_linear_deg",
    "s_max_angular_deg",
    "val_ood_psi1",
    "val_ood_psi2",
    "val_ood_mean",
    "n_samples",
    "chosen",
];

/// `learning/prior_source.csv` of a `fit = "validated"` prior: each candidate's limits and its
/// error on the validation split's OOD samples, the rule's choice marked (removed otherwise).
fn write_prior_source(dir: &Path, fit: &PriorFit) -> Result<()> {
    let p = dir.join("prior_source.csv");
    if fit.candidates.is_empty() {
        if p.exists() {
            std::fs::remove_file(&p).map_err(|e| crate::error::Error::write(&p, e))?;
        }
        return Ok(());
    }
    let mut t = Table::new(&PRIOR_SOURCE_COLUMNS);
    for c in &fit.candidates {
        t.row(vec![
            c.source.to_string(),
            format!("{}", c.prior.s_max_linear_deg),
            format!("{}", c.prior.s_max_angular_deg),
            f(c.val_ood().psi[0], 6),
            f(c.val_ood().psi[1], 6),
            f(c.score(), 6),
            c.val_ood().n_samples.to_string(),
            u8::from(c.chosen).to_string(),
        ]);
    }
    t.write(&p)
}

/// `learning/prior_fit.png` from `prior_fit.csv`: one panel per fitted limit.
pub fn prior_fit_figure_from_csv(dir: &Path) -> Result<()> {
    let csv = CsvFile::read(&dir.join("prior_fit.csv"))?;
    let (cp, cv, ce, cs) = (
        csv.col("parameter")?,
        csv.col("value")?,
        csv.col("train_emd2")?,
        csv.col("selected")?,
    );
    let source = csv.col("source")?;
    // Curves in file order: (limit, points, selected point, source).
    type FitCurve = (String, Vec<(f64, f64)>, Option<(f64, f64)>, String);
    let mut curves: Vec<FitCurve> = Vec::new();
    for r in &csv.rows {
        let (x, y) = (csv.num(&r[cv])?, csv.num(&r[ce])?);
        if curves.last().is_none_or(|c| c.0 != r[cp]) {
            curves.push((r[cp].clone(), Vec::new(), None, r[source].clone()));
        }
        let c = curves.last_mut().expect("pushed above");
        c.1.push((x, y));
        if r[cs] == "1" {
            c.2 = Some((x, y));
        }
    }
    let panels: Vec<Panel> = curves
        .into_iter()
        .map(|(name, pts, sel, src)| Panel {
            title: match sel {
                Some((x, y)) => format!("{name}: {x} selected (EMD2 {y:.4})"),
                None => name.clone(),
            },
            x_desc: name.clone(),
            y_desc: format!("mean EMD2 on the {src} rows"),
            curves: vec![(format!("prior ({src})"), pts)],
            marks: sel
                .map(|(x, y)| (x, y, String::new()))
                .into_iter()
                .collect(),
        })
        .collect();
    draw_panels(
        &dir.join("prior_fit.png"),
        "Physics prior fit: mean EMD2 of each limit over its grid",
        &panels,
    )
}

/// The prior's four numbers as CSV cells (shortest exact form).
pub fn prior_cells(p: &PriorConfig) -> Vec<String> {
    let v = p.values();
    [v.s_max_linear_deg, v.s_max_angular_deg, v.h_max_m, v.w_unif]
        .iter()
        .map(|x| format!("{x}"))
        .collect()
}

/// The columns [`prior_cells`] fills.
pub const PRIOR_VALUE_COLUMNS: [&str; 4] =
    ["s_max_linear_deg", "s_max_angular_deg", "h_max_m", "w_unif"];

/// The columns of `learning/prior_errors.csv`.
pub const PRIOR_ERRORS_COLUMNS: [&str; 13] = [
    "prior",
    "split",
    "subset",
    "n_samples",
    PRIOR_VALUE_COLUMNS[0],
    PRIOR_VALUE_COLUMNS[1],
    PRIOR_VALUE_COLUMNS[2],
    PRIOR_VALUE_COLUMNS[3],
    "psi1",
    "psi2",
    "psi3",
    "psi4",
    "mean",
];

/// Writes `learning/prior_errors.csv`: per prior ("scenario" limits, "fitted" limits), split
/// and subset (all, id, ood), the prior's mean EMD2 per parameter and their mean.
pub fn write_prior_errors(
    dir: &Path,
    rows: &[(&'static str, PriorConfig, Vec<PriorError>)],
) -> Result<()> {
    let mut t = Table::new(&PRIOR_ERRORS_COLUMNS);
    for (name, p, errs) in rows {
        for e in errs {
            let mut cells = vec![
                name.to_string(),
                e.split.name().to_string(),
                e.subset.to_string(),
                e.n_samples.to_string(),
            ];
            cells.extend(prior_cells(p));
            cells.extend(e.psi.iter().map(|&x| f(x, 5)));
            cells.push(f(e.mean(), 5));
            t.row(cells);
        }
    }
    t.write(&dir.join("prior_errors.csv"))
}

/// The columns of `arena/vehicle_calibration.csv`.
pub const VEG_CALIBRATION_COLUMNS: [&str; 5] =
    ["height_m", "density", "friction", "command_m_s", "psi1"];
/// The columns of `arena/slope_calibration.csv`.
pub const SLOPE_CALIBRATION_COLUMNS: [&str; 5] = [
    "slope_deg",
    "command_m_s",
    "psi1",
    "psi2",
    "psi2_heading_slope_deg",
];

/// The columns of `dataset/step_calibration.csv` (a rock-map car's step drives: one row per
/// sample with the face within the footprint).
pub const STEP_CALIBRATION_COLUMNS: [&str; 9] = [
    "height_m",
    "command_m_s",
    "t_s",
    "psi1",
    "slope_w1_deg",
    "slope_w2_deg",
    "slope_w3_deg",
    "slope_w4_deg",
    "climbed",
];

/// Where the calibration drives' CSVs go: `<out>/arena` on an arena, `<out>/dataset` for a
/// rock-map car's ramp drive.
pub fn calibration_dir(sc: &crate::config::Scenario, out: &Path) -> std::path::PathBuf {
    out.join(if sc.arena.is_some() {
        "arena"
    } else {
        "dataset"
    })
}

/// Writes the calibration drives: `vehicle_calibration.csv`, `slope_calibration.csv`,
/// `step_calibration.csv` (where the drive has steps) and `vehicle_calibration.png` in `dir`
/// ([`calibration_dir`]; a rock-map drive's vegetation file has no rows).
pub fn write_calibration(dir: &Path, cal: &Calibration, steps: bool) -> Result<()> {
    let mut veg = Table::new(&VEG_CALIBRATION_COLUMNS);
    for r in &cal.veg {
        veg.row(vec![
            format!("{}", r.height_m),
            format!("{}", r.density),
            format!("{}", r.friction),
            format!("{}", r.command_m_s),
            f(r.psi1, 5),
        ]);
    }
    veg.write(&dir.join("vehicle_calibration.csv"))?;
    let mut slope = Table::new(&SLOPE_CALIBRATION_COLUMNS);
    for r in &cal.slope {
        slope.row(vec![
            format!("{}", r.slope_deg),
            format!("{}", r.command_m_s),
            f(r.psi1, 5),
            f(r.psi2, 5),
            f(r.psi2_heading_slope_deg, 3),
        ]);
    }
    slope.write(&dir.join("slope_calibration.csv"))?;
    if steps {
        let mut step = Table::new(&STEP_CALIBRATION_COLUMNS);
        for r in &cal.step {
            let mut row = vec![
                format!("{}", r.height_m),
                format!("{}", r.command_m_s),
                f(r.t_s, 3),
                f(r.psi1, 5),
            ];
            row.extend(r.slope_deg.iter().map(|&x| f(x, 3)));
            row.push(u8::from(r.climbed).to_string());
            step.row(row);
        }
        step.write(&dir.join("step_calibration.csv"))?;
    }
    calibration_figure_from_csv(dir)
}

/// The step drives' curve per command speed: each height's lowest psi1 with the face under the car.
fn step_curves(csv: &CsvFile) -> Result<Vec<Curve>> {
    let (ch, cv, cp) = (
        csv.col("height_m")?,
        csv.col("command_m_s")?,
        csv.col("psi1")?,
    );
    let mut curves: Vec<Curve> = Vec::new();
    for r in &csv.rows {
        let name = format!("{} m/s", r[cv]);
        let (h, p) = (csv.num(&r[ch])?, csv.num(&r[cp])?);
        let i = match curves.iter().position(|(n, _)| *n == name) {
            Some(i) => i,
            None => {
                curves.push((name, Vec::new()));
                curves.len() - 1
            }
        };
        let pts = &mut curves[i].1;
        match pts.last_mut() {
            Some(last) if last.0 == h => last.1 = last.1.min(p),
            _ => pts.push((h, p)),
        }
    }
    Ok(curves)
}

/// A named curve of a figure.
type Curve = (String, Vec<(f64, f64)>);

/// The curves of `x_col` against `y_col`, one per command speed.
fn by_speed(csv: &CsvFile, x_col: &str, y_col: &str) -> Result<Vec<Curve>> {
    let (cx, cy, cv) = (csv.col(x_col)?, csv.col(y_col)?, csv.col("command_m_s")?);
    let mut curves: Vec<Curve> = Vec::new();
    for r in &csv.rows {
        let name = format!("{} m/s", r[cv]);
        let p = (csv.num(&r[cx])?, csv.num(&r[cy])?);
        match curves.iter_mut().find(|(n, _)| *n == name) {
            Some((_, v)) => v.push(p),
            None => curves.push((name, vec![p])),
        }
    }
    Ok(curves)
}

/// `arena/vehicle_calibration.png` from the two calibration CSVs: psi1 against vegetation
/// height, psi1 and psi2 against the ramp's slope, one curve per command speed.
pub fn calibration_figure_from_csv(dir: &Path) -> Result<()> {
    let veg = CsvFile::read(&dir.join("vehicle_calibration.csv"))?;
    let slope = CsvFile::read(&dir.join("slope_calibration.csv"))?;
    let panel = |title: &str, x: &str, y: &str, curves| Panel {
        title: title.into(),
        x_desc: x.into(),
        y_desc: y.into(),
        curves,
        marks: Vec::new(),
    };
    let mut panels = vec![
        panel(
            "vegetation",
            "vegetation height [m]",
            "psi1 (achieved / commanded speed)",
            by_speed(&veg, "height_m", "psi1")?,
        ),
        panel(
            "ramp, straight",
            "slope [deg]",
            "psi1",
            by_speed(&slope, "slope_deg", "psi1")?,
        ),
        panel(
            "ramp, turning",
            "slope [deg]",
            "psi2 (achieved / commanded yaw rate)",
            by_speed(&slope, "slope_deg", "psi2")?,
        ),
    ];
    let steps = dir.join("step_calibration.csv");
    if steps.exists() {
        panels.push(panel(
            "step, straight",
            "step height [m]",
            "lowest psi1 over the step",
            step_curves(&CsvFile::read(&steps)?)?,
        ));
    }
    // A rock-map car's ramp drive has no vegetation patches.
    if veg.rows.is_empty() {
        panels.remove(0);
    }
    draw_panels(
        &dir.join("vehicle_calibration.png"),
        "Vehicle calibration drives",
        &panels,
    )
}
