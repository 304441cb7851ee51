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

use nalgebra::{DMatrix, DVector, Matrix3, Matrix3xX, SMatrix, Vector3};
use rapier3d::prelude::*;

fn v3(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// rapier's `gcross_matrix_tr`: the transpose of `v`'s cross-product matrix.
fn cross_tr(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix().transpose()
}

/// `h C x`: rapier's implicit Coriolis term of `mb` at its current state (the one its next step
/// starts from), with `h` the step, times `x` (in the multibody's dof order).
pub(super) fn implicit_coriolis_times(
    mb: &Multibody,
    bodies: &RigidBodySet,
    h: f64,
    x: &DVector<f64>,
) -> DVector<f64> {
    let n = mb.ndofs();
    let nl = mb.num_links();
    let qd = DVector::<f64>::from_iterator(n, mb.generalized_velocity().iter().map(|v| *v as f64));
    let jac: Vec<DMatrix<f64>> = (0..nl)
        .map(|i| {
            let j = mb.body_jacobian(i);
            DMatrix::from_fn(6, n, |r, c| j[(r, c)] as f64)
        })
        .collect();
    let omega: Vec<Vector3<f64>> = jac
        .iter()
        .map(|j| {
            let w = j.rows(3, 3) * &qd;
            Vector3::new(w[0], w[1], w[2])
        })
        .collect();
    let mut cv: Vec<Matrix3xX<f64>> = vec![Matrix3xX::zeros(n); nl];
    let mut cw: Vec<Matrix3xX<f64>> = vec![Matrix3xX::zeros(n); nl];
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
        let j = &jac[i];
        let jw: Matrix3xX<f64> = j.fixed_rows::<3>(3).into_owned();
        let w = omega[i];
        // The gyroscopic derivative, `J_w' (ω× I - (I ω)×) J_w h`.
        let gyro = w.cross_matrix() * inertia - (inertia * w).cross_matrix();
        out += jw.transpose() * (gyro * (&jw * x) * h);
        let pose = link.local_to_world();
        let c2 = v3(*pose * link.joint.data.local_frame2.translation);
        let c3 = v3(*pose * mprops.local_mprops.local_com);
        let (mut cvi, cwi) = match link.parent_id() {
            Some(p) => {
                let parent = mb.link(p).expect("parent of this link");
                let pprops = bodies[parent.rigid_body_handle()].mass_properties();
                let c0 = v3(*parent.local_to_world() * pprops.local_mprops.local_com);
                let r02 = c2 - c0;
                let jpw: Matrix3xX<f64> = jac[p].fixed_rows::<3>(3).into_owned();
                let wp = omega[p];
                let rot = parent.local_to_world().rotation * link.joint.data.local_frame1.rotation;
                let nd = link.joint.ndofs();
                let mut tmp = SMatrix::<Real, 6, 6>::zeros();
                link.joint.jacobian(&rot, &mut tmp.columns_mut(0, nd));
                let sj = DMatrix::<f64>::from_fn(6, nd, |r, c| tmp[(r, c)] as f64);
                let at = link.assembly_id();
                let vj = &sj * qd.rows(at, nd);
                let (vj_lin, vj_ang) = (
                    Vector3::new(vj[0], vj[1], vj[2]),
                    Vector3::new(vj[3], vj[4], vj[5]),
                );
                let mut cvi = cv[p].clone() + cross_tr(&r02) * &cw[p];
                let mut cwi = cw[p].clone();
                cvi += cross_tr(&(w.cross(&r02) + 2.0 * vj_lin)) * &jpw;
                cvi += cross_tr(&vj_lin) * &jpw;
                cvi += wp.cross_matrix() * cross_tr(&r02) * &jpw;
                cwi -= vj_ang.cross_matrix() * &jpw;
                if !link.joint.kinematic {
                    let sv = sj.fixed_rows::<3>(0).into_owned();
                    let sw = sj.fixed_rows::<3>(3).into_owned();
                    let mut part = cvi.columns_mut(at, nd);
                    part += 2.0 * wp.cross_matrix() * sv;
                    let mut part = cwi.columns_mut(at, nd);
                    part += wp.cross_matrix() * sw;
                }
                (cvi, cwi)
            }
            None => (Matrix3xX::zeros(n), Matrix3xX::zeros(n)),
        };
        let r23 = c3 - c2;
        cvi += cross_tr(&r23) * &cwi;
        cvi += cross_tr(&w.cross(&r23)) * &jw;
        cvi += w.cross_matrix() * cross_tr(&r23) * &jw;
        let lin = (&cvi * x).component_mul(&mass) * h;
        let ang = inertia * (&cwi * x) * h;
        out += j.fixed_rows::<3>(0).transpose() * lin + jw.transpose() * ang;
        cv[i] = cvi;
        cw[i] = cwi;
    }
    out
}
