//! The reach task for any URDF arm, defined by an env spec file (TOML).
//!
//! A spec file names the URDF, the end effector, the control mode and the task's timing, goals,
//! start state and reward; [`load_spec_file`] turns it (with parameter overrides) into an
//! [`EnvSpec`]. The files in `assets/envs/` are compiled in and registered by their `id`.

use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

use sacsim_sim::{JointKind, PositionServo, RobotDescription, SimParameters};

use crate::arm::{Arm, ArmControl};
use crate::rng::{SimRng, rng_from_seed, uniform};
use crate::{
    BoxSpace, Env, EnvError, EnvParams, EnvSnapshot, EnvSpec, Marker, MarkerShape, Registration,
    Scene, SourceFile, StepInfo, TimeLimit, validate_action,
};

/// Default success distance (m), as Gymnasium-Robotics' Fetch tasks and panda-gym.
pub const REACH_DEFAULT_SUCCESS_THRESHOLD: f64 = 0.05;
/// Goal draws tried per reset before the goal is clamped into the box.
const GOAL_TRIES: usize = 10_000;
/// The largest magnitude of any number of a spec file (the physics integrates in f32).
const MAX_MAGNITUDE: f64 = sacsim_sim::MAX_MAGNITUDE;
/// The range of `dt` (s): below it rapier's f32 time step loses the step, above it no arm is
/// integrated stably.
pub const REACH_DT_RANGE: (f64, f64) = (1e-5, 1.0);
/// The most `substeps` and `action_repeat` a spec may ask for (each is a loop per env step).
pub const REACH_MAX_REPEAT: usize = 1_000;
/// The longest episode a spec may declare (evaluation runs whole episodes).
pub const REACH_MAX_EPISODE_STEPS: usize = 1_000_000;
/// The largest `home` coordinate, `start_noise`, `ee_offset` or goal-box coordinate (rad or m):
/// anything larger is not a configuration of an arm.
pub const REACH_MAX_COORDINATE: f64 = 1e3;

/// The spec files and URDFs of `assets/`, compiled in: `(path relative to the project, text)`.
mod embedded {
    include!(concat!(env!("OUT_DIR"), "/embedded_assets.rs"));
}

/// The compiled-in text of a project file such as `assets/urdf/arm7.urdf`.
pub fn embedded_asset(path: &str) -> Option<&'static str> {
    embedded::ASSETS
        .iter()
        .find(|(p, _)| *p == path)
        .map(|(_, t)| *t)
}

/// The compiled-in env spec files (`assets/envs/*.toml`).
pub fn embedded_env_files() -> impl Iterator<Item = (&'static str, &'static str)> {
    embedded::ASSETS
        .iter()
        .copied()
        .filter(|(p, _)| p.starts_with("assets/envs/") && p.ends_with(".toml"))
}

/// How the actions drive the joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlKind {
    /// Action in `[-1, 1]` times each joint's effort limit.
    Torque,
    /// Action mapped onto each joint's range as the target of its PD servo.
    Position,
}

/// A parsed and checked reach spec (with parameter overrides applied).
#[derive(Debug, Clone)]
pub struct ReachSpec {
    /// Env id.
    pub id: String,
    /// One line about it.
    pub summary: String,
    /// The spec file.
    pub source: String,
    /// The robot.
    pub description: RobotDescription,
    /// End-effector link.
    pub end_effector: String,
    /// Point in the end-effector link's frame that must reach the goal (m).
    pub ee_offset: [f64; 3],
    /// Actuated joints (`None`: every movable joint).
    pub joints: Option<Vec<String>>,
    /// Gravity on.
    pub gravity: bool,
    /// Control mode.
    pub control: ControlKind,
    /// Servo stiffness per actuated joint (position control).
    pub stiffness: Vec<f64>,
    /// Servo damping per actuated joint (position control).
    pub damping: Vec<f64>,
    /// The range `[target_min, target_max]` the action maps onto, per actuated joint (position
    /// control; `None`: the joint limits).
    pub targets: Option<Vec<[f64; 2]>>,
    /// Physics step (s).
    pub dt: f64,
    /// Substeps per physics step (rapier's solver substeps, or the chain engine's RK4 steps).
    pub substeps: usize,
    /// The physics engine (`engine = "rapier"`, the default, or `"chain"`; the chain engine
    /// has no position servos).
    pub engine: sacsim_sim::EngineKind,
    /// Physics steps per environment step.
    pub action_repeat: usize,
    /// Episode length.
    pub max_episode_steps: usize,
    /// Success distance (m).
    pub success_threshold: f64,
    /// Mean return counted as solved, if the file gives one.
    pub reward_threshold: Option<f64>,
    /// Weight `w` of `reward_ctrl = -w |a|^2`.
    pub ctrl_weight: f64,
    /// Goals restricted to this box `(min, max)`.
    pub goal_box: Option<([f64; 3], [f64; 3])>,
    /// Home configuration (one value per DoF).
    pub home: Vec<f64>,
    /// Start positions are `home + U(-start_noise, start_noise)`, clipped into the limits.
    pub start_noise: f64,
    /// SAC preset keys.
    pub preset: toml::Table,
    /// `sac-v` reward scale.
    pub sac_v_reward_scale: f64,
    /// The spec file and the robot file, with their text as loaded.
    pub sources: Vec<SourceFile>,
    /// The object, table and goal region of a push task (`kind = "push"`); `None` for reach.
    pub push: Option<crate::push::PushSpec>,
}

/// Keys a spec file may hold; every one but `id`, `summary`, `kind` and `[sac]` can also be
/// given as an `[env]` parameter.
const KEYS: &[&str] = &[
    "id",
    "summary",
    "kind",
    "urdf",
    "robot",
    "end_effector",
    "ee_offset",
    "joints",
    "gravity",
    "control",
    "stiffness",
    "damping",
    "target_min",
    "target_max",
    "dt",
    "substeps",
    "engine",
    "action_repeat",
    "max_episode_steps",
    "success_threshold",
    "reward_threshold",
    "ctrl_weight",
    "goal_box_min",
    "goal_box_max",
    "home",
    "start_noise",
    "sac",
    "sac_v_reward_scale",
];

pub(crate) struct Reader<'a> {
    source: &'a str,
    table: &'a toml::Table,
}

impl Reader<'_> {
    pub(crate) fn has(&self, key: &str) -> bool {
        self.table.contains_key(key)
    }

    pub(crate) fn bad(&self, key: &str, message: impl Into<String>) -> EnvError {
        EnvError::BadSpec {
            source_name: self.source.to_string(),
            key: key.to_string(),
            message: message.into(),
        }
    }

    pub(crate) fn string(&self, key: &str) -> Result<Option<String>, EnvError> {
        match self.table.get(key) {
            None => Ok(None),
            Some(toml::Value::String(s)) => Ok(Some(s.clone())),
            Some(v) => Err(self.bad(key, format!("is {v}: expected a string"))),
        }
    }

    fn required_string(&self, key: &str, what: &str) -> Result<String, EnvError> {
        self.string(key)?
            .ok_or_else(|| self.bad(key, format!("missing: expected {what}")))
    }

    pub(crate) fn number(&self, key: &str) -> Result<Option<f64>, EnvError> {
        let v = match self.table.get(key) {
            None => return Ok(None),
            Some(toml::Value::Float(f)) if f.is_finite() => *f,
            Some(toml::Value::Integer(i)) => *i as f64,
            Some(v) => return Err(self.bad(key, format!("is {v}: expected a finite number"))),
        };
        if v.abs() > MAX_MAGNITUDE {
            return Err(self.bad(
                key,
                format!("is {v:e}: expected a magnitude of at most {MAX_MAGNITUDE:e}"),
            ));
        }
        Ok(Some(v))
    }

    /// A number in `[lo, hi]` (`lo` excluded when `open_low`), `default` when absent.
    fn ranged(
        &self,
        key: &str,
        default: f64,
        (lo, hi): (f64, f64),
        open_low: bool,
    ) -> Result<f64, EnvError> {
        let v = self.number(key)?.unwrap_or(default);
        let above = if open_low { v > lo } else { v >= lo };
        if above && v <= hi {
            Ok(v)
        } else {
            let low = if open_low { ">" } else { ">=" };
            Err(self.bad(
                key,
                format!("is {v:e}: expected a number {low} {lo:e} and <= {hi:e}"),
            ))
        }
    }

    fn count(&self, key: &str, default: usize, max: usize) -> Result<usize, EnvError> {
        match self.table.get(key) {
            None => Ok(default),
            Some(toml::Value::Integer(i)) if *i >= 1 && *i as u64 <= max as u64 => Ok(*i as usize),
            Some(v) => Err(self.bad(
                key,
                format!("is {v}: expected a whole number from 1 to {max}"),
            )),
        }
    }

    fn boolean(&self, key: &str, default: bool) -> Result<bool, EnvError> {
        match self.table.get(key) {
            None => Ok(default),
            Some(toml::Value::Boolean(b)) => Ok(*b),
            Some(v) => Err(self.bad(key, format!("is {v}: expected true or false"))),
        }
    }

    pub(crate) fn numbers(&self, key: &str) -> Result<Option<Vec<f64>>, EnvError> {
        match self.table.get(key) {
            None => Ok(None),
            Some(toml::Value::Array(a)) => a
                .iter()
                .map(|v| match v {
                    toml::Value::Float(f) if f.is_finite() && f.abs() <= MAX_MAGNITUDE => Ok(*f),
                    toml::Value::Integer(i) if (*i as f64).abs() <= MAX_MAGNITUDE => {
                        Ok(*i as f64)
                    }
                    other => Err(self.bad(
                        key,
                        format!(
                            "holds {other}: expected finite numbers of magnitude at most {MAX_MAGNITUDE:e}"
                        ),
                    )),
                })
                .collect::<Result<Vec<_>, _>>()
                .map(Some),
            Some(v) => Err(self.bad(key, format!("is {v}: expected a list of numbers"))),
        }
    }

    pub(crate) fn vec3(&self, key: &str) -> Result<Option<[f64; 3]>, EnvError> {
        match self.numbers(key)? {
            None => Ok(None),
            Some(v) if v.len() == 3 => Ok(Some([v[0], v[1], v[2]])),
            Some(v) => Err(self.bad(
                key,
                format!("has {} numbers: expected 3 (x, y, z)", v.len()),
            )),
        }
    }

    /// Three coordinates (m), each of magnitude at most [`REACH_MAX_COORDINATE`].
    fn coordinates3(&self, key: &str) -> Result<Option<[f64; 3]>, EnvError> {
        let v = self.vec3(key)?;
        if let Some(c) = v.iter().flatten().find(|c| c.abs() > REACH_MAX_COORDINATE) {
            return Err(self.bad(
                key,
                format!("holds {c:e}: expected coordinates of magnitude at most {REACH_MAX_COORDINATE:e} m"),
            ));
        }
        Ok(v)
    }

    /// A number for every actuated joint, or one number for all.
    fn per_joint(&self, key: &str, n: usize) -> Result<Option<Vec<f64>>, EnvError> {
        if let Some(toml::Value::Float(_) | toml::Value::Integer(_)) = self.table.get(key) {
            let v = self.number(key)?.expect("present");
            return Ok(Some(vec![v; n]));
        }
        match self.numbers(key)? {
            None => Ok(None),
            Some(v) if v.len() == n => Ok(Some(v)),
            Some(v) => Err(self.bad(
                key,
                format!(
                    "has {} numbers: expected one number or {n} (one per actuated joint)",
                    v.len()
                ),
            )),
        }
    }
}

/// The 1-based line of byte `offset` in `text` (an offset at column 0 is on the line it starts).
fn line_of(text: &str, offset: usize) -> usize {
    let end = text.floor_char_boundary(offset.min(text.len()));
    text[..end].matches('\n').count() + 1
}

/// Joins `relative` onto `dir` and removes `.` and `..` (without touching the file system).
fn normalize(dir: &Path, relative: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in dir.join(relative).components() {
        match c {
            Component::ParentDir => {
                // Pop a name, never a `..` already kept (a relative path climbing out of its
                // start keeps every `..`) nor the root.
                match out.components().next_back() {
                    Some(Component::Normal(_)) => {
                        out.pop();
                    }
                    Some(Component::RootDir | Component::Prefix(_)) => {}
                    _ => out.push(".."),
                }
            }
            Component::CurDir => {}
            other => out.push(other.as_os_str()),
        }
    }
    out
}

/// Reads a URDF named by a spec file: compiled-in project assets first (for the built-in
/// specs), then the file system, with `package://` resolved by
/// [`sacsim_sim::resolve_resource`].
fn load_urdf(
    reader: &Reader,
    key: &str,
    uri: &str,
    spec_dir: &Path,
    from: &RobotFrom,
) -> Result<(RobotDescription, SourceFile), EnvError> {
    let path = if uri.starts_with("package://") || uri.starts_with("file://") {
        sacsim_sim::resolve_resource(uri, spec_dir)
    } else {
        normalize(spec_dir, Path::new(uri))
    };
    let to_err = |e: sacsim_sim::UrdfError| reader.bad(key, e.to_string());
    let base = path.parent().unwrap_or(Path::new("."));
    let source = |text: &str, label: String| SourceFile::new("robot", label, text);
    match from {
        RobotFrom::Given(file) => {
            // A run's saved copy: its text, read as if at the path the spec names (meshes
            // resolve from there).
            let d =
                RobotDescription::from_str_with_base(&file.text, &path, base).map_err(to_err)?;
            return Ok((d, file.clone()));
        }
        RobotFrom::Embedded => {
            if let Some(text) = path.to_str().and_then(embedded_asset) {
                let d = RobotDescription::from_str_with_base(text, &path, base).map_err(to_err)?;
                return Ok((d, source(text, format!("{} (built in)", path.display()))));
            }
        }
        RobotFrom::Disk => {}
    }
    let text = std::fs::read_to_string(&path).map_err(|_| {
        reader.bad(
            key,
            format!(
                "'{uri}' resolves to {}, which is not a file (paths are relative to the spec file)",
                path.display()
            ),
        )
    })?;
    let d = RobotDescription::from_str_with_base(&text, &path, base).map_err(to_err)?;
    Ok((d, source(&text, path.display().to_string())))
}

/// Where a spec's robot file comes from.
enum RobotFrom {
    /// The file system.
    Disk,
    /// The compiled-in assets first (the built-in specs), then the file system.
    Embedded,
    /// This text (a run's saved copy).
    Given(SourceFile),
}

/// Parses spec-file text. `source` names it in errors and resolves relative paths;
/// `embedded` lets the URDF come from the compiled-in assets.
pub fn parse_spec(
    text: &str,
    source: &Path,
    params: &EnvParams,
    embedded: bool,
) -> Result<ReachSpec, EnvError> {
    let from = if embedded {
        RobotFrom::Embedded
    } else {
        RobotFrom::Disk
    };
    parse_spec_from(text, source, params, from)
}

fn parse_spec_from(
    text: &str,
    source: &Path,
    params: &EnvParams,
    robot_from: RobotFrom,
) -> Result<ReachSpec, EnvError> {
    let source_name = source.display().to_string();
    let mut table: toml::Table = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start));
        EnvError::BadSpec {
            source_name: source_name.clone(),
            key: line.map_or("toml".into(), |l| format!("line {l}")),
            message: e.message().to_string(),
        }
    })?;
    let bad = |key: &str, message: String| EnvError::BadSpec {
        source_name: source_name.clone(),
        key: key.to_string(),
        message,
    };
    let known = |k: &str| KEYS.contains(&k) || crate::push::PUSH_KEYS.contains(&k);
    for k in table.keys() {
        if !known(k) {
            return Err(bad(
                k,
                format!(
                    "unknown key (expected one of: {}; a push task adds: {})",
                    KEYS.join(", "),
                    crate::push::PUSH_KEYS.join(", ")
                ),
            ));
        }
    }
    for (k, v) in params {
        if matches!(k.as_str(), "id" | "summary" | "kind" | "sac") || !known(k) {
            return Err(bad(
                &format!("[env] {k}"),
                format!(
                    "is not a parameter of a reach env (parameters: {})",
                    KEYS.iter()
                        .filter(|k| !matches!(**k, "id" | "summary" | "kind" | "sac"))
                        .copied()
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        table.insert(k.clone(), v.clone());
    }
    let r = Reader {
        source: &source_name,
        table: &table,
    };
    let push_kind = match r.string("kind")?.as_deref() {
        None | Some("reach") => false,
        Some("push") => true,
        Some(kind) => {
            return Err(r.bad(
                "kind",
                format!("is \"{kind}\": expected \"reach\" or \"push\""),
            ));
        }
    };
    if !push_kind && let Some(k) = crate::push::PUSH_KEYS.iter().find(|k| r.has(k)) {
        return Err(r.bad(k, "applies to kind = \"push\" only"));
    }
    if push_kind && let Some(k) = ["goal_box_min", "goal_box_max"].iter().find(|k| r.has(k)) {
        return Err(r.bad(
            k,
            "applies to kind = \"reach\": a push task's goal is a region on the table (goal_min, goal_max)",
        ));
    }
    let push = if push_kind {
        Some(crate::push::parse(&r)?)
    } else {
        None
    };
    let id = r.required_string("id", "the env's id, such as \"reach-myarm\"")?;
    if id.is_empty() || id.contains(char::is_whitespace) {
        return Err(r.bad("id", format!("is \"{id}\": expected a name without spaces")));
    }
    let spec_dir = source.parent().unwrap_or(Path::new("."));
    // `urdf` names a URDF file; `robot` a URDF or an MJCF file (chosen by content).
    let (key, urdf) = match (r.string("urdf")?, r.string("robot")?) {
        (Some(_), Some(_)) => {
            return Err(r.bad(
                "robot",
                "and urdf are both given: expected one robot file (robot = \"arm.xml\" for URDF or MJCF, or urdf = \"arm.urdf\")",
            ));
        }
        (Some(u), None) => ("urdf", u),
        (None, Some(u)) => ("robot", u),
        (None, None) => (
            "urdf",
            r.required_string(
                "urdf",
                "the robot's URDF file, relative to the spec file (or robot = \"arm.xml\" for an MJCF model)",
            )?,
        ),
    };
    let (description, robot_file) = load_urdf(&r, key, &urdf, spec_dir, &robot_from)?;
    let end_effector = r.required_string("end_effector", "the name of the end-effector link")?;
    let err = |key: &str, message: String| r.bad(key, message);
    crate::arm::end_effector_index(&description, &end_effector, &err)?;
    let joints = match table.get("joints") {
        None => None,
        Some(toml::Value::Array(a)) => Some(
            a.iter()
                .map(|v| {
                    v.as_str()
                        .map(str::to_string)
                        .ok_or_else(|| r.bad("joints", format!("holds {v}: expected joint names")))
                })
                .collect::<Result<Vec<_>, _>>()?,
        ),
        Some(v) => return Err(r.bad("joints", format!("is {v}: expected a list of joint names"))),
    };
    let dof = description.dof();
    let movable: Vec<&sacsim_sim::JointInfo> = description.movable_joints().collect();
    let actuated: Vec<&sacsim_sim::JointInfo> =
        crate::arm::actuated_joints(&description, joints.as_deref(), &err)?
            .into_iter()
            .map(|i| movable[i])
            .collect();
    let control = match r.string("control")?.as_deref() {
        None | Some("torque") => ControlKind::Torque,
        Some("position") => ControlKind::Position,
        Some(other) => {
            return Err(r.bad(
                "control",
                format!("is \"{other}\": expected \"torque\" or \"position\""),
            ));
        }
    };
    let engine = match r.string("engine")?.as_deref() {
        None => sacsim_sim::EngineKind::default(),
        Some(name) => sacsim_sim::EngineKind::parse(name).ok_or_else(|| {
            r.bad(
                "engine",
                format!(
                    "is \"{name}\": expected {}",
                    sacsim_sim::EngineKind::expected()
                ),
            )
        })?,
    };
    if control == ControlKind::Position && !engine.has_position_servos() {
        return Err(r.bad(
            "engine",
            format!(
                "\"{engine}\" has no position servos: use control = \"torque\", or an engine with servos"
            ),
        ));
    }
    let n = actuated.len();
    let (stiffness, damping) = match control {
        ControlKind::Torque => {
            for key in ["stiffness", "damping", "target_min", "target_max"] {
                if table.contains_key(key) {
                    return Err(r.bad(key, "applies to control = \"position\" only"));
                }
            }
            if let Some(j) = actuated.iter().find(|j| j.effort.is_none()) {
                return Err(r.bad(
                    "control",
                    format!(
                        "joint '{}' has no effort limit: torque control scales the action by <limit effort> (add it to the URDF)",
                        j.name
                    ),
                ));
            }
            (Vec::new(), Vec::new())
        }
        ControlKind::Position => {
            // Joints without position limits are refused by the arm itself (the probe below).
            let kp = r.per_joint("stiffness", n)?.ok_or_else(|| {
                r.bad(
                    "stiffness",
                    "missing: position control needs the servo stiffness (N m/rad)",
                )
            })?;
            let kd = r.per_joint("damping", n)?.ok_or_else(|| {
                r.bad(
                    "damping",
                    "missing: position control needs the servo damping (N m s/rad)",
                )
            })?;
            if let Some(v) = kp.iter().find(|v| **v <= 0.0) {
                return Err(r.bad("stiffness", format!("holds {v}: expected values > 0")));
            }
            if let Some(v) = kd.iter().find(|v| **v < 0.0) {
                return Err(r.bad("damping", format!("holds {v}: expected values >= 0")));
            }
            (kp, kd)
        }
    };
    let targets = match (r.per_joint("target_min", n)?, r.per_joint("target_max", n)?) {
        (None, None) => None,
        (Some(lo), Some(hi)) => {
            let mut ranges = Vec::with_capacity(n);
            for ((l, h), j) in lo.iter().zip(&hi).zip(&actuated) {
                crate::arm::check_target_range(&j.name, [j.lower, j.upper], [*l, *h])
                    .map_err(|(key, message)| r.bad(key, message))?;
                ranges.push([*l, *h]);
            }
            Some(ranges)
        }
        (Some(_), None) => {
            return Err(r.bad(
                "target_max",
                "missing: target_min and target_max go together",
            ));
        }
        (None, Some(_)) => {
            return Err(r.bad(
                "target_min",
                "missing: target_min and target_max go together",
            ));
        }
    };
    let home = match r.numbers("home")? {
        None => movable
            .iter()
            .map(|j| j.reference.clamp(j.lower, j.upper))
            .collect::<Vec<_>>(),
        Some(h) => {
            if h.len() != dof {
                return Err(r.bad(
                    "home",
                    format!(
                        "has {} values: expected {dof}, one per movable joint",
                        h.len()
                    ),
                ));
            }
            for (v, j) in h.iter().zip(&movable) {
                if v.abs() > REACH_MAX_COORDINATE {
                    return Err(r.bad(
                        "home",
                        format!(
                            "joint '{}' at {v:e}: expected a magnitude of at most {REACH_MAX_COORDINATE:e}",
                            j.name
                        ),
                    ));
                }
                if *v < j.lower || *v > j.upper {
                    return Err(r.bad(
                        "home",
                        format!(
                            "joint '{}' at {v} is outside its limits [{}, {}]",
                            j.name, j.lower, j.upper
                        ),
                    ));
                }
            }
            h
        }
    };
    let goal_box = match (
        r.coordinates3("goal_box_min")?,
        r.coordinates3("goal_box_max")?,
    ) {
        (None, None) => None,
        (Some(lo), Some(hi)) => {
            if (0..3).any(|k| lo[k] >= hi[k]) {
                return Err(r.bad(
                    "goal_box_min",
                    format!("{lo:?} is not below goal_box_max {hi:?} on every axis"),
                ));
            }
            Some((lo, hi))
        }
        _ => return Err(r.bad("goal_box_min", "goal_box_min and goal_box_max go together")),
    };
    let preset = match table.get("sac") {
        None => toml::Table::new(),
        Some(toml::Value::Table(t)) => t.clone(),
        Some(v) => {
            return Err(r.bad(
                "sac",
                format!("is {v}: expected a table of SAC hyperparameters"),
            ));
        }
    };
    let start_noise = r.ranged("start_noise", 0.1, (0.0, REACH_MAX_COORDINATE), false)?;
    let ctrl_weight = r.ranged("ctrl_weight", 0.0, (0.0, 1e6), false)?;
    let spec = ReachSpec {
        summary: r.string("summary")?.unwrap_or_else(|| {
            if push.is_some() {
                format!(
                    "push an object to a goal with {end_effector} of {}",
                    description.name
                )
            } else {
                format!("reach a goal with {end_effector} of {}", description.name)
            }
        }),
        id,
        source: source_name.clone(),
        ee_offset: r.coordinates3("ee_offset")?.unwrap_or([0.0; 3]),
        gravity: r.boolean("gravity", true)?,
        control,
        stiffness,
        damping,
        targets,
        dt: r.ranged("dt", 0.01, REACH_DT_RANGE, false)?,
        substeps: r.count("substeps", 2, REACH_MAX_REPEAT)?,
        engine,
        action_repeat: r.count("action_repeat", 1, REACH_MAX_REPEAT)?,
        max_episode_steps: r.count("max_episode_steps", 50, REACH_MAX_EPISODE_STEPS)?,
        success_threshold: r.ranged(
            "success_threshold",
            REACH_DEFAULT_SUCCESS_THRESHOLD,
            (0.0, REACH_MAX_COORDINATE),
            true,
        )?,
        reward_threshold: r.number("reward_threshold")?,
        ctrl_weight,
        goal_box,
        home,
        start_noise,
        preset,
        sac_v_reward_scale: r.ranged("sac_v_reward_scale", 20.0, (0.0, 1e6), true)?,
        joints,
        end_effector,
        description,
        sources: vec![
            SourceFile::new("spec", source_name.clone(), text),
            robot_file,
        ],
        push,
    };
    // Build one copy now, so that every error shows at load time, and check the goal box.
    let mut probe = Reach::new(Arc::new(spec.clone()))?;
    if let Some((lo, hi)) = spec.goal_box {
        let mut rng = rng_from_seed(0);
        let inside = (0..2_000)
            .map(|_| {
                probe
                    .sample_reachable(&mut rng)
                    .map(|p| (0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k]))
            })
            .collect::<Result<Vec<bool>, EnvError>>()?
            .into_iter()
            .filter(|inside| *inside)
            .count();
        if inside == 0 {
            return Err(r.bad(
                "goal_box_min",
                format!("the box {lo:?} to {hi:?} holds none of 2000 reachable end-effector positions drawn at random"),
            ));
        }
    }
    if let Some(p) = &spec.push {
        probe.check_push(p, &r)?;
    }
    Ok(spec)
}

impl ReachSpec {
    /// Observation dimension: `cos, sin` per revolute joint, position per prismatic joint,
    /// velocities, end effector, goal, goal minus end effector.
    pub fn obs_dim(&self) -> usize {
        let q: usize = self
            .description
            .movable_joints()
            .map(|j| if j.kind == JointKind::Prismatic { 1 } else { 2 })
            .sum();
        // A push task adds the object's position, orientation and linear velocity.
        q + self.description.dof() + 9 + if self.push.is_some() { 10 } else { 0 }
    }

    /// Every resolved value that defines the task's physics (what a run records).
    pub fn physics(&self) -> EnvParams {
        let f = |v: f64| toml::Value::Float(v);
        let list = |v: &[f64]| toml::Value::Array(v.iter().map(|x| f(*x)).collect());
        let mut p = EnvParams::new();
        p.insert(
            "end_effector".into(),
            toml::Value::String(self.end_effector.clone()),
        );
        p.insert("ee_offset".into(), list(&self.ee_offset));
        if let Some(j) = &self.joints {
            p.insert(
                "joints".into(),
                toml::Value::Array(j.iter().map(|n| toml::Value::String(n.clone())).collect()),
            );
        }
        p.insert("gravity".into(), toml::Value::Boolean(self.gravity));
        let control = match self.control {
            ControlKind::Torque => "torque",
            ControlKind::Position => "position",
        };
        p.insert("control".into(), toml::Value::String(control.into()));
        if self.control == ControlKind::Position {
            p.insert("stiffness".into(), list(&self.stiffness));
            p.insert("damping".into(), list(&self.damping));
            if let Some(t) = &self.targets {
                let lo: Vec<f64> = t.iter().map(|r| r[0]).collect();
                let hi: Vec<f64> = t.iter().map(|r| r[1]).collect();
                p.insert("target_min".into(), list(&lo));
                p.insert("target_max".into(), list(&hi));
            }
        }
        p.insert("dt".into(), f(self.dt));
        p.insert(
            "substeps".into(),
            toml::Value::Integer(self.substeps as i64),
        );
        p.insert(
            "engine".into(),
            toml::Value::String(self.engine.as_str().into()),
        );
        p.insert(
            "action_repeat".into(),
            toml::Value::Integer(self.action_repeat as i64),
        );
        p.insert("success_threshold".into(), f(self.success_threshold));
        p.insert("ctrl_weight".into(), f(self.ctrl_weight));
        if let Some((lo, hi)) = self.goal_box {
            p.insert("goal_box_min".into(), list(&lo));
            p.insert("goal_box_max".into(), list(&hi));
        }
        p.insert("home".into(), list(&self.home));
        p.insert("start_noise".into(), f(self.start_noise));
        if let Some(push) = &self.push {
            crate::push::physics(push, &mut p);
        }
        crate::record::add_engine_physics(&mut p, &self.description, self.engine);
        p
    }

    /// Action dimension: the actuated joints.
    pub fn act_dim(&self) -> usize {
        self.joints
            .as_ref()
            .map_or(self.description.dof(), |j| j.len())
    }

    /// The registry's view of it.
    pub fn into_env_spec(self, params: &EnvParams) -> EnvSpec {
        let shared = Arc::new(self);
        let s = Arc::clone(&shared);
        EnvSpec {
            id: shared.id.clone(),
            aliases: Vec::new(),
            summary: shared.summary.clone(),
            source: shared.source.clone(),
            obs_dim: shared.obs_dim(),
            act_dim: shared.act_dim(),
            max_episode_steps: shared.max_episode_steps,
            reward_threshold: shared.reward_threshold,
            success_threshold: Some(shared.success_threshold),
            params: params.clone(),
            physics: shared.physics(),
            sources: shared.sources.clone(),
            preset: shared.preset.clone(),
            sac_v_reward_scale: shared.sac_v_reward_scale,
            constructor: Arc::new(move || {
                let steps = s.max_episode_steps;
                Ok(Box::new(TimeLimit::new(Reach::new(Arc::clone(&s))?, steps)))
            }),
        }
    }
}

/// Loads an env spec from its text and its robot file's (a run's saved copies), with `params`
/// bound; `source` is the path the spec was read from when the run started (its relative paths,
/// and the robot's meshes, resolve from there).
pub fn load_spec_text(
    text: &str,
    source: &Path,
    robot: &SourceFile,
    params: &EnvParams,
) -> Result<EnvSpec, EnvError> {
    Ok(
        parse_spec_from(text, source, params, RobotFrom::Given(robot.clone()))?
            .into_env_spec(params),
    )
}

/// Loads an env spec file from disk with `params` bound.
pub fn load_spec_file(path: &Path, params: &EnvParams) -> Result<EnvSpec, EnvError> {
    let text = std::fs::read_to_string(path).map_err(|e| EnvError::BadSpec {
        source_name: path.display().to_string(),
        key: "file".into(),
        message: format!("cannot read the env spec file: {e}"),
    })?;
    Ok(parse_spec(&text, path, params, false)?.into_env_spec(params))
}

/// Registrations of the compiled-in spec files, by the `id` inside each.
pub(crate) fn shipped_registrations() -> Vec<Registration> {
    embedded_env_files()
        .map(|(path, text)| {
            let id = toml::from_str::<toml::Table>(text)
                .ok()
                .and_then(|t| t.get("id").and_then(|v| v.as_str()).map(str::to_string))
                .unwrap_or_else(|| {
                    Path::new(path)
                        .file_stem()
                        .map_or(path.to_string(), |s| s.to_string_lossy().into_owned())
                });
            Registration::new(id, move |params| {
                let mut spec =
                    parse_spec(text, Path::new(path), params, true)?.into_env_spec(params);
                spec.source = format!("{path} (built in)");
                Ok(spec)
            })
        })
        .collect()
}

/// A region's corners `min`, `max`, the two others, and its centre: where a push spec is probed.
fn region_points(lo: [f64; 2], hi: [f64; 2]) -> [[f64; 2]; 5] {
    [
        lo,
        hi,
        [lo[0], hi[1]],
        [hi[0], lo[1]],
        [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0],
    ]
}

/// Reach a goal position with an arm's end effector: the task of an env spec file.
///
/// **Observation** (in this order): for each movable joint in file order `cos q, sin q`
/// (revolute and continuous) or `q` (prismatic); every joint velocity; end-effector position
/// (3); goal (3); goal minus end effector (3). All bounds infinite.
///
/// **Action**: one value in `[-1, 1]` per actuated joint (clipped): a fraction of the joint's
/// effort limit (`control = "torque"`) or a target within its range (`"position"`).
///
/// **Reward**: `reward_dist = -|goal - ee|` plus `reward_ctrl = -ctrl_weight |a|^2` (raw action),
/// after the step; `is_success` while the distance is below `success_threshold`.
///
/// **Start**: goal = the end effector at uniformly random joint positions within the limits
/// (continuous joints in `[-pi, pi)`), redrawn until inside the goal box if there is one; then
/// joints at `home + U(-start_noise, start_noise)` clipped into the limits, at rest.
///
/// **Episode end**: never terminates; truncated after `max_episode_steps`.
#[derive(Debug)]
pub struct Reach {
    spec: Arc<ReachSpec>,
    arm: Arm,
    kinds: Vec<JointKind>,
    limits: Vec<[f64; 2]>,
    /// Where the control can put each joint: the joint limits, or the target ranges.
    commanded: Vec<[f64; 2]>,
    goal: [f64; 3],
    rng: SimRng,
    scratch: Vec<f64>,
    zeros: Vec<f64>,
    observation_space: BoxSpace,
    action_space: BoxSpace,
}

impl Reach {
    /// A copy of the task, arm at its home configuration, goal at the origin.
    pub fn new(spec: Arc<ReachSpec>) -> Result<Self, EnvError> {
        let source = spec.source.clone();
        let err = move |key: &str, message: String| EnvError::BadSpec {
            source_name: source.clone(),
            key: key.to_string(),
            message,
        };
        let params = SimParameters {
            dt: spec.dt,
            substeps: spec.substeps,
            gravity: if spec.gravity {
                [0.0, 0.0, -9.81]
            } else {
                [0.0; 3]
            },
            engine: spec.engine,
            ..SimParameters::default()
        };
        let movable: Vec<sacsim_sim::JointInfo> =
            spec.description.movable_joints().cloned().collect();
        let actuated: Vec<&sacsim_sim::JointInfo> = match &spec.joints {
            None => movable.iter().collect(),
            Some(names) => names
                .iter()
                .filter_map(|n| movable.iter().find(|j| &j.name == n))
                .collect(),
        };
        let control = match spec.control {
            ControlKind::Torque => ArmControl::Torque {
                scale: actuated
                    .iter()
                    .map(|j| j.effort.unwrap_or(1.0) / j.gear)
                    .collect(),
            },
            ControlKind::Position => ArmControl::Position {
                ranges: spec.targets.clone(),
                servos: actuated
                    .iter()
                    .enumerate()
                    .map(|(k, j)| PositionServo {
                        stiffness: spec.stiffness[k],
                        damping: spec.damping[k],
                        max_force: j.effort.unwrap_or(f64::INFINITY),
                    })
                    .collect(),
            },
        };
        let arm = Arm::with_surroundings(
            spec.description.clone(),
            spec.push
                .as_ref()
                .map(|p| p.surroundings())
                .unwrap_or_default(),
            params,
            &spec.end_effector,
            spec.ee_offset,
            spec.joints.as_deref(),
            control,
            &err,
        )?;
        let kinds = arm.joint_kinds();
        let limits = arm.joint_limits();
        let commanded = arm.commanded_limits();
        let dof = arm.dof();
        let mut env = Reach {
            observation_space: BoxSpace::uniform(spec.obs_dim(), f64::NEG_INFINITY, f64::INFINITY),
            action_space: BoxSpace::uniform(spec.act_dim(), -1.0, 1.0),
            kinds,
            limits,
            commanded,
            goal: [0.0; 3],
            rng: rng_from_seed(0),
            scratch: vec![0.0; dof],
            zeros: vec![0.0; dof],
            arm,
            spec,
        };
        let home = env.spec.home.clone();
        env.arm.set_state(&home, &env.zeros.clone())?;
        Ok(env)
    }

    /// The arm.
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// The goal.
    pub fn goal(&self) -> [f64; 3] {
        self.goal
    }

    /// The spec.
    pub fn spec(&self) -> &ReachSpec {
        &self.spec
    }

    /// Writes the observation of the current state (what the last `reset` or `step` returned,
    /// or what a `restore` put back).
    pub fn observe_now(&self, obs: &mut [f64]) {
        self.observe(self.arm.end_effector(), obs);
    }

    /// Distance from the end effector to the goal (m).
    pub fn distance(&self) -> f64 {
        self.distance_to(self.arm.end_effector())
    }

    /// Distance from `e` to the goal (m).
    fn distance_to(&self, e: [f64; 3]) -> f64 {
        ((self.goal[0] - e[0]).powi(2)
            + (self.goal[1] - e[1]).powi(2)
            + (self.goal[2] - e[2]).powi(2))
        .sqrt()
    }

    /// The end effector at uniformly random joint positions within the range the control can
    /// put them in (moves the arm; callers set the state afterwards).
    fn sample_reachable(&mut self, rng: &mut SimRng) -> Result<[f64; 3], EnvError> {
        for (q, lim) in self.scratch.iter_mut().zip(&self.commanded) {
            let (lo, hi) = if lim[0].is_finite() && lim[1].is_finite() {
                (lim[0], lim[1])
            } else {
                (-std::f64::consts::PI, std::f64::consts::PI)
            };
            *q = uniform(rng, lo, hi);
        }
        self.arm.set_state(&self.scratch, &self.zeros)?;
        Ok(self.arm.end_effector())
    }

    /// The pushed object's pose and velocities (push tasks; `None` for reach).
    pub fn object_state(&self) -> Option<sacsim_sim::ObjectState> {
        self.spec.push.as_ref().map(|_| self.object())
    }

    /// The object's state (push tasks).
    /// The snapshot's state: q, qd, the goal, then (push) the object's position, orientation,
    /// linear and angular velocity.
    fn state_vector(&self) -> Vec<f64> {
        let mut state = self.arm.q.clone();
        state.extend_from_slice(&self.arm.qd);
        state.extend_from_slice(&self.goal);
        if self.spec.push.is_some() {
            let o = self.object();
            state.extend_from_slice(&o.pose.translation);
            state.extend_from_slice(&o.pose.rotation);
            state.extend_from_slice(&o.linvel);
            state.extend_from_slice(&o.angvel);
        }
        state
    }

    fn object(&self) -> sacsim_sim::ObjectState {
        self.arm
            .simulation()
            .object_state(0)
            .expect("a push task has its object")
    }

    /// Checks a push spec on a built copy: the arm reaches over the start and goal regions,
    /// and the object, wherever in its start region, does not start inside the arm at home.
    fn check_push(&mut self, p: &crate::push::PushSpec, r: &Reader) -> Result<(), EnvError> {
        let z = p.table_height + p.half_height();
        let mut rng = rng_from_seed(0);
        let samples = (0..4_000)
            .map(|_| self.sample_reachable(&mut rng))
            .collect::<Result<Vec<[f64; 3]>, EnvError>>()?;
        for (min, max, (lo, hi)) in [
            ("goal_min", "goal_max", p.goal),
            ("object_start_min", "object_start_max", p.start),
        ] {
            for (k, c) in region_points(lo, hi).iter().enumerate() {
                let target = [c[0], c[1], z];
                let nearest = samples
                    .iter()
                    .map(|s| crate::push::dist3(*s, target))
                    .fold(f64::INFINITY, f64::min);
                if nearest > 0.1 {
                    return Err(r.bad(
                        if k == 1 { max } else { min },
                        format!(
                            "the arm cannot reach {target:?} of the region {lo:?} to {hi:?} at the object's height: the nearest of 4000 random end-effector positions is {nearest:.3} m away"
                        ),
                    ));
                }
            }
        }
        let home = self.spec.home.clone();
        self.arm.set_state(&home, &self.zeros.clone())?;
        let (lo, hi) = p.start;
        for (k, at) in region_points(lo, hi).into_iter().enumerate() {
            self.place_object(p, at[0], at[1])?;
            let zeros = self.zeros.clone();
            self.arm
                .simulation_mut()
                .step(&zeros)
                .map_err(|e| r.bad("object_start_min", e.to_string()))?;
            let inside = self.arm.simulation().contacts().into_iter().find(|c| {
                c.depth > 1e-3
                    && c.bodies.contains(&sacsim_sim::BodyRef::Object(0))
                    && c.bodies
                        .iter()
                        .any(|b| matches!(b, sacsim_sim::BodyRef::Link(_)))
            });
            if let Some(c) = inside {
                let link = c
                    .bodies
                    .iter()
                    .find_map(|b| match b {
                        sacsim_sim::BodyRef::Link(i) => {
                            Some(self.spec.description.links[*i].name.clone())
                        }
                        _ => None,
                    })
                    .unwrap_or_default();
                return Err(r.bad(
                    if k == 1 {
                        "object_start_max"
                    } else {
                        "object_start_min"
                    },
                    format!(
                        "the object at ({:.3}, {:.3}) starts inside the arm's link '{link}' at its home configuration ({:.1} mm deep)",
                        at[0],
                        at[1],
                        1e3 * c.depth
                    ),
                ));
            }
            self.arm.set_state(&home, &self.zeros.clone())?;
        }
        Ok(())
    }

    /// What `replay` draws of a push task: the arm, the table's and the goal region's outlines,
    /// the goal, the object and its trail, and the contact points of the arm while it touches.
    fn push_scene(&self, p: &crate::push::PushSpec) -> Scene<'_> {
        let object = self.object().pose.translation;
        let mut markers = vec![
            Marker {
                name: "goal",
                shape: MarkerShape::Point(self.goal),
                radius: self.spec.success_threshold as f32,
                rgba: [0.9, 0.2, 0.2, 0.5],
                trail: false,
            },
            Marker {
                name: "object",
                shape: MarkerShape::Point(object),
                radius: p.footprint() as f32,
                rgba: [0.2, 0.4, 0.9, 1.0],
                trail: true,
            },
            self.end_effector_marker(),
        ];
        let outline = |(lo, hi): ([f64; 2], [f64; 2]), z: f64| {
            let c = [
                [lo[0], lo[1], z],
                [hi[0], lo[1], z],
                [hi[0], hi[1], z],
                [lo[0], hi[1], z],
            ];
            (0..4).map(move |k| MarkerShape::Segment(c[k], c[(k + 1) % 4]))
        };
        let z = p.table_height;
        for (shape, name) in outline(p.table, z).zip(["table_s", "table_e", "table_n", "table_w"]) {
            markers.push(Marker {
                name,
                shape,
                radius: 0.005,
                rgba: [0.47, 0.47, 0.47, 1.0],
                trail: false,
            });
        }
        for (shape, name) in outline(p.goal, z + 0.001).zip([
            "goal_region_s",
            "goal_region_e",
            "goal_region_n",
            "goal_region_w",
        ]) {
            markers.push(Marker {
                name,
                shape,
                radius: 0.003,
                rgba: [0.9, 0.2, 0.2, 1.0],
                trail: false,
            });
        }
        // The arm's contacts, with the object or the table (the object resting on the table is
        // left out).
        let contacts: Vec<[f64; 3]> = self
            .arm
            .simulation()
            .contacts()
            .iter()
            .filter(|c| {
                c.depth > -1e-3
                    && c.bodies
                        .iter()
                        .any(|b| matches!(b, sacsim_sim::BodyRef::Link(_)))
            })
            .map(|c| c.point)
            .collect();
        markers.push(Marker {
            name: "contacts",
            shape: MarkerShape::Points(contacts),
            radius: 0.008,
            rgba: [1.0, 0.85, 0.0, 1.0],
            trail: false,
        });
        Scene {
            robot: Some(self.arm.simulation()),
            markers,
            series: vec![("object_to_goal", crate::push::dist2(object, self.goal))],
        }
    }

    /// The end effector with its trail, as `replay` draws it.
    fn end_effector_marker(&self) -> Marker {
        Marker {
            name: "end_effector",
            shape: MarkerShape::Point(self.arm.end_effector()),
            radius: 0.012,
            rgba: [0.0, 0.8, 0.6, 1.0],
            trail: true,
        }
    }

    /// Puts the object at rest, upright, at `(x, y)` on the table.
    fn place_object(&mut self, p: &crate::push::PushSpec, x: f64, y: f64) -> Result<(), EnvError> {
        let state = sacsim_sim::ObjectState {
            pose: p.pose_at(x, y),
            linvel: [0.0; 3],
            angvel: [0.0; 3],
        };
        self.arm
            .simulation_mut()
            .set_object_state(0, &state)
            .map_err(|e| EnvError::BadState(e.to_string()))
    }

    /// Writes the observation, `e` being the current end-effector position.
    fn observe(&self, e: [f64; 3], obs: &mut [f64]) {
        let mut k = 0;
        for (q, kind) in self.arm.q.iter().zip(&self.kinds) {
            if *kind == JointKind::Prismatic {
                obs[k] = *q;
                k += 1;
            } else {
                let (s, c) = q.sin_cos();
                obs[k] = c;
                obs[k + 1] = s;
                k += 2;
            }
        }
        for v in &self.arm.qd {
            obs[k] = *v;
            k += 1;
        }
        obs[k..k + 3].copy_from_slice(&e);
        obs[k + 3..k + 6].copy_from_slice(&self.goal);
        for i in 0..3 {
            obs[k + 6 + i] = self.goal[i] - e[i];
        }
        if self.spec.push.is_some() {
            let o = self.object();
            obs[k + 9..k + 12].copy_from_slice(&o.pose.translation);
            obs[k + 12..k + 16].copy_from_slice(&o.pose.rotation);
            obs[k + 16..k + 19].copy_from_slice(&o.linvel);
        }
    }
}

impl Env for Reach {
    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    fn reward_terms(&self) -> &'static [&'static str] {
        if self.spec.push.is_some() {
            &[
                "reward_reach",
                "reward_push",
                "reward_success",
                "reward_ctrl",
            ]
        } else {
            &["reward_dist", "reward_ctrl"]
        }
    }

    fn reset_into(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        if let Some(s) = seed {
            self.rng = rng_from_seed(s);
        }
        let mut rng = std::mem::replace(&mut self.rng, rng_from_seed(0));
        if let Some(p) = self.spec.push.clone() {
            // The goal in its region, the object in its start region at least the minimum
            // distance away, the arm near home.
            let (glo, ghi) = p.goal;
            let z = p.table_height + p.half_height();
            self.goal = [
                uniform(&mut rng, glo[0], ghi[0]),
                uniform(&mut rng, glo[1], ghi[1]),
                z,
            ];
            let (slo, shi) = p.start;
            let mut at = [0.0; 2];
            for _ in 0..GOAL_TRIES {
                at = [
                    uniform(&mut rng, slo[0], shi[0]),
                    uniform(&mut rng, slo[1], shi[1]),
                ];
                if crate::push::dist2([at[0], at[1], z], self.goal) >= p.goal_min_distance {
                    break;
                }
            }
            let noise = self.spec.start_noise;
            for (k, q) in self.scratch.iter_mut().enumerate() {
                let lim = self.limits[k];
                *q = (self.spec.home[k] + uniform(&mut rng, -noise, noise)).clamp(lim[0], lim[1]);
            }
            self.rng = rng;
            self.arm.set_state(&self.scratch, &self.zeros)?;
            self.place_object(&p, at[0], at[1])?;
            // An episode depends on its seed alone, not on the contacts of the one before.
            self.arm.simulation_mut().forget_history();
            self.observe(self.arm.end_effector(), obs);
            return Ok(());
        }
        let mut goal = self.sample_reachable(&mut rng)?;
        if let Some((lo, hi)) = self.spec.goal_box {
            let inside = |p: &[f64; 3]| (0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k]);
            let mut tries = 1;
            while !inside(&goal) && tries < GOAL_TRIES {
                goal = self.sample_reachable(&mut rng)?;
                tries += 1;
            }
            for k in 0..3 {
                goal[k] = goal[k].clamp(lo[k], hi[k]);
            }
        }
        self.goal = goal;
        let noise = self.spec.start_noise;
        for (k, q) in self.scratch.iter_mut().enumerate() {
            let lim = self.limits[k];
            *q = (self.spec.home[k] + uniform(&mut rng, -noise, noise)).clamp(lim[0], lim[1]);
        }
        self.rng = rng;
        self.arm.set_state(&self.scratch, &self.zeros)?;
        self.observe(self.arm.end_effector(), obs);
        Ok(())
    }

    fn step_into(
        &mut self,
        action: &[f64],
        obs: &mut [f64],
        terms: &mut [f64],
    ) -> Result<StepInfo, EnvError> {
        validate_action(&self.action_space, action)?;
        self.arm.act(action, self.spec.action_repeat)?;
        if !self.arm.state_is_finite() {
            // The integration blew up: values that pass their own range checks can still be
            // stiffer than the step integrates (a servo's gains against a link's inertia).
            return Err(EnvError::BadSpec {
                source_name: self.spec.source.clone(),
                key: "dt".into(),
                message: format!(
                    "the physics diverged (a joint state became non-finite) with dt = {}, substeps = {}{}: use a smaller dt or more substeps{}",
                    self.spec.dt,
                    self.spec.substeps,
                    match self.spec.control {
                        ControlKind::Position => format!(
                            ", stiffness = {:?}, damping = {:?}",
                            self.spec.stiffness, self.spec.damping
                        ),
                        ControlKind::Torque => String::new(),
                    },
                    match self.spec.control {
                        ControlKind::Position => ", or softer stiffness and damping",
                        ControlKind::Torque => "",
                    }
                ),
            });
        }
        // One forward-kinematics read serves the reward and the observation.
        let ee = self.arm.end_effector();
        if let Some(p) = &self.spec.push {
            let object = self.object();
            if !object.pose.translation.iter().all(|v| v.is_finite()) {
                return Err(EnvError::BadState(format!(
                    "{}: the object's state became non-finite",
                    self.spec.id
                )));
            }
            let (reach, push, bonus, success) = p.reward(
                ee,
                object.pose.translation,
                self.goal,
                self.spec.success_threshold,
            );
            let reward_ctrl = -self.spec.ctrl_weight * action.iter().map(|a| a * a).sum::<f64>();
            terms[..4].copy_from_slice(&[reach, push, bonus, reward_ctrl]);
            self.observe(ee, obs);
            return Ok(StepInfo {
                reward: reach + push + bonus + reward_ctrl,
                terminated: false,
                truncated: false,
                success: Some(success),
            });
        }
        let dist = self.distance_to(ee);
        let reward_dist = -dist;
        let reward_ctrl = -self.spec.ctrl_weight * action.iter().map(|a| a * a).sum::<f64>();
        terms[0] = reward_dist;
        terms[1] = reward_ctrl;
        self.observe(ee, obs);
        Ok(StepInfo {
            reward: reward_dist + reward_ctrl,
            terminated: false,
            truncated: false,
            success: Some(dist < self.spec.success_threshold),
        })
    }

    fn snapshot(&self) -> EnvSnapshot {
        EnvSnapshot {
            state: self.state_vector(),
            rng: self.rng.clone(),
            elapsed: 0,
            engine: self.arm.simulation().history(),
        }
    }

    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        let dof = self.arm.dof();
        let s = &snapshot.state;
        let object = if self.spec.push.is_some() { 13 } else { 0 };
        if s.len() != 2 * dof + 3 + object {
            return Err(EnvError::BadState(format!(
                "{} snapshot has {} values: expected {} (q, qd, goal{})",
                self.spec.id,
                s.len(),
                2 * dof + 3 + object,
                if object > 0 {
                    ", object position, orientation, linear and angular velocity"
                } else {
                    ""
                }
            )));
        }
        if !s.iter().all(|v| v.is_finite()) {
            return Err(EnvError::BadState(format!(
                "{} snapshot holds a non-finite value",
                self.spec.id
            )));
        }
        let (q, qd) = (&s[..dof], &s[dof..2 * dof]);
        if object > 0 {
            // What follows a restore depends on the snapshot alone, whichever env it lands in:
            // the engine's history where the snapshot has one that agrees with its state (then
            // the steps continue bit for bit), else the state alone (a snapshot saved before
            // histories, or one whose state a caller edited), the contacts started afresh.
            let o = &s[2 * dof + 3..];
            let object = sacsim_sim::ObjectState {
                pose: sacsim_sim::Transform {
                    translation: [o[0], o[1], o[2]],
                    rotation: [o[3], o[4], o[5], o[6]],
                },
                linvel: [o[7], o[8], o[9]],
                angvel: [o[10], o[11], o[12]],
            };
            self.arm
                .resume(snapshot.engine.as_ref(), |sim| {
                    sim.set_state(q, qd)?;
                    sim.set_object_state(0, &object)
                })
                .map_err(|e| EnvError::BadState(format!("{}: {e}", self.spec.id)))?;
        } else {
            self.arm.set_state(q, qd)?;
        }
        self.goal = [s[2 * dof], s[2 * dof + 1], s[2 * dof + 2]];
        self.rng = snapshot.rng.clone();
        Ok(())
    }

    fn action_names(&self) -> Vec<String> {
        self.arm.actuated_names()
    }

    fn observation_names(&self) -> Vec<String> {
        // The order `observe` writes.
        let joints: Vec<String> = self.arm.joint_names();
        let mut names = Vec::new();
        for (name, kind) in joints.iter().zip(&self.kinds) {
            if *kind == JointKind::Prismatic {
                names.push(format!("q_{name}"));
            } else {
                names.push(format!("cos_{name}"));
                names.push(format!("sin_{name}"));
            }
        }
        names.extend(joints.iter().map(|n| format!("qd_{n}")));
        for prefix in ["ee", "goal", "goal_minus_ee"] {
            names.extend(["x", "y", "z"].map(|c| format!("{prefix}_{c}")));
        }
        if self.spec.push.is_some() {
            names.extend(["x", "y", "z"].map(|c| format!("object_{c}")));
            names.extend(["qx", "qy", "qz", "qw"].map(|c| format!("object_{c}")));
            names.extend(["vx", "vy", "vz"].map(|c| format!("object_{c}")));
        }
        names
    }

    fn scene(&self) -> Option<Scene<'_>> {
        if let Some(p) = &self.spec.push {
            return Some(self.push_scene(p));
        }
        Some(Scene {
            robot: Some(self.arm.simulation()),
            markers: vec![
                Marker {
                    name: "goal",
                    shape: MarkerShape::Point(self.goal),
                    radius: self.spec.success_threshold as f32 * 0.5,
                    rgba: [0.9, 0.2, 0.2, 0.8],
                    trail: false,
                },
                self.end_effector_marker(),
            ],
            series: vec![("distance", self.distance())],
        })
    }
}
