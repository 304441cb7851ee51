//! The Reacher-v5 task on a two-link arm loaded from its URDF, on rapier by default.

use sacsim_sim::{EngineKind, RobotDescription, SimParameters, Simulation, SoftLimit};

use crate::arm::{Arm, ArmControl};
use crate::rng::{SimRng, rng_from_seed, uniform};
use crate::{
    BoxSpace, Env, EnvError, EnvSnapshot, Marker, MarkerShape, Scene, StepInfo, validate_action,
};

/// The arm's URDF, compiled in so the environment works wherever the binary runs.
pub const REACHER_URDF: &str = include_str!("../../../assets/urdf/reacher.urdf");
/// FNV-1a hashes of earlier texts of `reacher.urdf` that give the physics of today's, so that a
/// run recorded on one still matches: `535c278f79c2c949`, the text before the rapier-calibrated
/// elbow limit was qualified `engine="rapier"` and the substeps per engine moved into the file
/// (the chain engine then had MuJoCo's default limit and 2 substeps from this module, as it now
/// has by its own rule and the file's `<sacsim:substeps>`; `tests/earlier_urdf.rs` proves it).
pub const REACHER_URDF_EARLIER: &[&str] = &["535c278f79c2c949"];
/// Physics time per environment step (s): the reference's 2 frames of 0.01 s.
pub const REACHER_DT: f64 = 0.02;
/// Default substeps per environment step on the chain engine, as `reacher.urdf`'s
/// `<sacsim:substeps engine="chain">` declares them (a test checks they agree): RK4 steps, the
/// reference's own 2 x 0.01 s (mean fingertip error at most 0.002 mm on the recorded cases clear
/// of the elbow limit, 0.17 mm on those that press it).
pub const REACHER_CHAIN_SUBSTEPS: usize = 2;
/// Default solver substeps per environment step on rapier, the default engine, as
/// `reacher.urdf`'s `<sacsim:substeps engine="rapier">` declares them (each 0.02 / 6 = 3.3 ms):
/// mean fingertip error at most 3.1 mm on the clear cases, 9.3 mm on the limit cases.
pub const REACHER_RAPIER_SUBSTEPS: usize = 6;
/// High-fidelity solver substeps on rapier (each 1.7 ms): at most 1.6 mm on the clear cases,
/// 8.4 mm on the limit cases.
pub const REACHER_RAPIER_HIGH_FIDELITY_SUBSTEPS: usize = 12;
/// Episode length: truncated after this many steps.
pub const REACHER_MAX_EPISODE_STEPS: usize = 50;
/// Reset draws each joint angle from `U(-REACHER_RESET_ANGLE, REACHER_RESET_ANGLE)`.
pub const REACHER_RESET_ANGLE: f64 = 0.1;
/// Reset draws each joint speed from `U(-REACHER_RESET_SPEED, REACHER_RESET_SPEED)`.
pub const REACHER_RESET_SPEED: f64 = 0.005;
/// Reset draws the goal from `U(-REACHER_GOAL_RANGE, REACHER_GOAL_RANGE)^2` ...
pub const REACHER_GOAL_RANGE: f64 = 0.2;
/// ... until its norm is below this.
pub const REACHER_GOAL_RADIUS: f64 = 0.2;
/// Height of the arm's plane (m): the target lies in it too.
pub const REACHER_PLANE_Z: f64 = 0.01;
/// Weight of the distance term.
pub const REACHER_DIST_WEIGHT: f64 = 1.0;
/// Weight of the control term (the reference's docstring says 0.1; its code uses 1).
pub const REACHER_CTRL_WEIGHT: f64 = 1.0;
/// Registered reward threshold of the reference task.
pub const REACHER_REWARD_THRESHOLD: f64 = -3.75;

/// Options of the [`Reacher`] environment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReacherOptions {
    /// Substeps per 0.02 s environment step: solver substeps on rapier (default
    /// [`REACHER_RAPIER_SUBSTEPS`]), RK4 steps on the chain engine ([`REACHER_CHAIN_SUBSTEPS`],
    /// the reference's).
    pub substeps: usize,
    /// The physics engine. Default [`EngineKind::Rapier`], whose elbow takes the soft limit
    /// `reacher.urdf` calibrates for rapier's integration. [`EngineKind::Chain`] integrates as the
    /// reference does, and its own rule gives the elbow the reference's soft-limit parameters
    /// (MuJoCo's defaults): MuJoCo-exact dynamics for fidelity checks and fast contact-free
    /// training.
    pub engine: EngineKind,
    /// Replaces the elbow's soft limit of `reacher.urdf` (for calibration: `sacsim bench
    /// fidelity --solref`). Default `None`: the URDF's.
    pub elbow_soft_limit: Option<SoftLimit>,
}

impl ReacherOptions {
    /// The default options (rapier) with `substeps` solver substeps.
    pub fn with_substeps(substeps: usize) -> Self {
        ReacherOptions {
            substeps,
            ..Self::default()
        }
    }

    /// Rapier with `substeps` solver substeps.
    pub fn rapier(substeps: usize) -> Self {
        ReacherOptions {
            substeps,
            ..Self::on(EngineKind::Rapier)
        }
    }

    /// `engine` at the substeps `reacher.urdf` asks of it ([`REACHER_CHAIN_SUBSTEPS`] or
    /// [`REACHER_RAPIER_SUBSTEPS`]).
    pub fn on(engine: EngineKind) -> Self {
        ReacherOptions {
            substeps: default_substeps(engine),
            engine,
            elbow_soft_limit: None,
        }
    }
}

/// The arm of `reacher.urdf`, read once.
fn arm_description() -> &'static RobotDescription {
    static ARM: std::sync::OnceLock<RobotDescription> = std::sync::OnceLock::new();
    ARM.get_or_init(|| {
        RobotDescription::from_str_with_base(
            REACHER_URDF,
            "assets/urdf/reacher.urdf",
            std::path::Path::new("assets/urdf"),
        )
        .expect("the compiled-in reacher.urdf is valid (every test builds it)")
    })
}

/// The substeps `reacher.urdf` asks of `engine` (1 for an engine it names none for).
fn default_substeps(engine: EngineKind) -> usize {
    arm_description().substeps_on(engine).unwrap_or(1)
}

impl Default for ReacherOptions {
    fn default() -> Self {
        Self::on(EngineKind::Rapier)
    }
}

/// Reach a random target with the fingertip of a two-link planar arm: the `Reacher-v5` task on the
/// arm of `assets/urdf/reacher.urdf`, by default a rapier multibody, or on sacsim's chain engine
/// (MuJoCo's dynamics) when asked.
///
/// **Description.** The arm (two 0.1 m links, hinges about z, armature 1 and damping 1 per joint,
/// gear 200, elbow limited to +-3 rad) moves in a horizontal plane; a target point is drawn at
/// each reset.
///
/// **Action space.** 2-d joint controls in `[-1, 1]`; the torque is `200 * clip(action, -1, 1)`.
///
/// **Observation.**
///
/// | index | value |
/// |---|---|
/// | 0, 1 | `cos q0`, `cos q1` |
/// | 2, 3 | `sin q0`, `sin q1` |
/// | 4, 5 | target x, y (m) |
/// | 6, 7 | `qd0`, `qd1` (rad/s) |
/// | 8, 9 | fingertip minus target, x and y (m) |
///
/// All bounds are infinite, as in the reference.
///
/// **Reward.** `reward_dist = -|fingertip - target|` (weight 1) plus `reward_ctrl = -sum(action^2)`
/// (weight 1, on the raw, unclipped action), computed after the physics step.
///
/// **Start state.** `q ~ U(-0.1, 0.1)` per joint; goal `~ U(-0.2, 0.2)^2` redrawn until its norm
/// is below 0.2; `qd ~ U(-0.005, 0.005)` per joint.
///
/// **Episode end.** Never terminates; truncated after 50 steps.
///
/// **Machinery.** The arm is the same [`Arm`] every reach task of an env spec file runs on
/// (torque control with the URDF's gear of 200, end effector `fingertip`); what makes it exactly
/// `Reacher-v5` is its own: the observation layout above, goals drawn in a disc rather than from
/// reachable configurations, the control cost on the raw action, and no `is_success`.
///
/// **Reference.** Gymnasium 1.4.0 `Reacher-v5` on MuJoCo. The task (observation, reward, resets,
/// episode) is the same. On the chain engine so are the dynamics: two 0.01 s RK4
/// steps of MuJoCo's equations of motion, with the elbow's soft limit as MuJoCo solves it, so
/// the recorded cases are matched to a few micrometres away from the limit and a fraction of a
/// millimetre against it. On rapier the dynamics come from one 0.02 s step with `substeps`
/// solver substeps (first-order, semi-implicit), and the elbow's soft limit is MuJoCo's
/// constraint model integrated implicitly, with its `solref` calibrated to the recorded cases
/// (`reacher.urdf`, ARCHITECTURE.md). The observation uses the final state (the reference's
/// fingertip is from its last RK4 stage, a difference of up to 5e-6).
#[derive(Debug)]
pub struct Reacher {
    arm: Arm,
    target: [f64; 2],
    rng: SimRng,
    q: [f64; 2],
    qd: [f64; 2],
    observation_space: BoxSpace,
    action_space: BoxSpace,
}

impl Reacher {
    /// A Reacher with the given options, arm at `q = 0`, target at the origin.
    pub fn new(options: ReacherOptions) -> Result<Self, EnvError> {
        if options.substeps == 0 {
            return Err(EnvError::BadOption(
                "reacher substeps is 0: expected at least 1".into(),
            ));
        }
        let mut description = arm_description().clone();
        if let Some(soft) = options.elbow_soft_limit {
            if !(soft.timeconst > 0.0 && soft.dampratio > 0.0) {
                return Err(EnvError::BadOption(format!(
                    "reacher elbow solref {} {}: expected a time constant and a damping ratio > 0",
                    soft.timeconst, soft.dampratio
                )));
            }
            for j in description.joints.iter_mut().filter(|j| j.name == "joint1") {
                j.set_soft_limit(soft);
            }
        }
        let params = SimParameters {
            dt: REACHER_DT,
            substeps: options.substeps,
            gravity: [0.0, 0.0, -9.81],
            engine: options.engine,
            ..SimParameters::default()
        };
        // Actions are the MuJoCo controls in [-1, 1]; the URDF's gear of 200 makes them torques.
        let control = ArmControl::Torque {
            scale: vec![1.0; 2],
        };
        let err = |key: &str, message: String| {
            EnvError::BadOption(format!("assets/urdf/reacher.urdf: {key}: {message}"))
        };
        let arm = Arm::new(
            description,
            params,
            "fingertip",
            [0.0; 3],
            None,
            control,
            &err,
        )?;
        Ok(Reacher {
            arm,
            target: [0.0, 0.0],
            rng: rng_from_seed(0),
            q: [0.0; 2],
            qd: [0.0; 2],
            observation_space: BoxSpace::uniform(10, f64::NEG_INFINITY, f64::INFINITY),
            action_space: BoxSpace::uniform(2, -1.0, 1.0),
        })
    }

    /// The simulation underneath (for rendering and inspection).
    pub fn simulation(&self) -> &Simulation {
        self.arm.simulation()
    }

    /// The target `(x, y)`.
    pub fn target(&self) -> [f64; 2] {
        self.target
    }

    /// The fingertip's world position.
    pub fn fingertip(&self) -> [f64; 3] {
        self.arm.end_effector()
    }

    /// Sets the state as the reference lays it out: `qpos = [q0, q1, target_x, target_y]`,
    /// `qvel = [qd0, qd1]` (further entries, the target's zero speeds, are ignored).
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<(), EnvError> {
        if qpos.len() != 4 || qvel.len() < 2 {
            return Err(EnvError::BadState(format!(
                "reacher state has {} positions and {} speeds: expected [q0, q1, target_x, target_y] and [qd0, qd1]",
                qpos.len(),
                qvel.len()
            )));
        }
        if !qpos.iter().chain(&qvel[..2]).all(|v| v.is_finite()) {
            return Err(EnvError::BadState(
                "reacher state holds a non-finite value".into(),
            ));
        }
        self.arm.set_state(&qpos[..2], &qvel[..2])?;
        self.target = [qpos[2], qpos[3]];
        self.read_state();
        Ok(())
    }

    fn read_state(&mut self) {
        self.q.copy_from_slice(&self.arm.q);
        self.qd.copy_from_slice(&self.arm.qd);
    }

    fn distance_vector(&self) -> [f64; 3] {
        let tip = self.fingertip();
        [
            tip[0] - self.target[0],
            tip[1] - self.target[1],
            tip[2] - REACHER_PLANE_Z,
        ]
    }

    /// Writes the observation of the current state.
    pub fn observe(&self, obs: &mut [f64]) {
        self.observe_with(self.distance_vector(), obs);
    }

    /// Writes the observation given the fingertip-minus-target vector `d`.
    fn observe_with(&self, d: [f64; 3], obs: &mut [f64]) {
        let (s0, c0) = self.q[0].sin_cos();
        let (s1, c1) = self.q[1].sin_cos();
        obs.copy_from_slice(&[
            c0,
            c1,
            s0,
            s1,
            self.target[0],
            self.target[1],
            self.qd[0],
            self.qd[1],
            d[0],
            d[1],
        ]);
    }
}

impl Env for Reacher {
    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    fn reward_terms(&self) -> &'static [&'static str] {
        &["reward_dist", "reward_ctrl"]
    }

    fn reset_into(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        if let Some(s) = seed {
            self.rng = rng_from_seed(s);
        }
        let r = &mut self.rng;
        let q = [
            uniform(r, -REACHER_RESET_ANGLE, REACHER_RESET_ANGLE),
            uniform(r, -REACHER_RESET_ANGLE, REACHER_RESET_ANGLE),
        ];
        let goal = loop {
            let g = [
                uniform(r, -REACHER_GOAL_RANGE, REACHER_GOAL_RANGE),
                uniform(r, -REACHER_GOAL_RANGE, REACHER_GOAL_RANGE),
            ];
            if g[0].hypot(g[1]) < REACHER_GOAL_RADIUS {
                break g;
            }
        };
        let qd = [
            uniform(r, -REACHER_RESET_SPEED, REACHER_RESET_SPEED),
            uniform(r, -REACHER_RESET_SPEED, REACHER_RESET_SPEED),
        ];
        self.arm.set_state(&q, &qd)?;
        self.target = goal;
        self.read_state();
        self.observe(obs);
        Ok(())
    }

    fn step_into(
        &mut self,
        action: &[f64],
        obs: &mut [f64],
        terms: &mut [f64],
    ) -> Result<StepInfo, EnvError> {
        validate_action(&self.action_space, action)?;
        self.arm.act(action, 1)?;
        if !self.arm.state_is_finite() {
            return Err(EnvError::BadOption(format!(
                "reacher: the physics diverged (a joint state became non-finite) with substeps = {} on {}: use more substeps",
                self.arm.simulation().params().substeps,
                self.arm.simulation().params().engine.as_str()
            )));
        }
        self.read_state();
        let d = self.distance_vector();
        let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let reward_dist = -REACHER_DIST_WEIGHT * dist;
        let reward_ctrl = -REACHER_CTRL_WEIGHT * (action[0] * action[0] + action[1] * action[1]);
        terms[0] = reward_dist;
        terms[1] = reward_ctrl;
        self.observe_with(d, obs);
        Ok(StepInfo {
            reward: reward_dist + reward_ctrl,
            terminated: false,
            truncated: false,
            success: None,
        })
    }

    fn snapshot(&self) -> EnvSnapshot {
        EnvSnapshot {
            state: vec![
                self.q[0],
                self.q[1],
                self.target[0],
                self.target[1],
                self.qd[0],
                self.qd[1],
            ],
            rng: self.rng.clone(),
            elapsed: 0,
            engine: self.simulation().history(),
        }
    }

    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        let s = &snapshot.state;
        if s.len() != 6 {
            return Err(EnvError::BadState(format!(
                "reacher snapshot has {} values: expected 6",
                s.len()
            )));
        }
        self.set_state(&s[..4], &s[4..6])?;
        self.rng = snapshot.rng.clone();
        Ok(())
    }

    fn action_names(&self) -> Vec<String> {
        self.arm.actuated_names()
    }

    fn observation_names(&self) -> Vec<String> {
        // Gymnasium's Reacher-v5 order (see `observe_with`).
        [
            "cos_joint0",
            "cos_joint1",
            "sin_joint0",
            "sin_joint1",
            "target_x",
            "target_y",
            "qvel_joint0",
            "qvel_joint1",
            "fingertip_minus_target_x",
            "fingertip_minus_target_y",
        ]
        .map(String::from)
        .to_vec()
    }

    fn scene(&self) -> Option<Scene<'_>> {
        let d = self.distance_vector();
        let h = 0.3;
        let corners = [[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]];
        let mut markers: Vec<Marker> = (0..4)
            .map(|k| Marker {
                name: ["arena_s", "arena_e", "arena_n", "arena_w"][k],
                shape: MarkerShape::Segment(corners[k], corners[(k + 1) % 4]),
                radius: 0.004,
                rgba: [0.47, 0.47, 0.47, 1.0],
                trail: false,
            })
            .collect();
        markers.push(Marker {
            name: "goal",
            shape: MarkerShape::Point([self.target[0], self.target[1], REACHER_PLANE_Z]),
            radius: 0.009,
            rgba: [0.9, 0.2, 0.2, 1.0],
            trail: false,
        });
        markers.push(Marker {
            name: "end_effector",
            shape: MarkerShape::Point(self.fingertip()),
            radius: 0.011,
            rgba: [0.0, 0.8, 0.6, 1.0],
            trail: true,
        });
        Some(Scene {
            robot: Some(self.arm.simulation()),
            markers,
            series: vec![("distance", (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())],
        })
    }
}

/// Registry entry: `reacher` (alias `Reacher-v5`); parameters `engine` (`rapier`, the default, or
/// `chain`) and `substeps` (default 6 on rapier, 2 on chain).
pub(crate) fn registration() -> crate::Registration {
    crate::Registration::new("reacher", |params| {
        let (options, bound) = bind_params(params)?;
        let mut preset = toml::Table::new();
        for (k, v) in [
            ("total_steps", toml::Value::Integer(200_000)),
            ("learning_starts", toml::Value::Integer(1_000)),
            ("actor_lr", toml::Value::Float(1e-3)),
            ("critic_lr", toml::Value::Float(1e-3)),
            ("alpha_lr", toml::Value::Float(1e-3)),
            ("eval_interval", toml::Value::Integer(10_000)),
        ] {
            preset.insert(k.into(), v);
        }
        preset.insert(
            "hidden".into(),
            toml::Value::Array(vec![toml::Value::Integer(128), toml::Value::Integer(128)]),
        );
        let mut physics = bound.clone();
        crate::record::add_engine_physics(&mut physics, arm_description(), options.engine);
        Ok(crate::EnvSpec {
            id: "reacher".into(),
            aliases: vec!["Reacher-v5".into()],
            summary: "the Reacher-v5 task on a two-link arm from URDF, on rapier (engine = \"chain\" for MuJoCo's exact dynamics)".into(),
            source: "built in (crates/envs/src/reacher.rs, assets/urdf/reacher.urdf)".into(),
            obs_dim: 10,
            act_dim: 2,
            max_episode_steps: REACHER_MAX_EPISODE_STEPS,
            reward_threshold: Some(REACHER_REWARD_THRESHOLD),
            success_threshold: None,
            physics,
            params: bound,
            sources: vec![
                crate::SourceFile::new("robot", "assets/urdf/reacher.urdf (built in)", REACHER_URDF)
                    .with_same_physics_as(REACHER_URDF_EARLIER),
            ],
            preset,
            sac_v_reward_scale: 20.0,
            constructor: std::sync::Arc::new(move || {
                Ok(Box::new(crate::TimeLimit::new(
                    Reacher::new(options)?,
                    REACHER_MAX_EPISODE_STEPS,
                )))
            }),
        })
    })
    .with_aliases(&["Reacher-v5"])
    .with_old_run_defaults(old_run_defaults)
    .with_reference(crate::golden::REACHER_REFERENCE)
}

/// The options of the Reacher's parameters, and the parameters bound (defaults included).
fn bind_params(params: &crate::EnvParams) -> Result<(ReacherOptions, crate::EnvParams), EnvError> {
    let mut p = crate::ParamReader::new("reacher", params);
    let engine = p.choice("engine", EngineKind::default().as_str(), EngineKind::NAMES)?;
    let engine = EngineKind::parse(engine).expect("one of the choices");
    let mut options = ReacherOptions::on(engine);
    options.substeps = p.usize(
        "substeps",
        options.substeps,
        (1, crate::reach::REACH_MAX_REPEAT),
    )?;
    Ok((options, p.finish()?))
}

/// The options of the Reacher's parameters, and a label of the physics they give.
pub(crate) fn bind(params: &crate::EnvParams) -> Result<(ReacherOptions, String), EnvError> {
    let (options, _) = bind_params(params)?;
    let label = format!(
        "{}, {} substeps per 0.02 s step",
        options.engine, options.substeps
    );
    Ok((options, label))
}

/// Where the elbow's soft limit comes from on `engine` when nothing replaces it.
pub(crate) fn elbow_limit_source(engine: EngineKind) -> String {
    let elbow = arm_description().joints.iter().find(|j| j.name == "joint1");
    match elbow.and_then(|j| j.soft_limit_on(engine)) {
        Some(_) => "elbow limit as in reacher.urdf".into(),
        None => format!(
            "elbow limit as {engine}'s rule: {}",
            engine.undeclared_limit()
        ),
    }
}

/// The substeps `sacsim bench fidelity` sweeps on `engine` by default: the engine's sweep around
/// the substeps `reacher.urdf` asks of it.
pub(crate) fn fidelity_sweep(engine: EngineKind) -> Vec<usize> {
    engine.fidelity_sweep(default_substeps(engine))
}

/// What a Reacher run saved before format 4 (which records every parameter) meant by the
/// parameters it left out: rapier in formats 1 and 2, the chain engine in format 3 (the default
/// of its time), each at its substeps of then (6 solver substeps, 2 RK4 steps).
fn old_run_defaults(format: u32, params: &mut crate::EnvParams) {
    let engine = match params.get("engine").and_then(|v| v.as_str()) {
        Some(name) => name.to_string(),
        None => {
            let name = if format < 3 { "rapier" } else { "chain" };
            params.insert("engine".into(), toml::Value::String(name.into()));
            name.to_string()
        }
    };
    if !params.contains_key("substeps") {
        let substeps = if engine == "chain" { 2 } else { 6 };
        params.insert("substeps".into(), toml::Value::Integer(substeps));
    }
}
