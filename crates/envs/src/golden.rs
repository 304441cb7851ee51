//! Trajectory files in the golden format: initial states and action sequences, with what an
//! environment reported at each step. sacsim reads them to replay a reference simulator's cases
//! and writes them with what its own environments produced.

use serde::{Deserialize, Serialize};

use crate::{EngineKind, Env, EnvError, EnvParams, Pendulum, Reacher, ReacherOptions, SoftLimit};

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

/// The Pendulum-v1 trajectories recorded from Gymnasium, as JSON ([`PendulumFile`]).
pub const PENDULUM_V1_CASES: &str = include_str!("../tests/data/pendulum_v1.json");

/// The 24 cases recorded from Gymnasium 1.4.0's Pusher-v5 on MuJoCo 4.1.0: 12 whose arm never
/// touches the object, 12 from a scripted controller that pushes it 3-10 cm.
pub const PUSHER_V5_MUJOCO_CASES: &str = include_str!("../tests/data/pusher_v5_mujoco.json");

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

/// How one recorded case was tracked, in an env-neutral form (what `sacsim bench fidelity`
/// prints).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CaseFidelity {
    /// Mean distance of the tracked point from the reference's over the steps (m).
    pub mean_error: f64,
    /// Largest distance (m).
    pub max_error: f64,
    /// sacsim's episode return.
    pub episode_return: f64,
    /// The reference's.
    pub reference_return: f64,
    /// The case's value of the env's [`Reference::detail`].
    pub detail: f64,
    /// Whether the case is in the env's hard group ([`Reference::groups`]).
    pub hard: bool,
}

impl CaseFidelity {
    /// |return - reference| / |reference|.
    pub fn relative_return_error(&self) -> f64 {
        (self.episode_return - self.reference_return).abs() / self.reference_return.abs()
    }
}

/// Replays a file of cases (its text) with the env's parameters bound: the replay in the same
/// format (with `note` as its note), and a label of the physics it ran on.
pub type RolloutFn =
    fn(text: &str, params: &EnvParams, note: &str) -> Result<(String, String), EnvError>;

/// Measures every case of a file (its text) with the env's parameters bound, and optionally a
/// soft limit in place of the robot file's (for calibration): the per-case figures and a label
/// of the physics.
pub type FidelityFn = fn(
    text: &str,
    params: &EnvParams,
    soft_limit: Option<SoftLimit>,
) -> Result<(Vec<CaseFidelity>, String), EnvError>;

/// An env's recorded reference trajectories, declared by its registration
/// ([`crate::Registration::with_reference`]): `sacsim rollout` replays them and `sacsim bench
/// fidelity` measures against them, for every env that declares them.
#[derive(Clone, Copy)]
pub struct Reference {
    /// What recorded the built-in cases.
    pub source: &'static str,
    /// The built-in cases.
    pub cases: &'static str,
    /// Replays cases.
    pub rollout: RolloutFn,
    /// Measures cases, for an env whose dynamics approximate the reference's (`None`: exact).
    pub fidelity: Option<FidelityFn>,
    /// The per-case detail the measure reports, and the names of the easy and hard groups
    /// it splits the cases into.
    pub detail: &'static str,
    /// `[easy, hard]`.
    pub groups: [&'static str; 2],
    /// The substeps a fidelity sweep measures with these parameters.
    pub sweep: fn(params: &EnvParams) -> Result<Vec<usize>, EnvError>,
    /// One env of the physics the cases run on with these parameters (what a fidelity row's
    /// step costs).
    pub env: fn(params: &EnvParams) -> Result<Box<dyn Env>, EnvError>,
}

impl std::fmt::Debug for Reference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Reference")
            .field("source", &self.source)
            .finish()
    }
}

fn bad_cases(e: serde_json::Error, what: &str) -> EnvError {
    EnvError::BadState(format!("not a file of {what} cases: {e}"))
}

/// The Pendulum's reference: Gymnasium's Pendulum-v1, matched exactly.
pub(crate) const PENDULUM_REFERENCE: Reference = Reference {
    source: "the built-in Gymnasium Pendulum-v1 cases",
    cases: PENDULUM_V1_CASES,
    rollout: |text, params, note| {
        // The registration checks the parameters (the Pendulum takes none).
        crate::spec("pendulum", params)?;
        let file: PendulumFile =
            serde_json::from_str(text).map_err(|e| bad_cases(e, "Pendulum"))?;
        let cases = file
            .cases
            .iter()
            .enumerate()
            .map(|(i, c)| rollout_pendulum(c).map_err(|e| case_error(i, e)))
            .collect::<Result<Vec<_>, _>>()?;
        let out = PendulumFile {
            source: format!("sacsim {} Pendulum", env!("CARGO_PKG_VERSION")),
            note: note.to_string(),
            cases,
        };
        Ok((to_json(&out)?, "Pendulum".into()))
    },
    fidelity: None,
    detail: "",
    groups: ["", ""],
    sweep: |_| Ok(Vec::new()),
    env: |params| crate::spec("pendulum", params)?.make(),
};

fn case_error(i: usize, e: EnvError) -> EnvError {
    EnvError::BadState(format!("case {i}: {e}"))
}

fn to_json(value: &impl Serialize) -> Result<String, EnvError> {
    serde_json::to_string_pretty(value).map_err(|e| EnvError::BadState(e.to_string()))
}

/// Cases whose reference elbow reaches this (rad) press against the ±3.0 rad limit.
pub const REACHER_LIMIT_ELBOW: f64 = 2.9;

/// The Reacher's reference: Gymnasium's Reacher-v5 on MuJoCo.
pub(crate) const REACHER_REFERENCE: Reference = Reference {
    source: "the 24 built-in MuJoCo Reacher-v5 cases",
    cases: REACHER_V5_MUJOCO_CASES,
    rollout: |text, params, note| {
        let (options, label) = crate::reacher::bind(params)?;
        let file: ReacherFile = serde_json::from_str(text).map_err(|e| bad_cases(e, "Reacher"))?;
        let cases = file
            .cases
            .iter()
            .enumerate()
            .map(|(i, c)| rollout_reacher(c, options).map_err(|e| case_error(i, e)))
            .collect::<Result<Vec<_>, _>>()?;
        let out = ReacherFile {
            source: format!("sacsim {} Reacher ({label})", env!("CARGO_PKG_VERSION")),
            note: note.to_string(),
            cases,
        };
        Ok((to_json(&out)?, label))
    },
    fidelity: Some(|text, params, soft_limit| {
        let (mut options, mut label) = crate::reacher::bind(params)?;
        label.push_str(&match soft_limit {
            Some(s) => format!(
                ", elbow solref {} {} (MuJoCo's default solimp)",
                s.timeconst, s.dampratio
            ),
            None => format!(", {}", crate::reacher::elbow_limit_source(options.engine)),
        });
        options.elbow_soft_limit = soft_limit;
        let file: ReacherFile = serde_json::from_str(text).map_err(|e| bad_cases(e, "Reacher"))?;
        let rows = file
            .cases
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let f = reacher_fidelity(c, options).map_err(|e| case_error(i, e))?;
                Ok(CaseFidelity {
                    mean_error: f.mean_tip_error,
                    max_error: f.max_tip_error,
                    episode_return: f.episode_return,
                    reference_return: f.reference_return,
                    detail: f.reference_max_elbow,
                    hard: f.reference_max_elbow >= REACHER_LIMIT_ELBOW,
                })
            })
            .collect::<Result<Vec<_>, EnvError>>()?;
        Ok((rows, label))
    }),
    detail: "elbow max",
    groups: ["clear", "limit"],
    sweep: |params| {
        Ok(crate::reacher::fidelity_sweep(
            crate::reacher::bind(params)?.0.engine,
        ))
    },
    env: |params| crate::spec("reacher", params)?.make(),
};

/// The Pusher's reference: Gymnasium's Pusher-v5 on MuJoCo, approximated on rapier, or replayed
/// contact-free on the chain engine's Euler (`--engine chain`). The tracked point is `tips_arm`;
/// the detail is the object's final position error as a fraction of the distance the reference
/// moved it (10 mm floor); the hard group is the cases that push.
pub(crate) const PUSHER_REFERENCE: Reference = Reference {
    source: "the 24 built-in MuJoCo Pusher-v5 cases",
    cases: PUSHER_V5_MUJOCO_CASES,
    rollout: |text, params, note| {
        let options = pusher_options(params)?;
        let label = pusher_label(options);
        let file: crate::PusherFile =
            serde_json::from_str(text).map_err(|e| bad_cases(e, "Pusher"))?;
        let cases = file
            .cases
            .iter()
            .enumerate()
            .map(|(i, c)| crate::rollout_pusher(c, options).map_err(|e| case_error(i, e)))
            .collect::<Result<Vec<_>, _>>()?;
        let out = crate::PusherFile {
            source: format!("sacsim {} Pusher ({label})", env!("CARGO_PKG_VERSION")),
            note: note.to_string(),
            cases,
        };
        Ok((to_json(&out)?, label))
    },
    fidelity: Some(|text, params, soft_limit| {
        if soft_limit.is_some() {
            return Err(EnvError::BadOption(
                "--solref: the pusher has no calibrated soft limit to replace".into(),
            ));
        }
        let options = pusher_options(params)?;
        let file: crate::PusherFile =
            serde_json::from_str(text).map_err(|e| bad_cases(e, "Pusher"))?;
        let rows = file
            .cases
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let f = crate::pusher_fidelity(c, options).map_err(|e| case_error(i, e))?;
                Ok(CaseFidelity {
                    mean_error: f.mean_tip_error,
                    max_error: f.max_tip_error,
                    episode_return: f.episode_return,
                    reference_return: f.reference_return,
                    detail: f.object_error / f.object_moved.max(PUSHER_OBJECT_FLOOR),
                    hard: f.pushes,
                })
            })
            .collect::<Result<Vec<_>, EnvError>>()?;
        Ok((rows, pusher_label(options)))
    }),
    detail: "object error / moved",
    groups: ["clear", "pushing"],
    sweep: |params| {
        Ok(match pusher_options(params)?.engine {
            // MuJoCo's Euler step is the recording's at 1; finer steps leave it.
            EngineKind::Chain => vec![1, 2, 4],
            EngineKind::Rapier => vec![1, 2, 4, 8, 16],
        })
    },
    env: |params| {
        Ok(Box::new(crate::TimeLimit::new(
            crate::Pusher::new(pusher_options(params)?)?,
            crate::PUSHER_MAX_EPISODE_STEPS,
        )))
    },
};

/// The Pusher's options for its recorded cases: its registered parameters (`substeps`), plus
/// `engine` (`rapier`, the env's; or `chain`, the contact-free reference on MuJoCo's Euler,
/// one step per 0.01 s unless `substeps` says otherwise).
fn pusher_options(params: &EnvParams) -> Result<crate::PusherOptions, EnvError> {
    let mut params = params.clone();
    let engine = match params.remove("engine") {
        None => EngineKind::Rapier,
        Some(v) => v.as_str().and_then(EngineKind::parse).ok_or_else(|| {
            EnvError::BadOption(format!(
                "pusher parameter engine is {v}: expected {}",
                EngineKind::expected()
            ))
        })?,
    };
    if engine == EngineKind::Chain && !params.contains_key("substeps") {
        params.insert("substeps".into(), toml::Value::Integer(1));
    }
    let (mut options, _) = crate::pusher::bind_params(&params)?;
    options.engine = engine;
    Ok(options)
}

/// The floor of the distance an object error is divided by (m).
pub const PUSHER_OBJECT_FLOOR: f64 = 0.01;

fn pusher_label(options: crate::PusherOptions) -> String {
    match options.engine {
        EngineKind::Rapier => format!(
            "rapier, {}, {} substeps per 0.01 s physics step, 5 physics steps per env step, {} contacts",
            match options.integrator {
                crate::PusherIntegrator::Euler => "MuJoCo's Euler",
                crate::PusherIntegrator::Rapier => "rapier's own integrator",
            },
            options.substeps,
            options.contacts.as_str()
        ),
        EngineKind::Chain => format!(
            "chain (MuJoCo's Euler, contact-free: the arm passes through the object), {} Euler steps per 0.01 s physics step, 5 physics steps per env step",
            options.substeps
        ),
    }
}
