//! Reports: CSV tables, figures (plotters) and Rerun recordings. Everything written here goes
//! through [`crate::storage::write_atomic`].

mod dataset_report;
mod figures;
mod learning_report;
#[cfg(feature = "rerun")]
pub mod rerun;
mod table;

pub use dataset_report::{DatasetReport, SplitRow, write_dataset_report};
pub use figures::{error_vs_unevenness, unevenness_histogram};
pub use learning_report::{auroc, masked_error, write_learning_report};
pub use table::Table;
