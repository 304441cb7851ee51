//! The tensor format of checkpoints and exported policies: named little-endian f32 tensors in
//! safetensors files, each network's parameters under PyTorch's names, and its Adam moments as
//! PyTorch's `exp_avg` and `exp_avg_sq`.

use std::collections::BTreeMap;
use std::path::Path;

use safetensors::{Dtype, SafeTensors, tensor::TensorView};

use crate::{Adam, Mlp, SacError};

fn err(path: &Path, message: impl Into<String>) -> SacError {
    SacError::checkpoint(path, message)
}

pub(crate) fn le_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

pub(crate) fn serialize_tensors(
    tensors: &[(String, Vec<usize>, Vec<u8>)],
    path: &Path,
) -> Result<Vec<u8>, SacError> {
    let views: Vec<(String, TensorView)> = tensors
        .iter()
        .map(|(n, shape, data)| {
            TensorView::new(Dtype::F32, shape.clone(), data)
                .map(|v| (n.clone(), v))
                .map_err(|e| err(path, e.to_string()))
        })
        .collect::<Result<_, _>>()?;
    safetensors::serialize(views, None).map_err(|e| err(path, e.to_string()))
}

fn network_tensors(net: &Mlp, values: &[f32], suffix: &str) -> Vec<(String, Vec<usize>, Vec<u8>)> {
    net.tensors()
        .into_iter()
        .map(|(name, shape, off, len)| {
            (
                format!("{name}{suffix}"),
                shape,
                le_bytes(&values[off..off + len]),
            )
        })
        .collect()
}

/// Copies tensor `name` of `shape` into `out`.
pub(crate) fn load_tensor(
    st: &SafeTensors,
    path: &Path,
    name: &str,
    shape: &[usize],
    out: &mut [f32],
) -> Result<(), SacError> {
    let t = st
        .tensor(name)
        .map_err(|_| err(path, format!("has no tensor '{name}'")))?;
    if t.dtype() != Dtype::F32 || t.shape() != shape {
        return Err(err(
            path,
            format!(
                "tensor '{name}' is {:?} {:?}: expected F32 {shape:?} (a checkpoint of another environment or network size?)",
                t.dtype(),
                t.shape()
            ),
        ));
    }
    for (o, c) in out.iter_mut().zip(t.data().chunks_exact(4)) {
        *o = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
    }
    Ok(())
}

pub(crate) fn load_network(
    st: &SafeTensors,
    path: &Path,
    net: &mut Mlp,
    values_of: impl Fn(&mut Mlp) -> &mut Vec<f32>,
    suffix: &str,
) -> Result<(), SacError> {
    let tensors = net.tensors();
    let values = values_of(net);
    for (name, shape, off, len) in tensors {
        load_tensor(
            st,
            path,
            &format!("{name}{suffix}"),
            &shape,
            &mut values[off..off + len],
        )?;
    }
    Ok(())
}

/// Tensors on their way into a checkpoint: the model file's, the optimizer file's, and each
/// optimizer's step count (kept in `state.json`).
#[derive(Debug, Default)]
pub(crate) struct TensorsOut {
    pub(crate) model: Vec<(String, Vec<usize>, Vec<u8>)>,
    pub(crate) optim: Vec<(String, Vec<usize>, Vec<u8>)>,
    pub(crate) adam_steps: BTreeMap<String, u64>,
}

impl TensorsOut {
    /// A network's parameters, by their names.
    pub fn network(&mut self, net: &Mlp) {
        self.model.extend(network_tensors(net, &net.params, ""));
    }

    /// A network's Adam moments (PyTorch's `exp_avg` and `exp_avg_sq`) and step count.
    pub fn optimizer(&mut self, net: &Mlp, adam: &Adam) {
        self.optim.extend(network_tensors(net, &adam.m, ".exp_avg"));
        self.optim
            .extend(network_tensors(net, &adam.v, ".exp_avg_sq"));
        self.adam_steps.insert(net.name().to_string(), adam.t);
    }

    /// A scalar parameter of the model file.
    pub fn scalar(&mut self, name: &str, value: f32) {
        self.model
            .push((name.to_string(), vec![1], le_bytes(&[value])));
    }
}

/// A checkpoint's tensors being read back (each file checked against its digest first).
pub(crate) struct TensorsIn<'a> {
    pub(crate) model: SafeTensors<'a>,
    pub(crate) model_path: &'a Path,
    pub(crate) optim: SafeTensors<'a>,
    pub(crate) optim_path: &'a Path,
    pub(crate) adam_steps: &'a BTreeMap<String, u64>,
}

impl TensorsIn<'_> {
    /// Reads a network's parameters.
    pub fn network(&self, net: &mut Mlp) -> Result<(), SacError> {
        load_network(&self.model, self.model_path, net, |n| &mut n.params, "")
    }

    /// Reads a network's Adam moments and step count.
    pub fn optimizer(&self, net: &Mlp, adam: &mut Adam) -> Result<(), SacError> {
        let t = self.adam_steps.get(net.name()).copied().unwrap_or(0);
        load_adam(&self.optim, self.optim_path, net, adam, t)
    }

    /// Reads a scalar parameter of the model file.
    pub fn scalar(&self, name: &str) -> Result<f32, SacError> {
        let mut v = [0.0f32];
        load_tensor(&self.model, self.model_path, name, &[1], &mut v)?;
        Ok(v[0])
    }
}

fn load_adam(
    st: &SafeTensors,
    path: &Path,
    net: &Mlp,
    adam: &mut Adam,
    t: u64,
) -> Result<(), SacError> {
    for (name, shape, off, len) in net.tensors() {
        load_tensor(
            st,
            path,
            &format!("{name}.exp_avg"),
            &shape,
            &mut adam.m[off..off + len],
        )?;
        load_tensor(
            st,
            path,
            &format!("{name}.exp_avg_sq"),
            &shape,
            &mut adam.v[off..off + len],
        )?;
    }
    adam.t = t;
    Ok(())
}
