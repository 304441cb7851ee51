//! Environments with Gymnasium semantics, and batched vectorised stepping.
//!
//! - [`Env`]: Gymnasium's interface — seeded `reset`, `step` returning observation, reward,
//!   `terminated` and `truncated` (never a `done`), named reward terms, box spaces.
//! - [`Pendulum`]: exactly Gymnasium's `Pendulum-v1`.
//! - [`Reacher`]: the `Reacher-v5` task on a two-link arm loaded from URDF, on the chain engine
//!   (MuJoCo's dynamics) by default or on rapier.
//! - [`Reach`]: reach a goal with any URDF arm, defined by an env spec file ([`parse_spec`]).
//! - The registry ([`register`], [`make`], [`spec`], [`EnvConfig`]): every environment by id,
//!   with spaces, episode length, thresholds, hyperparameter preset and constructor.
//! - [`TimeLimit`]: episode truncation as a wrapper, applied by [`make_env`].
//! - [`VecEnv`]: N copies with contiguous batched buffers, same-step auto-reset that keeps the
//!   true final observation, stepped in parallel on a [`WorkerPool`].
//! - [`check_env`]: the conformance checker every environment passes.
//!
//! This crate knows nothing of learning. The design choice that matters most: every source of
//! randomness is a seeded generator owned by an environment copy, and copy `i` of a [`VecEnv`]
//! depends only on `i` and the base seed, so results are bit-identical for any thread count.
#![warn(missing_docs)]

mod arm;
mod check;
mod env;
pub mod golden;
mod pendulum;
mod pool;
mod push;
mod pusher;
mod reach;
mod reacher;
mod record;
mod registry;
mod rng;
mod space;
mod vec_env;

pub use arm::{Arm, ArmControl};
pub use check::{CheckError, check_env};
pub use env::{
    Env, EnvError, EnvSnapshot, Marker, MarkerShape, Scene, StepInfo, TimeLimit, Transition,
    validate_action,
};
pub use pendulum::*;
pub use pool::{MAX_THREADS, WorkerPool};
pub use push::{PUSH_POSE_MARGIN, PushSpec};
pub use pusher::*;
pub use reach::{
    ControlKind, REACH_DEFAULT_SUCCESS_THRESHOLD, Reach, ReachSpec, embedded_asset,
    embedded_env_files, load_spec_file, load_spec_text, parse_spec,
};
pub use reacher::*;
pub use record::{
    EnvRecord, RAPIER_INERTIA_KEY, RecordedFile, SOFT_CAPSULE_CYLINDER, SOFT_CAPSULE_CYLINDER_KEY,
    SourceFile, fnv1a64,
};
pub use registry::{
    EnvConfig, EnvConstructor, EnvEntry, EnvParams, EnvSpec, ParamReader, Registration, lookup,
    make, make_vec, register, registered_ids, registrations, spec,
};
pub use rng::{SimRng, derive_seed, rng_from_seed, uniform, uniform01};
pub use sacsim_sim::{Engine, EngineKind, SoftLimit};
pub use space::BoxSpace;
pub use vec_env::{VecEnv, VecEnvSnapshot};
