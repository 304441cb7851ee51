//! The chain engine's joint limits: each violated limit one soft constraint row of MuJoCo's
//! model, solved exactly for one row and by projected Gauss-Seidel for several.

use super::mass::chol_solve;
use super::{Chain, MIN_REGULARIZER, Work};
use crate::engine::Backend as _;

/// One violated joint limit as a row of MuJoCo's constraint problem: the row's direction is
/// `side` on joint `dof` (`+1` a lower limit, `-1` an upper), its reference acceleration `aref`
/// and regularizer `r` from the joint's `solref`/`solimp` and `dof_invweight0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LimitRow {
    pub dof: usize,
    pub side: f64,
    pub aref: f64,
    pub r: f64,
}

impl Chain {
    /// Every violated joint limit at `(q, qd)`, one row each, into `out`, in joint order.
    pub(crate) fn limit_rows(&self, q: &[f64], qd: &[f64], out: &mut Vec<LimitRow>) {
        out.clear();
        for (j, d) in self.dofs.iter().enumerate() {
            for (side, dist) in [(1.0, q[j] - d.limits[0]), (-1.0, d.limits[1] - q[j])] {
                if dist >= 0.0 {
                    continue;
                }
                let (imp, k, b) = d.soft.coefficients(-dist);
                out.push(LimitRow {
                    dof: j,
                    side,
                    aref: -b * side * qd[j] - k * dist,
                    r: ((1.0 - imp) / imp * d.invweight0).max(MIN_REGULARIZER),
                });
            }
        }
    }

    /// Adds to the smooth acceleration `qdd` (with `w.chol` the factor of `M(q)`) the effect of
    /// every violated joint limit, one soft constraint row each, solved as MuJoCo solves them.
    pub(super) fn limit_forces(&self, q: &[f64], qd: &[f64], w: &mut Work, qdd: &mut [f64]) {
        let n = self.dof();
        // Violated limits: one row each.
        w.rows.clear();
        w.row_reg.clear();
        let mut rows = std::mem::take(&mut w.limit_rows);
        self.limit_rows(q, qd, &mut rows);
        for r in &rows {
            w.rows.push((r.dof, r.side, r.side * qdd[r.dof] - r.aref));
            w.row_reg.push(r.r);
        }
        w.limit_rows = rows;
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
}
