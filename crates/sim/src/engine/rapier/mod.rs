//! The rapier backend: a URDF robot as one rapier multibody with a fixed base (f32), torques
//! applied for exactly one step, rapier's hard limits and implicit PD joint motors, and
//! sacsim's segmented soft limits on top ([`soft_limit`]); contacts between the links'
//! collision primitives, free objects and static scenery when there is something to touch
//! ([`contacts`]), pushing with rapier's rigid contacts or with MuJoCo's soft ones computed by
//! sacsim ([`soft_contacts`]). On MuJoCo's Euler ([`crate::Integrator::Euler`]) the limits are
//! MuJoCo's soft rows and rapier's implicit Coriolis term is undone ([`coriolis`]).

mod capsule_cylinder;
mod contacts;
mod coriolis;
mod soft_contacts;
mod soft_limit;

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};
use std::path::Path;

use crate::engine::{Backend, EngineKind};
use crate::{
    BodyRef, Contact, JointKind, ObjectState, PositionServo, RobotDescription, SimError,
    SimParameters, SoftLimit, Surroundings, Transform,
};

/// Where a movable joint lives inside the rapier multibody.
#[derive(Debug, Clone, Copy)]
struct DofSlot {
    /// Multibody link index of the joint's child.
    link: usize,
    /// Index into the multibody's generalized coordinates.
    assembly: usize,
    /// Index into `coords()`: 3 for a hinge (angular x), 0 for a slider (linear x).
    coord: usize,
    gear: Real,
    prismatic: bool,
    child: RigidBodyHandle,
    parent: RigidBodyHandle,
    /// `[lower, upper]` position limits (infinite when unlimited).
    limits: [f64; 2],
    /// The joint's own viscous damping.
    damping: Real,
    /// A MuJoCo-style soft limit, with the joint's effective inertia `1 / (M^-1)_jj`.
    soft: Option<(SoftLimit, f64)>,
    /// Whether the joint is position-controlled by rapier's implicit PD motor.
    motor: bool,
}

impl DofSlot {
    /// Takes rapier's hard limit off the joint (a soft limit replaces it).
    fn drop_hard_limit(&self, mb: &mut Multibody) {
        let axes = if self.prismatic {
            JointAxesMask::LIN_X
        } else {
            JointAxesMask::ANG_X
        };
        let link = mb.link_mut(self.link).expect("link of this multibody");
        link.joint.data.limit_axes.remove(axes);
    }
}

/// The rapier world of one robot and where each of its joints lives in it.
pub(crate) struct RapierBackend {
    /// Kept to rebuild the world after a non-finite state.
    description: RobotDescription,
    surroundings: Surroundings,
    params: SimParameters,
    /// The rigid body of each free object.
    object_bodies: Vec<RigidBodyHandle>,
    /// What each collider belongs to (empty when nothing can touch).
    owners: std::collections::HashMap<ColliderHandle, BodyRef>,
    world: PhysicsWorld,
    multibody: Option<MultibodyJointHandle>,
    slots: Vec<DofSlot>,
    link_bodies: Vec<RigidBodyHandle>,
    displacement: Vec<Real>,
    /// Per joint, this segment's factor on its effort (below 1 while a soft limit is on).
    effort_scale: Vec<Real>,
    /// Whether any joint has a soft limit (then steps run in segments).
    has_soft_limits: bool,
    /// MuJoCo's soft contacts, when the surroundings ask for them.
    soft: soft_contacts::SoftContactState,
}

/// How far, relative to its largest moment, the tensor rapier-urdf's import stands for may be from
/// the description's and still be kept. Between the two groups measured on every URDF and MJCF
/// model sacsim bundles or tests with (`docs/bench/inertia_import.txt`): f32 rounding gives at
/// most 6.5e-7, glamx's misses 4.9e-6 and more.
const IMPORT_TOLERANCE: f64 = 3e-6;

/// A link's mass properties on rapier (`None` for a massless link), and whether sacsim set the
/// principal frame itself.
///
/// rapier-urdf reads an `<inertial>`'s tensor as if in the link frame (it drops the `<origin
/// rpy>`): the tensor is turned into the link frame here. It is then diagonalized as rapier-urdf
/// does (`MassProperties::with_inertia_matrix`, glamx's f32 eigen solver), and kept where the
/// result gives the tensor back to f32 rounding ([`IMPORT_TOLERANCE`] of the largest moment), so
/// every robot bundled with sacsim but the Pusher steps bit for bit as before. Elsewhere the
/// principal frame of sacsim's own decomposition (exact for a diagonal tensor, f64 otherwise) is
/// used. glamx's solver misses in two ways: it takes X as an axis when the cross products it
/// compares are below an absolute 1e-20, which turned the Pusher's `r_wrist_flex_link` (1.34e-6,
/// 2.39e-7, 1.34e-6) by a quarter turn; and it loses up to 1.4e-4 of the largest moment on a
/// tensor with two close moments in a rotated frame (a capsule's, as MuJoCo's `inertiafromgeom`
/// gives it), measured on Gymnasium's MJCF models.
pub(crate) fn link_mass_properties(link: &crate::LinkInfo) -> Option<(MassProperties, bool)> {
    let (imported, error) = rapier_urdf_import(link)?;
    if error <= IMPORT_TOLERANCE {
        return Some((imported, false));
    }
    let (moments, axes) = crate::math::principal_inertia(&link.inertial_origin, &link.inertia);
    let [ix, iy, iz] = moments.map(|v| v as Real);
    let frame = Transform {
        translation: [0.0; 3],
        rotation: axes,
    };
    Some((
        MassProperties::with_principal_inertia_frame(
            imported.local_com,
            link.mass as Real,
            Vector::new(ix, iy, iz),
            contacts::to_pose(&frame).rotation,
        ),
        true,
    ))
}

/// A link's mass properties as rapier-urdf's import builds them (its tensor turned into the
/// link frame first), and how far the tensor they stand for is from the description's: the
/// largest element of the difference over the largest moment, in f64. `None` for a massless link.
fn rapier_urdf_import(link: &crate::LinkInfo) -> Option<(MassProperties, f64)> {
    if link.mass <= 0.0 {
        return None;
    }
    let com = {
        let [x, y, z] = link.inertial_origin.translation.map(|v| v as Real);
        Vector::new(x, y, z)
    };
    let tensor = if link.inertial_origin.rotation == [0.0, 0.0, 0.0, 1.0] {
        link.inertia
    } else {
        crate::math::rotate_inertia(&link.inertial_origin, &link.inertia)
    };
    let imported = as_rapier_urdf_imports(com, link.mass as Real, &tensor);
    let error = crate::math::inertia_difference(&tensor_of(&imported), &tensor);
    Some((imported, error))
}

/// The tensor mass properties stand for, rebuilt in f64 from their principal moments and frame.
fn tensor_of(props: &MassProperties) -> [[f64; 3]; 3] {
    let m = props.principal_inertia();
    let q = props.principal_inertia_local_frame;
    crate::math::principal_tensor(
        [m.x as f64, m.y as f64, m.z as f64],
        [q.x as f64, q.y as f64, q.z as f64, q.w as f64],
    )
}

/// Mass properties as rapier-urdf builds them from a link-frame tensor (in f32, diagonalized by
/// `MassProperties::with_inertia_matrix`).
fn as_rapier_urdf_imports(com: Vector, mass: Real, tensor: &[[f64; 3]; 3]) -> MassProperties {
    let m = |r: usize, c: usize| tensor[r][c] as Real;
    MassProperties::with_inertia_matrix(
        com,
        mass,
        nalgebra::Matrix3::new(
            m(0, 0),
            m(0, 1),
            m(0, 2),
            m(1, 0),
            m(1, 1),
            m(1, 2),
            m(2, 0),
            m(2, 1),
            m(2, 2),
        )
        .into(),
    )
}

/// The links of `description` whose principal inertia frame the rapier backend sets itself,
/// because rapier-urdf's diagonalization gets it wrong ([`link_mass_properties`]). A run's env
/// record names them: a run recorded before sacsim set them stepped other physics.
pub fn inertia_set_by_sacsim(description: &RobotDescription) -> Vec<String> {
    description
        .links
        .iter()
        .filter(|l| link_mass_properties(l).is_some_and(|(_, set)| set))
        .map(|l| l.name.clone())
        .collect()
}

/// Every link with mass of `description`, with how far rapier-urdf's import of its inertia is
/// from the description's tensor (relative to the largest moment; the backend keeps the import up
/// to 3e-6, f32 rounding), for a scan of robot files
/// (`cargo run --release -p sacsim-sim --example inertia_import -- FILE...`).
pub fn inertia_import_errors(description: &RobotDescription) -> Vec<(String, f64)> {
    description
        .links
        .iter()
        .filter_map(|l| rapier_urdf_import(l).map(|(_, e)| (l.name.clone(), e)))
        .collect()
}

impl RapierBackend {
    /// Builds the world of a validated description. The world takes one warm-up step
    /// (rapier's first step scales torques) and is then put back to `q = 0`, `qd = 0`.
    /// Refuses a robot whose soft contacts cannot be set up ([`SimError::SoftContacts`]).
    pub(crate) fn new(
        description: &RobotDescription,
        surroundings: &Surroundings,
        params: &SimParameters,
    ) -> Result<Self, SimError> {
        let options = UrdfLoaderOptions {
            create_colliders_from_collision_shapes: false,
            create_colliders_from_visual_shapes: false,
            apply_imported_mass_props: true,
            make_roots_fixed: true,
            squeeze_empty_fixed_links: false,
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            ..UrdfLoaderOptions::default()
        };
        let base = description
            .path
            .parent()
            .unwrap_or(Path::new("."))
            .to_path_buf();
        let robot = UrdfRobot::from_robot(&description.urdf, options, &base);
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(
            params.gravity[0] as Real,
            params.gravity[1] as Real,
            params.gravity[2] as Real,
        );
        let euler = params.integrator == crate::Integrator::Euler;
        if euler {
            // MuJoCo's Euler: `substeps` whole steps of dt / substeps.
            world.integration_parameters.dt = (params.dt / params.substeps as f64) as Real;
            world.integration_parameters.num_solver_iterations = 1;
        } else {
            world.integration_parameters.dt = params.dt as Real;
            world.integration_parameters.num_solver_iterations = params.substeps;
        }
        let handles = robot.insert_using_multibody_joints(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            if description.self_collision {
                UrdfMultibodyOptions::empty()
            } else {
                UrdfMultibodyOptions::DISABLE_SELF_CONTACTS
            },
        );
        let link_bodies: Vec<RigidBodyHandle> = handles.links.iter().map(|l| l.body).collect();
        for (link, &h) in description.links.iter().zip(&link_bodies) {
            if let (Some((props, _)), Some(rb)) =
                (link_mass_properties(link), world.bodies.get_mut(h))
            {
                rb.set_additional_mass_properties(props, false);
            }
        }
        let (object_bodies, owners) =
            contacts::insert_colliders(&mut world, description, surroundings, &link_bodies);
        for &h in &link_bodies {
            if let Some(rb) = world.bodies.get_mut(h) {
                rb.recompute_mass_properties_from_colliders(&world.colliders);
            }
        }
        let multibody = handles.joints.iter().find_map(|j| j.joint);
        let mut slots = Vec::new();
        if let Some(mb_handle) = multibody {
            let (mb, _) = world
                .multibody_joints
                .get_mut(mb_handle)
                .expect("handle just inserted");
            mb.forward_kinematics(&world.bodies, true);
            mb.update_rigid_bodies(&mut world.bodies, true);
            for (ji, joint) in description.joints.iter().enumerate() {
                if !joint.kind.is_movable() {
                    continue;
                }
                let h = &handles.joints[ji];
                let link_id = world
                    .multibody_joints
                    .rigid_body_link(h.link2)
                    .expect("every joint child is a multibody link")
                    .id;
                let (mb, _) = world.multibody_joints.get(mb_handle).expect("inserted");
                let link = mb.link(link_id).expect("link of this multibody");
                slots.push(DofSlot {
                    link: link_id,
                    assembly: link.assembly_id(),
                    coord: if joint.kind == JointKind::Prismatic {
                        0
                    } else {
                        3
                    },
                    gear: joint.gear as Real,
                    prismatic: joint.kind == JointKind::Prismatic,
                    child: h.link2,
                    parent: h.link1,
                    limits: [joint.lower, joint.upper],
                    damping: joint.damping as Real,
                    // On MuJoCo's Euler every limit is a soft row of the step's problem.
                    soft: if euler {
                        None
                    } else {
                        joint.soft_limit_on(EngineKind::Rapier).map(|s| (s, 0.0))
                    },
                    motor: false,
                });
            }
            let (mb, _) = world.multibody_joints.get_mut(mb_handle).expect("inserted");
            let ndofs = mb.ndofs();
            debug_assert_eq!(ndofs, slots.len());
            // The URDF is the only source of damping: rapier's default of 0.1 per DoF is replaced.
            mb.damping_mut().fill(0.0);
            mb.armature_mut().fill(0.0);
            mb.frictions_mut().fill(0.0);
            for (slot, joint) in slots.iter().zip(description.movable_joints()) {
                mb.armature_mut()[slot.assembly] = joint.armature as Real;
            }
            // rapier-urdf limits every prismatic joint, to [0, 0] when the file gives no
            // <limit>: an unlimited slide is free.
            for s in slots
                .iter()
                .filter(|s| s.prismatic && !s.limits[0].is_finite())
            {
                let link = mb.link_mut(s.link).expect("link of this multibody");
                link.joint.data.limit_axes.remove(JointAxesMask::LIN_X);
            }
            if euler {
                // MuJoCo's soft limits replace rapier's hard ones.
                for s in &slots {
                    s.drop_hard_limit(mb);
                }
            }
            if slots.iter().any(|s| s.soft.is_some()) {
                // A soft limit replaces rapier's hard one, and needs the joint's effective
                // inertia 1 / (M^-1)_jj: read from the factored mass matrix of one step taken
                // without damping, at the file's zero configuration.
                for s in slots.iter().filter(|s| s.soft.is_some()) {
                    s.drop_hard_limit(mb);
                }
                world.step();
                let (mb, _) = world.multibody_joints.get_mut(mb_handle).expect("inserted");
                for s in slots.iter_mut() {
                    if let Some((_, inertia)) = &mut s.soft {
                        let mut e = nalgebra::DVector::<Real>::zeros(ndofs);
                        e[s.assembly] = 1.0;
                        mb.inv_augmented_mass().solve_mut(&mut e);
                        *inertia = 1.0 / e[s.assembly] as f64;
                    }
                }
            }
            let (mb, _) = world.multibody_joints.get_mut(mb_handle).expect("inserted");
            for (slot, joint) in slots.iter().zip(description.movable_joints()) {
                mb.damping_mut()[slot.assembly] = joint.damping as Real;
            }
        }
        let dof = slots.len();
        let has_soft_limits = slots.iter().any(|s| s.soft.is_some());
        let mut backend = RapierBackend {
            description: description.clone(),
            surroundings: surroundings.clone(),
            params: *params,
            object_bodies,
            owners,
            world,
            multibody,
            slots,
            link_bodies,
            displacement: vec![0.0; dof],
            effort_scale: vec![1.0; dof],
            has_soft_limits,
            soft: Default::default(),
        };
        let zeros = vec![0.0; dof];
        // The warm-up step runs with every collider disabled: the contacts it would find (the
        // arm at `q = 0` against objects where they were inserted) are not this world's
        // history, and rapier would solve them again in the first real step.
        backend.set_colliders_enabled(false);
        backend.step(&zeros);
        backend.set_colliders_enabled(true);
        backend.set_state(&zeros, &zeros);
        backend.place_objects();
        backend.set_up_soft_contacts()?;
        Ok(backend)
    }

    /// This backend's world built afresh: its description, surroundings and parameters built
    /// once already, so they build again.
    fn fresh(&self) -> RapierBackend {
        RapierBackend::new(&self.description, &self.surroundings, &self.params)
            .expect("a description that built once builds again")
    }

    fn set_colliders_enabled(&mut self, enabled: bool) {
        // In the collider set's own order (not the owners map's, which is hashed): the order
        // colliders are touched in is the order rapier's broad phase meets them.
        let handles: Vec<ColliderHandle> = self.world.colliders.iter().map(|(h, _)| h).collect();
        for h in handles {
            if let Some(co) = self.world.colliders.get_mut(h) {
                co.set_enabled(enabled);
            }
        }
    }

    /// FNV-1a of the world this backend's robot, surroundings and parameters build, before any
    /// task's servo or step: a history from another robot, scene or parameters has another.
    fn build_fingerprint(&self) -> u64 {
        let fresh = self.fresh();
        let bytes = bincode::serialize(&fresh.world).expect("a rapier world serialises");
        crate::history::fnv1a64_u64(&bytes)
    }

    fn multibody(&self) -> Option<&Multibody> {
        self.multibody
            .and_then(|h| self.world.multibody_joints.get(h))
            .map(|(mb, _)| mb)
    }

    /// Whether every joint velocity is finite (read in place, without a buffer).
    fn velocities_are_finite(&self) -> bool {
        self.multibody().is_none_or(|mb| {
            let v = mb.generalized_velocity();
            self.slots.iter().all(|s| v[s.assembly].is_finite())
        })
    }

    /// Replaces a rapier world whose state went non-finite (NaN cannot be displaced back, and
    /// rapier keeps such bodies asleep) with a new one built from the same description and
    /// parameters, keeping every joint's motor (servo gains and targets).
    /// Moves the links' colliders to their bodies' poses. rapier's multibody sets its links'
    /// poses without marking them changed, so after [`Self::set_state`] their colliders would
    /// stay where they were (at a reset, the pose of `q = 0`) until the end of the next step,
    /// and that step's contacts would be found there: an arm whose `q = 0` pose overlaps the
    /// object would kick it at the first step of every episode.
    fn sync_link_colliders(&mut self) {
        if self.owners.is_empty() {
            // No collision geometry: nothing to move.
            return;
        }
        let world = &mut self.world;
        for &h in &self.link_bodies {
            let rb = &world.bodies[h];
            let pose = *rb.position();
            for &ch in rb.colliders() {
                if let Some(co) = world.colliders.get_mut(ch)
                    && let Some(rel) = co.position_wrt_parent().copied()
                {
                    co.set_position(pose * rel);
                }
            }
        }
    }

    fn rebuild_world(&mut self) {
        let mut fresh = self.fresh();
        if let (Some(old), Some(new)) = (self.multibody, fresh.multibody) {
            let motors: Vec<GenericJoint> = {
                let (mb, _) = self
                    .world
                    .multibody_joints
                    .get(old)
                    .expect("multibody exists");
                self.slots
                    .iter()
                    .map(|s| mb.link(s.link).expect("link of this multibody").joint.data)
                    .collect()
            };
            let (mb, _) = fresh
                .world
                .multibody_joints
                .get_mut(new)
                .expect("multibody exists");
            for (slot, (data, old_slot)) in
                fresh.slots.iter_mut().zip(motors.iter().zip(&self.slots))
            {
                mb.link_mut(slot.link)
                    .expect("link of this multibody")
                    .joint
                    .data = *data;
                slot.motor = old_slot.motor;
            }
        }
        *self = fresh;
    }

    /// Replaces the user forces with this step's joint efforts (`gear * control`, scaled down
    /// while a soft limit is on).
    fn apply_efforts(&mut self, controls: &[f64]) {
        for &h in &self.link_bodies {
            if let Some(rb) = self.world.bodies.get_mut(h) {
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
        }
        self.apply_soft_contacts();
        let Some(h) = self.multibody else {
            return;
        };
        let (mb, _) = self
            .world
            .multibody_joints
            .get(h)
            .expect("multibody exists");
        for (i, (s, &u)) in self.slots.iter().zip(controls).enumerate() {
            let extra = self.soft.torques.get(i).copied().unwrap_or(0.0);
            if u == 0.0 && extra == 0.0 {
                continue;
            }
            let effort = s.gear * u as Real * self.effort_scale[i] + extra as Real;
            let Some(link) = mb.link(s.link) else {
                continue;
            };
            // The joint frame in world: the parent side of the joint, as placed by the solver.
            let parent_pose = self.world.bodies[s.parent].position();
            let frame = parent_pose * link.joint.data.local_frame1;
            let axis = frame.rotation * Vector::X;
            if s.prismatic {
                // Equal and opposite forces at the same point: no moment on upstream joints.
                let point = frame.translation;
                self.world.bodies[s.child].add_force_at_point(axis * effort, point, false);
                self.world.bodies[s.parent].add_force_at_point(-axis * effort, point, false);
            } else {
                self.world.bodies[s.child].add_torque(axis * effort, false);
                self.world.bodies[s.parent].add_torque(-axis * effort, false);
            }
        }
    }

    /// Whether this world steps as MuJoCo's Euler ([`crate::Integrator::Euler`]): each step
    /// the joints' limits solved with the contacts as MuJoCo's soft rows, and rapier's implicit
    /// Coriolis term undone, so its multibody takes MuJoCo's `(M + h D)^-1` step.
    fn euler(&self) -> bool {
        self.params.integrator == crate::Integrator::Euler
    }

    /// After a step on MuJoCo's Euler: where rapier's energy guard dropped its implicit term
    /// (and solved the compensated force with the plain matrix), takes its extra velocity
    /// `h x` and displacement `h^2 x` back, so the step is MuJoCo's. Which of the two solves
    /// rapier took is read from its free acceleration: the one it is nearer to.
    fn take_back_guard(&mut self) {
        let Some(handle) = self.multibody else {
            return;
        };
        if self.soft.expected.is_empty() {
            return;
        }
        let h = self.params.dt / self.params.substeps as f64;
        let (mb, _) = self
            .world
            .multibody_joints
            .get_mut(handle)
            .expect("multibody exists");
        let acc = mb.generalized_acceleration();
        let (mut off, mut off_guard) = (0.0f64, 0.0f64);
        for &(i, a, back) in &self.soft.expected {
            off = off.max((acc[i] as f64 - a).abs());
            off_guard = off_guard.max((acc[i] as f64 - a - back).abs());
        }
        if off_guard >= off {
            return;
        }
        self.displacement.iter_mut().for_each(|d| *d = 0.0);
        for &(i, _, back) in &self.soft.expected {
            self.displacement[i] = (-h * h * back) as Real;
        }
        mb.apply_displacements(&self.displacement);
        {
            let mut v = mb.generalized_velocity_mut();
            for &(i, _, back) in &self.soft.expected {
                v[i] -= (h * back) as Real;
            }
        }
        mb.forward_kinematics(&self.world.bodies, false);
        mb.update_rigid_bodies(&mut self.world.bodies, true);
        self.sync_link_colliders();
    }

    fn q(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.dof()];
        self.q_into(&mut out);
        out
    }
}

impl Backend for RapierBackend {
    fn forget_history(&mut self) {
        if self.owners.is_empty() {
            // Nothing can touch: there is no contact history to forget.
            return;
        }
        let q = self.q();
        let mut qd = vec![0.0; self.slots.len()];
        self.qd_into(&mut qd);
        let objects: Vec<ObjectState> = (0..self.object_bodies.len())
            .map(|i| self.object_state_of(i))
            .collect();
        self.rebuild_world();
        self.set_state(&q, &qd);
        for (i, o) in objects.iter().enumerate() {
            self.set_object_state_of(i, o);
        }
    }

    fn history(&self) -> Option<Vec<u8>> {
        if self.owners.is_empty() {
            // Nothing can touch: the state is everything the next step reads.
            return None;
        }
        let mut bytes = self.build_fingerprint().to_le_bytes().to_vec();
        bincode::serialize_into(&mut bytes, &self.world).expect("a rapier world serialises");
        Some(bytes)
    }

    fn restore_history(&mut self, bytes: &[u8]) -> Result<bool, SimError> {
        let bad = |message: String| SimError::BadHistory {
            bytes: bytes.len(),
            message,
        };
        let Some((fingerprint, world)) = bytes.split_first_chunk::<8>() else {
            return Err(bad("shorter than its 8-byte fingerprint".into()));
        };
        let mut world: PhysicsWorld = bincode::deserialize(world)
            .map_err(|e| bad(format!("not a rapier world of this build: {e}")))?;
        if self.owners.is_empty() || u64::from_le_bytes(*fingerprint) != self.build_fingerprint() {
            return Ok(false);
        }
        // The servos are the task's settings, not history: keep this simulation's gains and
        // the saved targets.
        if let (Some(h), Some(mine)) = (self.multibody, self.multibody()) {
            let (saved, _) = world
                .multibody_joints
                .get_mut(h)
                .ok_or_else(|| bad("its world has no multibody where this one has".into()))?;
            for s in &self.slots {
                let mut data = mine
                    .link(s.link)
                    .expect("link of this multibody")
                    .joint
                    .data;
                let link = saved
                    .link_mut(s.link)
                    .ok_or_else(|| bad(format!("its multibody has no link {}", s.link)))?;
                for (m, old) in data.motors.iter_mut().zip(&link.joint.data.motors) {
                    m.target_pos = old.target_pos;
                    m.target_vel = old.target_vel;
                }
                link.joint.data = data;
            }
        }
        self.world = world;
        Ok(true)
    }

    fn dof(&self) -> usize {
        self.slots.len()
    }

    fn q_into(&self, out: &mut [f64]) {
        if let Some(mb) = self.multibody() {
            for (o, s) in out.iter_mut().zip(&self.slots) {
                *o = mb
                    .link(s.link)
                    .map_or(0.0, |l| l.joint.coords()[s.coord] as f64);
            }
        }
    }

    fn qd_into(&self, out: &mut [f64]) {
        if let Some(mb) = self.multibody() {
            let v = mb.generalized_velocity();
            for (o, s) in out.iter_mut().zip(&self.slots) {
                *o = v[s.assembly] as f64;
            }
        }
    }

    fn set_state(&mut self, q: &[f64], qd: &[f64]) {
        let mut current = self.q();
        if !(current.iter().all(|v| v.is_finite()) && self.velocities_are_finite()) {
            self.rebuild_world();
            current = self.q();
        }
        let Some(h) = self.multibody else {
            return;
        };
        let (mb, _) = self
            .world
            .multibody_joints
            .get_mut(h)
            .expect("multibody exists");
        // Two displacements, -q_current then +q, so the coordinates become exactly q (one
        // displacement of q - q_current would round).
        self.displacement.iter_mut().for_each(|d| *d = 0.0);
        for (i, s) in self.slots.iter().enumerate() {
            self.displacement[s.assembly] = -(current[i] as Real);
        }
        mb.apply_displacements(&self.displacement);
        for (i, s) in self.slots.iter().enumerate() {
            self.displacement[s.assembly] = q[i] as Real;
        }
        mb.apply_displacements(&self.displacement);
        {
            let mut v = mb.generalized_velocity_mut();
            for (i, s) in self.slots.iter().enumerate() {
                v[s.assembly] = qd[i] as Real;
            }
        }
        mb.forward_kinematics(&self.world.bodies, false);
        mb.update_rigid_bodies(&mut self.world.bodies, true);
        self.sync_link_colliders();
        self.refresh_soft_contacts();
    }

    fn step(&mut self, controls: &[f64]) {
        if self.euler() {
            for _ in 0..self.params.substeps {
                self.compute_soft_contacts(controls);
                self.apply_efforts(controls);
                self.world.step();
                self.take_back_guard();
            }
            return;
        }
        self.compute_soft_contacts(controls);
        if self.has_soft_limits {
            self.step_with_soft_limits(controls);
        } else {
            self.apply_efforts(controls);
            self.world.step();
        }
    }

    fn link_pose(&self, index: usize) -> Transform {
        contacts::from_pose(self.world.bodies[self.link_bodies[index]].position())
    }

    fn object_state(&self, index: usize) -> ObjectState {
        self.object_state_of(index)
    }

    fn set_object_state(&mut self, index: usize, state: &ObjectState) {
        self.set_object_state_of(index, state);
    }

    fn contacts(&self) -> Vec<Contact> {
        self.soft_contacts()
            .unwrap_or_else(|| self.contact_points())
    }

    fn mechanical_energy(&self) -> f64 {
        let Some(mb) = self.multibody() else {
            return 0.0;
        };
        let qd = mb.generalized_velocity();
        let g = self.params.gravity;
        let mut energy = 0.0;
        for link in mb.links() {
            let rb = &self.world.bodies[link.rigid_body_handle()];
            let mprops = &rb.mass_properties().local_mprops;
            let mass = mprops.mass() as f64;
            if mass == 0.0 {
                continue;
            }
            let jac = mb.body_jacobian(link.link_id());
            let vel = jac * qd;
            let v = [vel[0] as f64, vel[1] as f64, vel[2] as f64];
            let w = Vector::new(vel[3], vel[4], vel[5]);
            let frame = rb.position().rotation * mprops.principal_inertia_local_frame;
            let w_local = frame.inverse() * w;
            let inertia = mprops.principal_inertia();
            let rot = 0.5
                * ((inertia.x * w_local.x * w_local.x
                    + inertia.y * w_local.y * w_local.y
                    + inertia.z * w_local.z * w_local.z) as f64);
            let trans = 0.5 * mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            let com = rb.center_of_mass();
            let pot = -mass * (g[0] * com.x as f64 + g[1] * com.y as f64 + g[2] * com.z as f64);
            energy += rot + trans + pot;
        }
        let armature = mb.armature();
        for i in 0..qd.len() {
            energy += 0.5 * (armature[i] * qd[i] * qd[i]) as f64;
        }
        energy
    }

    fn set_position_servo(
        &mut self,
        dof: usize,
        servo: Option<PositionServo>,
    ) -> Result<(), SimError> {
        if servo.is_some() {
            self.soft.check_servo()?;
        }
        let Some(h) = self.multibody else {
            return Ok(());
        };
        let slot = &mut self.slots[dof];
        let (mb, _) = self
            .world
            .multibody_joints
            .get_mut(h)
            .expect("multibody exists");
        let axis = if slot.prismatic {
            JointAxis::LinX
        } else {
            JointAxis::AngX
        };
        let link = mb.link_mut(slot.link).expect("link of this multibody");
        let data = &mut link.joint.data;
        match servo {
            Some(s) => {
                data.set_motor_model(axis, MotorModel::ForceBased);
                data.set_motor(axis, 0.0, 0.0, s.stiffness as Real, s.damping as Real);
                data.set_motor_max_force(
                    axis,
                    if s.max_force.is_finite() {
                        s.max_force as Real
                    } else {
                        Real::MAX
                    },
                );
                slot.motor = true;
            }
            None => {
                data.motor_axes.remove(axis.into());
                slot.motor = false;
            }
        }
        Ok(())
    }

    fn set_position_targets(&mut self, targets: &[f64]) {
        let Some(h) = self.multibody else {
            return;
        };
        let (mb, _) = self
            .world
            .multibody_joints
            .get_mut(h)
            .expect("multibody exists");
        for (s, &t) in self.slots.iter().zip(targets) {
            if !s.motor {
                continue;
            }
            let i = if s.prismatic {
                JointAxis::LinX
            } else {
                JointAxis::AngX
            } as usize;
            let link = mb.link_mut(s.link).expect("link of this multibody");
            link.joint.data.motors[i].target_pos = t as Real;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(inertia: [[f64; 3]; 3], origin: Transform) -> crate::LinkInfo {
        crate::LinkInfo {
            name: "l".into(),
            mass: 0.08,
            inertial_origin: origin,
            inertia,
            visuals: Vec::new(),
            collisions: Vec::new(),
        }
    }

    /// How far the tensor rapier is given is from the link-frame tensor, over the largest moment.
    fn error(l: &crate::LinkInfo) -> f64 {
        let (props, _) = link_mass_properties(l).expect("a link with mass");
        let want = crate::math::rotate_inertia(&l.inertial_origin, &l.inertia);
        crate::math::inertia_difference(&tensor_of(&props), &want)
    }

    /// rapier-urdf's diagonalization is kept where it is right and replaced where it is not:
    /// the Pusher's wrist flex tensor, diagonal or turned a little (so its decomposition runs
    /// in f64), gets sacsim's frame; an ordinary tensor keeps rapier-urdf's. Either way rapier is
    /// given the tensor to f32 precision.
    #[test]
    fn a_wrong_imported_principal_frame_is_replaced() {
        let wrist = [
            [1.338e-6, 0.0, 0.0],
            [0.0, 2.39e-7, 0.0],
            [0.0, 0.0, 1.338e-6],
        ];
        let turned = crate::math::rotate_inertia(
            &Transform::from_xyz_rpy([0.0; 3], [0.01, 0.0, 0.0]),
            &wrist,
        );
        let ordinary = [[0.02, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.001]];
        for (inertia, set) in [(wrist, true), (turned, true), (ordinary, false)] {
            let l = link(inertia, Transform::IDENTITY);
            assert_eq!(
                link_mass_properties(&l).map(|(_, s)| s),
                Some(set),
                "{inertia:?}"
            );
            assert!(error(&l) < 1e-6, "{inertia:?}: {:e}", error(&l));
        }
        // What rapier-urdf alone gives the wrist: its small moment on the wrong axis.
        let imported = as_rapier_urdf_imports(Vector::ZERO, 0.08, &wrist);
        let y = tensor_of(&imported)[1][1];
        assert!(
            (y - 2.39e-7).abs() > 0.5e-6,
            "rapier-urdf now gets it right: {y:e}"
        );
    }
}
