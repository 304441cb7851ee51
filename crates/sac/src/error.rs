//! The trainer crate's error type.

use std::path::Path;

/// Errors of the trainer crate.
#[derive(Debug, thiserror::Error)]
pub enum SacError {
    /// A config key or value is bad.
    #[error("config '{key}': {message}")]
    Config {
        /// The key (or the file, for a file-level error).
        key: String,
        /// What was expected.
        message: String,
    },
    /// A transition holds NaN or an infinity (or has the wrong shape).
    #[error("rejected transition: {0}")]
    NonFiniteTransition(String),
    /// Training produced a non-finite loss or parameter.
    #[error("training diverged at update {update} (env step {step}): {quantity} is not finite")]
    Diverged {
        /// Env step.
        step: u64,
        /// Gradient update.
        update: u64,
        /// What went non-finite.
        quantity: String,
    },
    /// The environment refused something.
    #[error(transparent)]
    Env(#[from] sacsim_envs::EnvError),
    /// A run folder could not be created, read or written (the message names it).
    #[error("{0}")]
    RunFolder(String),
    /// A policy and an environment of different shapes met.
    #[error(
        "{policy}: the policy takes a {policy_obs}-d observation and gives a {policy_act}-d action, but env '{env}' has a {env_obs}-d observation and a {env_act}-d action (was the env's spec or robot file changed after training?)"
    )]
    ShapeMismatch {
        /// The checkpoint.
        policy: String,
        /// The env's id.
        env: String,
        /// The policy's observation dimension.
        policy_obs: usize,
        /// The policy's action dimension.
        policy_act: usize,
        /// The env's observation dimension.
        env_obs: usize,
        /// The env's action dimension.
        env_act: usize,
    },
    /// A checkpoint could not be written or read.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The file or folder.
        path: std::path::PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An exported policy could not be written.
    #[error("{path}: cannot write the exported policy: {message}")]
    Export {
        /// The file.
        path: std::path::PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl SacError {
    /// A [`SacError::Checkpoint`] about `path`.
    pub fn checkpoint(path: &Path, message: impl Into<String>) -> Self {
        SacError::Checkpoint {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}
