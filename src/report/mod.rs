//! Reports: CSV tables, figures (plotters) and Rerun recordings. Everything written here goes
//! through [`crate::storage::write_atomic`].

mod arena_figure;
pub mod arena_report;
mod claims;
mod dataset_report;
mod figures;
mod learning_report;
mod nav_diagnostics;
mod navigation_report;
pub mod paired;
pub mod prior_report;
#[cfg(feature = "rerun")]
pub mod rerun;
pub mod results_page;
pub mod schema;
mod table;
mod tables;
pub mod validate;
pub mod verti_bench_report;

/// The two prior rows of the learning tables: one deterministic model each, no seeds.
const PRIOR_ROWS: [&str; 2] = ["Physics prior", "Uniform prior"];

pub use dataset_report::{
    DatasetReport, SplitRow, unevenness_figure_from_csv, write_dataset_report,
};
pub use figures::{
    NavSeries, Panel, draw_navigation, draw_panels, draw_unevenness, error_vs_unevenness,
    unevenness_hist,
};
pub use learning_report::{
    auroc, binned_figure_from_csv, evidence_from_csv, masked_error, write_learning_report,
};
pub use navigation_report::{FAILURES, summary_from_csv, write_navigation_report};
pub use table::Table;
pub use tables::{TableRow, tables_from_csv};
