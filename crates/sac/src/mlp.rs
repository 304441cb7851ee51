//! Multilayer perceptrons with explicit forward and backward passes on `gemm`.

use crate::SimRng;
use crate::gemm::{Mat, matmul};
use crate::simd;

/// Layers this narrow (the heads: one Q value, the actor's means and log-stds) skip GEMM: their
/// forward is a dot product per output and their input gradient a sum of scaled weight rows.
const THIN: usize = 8;

/// Shape and place of one linear layer inside an [`Mlp`]'s flat parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinearShape {
    /// Input features.
    pub inputs: usize,
    /// Output features.
    pub outputs: usize,
    /// Offset of the weight (`outputs x inputs`, row-major, PyTorch's layout).
    pub weight: usize,
    /// Offset of the bias (`outputs`).
    pub bias: usize,
}

/// A multilayer perceptron: linear layers with ReLU between them and a linear output, `f32`,
/// batch-major (`batch x features`, row-major).
///
/// All parameters live in one flat vector (layer by layer: weight, then bias), so the optimizer,
/// Polyak averaging and checkpoints each run one loop over it. Layer `l` is named
/// `{name}.fc{l+1}` with tensors `weight` and `bias`.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    name: String,
    layers: Vec<LinearShape>,
    /// Every parameter, flat.
    pub params: Vec<f32>,
}

/// Activations and backward buffers of an [`Mlp`] for batches up to a capacity. Preallocated:
/// forward and backward allocate nothing.
#[derive(Debug, Clone)]
pub struct MlpWorkspace {
    capacity: usize,
    /// Output of each layer (post-ReLU for hidden layers).
    acts: Vec<Vec<f32>>,
    /// Gradient with respect to each layer's output.
    deltas: Vec<Vec<f32>>,
}

impl Mlp {
    /// An MLP with layer widths `sizes` (input first, output last), initialised as PyTorch's
    /// `nn.Linear`: weights and biases uniform in `+-1/sqrt(fan_in)`.
    pub fn new(name: &str, sizes: &[usize], rng: &mut SimRng) -> Self {
        assert!(sizes.len() >= 2, "an MLP needs an input and an output size");
        let mut layers = Vec::new();
        let mut offset = 0;
        for w in sizes.windows(2) {
            let (inputs, outputs) = (w[0], w[1]);
            layers.push(LinearShape {
                inputs,
                outputs,
                weight: offset,
                bias: offset + inputs * outputs,
            });
            offset += inputs * outputs + outputs;
        }
        let mut params = vec![0.0f32; offset];
        for l in &layers {
            let bound = 1.0 / (l.inputs as f64).sqrt();
            for p in &mut params[l.weight..l.bias + l.outputs] {
                *p = sacsim_envs::uniform(rng, -bound, bound) as f32;
            }
        }
        Mlp {
            name: name.to_string(),
            layers,
            params,
        }
    }

    /// Renames the network (its parameter names' prefix), e.g. for a target copy.
    pub fn rename(&mut self, name: &str) {
        self.name = name.to_string();
    }

    /// The network's name (the prefix of its parameter names).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The layers.
    pub fn layers(&self) -> &[LinearShape] {
        &self.layers
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.layers[0].inputs
    }

    /// Output width.
    pub fn outputs(&self) -> usize {
        self.layers[self.layers.len() - 1].outputs
    }

    /// Layer widths, input first.
    pub fn sizes(&self) -> Vec<usize> {
        std::iter::once(self.inputs())
            .chain(self.layers.iter().map(|l| l.outputs))
            .collect()
    }

    /// Named tensors: `(name, shape, offset, length)` in the flat vector.
    pub fn tensors(&self) -> Vec<(String, Vec<usize>, usize, usize)> {
        let mut out = Vec::new();
        for (i, l) in self.layers.iter().enumerate() {
            out.push((
                format!("{}.fc{}.weight", self.name, i + 1),
                vec![l.outputs, l.inputs],
                l.weight,
                l.inputs * l.outputs,
            ));
            out.push((
                format!("{}.fc{}.bias", self.name, i + 1),
                vec![l.outputs],
                l.bias,
                l.outputs,
            ));
        }
        out
    }

    /// A workspace for batches of up to `capacity` rows.
    pub fn workspace(&self, capacity: usize) -> MlpWorkspace {
        MlpWorkspace {
            capacity,
            acts: self
                .layers
                .iter()
                .map(|l| vec![0.0; capacity * l.outputs])
                .collect(),
            deltas: self
                .layers
                .iter()
                .map(|l| vec![0.0; capacity * l.outputs.max(l.inputs)])
                .collect(),
        }
    }

    /// Forward pass of `batch` rows of `x`; returns the output rows (`batch x outputs`).
    pub fn forward<'w>(&self, x: &[f32], batch: usize, ws: &'w mut MlpWorkspace) -> &'w [f32] {
        assert!(
            batch <= ws.capacity,
            "batch {batch} above workspace capacity"
        );
        assert_eq!(x.len(), batch * self.inputs(), "input size");
        let last = self.layers.len() - 1;
        for (i, l) in self.layers.iter().enumerate() {
            let (before, rest) = ws.acts.split_at_mut(i);
            let out = &mut rest[0][..batch * l.outputs];
            let input = if i == 0 {
                x
            } else {
                &before[i - 1][..batch * l.inputs]
            };
            let bias = &self.params[l.bias..l.bias + l.outputs];
            let w = &self.params[l.weight..l.weight + l.inputs * l.outputs];
            if l.outputs <= THIN {
                simd::thin_forward(out, input, w, bias, l.inputs);
                if i != last {
                    simd::relu(out);
                }
            } else {
                // The product, then bias and ReLU in one pass.
                matmul(
                    out,
                    Mat::rows(input, batch, l.inputs),
                    Mat::rows(w, l.outputs, l.inputs).t(),
                    false,
                );
                simd::bias_activation(out, bias, i != last);
            }
        }
        &ws.acts[last][..batch * self.outputs()]
    }

    /// The output of the last [`Mlp::forward`] on this workspace.
    pub fn output<'w>(&self, batch: usize, ws: &'w MlpWorkspace) -> &'w [f32] {
        &ws.acts[self.layers.len() - 1][..batch * self.outputs()]
    }

    /// Backward pass after [`Mlp::forward`] on the same `x` and workspace. `dout` is the loss
    /// gradient with respect to the output. Writes parameter gradients into `grads` (same layout
    /// as `params`, overwritten) if given, and the input gradient into `dx` if given.
    pub fn backward(
        &self,
        x: &[f32],
        batch: usize,
        ws: &mut MlpWorkspace,
        dout: &[f32],
        grads: Option<&mut [f32]>,
        dx: Option<&mut [f32]>,
    ) {
        let dx = dx.map(|dx| (dx, 0..self.inputs()));
        self.backward_impl(x, batch, ws, dout, grads, dx);
    }

    /// The input gradient's columns `cols` only (`dx` is `batch x cols.len()`), after
    /// [`Mlp::forward`] on the same `x` and workspace: parameters' gradients are not computed.
    pub fn input_gradient_columns(
        &self,
        x: &[f32],
        batch: usize,
        ws: &mut MlpWorkspace,
        dout: &[f32],
        cols: std::ops::Range<usize>,
        dx: &mut [f32],
    ) {
        assert!(cols.end <= self.inputs(), "input columns out of range");
        self.backward_impl(x, batch, ws, dout, None, Some((dx, cols)));
    }

    fn backward_impl(
        &self,
        x: &[f32],
        batch: usize,
        ws: &mut MlpWorkspace,
        dout: &[f32],
        mut grads: Option<&mut [f32]>,
        dx: Option<(&mut [f32], std::ops::Range<usize>)>,
    ) {
        let last = self.layers.len() - 1;
        assert_eq!(dout.len(), batch * self.outputs(), "output gradient size");
        ws.deltas[last][..dout.len()].copy_from_slice(dout);
        let need_dx = dx.is_some();
        let mut dx = dx;
        for i in (0..=last).rev() {
            let l = self.layers[i];
            let (lower, upper) = ws.deltas.split_at_mut(i);
            let delta = &upper[0][..batch * l.outputs];
            let input = if i == 0 {
                x
            } else {
                &ws.acts[i - 1][..batch * l.inputs]
            };
            if let Some(g) = grads.as_deref_mut() {
                let gw = &mut g[l.weight..l.weight + l.inputs * l.outputs];
                // dW = delta^T x
                matmul(
                    gw,
                    Mat::rows(delta, batch, l.outputs).t(),
                    Mat::rows(input, batch, l.inputs),
                    false,
                );
                simd::bias_grad(&mut g[l.bias..l.bias + l.outputs], delta);
            }
            if i == 0 && !need_dx {
                break;
            }
            let w = &self.params[l.weight..l.weight + l.inputs * l.outputs];
            let (target, cols): (&mut [f32], _) = match (i, dx.as_mut()) {
                (0, Some((dx, cols))) => (&mut **dx, cols.clone()),
                (0, None) => unreachable!("need_dx"),
                _ => (&mut lower[i - 1][..batch * l.inputs], 0..l.inputs),
            };
            let width = cols.len();
            let target = &mut target[..batch * width];
            // d input = delta W (its columns `cols`)
            if l.outputs <= THIN {
                simd::thin_input_gradient(target, delta, w, l.outputs, l.inputs, cols);
            } else {
                matmul(
                    target,
                    Mat::rows(delta, batch, l.outputs),
                    Mat {
                        data: &w[cols.start..],
                        rows: l.outputs,
                        cols: width,
                        rs: l.inputs,
                        cs: 1,
                    },
                    false,
                );
            }
            if i > 0 {
                // Through the ReLU of the layer below: zero where its output was clamped.
                simd::relu_mask(
                    &mut target[..batch * l.inputs],
                    &ws.acts[i - 1][..batch * l.inputs],
                );
            }
        }
    }

    /// Polyak averaging toward `source`: `self = tau * source + (1 - tau) * self`.
    pub fn polyak_from(&mut self, source: &Mlp, tau: f32) {
        simd::polyak(&mut self.params, &source.params, tau);
    }

    /// Whether every parameter is finite.
    pub fn is_finite(&self) -> bool {
        self.params.iter().all(|p| p.is_finite())
    }
}
