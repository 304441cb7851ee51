//! The chain engine's forward kinematics: every body's world pose, joint axis and centre of
//! mass at a configuration (MuJoCo's `mj_kinematics`).

use super::{Chain, Kinematics};
use crate::math::*;

impl Chain {
    pub(super) fn kinematics_into(&self, q: &[f64], kin: &mut Kinematics) {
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
}
