//! One trained network as a unit: its parameters, an optional Polyak target, its Adam state,
//! gradient buffer and workspaces, saved to and loaded from a checkpoint together.

use crate::tensors::{TensorsIn, TensorsOut};
use crate::{Adam, AdamConfig, Mlp, MlpWorkspace, SacError, SimRng};

/// A network with what training it takes: the target copy (for critics and the value network),
/// the optimizer, the parameter gradient and the workspaces of one minibatch size.
#[derive(Debug)]
pub(crate) struct TrainedNet {
    pub net: Mlp,
    /// The slowly tracking copy (`{name}_target`), if this network has one.
    pub target: Option<Mlp>,
    pub adam: Adam,
    /// Gradient of the loss with respect to `net.params`, written by [`TrainedNet::backward`].
    pub grads: Vec<f32>,
    /// Workspace of the network's passes.
    pub ws: MlpWorkspace,
    /// Workspace of the target's passes (empty without a target).
    pub ws_target: MlpWorkspace,
    /// Whether the last optimizer step left every parameter finite.
    pub finite: bool,
}

impl TrainedNet {
    /// A network of layer widths `sizes` initialised from `rng`, with a target copy when
    /// `with_target`, for minibatches of up to `batch` rows.
    pub fn new(
        name: &str,
        sizes: &[usize],
        batch: usize,
        adam: AdamConfig,
        with_target: bool,
        rng: &mut SimRng,
    ) -> Self {
        let net = Mlp::new(name, sizes, rng);
        let target = with_target.then(|| {
            let mut t = net.clone();
            t.rename(&format!("{name}_target"));
            t
        });
        TrainedNet {
            adam: Adam::new(adam, net.params.len()),
            grads: vec![0.0; net.params.len()],
            ws: net.workspace(batch),
            ws_target: net.workspace(if with_target { batch } else { 0 }),
            finite: true,
            target,
            net,
        }
    }

    /// Forward pass of `batch` rows of `x` through the network.
    pub fn forward(&mut self, x: &[f32], batch: usize) -> &[f32] {
        self.net.forward(x, batch, &mut self.ws)
    }

    /// Forward pass of `batch` rows of `x` through the target.
    pub fn forward_target(&mut self, x: &[f32], batch: usize) -> &[f32] {
        let target = self.target.as_ref().expect("a network with a target");
        target.forward(x, batch, &mut self.ws_target)
    }

    /// Backward pass after [`TrainedNet::forward`] on the same `x`: the parameter gradient into
    /// `grads` and, if given, the input gradient into `dx`.
    pub fn backward(&mut self, x: &[f32], batch: usize, dout: &[f32], dx: Option<&mut [f32]>) {
        self.net
            .backward(x, batch, &mut self.ws, dout, Some(&mut self.grads), dx);
    }

    /// The input gradient's columns `cols` only, after [`TrainedNet::forward`] on the same
    /// `x`: parameters and their gradient are not touched.
    pub fn input_gradient(
        &mut self,
        x: &[f32],
        batch: usize,
        dout: &[f32],
        cols: std::ops::Range<usize>,
        dx: &mut [f32],
    ) {
        self.net
            .input_gradient_columns(x, batch, &mut self.ws, dout, cols, dx);
    }

    /// One Adam step on `grads`; returns (and remembers) whether every parameter is finite.
    pub fn step(&mut self) -> bool {
        self.finite = self.adam.step(&mut self.net.params, &self.grads);
        self.finite
    }

    /// Polyak averaging of the target toward the network.
    pub fn polyak(&mut self, tau: f32) {
        if let Some(t) = &mut self.target {
            t.polyak_from(&self.net, tau);
        }
    }

    /// The network, then its target if it has one.
    pub fn networks(&self) -> impl Iterator<Item = &Mlp> {
        std::iter::once(&self.net).chain(self.target.as_ref())
    }

    /// The name of the network or target with a non-finite parameter, if any.
    pub fn first_non_finite(&self) -> Option<&str> {
        self.networks().find(|n| !n.is_finite()).map(Mlp::name)
    }

    /// Adds the network and its target to the model file's tensors, and the Adam moments and
    /// step count to the optimizer's.
    pub fn save(&self, out: &mut TensorsOut) {
        out.network(&self.net);
        if let Some(t) = &self.target {
            out.network(t);
        }
        out.optimizer(&self.net, &self.adam);
    }

    /// Reads back what [`TrainedNet::save`] wrote.
    pub fn load(&mut self, input: &TensorsIn) -> Result<(), SacError> {
        input.network(&mut self.net)?;
        if let Some(t) = &mut self.target {
            input.network(t)?;
        }
        input.optimizer(&self.net, &mut self.adam)
    }
}
