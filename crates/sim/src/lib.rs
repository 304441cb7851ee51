//! Articulated robots from URDF on one engine contract: rapier (the default) or sacsim's own
//! chain engine.
//!
//! `sacsim-sim` loads a URDF file into a [`RobotDescription`] (validated and engine-neutral: one
//! tree, finite numbers, known joint types, every physical parameter read from the file) and
//! simulates it in reduced coordinates with a fixed base ([`Simulation`], a façade that checks
//! every input and keeps time) on the backend of one engine ([`EngineKind`], the contract in
//! [`engine`]): a rapier multibody, or the chain engine, which computes MuJoCo's equations of
//! motion, RK4 integrator and soft limits in f64 (no position servos). It knows nothing of
//! reinforcement learning.
//!
//! Units and frames are decided here once: SI units (m, kg, s, N, N m), radians, Z-up as URDF is
//! authored, gravity along -z. Joint coordinates `q`/`qd` follow the file's order of its movable
//! joints.
//!
//! Physical parameters come from the URDF only:
//! - damping: the standard `<dynamics damping>` (0 when absent; rapier's own default of 0.1 per
//!   DoF is overridden);
//! - limits: the standard `<limit lower upper>`, hard on rapier (its multibody limit), soft with
//!   MuJoCo's default parameters on the chain engine; the extension
//!   element `<sacsim:soft_limit solref=".." solimp=".."/>` inside the `<joint>` makes it a
//!   MuJoCo-style soft limit with MuJoCo's own parameters ([`SoftLimit`]), on every engine, or
//!   on one engine with `engine="rapier"` (parameters calibrated to that engine's integrator;
//!   [`JointInfo::soft_limit_on`]);
//! - substeps: `<sacsim:substeps engine="rapier" value="6"/>` directly inside `<robot>` says how
//!   finely an engine must integrate this robot ([`RobotDescription::substeps_on`]), for a task
//!   that sets none of its own;
//! - gear: a `<transmission>`'s `<mechanicalReduction>` (1 when absent): joint effort =
//!   `gear * control`;
//! - armature (reflected rotor inertia, added to the joint-space mass matrix): the extension
//!   element `<sacsim:armature value="..."/>` directly inside a `<joint>` (0 when absent;
//!   declare `xmlns:sacsim="urn:sacsim"` on `<robot>`).
//!
//! The design choice that matters most: torques are applied for exactly the step they are
//! given to (rapier's user forces persist, so they are cleared before every step), and episodes
//! are reset by setting joint state on a world that is built once and warmed up by one step,
//! so that every step of every episode is computed the same way.
//!
//! Contacts (rapier only): a link's URDF `<collision>` primitives (box, cylinder, capsule,
//! sphere; friction from `<sacsim:friction value>` inside the `<link>`, else MuJoCo's 1) touch
//! the free objects and static scenery of [`Surroundings`]
//! ([`Simulation::with_surroundings`]); links of one robot touch each other only when the file
//! asks (`<sacsim:self_collision/>` directly inside `<robot>`), and links joined by a joint
//! never do. A simulation with empty surroundings and no self-collision builds no collider at
//! all. Mesh collision geometry is kept only as a path for rendering (with a warning).
#![warn(missing_docs)]

mod description;
pub mod engine;
mod error;
mod history;
mod math;
mod mesh;
mod mjcf;
mod simulation;
mod surroundings;

pub use description::{
    Geometry, JointInfo, JointKind, LinkInfo, MAX_MAGNITUDE, MIN_GEAR, RobotDescription,
    RobotFormat, SoftLimit, Transform, Visual, leaves_package, resolve_resource,
};
pub use engine::{EngineKind, Integrator};
pub use error::{SimError, UrdfError};
pub use history::{EngineHistory, fnv1a64};
pub use mjcf::is_mjcf;
pub use simulation::{Engine, PositionServo, SimParameters, Simulation};
pub use surroundings::{
    BodyRef, Collision, Contact, ContactModel, DEFAULT_FRICTION, ObjectInfo, ObjectState, Shape,
    SoftContacts, StaticInfo, Surroundings,
};
