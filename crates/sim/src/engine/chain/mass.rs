//! The chain engine's joint-space mass matrix (composite sums over the links below each pair of
//! joints, plus armature: MuJoCo's `mj_crb`) and its Cholesky factorisation.

use super::{Chain, Work};
use crate::engine::Backend as _;
use crate::math::*;

impl Chain {
    /// `w.mass = M(q) + diag(armature)` for the kinematics in `w.kin`.
    pub(super) fn mass_matrix(&self, w: &mut Work) {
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
}

/// Lower Cholesky factor of the SPD row-major `n x n` matrix `a` into `l`.
pub(super) fn cholesky(l: &mut [f64], a: &[f64], n: usize) {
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
pub(super) fn chol_solve(l: &[f64], b: &mut [f64], n: usize) {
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
