//! rapier's implicit Coriolis term, as rapier 0.36's multibody builds it into the matrix of its
//! free-acceleration solve, times a vector: what sacsim adds to a step to undo it on MuJoCo's
//! Euler ([`crate::Integrator::Euler`]).
//!
//! rapier solves a multibody's free acceleration from `(M + h D + h C) a = f`, `C` its own
//! linearization of the velocity-product forces (`Multibody::update_mass_matrix`: the gyroscopic
//! derivative and its `coriolis_v`/`coriolis_w` matrices), with no setting to leave `C` out.
//! Handed `f + h C a*` in place of `f`, it returns `a*`: with `a* = (M + h D)^-1 f`, that is
//! MuJoCo's explicit step. `C` is rebuilt here from the multibody's public state, term by term as
//! rapier builds it (in f64), so the two cancel to rapier's f32 rounding. It is not the exact
//! derivative of the velocity-product forces: rapier's `coriolis_v` takes a child's angular
//! velocity where the derivative of its `ω × (ω × r)` term has the parent's; the exact one moves
//! rapier's step away from MuJoCo's by 0.1-0.6% of the acceleration at the Pusher's speeds.

use nalgebra::{DVector, Matrix3, SMatrix, Vector3};
use rapier3d::prelude::*;

fn v3(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// `J x` of a body Jacobian (rows 0-2 linear, 3-5 angular, rapier's f32): the two halves.
fn times(j: &nalgebra::Matrix6xX<Real>, x: &DVector<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let mut out = [0.0f64; 6];
    for (c, xc) in x.iter().enumerate() {
        if *xc != 0.0 {
            for (r, o) in out.iter_mut().enumerate() {
                *o += j[(r, c)] as f64 * xc;
            }
        }
    }
    (
        Vector3::new(out[0], out[1], out[2]),
        Vector3::new(out[3], out[4], out[5]),
    )
}

/// `out += J' (lin, ang)`.
fn add_transposed(
    j: &nalgebra::Matrix6xX<Real>,
    lin: &Vector3<f64>,
    ang: &Vector3<f64>,
    out: &mut DVector<f64>,
) {
    for (c, o) in out.iter_mut().enumerate() {
        *o += (0..3)
            .map(|r| j[(r, c)] as f64 * lin[r] + j[(r + 3, c)] as f64 * ang[r])
            .sum::<f64>();
    }
}

/// `h C x`: rapier's implicit Coriolis term of `mb` at its current state (the one its next step
/// starts from), with `h` the step, times `x` (in the multibody's dof order). rapier builds `C`
/// as matrices (`coriolis_v`, `coriolis_w`: 3 x n per link, each from its parent's); their
/// products with `x` follow the same recursion as 3-vectors. `(v×)' y = y × v` is rapier's
/// `gcross_matrix_tr`.
pub(super) fn implicit_coriolis_times(
    mb: &Multibody,
    bodies: &RigidBodySet,
    h: f64,
    x: &DVector<f64>,
) -> DVector<f64> {
    let n = mb.ndofs();
    let nl = mb.num_links();
    let qd = DVector::<f64>::from_iterator(n, mb.generalized_velocity().iter().map(|v| *v as f64));
    // Per link: its angular velocity, `J_w x`, and `coriolis_v x`, `coriolis_w x`.
    let mut omega = vec![Vector3::zeros(); nl];
    let mut jwx = vec![Vector3::zeros(); nl];
    let mut cvx = vec![Vector3::zeros(); nl];
    let mut cwx = vec![Vector3::zeros(); nl];
    let mut out = DVector::<f64>::zeros(n);
    for i in 0..nl {
        let link = mb.link(i).expect("link of this multibody");
        let mprops = bodies[link.rigid_body_handle()].mass_properties();
        let mass = v3(mprops.effective_mass());
        let s = mprops.effective_angular_inertia();
        let inertia = Matrix3::new(
            s.m11 as f64,
            s.m12 as f64,
            s.m13 as f64,
            s.m12 as f64,
            s.m22 as f64,
            s.m23 as f64,
            s.m13 as f64,
            s.m23 as f64,
            s.m33 as f64,
        );
        let j = mb.body_jacobian(i);
        let w = times(j, &qd).1;
        let wx = times(j, x).1;
        omega[i] = w;
        jwx[i] = wx;
        // The gyroscopic derivative, `J_w' (ω× I - (I ω)×) J_w h`.
        let gyro = (w.cross(&(inertia * wx)) - (inertia * w).cross(&wx)) * h;
        add_transposed(j, &Vector3::zeros(), &gyro, &mut out);
        let pose = link.local_to_world();
        let c2 = v3(*pose * link.joint.data.local_frame2.translation);
        let c3 = v3(*pose * mprops.local_mprops.local_com);
        let (mut cv, mut cw) = (Vector3::zeros(), Vector3::zeros());
        if let Some(p) = link.parent_id() {
            let parent = mb.link(p).expect("parent of this link");
            let pprops = bodies[parent.rigid_body_handle()].mass_properties();
            let c0 = v3(*parent.local_to_world() * pprops.local_mprops.local_com);
            let r02 = c2 - c0;
            let (wp, pwx) = (omega[p], jwx[p]);
            let rot = parent.local_to_world().rotation * link.joint.data.local_frame1.rotation;
            let nd = link.joint.ndofs();
            let mut sj = SMatrix::<Real, 6, 6>::zeros();
            link.joint.jacobian(&rot, &mut sj.columns_mut(0, nd));
            let at = link.assembly_id();
            let (mut vj, mut sx) = ([0.0f64; 6], [0.0f64; 6]);
            for c in 0..nd {
                for r in 0..6 {
                    vj[r] += sj[(r, c)] as f64 * qd[at + c];
                    sx[r] += sj[(r, c)] as f64 * x[at + c];
                }
            }
            let vj_lin = Vector3::new(vj[0], vj[1], vj[2]);
            let vj_ang = Vector3::new(vj[3], vj[4], vj[5]);
            cv = cvx[p] + cwx[p].cross(&r02);
            cw = cwx[p];
            cv += pwx.cross(&(w.cross(&r02) + 2.0 * vj_lin));
            cv += pwx.cross(&vj_lin);
            cv += wp.cross(&pwx.cross(&r02));
            cw -= vj_ang.cross(&pwx);
            if !link.joint.kinematic {
                cv += 2.0 * wp.cross(&Vector3::new(sx[0], sx[1], sx[2]));
                cw += wp.cross(&Vector3::new(sx[3], sx[4], sx[5]));
            }
        }
        let r23 = c3 - c2;
        cv += cw.cross(&r23);
        cv += wx.cross(&w.cross(&r23));
        cv += w.cross(&wx.cross(&r23));
        let lin = cv.component_mul(&mass) * h;
        let ang = inertia * cw * h;
        add_transposed(j, &lin, &ang, &mut out);
        cvx[i] = cv;
        cwx[i] = cw;
    }
    out
}
