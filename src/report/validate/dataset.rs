//! The dataset's CSVs (`dataset/`) and an arena's calibration CSVs (`arena/`).

use super::*;
use crate::config::Scenario;
use crate::error::{Error, Result};
use crate::report::prior_report::{
    SLOPE_CALIBRATION_COLUMNS, STEP_CALIBRATION_COLUMNS, VEG_CALIBRATION_COLUMNS,
};
use crate::report::schema::{DATASET_SUMMARY, UNEVENNESS_HIST};
use crate::storage::CsvFile;
use std::path::Path;

/// `dataset/summary.csv` (the ID threshold `report` draws with) and `unevenness_hist.csv`: the
/// three splits, counts, bin edges and densities in range.
pub fn dataset_csvs(sc: &Scenario, dir: &Path) -> Result<()> {
    let splits = ["train", "val", "test"];
    let summary = CsvFile::read(&dir.join("summary.csv"))?;
    check_columns(&summary, &spec(&DATASET_SUMMARY, sc))?;
    if summary.rows.is_empty() {
        return Err(Error::bad_input(&summary.path, "has no rows"));
    }
    let hist = CsvFile::read(&dir.join("unevenness_hist.csv"))?;
    let mut hist_spec = spec(&UNEVENNESS_HIST, sc);
    hist_spec[0].1 = one_of(&splits);
    check_columns(&hist, &hist_spec)?;
    if hist.rows.is_empty() {
        return Err(Error::bad_input(&hist.path, "has no rows"));
    }
    Ok(())
}

/// The calibration drives' `vehicle_calibration.csv` and `slope_calibration.csv` (an arena's,
/// or a rock-map car's ramps: no vegetation rows): every (height or slope, command speed) of
/// the scenario's calibration once, at the scenario's density and friction, speed ratios in
/// [0, 1].
pub fn calibration_csvs(sc: &Scenario, dir: &Path) -> Result<()> {
    let Some(rig) = crate::dataset::Rig::of(sc) else {
        return Ok(());
    };
    let speeds: Vec<String> = rig.speeds.iter().map(|v| v.to_string()).collect();
    let friction = sc
        .vehicle
        .vegetation_friction
        .unwrap_or(sc.vehicle.friction);
    let density = rig.stem_density.unwrap_or(0.0);
    let veg = CsvFile::read(&dir.join("vehicle_calibration.csv"))?;
    check_columns(
        &veg,
        &named(
            VEG_CALIBRATION_COLUMNS,
            [
                num(0.0, 2.0),
                num(density, density),
                num(friction, friction),
                one_of(&speeds),
                num(0.0, 1.0),
            ],
        ),
    )?;
    let slope = CsvFile::read(&dir.join("slope_calibration.csv"))?;
    check_columns(
        &slope,
        &named(
            SLOPE_CALIBRATION_COLUMNS,
            [
                num(0.0, 60.0),
                one_of(&speeds),
                num(0.0, 1.0),
                num(0.0, 1.0),
                num(0.0, 90.0),
            ],
        ),
    )?;
    let no_heights = Vec::new();
    let heights = if rig.stem_density.is_some() {
        &rig.cal.heights_m
    } else {
        &no_heights
    };
    for (csv, col, grid, what) in [
        (&veg, "height_m", heights, "vegetation drive"),
        (&slope, "slope_deg", &rig.cal.slopes_deg, "ramp drive"),
    ] {
        let (cx, cv) = (csv.col(col)?, csv.col("command_m_s")?);
        let keys = csv
            .rows
            .iter()
            .map(|r| Ok(format!("{} at {} m/s", csv.num(&r[cx])?, r[cv])))
            .collect::<Result<Vec<String>>>()?;
        let want: Vec<String> = grid
            .iter()
            .flat_map(|x| speeds.iter().map(move |v| format!("{x} at {v} m/s")))
            .collect();
        check_complete(csv, &keys, &want, what)?;
    }
    if !rig.steps_m.is_empty() {
        step_csv(&dir.join("step_calibration.csv"), rig.steps_m, &speeds)?;
    }
    Ok(())
}

/// A rock-map car's `step_calibration.csv`: slopes and psi1 in range, and every (height,
/// command speed) of the scenario's step drives with its rows together, once.
fn step_csv(path: &Path, heights: &[f64], speeds: &[String]) -> Result<()> {
    let csv = CsvFile::read(path)?;
    let slope = num(0.0, 90.0);
    check_columns(
        &csv,
        &named(
            STEP_CALIBRATION_COLUMNS,
            [
                num(0.0, 2.0),
                one_of(speeds),
                num(0.0, 3600.0),
                num(0.0, 1.0),
                slope.clone(),
                slope.clone(),
                slope.clone(),
                slope,
                one_of(&["0", "1"]),
            ],
        ),
    )?;
    let (ch, cv) = (csv.col("height_m")?, csv.col("command_m_s")?);
    let mut drives: Vec<String> = Vec::new();
    for r in &csv.rows {
        let k = format!("{} at {} m/s", csv.num(&r[ch])?, r[cv]);
        if drives.last() != Some(&k) {
            drives.push(k);
        }
    }
    let want: Vec<String> = heights
        .iter()
        .flat_map(|x| speeds.iter().map(move |v| format!("{x} at {v} m/s")))
        .collect();
    check_complete(&csv, &drives, &want, "step drive")
}
