//! MuJoCo's soft, frictionless contacts on the rapier backend ([`crate::SoftContacts`]): the
//! contact points of every pair of shapes that may touch, from parry3d's geometry at the start of
//! a step; their normal forces from MuJoCo's regularized problem, solved by projected
//! Gauss-Seidel; and those forces held over the step as user forces on the links, as MuJoCo's
//! `Euler` holds its constraint forces. rapier's own solver leaves these pairs alone.
//!
//! On MuJoCo's Euler ([`crate::Integrator::Euler`] on rapier, contacts soft or rigid) the same
//! step also takes the joints' limits as MuJoCo's soft rows, solved with the contacts, and adds
//! the torques that undo rapier's implicit Coriolis term ([`super::coriolis`]), so the multibody
//! takes MuJoCo's `(M + h D)^-1` step.

use nalgebra::{DMatrix, DVector};
use rapier3d::parry::query;
use rapier3d::prelude::*;

use super::RapierBackend;
use super::capsule_cylinder::capsule_cylinder;
use crate::{BodyRef, Contact, JointKind, RobotDescription, SimError, SoftContacts};

/// parry3d's contact of two shapes within `prediction`, with a half space always put first:
/// parry3d 0.31.1's `contact_support_map_halfspace` hands its `pos12` on without inverting it, so
/// a shape against a half space second gets a wrong contact (a capsule 0.3 m above a table came
/// back 0.89 m deep in it); the other order is right.
fn contact(
    pose1: &Pose,
    g1: &dyn rapier3d::parry::shape::Shape,
    pose2: &Pose,
    g2: &dyn rapier3d::parry::shape::Shape,
    prediction: Real,
) -> Option<query::Contact> {
    if g2.as_halfspace().is_some() && g1.as_halfspace().is_none() {
        query::contact(pose2, g2, pose1, g1, prediction)
            .ok()
            .flatten()
            .map(|c| c.flipped())
    } else {
        query::contact(pose1, g1, pose2, g2, prediction)
            .ok()
            .flatten()
    }
}

/// The contacts of two shapes within `prediction`: MuJoCo's two for a capsule and a plane (one
/// per end cap within it, as its plane-capsule collider gives them, where parry3d gives the
/// deeper only), MuJoCo's one or two for a capsule and a cylinder ([`capsule_cylinder`]),
/// parry3d's one ([`contact`]) for any other pair.
fn contacts(
    pose1: &Pose,
    g1: &dyn rapier3d::parry::shape::Shape,
    pose2: &Pose,
    g2: &dyn rapier3d::parry::shape::Shape,
    prediction: Real,
) -> [Option<query::Contact>; 2] {
    if let (Some(h), Some(c)) = (g1.as_halfspace(), g2.as_capsule()) {
        return plane_capsule(pose1, h, pose2, c, prediction);
    }
    if let (Some(c), Some(h)) = (g1.as_capsule(), g2.as_halfspace()) {
        return plane_capsule(pose2, h, pose1, c, prediction).map(|c| c.map(|c| c.flipped()));
    }
    if let (Some(c), Some(y)) = (g1.as_capsule(), g2.as_cylinder()) {
        return capsule_cylinder(pose1, c, pose2, y, prediction);
    }
    if let (Some(y), Some(c)) = (g1.as_cylinder(), g2.as_capsule()) {
        return capsule_cylinder(pose2, c, pose1, y, prediction).map(|c| c.map(|c| c.flipped()));
    }
    [contact(pose1, g1, pose2, g2, prediction), None]
}

/// MuJoCo's `mjc_PlaneCapsule`: each end cap's sphere against the plane, a contact where its
/// distance is within `margin` (the plane first).
fn plane_capsule(
    plane_pose: &Pose,
    plane: &rapier3d::parry::shape::HalfSpace,
    capsule_pose: &Pose,
    capsule: &rapier3d::parry::shape::Capsule,
    margin: Real,
) -> [Option<query::Contact>; 2] {
    let n = plane_pose.rotation * plane.normal;
    let origin = plane_pose.translation;
    let r = capsule.radius;
    [capsule.segment.a, capsule.segment.b].map(|end| {
        let centre = *capsule_pose * end;
        let dist = n.dot(centre - origin) - r;
        (dist <= margin)
            .then(|| query::Contact::new(centre - n * (r + dist), centre - n * r, n, -n, dist))
    })
}

/// What [`SimError::SoftContacts`] names.
const SOFT_CONTACTS: &str = "MuJoCo's soft contacts (ContactModel::MuJoCo)";
const EULER: &str = "MuJoCo's Euler on rapier (integrator Euler)";

/// Projected Gauss-Seidel sweeps at most (a step has a handful of contacts; the Pusher's
/// converge in a few).
const MAX_SWEEPS: usize = 200;

/// Two colliders that may touch, and the inverse weights of their bodies summed.
#[derive(Debug, Clone, Copy)]
struct Pair {
    c1: ColliderHandle,
    c2: ColliderHandle,
    invweight: f64,
}

/// What a row of a step's problem pushes on.
#[derive(Clone, Copy)]
enum Push {
    /// A contact: its normal (from the first shape to the second), its point, and the two
    /// shapes' bodies.
    Contact {
        normal: Vector,
        point: Vector,
        bodies: [Option<RigidBodyHandle>; 2],
    },
    /// A joint's limit (MuJoCo's Euler only).
    Limit(usize),
}

/// One active row of a step: a contact or a violated joint limit.
struct Row {
    /// Its generalized direction, in the joints' order: `jq . qd` is how fast the row opens.
    jq: Vec<f64>,
    aref: f64,
    r: f64,
    on: Push,
}

/// The soft contact model of one world: its parameters, the pairs that may touch (found once,
/// when the world is built) and the forces of the step under way.
#[derive(Debug, Clone, Default)]
pub(super) struct SoftContactState {
    /// The model's parameters; `None` when contacts are rigid.
    model: Option<SoftContacts>,
    /// The same tree on the chain engine, for the free acceleration and the mass matrix MuJoCo's
    /// problem starts from (rapier computes its own only inside its step): set with soft
    /// contacts, and on MuJoCo's Euler.
    chain: Option<Box<crate::engine::chain::Chain>>,
    pairs: Vec<Pair>,
    /// This step's forces: body, force and point, in the world.
    forces: Vec<(RigidBodyHandle, Vector, Vector)>,
    /// This step's joint torques on MuJoCo's Euler (limits, and the explicit Coriolis term), in
    /// the joints' order; empty otherwise.
    pub(super) torques: Vec<f64>,
    /// On MuJoCo's Euler, per joint: its multibody dof, the step's acceleration and what rapier's
    /// energy guard would add to it.
    pub(super) expected: Vec<(usize, f64, f64)>,
    /// Every contact within the margin at the start of the last physics step, as MuJoCo's
    /// `data.contact` lists them after `mj_step` (those no joint can move along included), or
    /// of the state last set; with the index of its pair. Reused from step to step.
    found: Vec<(usize, query::Contact)>,
}

impl SoftContactState {
    /// Whether contacts are soft in this world (rapier's solver then ignores every pair).
    pub(super) fn is_on(model: &crate::ContactModel) -> bool {
        matches!(model, crate::ContactModel::MuJoCo(_))
    }

    /// Refuses a position servo: the free acceleration MuJoCo's problem (soft contacts) and
    /// MuJoCo's Euler step start from is the chain engine's, under the joints' torques, and knows
    /// no servo.
    pub(super) fn check_servo(&self) -> Result<(), SimError> {
        match (&self.model, &self.chain) {
            (Some(_), _) => Err(SimError::SoftContacts {
                what: SOFT_CONTACTS,
                reason: "a joint's position servo: the contacts' free acceleration is computed from the joints' torques (use torque control, or rigid contacts)".into(),
            }),
            (None, Some(_)) => Err(SimError::SoftContacts {
                what: EULER,
                reason: "a joint's position servo: the step is computed from the joints' torques (use torque control, or rapier's own integrator)".into(),
            }),
            (None, None) => Ok(()),
        }
    }
}

/// Whether one of `a` and `b` is the other's parent: links joined by a joint never touch.
fn joined(description: &RobotDescription, a: usize, b: usize) -> bool {
    let (na, nb) = (&description.links[a].name, &description.links[b].name);
    description
        .joints
        .iter()
        .any(|j| (&j.parent == na && &j.child == nb) || (&j.parent == nb && &j.child == na))
}

/// Whether link `i` hangs from the root on slides only, through massless links: MuJoCo's
/// "simple" body, whose inverse weight is its inverse mass. `None` when no joint on the way
/// moves (the link is welded to the root and weighs nothing to a contact).
fn on_slides_only(description: &RobotDescription, i: usize) -> Option<bool> {
    let mut name = &description.links[i].name;
    let mut moves = false;
    let mut simple = true;
    while let Some(j) = description.joints.iter().find(|j| &j.child == name) {
        if j.kind.is_movable() {
            moves = true;
            simple &= j.kind == JointKind::Prismatic;
        }
        name = &j.parent;
        let parent = description.link_index(name);
        let has_parent = description.joints.iter().any(|j| &j.child == name);
        if has_parent && parent.is_some_and(|p| description.links[p].mass > 0.0) {
            simple = false;
        }
    }
    moves.then_some(simple)
}

impl RapierBackend {
    /// Sets up soft contacts on a world built and placed at `q = 0`: every pair of colliders
    /// that MuJoCo's filter lets touch (and not on one link, nor on two links joined by a joint),
    /// in the collider set's order, with their bodies' inverse weights at `q = 0`: MuJoCo's
    /// `body_invweight0`, the mean over the three directions of `J M^-1 J^T` at the centre of
    /// mass, or the inverse mass of a link on slides only. On MuJoCo's Euler the chain engine's
    /// model is set up with rigid contacts too. Refuses a robot the chain engine cannot build,
    /// since the free acceleration comes from it.
    pub(super) fn set_up_soft_contacts(&mut self) -> Result<(), SimError> {
        let model = match self.surroundings.contacts {
            crate::ContactModel::MuJoCo(model) => Some(model),
            crate::ContactModel::Rigid => None,
        };
        if model.is_none() && !self.euler() {
            return Ok(());
        }
        let mut chain = crate::engine::chain::Chain::new(&self.description, self.params.gravity)
            .map_err(|e| SimError::SoftContacts {
                what: if model.is_some() { SOFT_CONTACTS } else { EULER },
                reason: format!(
                    "the free acceleration comes from the chain engine's model of the robot, which refuses it: {e}"
                ),
            })?;
        let Some(model) = model else {
            self.soft = SoftContactState {
                chain: Some(Box::new(chain)),
                ..SoftContactState::default()
            };
            return Ok(());
        };
        let weights = self.inverse_weights(&mut chain);
        let weight = |h: ColliderHandle| match self.owners.get(&h) {
            Some(BodyRef::Link(i)) => weights[*i],
            _ => 0.0,
        };
        let colliders: Vec<ColliderHandle> = self
            .world
            .colliders
            .iter()
            .map(|(h, _)| h)
            .filter(|h| self.owners.contains_key(h))
            .collect();
        let mut pairs = Vec::new();
        for (k, &c1) in colliders.iter().enumerate() {
            for &c2 in &colliders[k + 1..] {
                let (co1, co2) = (&self.world.colliders[c1], &self.world.colliders[c2]);
                if !co1.collision_groups().test(co2.collision_groups()) {
                    continue;
                }
                match (self.owners[&c1], self.owners[&c2]) {
                    (BodyRef::Link(a), BodyRef::Link(b))
                        if a == b || joined(&self.description, a, b) =>
                    {
                        continue;
                    }
                    (BodyRef::Static(_), BodyRef::Static(_)) => continue,
                    _ => {}
                }
                let invweight = weight(c1) + weight(c2);
                if invweight > 0.0 {
                    pairs.push(Pair { c1, c2, invweight });
                }
            }
        }
        self.soft = SoftContactState {
            model: Some(model),
            chain: Some(Box::new(chain)),
            pairs,
            forces: Vec::new(),
            torques: Vec::new(),
            expected: Vec::new(),
            found: Vec::new(),
        };
        Ok(())
    }

    /// Each link's inverse weight at the current configuration (MuJoCo's `body_invweight0` when
    /// called at `q = 0`), with `chain`'s mass matrix at that configuration.
    fn inverse_weights(&self, chain: &mut crate::engine::chain::Chain) -> Vec<f64> {
        let mut out = vec![0.0; self.description.links.len()];
        let Some(mb) = self.multibody() else {
            return out;
        };
        let (q, qd) = (self.q(), vec![0.0; self.slots.len()]);
        let mut free = vec![0.0; q.len()];
        chain.smooth_acceleration(&q, &qd, &qd, &mut free);
        for (i, &h) in self.link_bodies.iter().enumerate() {
            let link = &self.description.links[i];
            out[i] = match on_slides_only(&self.description, i) {
                None => 0.0,
                Some(true) if link.mass > 0.0 => 1.0 / link.mass,
                _ => {
                    let Some(id) = self.world.multibody_joints.rigid_body_link(h) else {
                        continue;
                    };
                    let j = mb.body_jacobian(id.id);
                    let mut trace = 0.0;
                    for r in 0..3 {
                        let row: Vec<f64> = self
                            .slots
                            .iter()
                            .map(|s| j[(r, s.assembly)] as f64)
                            .collect();
                        let mut solved = row.clone();
                        chain.solve_mass(&mut solved);
                        trace += dot(&row, &solved);
                    }
                    trace / 3.0
                }
            };
        }
        out
    }

    /// Adds `sign` times the generalized direction of point `p`'s motion along `n` on body `h`
    /// (nothing for a body that is not a link of the multibody).
    fn add_point_direction(
        &self,
        jc: &mut DVector<f64>,
        h: RigidBodyHandle,
        p: Vector,
        n: Vector,
        sign: f64,
    ) {
        let Some(mb) = self.multibody() else {
            return;
        };
        let Some(link) = self.world.multibody_joints.rigid_body_link(h) else {
            return;
        };
        let j = mb.body_jacobian(link.id);
        let com = self.world.bodies[h].center_of_mass();
        let rxn = (p - com).cross(n);
        for k in 0..mb.ndofs() {
            let v = n.x * j[(0, k)] + n.y * j[(1, k)] + n.z * j[(2, k)];
            let w = rxn.x * j[(3, k)] + rxn.y * j[(4, k)] + rxn.z * j[(5, k)];
            jc[k] += sign * (v as f64 + w as f64);
        }
    }

    /// The world pose of collider `h`: its body's pose times its place on it (rapier's
    /// multibody moves its links without moving their colliders until the end of a step).
    fn collider_pose(&self, h: ColliderHandle) -> Pose {
        let co = &self.world.colliders[h];
        match (co.parent(), co.position_wrt_parent()) {
            (Some(b), Some(rel)) => *self.world.bodies[b].position() * *rel,
            _ => *co.position(),
        }
    }

    /// Every contact within the margin at the current state, with the index of its pair, into
    /// `found` (cleared first).
    fn contacts_now(&self, margin: Real, found: &mut Vec<(usize, query::Contact)>) {
        found.clear();
        for (k, pair) in self.soft.pairs.iter().enumerate() {
            let (co1, co2) = (
                &self.world.colliders[pair.c1],
                &self.world.colliders[pair.c2],
            );
            let (pose1, pose2) = (self.collider_pose(pair.c1), self.collider_pose(pair.c2));
            found.extend(
                contacts(&pose1, co1.shape(), &pose2, co2.shape(), margin)
                    .into_iter()
                    .flatten()
                    .map(|c| (k, c)),
            );
        }
    }

    /// The soft contacts as [`crate::Simulation::contacts`] reports them (`None` when contacts
    /// are rigid: rapier's narrow phase has them).
    pub(super) fn soft_contacts(&self) -> Option<Vec<Contact>> {
        self.soft.model.as_ref()?;
        Some(
            self.soft
                .found
                .iter()
                .map(|(k, c)| {
                    let pair = &self.soft.pairs[*k];
                    Contact {
                        bodies: [self.owners[&pair.c1], self.owners[&pair.c2]],
                        point: [c.point1.x, c.point1.y, c.point1.z].map(|v| v as f64),
                        normal: [c.normal1.x, c.normal1.y, c.normal1.z].map(|v| v as f64),
                        depth: -c.dist as f64,
                    }
                })
                .collect(),
        )
    }

    /// Finds the contacts of the state just set (as MuJoCo's `mj_forward` would list them), in
    /// place of the last step's.
    pub(super) fn refresh_soft_contacts(&mut self) {
        if let Some(model) = self.soft.model {
            let mut found = std::mem::take(&mut self.soft.found);
            self.contacts_now(model.margin as Real, &mut found);
            self.soft.found = found;
        }
    }

    /// This step's soft contact forces, from the state at its start (held over the step by
    /// [`Self::apply_efforts`]). On MuJoCo's Euler ([`Self::euler`]) the joints' limits are rows
    /// of the same problem, and the step's joint torques also undo rapier's implicit Coriolis
    /// term ([`crate::engine::chain::Chain::explicit_coriolis_torques`]).
    pub(super) fn compute_soft_contacts(&mut self, controls: &[f64]) {
        self.soft.forces.clear();
        self.soft.torques.clear();
        self.soft.expected.clear();
        let euler = self.euler();
        let model = self.soft.model;
        if let Some(model) = model {
            let mut found = std::mem::take(&mut self.soft.found);
            self.contacts_now(model.margin as Real, &mut found);
            self.soft.found = found;
        } else if !euler {
            return;
        }
        let Some(mb) = self.multibody() else {
            return;
        };
        let n = mb.ndofs();
        let qd = DVector::from_iterator(n, mb.generalized_velocity().iter().map(|v| *v as f64));
        let h = self.params.dt / self.params.substeps as f64;
        let step = if euler { h } else { self.params.dt };
        let mut rows = Vec::new();
        for (k, c) in &self.soft.found {
            let Some(model) = model else { break };
            let pair = &self.soft.pairs[*k];
            let bodies = [
                self.world.colliders[pair.c1].parent(),
                self.world.colliders[pair.c2].parent(),
            ];
            let point = (c.point1 + c.point2) * 0.5;
            let normal = c.normal1;
            let mut jc = DVector::<f64>::zeros(n);
            for (b, sign) in bodies.iter().zip([-1.0, 1.0]) {
                if let Some(b) = b {
                    self.add_point_direction(&mut jc, *b, point, normal, sign);
                }
            }
            // A contact no joint can move along (the Pusher's object on its table) pushes nothing.
            if jc.amax() < 1e-9 {
                continue;
            }
            let (aref, r) = model.reference(c.dist as f64, jc.dot(&qd), pair.invweight, step);
            let jq = self.slots.iter().map(|s| jc[s.assembly]).collect();
            rows.push(Row {
                jq,
                aref,
                r,
                on: Push::Contact {
                    normal,
                    point,
                    bodies,
                },
            });
        }
        // The free acceleration and the mass matrix, from the chain engine at rapier's state, in
        // the joints' order.
        let q = self.q();
        let qd_slots: Vec<f64> = self.slots.iter().map(|s| qd[s.assembly]).collect();
        let Some(chain) = self.soft.chain.as_mut() else {
            return;
        };
        if euler {
            let mut limits = Vec::new();
            chain.limit_rows(&q, &qd_slots, &mut limits);
            for l in limits {
                let mut jq = vec![0.0; q.len()];
                jq[l.dof] = l.side;
                rows.push(Row {
                    jq,
                    aref: l.aref,
                    r: l.r,
                    on: Push::Limit(l.dof),
                });
            }
        } else if rows.is_empty() {
            return;
        }
        let mut free = vec![0.0; q.len()];
        chain.smooth_acceleration(&q, &qd_slots, controls, &mut free);
        let a0: Vec<f64> = rows.iter().map(|r| dot(&r.jq, &free)).collect();
        let solved: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| {
                let mut x = r.jq.clone();
                chain.solve_mass(&mut x);
                x
            })
            .collect();
        let k = rows.len();
        let a = DMatrix::<f64>::from_fn(k, k, |i, j| dot(&rows[i].jq, &solved[j]));
        let force = solve_rows(&a, &a0, &rows);
        let mut generalized = vec![0.0; q.len()];
        let mut limit_torque = vec![0.0; q.len()];
        for (row, &f) in rows.iter().zip(&force) {
            if f <= 0.0 {
                continue;
            }
            for (g, j) in generalized.iter_mut().zip(&row.jq) {
                *g += j * f;
            }
            match row.on {
                Push::Contact {
                    normal,
                    point,
                    bodies,
                } => {
                    let push = normal * f as Real;
                    for (b, sign) in bodies.iter().zip([-1.0, 1.0f32]) {
                        if let Some(b) = b
                            && self.world.multibody_joints.rigid_body_link(*b).is_some()
                        {
                            self.soft.forces.push((*b, push * sign, point));
                        }
                    }
                }
                Push::Limit(j) => limit_torque[j] += row.jq[j] * f,
            }
        }
        if euler {
            let mut a = vec![0.0; q.len()];
            chain.euler_acceleration(&qd_slots, controls, &generalized, h, &mut a);
            let mut x = DVector::<f64>::zeros(n);
            for (s, a) in self.slots.iter().zip(&a) {
                x[s.assembly] = *a;
            }
            let mb = self.multibody().expect("a multibody");
            let undo = super::coriolis::implicit_coriolis_times(mb, &self.world.bodies, h, &x);
            self.soft.torques = self
                .slots
                .iter()
                .zip(&limit_torque)
                .map(|(s, l)| undo[s.assembly] + l)
                .collect();
            // If rapier's energy guard drops the implicit term, it solves `f + h C a` with the plain
            // matrix: `a + (M + h D)^-1 h C a`. That difference, to take back after the step.
            let mut back: Vec<f64> = self.slots.iter().map(|s| undo[s.assembly]).collect();
            if let Some(chain) = self.soft.chain.as_ref() {
                chain.solve_mass(&mut back);
            }
            self.soft.expected = self
                .slots
                .iter()
                .map(|s| s.assembly)
                .zip(a)
                .zip(back)
                .map(|((i, a), b)| (i, a, b))
                .collect();
        }
    }

    /// Adds this step's soft contact forces to the links (after their efforts).
    pub(super) fn apply_soft_contacts(&mut self) {
        for &(h, f, p) in &self.soft.forces {
            self.world.bodies[h].add_force_at_point(f, p, false);
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The contacts' normal forces: MuJoCo's `min 0.5 f (A + R) f + f (a0 - aref)` over `f >= 0`,
/// with `a0` the free acceleration along each normal, by projected Gauss-Seidel.
fn solve_rows(a: &DMatrix<f64>, a0: &[f64], rows: &[Row]) -> Vec<f64> {
    let k = rows.len();
    let mut f = vec![0.0; k];
    for _ in 0..MAX_SWEEPS {
        let mut change = 0.0f64;
        let mut size = 0.0f64;
        for i in 0..k {
            let diag = a[(i, i)] + rows[i].r;
            let residual: f64 =
                (0..k).map(|j| a[(i, j)] * f[j]).sum::<f64>() + rows[i].r * f[i] + a0[i]
                    - rows[i].aref;
            let new = (f[i] - residual / diag).max(0.0);
            change = change.max((new - f[i]).abs());
            size = size.max(new.abs());
            f[i] = new;
        }
        if change <= 1e-12 * size.max(1e-12) {
            break;
        }
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ContactModel, SimParameters, StaticInfo, Surroundings, Transform};

    fn pusher() -> RapierBackend {
        let description = RobotDescription::from_str_with_base(
            include_str!("../../../../../assets/urdf/pusher.urdf"),
            "pusher.urdf",
            std::path::Path::new("."),
        )
        .unwrap();
        let surroundings = Surroundings {
            statics: vec![StaticInfo {
                name: "table".into(),
                shape: crate::Shape::Plane,
                friction: 0.0,
                pose: Transform {
                    translation: [0.0, 0.5, -0.325],
                    rotation: [0.0, 0.0, 0.0, 1.0],
                },
            }],
            contacts: ContactModel::MuJoCo(SoftContacts::default()),
            ..Default::default()
        };
        let params = SimParameters {
            gravity: [0.0; 3],
            ..SimParameters::default()
        };
        RapierBackend::new(&description, &surroundings, &params).unwrap()
    }

    /// Every body's inverse weight at `q = 0` is MuJoCo 4.1.0's `body_invweight0` for Pusher-v5
    /// (translational), to f32 Jacobians: the arm's from `J M^-1 J^T`, the object's and the
    /// goal's (on slides only) their inverse masses.
    #[test]
    fn the_pushers_inverse_weights_are_mujocos() {
        let backend = pusher();
        let mut chain = crate::engine::chain::Chain::new(&backend.description, [0.0; 3]).unwrap();
        let weights = backend.inverse_weights(&mut chain);
        let mujoco = [
            ("r_shoulder_pan_link", 3.14297089e-06),
            ("r_shoulder_lift_link", 0.00351314),
            ("r_upper_arm_roll_link", 3.51314217e-03),
            ("r_upper_arm_link", 0.06312641),
            ("r_elbow_flex_link", 0.21386106),
            ("r_forearm_roll_link", 0.21386106),
            ("r_forearm_link", 0.31680593),
            ("r_wrist_flex_link", 0.67272627),
            ("r_wrist_roll_link", 0.75021068),
            ("tips_arm", 1.05484712),
            ("object", 127323.95447352),
            ("goal", 2.48679599e+09),
        ];
        for (name, want) in mujoco {
            let i = backend.description.link_index(name).unwrap();
            let got = weights[i];
            assert!(
                (got - want).abs() <= 2e-4 * want,
                "{name}: {got}, MuJoCo's {want}"
            );
        }
        let world = backend.description.link_index("world").unwrap();
        assert_eq!(weights[world], 0.0);
        // The wrist's three capsules against the object and the table, the object against the
        // table: nothing else may touch.
        assert_eq!(backend.soft.pairs.len(), 7);
    }

    /// A contact row's direction is the point's velocity along the normal: `jc . qd` equals the
    /// velocity of that point of the link (central differences of its position at
    /// `q -/+ e qd`), at a moving state, for points off the link's centre of mass and normals in
    /// every direction.
    #[test]
    fn a_rows_direction_is_the_points_velocity_along_the_normal() {
        use crate::engine::Backend as _;
        let mut backend = pusher();
        let q: Vec<f64> = (0..11).map(|i| 0.1 * (i as f64 + 1.0).sin()).collect();
        let qd: Vec<f64> = (0..11)
            .map(|i| 0.7 * (2.0 * i as f64 + 0.5).cos())
            .collect();
        let i = backend.description.link_index("r_wrist_roll_link").unwrap();
        let h = backend.link_bodies[i];
        let e = 1e-2;
        let at = |backend: &mut RapierBackend, s: f64| {
            let moved: Vec<f64> = q.iter().zip(&qd).map(|(q, v)| q + s * e * v).collect();
            backend.set_state(&moved, &qd);
            *backend.world.bodies[h].position()
        };
        let (before, after) = (at(&mut backend, -1.0), at(&mut backend, 1.0));
        backend.set_state(&q, &qd);
        let mb = backend.multibody().unwrap();
        let v = DVector::from_iterator(
            mb.ndofs(),
            mb.generalized_velocity().iter().map(|x| *x as f64),
        );
        let pose = *backend.world.bodies[h].position();
        let com = backend.world.bodies[h].center_of_mass();
        for (k, offset) in [[0.05, -0.1, 0.0], [0.0, 0.1, 0.02], [-0.03, 0.0, 0.0]]
            .iter()
            .enumerate()
        {
            let p = com + Vector::new(offset[0], offset[1], offset[2]);
            let local = pose.inverse() * p;
            let n = Vector::new(0.3 * k as Real - 0.2, 0.8, 0.5 - 0.4 * k as Real).normalize();
            let mut jc = DVector::zeros(mb.ndofs());
            backend.add_point_direction(&mut jc, h, p, n, 1.0);
            let want = ((after * local - before * local).dot(n) as f64) / (2.0 * e);
            let got = jc.dot(&v);
            assert!(
                (got - want).abs() < 2e-3 * want.abs().max(0.1),
                "point {k}: {got}, by differences {want}"
            );
        }
    }

    /// A half space is always put first: a capsule 0.3 m above a table is 0.3 m from it whichever
    /// order the pair comes in (parry3d 0.31.1 gets the second order wrong by itself).
    #[test]
    fn a_half_space_second_gets_the_right_contact() {
        let capsule = SharedShape::capsule_z(0.1, 0.02);
        let table = SharedShape::halfspace(Vector::Z);
        let above = Pose::from_parts(Vector::new(0.9, -0.7, 0.0), Rotation::IDENTITY);
        let floor = Pose::from_parts(Vector::new(0.0, 0.5, -0.325), Rotation::IDENTITY);
        let far = |c: Option<query::Contact>| c.map(|c| c.dist);
        assert_eq!(far(contact(&above, &*capsule, &floor, &*table, 0.5)), {
            far(contact(&floor, &*table, &above, &*capsule, 0.5))
        });
        let c = contact(&above, &*capsule, &floor, &*table, 0.5).unwrap();
        assert!((c.dist - (0.325 - 0.1 - 0.02)).abs() < 1e-5, "{}", c.dist);
        assert!((c.normal1.z + 1.0).abs() < 1e-6, "{:?}", c.normal1);
        assert!((c.point2.z + 0.325).abs() < 1e-6, "{:?}", c.point2);
        // parry3d's own answer in this order is the wrong one the workaround is for; when it is
        // mended upstream this fails, and the workaround can go.
        let own = query::contact(&above, &*capsule, &floor, &*table, 0.5).unwrap();
        assert!(own.is_none_or(|c| (c.dist - 0.205).abs() > 1e-3));
    }
}
