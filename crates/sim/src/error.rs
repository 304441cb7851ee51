//! The sim crate's error type.

use std::path::PathBuf;

/// Why a URDF file could not be turned into a [`crate::RobotDescription`].
///
/// Every variant names the file (or the name given to a string source) and, where there is
/// one, the element at fault.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    /// The file could not be read.
    #[error("{path}: cannot read the URDF file: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The text is not well-formed XML or not a URDF document.
    #[error("{path}: malformed URDF: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// A joint's `type` attribute is not one that URDF defines.
    #[error(
        "{path}: joint '{joint}' has unknown type '{kind}' (expected revolute, continuous, prismatic, fixed, floating or planar)"
    )]
    UnknownJointType {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// The type it gave.
        kind: String,
    },
    /// A joint type that URDF defines but that sacsim does not simulate.
    #[error(
        "{path}: joint '{joint}' has type '{kind}', which sacsim does not simulate (revolute, continuous, prismatic and fixed are supported)"
    )]
    UnsupportedJointType {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// The type it gave.
        kind: String,
    },
    /// A numeric attribute holds NaN or an infinity.
    #[error("{path}: <{element}> attribute '{attribute}' is \"{value}\": expected finite numbers")]
    NotFinite {
        /// The file.
        path: PathBuf,
        /// The element, with the enclosing link or joint, e.g. `joint name="elbow"> <origin`.
        element: String,
        /// The attribute.
        attribute: String,
        /// Its text.
        value: String,
    },
    /// A joint names a parent or child link that the file does not define.
    #[error("{path}: joint '{joint}' names {role} link '{link}', which is not defined")]
    MissingLink {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// `parent` or `child`.
        role: &'static str,
        /// The missing link.
        link: String,
    },
    /// The joints do not form a tree.
    #[error("{path}: the kinematic graph is not a tree: {message}")]
    NotATree {
        /// The file.
        path: PathBuf,
        /// Which link or joint breaks it (a cycle, a second parent, a second root).
        message: String,
    },
    /// Any of the above, located: the line of the element at fault.
    #[error("{path}: line {line}: {message}")]
    Located {
        /// The file.
        path: PathBuf,
        /// 1-based line of the element at fault.
        line: usize,
        /// What was wrong, naming the element.
        message: String,
    },
    /// The description is valid but the chosen engine cannot simulate it, or the simulation
    /// parameters are out of range.
    #[error("{path}: {source}")]
    Simulation {
        /// The file.
        path: PathBuf,
        /// What the engine refused.
        source: SimError,
    },
    /// A value is out of its allowed range or an element is malformed.
    #[error("{path}: {element}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The element at fault.
        element: String,
        /// What was expected.
        message: String,
    },
}

impl UrdfError {
    /// The file it is about.
    pub fn path(&self) -> Option<&std::path::Path> {
        match self {
            UrdfError::Io { path, .. }
            | UrdfError::Parse { path, .. }
            | UrdfError::UnknownJointType { path, .. }
            | UrdfError::UnsupportedJointType { path, .. }
            | UrdfError::NotFinite { path, .. }
            | UrdfError::MissingLink { path, .. }
            | UrdfError::NotATree { path, .. }
            | UrdfError::Located { path, .. }
            | UrdfError::Simulation { path, .. }
            | UrdfError::Invalid { path, .. } => Some(path),
        }
    }

    /// The line it is located at, if it is.
    pub fn line(&self) -> Option<usize> {
        match self {
            UrdfError::Located { line, .. } => Some(*line),
            _ => None,
        }
    }

    /// This error located at `line` (an error already located keeps its line).
    pub fn at_line(self, line: usize) -> UrdfError {
        if matches!(self, UrdfError::Located { .. } | UrdfError::Io { .. }) {
            return self;
        }
        let path = self.path().map(|p| p.to_path_buf()).unwrap_or_default();
        let full = self.to_string();
        let prefix = format!("{}: ", path.display());
        let message = full.strip_prefix(&prefix).unwrap_or(&full).to_string();
        UrdfError::Located {
            path,
            line,
            message,
        }
    }
}

/// A bad argument to a [`crate::Simulation`] call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A slice had the wrong length.
    #[error("{what}: expected {expected} values (one per degree of freedom), got {got}")]
    WrongLength {
        /// Which argument.
        what: &'static str,
        /// The number of degrees of freedom.
        expected: usize,
        /// What was passed.
        got: usize,
    },
    /// A value was NaN or infinite.
    #[error("{what}[{index}] is {value}: expected a finite number")]
    NotFinite {
        /// Which argument.
        what: &'static str,
        /// Index of the bad value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// No link or joint of that name.
    #[error("robot '{robot}' has no {kind} named '{name}'")]
    UnknownName {
        /// The robot.
        robot: String,
        /// `link` or `joint`.
        kind: &'static str,
        /// The name asked for.
        name: String,
    },
    /// The engine has no position servos.
    #[error(
        "the {engine} engine has no position servos (use torque control, or engine = \"rapier\")"
    )]
    NoPositionServos {
        /// The engine in use.
        engine: crate::EngineKind,
    },
    /// A joint that the engine cannot accelerate: it moves no mass and has no armature.
    #[error(
        "joint name=\"{joint}\": moves no mass and has no armature, so the {engine} engine cannot accelerate it (give the links below it an <inertial>, or the joint a <sacsim:armature>)"
    )]
    Immovable {
        /// The joint.
        joint: String,
        /// The engine in use.
        engine: crate::EngineKind,
    },
    /// The engine simulates no contacts, and the simulation asks for them.
    #[error("the {engine} engine simulates no contacts, and {what}: use engine = \"rapier\"")]
    NoContacts {
        /// The engine in use.
        engine: crate::EngineKind,
        /// What asks for contacts.
        what: String,
    },
    /// A shape, mass, friction or pose of the surroundings is out of range.
    #[error("{what}: {message}")]
    BadShape {
        /// The object or scenery, by name.
        what: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// No object of that index.
    #[error("object {index}: the simulation has {count} object(s)")]
    UnknownObject {
        /// The index asked for.
        index: usize,
        /// How many objects there are.
        count: usize,
    },
    /// An engine history that cannot be read back (a truncated or corrupted snapshot).
    #[error("engine history ({bytes} bytes): {message}")]
    BadHistory {
        /// Its length.
        bytes: usize,
        /// What is wrong.
        message: String,
    },
    /// Simulation parameters out of range.
    #[error("simulation parameter {field} is {value}: expected {expected}")]
    BadParameter {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
    /// A robot or a setting that MuJoCo's soft contacts, or MuJoCo's Euler on rapier, cannot
    /// take (both compute the step from the chain engine's model of the robot).
    #[error("{what}: {reason}")]
    SoftContacts {
        /// `MuJoCo's soft contacts (ContactModel::MuJoCo)` or `MuJoCo's Euler on rapier
        /// (integrator Euler)`.
        what: &'static str,
        /// What cannot be taken, and what to do instead.
        reason: String,
    },
}
