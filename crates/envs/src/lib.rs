//! Environments with Gymnasium semantics, and batched vectorised stepping.
//!
//! - [`Env`]: Gymnasium's interface — seeded `reset`, `step` returning observation, reward,
//!   `terminated` and `truncated` (never a `done`), named reward terms, box spaces.
//! - [`Pendulum`]: exactly Gymnasium's `Pendulum-v1`.
//! - [`Reacher`]: the `Reacher-v5` task on a rapier two-link arm loaded from URDF.
//! - [`TimeLimit`]: episode truncation as a wrapper, applied by [`make_env`].
//! - [`VecEnv`]: N copies with contiguous batched buffers, same-step auto-reset that keeps the
//!   true final observation, stepped in parallel on a [`WorkerPool`].
//! - [`check_env`]: the conformance checker every environment passes.
//!
//! This crate knows nothing of learning. The design choice that matters most: every source of
//! randomness is a seeded generator owned by an environment copy, and copy `i` of a [`VecEnv`]
//! depends only on `i` and the base seed, so results are bit-identical for any thread count.
#![warn(missing_docs)]

mod check;
mod env;
pub mod golden;
mod pendulum;
mod pool;
mod reacher;
mod registry;
mod rng;
mod space;
mod vec_env;

pub use check::{CheckError, check_env};
pub use env::{Env, EnvError, EnvSnapshot, StepInfo, TimeLimit, Transition, validate_action};
pub use pendulum::*;
pub use pool::WorkerPool;
pub use reacher::*;
pub use registry::{EnvKind, EnvOptions, make_env, make_envs, make_vec_env};
pub use rng::{SimRng, derive_seed, rng_from_seed, uniform, uniform01};
pub use sacsim_sim::SoftLimit;
pub use space::BoxSpace;
pub use vec_env::{VecEnv, VecEnvSnapshot};
