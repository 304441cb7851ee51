//! Contacts on the rapier backend: colliders for the links' collision primitives (massless: a
//! link's mass is its `<inertial>`), free objects as dynamic bodies, static scenery as parentless
//! colliders, and the state and contact points read back. Nothing is built when nothing can
//! touch, so a robot alone steps exactly as it did without contacts.

use std::collections::HashMap;

use rapier3d::prelude::*;

use super::RapierBackend;
use crate::{BodyRef, Contact, ObjectState, RobotDescription, Shape, Surroundings, Transform};

/// A rapier pose from a sacsim transform.
pub(super) fn to_pose(t: &Transform) -> Pose {
    let [x, y, z] = t.translation.map(|v| v as Real);
    let [qx, qy, qz, qw] = t.rotation.map(|v| v as Real);
    let r = Rotation::from_xyzw(qx, qy, qz, qw);
    // A quaternion rapier itself produced is unit to f32 precision and is kept bit for bit
    // (normalizing it again can move its last bit, and a restored state would not read back
    // as saved); any other is normalized.
    let r = if (r.length_squared() - 1.0).abs() > 1e-6 {
        r.normalize()
    } else {
        r
    };
    Pose::from_parts(Vector::new(x, y, z), r)
}

/// A sacsim transform from a rapier pose.
pub(super) fn from_pose(p: &Pose) -> Transform {
    Transform {
        translation: [
            p.translation.x as f64,
            p.translation.y as f64,
            p.translation.z as f64,
        ],
        rotation: [
            p.rotation.x as f64,
            p.rotation.y as f64,
            p.rotation.z as f64,
            p.rotation.w as f64,
        ],
    }
}

fn vec3(v: Vector) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

/// A collider of `shape` at `pose` in its parent's frame, with `friction` combined with the
/// other shape's by the larger of the two (MuJoCo's rule) and no restitution.
fn collider(shape: &Shape, pose: &Transform, friction: f64) -> ColliderBuilder {
    let pose = to_pose(pose);
    let (builder, local) = match *shape {
        Shape::Box { half_extents: h } => (
            ColliderBuilder::cuboid(h[0] as Real, h[1] as Real, h[2] as Real),
            Pose::IDENTITY,
        ),
        Shape::Sphere { radius } => (ColliderBuilder::ball(radius as Real), Pose::IDENTITY),
        // rapier's cylinder runs along y: turned a quarter about x to run along z.
        Shape::Cylinder {
            radius,
            half_height,
        } => (
            ColliderBuilder::cylinder(half_height as Real, radius as Real),
            Pose::from_parts(
                Vector::ZERO,
                Rotation::from_axis_angle(Vector::X, std::f32::consts::FRAC_PI_2),
            ),
        ),
        Shape::Capsule {
            radius,
            half_height,
        } => (
            ColliderBuilder::capsule_z(half_height as Real, radius as Real),
            Pose::IDENTITY,
        ),
        Shape::Plane => (
            ColliderBuilder::new(SharedShape::halfspace(Vector::Z)),
            Pose::IDENTITY,
        ),
        Shape::ConvexHull { ref points } => {
            let pts: Vec<Vector> = points
                .iter()
                .map(|p| Vector::new(p[0] as Real, p[1] as Real, p[2] as Real))
                .collect();
            (
                // Validated: the points span a volume, so the hull exists.
                ColliderBuilder::convex_hull(&pts).unwrap_or_else(|| ColliderBuilder::ball(0.0)),
                Pose::IDENTITY,
            )
        }
    };
    builder
        .position(pose * local)
        .friction(friction as Real)
        .friction_combine_rule(CoefficientCombineRule::Max)
        .restitution(0.0)
}

/// Inserts the colliders of the links, the objects and the scenery when there is something to
/// touch (surroundings, or a robot that collides with itself); returns the objects' bodies and
/// what each collider belongs to.
/// MuJoCo's contact filter on rapier's groups, exactly: MuJoCo lets two shapes touch when
/// `contype1 & conaffinity2 | contype2 & conaffinity1` is not zero (an OR), rapier when
/// `memberships1 & filter2` and `memberships2 & filter1` both are (an AND). Each distinct
/// `(contype, conaffinity)` pair is a class with its own membership bit, whose filter holds the
/// bits of every class MuJoCo's rule lets it touch; the rule is symmetric, so the AND of the two
/// tests is MuJoCo's answer. Past 32 classes the rest share the last bit's answer for `(1, 1)`.
struct ContactClasses {
    classes: Vec<(u32, u32)>,
}

impl ContactClasses {
    fn of(description: &RobotDescription) -> Self {
        let mut classes = vec![(1, 1)];
        for c in description.links.iter().flat_map(|l| &l.collisions) {
            let bits = (c.contype, c.conaffinity);
            if !classes.contains(&bits) && classes.len() < 32 {
                classes.push(bits);
            }
        }
        ContactClasses { classes }
    }

    fn of_bits(&self, contype: u32, conaffinity: u32) -> InteractionGroups {
        let touch = |a: (u32, u32), b: (u32, u32)| a.0 & b.1 != 0 || b.0 & a.1 != 0;
        let me = (contype, conaffinity);
        let k = self.classes.iter().position(|&c| c == me).unwrap_or(0);
        let mut filter = 0u32;
        for (j, &c) in self.classes.iter().enumerate() {
            if touch(me, c) {
                filter |= 1 << j;
            }
        }
        InteractionGroups::new(
            Group::from_bits_truncate(1 << k),
            Group::from_bits_truncate(filter),
            InteractionTestMode::And,
        )
    }
}

pub(super) fn insert_colliders(
    world: &mut PhysicsWorld,
    description: &RobotDescription,
    surroundings: &Surroundings,
    link_bodies: &[RigidBodyHandle],
) -> (Vec<RigidBodyHandle>, HashMap<ColliderHandle, BodyRef>) {
    let mut owners = HashMap::new();
    let mut objects = Vec::new();
    if surroundings.is_empty() && !description.self_collision {
        return (objects, owners);
    }
    let groups = ContactClasses::of(description);
    // With soft contacts, sacsim computes every contact's force: rapier's solver leaves them
    // alone, and its narrow phase still reports them.
    let soft = super::soft_contacts::SoftContactState::is_on(&surroundings.contacts);
    let solver = |g: InteractionGroups| {
        if soft { InteractionGroups::none() } else { g }
    };
    for (i, (link, &body)) in description.links.iter().zip(link_bodies).enumerate() {
        for c in &link.collisions {
            let g = groups.of_bits(c.contype, c.conaffinity);
            let h = world.colliders.insert_with_parent(
                collider(&c.shape, &c.origin, c.friction)
                    .density(0.0)
                    .collision_groups(g)
                    .solver_groups(solver(g)),
                body,
                &mut world.bodies,
            );
            owners.insert(h, BodyRef::Link(i));
        }
    }
    for (i, o) in surroundings.objects.iter().enumerate() {
        let body = world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(to_pose(&o.pose))
                .can_sleep(false),
        );
        let h = world.colliders.insert_with_parent(
            collider(&o.shape, &Transform::IDENTITY, o.friction)
                .mass(o.mass as Real)
                .collision_groups(groups.of_bits(1, 1))
                .solver_groups(solver(groups.of_bits(1, 1))),
            body,
            &mut world.bodies,
        );
        owners.insert(h, BodyRef::Object(i));
        objects.push(body);
    }
    for (i, s) in surroundings.statics.iter().enumerate() {
        let h = world.colliders.insert(
            collider(&s.shape, &s.pose, s.friction)
                .collision_groups(groups.of_bits(1, 1))
                .solver_groups(solver(groups.of_bits(1, 1))),
        );
        owners.insert(h, BodyRef::Static(i));
    }
    (objects, owners)
}

impl RapierBackend {
    /// Puts every object back at its initial pose, at rest.
    pub(super) fn place_objects(&mut self) {
        for i in 0..self.object_bodies.len() {
            let state = ObjectState {
                pose: self.surroundings.objects[i].pose,
                linvel: [0.0; 3],
                angvel: [0.0; 3],
            };
            self.set_object_state_of(i, &state);
        }
    }

    pub(super) fn object_state_of(&self, index: usize) -> ObjectState {
        let rb = &self.world.bodies[self.object_bodies[index]];
        ObjectState {
            pose: from_pose(rb.position()),
            linvel: vec3(rb.linvel()),
            angvel: vec3(rb.angvel()),
        }
    }

    pub(super) fn set_object_state_of(&mut self, index: usize, state: &ObjectState) {
        let rb = &mut self.world.bodies[self.object_bodies[index]];
        rb.set_position(to_pose(&state.pose), true);
        let [x, y, z] = state.linvel.map(|v| v as Real);
        rb.set_linvel(Vector::new(x, y, z), true);
        let [x, y, z] = state.angvel.map(|v| v as Real);
        rb.set_angvel(Vector::new(x, y, z), true);
        rb.reset_forces(false);
        rb.reset_torques(false);
    }

    /// Every contact point of the last step's manifolds: touching or overlapping, or apart by
    /// less than rapier's prediction distance (a negative depth).
    pub(super) fn contact_points(&self) -> Vec<Contact> {
        let mut out = Vec::new();
        if self.owners.is_empty() {
            return out;
        }
        for pair in self.world.contact_pairs() {
            let (Some(&a), Some(&b)) = (
                self.owners.get(&pair.collider1),
                self.owners.get(&pair.collider2),
            ) else {
                continue;
            };
            let pose1 = self.world.colliders[pair.collider1].position();
            for m in pair.manifolds() {
                let normal = vec3(m.data.normal);
                for p in &m.points {
                    out.push(Contact {
                        bodies: [a, b],
                        point: vec3(pose1 * p.local_p1),
                        normal,
                        depth: -p.dist as f64,
                    });
                }
            }
        }
        out
    }
}
