//! sacsim's own engine for a kinematic tree of hinges and sliders: MuJoCo's equations of motion
//! in reduced coordinates, its RK4 and Euler integrators and its soft joint limits, in f64.
//!
//! The state is `q`, `qd` (one entry per movable joint, file order). At a state, the engine
//! computes what MuJoCo computes in `mj_forward` for a model without contacts:
//! - the joint-space mass matrix `M(q)` (composite sums over the links below each pair of
//!   joints) plus each joint's armature on the diagonal;
//! - the bias force `c(q, qd)` (Coriolis, centrifugal and gravity) by recursive Newton-Euler;
//! - the smooth acceleration `a0 = M^-1 (gear u - damping qd - c)` (damping is explicit, as in
//!   MuJoCo's RK4);
//! - every joint limit that is violated as one soft constraint row of MuJoCo's model:
//!   `aref = -b v - k d(r) x`, regularizer `R = (1 - d) / d * invweight0`, force `f >= 0`
//!   minimizing the dual `1/2 f'(A + R) f + f'(J a0 - aref)` (exact for one row, projected
//!   Gauss-Seidel to convergence for several), and `a = a0 + M^-1 J' f`.
//!
//! A step of `dt` is `substeps` classic RK4 steps laid out as MuJoCo's `mj_RungeKutta` does
//! (stage states from the start state, the final update with the weighted stage velocities and
//! accelerations), or, with [`Integrator::Euler`], `substeps` steps of MuJoCo's `mj_Euler`
//! (`a = (M + h D)^-1 (M a)`, damping implicit, then `qd += h a`, `q += h qd`). This engine's own rule: every limit is soft; one the file gives no
//! `<sacsim:soft_limit>` for (naming this engine or none) gets MuJoCo's default parameters.

mod bias;
mod constraints;
mod integrator;
mod kinematics;
mod mass;

use crate::engine::Backend;
use crate::math::*;
use crate::{
    EngineKind, Integrator, JointKind, PositionServo, RobotDescription, SimError, SimParameters,
    SoftLimit, Transform,
};
use mass::{chol_solve, cholesky};

/// MuJoCo's `mjMINVAL`: the least regularizer of a constraint row.
const MIN_REGULARIZER: f64 = 1e-15;

/// One link of the tree, in an order where every parent comes before its children.
#[derive(Debug, Clone)]
struct Body {
    /// Index of the parent body; `None` for the root, which is fixed to the world.
    parent: Option<usize>,
    /// The joint's origin rotation and translation in the parent link's frame.
    origin_rot: M3,
    origin_pos: V3,
    /// The movable joint that moves this link relative to its parent.
    dof: Option<usize>,
    prismatic: bool,
    /// The joint axis (unit), in the joint frame.
    axis: V3,
    mass: f64,
    /// Centre of mass and inertia about it, in the link frame.
    com: V3,
    inertia: M3,
}

/// One movable joint.
#[derive(Debug, Clone)]
struct Dof {
    gear: f64,
    damping: f64,
    armature: f64,
    /// `[lower, upper]`, infinite when unlimited.
    limits: [f64; 2],
    soft: SoftLimit,
    /// `(M^-1)_jj` at `q = 0`: MuJoCo's `dof_invweight0`, which scales a limit's regularizer.
    invweight0: f64,
}

/// Kinematics of every body at one configuration, in world coordinates.
#[derive(Debug, Clone, Default)]
struct Kinematics {
    rot: Vec<M3>,
    pos: Vec<V3>,
    /// World joint axis of each body (zero for the root).
    axis: Vec<V3>,
    com: Vec<V3>,
}

/// Buffers of one evaluation, kept so a step allocates nothing.
#[derive(Debug, Clone, Default)]
struct Work {
    kin: Kinematics,
    omega: Vec<V3>,
    alpha: Vec<V3>,
    acc: Vec<V3>,
    force: Vec<V3>,
    moment: Vec<V3>,
    /// Row-major `n x n`.
    mass: Vec<f64>,
    chol: Vec<f64>,
    tau: Vec<f64>,
    cols_w: Vec<V3>,
    cols_v: Vec<V3>,
    /// Active limit rows: dof, sign of the row (`+1` lower, `-1` upper), and `jar0`.
    rows: Vec<(usize, f64, f64)>,
    row_reg: Vec<f64>,
    row_force: Vec<f64>,
    /// `M^-1 J_r'` per row (n each).
    minv_jt: Vec<f64>,
    limit_rows: Vec<constraints::LimitRow>,
    unit: Vec<f64>,
}

/// The engine: the tree, its joints and its state.
#[derive(Debug, Clone)]
pub(crate) struct Chain {
    bodies: Vec<Body>,
    dofs: Vec<Dof>,
    gravity: V3,
    /// Per body, the dofs on its path from the root (ancestors first).
    path_dofs: Vec<Vec<usize>>,
    /// The body each dof moves.
    dof_body: Vec<usize>,
    /// The body of each link (file order).
    body_of_link: Vec<usize>,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// The timestep, the steps it is taken in and how.
    dt: f64,
    substeps: usize,
    integrator: Integrator,
    /// Kinematics at the current `q`.
    kin: Kinematics,
    work: Work,
    /// Stage states and derivatives of an RK4 step.
    q0: Vec<f64>,
    qd0: Vec<f64>,
    stage_qd: [Vec<f64>; 4],
    stage_qdd: [Vec<f64>; 4],
}

impl Chain {
    /// Builds the tree of a validated description (`joints` give limits, damping, armature,
    /// gear and soft limits; the URDF's `<inertial>` elements give the masses). Refuses, naming
    /// the joint, a tree whose mass matrix at `q = 0` is singular: a joint that moves no mass
    /// and has no armature has no acceleration.
    pub(crate) fn new(description: &RobotDescription, gravity: [f64; 3]) -> Result<Self, SimError> {
        let nl = description.links.len();
        let root = description
            .link_index(&description.root)
            .expect("the root is a link of the description");
        // Joint whose child is each link.
        let mut parent_joint = vec![None; nl];
        for (ji, j) in description.joints.iter().enumerate() {
            let c = description
                .link_index(&j.child)
                .expect("validated: every child is a link");
            parent_joint[c] = Some(ji);
        }
        let mut order = vec![root];
        let mut i = 0;
        while i < order.len() {
            let l = order[i];
            for j in &description.joints {
                if description.link_index(&j.parent) == Some(l) {
                    order.push(description.link_index(&j.child).expect("validated"));
                }
            }
            i += 1;
        }
        let mut body_of_link = vec![usize::MAX; nl];
        for (b, &l) in order.iter().enumerate() {
            body_of_link[l] = b;
        }
        let mut dof_of_joint = vec![None; description.joints.len()];
        let mut dofs = Vec::new();
        for (ji, j) in description.joints.iter().enumerate() {
            if j.kind.is_movable() {
                dof_of_joint[ji] = Some(dofs.len());
                dofs.push(Dof {
                    gear: j.gear,
                    damping: j.damping,
                    armature: j.armature,
                    limits: [j.lower, j.upper],
                    soft: j.soft_limit_on(EngineKind::Chain).unwrap_or_default(),
                    invweight0: 0.0,
                });
            }
        }
        let bodies: Vec<Body> = order
            .iter()
            .map(|&l| {
                let link = &description.links[l];
                let frame = link.inertial_origin;
                let frame_rot = quat_to_matrix(frame.rotation);
                let local: M3 = link.inertia;
                let (parent, origin_rot, origin_pos, dof, prismatic, axis) = match parent_joint[l] {
                    None => (None, IDENTITY, ZERO, None, false, ZERO),
                    Some(ji) => {
                        let j = &description.joints[ji];
                        let p = description.link_index(&j.parent).expect("validated");
                        (
                            Some(body_of_link[p]),
                            quat_to_matrix(j.origin.rotation),
                            j.origin.translation,
                            dof_of_joint[ji],
                            j.kind == JointKind::Prismatic,
                            j.axis,
                        )
                    }
                };
                Body {
                    parent,
                    origin_rot,
                    origin_pos,
                    dof,
                    prismatic,
                    axis,
                    mass: link.mass,
                    com: frame.translation,
                    inertia: congruence(&frame_rot, &local),
                }
            })
            .collect();
        let mut path_dofs: Vec<Vec<usize>> = Vec::with_capacity(bodies.len());
        for b in &bodies {
            let mut path = b.parent.map_or_else(Vec::new, |p| path_dofs[p].clone());
            path.extend(b.dof);
            path_dofs.push(path);
        }
        let n = dofs.len();
        let nb = bodies.len();
        let mut dof_body = vec![0; n];
        for (i, b) in bodies.iter().enumerate() {
            if let Some(d) = b.dof {
                dof_body[d] = i;
            }
        }
        let kin = Kinematics {
            rot: vec![IDENTITY; nb],
            pos: vec![ZERO; nb],
            axis: vec![ZERO; nb],
            com: vec![ZERO; nb],
        };
        let work = Work {
            kin: kin.clone(),
            omega: vec![ZERO; nb],
            alpha: vec![ZERO; nb],
            acc: vec![ZERO; nb],
            force: vec![ZERO; nb],
            moment: vec![ZERO; nb],
            mass: vec![0.0; n * n],
            chol: vec![0.0; n * n],
            tau: vec![0.0; n],
            cols_w: vec![ZERO; n],
            cols_v: vec![ZERO; n],
            rows: Vec::with_capacity(2 * n),
            row_reg: Vec::with_capacity(2 * n),
            row_force: Vec::with_capacity(2 * n),
            minv_jt: Vec::with_capacity(2 * n * n),
            limit_rows: Vec::with_capacity(2 * n),
            unit: vec![0.0; n],
        };
        let zeros = vec![0.0; n];
        let mut chain = Chain {
            bodies,
            dofs,
            gravity,
            path_dofs,
            dof_body,
            body_of_link,
            q: zeros.clone(),
            qd: zeros.clone(),
            dt: SimParameters::default().dt,
            substeps: SimParameters::default().substeps,
            integrator: Integrator::default(),
            kin,
            work,
            q0: zeros.clone(),
            qd0: zeros.clone(),
            stage_qd: std::array::from_fn(|_| zeros.clone()),
            stage_qdd: std::array::from_fn(|_| zeros.clone()),
        };
        // MuJoCo's dof_invweight0: the diagonal of M^-1 at q = 0.
        let mut w = std::mem::take(&mut chain.work);
        chain.kinematics_into(&zeros, &mut w.kin);
        chain.mass_matrix(&mut w);
        cholesky(&mut w.chol, &w.mass, n);
        let largest = (0..n).map(|i| w.mass[i * n + i]).fold(0.0, f64::max);
        // A pivot that is NaN (a negative square) or next to nothing: singular.
        let singular = |p: f64| p.is_nan() || p <= 1e-9 * largest.sqrt();
        if let Some(j) = (0..n).find(|&j| singular(w.chol[j * n + j])) {
            let name = description
                .movable_joints()
                .nth(j)
                .map_or_else(String::new, |m| m.name.clone());
            return Err(SimError::Immovable {
                joint: name,
                engine: EngineKind::Chain,
            });
        }
        for j in 0..n {
            w.unit.iter_mut().for_each(|u| *u = 0.0);
            w.unit[j] = 1.0;
            chol_solve(&w.chol, &mut w.unit, n);
            chain.dofs[j].invweight0 = w.unit[j];
        }
        chain.work = w;
        chain.refresh();
        Ok(chain)
    }

    /// The chain with timestep `dt` taken in `substeps` steps of `integrator`.
    pub(crate) fn with_steps(mut self, dt: f64, substeps: usize, integrator: Integrator) -> Self {
        self.dt = dt;
        self.substeps = substeps;
        self.integrator = integrator;
        self
    }

    /// Recomputes the kinematics of the current `q` (after the state is set).
    fn refresh(&mut self) {
        let mut kin = std::mem::take(&mut self.kin);
        self.kinematics_into(&self.q, &mut kin);
        self.kin = kin;
    }
}

impl Backend for Chain {
    fn dof(&self) -> usize {
        self.dofs.len()
    }

    fn q_into(&self, out: &mut [f64]) {
        out.copy_from_slice(&self.q);
    }

    fn qd_into(&self, out: &mut [f64]) {
        out.copy_from_slice(&self.qd);
    }

    fn set_state(&mut self, q: &[f64], qd: &[f64]) {
        self.q.copy_from_slice(q);
        self.qd.copy_from_slice(qd);
        self.refresh();
    }

    fn step(&mut self, controls: &[f64]) {
        match self.integrator {
            Integrator::Rk4 => self.integrate(controls, self.dt, self.substeps),
            Integrator::Euler => self.integrate_euler(controls, self.dt, self.substeps),
        }
    }

    /// World pose of link `link` (file order) at the current state.
    fn link_pose(&self, link: usize) -> Transform {
        let b = self.body_of_link[link];
        Transform {
            translation: self.kin.pos[b],
            rotation: matrix_to_quat(&self.kin.rot[b]),
        }
    }

    /// World position of `local` in the frame of link `link`.
    fn point_in_world(&self, link: usize, local: [f64; 3]) -> [f64; 3] {
        let b = self.body_of_link[link];
        add(self.kin.pos[b], mat_vec(&self.kin.rot[b], local))
    }

    /// Kinetic energy (links and armature) plus gravitational potential energy, J.
    fn mechanical_energy(&self) -> f64 {
        let n = self.dof();
        let mut w = self.work.clone();
        w.kin.clone_from(&self.kin);
        self.mass_matrix(&mut w);
        let mut kinetic = 0.0;
        for i in 0..n {
            for j in 0..n {
                kinetic += 0.5 * self.qd[i] * w.mass[i * n + j] * self.qd[j];
            }
        }
        let potential: f64 = self
            .bodies
            .iter()
            .zip(&self.kin.com)
            .map(|(b, c)| -b.mass * dot(self.gravity, *c))
            .sum();
        kinetic + potential
    }

    /// The chain engine has torque control only.
    fn set_position_servo(
        &mut self,
        _dof: usize,
        servo: Option<PositionServo>,
    ) -> Result<(), SimError> {
        match servo {
            Some(_) => Err(SimError::NoPositionServos {
                engine: EngineKind::Chain,
            }),
            None => Ok(()),
        }
    }

    /// No joint has a servo, so there is no target to set.
    fn set_position_targets(&mut self, _targets: &[f64]) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reacher() -> Chain {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/urdf/reacher.urdf"
        );
        let d = RobotDescription::from_file(path).unwrap();
        Chain::new(&d, [0.0, 0.0, -9.81]).unwrap()
    }

    #[test]
    fn reacher_mass_matrix_is_the_references() {
        let mut c = reacher();
        for q1 in [-2.9, -1.0, 0.0, 0.3, 2.0] {
            let mut w = std::mem::take(&mut c.work);
            c.kinematics_into(&[0.7, q1], &mut w.kin);
            c.mass_matrix(&mut w);
            let m00 = 1.00070516 + 4.4820055e-4 * q1.cos();
            let m01 = 1.7903937e-4 + 2.2410028e-4 * q1.cos();
            let m11 = 1.00017904;
            for (got, want) in [
                (w.mass[0], m00),
                (w.mass[1], m01),
                (w.mass[2], m01),
                (w.mass[3], m11),
            ] {
                // The URDF gives the inertias to 7 digits, the reference constants to 9.
                assert!((got - want).abs() < 1e-8, "q1 {q1}: {got} vs {want}");
            }
            c.work = w;
        }
    }

    #[test]
    fn bias_is_the_coriolis_force_of_the_mass_matrix() {
        // For a planar two-link arm, c = [-h (2 qd0 qd1 + qd1^2), h qd0^2] with
        // h = -dM01/dq1 ... = 2.2410028e-4 sin q1.
        let mut c = reacher();
        let (q1, qd0, qd1) = (0.9_f64, 3.0, -5.0);
        let mut w = std::mem::take(&mut c.work);
        c.kinematics_into(&[0.2, q1], &mut w.kin);
        c.bias(&[qd0, qd1], &mut w);
        let h = 2.2410028e-4 * q1.sin();
        let want = [-h * (2.0 * qd0 * qd1 + qd1 * qd1), h * qd0 * qd0];
        for k in 0..2 {
            assert!((w.tau[k] - want[k]).abs() < 1e-9, "{:?} vs {want:?}", w.tau);
        }
        c.work = w;
    }

    #[test]
    fn an_undamped_pendulum_keeps_its_energy() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/urdf/pendulum.urdf"
        );
        let mut d = RobotDescription::from_file(path).unwrap();
        for j in &mut d.joints {
            j.damping = 0.0;
        }
        let mut c = Chain::new(&d, [0.0, 0.0, -9.81]).unwrap();
        c.q[0] = 1.0;
        c.refresh();
        let e0 = c.mechanical_energy();
        for _ in 0..500 {
            c.integrate(&[0.0], 0.01, 4);
        }
        let e1 = c.mechanical_energy();
        assert!((e1 - e0).abs() < 1e-6 * e0.abs().max(1.0), "{e0} -> {e1}");
        assert!(c.q[0] != 1.0);
    }

    /// Several limits violated at once (the projected Gauss-Seidel path): the accelerations
    /// satisfy MuJoCo's optimality conditions row by row: `f >= 0`, and `J a - aref + R f = 0`
    /// where `f > 0`, `J a - aref >= 0` where `f = 0`.
    #[test]
    fn several_violated_limits_meet_the_optimality_conditions() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/mixed_arm.urdf");
        let d = RobotDescription::from_file(path).unwrap();
        let c = Chain::new(&d, [0.0, 0.0, -9.81]).unwrap();
        // Shoulder past its upper limit, the slider past its upper, the gripper below its lower.
        let q = [0.2, 1.55, 0.104, -0.0003];
        let qd = [1.0, 0.5, 0.2, -0.01];
        let u = [0.0, 0.3, 0.5, -0.2];
        let mut w = c.work.clone();
        let mut a = vec![0.0; 4];
        c.acceleration(&q, &qd, &u, &mut w, &mut a, true);
        assert_eq!(w.rows.len(), 3, "{:?}", w.rows);
        let mut pushing = 0;
        for (r, &(j, side, _)) in w.rows.iter().enumerate() {
            let dof = &c.dofs[j];
            let dist = if side > 0.0 {
                q[j] - dof.limits[0]
            } else {
                dof.limits[1] - q[j]
            };
            let (_, k, b) = dof.soft.coefficients(-dist);
            let aref = -b * side * qd[j] - k * dist;
            let jar = side * a[j] - aref;
            let f = w.row_force[r];
            assert!(f >= 0.0, "row {r}: force {f}");
            if f > 0.0 {
                pushing += 1;
                let residual = jar + w.row_reg[r] * f;
                assert!(
                    residual.abs() <= 1e-9 * (1.0 + jar.abs()),
                    "row {r}: residual {residual}"
                );
            } else {
                assert!(
                    jar >= -1e-9,
                    "row {r}: inactive row with J a - aref = {jar}"
                );
            }
        }
        assert!(pushing >= 2, "{:?}", w.row_force);
    }

    #[test]
    fn quaternions_round_trip_through_matrices() {
        for q in [
            [0.0, 0.0, 0.0, 1.0],
            [0.5, 0.5, 0.5, 0.5],
            [0.0, 0.0, 1.0, 0.0],
            [0.1, -0.7, 0.2, 0.1],
        ] {
            let n = (q.iter().map(|c| c * c).sum::<f64>()).sqrt();
            let q = q.map(|c| c / n);
            let back = matrix_to_quat(&quat_to_matrix(q));
            let sign = if q[3] < 0.0 { -1.0 } else { 1.0 };
            for k in 0..4 {
                assert!((back[k] - sign * q[k]).abs() < 1e-12, "{q:?} -> {back:?}");
            }
        }
    }
}
