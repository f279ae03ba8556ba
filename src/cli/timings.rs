//! The clock's side of a run: `timings.csv` (wall time per stage and phase, peak memory, the
//! budget's estimate) and the machine a run ran on. The library never reads the clock.

use std::path::Path;

use crate::budget::Need;
use crate::error::Result;
use crate::report::{self, Table};

/// Replaces the rows of `stage` in `<out>/timings.csv`, keeping the other stages' rows. The
/// `total` row also carries the process's peak resident memory so far (`peak_rss_mb`, Linux's
/// VmHWM; `nan` elsewhere) and the stage's budget estimate at the thread count in use
/// (`estimated_mb`, see `budget`), so every run measures the estimate.
pub(super) fn write_timings(
    out: &Path,
    stage: &str,
    rows: &[(&str, f64, String)],
    estimate: Need,
) -> Result<()> {
    let path = out.join("timings.csv");
    let header = [
        "stage",
        "what",
        "wall_s",
        "note",
        "peak_rss_mb",
        "estimated_mb",
    ];
    let mut t = Table::new(&header);
    if let Ok(mut r) = csv::Reader::from_path(&path) {
        for rec in r.records().flatten() {
            if (rec.len() == 4 || rec.len() == header.len()) && &rec[0] != stage {
                let mut row: Vec<String> = rec.iter().map(|s| s.to_string()).collect();
                row.resize(header.len(), String::new());
                t.row(row);
            }
        }
    }
    let mb = |b: f64| format!("{:.1}", b / 1e6);
    for (what, s, note) in rows {
        let (peak, est) = match *what {
            "total" => (mb(peak_rss_bytes()), mb(estimate.memory)),
            _ => (String::new(), String::new()),
        };
        t.row(vec![
            stage.to_string(),
            what.to_string(),
            format!("{s:.3}"),
            note.clone(),
            peak,
            est,
        ]);
    }
    t.write(&path)
}

/// This process's peak resident memory so far (Linux: VmHWM of /proc/self/status), NaN where
/// the system does not say.
fn peak_rss_bytes() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
            let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kb * 1024.0)
        })
        .unwrap_or(f64::NAN)
}

/// The machine a run ran on, for `results.md`: the CPU model (Linux's /proc/cpuinfo) and the
/// logical CPUs.
pub(super) fn machine() -> report::results_page::Machine {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "an unknown CPU".into());
    report::results_page::Machine {
        cpu,
        cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
    }
}
