//! Trajectory files in the golden format: initial states and action sequences, with what an
//! environment reported at each step. sacsim reads them to replay a reference simulator's cases
//! and writes them with what its own environments produced.

use serde::{Deserialize, Serialize};

use crate::{Env, EnvError, Pendulum, Reacher, ReacherOptions};

/// A file of Pendulum cases.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PendulumFile {
    /// Where the cases came from.
    #[serde(default)]
    pub source: String,
    /// Free text.
    #[serde(default)]
    pub note: String,
    /// The cases.
    pub cases: Vec<PendulumCase>,
}

/// One Pendulum case: the state is set, then the actions are applied one by one.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PendulumCase {
    /// `[theta, theta_dot]`.
    pub initial_state: [f64; 2],
    /// One torque per step.
    pub actions: Vec<f64>,
    /// Observation after each step.
    #[serde(default)]
    pub observations: Vec<[f64; 3]>,
    /// Reward of each step.
    #[serde(default)]
    pub rewards: Vec<f64>,
}

/// The 24 Reacher-v5 trajectories recorded from MuJoCo that sacsim's Reacher is measured
/// against (`sacsim bench fidelity`, the golden tests), as JSON ([`ReacherFile`]).
pub const REACHER_V5_MUJOCO_CASES: &str = include_str!("../tests/data/reacher_v5_mujoco.json");

/// A file of Reacher cases.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReacherFile {
    /// Where the cases came from.
    #[serde(default)]
    pub source: String,
    /// Free text.
    #[serde(default)]
    pub note: String,
    /// The cases.
    pub cases: Vec<ReacherCase>,
}

/// One Reacher case.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReacherCase {
    /// `[q0, q1, target_x, target_y]`.
    pub initial_qpos: Vec<f64>,
    /// `[qd0, qd1, 0, 0]`.
    pub initial_qvel: Vec<f64>,
    /// One 2-d action per step.
    pub actions: Vec<[f64; 2]>,
    /// What the environment reported after each step.
    #[serde(default)]
    pub steps: Vec<ReacherStep>,
}

/// What a Reacher reported after one step.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReacherStep {
    /// The observation.
    pub obs: Vec<f64>,
    /// The reward.
    pub reward: f64,
    /// The distance term.
    pub reward_dist: f64,
    /// The control term.
    pub reward_ctrl: f64,
    /// Joint angles.
    pub qpos: [f64; 2],
    /// Joint speeds.
    pub qvel: [f64; 2],
    /// Fingertip position.
    pub fingertip: [f64; 3],
}

/// Replays a Pendulum case, returning it with sacsim's observations and rewards.
pub fn rollout_pendulum(case: &PendulumCase) -> Result<PendulumCase, EnvError> {
    let mut env = Pendulum::new();
    env.set_state(case.initial_state)?;
    let mut out = PendulumCase {
        initial_state: case.initial_state,
        actions: case.actions.clone(),
        observations: Vec::with_capacity(case.actions.len()),
        rewards: Vec::with_capacity(case.actions.len()),
    };
    let mut obs = [0.0; 3];
    let mut terms = [0.0; 1];
    for &a in &case.actions {
        let info = env.step_into(&[a], &mut obs, &mut terms)?;
        out.observations.push(obs);
        out.rewards.push(info.reward);
    }
    Ok(out)
}

/// Replays a Reacher case, returning it with sacsim's steps.
pub fn rollout_reacher(
    case: &ReacherCase,
    options: ReacherOptions,
) -> Result<ReacherCase, EnvError> {
    let mut env = Reacher::new(options)?;
    env.set_state(&case.initial_qpos, &case.initial_qvel)?;
    let mut out = ReacherCase {
        initial_qpos: case.initial_qpos.clone(),
        initial_qvel: case.initial_qvel.clone(),
        actions: case.actions.clone(),
        steps: Vec::with_capacity(case.actions.len()),
    };
    let mut obs = vec![0.0; 10];
    let mut terms = [0.0; 2];
    for a in &case.actions {
        let info = env.step_into(a, &mut obs, &mut terms)?;
        let q = env.simulation().q();
        let qd = env.simulation().qd();
        out.steps.push(ReacherStep {
            obs: obs.clone(),
            reward: info.reward,
            reward_dist: terms[0],
            reward_ctrl: terms[1],
            qpos: [q[0], q[1]],
            qvel: [qd[0], qd[1]],
            fingertip: env.fingertip(),
        });
    }
    Ok(out)
}

/// How closely sacsim tracked one reference Reacher case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReacherFidelity {
    /// Mean fingertip distance from the reference over the steps (m).
    pub mean_tip_error: f64,
    /// Largest fingertip distance (m).
    pub max_tip_error: f64,
    /// sacsim's episode return.
    pub episode_return: f64,
    /// The reference's episode return.
    pub reference_return: f64,
    /// Largest |elbow angle| in the reference (rad); cases above 2.9 press on the limit.
    pub reference_max_elbow: f64,
}

impl ReacherFidelity {
    /// |return - reference| / |reference|.
    pub fn relative_return_error(&self) -> f64 {
        (self.episode_return - self.reference_return).abs() / self.reference_return.abs()
    }
}

/// Compares a reference case with sacsim's replay of it.
pub fn reacher_fidelity(
    reference: &ReacherCase,
    options: ReacherOptions,
) -> Result<ReacherFidelity, EnvError> {
    let ours = rollout_reacher(reference, options)?;
    let n = reference.steps.len().min(ours.steps.len());
    if n == 0 {
        return Err(EnvError::BadState("case has no reference steps".into()));
    }
    let mut sum = 0.0;
    let mut max: f64 = 0.0;
    for (r, o) in reference.steps.iter().zip(&ours.steps) {
        let e = ((r.fingertip[0] - o.fingertip[0]).powi(2)
            + (r.fingertip[1] - o.fingertip[1]).powi(2))
        .sqrt();
        sum += e;
        max = max.max(e);
    }
    Ok(ReacherFidelity {
        mean_tip_error: sum / n as f64,
        max_tip_error: max,
        episode_return: ours.steps[..n].iter().map(|s| s.reward).sum(),
        reference_return: reference.steps[..n].iter().map(|s| s.reward).sum(),
        reference_max_elbow: reference
            .steps
            .iter()
            .map(|s| s.qpos[1].abs())
            .fold(0.0, f64::max),
    })
}
