//! The rapier backend's soft joint limits: MuJoCo's constraint model as an implicit one-sided
//! spring-damper on the joint, switched on and off where the joint crosses its limit (a step
//! runs in segments that end at the crossings).

use rapier3d::prelude::*;

use super::RapierBackend;
use crate::SoftLimit;

/// What a soft limit does during one segment of a step: the one-sided spring's stiffness and
/// rest position, the joint damping, and the factor on the joint's effort.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SoftLimitStep {
    stiffness: f64,
    rest: f64,
    damping: f64,
    effort_scale: f64,
}

/// The soft limit's contribution at joint position `q`, velocity `v` and effort `effort`
/// ([`SoftLimit`]), or `None` when it exerts no force. In violation coordinates (`x >= 0` the
/// depth past the limit, `u` its rate), MuJoCo's limit force is `F = d I (a0 + b u + k x)` with
/// `a0 = (effort - c v) / I` the unconstrained acceleration into the limit; a limit only pushes,
/// so it is off while that is not positive. While on, `a1 = (1 - d) a0 + d (-b u - k x)`: with
/// effective inertia `I` and the joint's damping `c`, an implicit spring of stiffness `d k I`
/// toward the limit, damping `(1 - d) c + d b I`, and the effort scaled by `1 - d`.
fn soft_limit_step(
    soft: &SoftLimit,
    inertia: f64,
    c: f64,
    limits: [f64; 2],
    q: f64,
    v: f64,
    effort: f64,
) -> Option<SoftLimitStep> {
    let (x, rest, side) = if q > limits[1] {
        (q - limits[1], limits[1], 1.0)
    } else if q < limits[0] {
        (limits[0] - q, limits[0], -1.0)
    } else {
        return None;
    };
    let (d, k, b) = soft.coefficients(x);
    let u = side * v;
    let a0 = side * (effort - c * v) / inertia;
    if a0 + b * u + k * x <= 0.0 {
        return None;
    }
    Some(SoftLimitStep {
        stiffness: d * k * inertia,
        rest,
        damping: (1.0 - d) * c + d * b * inertia,
        effort_scale: 1.0 - d,
    })
}

/// When a soft limit's force `F = d I (a0 + b u + k x)` of a joint past `rest` changes sign,
/// extrapolating `x` and `u` from the current acceleration (with the limit on if `F > 0`, off
/// otherwise): `F(t) = F(0) + (b a + k u) t`.
fn force_sign_change(
    soft: &SoftLimit,
    inertia: f64,
    c: f64,
    rest: f64,
    q: f64,
    v: f64,
    effort: f64,
) -> Option<f64> {
    let side = if q > rest { 1.0 } else { -1.0 };
    let (x, u) = ((q - rest) * side, v * side);
    let (d, k, b) = soft.coefficients(x);
    let a0 = side * (effort - c * v) / inertia;
    let f0 = a0 + b * u + k * x;
    let a = if f0 > 0.0 {
        (1.0 - d) * a0 + d * (-b * u - k * x)
    } else {
        a0
    };
    let t = -f0 / (b * a + k * u);
    (t.is_finite() && t > 0.0).then_some(t)
}

/// At most this many segments per step (each crossing of a soft limit starts one).
const MAX_SEGMENTS: usize = 4;

impl RapierBackend {
    /// One step in segments: a segment ends where a soft-limited joint is predicted (from its
    /// velocity) to enter or leave its limit, so each limit's spring is switched on and off
    /// where the joint crosses, not only at step boundaries. Segments keep substeps no longer
    /// than the step's; a step that crosses nothing is one segment, as without soft limits.
    pub(super) fn step_with_soft_limits(&mut self, controls: &[f64]) {
        let (dt, substeps) = (self.params.dt, self.params.substeps.max(1));
        let h = dt / substeps as f64;
        let mut left = dt;
        for segment in 0..MAX_SEGMENTS {
            let cross = self.update_soft_limits(controls, left);
            self.apply_efforts(controls);
            let seg = match cross {
                // Just past the crossing, so the next segment sees the joint on the far side.
                Some(t) if segment + 1 < MAX_SEGMENTS && t + 1e-9 < left - 0.25 * h => {
                    (t + 1e-9).max(0.25 * h)
                }
                _ => left,
            };
            // Substeps no longer than h; a whole step keeps exactly `substeps` (seg / h can come
            // out a hair above the integer, e.g. 1/60 s in 7).
            let n = ((seg / h - 1e-9).ceil() as usize).max(1);
            self.world.integration_parameters.dt = seg as Real;
            self.world.integration_parameters.num_solver_iterations = n;
            self.world.step();
            left -= seg;
            if left <= 1e-12 {
                break;
            }
        }
        self.world.integration_parameters.dt = dt as Real;
        self.world.integration_parameters.num_solver_iterations = substeps;
    }

    /// Sets every soft limit's spring, damping and effort scale for its joint's current
    /// position and returns the earliest time within `horizon` at which a soft-limited joint,
    /// moving at its current velocity, would enter or leave its limit.
    fn update_soft_limits(&mut self, controls: &[f64], horizon: f64) -> Option<f64> {
        let h = self.multibody?;
        let (mb, _) = self
            .world
            .multibody_joints
            .get_mut(h)
            .expect("multibody exists");
        let mut earliest: Option<f64> = None;
        for (i, s) in self.slots.iter().enumerate() {
            self.effort_scale[i] = 1.0;
            let Some((soft, inertia)) = &s.soft else {
                continue;
            };
            let q = mb
                .link(s.link)
                .map_or(0.0, |l| l.joint.coords()[s.coord] as f64);
            let v = mb.generalized_velocity()[s.assembly] as f64;
            let effort = s.gear as f64 * controls[i];
            let step = soft_limit_step(soft, *inertia, s.damping as f64, s.limits, q, v, effort);
            // When would the joint cross a limit at this velocity?
            let cross = |limit: f64| {
                let t = (limit - q) / v;
                (t.is_finite() && t > 0.0 && t < horizon).then_some(t)
            };
            let inside = q >= s.limits[0] && q <= s.limits[1];
            let t = if inside {
                // Entering either limit.
                [s.limits[0], s.limits[1]]
                    .into_iter()
                    .filter_map(cross)
                    .reduce(f64::min)
            } else {
                // Leaving the limit it is past, or the limit force changing sign.
                let rest = if q > s.limits[1] {
                    s.limits[1]
                } else {
                    s.limits[0]
                };
                let leave = cross(rest);
                let flip = force_sign_change(soft, *inertia, s.damping as f64, rest, q, v, effort)
                    .filter(|t| *t < horizon);
                match (leave, flip) {
                    (Some(a), Some(b)) => Some(a.min(b)),
                    (a, b) => a.or(b),
                }
            };
            if let Some(t) = t {
                earliest = Some(earliest.map_or(t, |e: f64| e.min(t)));
            }
            let link = mb.link_mut(s.link).expect("link of this multibody");
            match step {
                Some(st) => {
                    link.joint
                        .set_spring(s.coord, st.stiffness as Real, st.rest as Real);
                    mb.damping_mut()[s.assembly] = st.damping as Real;
                    self.effort_scale[i] = st.effort_scale as Real;
                }
                None => {
                    link.joint.set_spring(s.coord, 0.0, 0.0);
                    mb.damping_mut()[s.assembly] = s.damping;
                }
            }
        }
        earliest
    }
}
