//! Model files: the network's parameters in visit order, its sizes, the training-split
//! normalisation statistics and the method, in one [`Container`] (kind `model`). Loading checks
//! every shape and refuses a corrupt or mismatched file.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::{Tensor, TensorData};
use std::path::Path;

use super::{EvidentialNet, NetConfig, device};
use crate::error::{Error, Result};
use crate::rng;
use crate::storage::{Container, Data};

struct Collect(Vec<(Vec<usize>, Vec<f32>)>);

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let t = param.val();
        let dims = t.dims().to_vec();
        self.0.push((dims, super::values(t)));
    }
}

struct Replace {
    values: std::vec::IntoIter<(Vec<usize>, Vec<f32>)>,
    error: Option<String>,
}

impl ModuleMapper for Replace {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let want = param.val().dims().to_vec();
        match self.values.next() {
            Some((dims, v)) if dims == want => {
                let dev = param.val().device();
                let t = Tensor::<D>::from_data(TensorData::new(v, dims), &dev);
                Param::from_tensor(t)
            }
            Some((dims, _)) => {
                self.error.get_or_insert(format!(
                    "parameter of shape {dims:?} where the network has {want:?}"
                ));
                param
            }
            None => {
                self.error
                    .get_or_insert("fewer parameters than the network has".into());
                param
            }
        }
    }
}

/// A network's parameters in visit order, each with its shape (what a model file stores).
pub fn parameters(net: &EvidentialNet) -> Vec<(Vec<usize>, Vec<f32>)> {
    let mut c = Collect(Vec::new());
    net.visit(&mut c);
    c.0
}

/// The network of sizes `cfg` with parameters `values` (visit order, each with its shape);
/// an error says what does not fit.
pub fn from_parameters(
    cfg: &NetConfig,
    values: Vec<(Vec<usize>, Vec<f32>)>,
) -> std::result::Result<EvidentialNet, String> {
    let n_stored = values.len();
    // The skeleton's random values are all replaced; its seed is irrelevant.
    let skeleton = EvidentialNet::new(
        cfg,
        &mut rng::stream(0, rng::Stage::Train, 0),
        &device(false),
    );
    let mut rep = Replace {
        values: values.into_iter(),
        error: None,
    };
    let net = skeleton.map(&mut rep);
    if let Some(e) = rep.error {
        return Err(e);
    }
    if rep.values.next().is_some() {
        return Err(format!("{n_stored} parameters, more than the network has"));
    }
    Ok(net)
}

/// Writes a model file.
pub fn save_model(
    path: &Path,
    net: &EvidentialNet,
    cfg: &NetConfig,
    meta: serde_json::Value,
    fingerprint: u64,
) -> Result<()> {
    let params = parameters(net);
    let meta = serde_json::json!({"net": cfg, "meta": meta, "shapes": params.iter().map(|(d, _)| d.clone()).collect::<Vec<_>>()});
    let mut cont = Container::new("model", fingerprint, meta);
    for (i, (_, v)) in params.into_iter().enumerate() {
        let n = v.len();
        cont.push(&format!("p{i:03}"), 1, n, Data::F32(v));
    }
    cont.write(path)
}

/// Reads a model file: the network, its sizes and the stored metadata.
pub fn load_model(
    path: &Path,
    fingerprint: Option<u64>,
) -> Result<(EvidentialNet, NetConfig, serde_json::Value)> {
    let c = Container::read(path, "model")?;
    if fingerprint.is_some_and(|f| f != c.fingerprint) {
        return Err(Error::bad_input(
            path,
            "model was trained on another dataset (fingerprint differs)",
        ));
    }
    let cfg: NetConfig = serde_json::from_value(c.meta["net"].clone())
        .map_err(|e| Error::bad_input(path, format!("corrupt model header: {e}")))?;
    let shapes: Vec<Vec<usize>> = serde_json::from_value(c.meta["shapes"].clone())
        .map_err(|e| Error::bad_input(path, format!("corrupt model header: {e}")))?;
    let mut values = Vec::with_capacity(shapes.len());
    for (i, dims) in shapes.into_iter().enumerate() {
        let n: usize = dims.iter().product();
        let v = c.f32s(&format!("p{i:03}"), Some(1), n, path)?;
        if v.iter().any(|x| !x.is_finite()) {
            return Err(Error::bad_input(
                path,
                format!("parameter {i} holds non-finite values"),
            ));
        }
        values.push((dims, v.to_vec()));
    }
    let net = from_parameters(&cfg, values).map_err(|e| {
        Error::bad_input(path, format!("does not fit the network it describes: {e}"))
    })?;
    Ok((net, cfg, c.meta["meta"].clone()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(hidden: usize) -> NetConfig {
        NetConfig {
            n_features: 10,
            encoder_hidden: vec![hidden],
            latent_dim: 4,
            decoder_hidden: 8,
            n_bins: 12,
            flow_layers: 2,
            scaler_hidden: 4,
            log_budget_offset: 0.0,
        }
    }

    #[test]
    fn round_trip_and_mismatched_file_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.bin");
        let net = EvidentialNet::new(
            &cfg(16),
            &mut rng::stream(3, rng::Stage::Train, 1),
            &device(false),
        );
        save_model(&p, &net, &cfg(16), serde_json::json!({"x": 1}), 7).unwrap();
        let (back, c, meta) = load_model(&p, Some(7)).unwrap();
        assert_eq!(c, cfg(16));
        assert_eq!(meta["x"], 1);
        let (mut a, mut b) = (Collect(Vec::new()), Collect(Vec::new()));
        net.visit(&mut a);
        back.visit(&mut b);
        assert_eq!(a.0, b.0, "weights differ after a round trip");
        assert!(
            load_model(&p, Some(8))
                .unwrap_err()
                .to_string()
                .contains("fingerprint")
        );
        // A well-formed file whose header describes another network.
        let mut c = Container::read(&p, "model").unwrap();
        c.meta["net"] = serde_json::to_value(cfg(32)).unwrap();
        c.write(&p).unwrap();
        let e = load_model(&p, None).unwrap_err().to_string();
        assert!(e.contains("does not fit"), "{e}");
    }
}
