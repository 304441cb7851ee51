//! Gymnasium's Pusher-v5 on rapier: a 7-joint arm pushes an object on a table to a goal, with
//! contacts between the wrist and the object.

use serde::{Deserialize, Serialize};

use sacsim_sim::{
    BodyRef, ContactModel, EngineKind, Integrator, RobotDescription, Shape, SimParameters,
    Simulation, SoftContacts, StaticInfo, Surroundings, Transform,
};

use crate::rng::{SimRng, rng_from_seed, uniform};
use crate::{
    BoxSpace, Env, EnvError, EnvSnapshot, Marker, MarkerShape, Scene, StepInfo, validate_action,
};

/// The model (`assets/urdf/pusher.urdf`, written by `assets/urdf/pusher_urdf.py`), compiled in.
pub const PUSHER_URDF: &str = include_str!("../../../assets/urdf/pusher.urdf");
/// Physics timestep (s), the reference's.
pub const PUSHER_DT: f64 = 0.01;
/// Physics steps per environment step (the reference's `frame_skip`).
pub const PUSHER_FRAME_SKIP: usize = 5;
/// Default substeps per 0.01 s physics step: one step of MuJoCo's Euler, as the reference takes.
pub const PUSHER_SUBSTEPS: usize = 1;
/// Episode length: truncated after this many steps.
pub const PUSHER_MAX_EPISODE_STEPS: usize = 100;
/// Torques are clipped to `[-PUSHER_TORQUE_LIMIT, PUSHER_TORQUE_LIMIT]` (the model's `ctrlrange`).
pub const PUSHER_TORQUE_LIMIT: f64 = 2.0;
/// The model's geom `margin` (m).
pub const PUSHER_CONTACT_MARGIN: f64 = 0.002;
/// A pair of shapes within this distance is in contact (m): MuJoCo sums the two geoms'
/// margins (its `contact.includemargin`), and the recorded `contact` flags are MuJoCo's
/// contacts within it.
pub const PUSHER_PAIR_MARGIN: f64 = 2.0 * PUSHER_CONTACT_MARGIN;
/// Height of the table's plane (m).
pub const PUSHER_TABLE_Z: f64 = -0.325;
/// Weight of `reward_near`.
pub const PUSHER_NEAR_WEIGHT: f64 = 0.5;
/// Weight of `reward_dist`.
pub const PUSHER_DIST_WEIGHT: f64 = 1.0;
/// Weight of `reward_ctrl`.
pub const PUSHER_CTRL_WEIGHT: f64 = 0.1;
/// Reset draws joint speeds from `U(-PUSHER_RESET_SPEED, PUSHER_RESET_SPEED)`.
pub const PUSHER_RESET_SPEED: f64 = 0.005;
/// ... and the object's slides until it is farther than this from the goal (m).
pub const PUSHER_RESET_MIN_DISTANCE: f64 = 0.17;
/// Where the object's and the goal's slides put them at zero (m).
pub const PUSHER_SLIDE_ORIGIN: [f64; 2] = [0.45, -0.05];

const ARM_DOF: usize = 7;
/// Joint coordinates as MuJoCo counts them: the arm, the object's slides (y, x), the goal's.
pub const PUSHER_NV: usize = 11;

/// Options of the [`Pusher`] environment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PusherOptions {
    /// Substeps per 0.01 s physics step: steps of MuJoCo's Euler of `0.01 / substeps` s each
    /// (on rapier or the chain engine), or rapier's solver substeps on its own integrator.
    pub substeps: usize,
    /// How rapier integrates: MuJoCo's Euler (the default) or rapier's own.
    pub integrator: PusherIntegrator,
    /// The engine: rapier (the env's, with contacts), or the chain engine as a reference for
    /// the contact-free recorded cases: MuJoCo's equations and its `Euler` integrator, which
    /// Pusher-v5's model uses, and nothing touches (no table, the arm passes through the
    /// object). Not a registered parameter: `bench fidelity --engine chain` and `rollout
    /// --engine chain` take it; a trained env is rapier's.
    pub engine: EngineKind,
    /// How contacts push on rapier: MuJoCo's soft contacts (the default) or rapier's rigid ones.
    pub contacts: PusherContacts,
}

impl Default for PusherOptions {
    fn default() -> Self {
        PusherOptions {
            substeps: PUSHER_SUBSTEPS,
            integrator: PusherIntegrator::default(),
            engine: EngineKind::Rapier,
            contacts: PusherContacts::default(),
        }
    }
}

/// How rapier integrates the Pusher (parameter `integrator`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum PusherIntegrator {
    /// MuJoCo's Euler, as Pusher-v5's model has it ([`Integrator::Euler`] on rapier): the
    /// joints' limits MuJoCo's soft rows, solved with the contacts, and rapier's implicit
    /// Coriolis term undone, so the multibody takes MuJoCo's `(M + h D)^-1` step.
    #[default]
    Euler,
    /// rapier's own: its semi-implicit substeps with the Coriolis term implicit, and its hard
    /// joint limits (the Pusher's physics before MuJoCo's Euler; `substeps = 4` was its default).
    Rapier,
}

impl PusherIntegrator {
    /// The parameter's values.
    pub const NAMES: &'static [&'static str] = &["euler", "rapier"];

    /// The parameter's value.
    pub fn as_str(self) -> &'static str {
        match self {
            PusherIntegrator::Euler => "euler",
            PusherIntegrator::Rapier => "rapier",
        }
    }
}

/// How the Pusher's contacts push (parameter `contacts`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum PusherContacts {
    /// MuJoCo's soft, frictionless contacts, as Pusher-v5's model has them: the geoms' 2 mm
    /// margins (4 mm between two geoms), MuJoCo's default `solref` and `solimp`
    /// ([`sacsim_sim::SoftContacts`]). Its light object is then as soft to push as in MuJoCo.
    #[default]
    MuJoCo,
    /// rapier's rigid contacts: the object takes the wrist's speed along the normal.
    Rigid,
}

impl PusherContacts {
    /// The parameter's values.
    pub const NAMES: &'static [&'static str] = &["mujoco", "rigid"];

    /// The parameter's value.
    pub fn as_str(self) -> &'static str {
        match self {
            PusherContacts::MuJoCo => "mujoco",
            PusherContacts::Rigid => "rigid",
        }
    }

    /// The contact model of the simulation.
    pub fn model(self) -> ContactModel {
        match self {
            PusherContacts::MuJoCo => ContactModel::MuJoCo(SoftContacts {
                margin: PUSHER_PAIR_MARGIN,
                ..SoftContacts::default()
            }),
            PusherContacts::Rigid => ContactModel::Rigid,
        }
    }
}

/// Push the object to the goal with a 7-joint arm: Gymnasium's `Pusher-v5`, on rapier.
///
/// **Action space.** 7 joint torques in `[-2, 2]` (N m); larger actions are clipped to that
/// range as MuJoCo's `ctrlrange` clips them, and the control cost is on the action as given.
///
/// **Observation (23).** The 7 arm joint angles, the 7 arm joint speeds, then the world
/// positions of `tips_arm`, `object` and `goal` (their frames' origins).
///
/// **Reward**, after the step: `reward_dist = -|object - goal|`,
/// `reward_near = -0.5 |object - tips_arm|`, `reward_ctrl = -0.1 |a|^2`.
///
/// **Start state.** The arm at its zero pose with speeds `U(-0.005, 0.005)`; the object's y slide
/// `U(-0.3, 0)` and x slide `U(-0.2, 0.2)`, redrawn until it is farther than 0.17 from the goal,
/// which stays at its slides' zero.
///
/// **Episode end.** Never terminates; truncated after 100 steps (5 physics steps of 0.01 s each).
///
/// **Physics.** No gravity; only the wrist's three capsules, the object and the table collide,
/// without friction (the model's `condim 1`), with MuJoCo's soft contacts unless
/// [`PusherOptions::contacts`] says rigid; the object slides on two joints with armature 0.04
/// and damping 0.5 (`assets/urdf/pusher.urdf`).
#[derive(Debug)]
pub struct Pusher {
    sim: Simulation,
    options: PusherOptions,
    rng: SimRng,
    q: [f64; PUSHER_NV],
    qd: [f64; PUSHER_NV],
    controls: [f64; PUSHER_NV],
    links: PusherLinks,
    /// Whether an arm link touched the object in the last physics step.
    touching: bool,
    observation_space: BoxSpace,
    action_space: BoxSpace,
}

#[derive(Debug, Clone, Copy)]
struct PusherLinks {
    tips_arm: usize,
    object: usize,
    goal: usize,
}

fn bad(message: String) -> EnvError {
    EnvError::BadOption(format!("assets/urdf/pusher.urdf: {message}"))
}

/// The model of `pusher.urdf`, read once.
fn model() -> Result<&'static RobotDescription, EnvError> {
    static MODEL: std::sync::OnceLock<Result<RobotDescription, String>> =
        std::sync::OnceLock::new();
    MODEL
        .get_or_init(|| {
            RobotDescription::from_str_with_base(
                PUSHER_URDF,
                "assets/urdf/pusher.urdf",
                std::path::Path::new("assets/urdf"),
            )
            .map_err(|e| e.to_string())
        })
        .as_ref()
        .map_err(|e| bad(e.clone()))
}

impl Pusher {
    /// A Pusher with the given options, at the model's zero state.
    pub fn new(options: PusherOptions) -> Result<Self, EnvError> {
        if options.substeps == 0 {
            return Err(EnvError::BadOption(
                "pusher substeps is 0: expected at least 1".into(),
            ));
        }
        let mut description = model()?.clone();
        let link = |name: &str| {
            description
                .link_index(name)
                .ok_or_else(|| bad(format!("no link '{name}'")))
        };
        let links = PusherLinks {
            tips_arm: link("tips_arm")?,
            object: link("object")?,
            goal: link("goal")?,
        };
        let table = StaticInfo {
            name: "table".into(),
            shape: Shape::Plane,
            friction: 0.0,
            pose: Transform {
                translation: [0.0, 0.5, PUSHER_TABLE_Z],
                rotation: [0.0, 0.0, 0.0, 1.0],
            },
        };
        let chain = options.engine == EngineKind::Chain;
        // The chain engine's reference touches nothing: the arm's links and the object do not
        // collide with each other either.
        description.self_collision &= !chain;
        let params = SimParameters {
            dt: PUSHER_DT,
            substeps: options.substeps,
            gravity: [0.0; 3],
            engine: options.engine,
            integrator: if chain || options.integrator == PusherIntegrator::Euler {
                Integrator::Euler
            } else {
                Integrator::Rk4
            },
        };
        let sim = Simulation::with_surroundings(
            description,
            Surroundings {
                objects: Vec::new(),
                statics: if chain { Vec::new() } else { vec![table] },
                contacts: if chain {
                    ContactModel::Rigid
                } else {
                    options.contacts.model()
                },
            },
            params,
        )
        .map_err(|e| bad(e.to_string()))?;
        if sim.dof() != PUSHER_NV {
            return Err(bad(format!(
                "{} joint coordinates: expected {PUSHER_NV}",
                sim.dof()
            )));
        }
        let mut env = Pusher {
            sim,
            options,
            rng: rng_from_seed(0),
            q: [0.0; PUSHER_NV],
            qd: [0.0; PUSHER_NV],
            controls: [0.0; PUSHER_NV],
            links,
            touching: false,
            observation_space: BoxSpace::uniform(23, f64::NEG_INFINITY, f64::INFINITY),
            action_space: BoxSpace::uniform(7, -PUSHER_TORQUE_LIMIT, PUSHER_TORQUE_LIMIT),
        };
        env.read_state();
        Ok(env)
    }

    /// The simulation underneath.
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// Sets the state in MuJoCo's order: `qpos` and `qvel` of 11 each (7 arm joints, then
    /// `obj_slidey`, `obj_slidex`, `goal_slidey`, `goal_slidex`).
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<(), EnvError> {
        if qpos.len() != PUSHER_NV || qvel.len() != PUSHER_NV {
            return Err(EnvError::BadState(format!(
                "pusher state has {} positions and {} speeds: expected {PUSHER_NV} of each (7 arm joints, obj_slidey, obj_slidex, goal_slidey, goal_slidex)",
                qpos.len(),
                qvel.len()
            )));
        }
        self.sim
            .set_state(qpos, qvel)
            .map_err(|e| EnvError::BadState(format!("pusher: {e}")))?;
        self.touching = false;
        self.read_state();
        Ok(())
    }

    fn read_state(&mut self) {
        self.sim.q_into(&mut self.q);
        self.sim.qd_into(&mut self.qd);
    }

    /// `qpos` in MuJoCo's order.
    pub fn qpos(&self) -> [f64; PUSHER_NV] {
        self.q
    }

    /// `qvel` in MuJoCo's order.
    pub fn qvel(&self) -> [f64; PUSHER_NV] {
        self.qd
    }

    /// World position of `tips_arm`'s frame.
    pub fn tips_arm(&self) -> [f64; 3] {
        self.sim.link_pose(self.links.tips_arm).translation
    }

    /// World position of the object's frame.
    pub fn object(&self) -> [f64; 3] {
        self.sim.link_pose(self.links.object).translation
    }

    /// World position of the goal's frame.
    pub fn goal(&self) -> [f64; 3] {
        self.sim.link_pose(self.links.goal).translation
    }

    /// Whether an arm link touched the object in the last physics step.
    pub fn touching(&self) -> bool {
        self.touching
    }

    fn arm_touches_object(&self) -> bool {
        let object = BodyRef::Link(self.links.object);
        self.sim.contacts().iter().any(|c| {
            c.depth > -PUSHER_PAIR_MARGIN
                && c.bodies.contains(&object)
                && c.bodies
                    .iter()
                    .any(|b| matches!(b, BodyRef::Link(i) if *i != self.links.object))
        })
    }

    /// Writes the observation of the current state.
    pub fn observe(&self, obs: &mut [f64]) {
        obs[..ARM_DOF].copy_from_slice(&self.q[..ARM_DOF]);
        obs[ARM_DOF..2 * ARM_DOF].copy_from_slice(&self.qd[..ARM_DOF]);
        obs[14..17].copy_from_slice(&self.tips_arm());
        obs[17..20].copy_from_slice(&self.object());
        obs[20..23].copy_from_slice(&self.goal());
    }

    /// `[reward_near, reward_dist, reward_ctrl]` of the current state after `action`.
    fn reward_terms_of(&self, action: &[f64]) -> [f64; 3] {
        let (tip, object, goal) = (self.tips_arm(), self.object(), self.goal());
        let norm = |a: [f64; 3], b: [f64; 3]| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        [
            -PUSHER_NEAR_WEIGHT * norm(object, tip),
            -PUSHER_DIST_WEIGHT * norm(object, goal),
            -PUSHER_CTRL_WEIGHT * action.iter().map(|a| a * a).sum::<f64>(),
        ]
    }

    /// One environment step without the action-space check: the recorded cases send actions
    /// outside `[-2, 2]`, which the model clips. Returns `[reward_near, reward_dist, reward_ctrl]`.
    pub fn step_unchecked(&mut self, action: &[f64]) -> Result<[f64; 3], EnvError> {
        self.step_observed(action, |_| {})
    }

    /// [`Self::step_unchecked`], with `before_last` shown the simulation at the start of the
    /// last of its physics steps: where MuJoCo's `xpos` is after `mj_step` (it computes the
    /// kinematics before integrating, and Gymnasium calls no `mj_forward` after it), so where
    /// Pusher-v5 reads its body positions.
    fn step_observed(
        &mut self,
        action: &[f64],
        mut before_last: impl FnMut(&Simulation),
    ) -> Result<[f64; 3], EnvError> {
        if action.len() != ARM_DOF || !action.iter().all(|a| a.is_finite()) {
            return Err(EnvError::BadState(format!(
                "pusher action {action:?}: expected 7 finite torques"
            )));
        }
        for (c, a) in self.controls.iter_mut().zip(action) {
            *c = a.clamp(-PUSHER_TORQUE_LIMIT, PUSHER_TORQUE_LIMIT);
        }
        for k in 0..PUSHER_FRAME_SKIP {
            if k + 1 == PUSHER_FRAME_SKIP {
                before_last(&self.sim);
            }
            self.sim
                .step(&self.controls)
                .map_err(|e| EnvError::BadState(format!("pusher: {e}")))?;
        }
        self.touching = self.arm_touches_object();
        self.read_state();
        if !self.q.iter().chain(&self.qd).all(|v| v.is_finite()) {
            return Err(EnvError::BadOption(format!(
                "pusher: the physics diverged (a joint state became non-finite) with substeps = {}: use more substeps",
                self.options.substeps
            )));
        }
        Ok(self.reward_terms_of(action))
    }
}

impl Env for Pusher {
    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    fn reward_terms(&self) -> &'static [&'static str] {
        &["reward_near", "reward_dist", "reward_ctrl"]
    }

    fn reset_into(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        if let Some(s) = seed {
            self.rng = rng_from_seed(s);
        }
        let r = &mut self.rng;
        let slides = loop {
            let s = [uniform(r, -0.3, 0.0), uniform(r, -0.2, 0.2)];
            if s[0].hypot(s[1]) > PUSHER_RESET_MIN_DISTANCE {
                break s;
            }
        };
        let mut qpos = [0.0; PUSHER_NV];
        qpos[7] = slides[0];
        qpos[8] = slides[1];
        let mut qvel = [0.0; PUSHER_NV];
        for v in qvel.iter_mut().take(ARM_DOF) {
            *v = uniform(r, -PUSHER_RESET_SPEED, PUSHER_RESET_SPEED);
        }
        self.set_state(&qpos, &qvel)?;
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
        let t = self.step_unchecked(action)?;
        terms.copy_from_slice(&t);
        self.observe(obs);
        Ok(StepInfo {
            reward: t[0] + t[1] + t[2],
            terminated: false,
            truncated: false,
            success: None,
        })
    }

    fn snapshot(&self) -> EnvSnapshot {
        EnvSnapshot {
            state: self.q.iter().chain(&self.qd).copied().collect(),
            rng: self.rng.clone(),
            elapsed: 0,
            engine: self.sim.history(),
        }
    }

    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        let s = &snapshot.state;
        if s.len() != 2 * PUSHER_NV {
            return Err(EnvError::BadState(format!(
                "pusher snapshot has {} values: expected {}",
                s.len(),
                2 * PUSHER_NV
            )));
        }
        // What follows a restore depends on the snapshot alone, whichever env it lands in: the
        // engine's history where the snapshot has one that agrees with its state (a caller may
        // edit the state), the contact pairs and warm-start impulses the next step reads, so the
        // steps continue bit for bit; else the state alone, the contacts started afresh.
        let (q, qd) = s.split_at(PUSHER_NV);
        let resumed = self
            .sim
            .resume(snapshot.engine.as_ref(), |sim| sim.set_state(q, qd))
            .map_err(|e| EnvError::BadState(format!("pusher: {e}")));
        self.read_state();
        self.touching = resumed? && self.arm_touches_object();
        self.rng = snapshot.rng.clone();
        Ok(())
    }

    fn action_names(&self) -> Vec<String> {
        self.sim
            .description()
            .movable_joints()
            .take(ARM_DOF)
            .map(|j| j.name.clone())
            .collect()
    }

    fn observation_names(&self) -> Vec<String> {
        let joints = self.action_names();
        let mut names: Vec<String> = joints.iter().map(|j| format!("qpos_{j}")).collect();
        names.extend(joints.iter().map(|j| format!("qvel_{j}")));
        for body in ["tips_arm", "object", "goal"] {
            names.extend(["x", "y", "z"].map(|a| format!("{body}_{a}")));
        }
        names
    }

    fn scene(&self) -> Option<Scene<'_>> {
        let (object, goal) = (self.object(), self.goal());
        let mut markers = vec![
            Marker {
                name: "object",
                shape: MarkerShape::Point(object),
                radius: 0.05,
                rgba: [0.9, 0.9, 0.9, 1.0],
                trail: true,
            },
            Marker {
                name: "goal",
                shape: MarkerShape::Point(goal),
                radius: 0.08,
                rgba: [0.9, 0.2, 0.2, 1.0],
                trail: false,
            },
            Marker {
                name: "end_effector",
                shape: MarkerShape::Point(self.tips_arm()),
                radius: 0.012,
                rgba: [0.0, 0.8, 0.6, 1.0],
                trail: true,
            },
        ];
        let h = 1.0;
        let z = PUSHER_TABLE_Z;
        let corners = [
            [-h, 0.5 - h, z],
            [h, 0.5 - h, z],
            [h, 0.5 + h, z],
            [-h, 0.5 + h, z],
        ];
        for (k, name) in ["table_s", "table_e", "table_n", "table_w"]
            .into_iter()
            .enumerate()
        {
            markers.push(Marker {
                name,
                shape: MarkerShape::Segment(corners[k], corners[(k + 1) % 4]),
                radius: 0.005,
                rgba: [0.47, 0.47, 0.47, 1.0],
                trail: false,
            });
        }
        // The arm's contacts (with the object or the table); the object always rests on the
        // table, so that contact is left out.
        let object = self.links.object;
        let contacts: Vec<[f64; 3]> = self
            .sim
            .contacts()
            .iter()
            .filter(|c| {
                c.depth > -PUSHER_PAIR_MARGIN
                    && c.bodies
                        .iter()
                        .any(|b| matches!(b, BodyRef::Link(i) if *i != object))
            })
            .map(|c| c.point)
            .collect();
        markers.push(Marker {
            name: "contacts",
            shape: MarkerShape::Points(contacts),
            radius: 0.008,
            rgba: [1.0, 0.85, 0.1, 1.0],
            trail: false,
        });
        let touching = if self.touching { 1.0 } else { 0.0 };
        let d = self.reward_terms_of(&[]);
        Some(Scene {
            robot: Some(&self.sim),
            markers,
            series: vec![("distance", -d[1]), ("contact", touching)],
        })
    }
}

/// One recorded Pusher-v5 case (`pusher_v5_mujoco.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PusherCase {
    /// How its actions were made (`uniform`, `sinusoid`, `saturating`, `scripted`).
    pub kind: String,
    /// MuJoCo's `qpos` at the start (11).
    pub initial_qpos: Vec<f64>,
    /// MuJoCo's `qvel` at the start (11).
    pub initial_qvel: Vec<f64>,
    /// The actions (7 each).
    pub actions: Vec<Vec<f64>>,
    /// What the environment reported after each action.
    pub steps: Vec<PusherStep>,
}

/// What Pusher-v5 reports after one step.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PusherStep {
    /// The observation (23).
    pub obs: Vec<f64>,
    /// The reward.
    pub reward: f64,
    /// Its terms.
    pub reward_near: f64,
    /// ...
    pub reward_dist: f64,
    /// ...
    pub reward_ctrl: f64,
    /// `qpos` (11).
    pub qpos: Vec<f64>,
    /// `qvel` (11).
    pub qvel: Vec<f64>,
    /// World position of `tips_arm`.
    pub tips_arm: Vec<f64>,
    /// World position of the object.
    pub object: Vec<f64>,
    /// World position of the goal.
    pub goal: Vec<f64>,
    /// Whether an arm geom touched the object in the step's last physics step.
    pub contact: bool,
}

/// A file of recorded Pusher cases.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PusherFile {
    /// What recorded them.
    pub source: String,
    /// About the layout.
    pub note: String,
    /// The cases.
    pub cases: Vec<PusherCase>,
}

/// Replays a recorded case: the state set as MuJoCo's, then every action; what sacsim's Pusher
/// reports after each step, in the case file's layout.
pub fn rollout_pusher(case: &PusherCase, options: PusherOptions) -> Result<PusherCase, EnvError> {
    Ok(replay(case, options)?.0)
}

/// `tips_arm` and `object` after a step where MuJoCo's `xpos` puts them: at the start of the
/// step's last physics step ([`Pusher::step_observed`]).
type AsMujocoReports = [[f64; 3]; 2];

/// [`rollout_pusher`], and after each step its [`AsMujocoReports`].
fn replay(
    case: &PusherCase,
    options: PusherOptions,
) -> Result<(PusherCase, Vec<AsMujocoReports>), EnvError> {
    let mut env = Pusher::new(options)?;
    env.set_state(&case.initial_qpos, &case.initial_qvel)?;
    let mut obs = vec![0.0; 23];
    let mut steps = Vec::with_capacity(case.actions.len());
    let mut as_mujoco = Vec::with_capacity(case.actions.len());
    let links = env.links;
    for a in &case.actions {
        let mut seen = [[0.0; 3]; 2];
        let [near, dist, ctrl] = env.step_observed(a, |sim| {
            seen = [links.tips_arm, links.object].map(|l| sim.link_pose(l).translation);
        })?;
        as_mujoco.push(seen);
        env.observe(&mut obs);
        steps.push(PusherStep {
            obs: obs.clone(),
            reward: near + dist + ctrl,
            reward_near: near,
            reward_dist: dist,
            reward_ctrl: ctrl,
            qpos: env.qpos().to_vec(),
            qvel: env.qvel().to_vec(),
            tips_arm: env.tips_arm().to_vec(),
            object: env.object().to_vec(),
            goal: env.goal().to_vec(),
            contact: env.touching(),
        });
    }
    let replayed = PusherCase {
        kind: case.kind.clone(),
        initial_qpos: case.initial_qpos.clone(),
        initial_qvel: case.initial_qvel.clone(),
        actions: case.actions.clone(),
        steps,
    };
    Ok((replayed, as_mujoco))
}

/// How close sacsim's Pusher comes to a recorded case.
#[derive(Debug, Clone)]
pub struct PusherFidelity {
    /// Distance of `tips_arm` from the reference's after each step (m).
    pub tip_errors: Vec<f64>,
    /// Mean distance of `tips_arm` from the reference's over the steps (m).
    pub mean_tip_error: f64,
    /// Largest such distance (m).
    pub max_tip_error: f64,
    /// Distance of the object's final position from the reference's (m).
    pub object_error: f64,
    /// How far the reference moved the object (m).
    pub object_moved: f64,
    /// sacsim's return.
    pub episode_return: f64,
    /// The reference's.
    pub reference_return: f64,
    /// Whether the arm touched the object in the reference.
    pub pushes: bool,
    /// Steps on which sacsim's arm touches the object ([`Pusher::touching`]) where the
    /// reference's does (its `contact` flag).
    pub touches_agreeing: usize,
    /// Steps on which one of the two touches and the other does not.
    pub touches_disagreeing: usize,
}

/// Replays `case` and compares it with what the reference recorded. The positions compare at
/// the instant the recording's are from: MuJoCo's `xpos` after `mj_step` is the kinematics of
/// the start of its last physics step, 0.01 s before the state sacsim's Pusher observes (a
/// quirk of Pusher-v5: 1-24 mm on the recorded cases; the returns compare as each env
/// computes them).
pub fn pusher_fidelity(
    case: &PusherCase,
    options: PusherOptions,
) -> Result<PusherFidelity, EnvError> {
    let (ours, as_mujoco) = replay(case, options)?;
    let dist = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            .sqrt()
    };
    let errors: Vec<f64> = as_mujoco
        .iter()
        .zip(&case.steps)
        .map(|(a, b)| dist(&a[0], &b.tips_arm))
        .collect();
    let n = errors.len().max(1) as f64;
    let last = |c: &PusherCase| c.steps.last().map(|s| s.object.clone()).unwrap_or_default();
    let start = [
        PUSHER_SLIDE_ORIGIN[0] + case.initial_qpos[8],
        PUSHER_SLIDE_ORIGIN[1] + case.initial_qpos[7],
    ];
    let reference_end = last(case);
    Ok(PusherFidelity {
        mean_tip_error: errors.iter().sum::<f64>() / n,
        max_tip_error: errors.iter().copied().fold(0.0, f64::max),
        object_error: as_mujoco
            .last()
            .map_or(0.0, |a| dist(&a[1][..2], &reference_end[..2])),
        object_moved: dist(&start, &reference_end[..2]),
        episode_return: ours.steps.iter().map(|s| s.reward).sum(),
        reference_return: case.steps.iter().map(|s| s.reward).sum(),
        pushes: case.steps.iter().any(|s| s.contact),
        touches_agreeing: ours
            .steps
            .iter()
            .zip(&case.steps)
            .filter(|(a, b)| a.contact && b.contact)
            .count(),
        touches_disagreeing: ours
            .steps
            .iter()
            .zip(&case.steps)
            .filter(|(a, b)| a.contact != b.contact)
            .count(),
        tip_errors: errors,
    })
}

/// The options of the Pusher's parameters, and the parameters bound (defaults included).
pub(crate) fn bind_params(
    params: &crate::EnvParams,
) -> Result<(PusherOptions, crate::EnvParams), EnvError> {
    let mut p = crate::ParamReader::new("pusher", params);
    let options = PusherOptions {
        substeps: p.usize(
            "substeps",
            PUSHER_SUBSTEPS,
            (1, crate::reach::REACH_MAX_REPEAT),
        )?,
        integrator: match p.choice("integrator", "euler", PusherIntegrator::NAMES)? {
            "rapier" => PusherIntegrator::Rapier,
            _ => PusherIntegrator::Euler,
        },
        engine: EngineKind::Rapier,
        contacts: match p.choice("contacts", "mujoco", PusherContacts::NAMES)? {
            "rigid" => PusherContacts::Rigid,
            _ => PusherContacts::MuJoCo,
        },
    };
    Ok((options, p.finish()?))
}

/// Registry entry: `pusher` (alias `Pusher-v5`); parameters `integrator` (`"euler"`, the
/// default, or `"rapier"`: [`PusherIntegrator`]), `substeps` (per 0.01 s physics step, default
/// [`PUSHER_SUBSTEPS`]) and `contacts` (`"mujoco"`, the
/// default, or `"rigid"`: [`PusherContacts`]).
pub(crate) fn registration() -> crate::Registration {
    crate::Registration::new("pusher", |params| {
        let (options, bound) = bind_params(params)?;
        let mut preset = toml::Table::new();
        for (k, v) in [
            ("total_steps", toml::Value::Integer(200_000)),
            ("learning_starts", toml::Value::Integer(5_000)),
            ("actor_lr", toml::Value::Float(1e-3)),
            ("critic_lr", toml::Value::Float(1e-3)),
            ("alpha_lr", toml::Value::Float(1e-3)),
            ("eval_interval", toml::Value::Integer(10_000)),
        ] {
            preset.insert(k.into(), v);
        }
        // 128x128: on three seeds as good as 256x256 within the seeds' spread (README,
        // "Learning"), its worst seed better, and its updates a third of the cost.
        preset.insert(
            "hidden".into(),
            toml::Value::Array(vec![toml::Value::Integer(128), toml::Value::Integer(128)]),
        );
        let mut physics = bound.clone();
        crate::record::add_engine_physics(&mut physics, model()?, options.engine);
        if options.engine == EngineKind::Rapier && options.contacts == PusherContacts::MuJoCo {
            physics.insert(
                crate::record::SOFT_CAPSULE_CYLINDER_KEY.into(),
                toml::Value::String(crate::record::SOFT_CAPSULE_CYLINDER.into()),
            );
        }
        Ok(crate::EnvSpec {
            id: "pusher".into(),
            aliases: vec!["Pusher-v5".into()],
            summary:
                "the Pusher-v5 task: a 7-joint arm pushes an object to a goal, contacts on rapier"
                    .into(),
            source: "built in (crates/envs/src/pusher.rs, assets/urdf/pusher.urdf)".into(),
            obs_dim: 23,
            act_dim: 7,
            max_episode_steps: PUSHER_MAX_EPISODE_STEPS,
            // Gymnasium registers Pusher-v5 with a reward threshold of 0.
            reward_threshold: Some(0.0),
            success_threshold: None,
            physics,
            params: bound,
            sources: vec![crate::SourceFile::new(
                "robot",
                "assets/urdf/pusher.urdf (built in)",
                PUSHER_URDF,
            )],
            preset,
            sac_v_reward_scale: 5.0,
            constructor: std::sync::Arc::new(move || {
                Ok(Box::new(crate::TimeLimit::new(
                    Pusher::new(options)?,
                    PUSHER_MAX_EPISODE_STEPS,
                )))
            }),
        })
    })
    .with_aliases(&["Pusher-v5"])
    .with_reference(crate::golden::PUSHER_REFERENCE)
}
