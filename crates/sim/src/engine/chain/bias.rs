//! The chain engine's bias forces: Coriolis, centrifugal and gravity by recursive Newton-Euler
//! (MuJoCo's `mj_rne` with zero joint accelerations).

use super::{Chain, Work};
use crate::math::*;

impl Chain {
    /// `w.tau = c(q, qd)`: bias forces by recursive Newton-Euler with zero joint accelerations,
    /// for the kinematics in `w.kin`.
    pub(super) fn bias(&self, qd: &[f64], w: &mut Work) {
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
}
