//! A URDF robot as one rapier multibody: torques, state, link poses.

use std::path::Path;

use crate::SoftLimit;
use crate::chain::Chain;

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use crate::{JointKind, RobotDescription, SimError, Transform, UrdfError};

/// Which engine integrates a [`Simulation`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Engine {
    /// A rapier multibody: semi-implicit Euler substeps, rapier's hard limits and servos, and
    /// sacsim's segmented soft limits on top (f32).
    #[default]
    Rapier,
    /// sacsim's own reduced-coordinate engine for kinematic trees (f64): MuJoCo's equations of
    /// motion, its RK4 integrator and its soft joint limits (every limit is soft; one without
    /// `<sacsim:soft_limit>` takes MuJoCo's defaults). No position servos.
    Chain,
}

impl Engine {
    /// The name used in options and files: `rapier` or `chain`.
    pub fn as_str(self) -> &'static str {
        match self {
            Engine::Rapier => "rapier",
            Engine::Chain => "chain",
        }
    }

    /// Parses [`Self::as_str`]'s names.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "rapier" => Some(Engine::Rapier),
            "chain" => Some(Engine::Chain),
            _ => None,
        }
    }
}

/// Timestep, substeps, gravity and engine of a [`Simulation`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimParameters {
    /// Physics timestep in seconds. Default 0.01.
    pub dt: f64,
    /// Substeps per timestep. Rapier: solver substeps (`num_solver_iterations`); the multibody is
    /// integrated once per substep, so the integration error halves with each doubling. Chain:
    /// RK4 steps of `dt / substeps` each. Default 4.
    pub substeps: usize,
    /// Gravity in m/s^2, Z-up. Default `[0, 0, -9.81]`.
    pub gravity: [f64; 3],
    /// The engine. Default [`Engine::Rapier`].
    pub engine: Engine,
}

impl Default for SimParameters {
    fn default() -> Self {
        SimParameters {
            dt: 0.01,
            substeps: 4,
            gravity: [0.0, 0.0, -9.81],
            engine: Engine::Rapier,
        }
    }
}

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

/// Gains of a joint's position servo: rapier's implicit, force-based PD joint motor, the
/// generalized force `stiffness (target - q) - damping qd` capped at `max_force`, solved with the
/// joint's constraints at every substep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionServo {
    /// N m/rad (or N/m).
    pub stiffness: f64,
    /// N m s/rad (or N s/m).
    pub damping: f64,
    /// Force cap (N m or N); `f64::INFINITY` for none.
    pub max_force: f64,
}

/// What a soft limit does during one segment of a step: the one-sided spring's stiffness and
/// rest position, the joint damping, and the factor on the joint's effort.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SoftLimitStep {
    stiffness: f64,
    rest: f64,
    damping: f64,
    effort_scale: f64,
}

/// The soft limit's contribution at joint position `q`, velocity `v` and effort `effort`
/// ([`SoftLimit`]), or `None` when it exerts no force. In violation coordinates (`x >= 0` the
/// depth past the limit, `u` its rate), MuJoCo's limit force is `F = d I (a0 + b u + k x)` with
/// `a0 = (effort - c v) / I` the unconstrained acceleration into the limit; a limit only pushes,
/// so it is off while that is not positive. While on, `a1 = (1 - d) a0 + d (-b u - k x)`: with
/// effective inertia `I` and the joint's damping `c`, an implicit spring of stiffness `d k I`
/// toward the limit, damping `(1 - d) c + d b I`, and the effort scaled by `1 - d`.
fn soft_limit_step(
    soft: &SoftLimit,
    inertia: f64,
    c: f64,
    limits: [f64; 2],
    q: f64,
    v: f64,
    effort: f64,
) -> Option<SoftLimitStep> {
    let (x, rest, side) = if q > limits[1] {
        (q - limits[1], limits[1], 1.0)
    } else if q < limits[0] {
        (limits[0] - q, limits[0], -1.0)
    } else {
        return None;
    };
    let (d, k, b) = soft.coefficients(x);
    let u = side * v;
    let a0 = side * (effort - c * v) / inertia;
    if a0 + b * u + k * x <= 0.0 {
        return None;
    }
    Some(SoftLimitStep {
        stiffness: d * k * inertia,
        rest,
        damping: (1.0 - d) * c + d * b * inertia,
        effort_scale: 1.0 - d,
    })
}

/// When a soft limit's force `F = d I (a0 + b u + k x)` of a joint past `rest` changes sign,
/// extrapolating `x` and `u` from the current acceleration (with the limit on if `F > 0`, off
/// otherwise): `F(t) = F(0) + (b a + k u) t`.
fn force_sign_change(
    soft: &SoftLimit,
    inertia: f64,
    c: f64,
    rest: f64,
    q: f64,
    v: f64,
    effort: f64,
) -> Option<f64> {
    let side = if q > rest { 1.0 } else { -1.0 };
    let (x, u) = ((q - rest) * side, v * side);
    let (d, k, b) = soft.coefficients(x);
    let a0 = side * (effort - c * v) / inertia;
    let f0 = a0 + b * u + k * x;
    let a = if f0 > 0.0 {
        (1.0 - d) * a0 + d * (-b * u - k * x)
    } else {
        a0
    };
    let t = -f0 / (b * a + k * u);
    (t.is_finite() && t > 0.0).then_some(t)
}

/// A robot from a URDF file, simulated as one rapier multibody with a fixed base.
///
/// Joint torques are applied for exactly the step they are given to; state can be set directly.
///
/// ```
/// use sacsim_sim::{Simulation, SimParameters};
/// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/urdf/pendulum.urdf");
/// let mut sim = Simulation::from_file(path, SimParameters::default()).unwrap();
/// sim.set_state(&[0.1], &[0.0]).unwrap();
/// sim.step(&[0.0]).unwrap();
/// assert!(sim.q()[0] < 0.1); // gravity pulls it back towards hanging straight down
/// ```
pub struct Simulation {
    description: RobotDescription,
    params: SimParameters,
    world: PhysicsWorld,
    multibody: Option<MultibodyJointHandle>,
    slots: Vec<DofSlot>,
    link_bodies: Vec<RigidBodyHandle>,
    displacement: Vec<Real>,
    time: f64,
    /// Per joint, this segment's factor on its effort (below 1 while a soft limit is on).
    effort_scale: Vec<Real>,
    /// Whether any joint has a soft limit (then steps run in segments).
    has_soft_limits: bool,
    /// The chain engine, when it is the one in use (then `world` is empty).
    chain: Option<Box<Chain>>,
}

/// At most this many segments per step (each crossing of a soft limit starts one).
const MAX_SEGMENTS: usize = 4;

impl std::fmt::Debug for Simulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulation")
            .field("robot", &self.description.name)
            .field("params", &self.params)
            .field("time", &self.time)
            .finish()
    }
}

impl Simulation {
    /// Loads a URDF file and builds its simulation.
    pub fn from_file(path: impl AsRef<Path>, params: SimParameters) -> Result<Self, UrdfError> {
        let description = RobotDescription::from_file(path)?;
        Self::new(description, params)
    }

    /// Builds the simulation of a validated description.
    ///
    /// The world takes one warm-up step (rapier's first step scales torques) and is then put back
    /// to `q = 0`, `qd = 0`, `time = 0`.
    pub fn new(description: RobotDescription, params: SimParameters) -> Result<Self, UrdfError> {
        let bad = |field: &'static str, value: f64, expected: &'static str| UrdfError::Invalid {
            path: description.path.clone(),
            element: "simulation parameters".into(),
            message: SimError::BadParameter {
                field,
                value,
                expected,
            }
            .to_string(),
        };
        if !(params.dt.is_finite() && params.dt > 0.0) {
            return Err(bad("dt", params.dt, "a positive number of seconds"));
        }
        if params.substeps == 0 {
            return Err(bad("substeps", 0.0, "at least 1"));
        }
        if params.engine == Engine::Chain {
            let chain =
                Chain::new(&description, params.gravity).map_err(|(element, message)| {
                    UrdfError::Invalid {
                        path: description.path.clone(),
                        element,
                        message,
                    }
                })?;
            let dof = chain.dof();
            return Ok(Simulation {
                description,
                params,
                world: PhysicsWorld::new(),
                multibody: None,
                slots: Vec::new(),
                link_bodies: Vec::new(),
                displacement: vec![0.0; dof],
                effort_scale: vec![1.0; dof],
                has_soft_limits: false,
                time: 0.0,
                chain: Some(Box::new(chain)),
            });
        }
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
        world.integration_parameters.dt = params.dt as Real;
        world.integration_parameters.num_solver_iterations = params.substeps;
        let handles = robot.insert_using_multibody_joints(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let link_bodies: Vec<RigidBodyHandle> = handles.links.iter().map(|l| l.body).collect();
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
                    soft: joint.soft_limit.map(|s| (s, 0.0)),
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
            if slots.iter().any(|s| s.soft.is_some()) {
                // A soft limit replaces rapier's hard one, and needs the joint's effective
                // inertia 1 / (M^-1)_jj: read from the factored mass matrix of one step taken
                // without damping, at the file's zero configuration.
                for s in slots.iter().filter(|s| s.soft.is_some()) {
                    let axes = if s.prismatic {
                        JointAxesMask::LIN_X
                    } else {
                        JointAxesMask::ANG_X
                    };
                    let link = mb.link_mut(s.link).expect("link of this multibody");
                    link.joint.data.limit_axes.remove(axes);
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
        let mut sim = Simulation {
            description,
            params,
            world,
            multibody,
            slots,
            link_bodies,
            displacement: vec![0.0; dof],
            effort_scale: vec![1.0; dof],
            has_soft_limits,
            time: 0.0,
            chain: None,
        };
        let zeros = vec![0.0; dof];
        sim.step(&zeros).expect("zero controls are valid");
        sim.set_state(&zeros, &zeros).expect("zero state is valid");
        sim.time = 0.0;
        Ok(sim)
    }

    /// The robot description this simulation was built from.
    pub fn description(&self) -> &RobotDescription {
        &self.description
    }

    /// The timestep, substeps and gravity.
    pub fn params(&self) -> SimParameters {
        self.params
    }

    /// Number of degrees of freedom.
    pub fn dof(&self) -> usize {
        // One displacement per DoF on both engines (the rapier path's scratch, sized for any).
        self.displacement.len()
    }

    /// Simulated time since construction or the last [`Self::set_time`] (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Sets the simulated time (used by resets).
    pub fn set_time(&mut self, t: f64) {
        self.time = t;
    }

    fn multibody(&self) -> Option<&Multibody> {
        self.multibody
            .and_then(|h| self.world.multibody_joints.get(h))
            .map(|(mb, _)| mb)
    }

    /// Joint positions in the order of the file's movable joints (rad or m).
    pub fn q(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.dof()];
        self.q_into(&mut out);
        out
    }

    /// Writes joint positions into `out` (length [`Self::dof`]).
    pub fn q_into(&self, out: &mut [f64]) {
        if let Some(c) = &self.chain {
            out.copy_from_slice(&c.q);
            return;
        }
        if let Some(mb) = self.multibody() {
            for (o, s) in out.iter_mut().zip(&self.slots) {
                *o = mb
                    .link(s.link)
                    .map_or(0.0, |l| l.joint.coords()[s.coord] as f64);
            }
        }
    }

    /// Joint velocities (rad/s or m/s).
    pub fn qd(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.dof()];
        self.qd_into(&mut out);
        out
    }

    /// Writes joint velocities into `out` (length [`Self::dof`]).
    pub fn qd_into(&self, out: &mut [f64]) {
        if let Some(c) = &self.chain {
            out.copy_from_slice(&c.qd);
            return;
        }
        if let Some(mb) = self.multibody() {
            let v = mb.generalized_velocity();
            for (o, s) in out.iter_mut().zip(&self.slots) {
                *o = v[s.assembly] as f64;
            }
        }
    }

    /// Whether every joint velocity is finite (read in place, without a buffer).
    fn velocities_are_finite(&self) -> bool {
        self.multibody().is_none_or(|mb| {
            let v = mb.generalized_velocity();
            self.slots.iter().all(|s| v[s.assembly].is_finite())
        })
    }

    fn check(&self, what: &'static str, values: &[f64]) -> Result<(), SimError> {
        if values.len() != self.dof() {
            return Err(SimError::WrongLength {
                what,
                expected: self.dof(),
                got: values.len(),
            });
        }
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SimError::NotFinite { what, index, value });
        }
        Ok(())
    }

    /// Replaces a rapier world whose state went non-finite (NaN cannot be displaced back, and
    /// rapier keeps such bodies asleep) with a new one built from the same description and
    /// parameters, keeping every joint's motor (servo gains and targets) and the time.
    fn rebuild_world(&mut self) {
        let Ok(mut fresh) = Simulation::new(self.description.clone(), self.params) else {
            // The same description and parameters built this simulation: not reachable.
            return;
        };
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
        fresh.time = self.time;
        *self = fresh;
    }

    /// Sets joint positions and velocities directly and updates every link pose.
    pub fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<(), SimError> {
        self.check("q", q)?;
        self.check("qd", qd)?;
        if let Some(c) = &mut self.chain {
            c.q.copy_from_slice(q);
            c.qd.copy_from_slice(qd);
            c.refresh();
            return Ok(());
        }
        let mut current = self.q();
        if !(current.iter().all(|v| v.is_finite()) && self.velocities_are_finite()) {
            self.rebuild_world();
            current = self.q();
        }
        let Some(h) = self.multibody else {
            return Ok(());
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
        Ok(())
    }

    /// Advances one timestep with joint controls `controls` (one per DoF): the generalized force
    /// on joint i is `gear_i * controls[i]` during this step only.
    pub fn step(&mut self, controls: &[f64]) -> Result<(), SimError> {
        self.check("controls", controls)?;
        if let Some(c) = &mut self.chain {
            c.step(controls, self.params.dt, self.params.substeps);
        } else if self.has_soft_limits {
            self.step_with_soft_limits(controls);
        } else {
            self.apply_efforts(controls);
            self.world.step();
        }
        self.time += self.params.dt;
        Ok(())
    }

    /// One step in segments: a segment ends where a soft-limited joint is predicted (from its
    /// velocity) to enter or leave its limit, so each limit's spring is switched on and off
    /// where the joint crosses, not only at step boundaries. Segments keep substeps no longer
    /// than the step's; a step that crosses nothing is one segment, as without soft limits.
    fn step_with_soft_limits(&mut self, controls: &[f64]) {
        let (dt, substeps) = (self.params.dt, self.params.substeps.max(1));
        let h = dt / substeps as f64;
        let mut left = dt;
        for segment in 0..MAX_SEGMENTS {
            let cross = self.update_soft_limits(controls, left);
            self.apply_efforts(controls);
            let seg = match cross {
                // Just past the crossing, so the next segment sees the joint on the far side.
                Some(t) if segment + 1 < MAX_SEGMENTS && t + 1e-9 < left - 0.25 * h => {
                    (t + 1e-9).max(0.25 * h)
                }
                _ => left,
            };
            // Substeps no longer than h; a whole step keeps exactly `substeps` (seg / h can come
            // out a hair above the integer, e.g. 1/60 s in 7).
            let n = ((seg / h - 1e-9).ceil() as usize).max(1);
            self.world.integration_parameters.dt = seg as Real;
            self.world.integration_parameters.num_solver_iterations = n;
            self.world.step();
            left -= seg;
            if left <= 1e-12 {
                break;
            }
        }
        self.world.integration_parameters.dt = dt as Real;
        self.world.integration_parameters.num_solver_iterations = substeps;
    }

    /// Sets every soft limit's spring, damping and effort scale for its joint's current
    /// position and returns the earliest time within `horizon` at which a soft-limited joint,
    /// moving at its current velocity, would enter or leave its limit.
    fn update_soft_limits(&mut self, controls: &[f64], horizon: f64) -> Option<f64> {
        let h = self.multibody?;
        let (mb, _) = self
            .world
            .multibody_joints
            .get_mut(h)
            .expect("multibody exists");
        let mut earliest: Option<f64> = None;
        for (i, s) in self.slots.iter().enumerate() {
            self.effort_scale[i] = 1.0;
            let Some((soft, inertia)) = &s.soft else {
                continue;
            };
            let q = mb
                .link(s.link)
                .map_or(0.0, |l| l.joint.coords()[s.coord] as f64);
            let v = mb.generalized_velocity()[s.assembly] as f64;
            let effort = s.gear as f64 * controls[i];
            let step = soft_limit_step(soft, *inertia, s.damping as f64, s.limits, q, v, effort);
            // When would the joint cross a limit at this velocity?
            let cross = |limit: f64| {
                let t = (limit - q) / v;
                (t.is_finite() && t > 0.0 && t < horizon).then_some(t)
            };
            let inside = q >= s.limits[0] && q <= s.limits[1];
            let t = if inside {
                // Entering either limit.
                [s.limits[0], s.limits[1]]
                    .into_iter()
                    .filter_map(cross)
                    .reduce(f64::min)
            } else {
                // Leaving the limit it is past, or the limit force changing sign.
                let rest = if q > s.limits[1] {
                    s.limits[1]
                } else {
                    s.limits[0]
                };
                let leave = cross(rest);
                let flip = force_sign_change(soft, *inertia, s.damping as f64, rest, q, v, effort)
                    .filter(|t| *t < horizon);
                match (leave, flip) {
                    (Some(a), Some(b)) => Some(a.min(b)),
                    (a, b) => a.or(b),
                }
            };
            if let Some(t) = t {
                earliest = Some(earliest.map_or(t, |e: f64| e.min(t)));
            }
            let link = mb.link_mut(s.link).expect("link of this multibody");
            match step {
                Some(st) => {
                    link.joint
                        .set_spring(s.coord, st.stiffness as Real, st.rest as Real);
                    mb.damping_mut()[s.assembly] = st.damping as Real;
                    self.effort_scale[i] = st.effort_scale as Real;
                }
                None => {
                    link.joint.set_spring(s.coord, 0.0, 0.0);
                    mb.damping_mut()[s.assembly] = s.damping;
                }
            }
        }
        earliest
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
        let Some(h) = self.multibody else {
            return;
        };
        let (mb, _) = self
            .world
            .multibody_joints
            .get(h)
            .expect("multibody exists");
        for (i, (s, &u)) in self.slots.iter().zip(controls).enumerate() {
            if u == 0.0 {
                continue;
            }
            let effort = s.gear * u as Real * self.effort_scale[i];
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

    /// Puts joint `dof` under position control with `servo` (its target starts at 0; set it
    /// with [`Self::set_position_targets`]), or back to pure torque control with `None`.
    pub fn set_position_servo(
        &mut self,
        dof: usize,
        servo: Option<PositionServo>,
    ) -> Result<(), SimError> {
        if dof >= self.dof() {
            return Err(SimError::WrongLength {
                what: "servo joint index",
                expected: self.dof(),
                got: dof + 1,
            });
        }
        if self.chain.is_some() && servo.is_some() {
            return Err(SimError::BadParameter {
                field: "position servo",
                value: dof as f64,
                expected: "torque control: the chain engine has no position servos (use engine = \"rapier\")",
            });
        }
        if let Some(s) = servo
            && !(s.stiffness >= 0.0
                && s.damping >= 0.0
                && s.max_force > 0.0
                && s.stiffness.is_finite()
                && s.damping.is_finite()
                && !s.max_force.is_nan())
        {
            return Err(SimError::BadParameter {
                field: "position servo",
                value: s.stiffness,
                expected: "finite stiffness and damping >= 0 and a max force > 0",
            });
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

    /// Sets the position targets of the servoed joints (one value per DoF; entries of joints
    /// without a servo are ignored). Targets hold until changed.
    pub fn set_position_targets(&mut self, targets: &[f64]) -> Result<(), SimError> {
        self.check("position targets", targets)?;
        let Some(h) = self.multibody else {
            return Ok(());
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
        Ok(())
    }

    /// World pose of link `index` (file order).
    pub fn link_pose(&self, index: usize) -> Transform {
        if let Some(c) = &self.chain {
            return c.link_pose(index);
        }
        let p = self.world.bodies[self.link_bodies[index]].position();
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

    /// World pose of the link named `name`.
    pub fn link_pose_by_name(&self, name: &str) -> Result<Transform, SimError> {
        let i = self
            .description
            .link_index(name)
            .ok_or_else(|| SimError::UnknownName {
                robot: self.description.name.clone(),
                kind: "link",
                name: name.to_string(),
            })?;
        Ok(self.link_pose(i))
    }

    /// World position of a point given in the frame of link `index`.
    pub fn point_in_world(&self, index: usize, local: [f64; 3]) -> [f64; 3] {
        if let Some(c) = &self.chain {
            return c.point_in_world(index, local);
        }
        self.link_pose(index).transform_point(local)
    }

    /// Mechanical energy (J): kinetic energy of every link and every joint's armature, plus the
    /// gravitational potential energy of every link.
    pub fn mechanical_energy(&self) -> f64 {
        if let Some(c) = &self.chain {
            return c.mechanical_energy();
        }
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
}
