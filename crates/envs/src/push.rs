//! The push task of env spec files (`kind = "push"`): the reach task's arm pushes an object
//! across a table to a goal region, with friction under gravity, its reward staged as
//! ManiSkill's PushCube-v1 shapes it. Parsing, the scene it builds, and the reward; the env
//! itself is [`crate::Reach`] with an object.

use sacsim_sim::{ObjectInfo, Shape, StaticInfo, Surroundings, Transform};

use crate::EnvError;
use crate::reach::Reader;

/// Keys only a push spec holds.
pub(crate) const PUSH_KEYS: &[&str] = &[
    "object_shape",
    "object_half_extents",
    "object_radius",
    "object_half_height",
    "object_mass",
    "object_friction",
    "object_start_min",
    "object_start_max",
    "object_goal_min_distance",
    "table_height",
    "table_min",
    "table_max",
    "table_friction",
    "table_thickness",
    "goal_min",
    "goal_max",
    "reach_threshold",
    "ee_radius",
    "success_bonus",
];

/// How far behind the object's face the push pose sits (m).
pub const PUSH_POSE_MARGIN: f64 = 0.01;

/// The object, the table and the goal region of a push task.
#[derive(Debug, Clone, PartialEq)]
pub struct PushSpec {
    /// The object's shape: a box (half extents) or a cylinder (radius, half height), standing
    /// on the table.
    pub object_shape: Shape,
    /// Its mass (kg).
    pub object_mass: f64,
    /// Its sliding friction.
    pub object_friction: f64,
    /// Its start region on the table: `(min, max)` of x and y (m).
    pub start: ([f64; 2], [f64; 2]),
    /// A start is redrawn until the object is at least this far from the goal (m).
    pub goal_min_distance: f64,
    /// The height of the table's top (m).
    pub table_height: f64,
    /// The table top's extent: `(min, max)` of x and y (m).
    pub table: ([f64; 2], [f64; 2]),
    /// The table's thickness (m).
    pub table_thickness: f64,
    /// The table's friction.
    pub table_friction: f64,
    /// The goal region on the table: `(min, max)` of x and y (m).
    pub goal: ([f64; 2], [f64; 2]),
    /// The end effector counts as behind the object within this distance of the push pose (m).
    pub reach_threshold: f64,
    /// The radius of the end effector's contact surface around its point (m): a tool sphere's
    /// radius. The push pose keeps that much more room behind the object's face, and sits at
    /// least that high above the table, so the pose is one the end effector can take.
    pub ee_radius: f64,
    /// Reward added on every step that is a success.
    pub success_bonus: f64,
}

impl PushSpec {
    /// Half the object's height: its centre's height above the table top.
    pub fn half_height(&self) -> f64 {
        match self.object_shape {
            Shape::Box { half_extents } => half_extents[2],
            Shape::Cylinder { half_height, .. } => half_height,
            _ => 0.0,
        }
    }

    /// The object's extent from its centre along the unit direction `d` of the table plane (its
    /// support function, upright and unrotated).
    pub fn extent_along(&self, d: [f64; 2]) -> f64 {
        match self.object_shape {
            Shape::Box { half_extents: h } => h[0] * d[0].abs() + h[1] * d[1].abs(),
            Shape::Cylinder { radius, .. } => radius,
            _ => 0.0,
        }
    }

    /// The object's footprint radius on the table (m).
    pub fn footprint(&self) -> f64 {
        match self.object_shape {
            Shape::Box { half_extents: h } => (h[0] * h[0] + h[1] * h[1]).sqrt(),
            Shape::Cylinder { radius, .. } => radius,
            _ => 0.0,
        }
    }

    /// The object's pose standing at `(x, y)` on the table.
    pub fn pose_at(&self, x: f64, y: f64) -> Transform {
        Transform {
            translation: [x, y, self.table_height + self.half_height()],
            rotation: [0.0, 0.0, 0.0, 1.0],
        }
    }

    /// The object (at the centre of its start region) and the table, for the simulation.
    pub fn surroundings(&self) -> Surroundings {
        let (lo, hi) = self.start;
        let (tlo, thi) = self.table;
        let half = self.table_thickness / 2.0;
        Surroundings {
            objects: vec![ObjectInfo {
                name: "object".into(),
                shape: self.object_shape.clone(),
                mass: self.object_mass,
                friction: self.object_friction,
                pose: self.pose_at((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0),
            }],
            statics: vec![StaticInfo {
                name: "table".into(),
                shape: Shape::Box {
                    half_extents: [(thi[0] - tlo[0]) / 2.0, (thi[1] - tlo[1]) / 2.0, half],
                },
                friction: self.table_friction,
                pose: Transform {
                    translation: [
                        (tlo[0] + thi[0]) / 2.0,
                        (tlo[1] + thi[1]) / 2.0,
                        self.table_height - half,
                    ],
                    rotation: [0.0, 0.0, 0.0, 1.0],
                },
            }],
            ..Default::default()
        }
    }

    /// Whether the object at `p` is still on the table: its centre above the top, inside its
    /// extent.
    pub fn on_table(&self, p: [f64; 3]) -> bool {
        let (lo, hi) = self.table;
        p[2] > self.table_height + 0.5 * self.half_height()
            && (0..2).all(|k| p[k] >= lo[k] && p[k] <= hi[k])
    }

    /// The push pose: `PUSH_POSE_MARGIN` plus `ee_radius` behind the object's face opposite the
    /// goal, at the object's height or `ee_radius` above the table, whichever is higher.
    pub fn push_pose(&self, object: [f64; 3], goal: [f64; 3]) -> [f64; 3] {
        let (dx, dy) = (goal[0] - object[0], goal[1] - object[1]);
        let n = (dx * dx + dy * dy).sqrt();
        let d = if n > 1e-9 {
            [dx / n, dy / n]
        } else {
            [1.0, 0.0]
        };
        let back = self.extent_along(d) + PUSH_POSE_MARGIN + self.ee_radius;
        let z = object[2].max(self.table_height + self.ee_radius);
        [object[0] - d[0] * back, object[1] - d[1] * back, z]
    }

    /// The staged reward terms `(reward_reach, reward_push, reward_success, success)` with the
    /// end effector at `ee`, the object at `object`, the goal at `goal`.
    pub fn reward(
        &self,
        ee: [f64; 3],
        object: [f64; 3],
        goal: [f64; 3],
        success_threshold: f64,
    ) -> (f64, f64, f64, bool) {
        let pose = self.push_pose(object, goal);
        let d_reach = dist3(ee, pose);
        let reward_reach = 1.0 - (5.0 * d_reach).tanh();
        let d_goal = dist2(object, goal);
        let reward_push = if d_reach < self.reach_threshold {
            1.0 - (5.0 * d_goal).tanh()
        } else {
            0.0
        };
        let success = d_goal < success_threshold && self.on_table(object);
        let reward_success = if success { self.success_bonus } else { 0.0 };
        (reward_reach, reward_push, reward_success, success)
    }
}

pub(crate) fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Distance in the table's plane.
pub(crate) fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

fn region(r: &Reader, min: &str, max: &str) -> Result<([f64; 2], [f64; 2]), EnvError> {
    let two = |key: &str| -> Result<[f64; 2], EnvError> {
        match r.numbers(key)? {
            None => Err(r.bad(key, "missing: expected [x, y] (m) of the region's corner")),
            Some(v) if v.len() == 2 && v.iter().all(|c| c.abs() <= 1e3) => Ok([v[0], v[1]]),
            Some(v) => Err(r.bad(
                key,
                format!(
                    "has {} numbers: expected 2 (x, y) of magnitude at most 1e3 m",
                    v.len()
                ),
            )),
        }
    };
    let (lo, hi) = (two(min)?, two(max)?);
    if lo[0] > hi[0] || lo[1] > hi[1] {
        return Err(r.bad(
            min,
            format!("{lo:?} is above {max} {hi:?} on an axis: expected min <= max"),
        ));
    }
    Ok((lo, hi))
}

/// Reads the push keys of a spec.
pub(crate) fn parse(r: &Reader) -> Result<PushSpec, EnvError> {
    let positive = |key: &str, default: Option<f64>, hi: f64| -> Result<f64, EnvError> {
        match (r.number(key)?, default) {
            (Some(v), _) | (None, Some(v)) if v > 0.0 && v <= hi => Ok(v),
            (Some(v), _) => Err(r.bad(key, format!("is {v}: expected a number > 0 and <= {hi}"))),
            (None, _) => Err(r.bad(key, "missing: expected a number > 0")),
        }
    };
    let shape = match r.string("object_shape")?.as_deref() {
        None | Some("box") => {
            for key in ["object_radius", "object_half_height"] {
                if r.has(key) {
                    return Err(r.bad(key, "applies to object_shape = \"cylinder\" only"));
                }
            }
            let h = r.vec3("object_half_extents")?.ok_or_else(|| {
                r.bad(
                    "object_half_extents",
                    "missing: expected [x, y, z] half extents (m) of the box",
                )
            })?;
            if let Some(v) = h.iter().find(|v| !(**v > 0.0 && **v <= 10.0)) {
                return Err(r.bad(
                    "object_half_extents",
                    format!("holds {v}: expected half extents > 0 and <= 10 m"),
                ));
            }
            Shape::Box { half_extents: h }
        }
        Some("cylinder") => {
            if r.has("object_half_extents") {
                return Err(r.bad(
                    "object_half_extents",
                    "applies to object_shape = \"box\" only",
                ));
            }
            Shape::Cylinder {
                radius: positive("object_radius", None, 10.0)?,
                half_height: positive("object_half_height", None, 10.0)?,
            }
        }
        Some(other) => {
            return Err(r.bad(
                "object_shape",
                format!("is \"{other}\": expected \"box\" or \"cylinder\""),
            ));
        }
    };
    let object_mass = positive("object_mass", Some(0.1), 1e3)?;
    let friction = |key: &str, default: f64| -> Result<f64, EnvError> {
        let v = r.number(key)?.unwrap_or(default);
        if (0.0..=100.0).contains(&v) {
            Ok(v)
        } else {
            Err(r.bad(key, format!("is {v}: expected a coefficient in [0, 100]")))
        }
    };
    let object_friction = friction("object_friction", 0.5)?;
    let table_friction = friction("table_friction", 0.5)?;
    let table_height = r.number("table_height")?.unwrap_or(0.0);
    if table_height.abs() > 1e3 {
        return Err(r.bad(
            "table_height",
            format!("is {table_height}: expected at most 1e3 m"),
        ));
    }
    let table = region(r, "table_min", "table_max")?;
    if table.0[0] == table.1[0] || table.0[1] == table.1[1] {
        return Err(r.bad(
            "table_min",
            "the table has no area: expected min < max on x and y",
        ));
    }
    let start = region(r, "object_start_min", "object_start_max")?;
    let goal = region(r, "goal_min", "goal_max")?;
    let spec = PushSpec {
        object_shape: shape,
        object_mass,
        object_friction,
        start,
        goal_min_distance: r.number("object_goal_min_distance")?.unwrap_or(0.1),
        table_height,
        table,
        table_thickness: positive("table_thickness", Some(0.05), 10.0)?,
        table_friction,
        goal,
        reach_threshold: positive("reach_threshold", Some(0.03), 10.0)?,
        ee_radius: match r.number("ee_radius")? {
            None => 0.0,
            Some(v) if (0.0..=10.0).contains(&v) => v,
            Some(v) => {
                return Err(r.bad(
                    "ee_radius",
                    format!("is {v}: expected a radius in [0, 10] m"),
                ));
            }
        },
        success_bonus: r.number("success_bonus")?.unwrap_or(1.0),
    };
    if !(0.0..=1e3).contains(&spec.goal_min_distance) {
        return Err(r.bad(
            "object_goal_min_distance",
            format!(
                "is {}: expected a distance in [0, 1e3] m",
                spec.goal_min_distance
            ),
        ));
    }
    // The object's whole footprint on the table wherever it starts; the goal on the table.
    let inside = |p: [f64; 2], margin: f64| {
        (0..2).all(|k| p[k] - margin >= spec.table.0[k] && p[k] + margin <= spec.table.1[k])
    };
    let foot = spec.footprint();
    for (key, corner) in [
        ("object_start_min", spec.start.0),
        ("object_start_max", spec.start.1),
    ] {
        if !inside(corner, foot) {
            return Err(r.bad(
                key,
                format!(
                    "{corner:?} puts the object (footprint radius {foot:.3} m) off the table {:?} to {:?}",
                    spec.table.0, spec.table.1
                ),
            ));
        }
    }
    for (key, corner) in [("goal_min", spec.goal.0), ("goal_max", spec.goal.1)] {
        if !inside(corner, 0.0) {
            return Err(r.bad(
                key,
                format!(
                    "{corner:?} is off the table {:?} to {:?}",
                    spec.table.0, spec.table.1
                ),
            ));
        }
    }
    // Some start must be far enough from some goal.
    let far = (0..2)
        .map(|k| {
            (spec.start.1[k] - spec.goal.0[k])
                .abs()
                .max((spec.goal.1[k] - spec.start.0[k]).abs())
        })
        .map(|d| d * d)
        .sum::<f64>()
        .sqrt();
    if far < spec.goal_min_distance {
        return Err(r.bad(
            "object_goal_min_distance",
            format!(
                "is {}: no start in the start region is that far from any goal in the goal region (at most {far:.3} m)",
                spec.goal_min_distance
            ),
        ));
    }
    Ok(spec)
}

/// The push keys of a resolved spec, for its record.
pub(crate) fn physics(p: &PushSpec, out: &mut crate::EnvParams) {
    let f = toml::Value::Float;
    let list = |v: &[f64]| toml::Value::Array(v.iter().map(|x| f(*x)).collect());
    match &p.object_shape {
        Shape::Box { half_extents } => {
            out.insert("object_shape".into(), toml::Value::String("box".into()));
            out.insert("object_half_extents".into(), list(half_extents));
        }
        Shape::Cylinder {
            radius,
            half_height,
        } => {
            out.insert(
                "object_shape".into(),
                toml::Value::String("cylinder".into()),
            );
            out.insert("object_radius".into(), f(*radius));
            out.insert("object_half_height".into(), f(*half_height));
        }
        _ => {}
    }
    out.insert("object_mass".into(), f(p.object_mass));
    out.insert("object_friction".into(), f(p.object_friction));
    out.insert("object_start_min".into(), list(&p.start.0));
    out.insert("object_start_max".into(), list(&p.start.1));
    out.insert("object_goal_min_distance".into(), f(p.goal_min_distance));
    out.insert("table_height".into(), f(p.table_height));
    out.insert("table_min".into(), list(&p.table.0));
    out.insert("table_max".into(), list(&p.table.1));
    out.insert("table_thickness".into(), f(p.table_thickness));
    out.insert("table_friction".into(), f(p.table_friction));
    out.insert("goal_min".into(), list(&p.goal.0));
    out.insert("goal_max".into(), list(&p.goal.1));
    out.insert("reach_threshold".into(), f(p.reach_threshold));
    out.insert("ee_radius".into(), f(p.ee_radius));
    out.insert("success_bonus".into(), f(p.success_bonus));
}
