//! The columns of the CSVs `pietra report` reads back, declared once: each writer heads its
//! file with these names ([`names`]) and the checker (`validate`) checks every column by its
//! kind against the scenario; a new column is added here. The files whose checks are their own
//! (`priors.csv`, `binned.csv`, `prior_fit.csv`, the arena's calibration files) keep their one
//! column list beside their writer, which the checker pairs with its checks array by array.

/// What a column holds, before the scenario gives the ranges.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Col {
    /// Free text.
    Text,
    /// One of the scenario's learning methods.
    LearnMethod,
    /// One of the scenario's navigation methods.
    NavMethod,
    /// One of the scenario's risk levels.
    Alpha,
    /// A map of the scenario (index).
    Map,
    /// A start-goal pair of a navigation map (index).
    Pair,
    /// An arena trial (index, numbered over the test arenas and their pairs).
    ArenaTrial,
    /// A training seed (index).
    Seed,
    /// A training schedule's name (`method::Schedule`).
    Schedule,
    /// An epoch count, at most the scenario's cap.
    Epochs,
    /// 0 or 1.
    Flag,
    /// An ending of a navigation trial (`sim::EndReason`).
    End,
    /// An ending of an arena trial (the paper's).
    ArenaEnd,
    /// The arena route taken.
    Route,
    /// A trial's time to goal: finite for a success (at most the time limit), `nan` otherwise.
    TimeToGoal,
    /// A simulated duration (seconds, at most the time limit).
    Duration,
    /// A whole non-negative number.
    Count,
    /// A non-negative finite length, error or count-like value.
    NonNegative,
    /// A positive finite value.
    Positive,
    /// Any finite number (coordinates).
    Finite,
    /// An attitude in degrees, `[0, 360]`.
    Degrees,
    /// A share, `[0, 1]`.
    Fraction,
    /// A bush height of the scenario's arena range.
    BushHeight,
    /// A non-negative value or `nan` (a split without samples).
    NonNegativeOrNan,
    /// A probability or `nan` (a split without samples).
    FractionOrNan,
    /// An evidence statistic: finite for the evidential methods, `nan` allowed only where the
    /// column is documented as NaN (the plain networks, or a split without samples).
    Evidence,
    /// An epoch count of the evidence phases (whole, finite).
    EvidenceEpochs,
    /// Any finite number or `nan` (a quantity the row does not have).
    FiniteOrNan,
}

/// `navigation/trials.csv`.
pub const TRIALS: [(&str, Col); 32] = [
    ("method", Col::NavMethod),
    ("alpha", Col::Alpha),
    ("map", Col::Map),
    ("pair", Col::Pair),
    ("success", Col::Flag),
    ("end", Col::End),
    ("time_to_goal_s", Col::TimeToGoal),
    ("duration_s", Col::Duration),
    ("path_length_m", Col::NonNegative),
    ("max_roll_deg", Col::Degrees),
    ("max_pitch_deg", Col::Degrees),
    ("final_distance_m", Col::NonNegative),
    ("ood_fraction", Col::Fraction),
    ("start_x_m", Col::Finite),
    ("start_y_m", Col::Finite),
    ("goal_x_m", Col::Finite),
    ("goal_y_m", Col::Finite),
    ("model", Col::Text),
    ("stuck_cause", Col::Text),
    ("stuck_body_contact", Col::FractionOrNan),
    ("stuck_wheel_spin_mps", Col::NonNegativeOrNan),
    ("stuck_wheels_touching", Col::NonNegativeOrNan),
    ("stuck_unevenness_m", Col::NonNegativeOrNan),
    ("stuck_slope_deg", Col::NonNegativeOrNan),
    ("stuck_face_deg", Col::FiniteOrNan),
    ("stuck_vegetation_m", Col::NonNegativeOrNan),
    ("stuck_since_s", Col::NonNegativeOrNan),
    ("weight_psi1_mean", Col::FractionOrNan),
    ("weight_psi2_mean", Col::FractionOrNan),
    ("weight_psi3_mean", Col::FractionOrNan),
    ("weight_psi4_mean", Col::FractionOrNan),
    ("frac_cvar_off_prior", Col::FractionOrNan),
];

/// `arena/trials.csv`.
pub const ARENA_TRIALS: [(&str, Col); 15] = [
    ("method", Col::NavMethod),
    ("trial", Col::ArenaTrial),
    ("map", Col::Map),
    ("bush_height_m", Col::BushHeight),
    ("bush_cover", Col::Fraction),
    ("success", Col::Flag),
    ("end", Col::ArenaEnd),
    ("time_to_goal_s", Col::TimeToGoal),
    ("path_length_m", Col::NonNegative),
    ("route", Col::Route),
    ("max_roll_deg", Col::Degrees),
    ("max_pitch_deg", Col::Degrees),
    ("final_distance_m", Col::NonNegative),
    ("ood_fraction", Col::Fraction),
    ("stuck_cause", Col::Text),
];

/// `learning/runs.csv`: the sweep point, the errors, the evidence statistics (in
/// `learn::EvidenceStats::KEYS` order), then the point's schedule.
pub const RUNS: [(&str, Col); 32] = [
    ("method", Col::LearnMethod),
    ("lr", Col::Positive),
    ("kappa", Col::NonNegative),
    ("w_ent", Col::NonNegative),
    ("seed", Col::Seed),
    ("epochs", Col::Epochs),
    ("val_error", Col::NonNegative),
    ("test_overall", Col::NonNegativeOrNan),
    ("test_id", Col::NonNegativeOrNan),
    ("test_ood", Col::NonNegativeOrNan),
    ("test_psi1", Col::NonNegativeOrNan),
    ("test_psi2", Col::NonNegativeOrNan),
    ("test_psi3", Col::NonNegativeOrNan),
    ("test_psi4", Col::NonNegativeOrNan),
    ("auroc_id_vs_ood", Col::FractionOrNan),
    ("test_overall_phys_if_ood", Col::NonNegativeOrNan),
    ("test_id_phys_if_ood", Col::NonNegativeOrNan),
    ("test_ood_phys_if_ood", Col::NonNegativeOrNan),
    ("test_sum_overall", Col::NonNegativeOrNan),
    ("test_sum_id", Col::NonNegativeOrNan),
    ("test_sum_ood", Col::NonNegativeOrNan),
    ("train_log_n_median", Col::Evidence),
    ("val_id_log_n_median", Col::Evidence),
    ("test_id_log_n_median", Col::Evidence),
    ("test_ood_log_n_median", Col::Evidence),
    ("warmup_epochs", Col::EvidenceEpochs),
    ("warmup_log_n_median", Col::Evidence),
    ("log_budget_offset", Col::Evidence),
    ("finetune_epochs", Col::EvidenceEpochs),
    ("head_val_error", Col::Evidence),
    ("prior_val_error", Col::Evidence),
    ("schedule", Col::Schedule),
];

/// The evidence columns of `runs.csv` that are NaN for a plain network (no flow, or no prior
/// to compare with); every other evidence column is finite for every method. The test-split
/// medians are NaN too where the split has no ID (or no OOD) sample.
pub const NAN_FOR_PLAIN: [&str; 6] = [
    "train_log_n_median",
    "val_id_log_n_median",
    "test_id_log_n_median",
    "test_ood_log_n_median",
    "warmup_log_n_median",
    "prior_val_error",
];

/// `dataset/summary.csv`.
pub const DATASET_SUMMARY: [(&str, Col); 10] = [
    ("split", Col::Text),
    ("n_maps", Col::Count),
    ("n_episodes", Col::Count),
    ("n_samples", Col::Count),
    ("n_id", Col::Count),
    ("n_ood", Col::Count),
    ("ood_fraction", Col::FractionOrNan),
    ("tau_unevenness_m", Col::NonNegative),
    ("unevenness_p50_m", Col::NonNegativeOrNan),
    ("unevenness_p95_m", Col::NonNegativeOrNan),
];

/// `dataset/unevenness_hist.csv`.
pub const UNEVENNESS_HIST: [(&str, Col); 6] = [
    ("split", Col::Text),
    ("n_samples", Col::Count),
    ("bin", Col::Count),
    ("u_lo_m", Col::NonNegative),
    ("u_hi_m", Col::NonNegative),
    ("density", Col::NonNegative),
];

/// The column names of a schema, in order (a writer's header).
pub fn names<const N: usize>(schema: &[(&'static str, Col); N]) -> [&'static str; N] {
    schema.map(|(n, _)| n)
}

/// The user models' table file in `learning/`.
pub const EXTERNAL_FILE: &str = "external.csv";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_runs_schema_ends_with_the_evidence_keys_and_the_schedule_and_names_the_plain_nans() {
        let n = RUNS.len();
        let evidence: Vec<&str> = RUNS[n - 11..n - 1].iter().map(|(n, _)| *n).collect();
        assert_eq!(evidence, crate::learn::EvidenceStats::KEYS);
        assert_eq!(RUNS[n - 1].0, "schedule");
        for c in NAN_FOR_PLAIN {
            assert!(evidence.contains(&c), "{c}");
        }
    }
}
