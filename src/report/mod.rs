//! Reports: CSV tables, figures (plotters) and Rerun recordings. Everything written here goes
//! through [`crate::storage::write_atomic`].

mod dataset_report;
mod figures;
#[cfg(feature = "rerun")]
pub mod rerun;
mod table;

pub use dataset_report::{DatasetReport, SplitRow, write_dataset_report};
pub use figures::unevenness_histogram;
pub use table::Table;
