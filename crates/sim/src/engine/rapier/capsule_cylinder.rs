//! MuJoCo's contacts of a capsule and a cylinder, computed in f64 from the two shapes' exact
//! geometry: the penetration along the one direction that separates them soonest (what MuJoCo's
//! EPA converges to, to its tolerance), and MuJoCo's two points where the capsule lies along a
//! cap within MuJoCo's edge tolerance: the capsule's side facing the cylinder clipped to the
//! polygon MuJoCo takes for the cap, each end as deep as it is.
//!
//! parry3d's EPA (f32 or f64) stops short on these curved shapes: a capsule deep under the
//! Pusher's object got a cap normal tilted by up to 3 degrees where MuJoCo's is the cap's own,
//! and one point where MuJoCo has two.

use rapier3d::parry::query;
use rapier3d::parry::shape::{Capsule, Cylinder};
use rapier3d::prelude::{Pose, Real, Vector};

/// A point or direction in f64, in the cylinder's frame (its axis along y, as parry3d's).
type V = nalgebra::Vector3<f64>;

/// MuJoCo's `mjEDGE_TOL`: an edge is parallel to a face when the cosine of its angle with the
/// face's normal is under this (5.1 degrees).
const EDGE_TOL: f64 = 0.0888;

/// A direction's component under this is rounding: a direction found along the segment's
/// normals may be horizontal but for its last bits.
const ROUNDING: f64 = 1e-9;

/// The sides of the polygon MuJoCo clips a capsule against on a cylinder's cap (found from
/// its contacts: the clipped points lie on a regular 16-gon, a corner every 22.5 degrees from
/// the cylinder's x axis).
const CAP_SIDES: usize = 16;

/// Golden-section steps of a one-dimensional search (the bracket shrinks to 1e-20 of itself).
const GOLDEN_STEPS: usize = 96;

fn v64(v: Vector) -> V {
    V::new(v.x as f64, v.y as f64, v.z as f64)
}

/// The cylinder: its half height along y and its radius.
#[derive(Clone, Copy)]
struct Cyl {
    h: f64,
    r: f64,
}

impl Cyl {
    /// The support function: how far the cylinder reaches along unit `n`.
    fn support(&self, n: &V) -> f64 {
        self.h * n.y.abs() + self.r * (n.x * n.x + n.z * n.z).sqrt()
    }

    /// The point of the solid cylinder nearest to `p`.
    fn nearest(&self, p: &V) -> V {
        let rho = (p.x * p.x + p.z * p.z).sqrt();
        let s = if rho > self.r { self.r / rho } else { 1.0 };
        V::new(p.x * s, p.y.clamp(-self.h, self.h), p.z * s)
    }

    /// The signed distance of `p` from the cylinder's surface (negative inside).
    fn sdf(&self, p: &V) -> f64 {
        let qx = (p.x * p.x + p.z * p.z).sqrt() - self.r;
        let qy = p.y.abs() - self.h;
        let outside = (qx.max(0.0).powi(2) + qy.max(0.0).powi(2)).sqrt();
        outside + qx.max(qy).min(0.0)
    }

    /// The centre of the cylinder's face, edge or point that reaches farthest along unit `n`.
    fn support_centre(&self, n: &V) -> V {
        let rho = (n.x * n.x + n.z * n.z).sqrt();
        let y = if n.y.abs() < ROUNDING {
            0.0
        } else {
            self.h * n.y.signum()
        };
        if rho < ROUNDING {
            V::new(0.0, y, 0.0)
        } else {
            V::new(self.r * n.x / rho, y, self.r * n.z / rho)
        }
    }
}

/// The minimum of `f` on `[lo, hi]`, by golden section (`f` unimodal there).
fn golden(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo, hi);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..GOLDEN_STEPS {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    (a + b) / 2.0
}

/// Two unit vectors that make a right-handed frame with unit `d`.
fn frame(d: &V) -> (V, V) {
    let t = if d.x.abs() < 0.6 { V::x() } else { V::y() };
    let u = d.cross(&t).normalize();
    (u, d.cross(&u))
}

/// A contact of the capsule (first) and the cylinder, in the cylinder's frame: the capsule's
/// point nearest the cylinder, the normal from the capsule to the cylinder, the signed distance.
#[derive(Clone, Copy)]
struct Local {
    point1: V,
    normal1: V,
    dist: f64,
}

/// The contacts of segment `a`-`b` with radius `radius` and cylinder `cyl`, in the cylinder's
/// frame, within `margin`.
fn local_contacts(a: V, b: V, radius: f64, cyl: Cyl, margin: f64) -> [Option<Local>; 2] {
    let d = b - a;
    let at = |t: f64| a + d * t;
    // Nothing to find where the axis is farther from the cylinder's centre than its corners.
    if at(nearest_on(a, d, V::zeros())).norm() > cyl.h.hypot(cyl.r) + radius + margin.max(0.0) {
        return [None, None];
    }
    // `n`: the direction that takes the capsule away from the cylinder soonest; `p`: the point
    // of the axis nearest the cylinder along it; `on_cap`: the cylinder meets it on a cap or on
    // a cap's rim.
    let (n, p, dist, on_cap) = match shortest_way_out(a, b, cyl) {
        Way::Apart { n, p, gap } => (n, p, gap - radius, p.y.abs() > cyl.h),
        Way::Overlapping { n, push } => {
            let (sa, sb) = (n.dot(&a), n.dot(&b));
            let p = if (sa - sb).abs() > 1e-12 * (1.0 + d.norm()) {
                if sa < sb { a } else { b }
            } else if n.y.abs() < ROUNDING {
                // Across the side: the point whose move along `n` lands on the side's line,
                // the one nearest the axis seen along it.
                let flat = |v: V| V::new(v.x, 0.0, v.z);
                at(nearest_on(flat(a), flat(d), V::zeros()))
            } else {
                // On the rim, or on a cap (where any point of the axis over it would do): the
                // point whose move along `n` lands on the cylinder's farthest point or face
                // centre.
                at(nearest_on(a, d, cyl.support_centre(&n) - n * push))
            };
            (n, p, -(push + radius), n.y.abs() >= ROUNDING)
        }
    };
    if dist > margin {
        return [None, None];
    }
    // MuJoCo's two points: where the cylinder meets the capsule on a cap or its rim and the
    // capsule's axis is parallel to that cap (within MuJoCo's edge tolerance), the capsule's
    // side facing the cylinder clipped to the cap's polygon, each point as deep as it is along
    // the cap's normal.
    let cap = V::y() * n.y.signum();
    if on_cap && d.norm() > 0.0 && (d.dot(&cap) / d.norm()).abs() < EDGE_TOL {
        let flat = |v: V| nalgebra::Vector2::new(v.x, v.z);
        let (qa, qb) = (a - n * radius, b - n * radius);
        if let Some((t0, t1)) = clip_to_cap(flat(qa), flat(qb), cyl.r) {
            let at_depth = |t: f64| {
                let q = qa + (qb - qa) * t;
                let dist = cap.dot(&q) - cyl.h;
                (dist <= margin).then_some(Local {
                    point1: q,
                    normal1: -cap,
                    dist,
                })
            };
            // Where only one end is within the margin, MuJoCo lists that point twice.
            match (at_depth(t0), at_depth(t1)) {
                (Some(p0), Some(p1)) => return [Some(p0), Some(p1)],
                (Some(p), None) | (None, Some(p)) => return [Some(p), Some(p)],
                (None, None) => {}
            }
        }
    }
    [
        Some(Local {
            point1: p - n * radius,
            normal1: -n,
            dist,
        }),
        None,
    ]
}

/// The parameter in `[0, 1]` of the point of segment `a`-`a + d` nearest to `c`.
fn nearest_on(a: V, d: V, c: V) -> f64 {
    if d.norm_squared() > 0.0 {
        ((c - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// How a segment leaves a cylinder soonest.
enum Way {
    /// They are `gap` apart, along unit `n` from the cylinder to the segment's point `p`.
    Apart { n: V, p: V, gap: f64 },
    /// They overlap: moving the segment by `push` along unit `n` parts them, and no shorter
    /// move does.
    Overlapping { n: V, push: f64 },
}

/// The shortest way out for segment `a`-`b` and cylinder `cyl`.
fn shortest_way_out(a: V, b: V, cyl: Cyl) -> Way {
    let d = b - a;
    let at = |t: f64| a + d * t;
    // The segment's point nearest the cylinder (the signed distance is convex along it).
    let t = golden(0.0, 1.0, |t| cyl.sdf(&at(t)));
    let t = [0.0, t, 1.0]
        .into_iter()
        .min_by(|x, y| cyl.sdf(&at(*x)).total_cmp(&cyl.sdf(&at(*y))))
        .unwrap_or(t);
    let p = at(t);
    let gap = cyl.sdf(&p);
    if gap > 0.0 {
        return Way::Apart {
            n: (p - cyl.nearest(&p)) / gap,
            p,
            gap,
        };
    }
    // `f(n)` is the move along `n` that parts them; its minimum lies on a cap's normal, on the
    // horizontal directions (the side), or on the directions normal to the segment.
    let f = |n: &V| cyl.support(n) - n.dot(&a).min(n.dot(&b));
    let mut candidates = vec![V::y(), -V::y()];
    // The side: the plan view's point nearest the cylinder's axis gives it.
    let flat = |v: V| V::new(v.x, 0.0, v.z);
    let e = flat(d);
    let q = flat(at(nearest_on(flat(a), e, V::zeros())));
    if q.norm() > 1e-12 {
        candidates.push(q / q.norm());
    } else if e.norm() > 0.0 {
        let side = V::new(-e.z, 0.0, e.x) / e.norm();
        candidates.extend([side, -side]);
    } else {
        candidates.push(V::x());
    }
    if d.norm() > 0.0 {
        let dn = d / d.norm();
        let (u, w) = frame(&dn);
        let on = |phi: f64| u * phi.cos() + w * phi.sin();
        // `f` along the circle has a dip by each cap and one by the side: every sampled local
        // minimum is refined, so a dip narrower than the samples' spacing is not lost to a
        // wider one.
        let samples = 128;
        let step = std::f64::consts::TAU / samples as f64;
        let g: Vec<f64> = (0..samples).map(|k| f(&on(k as f64 * step))).collect();
        for k in 0..samples {
            let (before, after) = (g[(k + samples - 1) % samples], g[(k + 1) % samples]);
            if g[k] <= before && g[k] <= after {
                let phi = golden((k as f64 - 1.0) * step, (k as f64 + 1.0) * step, |phi| {
                    f(&on(phi))
                });
                candidates.push(on(phi));
            }
        }
        let flat = dn.cross(&V::y());
        if flat.norm() > 1e-12 {
            let flat = flat.normalize();
            candidates.extend([flat, -flat]);
        }
    }
    let n = candidates
        .into_iter()
        .min_by(|x, y| f(x).total_cmp(&f(y)))
        .unwrap_or(V::y());
    Way::Overlapping { n, push: f(&n) }
}

/// The parameters `t0 <= t1` of the part of segment `a`-`b` (in the cap's plane) within the cap
/// as MuJoCo clips against it: a regular [`CAP_SIDES`]-gon inscribed in the circle of radius
/// `r`, a corner on the cylinder's x axis.
fn clip_to_cap(a: nalgebra::Vector2<f64>, b: nalgebra::Vector2<f64>, r: f64) -> Option<(f64, f64)> {
    let e = b - a;
    let half = std::f64::consts::PI / CAP_SIDES as f64;
    let reach = r * half.cos();
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..CAP_SIDES {
        let angle = (2 * k + 1) as f64 * half;
        let m = nalgebra::Vector2::new(angle.cos(), angle.sin());
        // m . (a + t e) <= reach
        let (start, rate) = (m.dot(&a) - reach, m.dot(&e));
        if rate.abs() < 1e-300 {
            if start > 0.0 {
                return None;
            }
        } else if rate > 0.0 {
            t1 = t1.min(-start / rate);
        } else {
            t0 = t0.max(-start / rate);
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

/// The contacts of a capsule (first) and a cylinder within `margin`, in the world, as parry3d's
/// [`query::Contact`]: MuJoCo's one, or its two where the capsule lies along a cap.
pub(super) fn capsule_cylinder(
    capsule_pose: &Pose,
    capsule: &Capsule,
    cylinder_pose: &Pose,
    cylinder: &Cylinder,
    margin: Real,
) -> [Option<query::Contact>; 2] {
    let rot = {
        let q = cylinder_pose.rotation;
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q.w as f64, q.x as f64, q.y as f64, q.z as f64,
        ))
    };
    let origin = v64(cylinder_pose.translation);
    let local = |p: Vector| rot.inverse_transform_vector(&(v64(p) - origin));
    let (a, b) = (
        local(*capsule_pose * capsule.segment.a),
        local(*capsule_pose * capsule.segment.b),
    );
    let cyl = Cyl {
        h: cylinder.half_height as f64,
        r: cylinder.radius as f64,
    };
    let f32s = |w: V| Vector::new(w.x as Real, w.y as Real, w.z as Real);
    let point = |p: V| f32s(rot * p + origin);
    local_contacts(a, b, capsule.radius as f64, cyl, margin as f64).map(|c| {
        c.map(|c| {
            let normal = f32s(rot * c.normal1);
            query::Contact::new(
                point(c.point1),
                point(c.point1 - c.normal1 * c.dist),
                normal,
                -normal,
                c.dist as Real,
            )
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const CYL: Cyl = Cyl { h: 0.05, r: 0.05 };

    fn two(c: &[Option<Local>; 2]) -> usize {
        c.iter().flatten().count()
    }

    #[test]
    fn a_capsule_along_a_cap_has_mujocos_two_points() {
        // A capsule of radius 0.01 lying along x 15 mm under the top cap (MuJoCo 4.1.0 gives
        // two points, 25 mm deep, normal the cap's).
        let (a, b) = (V::new(-0.02, 0.035, 0.0), V::new(0.04, 0.035, 0.0));
        let c = local_contacts(a, b, 0.01, CYL, 0.0);
        assert_eq!(two(&c), 2);
        for c in c.iter().flatten() {
            assert!((c.dist + 0.025).abs() < 1e-12, "{}", c.dist);
            assert_eq!(c.normal1, -V::y());
        }
        // Tilted by 0.1 rad, past the edge tolerance: one point, at the deeper end.
        let tilt = V::new(0.1f64.cos(), 0.1f64.sin(), 0.0) * 0.03;
        let centre = V::new(0.01, 0.035, 0.0);
        let c = local_contacts(centre - tilt, centre + tilt, 0.01, CYL, 0.0);
        assert_eq!(two(&c), 1);
        let c = c[0].as_ref().unwrap();
        assert_eq!(c.normal1, -V::y());
        let want = 0.05 - (0.035 - 0.03 * 0.1f64.sin()) + 0.01;
        assert!((c.dist + want).abs() < 1e-12, "{} {want}", c.dist);
    }

    /// MuJoCo 4.1.0's contacts at 400 poses of a Pusher wrist capsule about its object
    /// (`tests/data/capsule_cylinder_mujoco.json`, from `docs/bench/capsule_cylinder_mujoco.py`;
    /// MuJoCo's cap polygon was read from these), and at 400 more recorded after, with another
    /// seed (`capsule_cylinder_mujoco_held_out.json`).
    #[test]
    fn the_contacts_are_mujocos() {
        for file in [
            "capsule_cylinder_mujoco.json",
            "capsule_cylinder_mujoco_held_out.json",
        ] {
            matches_mujocos(&format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR")));
        }
    }

    /// Every pose of recording `path` has MuJoCo's number of contacts, and every contact is
    /// MuJoCo's within its EPA's own tolerance (measured: 0.14 mm, 0.0052 rad and 1.7 mm
    /// across the normal on the first set).
    fn matches_mujocos(path: &str) {
        let text = std::fs::read_to_string(path).expect(path);
        let data: serde_json::Value = serde_json::from_str(&text).expect(path);
        let path = path.rsplit('/').next().unwrap_or(path);
        let num = |v: &serde_json::Value| v.as_f64().expect("a number");
        let vec3 = |v: &serde_json::Value| V::new(num(&v[0]), num(&v[1]), num(&v[2]));
        let cylinder = Cylinder::new(
            num(&data["cylinder_half_height"]) as Real,
            num(&data["cylinder_radius"]) as Real,
        );
        // parry3d's cylinder stands along y, MuJoCo's along z.
        let cylinder_pose = Pose::from_rotation(rapier3d::math::Rotation::from_rotation_x(
            std::f32::consts::FRAC_PI_2,
        ));
        let (mut counted, mut worst_depth, mut worst_angle, mut worst_place) = (0, 0.0, 0.0, 0.0);
        let mut wrong_count = Vec::new();
        for (i, case) in data["cases"].as_array().expect("cases").iter().enumerate() {
            let capsule = Capsule::new_z(
                num(&case["half_length"]) as Real,
                num(&data["capsule_radius"]) as Real,
            );
            let c = vec3(&case["centre"]);
            let q = &case["quat_wxyz"];
            let capsule_pose = Pose::from_parts(
                Vector::new(c.x as Real, c.y as Real, c.z as Real),
                rapier3d::math::Rotation::from_xyzw(
                    num(&q[1]) as Real,
                    num(&q[2]) as Real,
                    num(&q[3]) as Real,
                    num(&q[0]) as Real,
                ),
            );
            let ours: Vec<_> =
                capsule_cylinder(&capsule_pose, &capsule, &cylinder_pose, &cylinder, 0.0)
                    .into_iter()
                    .flatten()
                    .collect();
            let theirs = case["contacts"].as_array().expect("contacts");
            if ours.len() != theirs.len() {
                wrong_count.push((i, ours.len(), theirs.len()));
                continue;
            }
            for t in theirs {
                let (n, p) = (vec3(&t["normal"]), vec3(&t["pos"]));
                // Ours nearest to theirs, across the normal (a point may slide along it).
                let across = |o: &query::Contact| {
                    let mid = v64((o.point1 + o.point2) * 0.5) - p;
                    (mid - n * mid.dot(&n)).norm()
                };
                let o = ours
                    .iter()
                    .min_by(|x, y| across(x).total_cmp(&across(y)))
                    .expect("a contact");
                counted += 1;
                worst_depth = f64::max(worst_depth, (o.dist as f64 - num(&t["dist"])).abs());
                worst_angle = f64::max(worst_angle, v64(o.normal1).angle(&n));
                worst_place = f64::max(worst_place, across(o));
            }
        }
        eprintln!(
            "{path}: {counted} contacts: worst depth {:.4} mm, normal {:.5} rad, place {:.4} mm; \
             counts differ on {wrong_count:?}",
            worst_depth * 1e3,
            worst_angle,
            worst_place * 1e3
        );
        assert!(wrong_count.is_empty(), "{path}: {wrong_count:?}");
        assert!(counted > 300, "{path}: {counted}");
        assert!(worst_depth < 0.2e-3, "{path}: depth {worst_depth}");
        assert!(worst_angle < 0.01, "{path}: normal {worst_angle}");
        assert!(worst_place < 2.5e-3, "{path}: place {worst_place}");
    }

    #[test]
    fn the_penetration_is_the_shortest_way_out() {
        // Against a brute-force minimum of the move over directions, for capsules at many
        // places and angles in and about the cylinder.
        let mut checked = 0;
        for i in 0..400 {
            let x = |k: u32| ((i * 7919 + k * 104729) % 1000) as f64 / 1000.0;
            let centre = V::new(x(1) - 0.5, x(2) - 0.5, x(3) - 0.5) * 0.14;
            let dir = V::new(x(4) - 0.5, x(5) - 0.5, x(6) - 0.5).normalize() * 0.03;
            let (a, b) = (centre - dir, centre + dir);
            let c = local_contacts(a, b, 0.0, CYL, 1.0);
            let Some(c) = &c[0] else { continue };
            let mut best = f64::INFINITY;
            for p in 0..400 {
                for q in 0..200 {
                    let (phi, th) = (
                        p as f64 * std::f64::consts::TAU / 400.0,
                        q as f64 * std::f64::consts::PI / 199.0,
                    );
                    let n = V::new(th.sin() * phi.cos(), th.cos(), th.sin() * phi.sin());
                    best = best.min(CYL.support(&n) - n.dot(&a).min(n.dot(&b)));
                }
            }
            if best > 0.0 {
                // The brute force samples directions, so it can only be over the minimum.
                assert!(-c.dist <= best + 1e-12, "case {i}: {} > {best}", -c.dist);
                checked += 1;
            }
        }
        assert!(checked > 50, "{checked}");
    }
}
