//! A URDF arm as the body of a task: its simulation, actuated joints, end effector and control.

use sacsim_sim::{JointKind, PositionServo, RobotDescription, SimParameters, Simulation};

use crate::EnvError;

/// How actions drive the actuated joints.
#[derive(Debug, Clone, PartialEq)]
pub enum ArmControl {
    /// `control_i = scale_i * clip(a_i, -1, 1)`, applied as the joint effort `gear_i * control_i`
    /// (the simulation's convention). A scale of `effort_limit / gear` makes the action the
    /// fraction of the joint's effort limit.
    Torque {
        /// Per actuated joint.
        scale: Vec<f64>,
    },
    /// `target_i = low_i + (clip(a_i, -1, 1) + 1) / 2 * (high_i - low_i)`, tracked by the joint's
    /// implicit PD servo. `[low_i, high_i]` is the joint's range, or the narrower one `ranges`
    /// gives (as ManiSkill's joint-position controllers take a `lower` and `upper`).
    Position {
        /// Per actuated joint.
        servos: Vec<PositionServo>,
        /// Per actuated joint, the target range the action maps onto (`None`: the joint limits).
        ranges: Option<Vec<[f64; 2]>>,
    },
}

/// The link index of the end effector, or the error naming the links there are.
pub(crate) fn end_effector_index(
    description: &RobotDescription,
    name: &str,
    err: &dyn Fn(&str, String) -> EnvError,
) -> Result<usize, EnvError> {
    description.link_index(name).ok_or_else(|| {
        err(
            "end_effector",
            format!(
                "no link '{name}' in {} (links: {})",
                description.path.display(),
                description
                    .links
                    .iter()
                    .map(|l| l.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    })
}

/// The DoF indices of the actuated joints named `joints` (`None`: every movable joint), or the
/// error naming the bad one: unknown, fixed, listed twice; no movable joint at all.
pub(crate) fn actuated_joints(
    description: &RobotDescription,
    joints: Option<&[String]>,
    err: &dyn Fn(&str, String) -> EnvError,
) -> Result<Vec<usize>, EnvError> {
    let movable: Vec<&sacsim_sim::JointInfo> = description.movable_joints().collect();
    if movable.is_empty() {
        return Err(err(
            "urdf",
            format!(
                "{} has no movable joint: expected at least one degree of freedom",
                description.path.display()
            ),
        ));
    }
    let Some(names) = joints else {
        return Ok((0..movable.len()).collect());
    };
    if names.is_empty() {
        return Err(err(
            "joints",
            "is empty: expected at least one joint".into(),
        ));
    }
    let mut out = Vec::new();
    for n in names {
        let Some(i) = movable.iter().position(|j| &j.name == n) else {
            let fixed = description.joints.iter().any(|j| &j.name == n);
            return Err(err(
                "joints",
                if fixed {
                    format!("joint '{n}' is fixed: expected a movable joint")
                } else {
                    format!(
                        "no movable joint '{n}' in {} (movable joints: {})",
                        description.path.display(),
                        movable
                            .iter()
                            .map(|j| j.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                },
            ));
        };
        if out.contains(&i) {
            return Err(err("joints", format!("joint '{n}' is listed twice")));
        }
        out.push(i);
    }
    Ok(out)
}

/// An arm from a URDF with an end effector and actuated joints.
#[derive(Debug)]
pub struct Arm {
    sim: Simulation,
    /// DoF index of each actuated joint.
    actuated: Vec<usize>,
    ee_link: usize,
    ee_offset: [f64; 3],
    control: ArmControl,
    /// The range the action maps onto, per actuated joint (position control).
    ranges: Vec<[f64; 2]>,
    /// Per DoF: the simulation's input of this step (efforts or targets).
    input: Vec<f64>,
    zeros: Vec<f64>,
    /// Joint positions and velocities, read after every change.
    pub(crate) q: Vec<f64>,
    pub(crate) qd: Vec<f64>,
}

/// Checks one position-control target range `[min, max]` against its joint's `limits`: inside
/// them, min below max. The error names the spec key at fault (`target_min` or `target_max`).
pub(crate) fn check_target_range(
    joint: &str,
    limits: [f64; 2],
    [min, max]: [f64; 2],
) -> Result<(), (&'static str, String)> {
    let [lo, hi] = limits;
    if !(min >= lo && min < max) {
        return Err((
            "target_min",
            format!(
                "joint '{joint}' at {min}: expected a value in its limits [{lo}, {hi}] and below target_max {max}"
            ),
        ));
    }
    if max > hi {
        return Err((
            "target_max",
            format!("joint '{joint}' at {max}: expected a value in its limits [{lo}, {hi}]"),
        ));
    }
    Ok(())
}

impl Arm {
    /// Builds the arm. `joints`: the actuated joints by name (`None`: every movable joint in file
    /// order). `err(key, message)` makes the error of a bad key.
    pub fn new(
        description: RobotDescription,
        params: SimParameters,
        end_effector: &str,
        ee_offset: [f64; 3],
        joints: Option<&[String]>,
        control: ArmControl,
        err: &dyn Fn(&str, String) -> EnvError,
    ) -> Result<Self, EnvError> {
        Self::with_surroundings(
            description,
            sacsim_sim::Surroundings::default(),
            params,
            end_effector,
            ee_offset,
            joints,
            control,
            err,
        )
    }

    /// [`Arm::new`] among objects and scenery it can touch (on rapier).
    #[allow(clippy::too_many_arguments)]
    pub fn with_surroundings(
        description: RobotDescription,
        surroundings: sacsim_sim::Surroundings,
        params: SimParameters,
        end_effector: &str,
        ee_offset: [f64; 3],
        joints: Option<&[String]>,
        control: ArmControl,
        err: &dyn Fn(&str, String) -> EnvError,
    ) -> Result<Self, EnvError> {
        let ee_link = end_effector_index(&description, end_effector, err)?;
        let actuated = actuated_joints(&description, joints, err)?;
        let movable: Vec<&sacsim_sim::JointInfo> = description.movable_joints().collect();
        let mut ranges: Vec<[f64; 2]> = actuated
            .iter()
            .map(|&i| [movable[i].lower, movable[i].upper])
            .collect();
        match &control {
            ArmControl::Torque { scale } if scale.len() != actuated.len() => {
                return Err(err(
                    "control",
                    format!("{} scales for {} joints", scale.len(), actuated.len()),
                ));
            }
            ArmControl::Position {
                servos,
                ranges: narrower,
            } => {
                if servos.len() != actuated.len() {
                    return Err(err(
                        "control",
                        format!("{} servos for {} joints", servos.len(), actuated.len()),
                    ));
                }
                for (&i, r) in actuated.iter().zip(&ranges) {
                    if !(r[0].is_finite() && r[1].is_finite()) {
                        return Err(err(
                            "control",
                            format!(
                                "joint '{}' ({}) has no position limits: position control maps the action onto the joint's range (add <limit lower upper>, or use control = \"torque\")",
                                movable[i].name,
                                movable[i].kind.as_str()
                            ),
                        ));
                    }
                }
                if let Some(narrower) = narrower {
                    if narrower.len() != actuated.len() {
                        return Err(err(
                            "target_min",
                            format!(
                                "{} target ranges for {} joints",
                                narrower.len(),
                                actuated.len()
                            ),
                        ));
                    }
                    for ((&i, r), n) in actuated.iter().zip(&mut ranges).zip(narrower) {
                        check_target_range(&movable[i].name, *r, *n)
                            .map_err(|(key, message)| err(key, message))?;
                        *r = *n;
                    }
                }
            }
            _ => {}
        }
        let path = description.path.clone();
        let mut sim = Simulation::with_surroundings(description, surroundings, params)
            .map_err(|e| err("urdf", format!("{}: {e}", path.display())))?;
        if let ArmControl::Position { servos, .. } = &control {
            for (&i, s) in actuated.iter().zip(servos) {
                sim.set_position_servo(i, Some(*s))
                    .map_err(|e| err("stiffness", e.to_string()))?;
            }
        }
        let dof = sim.dof();
        Ok(Arm {
            sim,
            actuated,
            ee_link,
            ee_offset,
            control,
            ranges,
            input: vec![0.0; dof],
            zeros: vec![0.0; dof],
            q: vec![0.0; dof],
            qd: vec![0.0; dof],
        })
    }

    /// The simulation.
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// The simulation, to move objects (the arm's own state goes through [`Arm::set_state`]).
    pub(crate) fn simulation_mut(&mut self) -> &mut Simulation {
        &mut self.sim
    }

    /// Whether every joint position and velocity is finite.
    pub fn state_is_finite(&self) -> bool {
        self.q.iter().chain(&self.qd).all(|v| v.is_finite())
    }

    /// Per movable joint, the range its control can put it in: the joint's limits, narrowed to
    /// the target range of an actuated joint under position control.
    pub fn commanded_limits(&self) -> Vec<[f64; 2]> {
        let mut limits = self.joint_limits();
        if let ArmControl::Position { .. } = self.control {
            for (&i, r) in self.actuated.iter().zip(&self.ranges) {
                limits[i] = *r;
            }
        }
        limits
    }

    /// Names of the actuated joints, in action order.
    pub fn actuated_names(&self) -> Vec<String> {
        let movable: Vec<&sacsim_sim::JointInfo> =
            self.sim.description().movable_joints().collect();
        self.actuated
            .iter()
            .map(|&i| movable[i].name.clone())
            .collect()
    }

    /// Number of actuated joints (the action's dimension).
    pub fn num_actuated(&self) -> usize {
        self.actuated.len()
    }

    /// Degrees of freedom of the whole arm.
    pub fn dof(&self) -> usize {
        self.q.len()
    }

    /// Kinds of the movable joints, in `q` order.
    pub fn joint_kinds(&self) -> Vec<JointKind> {
        self.sim
            .description()
            .movable_joints()
            .map(|j| j.kind)
            .collect()
    }

    /// Names of the movable joints, in `q` order.
    pub fn joint_names(&self) -> Vec<String> {
        self.sim
            .description()
            .movable_joints()
            .map(|j| j.name.clone())
            .collect()
    }

    /// `[lower, upper]` of every movable joint, in `q` order (infinite when unlimited).
    pub fn joint_limits(&self) -> Vec<[f64; 2]> {
        self.sim
            .description()
            .movable_joints()
            .map(|j| [j.lower, j.upper])
            .collect()
    }

    /// The end effector's world position.
    pub fn end_effector(&self) -> [f64; 3] {
        self.sim.point_in_world(self.ee_link, self.ee_offset)
    }

    /// Sets the joint state (one value per DoF).
    pub fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<(), EnvError> {
        self.sim
            .set_state(q, qd)
            .map_err(|e| EnvError::BadState(e.to_string()))?;
        self.read_state();
        Ok(())
    }

    /// Continues from a snapshot ([`Simulation::resume`]): `put_state` sets its state, and its
    /// engine history is put back if it agrees with that state, else forgotten. `true` when the
    /// history was put back (the steps then continue bit for bit).
    pub fn resume(
        &mut self,
        history: Option<&sacsim_sim::EngineHistory>,
        put_state: impl Fn(&mut Simulation) -> Result<(), sacsim_sim::SimError>,
    ) -> Result<bool, sacsim_sim::SimError> {
        let resumed = self.sim.resume(history, put_state);
        self.read_state();
        resumed
    }

    fn read_state(&mut self) {
        self.sim.q_into(&mut self.q);
        self.sim.qd_into(&mut self.qd);
    }

    /// Applies `action` (one value per actuated joint, clipped to `[-1, 1]`) for `repeat`
    /// physics steps. An error is the physics refusing an input (it names what and where).
    pub fn act(&mut self, action: &[f64], repeat: usize) -> Result<(), EnvError> {
        let refused = |e: sacsim_sim::SimError| EnvError::BadState(e.to_string());
        match &self.control {
            ArmControl::Torque { scale } => {
                for ((&i, &a), &s) in self.actuated.iter().zip(action).zip(scale) {
                    let c = a.clamp(-1.0, 1.0);
                    self.input[i] = if s == 1.0 { c } else { s * c };
                }
                for _ in 0..repeat {
                    self.sim.step(&self.input).map_err(refused)?;
                }
            }
            ArmControl::Position { .. } => {
                for ((&i, &a), r) in self.actuated.iter().zip(action).zip(&self.ranges) {
                    let c = a.clamp(-1.0, 1.0);
                    self.input[i] = r[0] + (c + 1.0) * 0.5 * (r[1] - r[0]);
                }
                self.sim
                    .set_position_targets(&self.input)
                    .map_err(refused)?;
                for _ in 0..repeat {
                    // No effort besides the servos'.
                    self.sim.step(&self.zeros).map_err(refused)?;
                }
            }
        }
        self.read_state();
        Ok(())
    }
}
