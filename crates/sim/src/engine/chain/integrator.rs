//! The chain engine's forward dynamics (smooth acceleration, then the limits) and its two
//! integrators: RK4 laid out as MuJoCo's `mj_RungeKutta`, and MuJoCo's semi-implicit `mj_Euler`.

use super::mass::{chol_solve, cholesky};
use super::{Chain, Work};
use crate::engine::Backend as _;

impl Chain {
    /// Joint accelerations at `(q, qd)` with controls `u` into `qdd`: MuJoCo's forward dynamics
    /// with its soft joint limits.
    /// `w.kin` must hold the kinematics of `q` unless `fresh`.
    pub(super) fn acceleration(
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
        self.limit_forces(q, qd, w, qdd);
    }

    /// MuJoCo's smooth acceleration at `(q, qd)` with controls `u` (no limits: what a contact's
    /// force adds to), into `qdd`; it also leaves this state in the chain.
    pub(crate) fn smooth_acceleration(
        &mut self,
        q: &[f64],
        qd: &[f64],
        u: &[f64],
        qdd: &mut [f64],
    ) {
        let n = self.dof();
        self.set_state(q, qd);
        let mut w = std::mem::take(&mut self.work);
        w.kin.clone_from(&self.kin);
        self.mass_matrix(&mut w);
        self.bias(qd, &mut w);
        for (i, d) in self.dofs.iter().enumerate() {
            qdd[i] = d.gear * u[i] - d.damping * qd[i] - w.tau[i];
        }
        cholesky(&mut w.chol, &w.mass, n);
        chol_solve(&w.chol, qdd, n);
        self.work = w;
    }

    /// Solves `M x = v` in place, `M` the mass matrix (armature included) that the last
    /// [`Self::smooth_acceleration`] factored, at its state; after [`Self::euler_acceleration`],
    /// `M + h D`.
    pub(crate) fn solve_mass(&self, v: &mut [f64]) {
        chol_solve(&self.work.chol, v, self.dof());
    }

    /// MuJoCo's Euler acceleration at the state of the last [`Self::smooth_acceleration`]
    /// under the generalized forces `extra` (constraints, in joint order), into `out`:
    /// `(M + h D)^-1 (gear u - D qd - c + extra)`, the joints' damping implicit.
    pub(crate) fn euler_acceleration(
        &mut self,
        qd: &[f64],
        u: &[f64],
        extra: &[f64],
        h: f64,
        out: &mut [f64],
    ) {
        let n = self.dof();
        let mut w = std::mem::take(&mut self.work);
        for (i, d) in self.dofs.iter().enumerate() {
            out[i] = d.gear * u[i] - d.damping * qd[i] - w.tau[i] + extra[i];
            // `w.mass` is factored already (in `w.chol`): it now takes the damping.
            w.mass[i * n + i] += h * d.damping;
        }
        cholesky(&mut w.chol, &w.mass, n);
        chol_solve(&w.chol, out, n);
        self.work = w;
    }

    /// Advances `substeps` RK4 steps of `dt / substeps` with controls `u` held.
    pub(super) fn integrate(&mut self, u: &[f64], dt: f64, substeps: usize) {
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

impl Chain {
    /// Advances `substeps` steps of MuJoCo's `mj_Euler` of `dt / substeps` with controls `u`
    /// held: the constrained acceleration `a` as [`Self::acceleration`] gives it, then, where a
    /// joint is damped, `a = (M + h D)^-1 (gear u - D qd - c + J' f)` (its damping implicit),
    /// `qd += h a` and `q += h qd` with the new velocity.
    pub(super) fn integrate_euler(&mut self, u: &[f64], dt: f64, substeps: usize) {
        let h = dt / substeps as f64;
        let n = self.dof();
        let damped = self.dofs.iter().any(|d| d.damping > 0.0);
        let mut w = std::mem::take(&mut self.work);
        let mut qdd = std::mem::take(&mut self.stage_qdd[0]);
        let mut force = std::mem::take(&mut self.stage_qdd[1]);
        for _ in 0..substeps {
            w.kin.clone_from(&self.kin);
            self.acceleration(&self.q, &self.qd, u, &mut w, &mut qdd, false);
            if damped {
                // The total force, smooth and constraint, that `M a` is.
                for (i, d) in self.dofs.iter().enumerate() {
                    force[i] = d.gear * u[i] - d.damping * self.qd[i] - w.tau[i];
                }
                for (&(j, side, _), f) in w.rows.iter().zip(&w.row_force) {
                    force[j] += side * f;
                }
                for (i, d) in self.dofs.iter().enumerate() {
                    w.mass[i * n + i] += h * d.damping;
                }
                cholesky(&mut w.chol, &w.mass, n);
                chol_solve(&w.chol, &mut force, n);
                qdd.copy_from_slice(&force);
            }
            for ((q, qd), a) in self.q.iter_mut().zip(&mut self.qd).zip(&qdd) {
                *qd += h * a;
                *q += h * *qd;
            }
            self.kinematics_into(&self.q, &mut w.kin);
            std::mem::swap(&mut self.kin, &mut w.kin);
        }
        self.work = w;
        self.stage_qdd[0] = qdd;
        self.stage_qdd[1] = force;
    }
}
