//! What a robot can touch, engine-neutral: collision shapes (on links, from the robot file),
//! free objects (a puck, a cube) and static scenery (a table, a ground plane), with the state
//! of every object and the contacts of a step.

use crate::{SimError, Transform};

/// A collision shape in its own frame. Cylinders and capsules run along z, as URDF's do.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A box with these half extents (m).
    Box {
        /// Half extents along x, y, z (m).
        half_extents: [f64; 3],
    },
    /// A sphere.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// A cylinder along z.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Half its height (m).
        half_height: f64,
    },
    /// A capsule along z: a cylinder of `half_height` capped by two half spheres.
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Half the length of its cylindrical part (m).
        half_height: f64,
    },
    /// The half space `z <= 0` of its frame (static scenery only): a ground plane.
    Plane,
    /// The convex hull of these points (m): a mesh's collision geometry, as parry3d builds it.
    ConvexHull {
        /// The hull's vertices.
        points: Vec<[f64; 3]>,
    },
}

impl Shape {
    /// Checks every dimension: finite and positive, at most 1e6 m.
    pub fn validate(&self, what: &str) -> Result<(), SimError> {
        let dims: Vec<(&'static str, f64)> = match *self {
            Shape::Box { half_extents: h } => vec![
                ("half extent x", h[0]),
                ("half extent y", h[1]),
                ("half extent z", h[2]),
            ],
            Shape::Sphere { radius } => vec![("radius", radius)],
            Shape::Cylinder {
                radius,
                half_height,
            }
            | Shape::Capsule {
                radius,
                half_height,
            } => vec![("radius", radius), ("half height", half_height)],
            Shape::Plane => Vec::new(),
            Shape::ConvexHull { ref points } => {
                if points.iter().flatten().any(|v| v.is_nan() || v.abs() > 1e6)
                    || crate::mesh::hull(points).is_none()
                {
                    return Err(SimError::BadShape {
                        what: what.to_string(),
                        message: format!(
                            "a convex hull of {} points: expected at least 4 finite points within 1e6 m, not all in one plane",
                            points.len()
                        ),
                    });
                }
                Vec::new()
            }
        };
        for (name, v) in dims {
            if !(v.is_finite() && v > 0.0 && v <= 1e6) {
                return Err(SimError::BadShape {
                    what: what.to_string(),
                    message: format!("its {name} is {v}: expected a length in (0, 1e6] m"),
                });
            }
        }
        Ok(())
    }

    /// The volume (m^3); infinite for a plane.
    pub fn volume(&self) -> f64 {
        use std::f64::consts::PI;
        match *self {
            Shape::Box { half_extents: h } => 8.0 * h[0] * h[1] * h[2],
            Shape::Sphere { radius: r } => 4.0 / 3.0 * PI * r * r * r,
            Shape::Cylinder {
                radius: r,
                half_height: h,
            } => PI * r * r * 2.0 * h,
            Shape::Capsule {
                radius: r,
                half_height: h,
            } => PI * r * r * 2.0 * h + 4.0 / 3.0 * PI * r * r * r,
            Shape::Plane => f64::INFINITY,
            Shape::ConvexHull { ref points } => hull_volume(points),
        }
    }
}

/// The volume of the convex hull of `points` (parry3d's hull, as a fan of tetrahedra).
fn hull_volume(points: &[[f64; 3]]) -> f64 {
    use rapier3d::math::{Real, Vector};
    let pts: Vec<Vector> = points
        .iter()
        .map(|p| Vector::new(p[0] as Real, p[1] as Real, p[2] as Real))
        .collect();
    let Ok((v, tris)) = rapier3d::parry::transformation::try_convex_hull(&pts) else {
        return 0.0;
    };
    let p = |i: u32| {
        let q = v[i as usize];
        [q.x as f64, q.y as f64, q.z as f64]
    };
    tris.iter()
        .map(|t| {
            let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
            crate::math::dot(a, crate::math::cross(b, c)) / 6.0
        })
        .sum::<f64>()
        .abs()
}

/// MuJoCo's default sliding friction, for geometry whose file gives none.
pub const DEFAULT_FRICTION: f64 = 1.0;

/// One collision shape of a link, from the robot file (URDF `<collision>`).
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    /// The shape.
    pub shape: Shape,
    /// Its pose in the link frame.
    pub origin: Transform,
    /// Sliding friction coefficient (`<sacsim:friction value>` of the link, else
    /// [`DEFAULT_FRICTION`]). Two touching shapes use the larger of their two, as MuJoCo does.
    pub friction: f64,
    /// MuJoCo's contact bits (`<sacsim:contact_bits>` of the link, else 1 and 1): two shapes
    /// may touch when `contype1 & conaffinity2` or `contype2 & conaffinity1` is not zero.
    /// Objects and scenery have 1 and 1.
    pub contype: u32,
    /// See [`Collision::contype`].
    pub conaffinity: u32,
}

/// A free rigid body that is not the robot: six degrees of freedom, uniform density.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectInfo {
    /// Its name.
    pub name: String,
    /// Its shape (not a plane).
    pub shape: Shape,
    /// Mass (kg), > 0; the inertia is the shape's at uniform density.
    pub mass: f64,
    /// Sliding friction coefficient, >= 0.
    pub friction: f64,
    /// Its pose when the simulation is built.
    pub pose: Transform,
}

/// Static scenery: geometry fixed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticInfo {
    /// Its name.
    pub name: String,
    /// Its shape.
    pub shape: Shape,
    /// Sliding friction coefficient, >= 0.
    pub friction: f64,
    /// Its pose in the world.
    pub pose: Transform,
}

/// Everything around the robot: free objects and static scenery. Empty by default, and then a
/// simulation builds no collision geometry at all (nothing can touch, so nothing is computed).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Surroundings {
    /// Free bodies, numbered in this order by [`crate::Simulation::object_state`].
    pub objects: Vec<ObjectInfo>,
    /// Static scenery.
    pub statics: Vec<StaticInfo>,
    /// How contacts push (rapier's rigid contacts by default).
    pub contacts: ContactModel,
}

/// How contacts push on the rapier backend.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum ContactModel {
    /// rapier's own: rigid, with friction, solved by its constraint solver.
    #[default]
    Rigid,
    /// MuJoCo's soft contacts, frictionless (`condim 1`), computed by sacsim from parry3d's
    /// geometry at the start of each step and held over it as MuJoCo's `Euler` does
    /// ([`SoftContacts`]).
    MuJoCo(SoftContacts),
}

/// MuJoCo's soft, frictionless contact (`condim 1`): one contact point per pair of shapes, active
/// within `margin`, whose normal forces solve MuJoCo's regularized problem
/// `min 0.5 f (A + R) f - f aref, f >= 0` over the contacts of a step, with `A = J M^-1 J^T`, the
/// reference acceleration `aref = -b v - k d(x) x` and impedance `d(x)` of `solref`/`solimp` at
/// the distance `x = dist - margin`, and the regularizer `R = (1 - d) / d * (w1 + w2)` from the
/// two bodies' inverse weights at `q = 0` (MuJoCo's `body_invweight0`). A contact between a light
/// body and anything is then as soft as MuJoCo makes it: Pusher-v5's 7.85 mg object gets `R` of
/// about 6,700.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftContacts {
    /// Contacts act within this distance (m): MuJoCo's `includemargin`, the sum of both geoms'
    /// `margin`.
    pub margin: f64,
    /// `solref` and `solimp`, as a soft limit takes them. The time constant is at least twice the
    /// step, as MuJoCo's `refsafe` sets it.
    pub parameters: crate::SoftLimit,
}

impl Default for SoftContacts {
    /// MuJoCo's defaults: no margin, `solref 0.02 1`, `solimp 0.9 0.95 0.001 0.5 2`.
    fn default() -> Self {
        SoftContacts {
            margin: 0.0,
            parameters: crate::SoftLimit::default(),
        }
    }
}

impl SoftContacts {
    /// One contact's reference acceleration `aref` and regularizer `R`: distance `dist` (negative
    /// when the shapes overlap), normal speed `vel` (positive apart), the two bodies' inverse
    /// weights summed, and the step `dt`.
    pub fn reference(&self, dist: f64, vel: f64, invweight: f64, dt: f64) -> (f64, f64) {
        let x = dist - self.margin;
        let mut p = self.parameters;
        p.timeconst = p.timeconst.max(2.0 * dt);
        let (d, k, b) = p.coefficients(x.abs());
        let aref = -b * vel - k * x;
        let r = ((1.0 - d) / d * invweight).max(1e-15);
        (aref, r)
    }
}

impl Surroundings {
    /// Whether there is nothing around the robot.
    pub fn is_empty(&self) -> bool {
        self.objects.is_empty() && self.statics.is_empty()
    }

    /// Checks every shape, mass, friction and pose, naming the object.
    pub fn validate(&self) -> Result<(), SimError> {
        for o in &self.objects {
            let what = format!("object '{}'", o.name);
            if o.shape == Shape::Plane {
                return Err(SimError::BadShape {
                    what,
                    message: "a plane cannot move: make it static scenery".into(),
                });
            }
            o.shape.validate(&what)?;
            if !(o.mass.is_finite() && o.mass > 0.0 && o.mass <= 1e9) {
                return Err(SimError::BadShape {
                    what,
                    message: format!("its mass is {}: expected (0, 1e9] kg", o.mass),
                });
            }
            check_friction(&what, o.friction)?;
            check_pose(&what, &o.pose)?;
        }
        for s in &self.statics {
            let what = format!("static '{}'", s.name);
            s.shape.validate(&what)?;
            check_friction(&what, s.friction)?;
            check_pose(&what, &s.pose)?;
        }
        if let ContactModel::MuJoCo(soft) = &self.contacts {
            let refuse = |what: String, message: String| Err(SimError::BadShape { what, message });
            if !(soft.margin.is_finite() && (0.0..=1.0).contains(&soft.margin)) {
                return refuse(
                    "soft contacts".into(),
                    format!("margin {}: expected [0, 1] m", soft.margin),
                );
            }
            if let Some(o) = self.objects.first() {
                return refuse(
                    format!("object '{}'", o.name),
                    "soft contacts act on the robot's links and static scenery: put a free object on slide or hinge joints of the robot, as Pusher-v5's object is".into(),
                );
            }
            if let Some(s) = self.statics.iter().find(|s| s.friction != 0.0) {
                return refuse(
                    format!("static '{}'", s.name),
                    format!(
                        "its friction is {}: soft contacts are frictionless (MuJoCo's condim 1), expected 0",
                        s.friction
                    ),
                );
            }
        }
        Ok(())
    }

    /// Checks the robot's collision shapes against the contact model: soft contacts are
    /// frictionless, so every friction must be 0.
    pub fn validate_robot(&self, description: &crate::RobotDescription) -> Result<(), SimError> {
        if !matches!(self.contacts, ContactModel::MuJoCo(_)) {
            return Ok(());
        }
        for link in &description.links {
            if let Some(c) = link.collisions.iter().find(|c| c.friction != 0.0) {
                return Err(SimError::BadShape {
                    what: format!("link '{}'", link.name),
                    message: format!(
                        "a collision's friction is {}: soft contacts are frictionless (MuJoCo's condim 1), expected 0",
                        c.friction
                    ),
                });
            }
        }
        Ok(())
    }
}

fn check_friction(what: &str, friction: f64) -> Result<(), SimError> {
    if !(friction.is_finite() && (0.0..=100.0).contains(&friction)) {
        return Err(SimError::BadShape {
            what: what.to_string(),
            message: format!("its friction is {friction}: expected a coefficient in [0, 100]"),
        });
    }
    Ok(())
}

fn check_pose(what: &str, pose: &Transform) -> Result<(), SimError> {
    let q = pose.rotation;
    let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !(pose
        .translation
        .iter()
        .all(|x| x.is_finite() && x.abs() <= 1e6)
        && q.iter().all(|x| x.is_finite())
        && (norm - 1.0).abs() < 1e-6)
    {
        return Err(SimError::BadShape {
            what: what.to_string(),
            message: format!(
                "its pose {:?} {:?}: expected a finite position within 1e6 m and a unit quaternion [x, y, z, w]",
                pose.translation, pose.rotation
            ),
        });
    }
    Ok(())
}

/// The state of a free object: pose and velocities in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectState {
    /// Pose in the world (its centre of mass is its frame's origin).
    pub pose: Transform,
    /// Linear velocity (m/s).
    pub linvel: [f64; 3],
    /// Angular velocity (rad/s).
    pub angvel: [f64; 3],
}

/// Which body a contact touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyRef {
    /// A link of the robot (file order).
    Link(usize),
    /// A free object ([`Surroundings::objects`] order).
    Object(usize),
    /// Static scenery ([`Surroundings::statics`] order).
    Static(usize),
}

/// One contact point after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// The two bodies.
    pub bodies: [BodyRef; 2],
    /// The contact point on the first body, in the world (m).
    pub point: [f64; 3],
    /// The contact normal, from the first body towards the second, in the world.
    pub normal: [f64; 3],
    /// Penetration depth (m): positive when the shapes overlap, negative for a gap smaller than
    /// the engine's contact prediction distance (a contact about to happen) or, with soft
    /// contacts, than their margin. A caller with a contact margin (MuJoCo's `margin`) counts
    /// the points deeper than minus the margin.
    pub depth: f64,
}
