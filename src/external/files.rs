//! Reading a scenario's `[[models]]` files.

use super::{FeatureShape, UserModel};
use crate::config::{ModelConfig, Scenario, fnv1a64};
use crate::error::{Error, Result};

/// A user model with what identifies it.
pub struct LoadedModel {
    /// Its `[[models]]` entry.
    pub cfg: ModelConfig,
    /// The model, checked and ready to run.
    pub model: UserModel,
    /// FNV-1a of the file's bytes: what the files made with it record.
    pub checksum: u64,
}

/// The bytes of model `i`'s ONNX file.
fn read_onnx(sc: &Scenario, i: usize) -> Result<Vec<u8>> {
    let cfg = &sc.models[i];
    let path = sc.resolve(&cfg.onnx);
    std::fs::read(&path).map_err(|e| {
        Error::bad_input(
            &path,
            format!(
                "cannot read the ONNX file of models[{i}] \"{}\": {e}",
                cfg.name
            ),
        )
    })
}

/// FNV-1a of model `i`'s ONNX file: what the files made with it (CVaR maps, trials) record.
pub fn onnx_checksum(sc: &Scenario, i: usize) -> Result<u64> {
    Ok(fnv1a64(&read_onnx(sc, i)?))
}

/// Reads and checks model `i` of `sc.models` for features of shape `s`.
pub fn load_user_model(sc: &Scenario, i: usize, s: FeatureShape) -> Result<LoadedModel> {
    let cfg = sc.models[i].clone();
    let path = sc.resolve(&cfg.onnx);
    let bytes = read_onnx(sc, i)?;
    let model = UserModel::from_bytes(&path, &bytes, cfg.kind, s)?;
    Ok(LoadedModel {
        cfg,
        model,
        checksum: fnv1a64(&bytes),
    })
}

/// Every `[[models]]` entry of `sc`, loaded and checked.
pub fn load_user_models(sc: &Scenario, s: FeatureShape) -> Result<Vec<LoadedModel>> {
    (0..sc.models.len())
        .map(|i| load_user_model(sc, i, s))
        .collect()
}
