//! The built-in environments by name, and their constructors.

use crate::{
    Env, EnvError, PENDULUM_MAX_EPISODE_STEPS, Pendulum, REACHER_MAX_EPISODE_STEPS, Reacher,
    ReacherOptions, TimeLimit, VecEnv,
};

/// The environments sacsim provides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EnvKind {
    /// [`Pendulum`].
    Pendulum,
    /// [`Reacher`].
    Reacher,
}

impl EnvKind {
    /// Every kind.
    pub const ALL: [EnvKind; 2] = [EnvKind::Pendulum, EnvKind::Reacher];

    /// The name used on the command line and in configs.
    pub fn name(self) -> &'static str {
        match self {
            EnvKind::Pendulum => "pendulum",
            EnvKind::Reacher => "reacher",
        }
    }

    /// The episode length its time limit enforces.
    pub fn max_episode_steps(self) -> usize {
        match self {
            EnvKind::Pendulum => PENDULUM_MAX_EPISODE_STEPS,
            EnvKind::Reacher => REACHER_MAX_EPISODE_STEPS,
        }
    }
}

impl std::str::FromStr for EnvKind {
    type Err = EnvError;
    fn from_str(s: &str) -> Result<Self, EnvError> {
        match s.to_ascii_lowercase().as_str() {
            "pendulum" | "pendulum-v1" => Ok(EnvKind::Pendulum),
            "reacher" | "reacher-v5" => Ok(EnvKind::Reacher),
            _ => Err(EnvError::UnknownEnv(s.to_string())),
        }
    }
}

impl std::fmt::Display for EnvKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Options of the environments that have any.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EnvOptions {
    /// Reacher's physics options.
    pub reacher: ReacherOptions,
}

/// Makes an environment by kind, wrapped in its [`TimeLimit`].
pub fn make_env(kind: EnvKind, options: &EnvOptions) -> Result<Box<dyn Env>, EnvError> {
    Ok(match kind {
        EnvKind::Pendulum => Box::new(TimeLimit::new(Pendulum::new(), PENDULUM_MAX_EPISODE_STEPS)),
        EnvKind::Reacher => Box::new(TimeLimit::new(
            Reacher::new(options.reacher)?,
            REACHER_MAX_EPISODE_STEPS,
        )),
    })
}

/// `num_envs` time-limited copies of an environment.
pub fn make_envs(
    kind: EnvKind,
    options: &EnvOptions,
    num_envs: usize,
) -> Result<Vec<Box<dyn Env>>, EnvError> {
    (0..num_envs).map(|_| make_env(kind, options)).collect()
}

/// Makes a [`VecEnv`] of `num_envs` time-limited copies stepped on `threads` threads.
pub fn make_vec_env(
    kind: EnvKind,
    options: &EnvOptions,
    num_envs: usize,
    threads: usize,
) -> Result<VecEnv, EnvError> {
    VecEnv::new(make_envs(kind, options, num_envs)?, threads)
}
