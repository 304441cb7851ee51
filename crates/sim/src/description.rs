//! Robot descriptions read from URDF, with sacsim's extensions and element-precise errors.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use quick_xml::events::{BytesStart, Event};
use rapier3d_urdf::urdf_rs;

pub use crate::math::Transform;
use crate::{EngineKind, UrdfError};

/// The kind of a URDF joint that sacsim simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// A hinge with position limits.
    Revolute,
    /// A hinge without limits.
    Continuous,
    /// A slider along its axis, with limits.
    Prismatic,
    /// A rigid attachment (no degree of freedom).
    Fixed,
}

impl JointKind {
    /// The URDF spelling (`revolute`, `continuous`, `prismatic`, `fixed`).
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Fixed => "fixed",
        }
    }

    /// Whether the joint has a degree of freedom.
    pub fn is_movable(self) -> bool {
        self != JointKind::Fixed
    }
}

/// The shape of a link's visual geometry, in URDF's conventions (cylinders and capsules along
/// the local z axis).
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    /// A box with full side lengths (m).
    Box {
        /// Side lengths.
        size: [f64; 3],
    },
    /// A cylinder along z.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Full length (m).
        length: f64,
    },
    /// A capsule along z: `length` between the centres of its end spheres.
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Length of the cylindrical part (m).
        length: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// A mesh file, resolved relative to the URDF file's folder (`package://` stripped).
    Mesh {
        /// The resolved path.
        path: PathBuf,
        /// Per-axis scale.
        scale: [f64; 3],
    },
}

/// One `<visual>` of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Visual {
    /// The shape.
    pub geometry: Geometry,
    /// Its pose in the link frame.
    pub origin: Transform,
    /// Its colour, if the file gives one.
    pub rgba: Option<[f32; 4]>,
}

/// A link of a robot description.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkInfo {
    /// The URDF name.
    pub name: String,
    /// Mass from `<inertial>` (kg); 0 when the link has none.
    pub mass: f64,
    /// The `<inertial>` frame in the link frame: its translation is the centre of mass.
    pub inertial_origin: Transform,
    /// Inertia about the centre of mass in the `<inertial>` frame (kg m^2), row-major and
    /// symmetric, from `ixx ixy ixz iyy iyz izz`.
    pub inertia: [[f64; 3]; 3],
    /// Visual geometry, for rendering.
    pub visuals: Vec<Visual>,
    /// Collision geometry (`<collision>` primitives, and STL and OBJ meshes as their convex
    /// hulls; a mesh that cannot be read is skipped with a warning).
    pub collisions: Vec<crate::Collision>,
}

/// A joint of a robot description, with every physical parameter sacsim reads from the URDF.
#[derive(Debug, Clone, PartialEq)]
pub struct JointInfo {
    /// The URDF name.
    pub name: String,
    /// The joint type.
    pub kind: JointKind,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// Unit axis in the joint frame.
    pub axis: [f64; 3],
    /// Pose of the joint frame in the parent link frame.
    pub origin: Transform,
    /// Lower position limit (rad or m); `-inf` when unlimited.
    pub lower: f64,
    /// Upper position limit; `+inf` when unlimited.
    pub upper: f64,
    /// Effort limit from `<limit effort>` (N m or N); `None` when absent or not positive.
    pub effort: Option<f64>,
    /// Velocity limit from `<limit velocity>` (rad/s or m/s); `None` when absent or not positive.
    pub velocity: Option<f64>,
    /// Viscous damping from `<dynamics damping>` (N m s/rad); 0 unless declared.
    pub damping: f64,
    /// Reflected rotor inertia from the `<sacsim:armature value>` extension (kg m^2); 0 unless declared.
    pub armature: f64,
    /// Gear from the joint's `<transmission>` `<mechanicalReduction>`: the joint effort is
    /// `gear * control`. 1 unless declared.
    pub gear: f64,
    /// MuJoCo-style soft position limit from a `<sacsim:soft_limit>` extension that names no
    /// engine; `None` unless declared. What an engine does with a limit nothing declares is the
    /// engine's own rule (rapier: a hard limit; chain: MuJoCo's defaults).
    pub soft_limit: Option<SoftLimit>,
    /// Soft limits declared for one engine (`<sacsim:soft_limit engine="rapier" ..>`, for
    /// example parameters calibrated to that engine's integrator): on that engine they take the
    /// place of [`Self::soft_limit`]. At most one per engine.
    pub engine_soft_limits: Vec<(EngineKind, SoftLimit)>,
    /// The coordinate a simulation starts at (rad or m), MuJoCo's `qpos0`: from the
    /// `<sacsim:reference value>` extension (an MJCF joint's `ref`); 0 unless declared.
    pub reference: f64,
    /// Index of this joint's coordinate in `q`/`qd`; `None` for fixed joints.
    pub dof: Option<usize>,
}

impl JointInfo {
    /// The soft limit the file declares for `engine`: its engine-qualified one, else the one
    /// that names no engine, else `None`.
    pub fn soft_limit_on(&self, engine: EngineKind) -> Option<SoftLimit> {
        self.engine_soft_limits
            .iter()
            .find(|(e, _)| *e == engine)
            .map(|(_, s)| *s)
            .or(self.soft_limit)
    }

    /// Replaces every soft limit the file declares (on every engine) with `soft`.
    pub fn set_soft_limit(&mut self, soft: SoftLimit) {
        self.soft_limit = Some(soft);
        self.engine_soft_limits.clear();
    }
}

/// A soft position limit with MuJoCo's constraint parameters, from
/// `<sacsim:soft_limit solref="timeconst dampratio" solimp="dmin dmax width midpoint power"/>`
/// directly inside a `<joint>` that has a `<limit>` (both attributes optional, MuJoCo's defaults
/// `0.02 1` and `0.9 0.95 0.001 0.5 2`).
///
/// While the joint is past a limit by `r`, the joint's acceleration along it is MuJoCo's
/// `a1 = (1 - d) a0 + d aref` with `aref = -b v - k r`, `b = 2 / (dmax timeconst)`,
/// `k = d(r) / (dmax^2 timeconst^2 dampratio^2)` and the impedance `d(r)` rising from `dmin` to
/// `dmax` over `width`: the limit absorbs the fraction `d` of the effort pushing into it and acts
/// as a one-sided implicit spring-damper (see ARCHITECTURE.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftLimit {
    /// Time constant of the limit's reference dynamics (s), > 0.
    pub timeconst: f64,
    /// Damping ratio of the reference dynamics, > 0.
    pub dampratio: f64,
    /// Impedance at zero violation, in (0, 1).
    pub dmin: f64,
    /// Impedance at `width` of violation and beyond, in `[dmin, 1)`.
    pub dmax: f64,
    /// Violation over which the impedance rises (rad or m), > 0.
    pub width: f64,
    /// Midpoint of the impedance's sigmoid, in (0, 1).
    pub midpoint: f64,
    /// Power of the impedance's sigmoid, >= 1.
    pub power: f64,
}

impl Default for SoftLimit {
    /// MuJoCo's defaults: `solref = 0.02 1`, `solimp = 0.9 0.95 0.001 0.5 2`.
    fn default() -> Self {
        SoftLimit {
            timeconst: 0.02,
            dampratio: 1.0,
            dmin: 0.9,
            dmax: 0.95,
            width: 0.001,
            midpoint: 0.5,
            power: 2.0,
        }
    }
}

impl SoftLimit {
    /// MuJoCo's impedance `d(r)` at violation `r >= 0`.
    pub fn impedance(&self, r: f64) -> f64 {
        let x = (r / self.width).clamp(0.0, 1.0);
        let y = if self.power == 1.0 || x == 0.0 || x == 1.0 {
            x
        } else if x <= self.midpoint {
            x.powf(self.power) / self.midpoint.powf(self.power - 1.0)
        } else {
            1.0 - (1.0 - x).powf(self.power) / (1.0 - self.midpoint).powf(self.power - 1.0)
        };
        self.dmin + y * (self.dmax - self.dmin)
    }

    /// `(d, k, b)` at violation `r`: impedance, reference stiffness and damping (per unit of
    /// effective inertia).
    pub fn coefficients(&self, r: f64) -> (f64, f64, f64) {
        let d = self.impedance(r);
        let tc = self.timeconst;
        let k = d / (self.dmax * self.dmax * tc * tc * self.dampratio * self.dampratio);
        let b = 2.0 / (self.dmax * tc);
        (d, k, b)
    }
}

/// A validated robot description read from a URDF file.
///
/// What URDF itself defines is read by `urdf-rs`; transmissions and sacsim's extension elements,
/// which `urdf-rs` drops, are read from the same text. The graph is checked to be a tree with one
/// root before any physics object is built.
#[derive(Debug, Clone)]
pub struct RobotDescription {
    /// The robot's name.
    pub name: String,
    /// The file it came from (or the name given to a string source).
    pub path: PathBuf,
    /// Links in file order.
    pub links: Vec<LinkInfo>,
    /// Joints in file order; movable joints number their `dof` in this order.
    pub joints: Vec<JointInfo>,
    /// Things the loader skipped (e.g. mesh geometry it does not read), for the user to see.
    pub warnings: Vec<String>,
    /// The root link's name.
    pub root: String,
    /// Substeps per control step the file asks of an engine
    /// (`<sacsim:substeps engine=".." value=".."/>` directly inside `<robot>`): how finely that
    /// engine must integrate this robot for the fidelity its parameters were calibrated at. A
    /// task that sets no substeps of its own uses them. At most one per engine.
    pub engine_substeps: Vec<(EngineKind, usize)>,
    /// Whether links of this robot that no joint joins touch each other
    /// (`<sacsim:self_collision/>` directly inside `<robot>`; off by default, as in Bullet).
    pub self_collision: bool,
    /// The file format it was read from.
    pub format: RobotFormat,
    pub(crate) urdf: urdf_rs::Robot,
}

/// The format of a robot file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotFormat {
    /// URDF, with sacsim's extension elements.
    Urdf,
    /// MuJoCo's MJCF, read through rapier3d-mjcf.
    Mjcf,
}

impl RobotFormat {
    /// `urdf` or `mjcf`.
    pub fn as_str(self) -> &'static str {
        match self {
            RobotFormat::Urdf => "urdf",
            RobotFormat::Mjcf => "mjcf",
        }
    }
}

/// What the XML pass learns that `urdf-rs` does not keep.
#[derive(Default)]
struct Extras {
    /// Joint name -> armature.
    armature: HashMap<String, f64>,
    /// Joint name -> reference (starting) coordinate.
    reference: HashMap<String, f64>,
    /// Joint name -> gear.
    gear: HashMap<String, f64>,
    /// Joints that have a `<limit>` element.
    has_limit: Vec<String>,
    /// Joint name -> soft limit naming no engine.
    soft_limit: HashMap<String, SoftLimit>,
    /// Joint name -> soft limits qualified by engine, in file order.
    engine_soft_limit: HashMap<String, Vec<(EngineKind, SoftLimit)>>,
    /// `<sacsim:substeps>` per engine, in file order.
    engine_substeps: Vec<(EngineKind, usize)>,
    /// Link name -> `<sacsim:friction>` of its collision geometry.
    friction: HashMap<String, f64>,
    /// Link name -> `<sacsim:contact_bits contype conaffinity>` of its collision geometry.
    contact_bits: HashMap<String, (u32, u32)>,
    /// Whether `<sacsim:self_collision/>` is there.
    self_collision: bool,
    /// The elements directly inside `<robot>`, in file order.
    top: Vec<TopElement>,
    /// Things to tell the user (e.g. a transmission read as gear 1).
    warnings: Vec<String>,
}

/// An element directly inside `<robot>`: where it is, for locating errors.
struct TopElement {
    tag: String,
    name: String,
    /// Byte range of the whole element.
    start: usize,
    end: usize,
    line: usize,
}

/// 1-based line of byte `pos` of `text`.
fn line_of(text: &str, pos: usize) -> usize {
    text.as_bytes()[..pos.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Numeric attributes urdf-rs reads, with how many numbers each holds.
/// The largest magnitude any number of a robot file may have. rapier integrates in f32, whose
/// range ends near 3.4e38; a bound of 1e12 keeps products of two file numbers (a stiffness times
/// a limit, an effort over a gear) inside it, while no real robot has a mass, limit or effort
/// near it.
pub const MAX_MAGNITUDE: f64 = 1e12;

/// The smallest magnitude of a `<mechanicalReduction>`: the action is scaled by the effort over
/// the gear, so a gear of 0 (or a subnormal one) would make it infinite.
pub const MIN_GEAR: f64 = 1e-6;

const NUMERIC_ATTRIBUTES: &[(&str, usize)] = &[
    ("xyz", 3),
    ("rpy", 3),
    ("size", 3),
    ("scale", 3),
    ("rgba", 4),
    ("radius", 1),
    ("length", 1),
    ("mass", 1),
    ("ixx", 1),
    ("ixy", 1),
    ("ixz", 1),
    ("iyy", 1),
    ("iyz", 1),
    ("izz", 1),
    ("lower", 1),
    ("upper", 1),
    ("effort", 1),
    ("velocity", 1),
    ("damping", 1),
    ("friction", 1),
    ("multiplier", 1),
    ("offset", 1),
    ("soft_lower_limit", 1),
    ("soft_upper_limit", 1),
    ("k_position", 1),
    ("k_velocity", 1),
];

/// Locates an error of the graph checks at the element it names: the last line among the links
/// and joints whose names it quotes.
fn locate_build_error(e: UrdfError, extras: &Extras) -> UrdfError {
    let text = e.to_string();
    let mut best: Option<usize> = None;
    for el in &extras.top {
        if el.name.is_empty() || !(el.tag == "link" || el.tag == "joint") {
            continue;
        }
        let quoted = [format!("'{}'", el.name), format!("\"{}\"", el.name)];
        if quoted.iter().any(|q| text.contains(q.as_str())) {
            best = Some(best.map_or(el.line, |b| b.max(el.line)));
        }
    }
    match best {
        Some(l) => e.at_line(l),
        None => e.at_line(extras.top.first().map_or(1, |t| t.line)),
    }
}

/// urdf-rs refused the file: find the first element directly inside `<robot>` that it refuses
/// on its own, and say where.
fn locate_parse_error(text: &str, path: &Path, extras: &Extras, message: String) -> UrdfError {
    for el in &extras.top {
        let piece = &text[el.start..el.end];
        let alone = format!("<robot name=\"probe\">{piece}</robot>");
        if let Err(e) = urdf_rs::read_from_string(&alone) {
            let what = if el.name.is_empty() {
                format!("<{}>", el.tag)
            } else {
                format!("<{} name=\"{}\">", el.tag, el.name)
            };
            return UrdfError::Located {
                path: path.to_path_buf(),
                line: el.line,
                message: format!("{what}: {}", urdf_rs_message(&e)),
            };
        }
    }
    UrdfError::Located {
        path: path.to_path_buf(),
        line: 1,
        message: format!(
            "<robot>: {}",
            message.strip_prefix("custom: ").unwrap_or(&message)
        ),
    }
}

/// urdf-rs's message without its `custom: ` prefix.
fn urdf_rs_message(e: &urdf_rs::UrdfError) -> String {
    let m = e.to_string();
    m.strip_prefix("custom: ").unwrap_or(&m).to_string()
}

impl RobotDescription {
    /// The substeps the file asks of `engine` (`<sacsim:substeps>`), if it names them.
    pub fn substeps_on(&self, engine: EngineKind) -> Option<usize> {
        self.engine_substeps
            .iter()
            .find(|(e, _)| *e == engine)
            .map(|(_, n)| *n)
    }

    /// Reads and validates a robot file: URDF, or MJCF (chosen by content: a `<mujoco>` root).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, UrdfError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| UrdfError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_str_with_base(&text, path, base)
    }

    /// Reads and validates robot text: URDF, or MJCF (chosen by content: a `<mujoco>` root).
    /// `source` names it in errors; meshes resolve against `base_dir`.
    pub fn from_str_with_base(
        text: &str,
        source: impl AsRef<Path>,
        base_dir: &Path,
    ) -> Result<Self, UrdfError> {
        let path = source.as_ref().to_path_buf();
        if crate::mjcf::is_mjcf(text) {
            // An MJCF model: read by rapier3d-mjcf and written as the URDF of the same tree.
            let (urdf, warnings) = crate::mjcf::to_urdf(text, &path, base_dir)?;
            let mut d =
                Self::from_urdf_text(&urdf, &path, base_dir).map_err(|e| UrdfError::Parse {
                    path: path.clone(),
                    message: format!("the URDF written from this MJCF model is refused: {e}"),
                })?;
            d.warnings.splice(0..0, warnings);
            d.format = RobotFormat::Mjcf;
            return Ok(d);
        }
        Self::from_urdf_text(text, &path, base_dir)
    }

    fn from_urdf_text(text: &str, path: &Path, base_dir: &Path) -> Result<Self, UrdfError> {
        let path = path.to_path_buf();
        let mut line = 1;
        let mut extras = scan_xml(text, &path, &mut line).map_err(|e| e.at_line(line))?;
        let urdf = match urdf_rs::read_from_string(text) {
            Ok(u) => u,
            Err(e) => return Err(locate_parse_error(text, &path, &extras, e.to_string())),
        };
        let warnings = std::mem::take(&mut extras.warnings);
        let mut d =
            build(urdf, &extras, path, base_dir).map_err(|e| locate_build_error(e, &extras))?;
        d.warnings.splice(0..0, warnings);
        Ok(d)
    }

    /// Number of degrees of freedom (movable joints).
    pub fn dof(&self) -> usize {
        self.joints.iter().filter(|j| j.kind.is_movable()).count()
    }

    /// Total mass of all links (kg).
    pub fn total_mass(&self) -> f64 {
        self.links.iter().map(|l| l.mass).sum()
    }

    /// The movable joints, in `q` order.
    pub fn movable_joints(&self) -> impl Iterator<Item = &JointInfo> {
        self.joints.iter().filter(|j| j.kind.is_movable())
    }

    /// Index of the link with this name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }
}

const NON_NUMERIC_ATTRIBUTES: &[&str] = &[
    "name",
    "filename",
    "link",
    "joint",
    "type",
    "version",
    "engine",
    "contype",
    "conaffinity",
];

fn element_context(stack: &[String], here: &str) -> String {
    let mut parts: Vec<&str> = stack.iter().map(String::as_str).skip(1).collect();
    parts.push(here);
    parts.join("> <")
}

fn start_description(e: &BytesStart) -> String {
    let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
    match attribute(e, "name") {
        Some(n) => format!("{tag} name=\"{n}\""),
        None => tag,
    }
}

fn attribute(e: &BytesStart, key: &str) -> Option<String> {
    e.attributes()
        .flatten()
        .find(|a| a.key.as_ref() == key.as_bytes())
        .map(|a| String::from_utf8_lossy(&a.value).into_owned())
}

fn is_non_finite_token(token: &str) -> bool {
    token.parse::<f64>().is_ok_and(|v| !v.is_finite())
}

fn parse_number(text: &str, path: &Path, element: &str, attr: &str) -> Result<f64, UrdfError> {
    let value: f64 = text.trim().parse().map_err(|_| UrdfError::Invalid {
        path: path.to_path_buf(),
        element: element.to_string(),
        message: format!("'{attr}' is \"{text}\": expected a number"),
    })?;
    if !value.is_finite() {
        return Err(UrdfError::NotFinite {
            path: path.to_path_buf(),
            element: element.to_string(),
            attribute: attr.to_string(),
            value: text.to_string(),
        });
    }
    if value.abs() > MAX_MAGNITUDE {
        return Err(UrdfError::Invalid {
            path: path.to_path_buf(),
            element: element.to_string(),
            message: format!(
                "'{attr}' is {value:e}: expected a magnitude of at most {MAX_MAGNITUDE:e} (the physics integrates in f32)"
            ),
        });
    }
    Ok(value)
}

/// The most substeps a `<sacsim:substeps>` may ask for.
pub const MAX_SUBSTEPS: usize = 1000;

/// The engine an extension element names in its `engine` attribute, if any.
fn engine_attribute(
    e: &BytesStart,
    path: &Path,
    context: &str,
) -> Result<Option<EngineKind>, UrdfError> {
    let Some(name) = attribute(e, "engine") else {
        return Ok(None);
    };
    EngineKind::parse(&name)
        .map(Some)
        .ok_or_else(|| UrdfError::Invalid {
            path: path.to_path_buf(),
            element: context.to_string(),
            message: format!(
                "'engine' is \"{name}\": expected {}",
                EngineKind::expected()
            ),
        })
}

/// Reads `solref` and `solimp` of a `<sacsim:soft_limit>` element, checking every value.
fn parse_soft_limit(e: &BytesStart, path: &Path, context: &str) -> Result<SoftLimit, UrdfError> {
    let bad = |message: String| UrdfError::Invalid {
        path: path.to_path_buf(),
        element: context.to_string(),
        message,
    };
    let numbers = |key: &str, count: usize, form: &str| -> Result<Option<Vec<f64>>, UrdfError> {
        let Some(text) = attribute(e, key) else {
            return Ok(None);
        };
        let values = text
            .split_whitespace()
            .map(|t| parse_number(t, path, context, key))
            .collect::<Result<Vec<f64>, _>>()?;
        if values.len() != count {
            return Err(bad(format!(
                "'{key}' is \"{text}\": expected {count} numbers ({form})"
            )));
        }
        Ok(Some(values))
    };
    let mut soft = SoftLimit::default();
    if let Some(v) = numbers("solref", 2, "timeconst dampratio")? {
        (soft.timeconst, soft.dampratio) = (v[0], v[1]);
    }
    if let Some(v) = numbers("solimp", 5, "dmin dmax width midpoint power")? {
        (soft.dmin, soft.dmax, soft.width, soft.midpoint, soft.power) =
            (v[0], v[1], v[2], v[3], v[4]);
    }
    if !(soft.timeconst >= 1e-6 && soft.dampratio >= 1e-6) {
        return Err(bad(format!(
            "solref is {} {}: expected a time constant >= 1e-6 s and a damping ratio >= 1e-6 (the limit's stiffness grows as 1 / timeconst^2)",
            soft.timeconst, soft.dampratio
        )));
    }
    if !(soft.dmin > 0.0 && soft.dmin <= soft.dmax && soft.dmax < 1.0) {
        return Err(bad(format!(
            "solimp dmin {} dmax {}: expected 0 < dmin <= dmax < 1",
            soft.dmin, soft.dmax
        )));
    }
    if !(soft.width > 0.0 && soft.midpoint > 0.0 && soft.midpoint < 1.0 && soft.power >= 1.0) {
        return Err(bad(format!(
            "solimp width {} midpoint {} power {}: expected width > 0, 0 < midpoint < 1, power >= 1",
            soft.width, soft.midpoint, soft.power
        )));
    }
    Ok(soft)
}

/// Checks every attribute of one element: no unexpanded xacro, and each numeric attribute a
/// count of finite numbers within [`MAX_MAGNITUDE`].
fn check_attributes(e: &BytesStart, context: &str, path: &Path) -> Result<(), UrdfError> {
    for a in e.attributes() {
        let a = a.map_err(|err| UrdfError::Parse {
            path: path.to_path_buf(),
            message: format!("<{context}>: {err}"),
        })?;
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        if NON_NUMERIC_ATTRIBUTES.contains(&key.as_str()) || key.starts_with("xmlns") {
            continue;
        }
        let value = String::from_utf8_lossy(&a.value).into_owned();
        if value.contains("$(") || value.contains("${") {
            return Err(UrdfError::Invalid {
                path: path.to_path_buf(),
                element: format!("<{context}>"),
                message: format!(
                    "'{key}' is \"{value}\", an unexpanded xacro expression: run xacro first (xacro robot.urdf.xacro > robot.urdf)"
                ),
            });
        }
        if let Some((_, count)) = NUMERIC_ATTRIBUTES.iter().find(|(k, _)| *k == key) {
            let tokens: Vec<&str> = value.split_whitespace().collect();
            if let Some(bad) = tokens.iter().find(|t| t.parse::<f64>().is_err()) {
                return Err(UrdfError::Invalid {
                    path: path.to_path_buf(),
                    element: format!("<{context}>"),
                    message: format!("'{key}' is \"{value}\": \"{bad}\" is not a number"),
                });
            }
            if tokens.len() != *count {
                return Err(UrdfError::Invalid {
                    path: path.to_path_buf(),
                    element: format!("<{context}>"),
                    message: format!(
                        "'{key}' is \"{value}\": expected {count} number{}, found {}",
                        if *count == 1 { "" } else { "s" },
                        tokens.len()
                    ),
                });
            }
        }
        if value.split_whitespace().any(is_non_finite_token) {
            return Err(UrdfError::NotFinite {
                path: path.to_path_buf(),
                element: context.to_string(),
                attribute: key,
                value,
            });
        }
        if NUMERIC_ATTRIBUTES.iter().any(|(k, _)| *k == key)
            && let Some(big) = value
                .split_whitespace()
                .filter_map(|t| t.parse::<f64>().ok())
                .find(|v| v.abs() > MAX_MAGNITUDE)
        {
            return Err(UrdfError::Invalid {
                path: path.to_path_buf(),
                element: format!("<{context}>"),
                message: format!(
                    "'{key}' holds {big:e}: expected a magnitude of at most {MAX_MAGNITUDE:e} (the physics integrates in f32); leave a limit out for an unlimited joint"
                ),
            });
        }
    }
    Ok(())
}

/// The name of a `<joint>` whose type sacsim simulates, or the error naming its type.
fn simulated_joint(e: &BytesStart, path: &Path) -> Result<String, UrdfError> {
    let name = attribute(e, "name").unwrap_or_default();
    let kind = attribute(e, "type").unwrap_or_default();
    match kind.as_str() {
        "revolute" | "continuous" | "prismatic" | "fixed" => Ok(name),
        "floating" | "planar" => Err(UrdfError::UnsupportedJointType {
            path: path.to_path_buf(),
            joint: name,
            kind,
        }),
        _ => Err(UrdfError::UnknownJointType {
            path: path.to_path_buf(),
            joint: name,
            kind,
        }),
    }
}

/// The gear of a `<mechanicalReduction>`'s text: refused outside [`MIN_GEAR`] to
/// [`MAX_MAGNITUDE`]; text that is not a number gives a gear of 1 with a warning, as Bullet and
/// MuJoCo ignore transmissions.
fn read_gear(
    raw: &str,
    context: &str,
    line: usize,
    path: &Path,
    extras: &mut Extras,
) -> Result<f64, UrdfError> {
    match raw.trim().parse::<f64>() {
        Ok(g) if g.is_finite() && !(MIN_GEAR..=MAX_MAGNITUDE).contains(&g.abs()) => {
            Err(UrdfError::Invalid {
                path: path.to_path_buf(),
                element: format!("<{context}>"),
                message: format!(
                    "the gear is {g:e}: expected a magnitude from {MIN_GEAR:e} to {MAX_MAGNITUDE:e} (the action is scaled by effort / gear)"
                ),
            })
        }
        Ok(g) if g.is_finite() => Ok(g),
        _ => {
            extras.warnings.push(format!(
                "line {line}: <{context}> is \"{}\", not a number: gear 1 is used",
                raw.trim()
            ));
            Ok(1.0)
        }
    }
}

/// The name of the `<link>` or `<joint>` (`parent`) that the extension element `tag` sits
/// directly inside (`current`, at depth 2), or the refusal saying where it belongs.
fn owner(
    current: &Option<String>,
    depth: usize,
    tag: &str,
    parent: &str,
    path: &Path,
    context: &str,
) -> Result<String, UrdfError> {
    current
        .clone()
        .filter(|_| depth == 2)
        .ok_or_else(|| UrdfError::Invalid {
            path: path.to_path_buf(),
            element: context.to_string(),
            message: format!("<{tag}> belongs directly inside a <{parent}>"),
        })
}

/// An extension element's `value` attribute as a finite number, refused with `bad`'s message
/// where `bad` finds one.
fn value_attribute(
    e: &BytesStart,
    path: &Path,
    context: &str,
    bad: impl Fn(f64) -> Option<String>,
) -> Result<f64, UrdfError> {
    let text = attribute(e, "value").unwrap_or_default();
    let v = parse_number(&text, path, context, "value")?;
    match bad(v) {
        Some(message) => Err(UrdfError::Invalid {
            path: path.to_path_buf(),
            element: context.to_string(),
            message,
        }),
        None => Ok(v),
    }
}

/// One pass over the XML: well-formedness, non-finite numbers, joint types, and the elements
/// `urdf-rs` drops (`<transmission>`, `<sacsim:armature>`, presence of `<limit>`).
fn scan_xml(text: &str, path: &Path, line: &mut usize) -> Result<Extras, UrdfError> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut top_start: Option<(usize, usize, String, String)> = None;
    let mut stack: Vec<String> = Vec::new();
    let mut tags: Vec<String> = Vec::new();
    let mut extras = Extras::default();
    let mut current_joint: Option<String> = None;
    let mut current_link: Option<String> = None;
    let mut transmission_joints: Vec<String> = Vec::new();
    let mut transmission_gear: Option<f64> = None;
    let mut in_reduction = false;
    loop {
        let before = reader.buffer_position() as usize;
        let event = reader.read_event().map_err(|e| {
            *line = line_of(text, reader.error_position() as usize);
            UrdfError::Parse {
                path: path.to_path_buf(),
                message: format!("not well-formed XML: {e}"),
            }
        })?;
        *line = line_of(text, before);
        let after = reader.buffer_position() as usize;
        match event {
            Event::Start(ref e) | Event::Empty(ref e) => {
                let here = start_description(e);
                if stack.len() == 1 {
                    let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                    let name = attribute(e, "name").unwrap_or_default();
                    if matches!(event, Event::Empty(_)) {
                        extras.top.push(TopElement {
                            tag,
                            name,
                            start: before,
                            end: after,
                            line: *line,
                        });
                    } else {
                        top_start = Some((before, *line, tag, name));
                    }
                }
                let context = element_context(&stack, &here);
                let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                check_attributes(e, &context, path)?;
                let depth = stack.len();
                let in_transmission = tags.get(1).is_some_and(|s| s == "transmission");
                match tag.as_str() {
                    "joint" if depth == 1 => {
                        let name = simulated_joint(e, path)?;
                        current_joint = Some(name);
                    }
                    "link" if depth == 1 => current_link = attribute(e, "name"),
                    "sacsim:friction" => {
                        let l = owner(&current_link, depth, &tag, "link", path, &context)?;
                        let v = value_attribute(e, path, &context, |v| {
                            (!(0.0..=100.0).contains(&v)).then(|| {
                                format!("friction is {v}: expected a coefficient in [0, 100]")
                            })
                        })?;
                        extras.friction.insert(l, v);
                    }
                    "sacsim:contact_bits" => {
                        let l = owner(&current_link, depth, &tag, "link", path, &context)?;
                        let mut bits = [0u32; 2];
                        for (k, key) in ["contype", "conaffinity"].iter().enumerate() {
                            let text = attribute(e, key).unwrap_or_default();
                            bits[k] = text.trim().parse::<u32>().map_err(|_| UrdfError::Invalid {
                                path: path.to_path_buf(),
                                element: context.clone(),
                                message: format!(
                                    "'{key}' is \"{text}\": expected a bit mask (an integer from 0 to 4294967295)"
                                ),
                            })?;
                        }
                        extras.contact_bits.insert(l, (bits[0], bits[1]));
                    }
                    "sacsim:self_collision" => {
                        if depth != 1 {
                            return Err(UrdfError::Invalid {
                                path: path.to_path_buf(),
                                element: context,
                                message: "<sacsim:self_collision/> belongs directly inside <robot>"
                                    .into(),
                            });
                        }
                        extras.self_collision = true;
                    }
                    "joint" if in_transmission => {
                        if let Some(n) = attribute(e, "name") {
                            transmission_joints.push(n);
                        }
                    }
                    "limit" if depth == 2 => {
                        if let Some(j) = &current_joint {
                            extras.has_limit.push(j.clone());
                        }
                    }
                    "sacsim:armature" => {
                        let j = owner(&current_joint, depth, &tag, "joint", path, &context)?;
                        let v = value_attribute(e, path, &context, |v| {
                            (v < 0.0).then(|| format!("armature is {v}: expected a value >= 0"))
                        })?;
                        extras.armature.insert(j, v);
                    }
                    "sacsim:reference" => {
                        let j = owner(&current_joint, depth, &tag, "joint", path, &context)?;
                        let v = value_attribute(e, path, &context, |_| None)?;
                        extras.reference.insert(j, v);
                    }
                    "sacsim:soft_limit" => {
                        let j = owner(&current_joint, depth, &tag, "joint", path, &context)?;
                        let soft = parse_soft_limit(e, path, &context)?;
                        let twice = |what: String| UrdfError::Invalid {
                            path: path.to_path_buf(),
                            element: context.clone(),
                            message: format!(
                                "a second <sacsim:soft_limit> {what} for joint \"{j}\": expected at most one per engine, and one naming none"
                            ),
                        };
                        match engine_attribute(e, path, &context)? {
                            None => {
                                if extras.soft_limit.insert(j.clone(), soft).is_some() {
                                    return Err(twice("naming no engine".into()));
                                }
                            }
                            Some(engine) => {
                                let list = extras.engine_soft_limit.entry(j.clone()).or_default();
                                if list.iter().any(|(e, _)| *e == engine) {
                                    return Err(twice(format!("on engine \"{engine}\"")));
                                }
                                list.push((engine, soft));
                            }
                        }
                    }
                    "sacsim:substeps" => {
                        let invalid = |message: String| UrdfError::Invalid {
                            path: path.to_path_buf(),
                            element: context.clone(),
                            message,
                        };
                        if depth != 1 {
                            return Err(invalid(
                                "<sacsim:substeps> belongs directly inside <robot>".into(),
                            ));
                        }
                        let Some(engine) = engine_attribute(e, path, &context)? else {
                            return Err(invalid(format!(
                                "'engine' is missing: expected {}",
                                EngineKind::expected()
                            )));
                        };
                        let text = attribute(e, "value").unwrap_or_default();
                        let v = parse_number(&text, path, &context, "value")?;
                        if !(v >= 1.0 && v <= MAX_SUBSTEPS as f64 && v.fract() == 0.0) {
                            return Err(invalid(format!(
                                "'value' is \"{text}\": expected a whole number of substeps from 1 to {MAX_SUBSTEPS}"
                            )));
                        }
                        if extras.engine_substeps.iter().any(|(e, _)| *e == engine) {
                            return Err(invalid(format!(
                                "a second <sacsim:substeps> for engine \"{engine}\": expected at most one per engine"
                            )));
                        }
                        extras.engine_substeps.push((engine, v as usize));
                    }
                    "transmission" if depth == 1 => {
                        transmission_joints.clear();
                        transmission_gear = None;
                    }
                    "mechanicalReduction" if in_transmission => in_reduction = true,
                    _ => {}
                }
                if matches!(event, Event::Start(_)) {
                    stack.push(here);
                    tags.push(tag);
                }
            }
            Event::Text(t) if in_reduction => {
                let raw = String::from_utf8_lossy(t.as_ref()).into_owned();
                let context = element_context(&stack, "");
                let context = context.trim_end_matches("> <");
                transmission_gear = Some(read_gear(&raw, context, *line, path, &mut extras)?);
            }
            Event::End(e) => {
                let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                stack.pop();
                tags.pop();
                if stack.len() == 1
                    && let Some((start, l, tag, name)) = top_start.take()
                {
                    extras.top.push(TopElement {
                        tag,
                        name,
                        start,
                        end: after,
                        line: l,
                    });
                }
                match tag.as_str() {
                    "joint" if stack.len() == 1 => current_joint = None,
                    "link" if stack.len() == 1 => current_link = None,
                    "mechanicalReduction" => in_reduction = false,
                    "transmission" if stack.len() == 1 => {
                        if let Some(g) = transmission_gear {
                            for j in transmission_joints.drain(..) {
                                extras.gear.insert(j, g);
                            }
                        }
                    }
                    _ => {}
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if !stack.is_empty() {
        return Err(UrdfError::Parse {
            path: path.to_path_buf(),
            message: format!("unexpected end of file inside <{}>", stack.join("> <")),
        });
    }
    Ok(extras)
}

/// Resolves a file named in a robot file: a plain path (relative to `base_dir`), `file://PATH`,
/// or `package://NAME/REST`. A package path is searched, in order, in every folder of
/// `SACSIM_PACKAGE_PATH` and then `ROS_PACKAGE_PATH` (colon-separated) as `DIR/NAME/REST`, then
/// up from `base_dir`: each ancestor `A` as `A/NAME/REST`, or as `A/REST` when `A` is itself
/// named `NAME`; the first existing file wins, else `base_dir/REST`.
pub fn resolve_resource(filename: &str, base_dir: &Path) -> PathBuf {
    if let Some(rest) = filename.strip_prefix("package://") {
        let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
        let inner = inside_package(inner);
        let inner = inner.as_path();
        let mut candidates: Vec<PathBuf> = Vec::new();
        for var in ["SACSIM_PACKAGE_PATH", "ROS_PACKAGE_PATH"] {
            if let Some(paths) = std::env::var_os(var) {
                for dir in std::env::split_paths(&paths) {
                    candidates.push(dir.join(package).join(inner));
                }
            }
        }
        for a in base_dir.ancestors() {
            candidates.push(a.join(package).join(inner));
            if a.file_name().is_some_and(|n| n == package) {
                candidates.push(a.join(inner));
            }
        }
        return candidates
            .into_iter()
            .find(|c| c.is_file())
            .unwrap_or_else(|| base_dir.join(inner));
    }
    let stripped = filename.strip_prefix("file://").unwrap_or(filename);
    let p = Path::new(stripped);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base_dir.join(p)
    }
}

/// `inner`, the part of a `package://NAME/...` URI after the package, made relative and kept
/// inside the package: a leading `/` is dropped and a `..` never climbs above the package's
/// folder (`package://p/../../x` is `p/x`), so a robot file cannot name a file anywhere.
fn inside_package(inner: &str) -> PathBuf {
    let mut out = PathBuf::new();
    for c in Path::new(inner).components() {
        match c {
            std::path::Component::Normal(n) => out.push(n),
            std::path::Component::ParentDir => {
                out.pop();
            }
            _ => {}
        }
    }
    out
}

/// Whether a `package://` URI tries to leave its package (an absolute path or a `..` that
/// climbs above it); [`resolve_resource`] keeps it inside, and the loader warns.
pub fn leaves_package(filename: &str) -> bool {
    let Some(rest) = filename.strip_prefix("package://") else {
        return false;
    };
    let inner = rest.split_once('/').map_or("", |(_, i)| i);
    let mut depth = 0i64;
    for c in Path::new(inner).components() {
        match c {
            std::path::Component::Normal(_) => depth += 1,
            std::path::Component::ParentDir => {
                depth -= 1;
                if depth < 0 {
                    return true;
                }
            }
            std::path::Component::RootDir | std::path::Component::Prefix(_) => return true,
            std::path::Component::CurDir => {}
        }
    }
    false
}

/// Builds the description in named steps: the tree and its root, the links, the joints, and
/// the check that every extension element names a joint that can take it.
fn build(
    mut urdf: urdf_rs::Robot,
    extras: &Extras,
    path: PathBuf,
    base_dir: &Path,
) -> Result<RobotDescription, UrdfError> {
    let root = tree_root(&urdf, &path)?;
    let mut warnings = Vec::new();
    let links = read_links(&urdf, extras, &path, base_dir, &mut warnings)?;
    let joints = read_joints(&mut urdf, extras, &path, &mut warnings)?;
    check_extensions(&joints, extras, &path)?;
    Ok(RobotDescription {
        name: urdf.name.clone(),
        path,
        root: urdf.links[root].name.clone(),
        links,
        joints,
        warnings,
        engine_substeps: extras.engine_substeps.clone(),
        self_collision: extras.self_collision,
        format: RobotFormat::Urdf,
        urdf,
    })
}

/// An [`UrdfError::Invalid`] of the file at `path`.
fn invalid_at(path: &Path) -> impl Fn(String, String) -> UrdfError + '_ {
    |element, message| UrdfError::Invalid {
        path: path.to_path_buf(),
        element,
        message,
    }
}

/// Checks that the links and joints form one tree (unique names, every joint's links defined,
/// one parent per link, one root, no cycle) and returns the root link's index.
fn tree_root(urdf: &urdf_rs::Robot, path: &Path) -> Result<usize, UrdfError> {
    let invalid = invalid_at(path);
    let mut link_ids: HashMap<&str, usize> = HashMap::new();
    for (i, l) in urdf.links.iter().enumerate() {
        if link_ids.insert(l.name.as_str(), i).is_some() {
            return Err(invalid(
                format!("link name=\"{}\"", l.name),
                "a second link has this name".into(),
            ));
        }
    }
    if urdf.links.is_empty() {
        return Err(invalid("robot".into(), "no <link> elements".into()));
    }
    let mut parent_joint: Vec<Option<usize>> = vec![None; urdf.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); urdf.links.len()];
    let mut joint_names: HashMap<&str, usize> = HashMap::new();
    for (ji, j) in urdf.joints.iter().enumerate() {
        if joint_names.insert(j.name.as_str(), ji).is_some() {
            return Err(invalid(
                format!("joint name=\"{}\"", j.name),
                "a second joint has this name".into(),
            ));
        }
        let find = |role: &'static str, link: &str| {
            link_ids
                .get(link)
                .copied()
                .ok_or_else(|| UrdfError::MissingLink {
                    path: path.to_path_buf(),
                    joint: j.name.clone(),
                    role,
                    link: link.to_string(),
                })
        };
        let p = find("parent", &j.parent.link)?;
        let c = find("child", &j.child.link)?;
        if let Some(prev) = parent_joint[c] {
            return Err(UrdfError::NotATree {
                path: path.to_path_buf(),
                message: format!(
                    "link '{}' is the child of both joint '{}' and joint '{}'",
                    j.child.link, urdf.joints[prev].name, j.name
                ),
            });
        }
        parent_joint[c] = Some(ji);
        children[p].push(c);
    }
    let roots: Vec<usize> = (0..urdf.links.len())
        .filter(|&i| parent_joint[i].is_none())
        .collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(UrdfError::NotATree {
                path: path.to_path_buf(),
                message: "every link has a parent joint, so the joints form a cycle".into(),
            });
        }
        many => {
            let names: Vec<&str> = many.iter().map(|&i| urdf.links[i].name.as_str()).collect();
            return Err(UrdfError::NotATree {
                path: path.to_path_buf(),
                message: format!(
                    "links {} have no parent joint: expected exactly one root",
                    names.join(", ")
                ),
            });
        }
    };
    let mut reached = vec![false; urdf.links.len()];
    let mut todo = vec![root];
    while let Some(l) = todo.pop() {
        reached[l] = true;
        todo.extend(children[l].iter().copied());
    }
    if let Some(l) = reached.iter().position(|r| !r) {
        return Err(UrdfError::NotATree {
            path: path.to_path_buf(),
            message: format!(
                "the joints form a cycle through link '{}'",
                urdf.links[l].name
            ),
        });
    }
    Ok(root)
}

/// Every link's mass, inertia and visuals, validated (meshes kept as paths, with a warning for
/// each collision mesh skipped).
/// A link's `<collision>` primitives as engine-neutral shapes (meshes are left out: the caller
/// warns about them).
fn read_collisions(
    l: &urdf_rs::Link,
    friction: f64,
    bits: (u32, u32),
    path: &Path,
    base_dir: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<crate::Collision>, UrdfError> {
    let mut out = Vec::new();
    for c in &l.collision {
        if let urdf_rs::Geometry::Mesh { filename, scale } = &c.geometry {
            // A collision mesh collides as its convex hull (parry3d's), as MuJoCo's meshes do.
            let file = resolve_resource(filename, base_dir);
            let scale = scale.map_or([1.0; 3], |s| s.0);
            let hull = crate::mesh::read_vertices(&file, scale).and_then(|v| {
                crate::mesh::hull(&v)
                    .ok_or_else(|| format!("{}: its vertices span no volume", file.display()))
            });
            match hull {
                Ok(points) => out.push(crate::Collision {
                    shape: crate::Shape::ConvexHull { points },
                    origin: Transform::from_xyz_rpy(c.origin.xyz.0, c.origin.rpy.0),
                    friction,
                    contype: bits.0,
                    conaffinity: bits.1,
                }),
                Err(why) => warnings.push(format!(
                    "link '{}': a collision mesh is skipped ({why}); mass comes from <inertial>",
                    l.name
                )),
            }
            continue;
        }
        let shape = match &c.geometry {
            urdf_rs::Geometry::Box { size } => crate::Shape::Box {
                half_extents: size.0.map(|s| s / 2.0),
            },
            urdf_rs::Geometry::Cylinder { radius, length } => crate::Shape::Cylinder {
                radius: *radius,
                half_height: length / 2.0,
            },
            urdf_rs::Geometry::Capsule { radius, length } => crate::Shape::Capsule {
                radius: *radius,
                half_height: length / 2.0,
            },
            urdf_rs::Geometry::Sphere { radius } => crate::Shape::Sphere { radius: *radius },
            // Read above, as convex hulls.
            urdf_rs::Geometry::Mesh { .. } => continue,
        };
        // urdf-rs stands in a zero box for an empty <geometry/>: nothing to collide.
        if shape
            == (crate::Shape::Box {
                half_extents: [0.0; 3],
            })
        {
            continue;
        }
        shape
            .validate(&format!("link '{}' <collision>", l.name))
            .map_err(|e| UrdfError::Invalid {
                path: path.to_path_buf(),
                element: format!("link name=\"{}\"> <collision", l.name),
                message: e.to_string(),
            })?;
        out.push(crate::Collision {
            shape,
            origin: Transform::from_xyz_rpy(c.origin.xyz.0, c.origin.rpy.0),
            friction,
            contype: bits.0,
            conaffinity: bits.1,
        });
    }
    Ok(out)
}

fn read_links(
    urdf: &urdf_rs::Robot,
    extras: &Extras,
    path: &Path,
    base_dir: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<LinkInfo>, UrdfError> {
    let invalid = invalid_at(path);
    let mut links = Vec::with_capacity(urdf.links.len());
    for l in &urdf.links {
        let element = format!("link name=\"{}\"> <inertial", l.name);
        let m = l.inertial.mass.value;
        if m < 0.0 {
            return Err(invalid(element, format!("mass is {m}: expected >= 0")));
        }
        let i = &l.inertial.inertia;
        if let Some((what, v)) = [
            ("mass", m),
            ("ixx", i.ixx),
            ("ixy", i.ixy),
            ("ixz", i.ixz),
            ("iyy", i.iyy),
            ("iyz", i.iyz),
            ("izz", i.izz),
        ]
        .into_iter()
        .find(|(_, v)| v.abs() > MAX_MAGNITUDE)
        {
            return Err(invalid(
                element,
                format!(
                    "{what} is {v:e}: expected a magnitude of at most {MAX_MAGNITUDE:e} (the physics integrates in f32)"
                ),
            ));
        }
        let mut visuals = Vec::new();
        for v in &l.visual {
            let geometry = match &v.geometry {
                urdf_rs::Geometry::Box { size } => Geometry::Box { size: size.0 },
                urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
                    radius: *radius,
                    length: *length,
                },
                urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
                    radius: *radius,
                    length: *length,
                },
                urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere { radius: *radius },
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    if leaves_package(filename) {
                        warnings.push(format!(
                            "link '{}': mesh '{filename}' leaves its package: read inside the package as '{}'",
                            l.name,
                            resolve_resource(filename, base_dir).display()
                        ));
                    }
                    Geometry::Mesh {
                        path: resolve_resource(filename, base_dir),
                        scale: scale.map_or([1.0; 3], |s| s.0),
                    }
                }
            };
            if let Geometry::Mesh { path: mesh, .. } = &geometry
                && !mesh.is_file()
            {
                warnings.push(format!(
                    "link '{}': mesh '{}' not found (looked for {}): this visual is not drawn",
                    l.name,
                    match &v.geometry {
                        urdf_rs::Geometry::Mesh { filename, .. } => filename.as_str(),
                        _ => "",
                    },
                    mesh.display()
                ));
                continue;
            }
            visuals.push(Visual {
                geometry,
                origin: Transform::from_xyz_rpy(v.origin.xyz.0, v.origin.rpy.0),
                // A visual's own colour, else that of the robot-level material it names.
                rgba: v
                    .material
                    .as_ref()
                    .and_then(|m| {
                        m.color.as_ref().or_else(|| {
                            urdf.materials
                                .iter()
                                .find(|t| t.name == m.name)
                                .and_then(|t| t.color.as_ref())
                        })
                    })
                    .map(|c| c.rgba.0.map(|x| x as f32)),
            });
        }
        let friction = extras
            .friction
            .get(&l.name)
            .copied()
            .unwrap_or(crate::DEFAULT_FRICTION);
        let bits = extras.contact_bits.get(&l.name).copied().unwrap_or((1, 1));
        let collisions = read_collisions(l, friction, bits, path, base_dir, warnings)?;
        let o = &l.inertial.origin;
        links.push(LinkInfo {
            name: l.name.clone(),
            mass: m,
            inertial_origin: Transform::from_xyz_rpy(o.xyz.0, o.rpy.0),
            inertia: [
                [i.ixx, i.ixy, i.ixz],
                [i.ixy, i.iyy, i.iyz],
                [i.ixz, i.iyz, i.izz],
            ],
            visuals,
            collisions,
        });
    }
    Ok(links)
}

/// Every joint with its type, axis, limits, damping, and the extensions the XML pass found
/// (gear, armature, soft limit), validated; movable joints number their DoF in file order.
fn read_joints(
    urdf: &mut urdf_rs::Robot,
    extras: &Extras,
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<JointInfo>, UrdfError> {
    let invalid = invalid_at(path);
    let mut joints = Vec::with_capacity(urdf.joints.len());
    let mut dof = 0;
    for j in urdf.joints.iter_mut() {
        let element = format!("joint name=\"{}\"", j.name);
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            ref other => {
                return Err(UrdfError::UnsupportedJointType {
                    path: path.to_path_buf(),
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                });
            }
        };
        let a = j.axis.xyz.0;
        let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if kind.is_movable() && norm < 1e-9 {
            return Err(invalid(
                format!("{element}> <axis"),
                "axis is zero: expected a non-zero xyz".into(),
            ));
        }
        let axis = if norm > 0.0 { a.map(|x| x / norm) } else { a };
        let has_limit = extras.has_limit.contains(&j.name);
        let (lower, upper) = match kind {
            JointKind::Revolute | JointKind::Prismatic if has_limit => {
                if j.limit.lower > j.limit.upper {
                    return Err(invalid(
                        format!("{element}> <limit"),
                        format!(
                            "lower {} is above upper {}: expected lower <= upper",
                            j.limit.lower, j.limit.upper
                        ),
                    ));
                }
                (j.limit.lower, j.limit.upper)
            }
            JointKind::Revolute | JointKind::Prismatic => {
                warnings.push(format!(
                    "joint '{}': {} joint without <limit>: simulated as unlimited",
                    j.name,
                    kind.as_str()
                ));
                (f64::NEG_INFINITY, f64::INFINITY)
            }
            _ => (f64::NEG_INFINITY, f64::INFINITY),
        };
        if kind == JointKind::Revolute && !has_limit {
            // rapier-urdf would turn a missing limit into [0, 0]; an unlimited hinge is continuous.
            j.joint_type = urdf_rs::JointType::Continuous;
        }
        if j.mimic.is_some() {
            warnings.push(format!(
                "joint '{}': <mimic> is not simulated; the joint moves on its own",
                j.name
            ));
        }
        let damping = j.dynamics.as_ref().map_or(0.0, |d| d.damping);
        if damping < 0.0 {
            return Err(invalid(
                format!("{element}> <dynamics"),
                format!("damping is {damping}: expected >= 0"),
            ));
        }
        let gear = extras.gear.get(&j.name).copied().unwrap_or(1.0);
        let this_dof = kind.is_movable().then(|| {
            dof += 1;
            dof - 1
        });
        joints.push(JointInfo {
            name: j.name.clone(),
            kind,
            parent: j.parent.link.clone(),
            child: j.child.link.clone(),
            axis,
            origin: Transform::from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0),
            lower,
            upper,
            effort: (has_limit && j.limit.effort > 0.0).then_some(j.limit.effort),
            velocity: (has_limit && j.limit.velocity > 0.0).then_some(j.limit.velocity),
            damping,
            armature: extras.armature.get(&j.name).copied().unwrap_or(0.0),
            reference: extras.reference.get(&j.name).copied().unwrap_or(0.0),
            gear,
            soft_limit: extras.soft_limit.get(&j.name).copied(),
            engine_soft_limits: extras
                .engine_soft_limit
                .get(&j.name)
                .cloned()
                .unwrap_or_default(),
            dof: this_dof,
        });
    }
    Ok(joints)
}

/// Refuses a transmission or extension element naming no joint, and a soft limit on a joint
/// without a position limit.
fn check_extensions(joints: &[JointInfo], extras: &Extras, path: &Path) -> Result<(), UrdfError> {
    let invalid = invalid_at(path);
    for name in extras
        .gear
        .keys()
        .chain(extras.armature.keys())
        .chain(extras.reference.keys())
    {
        if !joints.iter().any(|j| &j.name == name) {
            return Err(invalid(
                format!("transmission or extension for joint \"{name}\""),
                "no joint of that name".into(),
            ));
        }
    }
    if let Some(j) = joints
        .iter()
        .find(|j| !j.kind.is_movable() && j.reference != 0.0)
    {
        return Err(invalid(
            format!("joint name=\"{}\"> <sacsim:reference", j.name),
            format!(
                "the {} joint has no coordinate to start at: expected a movable joint",
                j.kind.as_str()
            ),
        ));
    }
    for name in extras
        .soft_limit
        .keys()
        .chain(extras.engine_soft_limit.keys())
    {
        let limited = joints
            .iter()
            .any(|j| &j.name == name && (j.lower.is_finite() || j.upper.is_finite()));
        if !limited {
            return Err(invalid(
                format!("joint \"{name}\" <sacsim:soft_limit>"),
                "the joint has no position limit to soften (add a <limit lower upper>)".into(),
            ));
        }
    }
    Ok(())
}
