//! The `Env` trait (Gymnasium semantics), its step result, snapshots and the `TimeLimit` wrapper.

use crate::BoxSpace;

/// What an environment call rejected. The environment is left exactly as it was.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The action has the wrong number of values.
    #[error("action has {got} values: expected {expected}")]
    ActionLength {
        /// Expected dimension.
        expected: usize,
        /// Given dimension.
        got: usize,
    },
    /// The action holds NaN or an infinity.
    #[error("action[{index}] is {value}: expected a finite number")]
    ActionNotFinite {
        /// Index of the bad value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A state given to `set_state` has the wrong shape or values.
    #[error("state: {0}")]
    BadState(String),
    /// No environment of that id.
    #[error("unknown environment '{id}': expected one of {known}")]
    UnknownEnv {
        /// The id asked for.
        id: String,
        /// The registered ids, comma-separated.
        known: String,
    },
    /// A bad environment spec file or parameter: the file (or env id), the key, what was wrong.
    #[error("{source_name}: {key}: {message}")]
    BadSpec {
        /// The spec file or env id.
        source_name: String,
        /// The key (dotted for nested tables).
        key: String,
        /// What was expected.
        message: String,
    },
    /// Bad environment options.
    #[error("{0}")]
    BadOption(String),
}

/// What one step reports besides the observation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    /// The reward of this step (the sum of the reward terms).
    pub reward: f64,
    /// The episode ended in a terminal state: do not bootstrap past it.
    pub terminated: bool,
    /// The episode was cut off (time limit): bootstrap from the final observation.
    pub truncated: bool,
    /// Gymnasium-Robotics' `is_success`: the task's goal is met in this state (`None` for tasks
    /// without a success criterion).
    pub success: Option<bool>,
}

/// What an environment shows of itself, for rendering: its robot (links and poses come from
/// the simulation and its URDF) and the markers its task declares.
#[derive(Debug, Clone)]
pub struct Scene<'a> {
    /// The simulated robot, if the environment has one.
    pub robot: Option<&'a sacsim_sim::Simulation>,
    /// Task markers (goal, end effector, ...), in world coordinates (m, Z-up).
    pub markers: Vec<Marker>,
    /// Task quantities worth plotting beside the reward (e.g. `distance`), by name.
    pub series: Vec<(&'static str, f64)>,
}

/// A marker a task declares for rendering.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Entity name (`goal`, `end_effector`, ...).
    pub name: &'static str,
    /// Where and what.
    pub shape: MarkerShape,
    /// Radius of the point or line (m).
    pub radius: f32,
    /// Colour.
    pub rgba: [f32; 4],
    /// Draw the path it takes during an episode as well.
    pub trail: bool,
}

/// A marker's geometry.
#[derive(Debug, Clone, PartialEq)]
pub enum MarkerShape {
    /// A point.
    Point([f64; 3]),
    /// A line segment.
    Segment([f64; 3], [f64; 3]),
    /// Any number of points, none included (contact points while bodies touch).
    Points(Vec<[f64; 3]>),
}

/// Everything needed to put an environment back exactly where it was: its physical state, its
/// generator, and the steps taken in the current episode.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnvSnapshot {
    /// The environment's own state vector (its meaning is the environment's).
    pub state: Vec<f64>,
    /// The generator.
    pub rng: crate::SimRng,
    /// Steps taken in the current episode (set by [`TimeLimit`]).
    pub elapsed: u64,
    /// What the physics engine carries from one step to the next beyond `state`
    /// ([`sacsim_sim::Simulation::history`]: rapier's contact pairs and warm-start impulses,
    /// where something can touch), so a restored env steps on bit for bit. `None` where the
    /// state is everything (and in snapshots saved before it existed: such a restore starts
    /// the contacts afresh).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub engine: Option<sacsim_sim::EngineHistory>,
}

/// One step's full outcome, for callers that prefer owned values.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// Observation after the step.
    pub obs: Vec<f64>,
    /// Reward, terminated, truncated.
    pub info: StepInfo,
    /// The named reward terms, in [`Env::reward_terms`] order.
    pub terms: Vec<f64>,
}

/// A reinforcement-learning environment with Gymnasium's semantics: seeded `reset`, and `step`
/// returning observation, reward, `terminated` and `truncated` (never a `done`).
///
/// The required methods write into caller-owned buffers so that vectorised stepping allocates
/// nothing; [`Env::reset`] and [`Env::step`] are the owned-value conveniences.
pub trait Env: Send + Sync {
    /// Bounds of the observation.
    fn observation_space(&self) -> &BoxSpace;
    /// Bounds of the action.
    fn action_space(&self) -> &BoxSpace;
    /// Names of the reward terms that `step` reports (their sum is the reward).
    fn reward_terms(&self) -> &'static [&'static str];
    /// Starts an episode. `Some(seed)` reseeds the environment's generator; `None` continues its
    /// stream. Writes the first observation. An error (a start state the physics refuses)
    /// names the env's file and key where it has them.
    fn reset_into(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError>;
    /// Applies `action` for one step, writing the observation and reward terms. A rejected
    /// action leaves the environment unchanged.
    fn step_into(
        &mut self,
        action: &[f64],
        obs: &mut [f64],
        terms: &mut [f64],
    ) -> Result<StepInfo, EnvError>;

    /// A snapshot of the full state.
    fn snapshot(&self) -> EnvSnapshot;
    /// Restores a snapshot taken from an environment of the same kind.
    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError>;

    /// What to draw of the current state (`None`: nothing to draw).
    fn scene(&self) -> Option<Scene<'_>> {
        None
    }

    /// A name for each action dimension, in action order (an arm: its actuated joints; by
    /// default the indices).
    fn action_names(&self) -> Vec<String> {
        (0..self.action_space().dim())
            .map(|i| i.to_string())
            .collect()
    }

    /// A name for each observation dimension, in observation order, where the env declares its
    /// layout (empty: not declared). Exported policies carry them in their metadata.
    fn observation_names(&self) -> Vec<String> {
        Vec::new()
    }

    /// Starts an episode and returns its first observation.
    fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f64>, EnvError> {
        let mut obs = vec![0.0; self.observation_space().dim()];
        self.reset_into(seed, &mut obs)?;
        Ok(obs)
    }

    /// Steps and returns the owned outcome.
    fn step(&mut self, action: &[f64]) -> Result<Transition, EnvError> {
        let mut obs = vec![0.0; self.observation_space().dim()];
        let mut terms = vec![0.0; self.reward_terms().len()];
        let info = self.step_into(action, &mut obs, &mut terms)?;
        Ok(Transition { obs, info, terms })
    }
}

impl<E: Env + ?Sized> Env for Box<E> {
    fn observation_space(&self) -> &BoxSpace {
        (**self).observation_space()
    }
    fn action_space(&self) -> &BoxSpace {
        (**self).action_space()
    }
    fn reward_terms(&self) -> &'static [&'static str] {
        (**self).reward_terms()
    }
    fn reset_into(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        (**self).reset_into(seed, obs)
    }
    fn step_into(
        &mut self,
        action: &[f64],
        obs: &mut [f64],
        terms: &mut [f64],
    ) -> Result<StepInfo, EnvError> {
        (**self).step_into(action, obs, terms)
    }
    fn snapshot(&self) -> EnvSnapshot {
        (**self).snapshot()
    }
    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        (**self).restore(snapshot)
    }
    fn scene(&self) -> Option<Scene<'_>> {
        (**self).scene()
    }
    fn action_names(&self) -> Vec<String> {
        (**self).action_names()
    }
    fn observation_names(&self) -> Vec<String> {
        (**self).observation_names()
    }
}

/// Checks an action's length and values against an action space.
pub fn validate_action(space: &BoxSpace, action: &[f64]) -> Result<(), EnvError> {
    if action.len() != space.dim() {
        return Err(EnvError::ActionLength {
            expected: space.dim(),
            got: action.len(),
        });
    }
    if let Some((index, &value)) = action.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(EnvError::ActionNotFinite { index, value });
    }
    Ok(())
}

/// Truncates episodes after `max_episode_steps` steps, as Gymnasium's `TimeLimit` wrapper.
#[derive(Debug, Clone)]
pub struct TimeLimit<E> {
    env: E,
    max_episode_steps: usize,
    elapsed: usize,
}

impl<E: Env> TimeLimit<E> {
    /// Wraps `env`.
    pub fn new(env: E, max_episode_steps: usize) -> Self {
        TimeLimit {
            env,
            max_episode_steps,
            elapsed: 0,
        }
    }

    /// The wrapped environment.
    pub fn inner(&self) -> &E {
        &self.env
    }

    /// The wrapped environment, mutably.
    pub fn inner_mut(&mut self) -> &mut E {
        &mut self.env
    }

    /// Steps taken in the current episode.
    pub fn elapsed_steps(&self) -> usize {
        self.elapsed
    }

    /// The limit.
    pub fn max_episode_steps(&self) -> usize {
        self.max_episode_steps
    }
}

impl<E: Env> Env for TimeLimit<E> {
    fn observation_space(&self) -> &BoxSpace {
        self.env.observation_space()
    }
    fn action_space(&self) -> &BoxSpace {
        self.env.action_space()
    }
    fn reward_terms(&self) -> &'static [&'static str] {
        self.env.reward_terms()
    }
    fn reset_into(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        self.elapsed = 0;
        self.env.reset_into(seed, obs)
    }
    fn step_into(
        &mut self,
        action: &[f64],
        obs: &mut [f64],
        terms: &mut [f64],
    ) -> Result<StepInfo, EnvError> {
        let mut info = self.env.step_into(action, obs, terms)?;
        self.elapsed += 1;
        if self.elapsed >= self.max_episode_steps {
            info.truncated = true;
        }
        Ok(info)
    }
    fn snapshot(&self) -> EnvSnapshot {
        EnvSnapshot {
            elapsed: self.elapsed as u64,
            ..self.env.snapshot()
        }
    }
    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        self.env.restore(snapshot)?;
        self.elapsed = snapshot.elapsed as usize;
        Ok(())
    }
    fn scene(&self) -> Option<Scene<'_>> {
        self.env.scene()
    }
    fn action_names(&self) -> Vec<String> {
        self.env.action_names()
    }
    fn observation_names(&self) -> Vec<String> {
        self.env.observation_names()
    }
}
