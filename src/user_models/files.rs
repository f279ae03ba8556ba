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

/// The largest ONNX file: a protobuf message holds at most 2 GiB.
pub const MAX_ONNX_BYTES: u64 = 2 << 30;

/// The bytes of model `i`'s ONNX file. Only a regular file is opened (a FIFO would block the
/// run for ever, a device such as `/dev/zero` never end), and no more than its size is read.
fn read_onnx(sc: &Scenario, i: usize) -> Result<Vec<u8>> {
    use std::io::Read;
    let cfg = &sc.models[i];
    let path = sc.resolve(&cfg.onnx);
    let what = format!("the ONNX file of models[{i}] \"{}\"", cfg.name);
    let fail = |e: std::io::Error| Error::bad_input(&path, format!("cannot read {what}: {e}"));
    let meta = std::fs::metadata(&path).map_err(fail)?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a folder"
        } else {
            "not a regular file"
        };
        return Err(Error::bad_input(&path, format!("{what} is {kind}")));
    }
    if meta.len() > MAX_ONNX_BYTES {
        return Err(Error::bad_input(
            &path,
            format!(
                "{what} has {} bytes, more than an ONNX file can hold (2 GiB)",
                meta.len()
            ),
        ));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(&path)
        .and_then(|f| f.take(meta.len() + 1).read_to_end(&mut bytes))
        .map_err(fail)?;
    if bytes.len() as u64 != meta.len() {
        return Err(Error::bad_input(
            &path,
            format!("{what} changed while it was read"),
        ));
    }
    Ok(bytes)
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
