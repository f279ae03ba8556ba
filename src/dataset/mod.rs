//! The dataset: samples extracted from the driving trials, their storage, the ID/OOD rule and
//! the statistics that `generate` prints and writes.

mod build;
mod features;
mod import;
mod samples;
mod stats;
pub(crate) mod store;

pub use build::{
    GenerateSummary, Progress, STAGE as GENERATE_STAGE, ShardSummary, Silent, generate,
    generate_shard, map_done, missing_maps,
};
pub use features::{
    FeatureLayout, N_CHANNELS, N_PRIOR_INPUTS, PriorInputs, extract_patch, prior_inputs,
};
pub use import::{import_dir, load_imported};
pub use samples::{MASK_ALL, Samples, episode_samples};
pub use stats::{TargetStats, percentile, target_stats};
pub use store::{DATASET_VERSION, Dataset, EpisodeRecord, load_map};
