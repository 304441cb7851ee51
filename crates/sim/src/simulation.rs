//! The simulation façade: one robot on one engine, with every input validated and the time kept
//! here; the physics is the backend's ([`crate::engine`]).

use std::path::Path;

use crate::engine::Backend;
use crate::{
    Contact, EngineKind, Integrator, ObjectInfo, ObjectState, RobotDescription, SimError,
    Surroundings, Transform, UrdfError,
};

/// The former name of [`EngineKind`].
pub type Engine = EngineKind;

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
    /// The engine. Default [`EngineKind::Rapier`].
    pub engine: EngineKind,
    /// The integrator (MuJoCo's `<option integrator>`). Default [`Integrator::Rk4`]: on the
    /// chain engine RK4, on rapier rapier's own semi-implicit substeps (its Coriolis term
    /// implicit, its limits hard). [`Integrator::Euler`] is MuJoCo's `mj_Euler` on both: on
    /// rapier, `substeps` steps of `dt / substeps`, each with the joints' limits MuJoCo's soft
    /// rows (the chain engine's parameters: the file's `<sacsim:soft_limit>` for it, or
    /// MuJoCo's defaults), solved with any soft contacts, and rapier's implicit Coriolis term
    /// undone, so the multibody takes MuJoCo's `(M + h D)^-1` step. It computes the step from
    /// the chain engine's model of the robot, so a robot that engine refuses, or a position
    /// servo, is refused.
    pub integrator: Integrator,
}

impl Default for SimParameters {
    fn default() -> Self {
        SimParameters {
            dt: 0.01,
            substeps: 4,
            gravity: [0.0, 0.0, -9.81],
            engine: EngineKind::Rapier,
            integrator: Integrator::Rk4,
        }
    }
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

/// A robot from a URDF file on one engine ([`SimParameters::engine`]), with a fixed base.
///
/// Joint torques are applied for exactly the step they are given to; state can be set directly.
/// Every call is checked here (one value per DoF, finite numbers) before the backend sees it.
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
    surroundings: Surroundings,
    params: SimParameters,
    backend: Box<dyn Backend>,
    dof: usize,
    time: f64,
}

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

    /// Builds the simulation of a validated description on `params.engine`, at `q = 0`,
    /// `qd = 0`, `time = 0`. Refused, naming the file, if the parameters are out of range or
    /// the engine cannot simulate the robot.
    pub fn new(description: RobotDescription, params: SimParameters) -> Result<Self, UrdfError> {
        Self::with_surroundings(description, Surroundings::default(), params)
    }

    /// [`Self::new`], with free objects and static scenery around the robot for its collision
    /// geometry to touch (rapier only: an engine without contacts refuses them, naming itself).
    /// Objects start at their poses, at rest.
    pub fn with_surroundings(
        description: RobotDescription,
        surroundings: Surroundings,
        params: SimParameters,
    ) -> Result<Self, UrdfError> {
        let refuse = |source: SimError| UrdfError::Simulation {
            path: description.path.clone(),
            source,
        };
        if !(params.dt.is_finite() && params.dt > 0.0) {
            return Err(refuse(SimError::BadParameter {
                field: "dt",
                value: params.dt,
                expected: "a positive number of seconds",
            }));
        }
        if params.substeps == 0 {
            return Err(refuse(SimError::BadParameter {
                field: "substeps",
                value: 0.0,
                expected: "at least 1",
            }));
        }
        surroundings.validate().map_err(refuse)?;
        surroundings.validate_robot(&description).map_err(refuse)?;
        let mut backend = params
            .engine
            .build(&description, &surroundings, &params)
            .map_err(refuse)?;
        // The robot starts at its joints' reference coordinates (MuJoCo's `qpos0`; all 0 for a
        // URDF without `<sacsim:reference>`), at rest.
        let reference: Vec<f64> = description.movable_joints().map(|j| j.reference).collect();
        if reference.iter().any(|r| *r != 0.0) {
            backend.set_state(&reference, &vec![0.0; reference.len()]);
        }
        Ok(Simulation {
            dof: backend.dof(),
            description,
            surroundings,
            params,
            backend,
            time: 0.0,
        })
    }

    /// The robot description this simulation was built from.
    pub fn description(&self) -> &RobotDescription {
        &self.description
    }

    /// The timestep, substeps, gravity and engine.
    pub fn params(&self) -> SimParameters {
        self.params
    }

    /// Number of degrees of freedom.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Simulated time since construction or the last [`Self::set_time`] (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Sets the simulated time (used by resets).
    pub fn set_time(&mut self, t: f64) {
        self.time = t;
    }

    /// Joint positions in the order of the file's movable joints (rad or m).
    pub fn q(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.dof];
        self.backend.q_into(&mut out);
        out
    }

    /// Writes joint positions into `out` (length [`Self::dof`]).
    pub fn q_into(&self, out: &mut [f64]) {
        self.backend.q_into(out);
    }

    /// Joint velocities (rad/s or m/s).
    pub fn qd(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.dof];
        self.backend.qd_into(&mut out);
        out
    }

    /// Writes joint velocities into `out` (length [`Self::dof`]).
    pub fn qd_into(&self, out: &mut [f64]) {
        self.backend.qd_into(out);
    }

    fn check(&self, what: &'static str, values: &[f64]) -> Result<(), SimError> {
        if values.len() != self.dof {
            return Err(SimError::WrongLength {
                what,
                expected: self.dof,
                got: values.len(),
            });
        }
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SimError::NotFinite { what, index, value });
        }
        Ok(())
    }

    /// Sets joint positions and velocities directly and updates every link pose.
    pub fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<(), SimError> {
        self.check("q", q)?;
        self.check("qd", qd)?;
        self.backend.set_state(q, qd);
        Ok(())
    }

    /// Forgets the engine's history beyond the state: on rapier, the contact pairs and the
    /// warm-start impulses a step hands to the next (the world is rebuilt around the current
    /// joint state, servos and objects). What follows then depends only on the state, so an
    /// episode started this way is the same whatever came before it. Nothing changes for a
    /// robot that can touch nothing.
    pub fn forget_history(&mut self) {
        self.backend.forget_history();
    }

    /// What the engine carries from one step to the next beyond the state ([`Self::q`],
    /// [`Self::qd`], servo targets and objects): on rapier with collision geometry, its whole
    /// world (contact pairs and their warm-start impulses, the broad-phase tree, the islands).
    /// `None` where the state is everything: the chain engine, and rapier when nothing can
    /// touch. A snapshot that keeps it and [`Self::restore_history`] continue bit for bit.
    pub fn history(&self) -> Option<crate::EngineHistory> {
        self.backend.history().map(crate::EngineHistory::from_bytes)
    }

    /// Puts back a [`Self::history`], the state it was taken in included, so the steps after it
    /// are bit-identical to those that followed it. `Ok(false)`, nothing changed, for a history
    /// taken from a simulation of another robot, scene or parameters (the caller then sets the
    /// state, and what follows depends on the state alone); [`SimError::BadHistory`] for bytes
    /// that do not decode.
    pub fn restore_history(&mut self, history: &crate::EngineHistory) -> Result<bool, SimError> {
        self.backend.restore_history(&history.bytes)
    }

    /// Continues from a snapshot so that what follows depends on the snapshot alone, whatever
    /// this simulation did before: `put_state` sets the snapshot's state, then `history` is put
    /// back if it was taken in that very state (joint and object states agree bit for bit), and
    /// the steps continue bit for bit (`Ok(true)`). Otherwise (no history, one of another robot
    /// or scene, or a state a caller edited after taking it) the state alone stays, with the
    /// history forgotten ([`Self::forget_history`]): `Ok(false)`. [`SimError::BadHistory`] for
    /// bytes that do not decode, and any error of `put_state`, leave the state put so far.
    pub fn resume(
        &mut self,
        history: Option<&crate::EngineHistory>,
        put_state: impl Fn(&mut Self) -> Result<(), SimError>,
    ) -> Result<bool, SimError> {
        put_state(self)?;
        if let Some(history) = history {
            let put = self.state_bits();
            if self.restore_history(history)? {
                if self.state_bits() == put {
                    return Ok(true);
                }
                put_state(self)?;
            }
        }
        self.forget_history();
        Ok(false)
    }

    /// Every joint and object state number, as bits.
    fn state_bits(&self) -> Vec<u64> {
        let objects = (0..self.surroundings.objects.len()).map(|i| self.backend.object_state(i));
        let mut bits: Vec<u64> = self
            .q()
            .iter()
            .chain(&self.qd())
            .map(|v| v.to_bits())
            .collect();
        for o in objects {
            let numbers = o.pose.translation.iter().chain(&o.pose.rotation);
            bits.extend(
                numbers
                    .chain(&o.linvel)
                    .chain(&o.angvel)
                    .map(|v| v.to_bits()),
            );
        }
        bits
    }

    /// The free objects around the robot, in the order [`Self::object_state`] numbers them.
    pub fn objects(&self) -> &[ObjectInfo] {
        &self.surroundings.objects
    }

    /// The surroundings this simulation was built with.
    pub fn surroundings(&self) -> &Surroundings {
        &self.surroundings
    }

    /// The pose and velocities of free object `index`.
    pub fn object_state(&self, index: usize) -> Result<ObjectState, SimError> {
        self.check_object(index)?;
        Ok(self.backend.object_state(index))
    }

    /// Sets the pose (its quaternion normalized, unless it is unit to f32 precision already) and
    /// velocities of free object `index`.
    pub fn set_object_state(&mut self, index: usize, state: &ObjectState) -> Result<(), SimError> {
        self.check_object(index)?;
        let values = state
            .pose
            .translation
            .iter()
            .chain(&state.pose.rotation)
            .chain(&state.linvel)
            .chain(&state.angvel);
        for (i, &v) in values.enumerate() {
            if !v.is_finite() {
                return Err(SimError::NotFinite {
                    what: "object state (position, quaternion, linear and angular velocity)",
                    index: i,
                    value: v,
                });
            }
        }
        let q = state.pose.rotation;
        let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm < 1e-9 {
            return Err(SimError::BadShape {
                what: format!("object '{}'", self.surroundings.objects[index].name),
                message: "its quaternion is zero: expected a rotation [x, y, z, w]".into(),
            });
        }
        let mut s = *state;
        // One read back from the engine is unit to its f32 precision: kept as it is, so a saved
        // state restores bit for bit.
        if (norm * norm - 1.0).abs() > 1e-6 {
            s.pose.rotation = q.map(|x| x / norm);
        }
        self.backend.set_object_state(index, &s);
        Ok(())
    }

    /// The contact points of the last step (empty when nothing touches): rapier's contact
    /// manifolds after it, or, with MuJoCo's soft contacts ([`crate::ContactModel::MuJoCo`]),
    /// every pair within the margin at its start, as MuJoCo's `data.contact` after `mj_step`
    /// (after a state is set, that state's, as `mj_forward` would list them).
    pub fn contacts(&self) -> Vec<Contact> {
        self.backend.contacts()
    }

    fn check_object(&self, index: usize) -> Result<(), SimError> {
        if index >= self.surroundings.objects.len() {
            return Err(SimError::UnknownObject {
                index,
                count: self.surroundings.objects.len(),
            });
        }
        Ok(())
    }

    /// Advances one timestep with joint controls `controls` (one per DoF): the generalized force
    /// on joint i is `gear_i * controls[i]` during this step only.
    pub fn step(&mut self, controls: &[f64]) -> Result<(), SimError> {
        self.check("controls", controls)?;
        self.backend.step(controls);
        self.time += self.params.dt;
        Ok(())
    }

    /// Puts joint `dof` under position control with `servo` (its target starts at 0; set it
    /// with [`Self::set_position_targets`]), or back to pure torque control with `None`.
    /// Refused on an engine without servos ([`EngineKind::has_position_servos`]).
    pub fn set_position_servo(
        &mut self,
        dof: usize,
        servo: Option<PositionServo>,
    ) -> Result<(), SimError> {
        if dof >= self.dof {
            return Err(SimError::WrongLength {
                what: "servo joint index",
                expected: self.dof,
                got: dof + 1,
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
        self.backend.set_position_servo(dof, servo)
    }

    /// Sets the position targets of the servoed joints (one value per DoF; entries of joints
    /// without a servo are ignored). Targets hold until changed.
    pub fn set_position_targets(&mut self, targets: &[f64]) -> Result<(), SimError> {
        self.check("position targets", targets)?;
        self.backend.set_position_targets(targets);
        Ok(())
    }

    /// World pose of link `index` (file order).
    pub fn link_pose(&self, index: usize) -> Transform {
        self.backend.link_pose(index)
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
        self.backend.point_in_world(index, local)
    }

    /// Mechanical energy (J): kinetic energy of every link and every joint's armature, plus the
    /// gravitational potential energy of every link.
    pub fn mechanical_energy(&self) -> f64 {
        self.backend.mechanical_energy()
    }
}
