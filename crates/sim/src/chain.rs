//! sacsim's own engine for a kinematic tree of hinges and sliders: MuJoCo's equations of motion
//! in reduced coordinates, its RK4 integrator and its soft joint limits, in f64.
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
//! accelerations). A limit without `<sacsim:soft_limit>` gets MuJoCo's default parameters.

use crate::{JointKind, RobotDescription, SoftLimit, Transform};

type V3 = [f64; 3];
/// Row-major 3x3.
type M3 = [[f64; 3]; 3];

const ZERO: V3 = [0.0; 3];
const IDENTITY: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
/// MuJoCo's `mjMINVAL`: the least regularizer of a constraint row.
const MIN_REGULARIZER: f64 = 1e-15;

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn mat_vec(m: &M3, v: V3) -> V3 {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

/// `m' v`.
fn mat_t_vec(m: &M3, v: V3) -> V3 {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

fn mat_mul(a: &M3, b: &M3) -> M3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, o) in row.iter_mut().enumerate() {
            *o = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    out
}

/// `a b a'`.
fn congruence(a: &M3, b: &M3) -> M3 {
    let ab = mat_mul(a, b);
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, o) in row.iter_mut().enumerate() {
            *o = ab[i][0] * a[j][0] + ab[i][1] * a[j][1] + ab[i][2] * a[j][2];
        }
    }
    out
}

fn quat_to_matrix(q: [f64; 4]) -> M3 {
    let [x, y, z, w] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// A rotation matrix's unit quaternion `[x, y, z, w]` (Shepperd's method, `w >= 0`).
fn matrix_to_quat(m: &M3) -> [f64; 4] {
    let trace = m[0][0] + m[1][1] + m[2][2];
    let q = if trace > 0.0 {
        let s = 2.0 * (trace + 1.0).sqrt();
        [
            (m[2][1] - m[1][2]) / s,
            (m[0][2] - m[2][0]) / s,
            (m[1][0] - m[0][1]) / s,
            0.25 * s,
        ]
    } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
        let s = 2.0 * (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt();
        [
            0.25 * s,
            (m[0][1] + m[1][0]) / s,
            (m[0][2] + m[2][0]) / s,
            (m[2][1] - m[1][2]) / s,
        ]
    } else if m[1][1] > m[2][2] {
        let s = 2.0 * (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt();
        [
            (m[0][1] + m[1][0]) / s,
            0.25 * s,
            (m[1][2] + m[2][1]) / s,
            (m[0][2] - m[2][0]) / s,
        ]
    } else {
        let s = 2.0 * (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt();
        [
            (m[0][2] + m[2][0]) / s,
            (m[1][2] + m[2][1]) / s,
            0.25 * s,
            (m[1][0] - m[0][1]) / s,
        ]
    };
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let sign = if q[3] < 0.0 { -1.0 } else { 1.0 };
    q.map(|c| sign * c / n)
}

/// The rotation by `angle` about the unit `axis` (Rodrigues).
fn axis_angle(axis: V3, angle: f64) -> M3 {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let [x, y, z] = axis;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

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
    pub(crate) q: Vec<f64>,
    pub(crate) qd: Vec<f64>,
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
    pub(crate) fn new(
        description: &RobotDescription,
        gravity: [f64; 3],
    ) -> Result<Self, (String, String)> {
        let urdf = &description.urdf;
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
                    soft: j.soft_limit.unwrap_or_default(),
                    invweight0: 0.0,
                });
            }
        }
        let bodies: Vec<Body> = order
            .iter()
            .map(|&l| {
                let inertial = &urdf.links[l].inertial;
                let frame = Transform::from_xyz_rpy(inertial.origin.xyz.0, inertial.origin.rpy.0);
                let frame_rot = quat_to_matrix(frame.rotation);
                let it = &inertial.inertia;
                let local: M3 = [
                    [it.ixx, it.ixy, it.ixz],
                    [it.ixy, it.iyy, it.iyz],
                    [it.ixz, it.iyz, it.izz],
                ];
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
                    mass: inertial.mass.value,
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
            return Err((
                format!("joint name=\"{name}\""),
                "moves no mass and has no armature, so the chain engine cannot accelerate it (give the links below it an <inertial>, or the joint a <sacsim:armature>)".into(),
            ));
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

    /// Number of degrees of freedom.
    pub(crate) fn dof(&self) -> usize {
        self.dofs.len()
    }

    /// Recomputes the kinematics of the current `q` (after the state is set).
    pub(crate) fn refresh(&mut self) {
        let mut kin = std::mem::take(&mut self.kin);
        self.kinematics_into(&self.q, &mut kin);
        self.kin = kin;
    }

    /// World pose of link `link` (file order) at the current state.
    pub(crate) fn link_pose(&self, link: usize) -> Transform {
        let b = self.body_of_link[link];
        Transform {
            translation: self.kin.pos[b],
            rotation: matrix_to_quat(&self.kin.rot[b]),
        }
    }

    /// World position of `local` in the frame of link `link`.
    pub(crate) fn point_in_world(&self, link: usize, local: [f64; 3]) -> [f64; 3] {
        let b = self.body_of_link[link];
        add(self.kin.pos[b], mat_vec(&self.kin.rot[b], local))
    }

    /// Kinetic energy (links and armature) plus gravitational potential energy, J.
    pub(crate) fn mechanical_energy(&self) -> f64 {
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

    fn kinematics_into(&self, q: &[f64], kin: &mut Kinematics) {
        for (i, b) in self.bodies.iter().enumerate() {
            let (rot, pos, axis) = match b.parent {
                None => (IDENTITY, ZERO, ZERO),
                Some(p) => {
                    let joint_rot = if b.origin_rot == IDENTITY {
                        kin.rot[p]
                    } else {
                        mat_mul(&kin.rot[p], &b.origin_rot)
                    };
                    let anchor = add(kin.pos[p], mat_vec(&kin.rot[p], b.origin_pos));
                    let axis = mat_vec(&joint_rot, b.axis);
                    match b.dof {
                        None => (joint_rot, anchor, axis),
                        Some(d) if b.prismatic => (joint_rot, add(anchor, scale(axis, q[d])), axis),
                        Some(d) => (mat_mul(&joint_rot, &axis_angle(b.axis, q[d])), anchor, axis),
                    }
                }
            };
            kin.com[i] = add(pos, mat_vec(&rot, b.com));
            kin.rot[i] = rot;
            kin.pos[i] = pos;
            kin.axis[i] = axis;
        }
    }

    /// `w.mass = M(q) + diag(armature)` for the kinematics in `w.kin`.
    fn mass_matrix(&self, w: &mut Work) {
        let n = self.dof();
        w.mass.iter_mut().for_each(|m| *m = 0.0);
        for (k, b) in self.bodies.iter().enumerate() {
            let path = &self.path_dofs[k];
            if b.mass == 0.0 && b.inertia == [[0.0; 3]; 3] {
                continue;
            }
            let c = w.kin.com[k];
            for (slot, &d) in path.iter().enumerate() {
                let bi = self.dof_body[d];
                let jb = &self.bodies[bi];
                let a = w.kin.axis[bi];
                if jb.prismatic {
                    w.cols_w[slot] = ZERO;
                    w.cols_v[slot] = a;
                } else {
                    w.cols_w[slot] = a;
                    w.cols_v[slot] = cross(a, sub(c, w.kin.pos[bi]));
                }
            }
            // Angular columns in the link frame, where the inertia is constant.
            let rot = &w.kin.rot[k];
            for col in w.cols_w[..path.len()].iter_mut() {
                *col = mat_t_vec(rot, *col);
            }
            for (si, &i) in path.iter().enumerate() {
                let iw = mat_vec(&b.inertia, w.cols_w[si]);
                for (sj, &j) in path.iter().enumerate().take(si + 1) {
                    let m = b.mass * dot(w.cols_v[si], w.cols_v[sj]) + dot(iw, w.cols_w[sj]);
                    w.mass[i * n + j] += m;
                    if i != j {
                        w.mass[j * n + i] += m;
                    }
                }
            }
        }
        for (i, d) in self.dofs.iter().enumerate() {
            w.mass[i * n + i] += d.armature;
        }
    }

    /// `w.tau = c(q, qd)`: bias forces by recursive Newton-Euler with zero joint accelerations,
    /// for the kinematics in `w.kin`.
    fn bias(&self, qd: &[f64], w: &mut Work) {
        let g = self.gravity;
        for (i, b) in self.bodies.iter().enumerate() {
            let Some(p) = b.parent else {
                w.omega[i] = ZERO;
                w.alpha[i] = ZERO;
                // The world accelerates at -g, so every link feels gravity.
                w.acc[i] = scale(g, -1.0);
                continue;
            };
            let (op, ap, accp) = (w.omega[p], w.alpha[p], w.acc[p]);
            let r = sub(w.kin.pos[i], w.kin.pos[p]);
            let mut acc = add(add(accp, cross(ap, r)), cross(op, cross(op, r)));
            let (mut omega, mut alpha) = (op, ap);
            if let Some(d) = b.dof {
                let s = scale(w.kin.axis[i], qd[d]);
                if b.prismatic {
                    acc = add(acc, scale(cross(op, s), 2.0));
                } else {
                    omega = add(op, s);
                    alpha = add(ap, cross(op, s));
                }
            }
            w.omega[i] = omega;
            w.alpha[i] = alpha;
            w.acc[i] = acc;
        }
        for (i, b) in self.bodies.iter().enumerate() {
            let rc = sub(w.kin.com[i], w.kin.pos[i]);
            let (omega, alpha) = (w.omega[i], w.alpha[i]);
            let acc_c = add(
                add(w.acc[i], cross(alpha, rc)),
                cross(omega, cross(omega, rc)),
            );
            let f = scale(acc_c, b.mass);
            // I alpha + omega x I omega, in the link frame, then back to the world.
            let rot = &w.kin.rot[i];
            let (omega_l, alpha_l) = (mat_t_vec(rot, omega), mat_t_vec(rot, alpha));
            let n = mat_vec(
                rot,
                add(
                    mat_vec(&b.inertia, alpha_l),
                    cross(omega_l, mat_vec(&b.inertia, omega_l)),
                ),
            );
            w.force[i] = f;
            w.moment[i] = add(n, cross(rc, f));
        }
        for i in (0..self.bodies.len()).rev() {
            let b = &self.bodies[i];
            if let Some(d) = b.dof {
                w.tau[d] = if b.prismatic {
                    dot(w.kin.axis[i], w.force[i])
                } else {
                    dot(w.kin.axis[i], w.moment[i])
                };
            }
            if let Some(p) = b.parent {
                let r = sub(w.kin.pos[i], w.kin.pos[p]);
                let (f, m) = (w.force[i], w.moment[i]);
                w.force[p] = add(w.force[p], f);
                w.moment[p] = add(add(w.moment[p], m), cross(r, f));
            }
        }
    }

    /// Joint accelerations at `(q, qd)` with controls `u` into `qdd`: MuJoCo's forward dynamics
    /// with its soft joint limits.
    /// `w.kin` must hold the kinematics of `q` unless `fresh`.
    fn acceleration(
        &self,
        q: &[f64],
        qd: &[f64],
        u: &[f64],
        w: &mut Work,
        qdd: &mut [f64],
        fresh: bool,
    ) {
        let n = self.dof();
        if fresh {
            self.kinematics_into(q, &mut w.kin);
        }
        self.mass_matrix(w);
        self.bias(qd, w);
        for (i, d) in self.dofs.iter().enumerate() {
            qdd[i] = d.gear * u[i] - d.damping * qd[i] - w.tau[i];
        }
        cholesky(&mut w.chol, &w.mass, n);
        chol_solve(&w.chol, qdd, n);
        // Violated limits: one row each.
        w.rows.clear();
        w.row_reg.clear();
        for (j, d) in self.dofs.iter().enumerate() {
            for (side, dist) in [(1.0, q[j] - d.limits[0]), (-1.0, d.limits[1] - q[j])] {
                if dist >= 0.0 {
                    continue;
                }
                let (imp, k, b) = d.soft.coefficients(-dist);
                let aref = -b * side * qd[j] - k * dist;
                w.rows.push((j, side, side * qdd[j] - aref));
                w.row_reg
                    .push(((1.0 - imp) / imp * d.invweight0).max(MIN_REGULARIZER));
            }
        }
        if w.rows.is_empty() {
            return;
        }
        let nr = w.rows.len();
        w.minv_jt.clear();
        w.minv_jt.resize(nr * n, 0.0);
        for (r, &(j, side, _)) in w.rows.iter().enumerate() {
            let col = &mut w.minv_jt[r * n..(r + 1) * n];
            col[j] = side;
            chol_solve(&w.chol, col, n);
        }
        // A_rs = J_r M^-1 J_s' = side_r (M^-1 J_s')_{j_r}.
        let a = |w: &Work, r: usize, s: usize| {
            let (j, side, _) = w.rows[r];
            side * w.minv_jt[s * n + j]
        };
        w.row_force.clear();
        w.row_force.resize(nr, 0.0);
        if nr == 1 {
            let diag = a(w, 0, 0) + w.row_reg[0];
            w.row_force[0] = (-w.rows[0].2 / diag).max(0.0);
        } else {
            // Projected Gauss-Seidel on the dual until it stops moving.
            for _ in 0..500 {
                let mut change: f64 = 0.0;
                for r in 0..nr {
                    let mut res = w.rows[r].2;
                    for s in 0..nr {
                        res += a(w, r, s) * w.row_force[s];
                    }
                    res += w.row_reg[r] * w.row_force[r];
                    let diag = a(w, r, r) + w.row_reg[r];
                    let f = (w.row_force[r] - res / diag).max(0.0);
                    change = change.max((f - w.row_force[r]).abs());
                    w.row_force[r] = f;
                }
                if change <= 1e-15 * w.row_force.iter().fold(1.0_f64, |m, f| m.max(f.abs())) {
                    break;
                }
            }
        }
        for r in 0..nr {
            let f = w.row_force[r];
            for (x, m) in qdd.iter_mut().zip(&w.minv_jt[r * n..(r + 1) * n]) {
                *x += m * f;
            }
        }
    }

    /// Advances `substeps` RK4 steps of `dt / substeps` with controls `u` held.
    pub(crate) fn step(&mut self, u: &[f64], dt: f64, substeps: usize) {
        let h = dt / substeps as f64;
        let n = self.dof();
        let mut w = std::mem::take(&mut self.work);
        let mut stage_qd = std::mem::take(&mut self.stage_qd);
        let mut stage_qdd = std::mem::take(&mut self.stage_qdd);
        // MuJoCo's RK4 tableau: each stage starts from the step's start state.
        const A: [f64; 3] = [0.5, 0.5, 1.0];
        const B: [f64; 4] = [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0];
        for _ in 0..substeps {
            self.q0.copy_from_slice(&self.q);
            self.qd0.copy_from_slice(&self.qd);
            stage_qd[0].copy_from_slice(&self.qd);
            // The start state's kinematics are the current ones.
            w.kin.clone_from(&self.kin);
            self.acceleration(&self.q0, &self.qd0, u, &mut w, &mut stage_qdd[0], false);
            for i in 1..4 {
                // Only A[i][i-1] is non-zero.
                let c = A[i - 1];
                for k in 0..n {
                    self.q[k] = self.q0[k] + stage_qd[i - 1][k] * c * h;
                    stage_qd[i][k] = self.qd0[k] + stage_qdd[i - 1][k] * c * h;
                }
                let rest = &mut stage_qdd[i..];
                self.acceleration(&self.q, &stage_qd[i], u, &mut w, &mut rest[0], true);
            }
            for k in 0..n {
                let mut v = 0.0;
                let mut a = 0.0;
                for s in 0..4 {
                    v += stage_qd[s][k] * B[s];
                    a += stage_qdd[s][k] * B[s];
                }
                self.qd[k] = self.qd0[k] + a * h;
                self.q[k] = self.q0[k] + v * h;
            }
            // The new state's kinematics, for link poses and the next first stage.
            self.kinematics_into(&self.q, &mut w.kin);
            std::mem::swap(&mut self.kin, &mut w.kin);
        }
        self.work = w;
        self.stage_qd = stage_qd;
        self.stage_qdd = stage_qdd;
    }
}

/// Lower Cholesky factor of the SPD row-major `n x n` matrix `a` into `l`.
fn cholesky(l: &mut [f64], a: &[f64], n: usize) {
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = if i == j { s.sqrt() } else { s / l[j * n + j] };
        }
    }
}

/// Solves `L L' x = b` in place.
fn chol_solve(l: &[f64], b: &mut [f64], n: usize) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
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
            c.step(&[0.0], 0.01, 4);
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
