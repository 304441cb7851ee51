//! MuJoCo's soft, frictionless contacts on the rapier backend ([`crate::SoftContacts`]): the
//! contact points of every pair of shapes that may touch, from parry3d's geometry at the start of
//! a step; their normal forces from MuJoCo's regularized problem, solved by projected
//! Gauss-Seidel; and those forces held over the step as user forces on the links, as MuJoCo's
//! `Euler` holds its constraint forces. rapier's own solver leaves these pairs alone.

use nalgebra::{DMatrix, DVector};
use rapier3d::parry::query;
use rapier3d::prelude::*;

use super::RapierBackend;
use crate::{BodyRef, JointKind, RobotDescription, SoftContacts};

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

/// One active contact of a step.
struct Row {
    /// Its normal's generalized direction: `jc . qd` is how fast the shapes part.
    jc: DVector<f64>,
    aref: f64,
    r: f64,
    normal: Vector,
    point: Vector,
    bodies: [Option<RigidBodyHandle>; 2],
}

/// The soft contact model of one world: its parameters, the pairs that may touch (found once,
/// when the world is built) and the forces of the step under way.
#[derive(Debug, Clone, Default)]
pub(super) struct SoftContactState {
    model: Option<SoftContacts>,
    pairs: Vec<Pair>,
    /// This step's forces: body, force and point, in the world.
    forces: Vec<(RigidBodyHandle, Vector, Vector)>,
    /// The same tree on the chain engine, for the free acceleration MuJoCo's problem starts
    /// from (rapier computes its own only inside its step).
    chain: Option<Box<crate::engine::chain::Chain>>,
}

impl SoftContactState {
    /// Whether contacts are soft in this world (rapier's solver then ignores every pair).
    pub(super) fn is_on(model: &crate::ContactModel) -> bool {
        matches!(model, crate::ContactModel::MuJoCo(_))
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

/// The multibody's joint-space mass matrix with armature, in f64, from the links' Jacobians of
/// the last forward kinematics: `sum J^T diag(m, m, m, I) J + diag(armature)`.
fn mass_matrix(mb: &Multibody, bodies: &RigidBodySet) -> DMatrix<f64> {
    let n = mb.ndofs();
    let mut m = DMatrix::<f64>::zeros(n, n);
    for link in mb.links() {
        let rb = &bodies[link.rigid_body_handle()];
        let props = &rb.mass_properties().local_mprops;
        let mass = props.mass() as f64;
        let principal = props.principal_inertia();
        let rot = rb.position().rotation * props.principal_inertia_local_frame;
        // World inertia R diag(I) R^T.
        let axes = [rot * Vector::X, rot * Vector::Y, rot * Vector::Z];
        let moments = [principal.x, principal.y, principal.z];
        let mut inertia = [[0.0f64; 3]; 3];
        for (axis, &moment) in axes.iter().zip(&moments) {
            let a = [axis.x as f64, axis.y as f64, axis.z as f64];
            for r in 0..3 {
                for c in 0..3 {
                    inertia[r][c] += moment as f64 * a[r] * a[c];
                }
            }
        }
        let j = mb.body_jacobian(link.link_id());
        for a in 0..n {
            let va = [j[(0, a)] as f64, j[(1, a)] as f64, j[(2, a)] as f64];
            let wa = [j[(3, a)] as f64, j[(4, a)] as f64, j[(5, a)] as f64];
            let iwa: [f64; 3] =
                std::array::from_fn(|r| (0..3).map(|c| inertia[r][c] * wa[c]).sum());
            for b in a..n {
                let vb = [j[(0, b)] as f64, j[(1, b)] as f64, j[(2, b)] as f64];
                let wb = [j[(3, b)] as f64, j[(4, b)] as f64, j[(5, b)] as f64];
                let e = mass * (va[0] * vb[0] + va[1] * vb[1] + va[2] * vb[2])
                    + iwa[0] * wb[0]
                    + iwa[1] * wb[1]
                    + iwa[2] * wb[2];
                m[(a, b)] += e;
                if a != b {
                    m[(b, a)] += e;
                }
            }
        }
    }
    for (k, &a) in mb.armature().iter().enumerate().take(n) {
        m[(k, k)] += a as f64;
    }
    m
}

impl RapierBackend {
    /// Sets up soft contacts on a world built and placed at `q = 0`: every pair of colliders
    /// that MuJoCo's filter lets touch (and not on one link, nor on two links joined by a joint),
    /// in the collider set's order, with their bodies' inverse weights at `q = 0`: MuJoCo's
    /// `body_invweight0`, the mean over the three directions of `J M^-1 J^T` at the centre of
    /// mass, or the inverse mass of a link on slides only.
    pub(super) fn set_up_soft_contacts(&mut self) {
        let crate::ContactModel::MuJoCo(model) = self.surroundings.contacts else {
            return;
        };
        let weights = self.inverse_weights();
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
        let chain = crate::engine::chain::Chain::new(&self.description, self.params.gravity)
            .ok()
            .map(Box::new);
        self.soft = SoftContactState {
            model: Some(model),
            pairs,
            forces: Vec::new(),
            chain,
        };
    }

    /// Each link's inverse weight at the current configuration (MuJoCo's `body_invweight0` when
    /// called at `q = 0`).
    fn inverse_weights(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.description.links.len()];
        let Some(mb) = self.multibody() else {
            return out;
        };
        let m = mass_matrix(mb, &self.world.bodies);
        let Some(chol) = m.cholesky() else {
            return out;
        };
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
                        let row = DVector::from_iterator(
                            mb.ndofs(),
                            (0..mb.ndofs()).map(|c| j[(r, c)] as f64),
                        );
                        trace += row.dot(&chol.solve(&row));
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

    /// This step's soft contact forces, from the state at its start (held over the step by
    /// [`Self::apply_efforts`]).
    pub(super) fn compute_soft_contacts(&mut self, controls: &[f64]) {
        self.soft.forces.clear();
        let Some(model) = self.soft.model else {
            return;
        };
        let Some(mb) = self.multibody() else {
            return;
        };
        let n = mb.ndofs();
        let qd = DVector::from_iterator(n, mb.generalized_velocity().iter().map(|v| *v as f64));
        let mut rows = Vec::new();
        for pair in &self.soft.pairs {
            let (co1, co2) = (
                &self.world.colliders[pair.c1],
                &self.world.colliders[pair.c2],
            );
            let (pose1, pose2) = (self.collider_pose(pair.c1), self.collider_pose(pair.c2));
            let Some(c) = contact(
                &pose1,
                co1.shape(),
                &pose2,
                co2.shape(),
                model.margin as Real,
            ) else {
                continue;
            };
            let point = (c.point1 + c.point2) * 0.5;
            let normal = c.normal1;
            let mut jc = DVector::<f64>::zeros(n);
            let bodies = [co1.parent(), co2.parent()];
            for (b, sign) in bodies.iter().zip([-1.0, 1.0]) {
                if let Some(b) = b {
                    self.add_point_direction(&mut jc, *b, point, normal, sign);
                }
            }
            // A contact no joint can move along (the Pusher's object on its table) pushes nothing.
            if jc.amax() < 1e-9 {
                continue;
            }
            let (aref, r) =
                model.reference(c.dist as f64, jc.dot(&qd), pair.invweight, self.params.dt);
            rows.push(Row {
                jc,
                aref,
                r,
                normal,
                point,
                bodies,
            });
        }
        if rows.is_empty() {
            return;
        }
        let Some(chol) = mass_matrix(mb, &self.world.bodies).cholesky() else {
            return;
        };
        // The free acceleration, from the chain engine at rapier's state, in rapier's order.
        let mut free = DVector::<f64>::zeros(n);
        let q = self.q();
        let qd_slots: Vec<f64> = self.slots.iter().map(|s| qd[s.assembly]).collect();
        if let Some(chain) = self.soft.chain.as_mut() {
            let mut qdd = vec![0.0; q.len()];
            chain.smooth_acceleration(&q, &qd_slots, controls, &mut qdd);
            for (s, a) in self.slots.iter().zip(&qdd) {
                free[s.assembly] = *a;
            }
        }
        let a0: Vec<f64> = rows.iter().map(|r| r.jc.dot(&free)).collect();
        let solved: Vec<DVector<f64>> = rows.iter().map(|r| chol.solve(&r.jc)).collect();
        let k = rows.len();
        let a = DMatrix::<f64>::from_fn(k, k, |i, j| rows[i].jc.dot(&solved[j]));
        let force = solve_rows(&a, &a0, &rows);
        for (row, &f) in rows.iter().zip(&force) {
            if f <= 0.0 {
                continue;
            }
            let push = row.normal * f as Real;
            for (b, sign) in row.bodies.iter().zip([-1.0, 1.0f32]) {
                if let Some(b) = b
                    && self.world.multibody_joints.rigid_body_link(*b).is_some()
                {
                    self.soft.forces.push((*b, push * sign, row.point));
                }
            }
        }
    }

    /// Adds this step's soft contact forces to the links (after their efforts).
    pub(super) fn apply_soft_contacts(&mut self) {
        for &(h, f, p) in &self.soft.forces {
            self.world.bodies[h].add_force_at_point(f, p, false);
        }
    }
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
        RapierBackend::new(&description, &surroundings, &params)
    }

    /// Every body's inverse weight at `q = 0` is MuJoCo 4.1.0's `body_invweight0` for Pusher-v5
    /// (translational), to f32 Jacobians: the arm's from `J M^-1 J^T`, the object's and the
    /// goal's (on slides only) their inverse masses.
    #[test]
    fn the_pushers_inverse_weights_are_mujocos() {
        let backend = pusher();
        let weights = backend.inverse_weights();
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
