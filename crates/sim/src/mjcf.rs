//! MJCF robots: a MuJoCo model file read by rapier3d-mjcf (rapier's own loader: defaults,
//! includes, `inertiafromgeom`, one rapier body per joint) and written as the URDF of the same
//! tree, so both formats share one [`RobotDescription`](crate::RobotDescription) and one build.
//!
//! What neither sacsim nor the loader simulates is refused naming the file, the line and the
//! element (free and ball joints: sacsim's robots have a fixed base and one axis per joint); what
//! is approximated or not kept is a warning naming the element and its line.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::Path;

use quick_xml::events::Event;
use rapier3d::dynamics::{JointAxesMask, JointAxis, RigidBodyAdditionalMassProps};
use rapier3d::math::{Pose, Real};
use rapier3d_mjcf::mjcf_rs::body::{GeomType, JointType};
use rapier3d_mjcf::mjcf_rs::extras::ActuatorKind;
use rapier3d_mjcf::mjcf_rs::model::Model;
use rapier3d_mjcf::mjcf_rs::types::Tristate;
use rapier3d_mjcf::{MjcfLoaderOptions, MjcfRobot};

use crate::UrdfError;

/// Whether `text` is an MJCF document (its root element is `<mujoco>`).
pub fn is_mjcf(text: &str) -> bool {
    let mut reader = quick_xml::Reader::from_str(text);
    loop {
        match reader.read_event() {
            Ok(Event::Start(e)) | Ok(Event::Empty(e)) => return e.name().as_ref() == b"mujoco",
            Ok(Event::Eof) | Err(_) => return false,
            _ => {}
        }
    }
}

/// One element of the file, with its 1-based line.
struct Element {
    tag: String,
    attrs: HashMap<String, String>,
    line: usize,
}

fn scan(text: &str, path: &Path) -> Result<Vec<Element>, UrdfError> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut out = Vec::new();
    let line_at = |pos: usize| text[..pos.min(text.len())].matches('\n').count() + 1;
    loop {
        let pos = reader.buffer_position() as usize;
        match reader.read_event() {
            Ok(Event::Start(e)) | Ok(Event::Empty(e)) => {
                // The element starts after any whitespace before its `<`.
                let start = pos + text[pos..].find('<').unwrap_or(0);
                let attrs = e
                    .attributes()
                    .flatten()
                    .map(|a| {
                        (
                            String::from_utf8_lossy(a.key.as_ref()).into_owned(),
                            String::from_utf8_lossy(&a.value).into_owned(),
                        )
                    })
                    .collect();
                out.push(Element {
                    tag: String::from_utf8_lossy(e.name().as_ref()).into_owned(),
                    attrs,
                    line: line_at(start),
                });
            }
            Ok(Event::Eof) => return Ok(out),
            Err(e) => {
                return Err(UrdfError::Located {
                    path: path.to_path_buf(),
                    line: line_at(reader.buffer_position() as usize),
                    message: format!("malformed MJCF: {e}"),
                });
            }
            _ => {}
        }
    }
}

/// The first element with this tag (and, if given, this `name`).
fn find<'a>(elements: &'a [Element], tag: &str, name: Option<&str>) -> Option<&'a Element> {
    elements.iter().find(|e| {
        e.tag == tag && name.is_none_or(|n| e.attrs.get("name").map(String::as_str) == Some(n))
    })
}

fn refusal(path: &Path, line: usize, message: String) -> UrdfError {
    UrdfError::Located {
        path: path.to_path_buf(),
        line,
        message,
    }
}

/// Elements sacsim does not keep, with why.
const NOT_KEPT: &[(&str, &str)] = &[
    ("site", "sites are not kept"),
    ("camera", "cameras are not kept"),
    ("light", "lights are not kept"),
    ("sensor", "sensors are not simulated"),
    ("tendon", "tendons are not simulated"),
    ("equality", "equality constraints are not simulated"),
    (
        "keyframe",
        "keyframes are not read: a task sets its own start states",
    ),
    (
        "exclude",
        "<contact><exclude> is not kept: links joined by a joint never touch, all others may",
    ),
    ("pair", "<contact><pair> is not kept"),
    ("texture", "textures are not kept"),
    ("material", "materials are not kept (a geom's own rgba is)"),
    ("skin", "skins are not kept"),
    ("flexcomp", "flexes are not simulated"),
    ("composite", "composites are not simulated"),
    ("plugin", "plugins are not simulated"),
];

/// Attributes whose value sacsim does not use, with why.
const NOT_USED: &[(&str, &str, &str)] = &[
    (
        "joint",
        "frictionloss",
        "joint friction loss is not simulated",
    ),
    ("joint", "stiffness", "joint springs are not simulated"),
    ("joint", "springref", "joint springs are not simulated"),
    ("joint", "springdamper", "joint springs are not simulated"),
    (
        "joint",
        "solreflimit",
        "MuJoCo's soft limits are not translated: limits are rapier's hard ones",
    ),
    (
        "joint",
        "solimplimit",
        "MuJoCo's soft limits are not translated: limits are rapier's hard ones",
    ),
    (
        "geom",
        "solref",
        "MuJoCo's contact softness is not translated: rapier's contacts are rigid",
    ),
    (
        "geom",
        "solimp",
        "MuJoCo's contact softness is not translated: rapier's contacts are rigid",
    ),
    ("geom", "margin", "contact margins are not kept"),
    (
        "option",
        "timestep",
        "the step is the task's (`--dt`, the env's timing), not the file's",
    ),
    (
        "option",
        "integrator",
        "rapier integrates with its own scheme",
    ),
    ("option", "gravity", "gravity is the task's, not the file's"),
];

fn warnings_for(elements: &[Element], model: &Model) -> Vec<String> {
    let mut w = Vec::new();
    let mut counts: BTreeMap<&str, (usize, usize, &str)> = BTreeMap::new();
    for e in elements {
        if let Some((tag, why)) = NOT_KEPT.iter().find(|(t, _)| *t == e.tag) {
            counts.entry(tag).or_insert((0, e.line, why)).0 += 1;
        }
    }
    for (tag, (n, line, why)) in counts {
        w.push(format!("<{tag}> ({n}, the first at line {line}): {why}"));
    }
    let mut attrs: BTreeMap<(&str, &str), (usize, usize, &str)> = BTreeMap::new();
    for e in elements {
        for (tag, attr, why) in NOT_USED {
            if e.tag == *tag && e.attrs.contains_key(*attr) {
                attrs.entry((tag, attr)).or_insert((0, e.line, why)).0 += 1;
            }
        }
    }
    for ((tag, attr), (n, line, why)) in attrs {
        w.push(format!(
            "<{tag} {attr}> ({n}, the first at line {line}): {why}"
        ));
    }
    for e in elements.iter().filter(|e| e.tag == "geom") {
        let t = e.attrs.get("type").map(String::as_str);
        match t {
            Some("ellipsoid") => w.push(format!(
                "line {}: <geom type=\"ellipsoid\">: not kept as a collision shape (rapier has no ellipsoid); its mass still counts",
                e.line
            )),
            Some("mesh") | Some("hfield") | Some("sdf") => w.push(format!(
                "line {}: <geom type=\"{}\">: not kept as a collision shape or visual; its mass still counts",
                e.line,
                t.unwrap_or_default()
            )),
            _ => {}
        }
    }
    for a in &model.actuators {
        if a.kind != ActuatorKind::Motor {
            let name = a.name.clone().or(a.joint.clone()).unwrap_or_default();
            let line = elements
                .iter()
                .find(|e| e.attrs.get("name") == Some(&name) || e.attrs.get("joint") == Some(&name))
                .map_or(0, |e| e.line);
            w.push(format!(
                "line {line}: actuator '{name}' ({:?}): only <motor> is read; sacsim drives joints by torque or by its own position servos",
                a.kind
            ));
        } else if a.joint.is_none() {
            w.push(format!(
                "actuator '{}': a motor on a tendon, site or body is not kept",
                a.name.clone().unwrap_or_default()
            ));
        }
    }
    w
}

/// A pose in f64: translation and a rotation matrix.
#[derive(Clone, Copy)]
struct Frame {
    t: [f64; 3],
    q: [f64; 4],
}

impl Frame {
    const IDENTITY: Frame = Frame {
        t: [0.0; 3],
        q: [0.0, 0.0, 0.0, 1.0],
    };

    fn of(p: &Pose) -> Frame {
        let r = p.rotation;
        let q = [r.x as f64, r.y as f64, r.z as f64, r.w as f64];
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        Frame {
            t: [
                p.translation.x as f64,
                p.translation.y as f64,
                p.translation.z as f64,
            ],
            q: q.map(|x| x / n),
        }
    }

    fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        crate::Transform {
            translation: [0.0; 3],
            rotation: self.q,
        }
        .rotate(v)
    }

    fn mul(&self, o: &Frame) -> Frame {
        let [x1, y1, z1, w1] = self.q;
        let [x2, y2, z2, w2] = o.q;
        let q = [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ];
        let r = self.rotate(o.t);
        Frame {
            t: [r[0] + self.t[0], r[1] + self.t[1], r[2] + self.t[2]],
            q,
        }
    }

    fn inverse(&self) -> Frame {
        let [x, y, z, w] = self.q;
        let inv = Frame {
            t: [0.0; 3],
            q: [-x, -y, -z, w],
        };
        let r = inv.rotate(self.t);
        Frame {
            t: [-r[0], -r[1], -r[2]],
            q: inv.q,
        }
    }

    /// URDF's fixed-axis roll, pitch, yaw (`Rz(yaw) Ry(pitch) Rx(roll)`).
    fn rpy(&self) -> [f64; 3] {
        let [x, y, z, w] = self.q;
        let r00 = 1.0 - 2.0 * (y * y + z * z);
        let r10 = 2.0 * (x * y + w * z);
        let r20 = 2.0 * (x * z - w * y);
        let r21 = 2.0 * (y * z + w * x);
        let r22 = 1.0 - 2.0 * (x * x + y * y);
        let r11 = 1.0 - 2.0 * (x * x + z * z);
        let r12 = 2.0 * (y * z - w * x);
        if r20.abs() < 1.0 - 1e-12 {
            [r21.atan2(r22), (-r20).asin(), r10.atan2(r00)]
        } else {
            // Pitch at +-90 degrees: roll and yaw turn about the same axis; yaw is taken as 0.
            let pitch = if r20 < 0.0 {
                std::f64::consts::FRAC_PI_2
            } else {
                -std::f64::consts::FRAC_PI_2
            };
            [(-r12).atan2(r11), pitch, 0.0]
        }
    }

    /// A rotation taking the z axis onto `dir` (a unit vector).
    fn z_onto(dir: [f64; 3]) -> [f64; 4] {
        // The half-way quaternion between z and dir.
        let [x, y, z] = dir;
        if z < -1.0 + 1e-12 {
            return [1.0, 0.0, 0.0, 0.0];
        }
        let q = [-y, x, 0.0, 1.0 + z];
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        q.map(|v| v / n)
    }
}

/// A number as the file's author most likely wrote it: f32 values (rapier's) by their shortest
/// f32 spelling, so 0.1 stays 0.1 rather than 0.10000000149.
fn num32(v: Real) -> String {
    let s = format!("{v}");
    if s.contains('e') || s.contains('.') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

/// An f32 value (rapier's) as the f64 its shortest spelling reads as: 0.1f32 becomes 0.1.
fn as_written(v: Real) -> f64 {
    format!("{v}").parse().unwrap_or(v as f64)
}

fn num(v: f64) -> String {
    format!("{v:?}")
}

fn origin(f: &Frame) -> String {
    let rpy = f.rpy();
    format!(
        "<origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
        num(f.t[0]),
        num(f.t[1]),
        num(f.t[2]),
        num(rpy[0]),
        num(rpy[1]),
        num(rpy[2])
    )
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// One shape of a body, in the body's frame, as URDF geometry text.
fn geometry(shape: &dyn rapier3d::geometry::Shape, pose: &Frame) -> Option<(Frame, String)> {
    if let Some(b) = shape.as_ball() {
        return Some((*pose, format!("<sphere radius=\"{}\"/>", num32(b.radius))));
    }
    if let Some(c) = shape.as_cuboid() {
        let h = c.half_extents;
        return Some((
            *pose,
            format!(
                "<box size=\"{} {} {}\"/>",
                num32(2.0 * h.x),
                num32(2.0 * h.y),
                num32(2.0 * h.z)
            ),
        ));
    }
    if let Some(c) = shape.as_capsule() {
        let (a, b) = (c.segment.a, c.segment.b);
        let d = [(b.x - a.x) as f64, (b.y - a.y) as f64, (b.z - a.z) as f64];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let dir = if len > 0.0 {
            d.map(|v| v / len)
        } else {
            [0.0, 0.0, 1.0]
        };
        let local = Frame {
            t: [
                (a.x as f64 + b.x as f64) / 2.0,
                (a.y as f64 + b.y as f64) / 2.0,
                (a.z as f64 + b.z as f64) / 2.0,
            ],
            q: Frame::z_onto(dir),
        };
        let length = (c.segment.b - c.segment.a).length();
        return Some((
            pose.mul(&local),
            format!(
                "<capsule radius=\"{}\" length=\"{}\"/>",
                num32(c.radius),
                num32(length)
            ),
        ));
    }
    if let Some(c) = shape.as_cylinder() {
        // rapier's cylinders stand along y, URDF's along z.
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let local = Frame {
            t: [0.0; 3],
            q: [-s, 0.0, 0.0, s],
        };
        return Some((
            pose.mul(&local),
            format!(
                "<cylinder radius=\"{}\" length=\"{}\"/>",
                num32(c.radius),
                num32(2.0 * c.half_height)
            ),
        ));
    }
    if shape.as_halfspace().is_some() {
        // A ground plane: a box whose top face is the plane (URDF has no planes).
        let local = Frame {
            t: [0.0, 0.0, -0.5],
            q: [0.0, 0.0, 0.0, 1.0],
        };
        return Some((pose.mul(&local), "<box size=\"1000 1000 1\"/>".into()));
    }
    None
}

/// Reads the MJCF text and writes the URDF of the same robot, with the warnings of what it does
/// not keep.
pub(crate) fn to_urdf(
    text: &str,
    path: &Path,
    base_dir: &Path,
) -> Result<(String, Vec<String>), UrdfError> {
    let elements = scan(text, path)?;
    for e in &elements {
        let kind = e.attrs.get("type").map(String::as_str);
        if e.tag == "freejoint" || (e.tag == "joint" && kind == Some("free")) {
            return Err(refusal(
                path,
                e.line,
                format!(
                    "<{}{}>: a free joint; sacsim's robots have a fixed base (a free object belongs in the task's surroundings)",
                    e.tag,
                    e.attrs
                        .get("name")
                        .map_or(String::new(), |n| format!(" name=\"{n}\""))
                ),
            ));
        }
        if e.tag == "joint" && kind == Some("ball") {
            return Err(refusal(
                path,
                e.line,
                format!(
                    "<joint name=\"{}\" type=\"ball\">: ball joints are not simulated (hinge and slide are)",
                    e.attrs.get("name").cloned().unwrap_or_default()
                ),
            ));
        }
        if e.tag == "compiler" && e.attrs.get("coordinate").map(String::as_str) == Some("global") {
            return Err(refusal(
                path,
                e.line,
                "<compiler coordinate=\"global\">: only local coordinates are read".into(),
            ));
        }
    }
    let model = Model::from_str(text, base_dir).map_err(|e| UrdfError::Parse {
        path: path.to_path_buf(),
        message: format!("MJCF: {e}"),
    })?;
    // Joint types that come from a <default> class rather than the element itself.
    for (_, b) in model.bodies_iter() {
        for j in &b.body.joints {
            if matches!(j.type_, JointType::Free | JointType::Ball) {
                let line = b
                    .body
                    .name
                    .as_deref()
                    .and_then(|n| find(&elements, "body", Some(n)))
                    .map_or(0, |e| e.line);
                return Err(refusal(
                    path,
                    line,
                    format!(
                        "<body name=\"{}\">: joint '{}' is a {} joint (from its class); sacsim simulates hinge and slide joints on a fixed base",
                        b.body.name.clone().unwrap_or_default(),
                        j.name.clone().unwrap_or_default(),
                        if j.type_ == JointType::Free {
                            "free"
                        } else {
                            "ball"
                        }
                    ),
                ));
            }
        }
    }
    let options = MjcfLoaderOptions {
        create_colliders_from_collision_shapes: true,
        create_colliders_from_visual_shapes: false,
        apply_imported_mass_props: true,
        make_roots_fixed: true,
        skip_plane_geoms: false,
        ..MjcfLoaderOptions::default()
    };
    let robot = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        MjcfRobot::from_model(&model, options, base_dir)
    }))
    .map_err(|p| UrdfError::Parse {
        path: path.to_path_buf(),
        message: format!(
            "MJCF: rapier3d-mjcf could not convert the model: {}",
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default()
        ),
    })?;
    let mut warnings = warnings_for(&elements, &model);
    let urdf = write_urdf(&model, &robot, path, &elements, &mut warnings)?;
    Ok((urdf, warnings))
}

fn write_urdf(
    model: &Model,
    robot: &MjcfRobot,
    path: &Path,
    elements: &[Element],
    warnings: &mut Vec<String>,
) -> Result<String, UrdfError> {
    let n = robot.bodies.len();
    // MuJoCo's contact takes the larger condim of its two geoms, and condim 1 is frictionless:
    // friction is off only where every geom that collides has condim 1.
    let frictionless = model
        .bodies
        .iter()
        .flat_map(|b| &b.body.geoms)
        .filter(|g| g.contype != 0 || g.conaffinity != 0)
        .all(|g| g.condim == 1);
    if !frictionless
        && model
            .bodies
            .iter()
            .flat_map(|b| &b.body.geoms)
            .any(|g| (g.contype != 0 || g.conaffinity != 0) && g.condim == 1)
    {
        warnings.push(
            "<geom condim=\"1\"> beside geoms with friction: every contact has friction (the larger of its two geoms'), as MuJoCo's does once one of its geoms has condim 3"
                .into(),
        );
    }
    // Unique link names: the body's own, else a synthesized one.
    let mut names: Vec<String> = Vec::with_capacity(n);
    let mut taken: HashMap<String, usize> = HashMap::new();
    for (i, b) in robot.bodies.iter().enumerate() {
        let base = match (&b.name, i) {
            (_, 0) => "world".to_string(),
            (Some(s), _) if !s.is_empty() => s.clone(),
            _ => format!("body{i}"),
        };
        let count = taken.entry(base.clone()).or_insert(0);
        names.push(if *count == 0 {
            base.clone()
        } else {
            format!("{base}_{count}")
        });
        *count += 1;
    }
    // The joint into each body, and each body's URDF frame (its joint's frame) in its own frame.
    let mut into: Vec<Option<usize>> = vec![None; n];
    for (k, j) in robot.joints.iter().enumerate() {
        if into[j.link2].is_some() {
            return Err(UrdfError::NotATree {
                path: path.to_path_buf(),
                message: format!("body '{}' has two parent joints", names[j.link2]),
            });
        }
        into[j.link2] = Some(k);
    }
    let frame_of = |i: usize| -> Frame {
        into[i].map_or(Frame::IDENTITY, |k| {
            Frame::of(&robot.joints[k].joint.local_frame2)
        })
    };
    let mut out = String::new();
    let robot_name = model.name.clone().unwrap_or_else(|| "mjcf".into());
    let _ = writeln!(out, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        out,
        "<robot name=\"{}\" xmlns:sacsim=\"urn:sacsim\">",
        xml_escape(&robot_name)
    );
    // MuJoCo collides every pair of geoms except a body's with its parent's.
    let _ = writeln!(out, "  <sacsim:self_collision/>");
    let mut joints_text = String::new();
    for (i, b) in robot.bodies.iter().enumerate() {
        let to_link = frame_of(i).inverse();
        let _ = writeln!(out, "  <link name=\"{}\">", xml_escape(&names[i]));
        if let Some(RigidBodyAdditionalMassProps::MassProps(mp)) =
            b.body.mass_properties().additional_local_mprops.as_deref()
        {
            let mass = mp.mass();
            if mass > 0.0 {
                let inertial = to_link.mul(&Frame::of(&Pose::from_parts(
                    mp.local_com,
                    mp.principal_inertia_local_frame,
                )));
                let pi = mp.principal_inertia();
                // The tensor in the link frame (rapier-urdf reads it so), from the principal
                // axes: R diag(p) R^T.
                let principal = crate::Transform {
                    translation: inertial.t,
                    rotation: inertial.q,
                };
                let diag = [
                    [pi.x as f64, 0.0, 0.0],
                    [0.0, pi.y as f64, 0.0],
                    [0.0, 0.0, pi.z as f64],
                ];
                let t = crate::math::rotate_inertia(&principal, &diag);
                let _ = writeln!(
                    out,
                    "    <inertial><origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/><mass value=\"{}\"/><inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/></inertial>",
                    num(inertial.t[0]),
                    num(inertial.t[1]),
                    num(inertial.t[2]),
                    num32(mass),
                    num(t[0][0]),
                    num(t[0][1]),
                    num(t[0][2]),
                    num(t[1][1]),
                    num(t[1][2]),
                    num(t[2][2])
                );
            }
        }
        let mut friction: Option<f64> = None;
        let mut frictions = Vec::new();
        let mut bits: Vec<(u32, u32)> = Vec::new();
        if b.mjcf_body_id != 0 || i == 0 {
            let geoms = &model.bodies[b.mjcf_body_id].body.geoms;
            if !b.is_intermediate {
                for g in geoms
                    .iter()
                    .filter(|g| g.contype != 0 || g.conaffinity != 0)
                {
                    if matches!(
                        g.type_,
                        GeomType::Plane
                            | GeomType::Sphere
                            | GeomType::Capsule
                            | GeomType::Cylinder
                            | GeomType::Box
                    ) {
                        frictions.push(if frictionless { 0.0 } else { g.friction[0] });
                        bits.push((g.contype, g.conaffinity));
                    }
                }
            }
        }
        if let Some(&f) = frictions.first() {
            if frictions.iter().any(|&g| g != f) {
                warnings.push(format!(
                    "body '{}': its geoms have different frictions; the link takes the largest",
                    names[i]
                ));
            }
            friction = Some(frictions.iter().copied().fold(f, f64::max));
        }
        for c in &b.colliders {
            if let Some((pose, geom)) = geometry(c.shape(), &to_link.mul(&Frame::of(c.position())))
            {
                let plane = c.shape().as_halfspace().is_some();
                if !plane {
                    let _ = writeln!(
                        out,
                        "    <visual>{}<geometry>{geom}</geometry></visual>",
                        origin(&pose)
                    );
                }
                let _ = writeln!(
                    out,
                    "    <collision>{}<geometry>{geom}</geometry></collision>",
                    origin(&pose)
                );
                if plane {
                    warnings.push(format!(
                        "body '{}': a plane geom is a 1000 m box whose top face is the plane",
                        names[i]
                    ));
                }
            }
        }
        for v in &b.visual_meshes {
            if let Some((pose, geom)) =
                geometry(v.shape.as_ref(), &to_link.mul(&Frame::of(&v.local_pose)))
            {
                let rgba = v.rgba.map_or(String::new(), |c| {
                    format!(
                        "<material name=\"\"><color rgba=\"{} {} {} {}\"/></material>",
                        c[0], c[1], c[2], c[3]
                    )
                });
                let _ = writeln!(
                    out,
                    "    <visual>{}<geometry>{geom}</geometry>{rgba}</visual>",
                    origin(&pose)
                );
            }
        }
        if let Some(f) = friction.filter(|_| !b.colliders.is_empty()) {
            let _ = writeln!(out, "    <sacsim:friction value=\"{}\"/>", num(f));
        }
        if let Some(&first) = bits.first().filter(|_| !b.colliders.is_empty()) {
            let (ct, ca) = bits
                .iter()
                .fold((0, 0), |(ct, ca), &(t, a)| (ct | t, ca | a));
            if bits.iter().any(|&x| x != first) {
                warnings.push(format!(
                    "body '{}': its geoms have different contype/conaffinity; the link takes their union ({ct}, {ca})",
                    names[i]
                ));
            }
            if (ct, ca) != (1, 1) {
                let _ = writeln!(
                    out,
                    "    <sacsim:contact_bits contype=\"{ct}\" conaffinity=\"{ca}\"/>"
                );
            }
        }
        let _ = writeln!(out, "  </link>");
        if i == 0 {
            continue;
        }
        // The joint into this body; a body welded to the world has none in the loader's list.
        let (parent, kind, joint_frame, name, limits, damping, armature, reference) = match into[i]
        {
            Some(k) => {
                let j = &robot.joints[k];
                let locked = j.joint.locked_axes;
                let (kind, axis) = if locked == JointAxesMask::LOCKED_REVOLUTE_AXES {
                    ("revolute", JointAxis::AngX)
                } else if locked == JointAxesMask::LOCKED_PRISMATIC_AXES {
                    ("prismatic", JointAxis::LinX)
                } else if locked == JointAxesMask::LOCKED_FIXED_AXES {
                    ("fixed", JointAxis::LinX)
                } else {
                    let line = j
                        .name
                        .as_deref()
                        .and_then(|n| find(elements, "joint", Some(n)))
                        .map_or(0, |e| e.line);
                    return Err(refusal(
                        path,
                        line,
                        format!(
                            "joint '{}': not one axis of rotation or translation",
                            j.name.clone().unwrap_or_default()
                        ),
                    ));
                };
                let limits =
                    (kind != "fixed" && j.joint.limit_axes.contains(axis.into())).then(|| {
                        let l = &j.joint.limits[axis as usize];
                        (l.min, l.max)
                    });
                let kind = if kind == "revolute" && limits.is_none() {
                    "continuous"
                } else {
                    kind
                };
                let name = j
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("{}_fixed", names[i]));
                let mut joint_frame = frame_of(j.link1)
                    .inverse()
                    .mul(&Frame::of(&j.joint.local_frame1));
                // MJCF's `ref`: the body's declared pose is where the joint reads `ref`. The
                // loader counts from that pose (limits `range - ref`); sacsim counts as MuJoCo
                // does, so the joint frame turns (or slides) back by `ref` about its axis,
                // the limits are the file's range, and the joint starts at `ref`.
                let reference = robot.qpos_dofs.iter().find(|d| d.joint == Some(k)).map_or(
                    0.0,
                    |d| match kind {
                        "prismatic" => as_written(d.reference * d.scale),
                        "fixed" => 0.0,
                        _ => as_written(d.reference),
                    },
                );
                let limits = limits.map(|(lo, hi)| {
                    (
                        (lo as f64 + reference) as Real,
                        (hi as f64 + reference) as Real,
                    )
                });
                if reference != 0.0 {
                    let back = if kind == "prismatic" {
                        Frame {
                            t: [-reference, 0.0, 0.0],
                            q: [0.0, 0.0, 0.0, 1.0],
                        }
                    } else {
                        let h = -0.5 * reference;
                        Frame {
                            t: [0.0; 3],
                            q: [h.sin(), 0.0, 0.0, h.cos()],
                        }
                    };
                    joint_frame = joint_frame.mul(&back);
                }
                (
                    j.link1,
                    kind,
                    joint_frame,
                    name,
                    limits,
                    j.damping_per_dof,
                    j.armature_per_dof,
                    reference,
                )
            }
            None => (
                0,
                "fixed",
                Frame::of(b.body.position()),
                format!("{}_weld", names[i]),
                None,
                0.0,
                0.0,
                0.0,
            ),
        };
        let mut transmission = String::new();
        let _ = writeln!(
            joints_text,
            "  <joint name=\"{}\" type=\"{kind}\">",
            xml_escape(&name)
        );
        let _ = writeln!(
            joints_text,
            "    <parent link=\"{}\"/><child link=\"{}\"/>",
            xml_escape(&names[parent]),
            xml_escape(&names[i])
        );
        let _ = writeln!(joints_text, "    {}", origin(&joint_frame));
        if kind != "fixed" {
            let _ = writeln!(joints_text, "    <axis xyz=\"1 0 0\"/>");
            // The motor on this joint: its gear, and the torque its control range allows.
            let motor = model
                .actuators
                .iter()
                .find(|a| a.kind == ActuatorKind::Motor && a.joint.as_deref() == Some(&name));
            let effort = motor.and_then(|a| {
                let limited = match a.ctrl_limited {
                    Tristate::True => true,
                    Tristate::False => false,
                    Tristate::Auto => a.ctrl_range.is_some(),
                };
                a.ctrl_range
                    .filter(|_| limited)
                    .map(|r| a.gear[0].abs() * r[0].abs().max(r[1].abs()))
            });
            let effort = effort.map_or(String::new(), |e| format!(" effort=\"{}\"", num(e)));
            match limits {
                Some((lo, hi)) => {
                    let _ = writeln!(
                        joints_text,
                        "    <limit lower=\"{}\" upper=\"{}\"{effort} velocity=\"1000\"/>",
                        num32(lo),
                        num32(hi)
                    );
                }
                None if kind == "prismatic" && !effort.is_empty() => {
                    warnings.push(format!(
                        "joint '{name}': an unlimited slide keeps no effort limit (its motor's control range)"
                    ));
                }
                None if kind == "prismatic" => {}
                None if !effort.is_empty() => {
                    let _ = writeln!(joints_text, "    <limit{effort} velocity=\"1000\"/>");
                }
                None => {}
            }
            let _ = writeln!(
                joints_text,
                "    <dynamics damping=\"{}\"/>",
                num32(damping)
            );
            if reference != 0.0 {
                let _ = writeln!(
                    joints_text,
                    "    <sacsim:reference value=\"{}\"/>",
                    num(reference)
                );
            }
            if armature > 0.0 {
                let _ = writeln!(
                    joints_text,
                    "    <sacsim:armature value=\"{}\"/>",
                    num32(armature)
                );
            }
            if let Some(a) = motor.filter(|a| a.gear[0] != 1.0) {
                transmission = format!(
                    "  <transmission name=\"{0}_transmission\"><joint name=\"{0}\"/><actuator name=\"{1}\"><mechanicalReduction>{2}</mechanicalReduction></actuator></transmission>\n",
                    xml_escape(&name),
                    xml_escape(&a.name.clone().unwrap_or_else(|| format!("{name}_motor"))),
                    num(a.gear[0])
                );
            }
        }
        let _ = writeln!(joints_text, "  </joint>");
        joints_text.push_str(&transmission);
    }
    out.push_str(&joints_text);
    out.push_str("</robot>\n");
    Ok(out)
}
