//! `[[models]]`: traversability models a user brings as ONNX files (docs/byom.md), benchmarked
//! beside the built-in methods.

use serde::{Deserialize, Serialize};

use super::Check;
use crate::error::Result;

/// What a user model's ONNX graph outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// `pmf` `[N, 4, B]`: the prediction itself.
    Pmf,
    /// `pmf` `[N, 4, B]` and `log_evidence` `[N, 4]`: combined with the physics prior into a
    /// Dirichlet posterior exactly as PIETRA's is.
    Evidential,
}

impl ModelKind {
    /// The kind's name in the scenario and the tables.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Pmf => "pmf",
            ModelKind::Evidential => "evidential",
        }
    }
}

/// One `[[models]]` entry.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// The model's name in the tables and in `navigation.methods`.
    pub name: String,
    /// The ONNX file (relative to the scenario file).
    pub onnx: String,
    /// What the graph outputs.
    pub kind: ModelKind,
}

/// Suffix of the navigation method that plans with an evidential model and avoids the cells it
/// flags as OOD.
pub const AVOID_SUFFIX: &str = "+avoid";

/// The entry of `models` a navigation method plans with, and whether it avoids OOD cells
/// (`NAME+avoid`, evidential models only); None for any other name.
pub fn user_nav_method(models: &[ModelConfig], method: &str) -> Option<(usize, bool)> {
    let (base, avoid) = match method.strip_suffix(AVOID_SUFFIX) {
        Some(b) => (b, true),
        None => (method, false),
    };
    let i = models.iter().position(|m| m.name == base)?;
    (!avoid || models[i].kind == ModelKind::Evidential).then_some((i, avoid))
}

/// Names a user model may not take: the built-in methods', the navigation methods' and the
/// tables' other rows.
fn reserved(name: &str) -> bool {
    crate::method::Method::parse(name).is_some()
        || crate::method::NAV_METHODS.contains(&name)
        || OTHER_ROWS.contains(&name)
}

/// The tables' rows that are neither a method nor a navigation method.
const OTHER_ROWS: [&str; 2] = ["PP+UPI", "Phys-if-OOD"];

impl super::Scenario {
    /// The `[[models]]` checks (the files themselves are checked when a stage loads them).
    pub(super) fn validate_models(&self, c: &Check) -> Result<()> {
        let names: Vec<&str> = self.models.iter().map(|m| m.name.as_str()).collect();
        c.distinct("models.name", &names)?;
        for (i, m) in self.models.iter().enumerate() {
            let ok = !m.name.is_empty()
                && m.name.len() <= 40
                && m.name
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || "-_.".contains(ch));
            if !ok {
                return Err(c.err(
                    &format!("models[{i}].name"),
                    "must be 1 to 40 letters, digits, '-', '_' or '.'",
                ));
            }
            if reserved(&m.name) {
                return Err(c.err(
                    &format!("models[{i}].name"),
                    format!("\"{}\" is a built-in method's or row's name", m.name),
                ));
            }
            self.refuse_shared_stems(c, i)?;
            if m.onnx.trim().is_empty() {
                return Err(c.err(&format!("models[{i}].onnx"), "must name an .onnx file"));
            }
        }
        Ok(())
    }

    /// Refuses model `i` when one of its methods' file stems (its name, and `NAME+avoid` for an
    /// evidential model) equals, ignoring case, another method's or row's: the two would share
    /// trial, CVaR-map, log and recording files.
    fn refuse_shared_stems(&self, c: &Check, i: usize) -> Result<()> {
        use crate::method::file_stem;
        let mut others: Vec<String> = crate::method::Method::ALL
            .iter()
            .map(|m| m.name().to_string())
            .chain(crate::method::NAV_METHODS.iter().map(|s| s.to_string()))
            .chain(OTHER_ROWS.map(String::from))
            .collect();
        for j in (0..self.models.len()).filter(|j| *j != i) {
            others.extend(self.model_methods(j));
        }
        for mine in self.model_methods(i) {
            let stem = file_stem(&mine).to_lowercase();
            if let Some(o) = others.iter().find(|o| file_stem(o).to_lowercase() == stem) {
                return Err(c.err(
                    &format!("models[{i}].name"),
                    format!(
                        "\"{mine}\" would share its files with \"{o}\" (file names turn '+' and ' ' into '-' and may ignore case)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The navigation methods of model `i`: its name, and `NAME+avoid` for an evidential one.
    fn model_methods(&self, i: usize) -> Vec<String> {
        let m = &self.models[i];
        let mut v = vec![m.name.clone()];
        if m.kind == ModelKind::Evidential {
            v.push(format!("{}{AVOID_SUFFIX}", m.name));
        }
        v
    }

    /// The `[[models]]` entry a navigation method plans with, and whether it avoids OOD cells
    /// (`NAME+avoid`, evidential models only); None for any other name.
    pub fn user_nav_method(&self, method: &str) -> Option<(usize, bool)> {
        user_nav_method(&self.models, method)
    }

    /// Every navigation method this scenario knows, in the order of the trials and the
    /// summary: the built-in ones, then each user model (and, for an evidential one, the model
    /// with OOD avoidance).
    pub fn known_nav_methods(&self) -> Vec<String> {
        let mut v: Vec<String> = crate::method::NAV_METHODS
            .iter()
            .map(|s| s.to_string())
            .collect();
        for i in 0..self.models.len() {
            v.extend(self.model_methods(i));
        }
        v
    }
}
