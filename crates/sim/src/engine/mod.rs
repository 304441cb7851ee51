//! The engine contract: every physics backend behind one face ([`Backend`]), chosen once by
//! name ([`EngineKind`]), so that nothing above the backends branches on which one runs.
//!
//! A backend is built from a validated, engine-neutral [`crate::RobotDescription`] and the
//! [`crate::SimParameters`]; it owns the state and the algorithm, and [`crate::Simulation`] in
//! front of it validates every input and keeps time. What is particular to one engine (its
//! integrator, its limit model, whether it has servos) is the backend's own.
//!
//! - [`rapier`]: a rapier multibody (f32, semi-implicit substeps, rapier's limits and joint
//!   motors, sacsim's segmented soft limits on top). The product's engine.
//! - [`chain`]: sacsim's reduced-coordinate engine for contact-free trees of hinges and
//!   sliders (f64, MuJoCo's equations of motion, RK4 and soft limits): the reference.

pub(crate) mod chain;
pub(crate) mod rapier;
pub use rapier::{inertia_import_errors, inertia_set_by_sacsim};

use crate::{
    Contact, ObjectState, PositionServo, SimError, SimParameters, Surroundings, Transform,
};

/// Which engine integrates a [`crate::Simulation`]: named once here, parsed once from options and
/// files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EngineKind {
    /// A rapier multibody: semi-implicit Euler substeps, rapier's hard limits and servos, and
    /// sacsim's segmented soft limits on top (f32); or, on [`Integrator::Euler`], MuJoCo's Euler
    /// step with its soft limits. The default.
    #[default]
    Rapier,
    /// sacsim's own reduced-coordinate engine for kinematic trees (f64): MuJoCo's equations of
    /// motion, its RK4 or Euler integrator ([`Integrator`]) and its soft joint limits (every limit is soft; one without
    /// `<sacsim:soft_limit>` takes MuJoCo's defaults). No position servos. For MuJoCo-exact
    /// dynamics of contact-free, torque-driven trees: fidelity checks and fast training.
    Chain,
}

impl EngineKind {
    /// Every engine, the default first.
    pub const ALL: [EngineKind; 2] = [EngineKind::Rapier, EngineKind::Chain];

    /// Every engine's name, the default first.
    pub const NAMES: &'static [&'static str] = &["rapier", "chain"];

    /// The name used in options and files: `rapier` or `chain`.
    pub fn as_str(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// Parses [`Self::as_str`]'s names.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|e| e.as_str() == name)
    }

    /// The names, for messages: `"rapier" or "chain"`.
    pub fn expected() -> String {
        let quoted: Vec<String> = Self::NAMES.iter().map(|n| format!("\"{n}\"")).collect();
        quoted.join(" or ")
    }

    /// Whether the engine has position servos ([`crate::Simulation::set_position_servo`]).
    pub fn has_position_servos(self) -> bool {
        match self {
            EngineKind::Rapier => true,
            EngineKind::Chain => false,
        }
    }

    /// Whether the engine simulates contacts (collision geometry, objects, scenery).
    pub fn has_contacts(self) -> bool {
        match self {
            EngineKind::Rapier => true,
            EngineKind::Chain => false,
        }
    }

    /// What this engine does with a position limit the robot file gives no soft limit for.
    pub fn undeclared_limit(self) -> &'static str {
        match self {
            EngineKind::Rapier => "a hard limit (rapier's)",
            EngineKind::Chain => "a soft limit at MuJoCo's default solref and solimp",
        }
    }

    /// The substeps a fidelity sweep tries around `default`: rapier's first-order substeps
    /// converge slowly, so its sweep is wide (`default` x 1/3, 2/3, 1, 4/3, 2, 8/3); RK4
    /// converges fast (`default` / 2, `default`, 2 `default`). At least 1, without repeats.
    pub fn fidelity_sweep(self, default: usize) -> Vec<usize> {
        let mut sweep: Vec<usize> = match self {
            EngineKind::Rapier => [1, 2, 3, 4, 6, 8].map(|k| default * k / 3).to_vec(),
            EngineKind::Chain => vec![default / 2, default, default * 2],
        };
        sweep.iter_mut().for_each(|n| *n = (*n).max(1));
        sweep.dedup();
        sweep
    }

    /// Builds this engine's backend for `description` (validated) with `params` (validated).
    pub(crate) fn build(
        self,
        description: &crate::RobotDescription,
        surroundings: &Surroundings,
        params: &SimParameters,
    ) -> Result<Box<dyn Backend>, SimError> {
        if !self.has_contacts() {
            let what = if !surroundings.is_empty() {
                Some("the simulation has objects or scenery")
            } else if description.self_collision {
                Some("the robot file asks for <sacsim:self_collision/>")
            } else {
                None
            };
            if let Some(what) = what {
                return Err(SimError::NoContacts {
                    engine: self,
                    what: what.into(),
                });
            }
        }
        Ok(match self {
            EngineKind::Rapier => Box::new(rapier::RapierBackend::new(
                description,
                surroundings,
                params,
            )?),
            EngineKind::Chain => {
                Box::new(chain::Chain::new(description, params.gravity)?.with_steps(
                    params.dt,
                    params.substeps,
                    params.integrator,
                ))
            }
        })
    }
}

/// How the chain engine integrates a step: MuJoCo's `<option integrator>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Classic RK4 in `substeps` steps, laid out as MuJoCo's `mj_RungeKutta`. The default.
    #[default]
    Rk4,
    /// MuJoCo's `Euler`: semi-implicit (the new velocity moves the position), the joints'
    /// damping integrated implicitly (`M + h D`) as `mj_Euler` does, `substeps` steps of
    /// `dt / substeps`. Gymnasium's Pusher-v5 is recorded with it, at one step of 0.01 s.
    Euler,
}

impl Integrator {
    /// Every integrator, the default first.
    pub const ALL: [Integrator; 2] = [Integrator::Rk4, Integrator::Euler];

    /// Every integrator's name, the default first.
    pub const NAMES: &'static [&'static str] = &["rk4", "euler"];

    /// The name used in options and files: `rk4` or `euler`.
    pub fn as_str(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// Parses [`Self::as_str`]'s names.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|e| e.as_str() == name)
    }
}

impl std::fmt::Display for Integrator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::fmt::Display for EngineKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One physics backend. Inputs arrive checked by [`crate::Simulation`] (lengths of one per DoF,
/// finite values), so a backend only simulates.
pub(crate) trait Backend: Send + Sync {
    /// Number of degrees of freedom (movable joints).
    fn dof(&self) -> usize;
    /// Joint positions into `out` (file order of the movable joints).
    fn q_into(&self, out: &mut [f64]);
    /// Joint velocities into `out`.
    fn qd_into(&self, out: &mut [f64]);
    /// Sets joint positions and velocities and updates every link pose.
    fn set_state(&mut self, q: &[f64], qd: &[f64]);
    /// Advances one timestep with the joint controls held (effort `gear * control`).
    fn step(&mut self, controls: &[f64]);
    /// Forgets whatever the engine carries from one step to the next beyond the state (rapier's
    /// contact pairs and their warm-start impulses), keeping the state, servos and objects.
    fn forget_history(&mut self) {}
    /// What the engine carries from one step to the next beyond the state, as bytes, or `None`
    /// where the state is everything (the chain engine; rapier with nothing that can touch).
    fn history(&self) -> Option<Vec<u8>> {
        None
    }
    /// Puts back what [`Self::history`] returned, state included, so the steps after it are
    /// bit-identical to those that followed it. `Ok(false)`, the backend untouched, for a history
    /// written by a world of another robot, scene or parameters; an error for bytes that do not
    /// decode.
    fn restore_history(&mut self, _bytes: &[u8]) -> Result<bool, SimError> {
        Ok(false)
    }
    /// World pose of link `index` (file order).
    fn link_pose(&self, index: usize) -> Transform;
    /// World position of a point given in the frame of link `index`.
    fn point_in_world(&self, index: usize, local: [f64; 3]) -> [f64; 3] {
        self.link_pose(index).transform_point(local)
    }
    /// Kinetic energy of the links and armature plus gravitational potential energy (J).
    fn mechanical_energy(&self) -> f64;
    /// Puts joint `dof` under position control, or back to torque control with `None`.
    fn set_position_servo(
        &mut self,
        dof: usize,
        servo: Option<PositionServo>,
    ) -> Result<(), SimError>;
    /// Sets the servoed joints' targets (entries of other joints are ignored).
    fn set_position_targets(&mut self, targets: &[f64]);
    /// The state of free object `index` (checked against the surroundings). An engine without
    /// contacts has no objects, so this is never asked of it.
    fn object_state(&self, _index: usize) -> ObjectState {
        ObjectState {
            pose: Transform::IDENTITY,
            linvel: [0.0; 3],
            angvel: [0.0; 3],
        }
    }
    /// Sets the state of free object `index`.
    fn set_object_state(&mut self, _index: usize, _state: &ObjectState) {}
    /// The contact points of the last step.
    fn contacts(&self) -> Vec<Contact> {
        Vec::new()
    }
}

#[cfg(test)]
mod tests {
    use super::EngineKind;

    /// `as_str` indexes `NAMES` by the enum's order: every engine's name parses back to it.
    #[test]
    fn every_engine_name_round_trips() {
        assert_eq!(EngineKind::NAMES.len(), EngineKind::ALL.len());
        for e in EngineKind::ALL {
            assert_eq!(EngineKind::parse(e.as_str()), Some(e));
        }
        assert_eq!(EngineKind::default(), EngineKind::ALL[0]);
        assert_eq!(EngineKind::parse("mujoco"), None);
    }

    /// The Reacher's sweeps (6 rapier substeps, 2 RK4 steps) are those `bench fidelity` has
    /// always swept.
    #[test]
    fn fidelity_sweeps_span_the_default() {
        assert_eq!(
            EngineKind::Rapier.fidelity_sweep(6),
            vec![2, 4, 6, 8, 12, 16]
        );
        assert_eq!(EngineKind::Chain.fidelity_sweep(2), vec![1, 2, 4]);
        assert_eq!(EngineKind::Chain.fidelity_sweep(1), vec![1, 2]);
        assert_eq!(EngineKind::Rapier.fidelity_sweep(1), vec![1, 2]);
    }
}
