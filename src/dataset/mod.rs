//! The dataset: samples extracted from the driving trials, their storage, the ID/OOD rule and
//! the statistics that `generate` prints and writes.

mod build;
mod calibration;
mod collect;
mod features;
mod import;
mod samples;
mod stats;
pub(crate) mod store;

pub use build::{
    GenerateSummary, Progress, STAGE as GENERATE_STAGE, Silent, generate, map_done, missing_maps,
    scenario_map,
};
pub use calibration::{
    Calibration, Rig, SlopeRow, StepRow, VegRow, command_speeds, run_calibration, slope_drives,
    step_drives, vegetation_drives,
};
pub use collect::{Collection, collect_trial, generated_map, trial_sinusoid};
pub use features::{
    FeatureLayout, N_CHANNELS, N_PRIOR_INPUTS, PriorInputs, extract_patch, prior_inputs,
};
pub use import::{import_dir, load_imported};
pub use samples::{MASK_ALL, Samples, episode_samples};
pub use stats::{TargetStats, percentile, target_stats};
pub use store::{
    DATASET_VERSION, Dataset, EpisodeRecord, calibration_path, load_map, samples_path,
};
