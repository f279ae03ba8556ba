//! Tables 1 and 2 (`table1.csv/.md`, `table2.csv/.md`) from `runs.csv`, `priors.csv` and the
//! user models' file alone: the selected point of each method, its mean and spread over seeds,
//! the priors' and the user models' rows, and the lines `learn` prints.

use std::collections::BTreeMap;
use std::path::Path;

use super::schema::EXTERNAL_FILE;
use super::table::{Table, f, mean_std};
use crate::error::Result;
use crate::learn::{learned, selected_points};
use crate::storage::{CsvFile, write_atomic};
use crate::train::Method;

/// One row of a table: (Overall, ID, OOD), each (mean, std) over seeds.
pub type Row = [(f64, f64); 3];

/// One method's row of Table 1 or 2.
#[derive(Debug, Clone)]
pub struct TableRow {
    /// The method's name in the table.
    pub name: String,
    /// Test EMD2 averaged over the four parameters (Overall, ID, OOD), mean and std over seeds.
    pub mean: Row,
    /// Test EMD2 summed over the four parameters (Overall, ID, OOD), mean and std over seeds.
    pub sum: Row,
    /// Overall test EMD2 of each parameter, mean over seeds.
    pub psi: [f64; 4],
    /// For the evidential methods: seeds "learned" ([`crate::learn::learned`]:
    /// validation ID median log evidence at least ln(2 n_prior) and validation error at most
    /// 80 % of the prior's) and seeds in all.
    pub learned: Option<(usize, usize)>,
    /// A user model's row (`[[models]]`): one evaluation, no seeds.
    pub external: bool,
}

/// A table's rows.
pub type TableRows = Vec<TableRow>;

/// Whether row `r` of `runs.csv` is a learned training ([`learned`]); None for plain networks.
pub(super) fn row_learned(runs: &CsvFile, r: &[String], n_bins: usize) -> Result<Option<bool>> {
    let num = |c: &str| -> Result<f64> { runs.num(&r[runs.col(c)?]) };
    Ok(learned(
        num("val_id_log_n_median")?,
        num("val_error")?,
        num("prior_val_error")?,
        n_bins,
    ))
}

/// The paper's Table 1 and 2 numbers (Overall, ID, OOD means), for the .md files.
fn paper_numbers(name: &str) -> Option<[f64; 3]> {
    Some(match name {
        "PIETRA" | "PP+UPI" => [2.77, 2.68, 2.78],
        "PI" => [2.99, 2.68, 3.02],
        "Vanilla" => [3.05, 2.74, 3.08],
        "EVORA" => [3.30, 2.72, 3.35],
        "Physics prior" => [3.09, 2.93, 3.10],
        "Uniform prior" => [4.35, 4.34, 4.35],
        "UPI" => [3.27, 2.67, 3.32],
        "PP" => [2.86, 2.73, 2.87],
        "Phys-if-OOD" => [2.93, 2.72, 2.95],
        _ => return None,
    })
}

fn write_table(dir: &Path, stem: &str, title: &str, rows: &[TableRow]) -> Result<()> {
    let mut t = Table::new(&[
        "method",
        "overall_mean",
        "overall_std",
        "id_mean",
        "id_std",
        "ood_mean",
        "ood_std",
        "overall_sum_mean",
        "overall_sum_std",
        "id_sum_mean",
        "id_sum_std",
        "ood_sum_mean",
        "ood_sum_std",
        "psi1_mean",
        "psi2_mean",
        "psi3_mean",
        "psi4_mean",
        "seeds_learned",
        "n_seeds",
    ]);
    let mut md = format!(
        "# {title}\n\nPrediction error: test EMD2 of the expected PMF (lower is better), mean +- std over seeds. \"mean of 4\": the per-parameter errors averaged over psi1..psi4 (MATH.md's reported error); \"sum of 4\": the same errors summed over psi1..psi4 (4x the mean where every parameter has targets), a reading of the paper's numbers that its uniform prior's 4.35 allows where a mean of four cannot exceed 3.51 (docs/learning.md, \"The metric on the paper's scale\"). Paper values from the PIETRA paper (Chrono simulation, its own data); ours from this run. Seeds learned: validation ID median log evidence >= ln(2 n_prior) and validation EMD2 <= 80 % of the method's prior's.\n\n| method | overall, mean of 4 | ID, mean of 4 | OOD, mean of 4 | overall, sum of 4 | ID, sum of 4 | OOD, sum of 4 | overall (paper) | ID (paper) | OOD (paper) | seeds learned |\n|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for row in rows {
        let (name, r, q) = (&row.name, &row.mean, &row.sum);
        let shown = if row.external {
            format!("{name} (external)")
        } else {
            name.clone()
        };
        let (learned, n_seeds) = match row.learned {
            Some((l, n)) => (l.to_string(), n.to_string()),
            None => ("nan".to_string(), "nan".to_string()),
        };
        let mut cells = vec![name.clone()];
        for x in r.iter().chain(q.iter()) {
            cells.extend([f(x.0, 4), f(x.1, 4)]);
        }
        cells.extend(row.psi.iter().map(|&v| f(v, 4)));
        cells.extend([learned, n_seeds]);
        t.row(cells);
        let p = paper_numbers(name)
            .map_or(["-".to_string(), "-".to_string(), "-".to_string()], |p| {
                p.map(|x| format!("{x:.2}"))
            });
        let seeds = row
            .learned
            .map_or("-".to_string(), |(l, n)| format!("{l} / {n}"));
        let (rm, qm) = (r.map(|x| md_pm(x, 3)), q.map(|x| md_pm(x, 2)));
        md.push_str(&format!(
            "| {shown} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {seeds} |\n",
            rm[0], rm[1], rm[2], qm[0], qm[1], qm[2], p[0], p[1], p[2]
        ));
    }
    t.write(&dir.join(format!("{stem}.csv")))?;
    write_atomic(&dir.join(format!("{stem}.md")), md.as_bytes())
}

/// A `mean +- std` cell of a Markdown table with `d` decimals; "-" where the mean is not
/// defined (no sample of that kind, or a sum of four a method does not report). The values are
/// rounded from the CSV's four decimals, as `results.md` (which reads the CSV) rounds them, so
/// the two never differ in the last digit shown.
fn md_pm((m, s): (f64, f64), d: usize) -> String {
    let csv = |v: f64| f(v, 4).parse::<f64>().unwrap_or(f64::NAN);
    let (m, s) = (csv(m), csv(s));
    if m.is_nan() {
        "-".to_string()
    } else {
        format!("{m:.d$} +- {s:.d$}")
    }
}

/// Tables 1 and 2 from `runs.csv` and `priors.csv` alone (used by `learn` and by `report`):
/// each method's sweep point is the one with the lowest mean validation error over its seeds.
/// `n_bins` is B (= n_prior) for the "seeds learned" column.
pub fn tables_from_csv(dir: &Path, n_bins: usize) -> Result<(TableRows, TableRows)> {
    let runs = CsvFile::read(&dir.join("runs.csv"))?;
    let sel = Selected::new(&runs, n_bins)?;
    let mut t1 = Vec::new();
    for m in [Method::Pietra, Method::Pi, Method::Vanilla, Method::Evora] {
        if let Some(r) = sel.row(m, m.name(), &sel.test_cols, false)? {
            t1.push(r);
        }
    }
    t1.extend(prior_rows(&dir.join("priors.csv"))?);
    let external = external_rows(dir)?;
    t1.extend(external.iter().cloned());
    let mut t2 = Vec::new();
    for (name, m) in [
        ("PP+UPI", Method::Pietra),
        ("UPI", Method::AblationUpi),
        ("PP", Method::AblationPp),
    ] {
        if let Some(r) = sel.row(m, name, &sel.test_cols, false)? {
            t2.push(r);
        }
    }
    if let (Some(pio), Some(ev)) = (
        sel.row(Method::Evora, "Phys-if-OOD", &sel.pio_cols, true)?,
        sel.row(Method::Evora, "EVORA", &sel.test_cols, false)?,
    ) {
        t2.push(pio);
        t2.push(ev);
    }
    t2.extend(external);
    write_table(dir, "table1", "Table 1: learning benchmark", &t1)?;
    write_table(dir, "table2", "Table 2: ablation w.r.t. EVORA", &t2)?;
    Ok((t1, t2))
}

/// `runs.csv` with each method's selected sweep point and the columns the tables read.
struct Selected<'a> {
    runs: &'a CsvFile,
    selected: BTreeMap<String, Vec<usize>>,
    n_bins: usize,
    test_cols: [usize; 3],
    sum_cols: [usize; 3],
    pio_cols: [usize; 3],
    psi_cols: [usize; 4],
}

impl<'a> Selected<'a> {
    fn new(runs: &'a CsvFile, n_bins: usize) -> Result<Selected<'a>> {
        let c = |n: &str| runs.col(n);
        Ok(Selected {
            test_cols: [c("test_overall")?, c("test_id")?, c("test_ood")?],
            sum_cols: [
                c("test_sum_overall")?,
                c("test_sum_id")?,
                c("test_sum_ood")?,
            ],
            pio_cols: [
                c("test_overall_phys_if_ood")?,
                c("test_id_phys_if_ood")?,
                c("test_ood_phys_if_ood")?,
            ],
            psi_cols: [
                c("test_psi1")?,
                c("test_psi2")?,
                c("test_psi3")?,
                c("test_psi4")?,
            ],
            selected: selected_points(runs)?,
            runs,
            n_bins,
        })
    }

    /// Mean and std over `rows` of column `col`.
    fn stats(&self, rows: &[usize], col: usize) -> Result<(f64, f64)> {
        let v = rows
            .iter()
            .map(|&i| self.runs.num(&self.runs.rows[i][col]))
            .collect::<Result<Vec<f64>>>()?;
        Ok(mean_std(&v))
    }

    /// Method `m`'s row named `name`, `cols` its (mean of 4) columns; `phys_if_ood` has no sum
    /// or per-parameter columns of its own, so its row leaves them NaN. None when the method
    /// was not trained.
    fn row(
        &self,
        m: Method,
        name: &str,
        cols: &[usize; 3],
        phys_if_ood: bool,
    ) -> Result<Option<TableRow>> {
        let Some(rows) = self.selected.get(m.name()) else {
            return Ok(None);
        };
        let mut out = TableRow {
            name: name.to_string(),
            mean: [(0.0, 0.0); 3],
            sum: [(f64::NAN, f64::NAN); 3],
            psi: [f64::NAN; 4],
            learned: None,
            external: false,
        };
        for (j, &col) in cols.iter().enumerate() {
            out.mean[j] = self.stats(rows, col)?;
            if !phys_if_ood {
                out.sum[j] = self.stats(rows, self.sum_cols[j])?;
            }
        }
        if !phys_if_ood {
            for (slot, &col) in out.psi.iter_mut().zip(&self.psi_cols) {
                *slot = self.stats(rows, col)?.0;
            }
        }
        if m.evidential() {
            let mut n_learned = 0;
            for &i in rows {
                if row_learned(self.runs, &self.runs.rows[i], self.n_bins)? == Some(true) {
                    n_learned += 1;
                }
            }
            out.learned = Some((n_learned, rows.len()));
        }
        Ok(Some(out))
    }
}

/// The priors' rows of Table 1 from `priors.csv` (no seeds: std 0).
fn prior_rows(pp: &Path) -> Result<Vec<TableRow>> {
    single_rows(pp, false)
}

/// The user models' rows from `external.csv` (none without the file: no `[[models]]`).
fn external_rows(dir: &Path) -> Result<Vec<TableRow>> {
    let p = dir.join(EXTERNAL_FILE);
    if !p.exists() {
        return Ok(Vec::new());
    }
    single_rows(&p, true)
}

/// Rows of one evaluation each (no seeds: std 0) from a file with `priors.csv`'s error columns.
fn single_rows(pp: &Path, external: bool) -> Result<Vec<TableRow>> {
    let priors = CsvFile::read(pp)?;
    let pc = |n: &str| priors.col(n);
    let (pm, mean_c, sum_c, psi_c) = (
        pc("method")?,
        [pc("overall")?, pc("id")?, pc("ood")?],
        [pc("overall_sum")?, pc("id_sum")?, pc("ood_sum")?],
        [pc("psi1")?, pc("psi2")?, pc("psi3")?, pc("psi4")?],
    );
    let mut out = Vec::new();
    for r in &priors.rows {
        let mut row = TableRow {
            name: r[pm].clone(),
            mean: [(0.0, 0.0); 3],
            sum: [(0.0, 0.0); 3],
            psi: [0.0; 4],
            learned: None,
            external,
        };
        for j in 0..3 {
            row.mean[j] = (priors.num(&r[mean_c[j]])?, 0.0);
            row.sum[j] = (priors.num(&r[sum_c[j]])?, 0.0);
        }
        for k in 0..4 {
            row.psi[k] = priors.num(&r[psi_c[k]])?;
        }
        out.push(row);
    }
    Ok(out)
}

/// The tables' rows as the lines `learn` prints.
pub(super) fn summary_lines(t1: &[TableRow], t2: &[TableRow]) -> String {
    let mut summary = String::new();
    for row in t1.iter().chain(t2.iter()) {
        let (name, r) = (&row.name, &row.mean);
        let learned = row
            .learned
            .map_or(String::new(), |(l, n)| format!("   learned {l}/{n}"));
        summary.push_str(&format!(
            "    {name:<14} overall {:.3} +- {:.3}   ID {:.3} +- {:.3}   OOD {:.3} +- {:.3}{learned}\n",
            r[0].0, r[0].1, r[1].0, r[1].1, r[2].0, r[2].1
        ));
    }
    summary
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_cells_round_as_the_csv_does() {
        // 0.13746 is "0.1375" in the CSV, which results.md shows as 0.138; rounding the exact
        // value would show 0.137.
        assert_eq!(md_pm((0.13746, 0.0), 3), "0.138 +- 0.000");
        assert_eq!(md_pm((0.5, 0.01), 2), "0.50 +- 0.01");
        assert_eq!(md_pm((f64::NAN, f64::NAN), 3), "-");
    }
}
