//! Soft Actor-Critic on hand-written MLPs, trained over vectorised environments.
//!
//! - [`Mlp`]: `f32` batch-major multilayer perceptrons with explicit forward and backward passes
//!   on the `gemm` crate, parameters in one flat vector and named like PyTorch's
//!   (`actor.fc1.weight`); [`Adam`] with PyTorch's semantics.
//! - [`Agent`]: twin-Q SAC with automatic temperature (Haarnoja et al. 2018b) or the original
//!   value-network variant (2018a), selected by [`Variant`].
//! - [`ReplayBuffer`]: flat preallocated columns, ring overwrite, uniform sampling.
//! - [`Trainer`]: the training loop over a [`sacsim_envs::VecEnv`], reporting through a
//!   [`Callback`] (the crate logs nothing), with atomic safetensors checkpoints and
//!   bit-identical resume.
//!
//! It depends on `sacsim-envs` only (never on rapier), and is tested on a toy environment.
//! The design choice that matters most: every random draw comes from generators owned by the
//! agent and the environment copies, and all parallel work is split into a fixed set of tasks
//! whose results do not depend on which thread runs them, so the same config and seed give
//! bit-identical weights for any thread count.
#![warn(missing_docs)]

mod adam;
mod agent;
mod checkpoint;
mod config;
mod error;
mod gemm;
pub mod losses;
mod mlp;
pub mod onnx;
pub mod phases;
pub mod policy;
mod replay;
mod run;
pub mod run_folder;
mod simd;
mod tensors;
mod trained;
mod trainer;

pub use adam::{Adam, AdamConfig};
pub use agent::{Agent, UpdateStats};
pub use checkpoint::{
    CheckpointInfo, Policy, find_checkpoint, latest_checkpoint, list_checkpoints,
    saved_env_fingerprint,
};
pub use config::{RunConfig, SacConfig, TargetEntropy, Variant, variant_override};
pub use error::SacError;
pub use gemm::{gemm_gflops, inside_gemm};
pub use mlp::{LinearShape, Mlp, MlpWorkspace};
pub use replay::{Batch, ReplayBuffer, Transition};
pub use run::{Run, RunEnd, RunHooks, RunStart};
pub use sacsim_envs::SimRng;
pub use trainer::{
    Actor, Callback, EnvFactory, EvalResult, LogRow, Trainer, evaluate_policy, evaluate_with,
    make_config_envs, scale_actions,
};
