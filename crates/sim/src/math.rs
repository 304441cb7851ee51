//! The small fixed-size vector, matrix and quaternion algebra every part of the crate shares
//! (f64, row-major 3x3, quaternions `[x, y, z, w]`), and the rigid [`Transform`].

pub(crate) type V3 = [f64; 3];
/// Row-major 3x3.
pub(crate) type M3 = [[f64; 3]; 3];

pub(crate) const ZERO: V3 = [0.0; 3];
pub(crate) const IDENTITY: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

pub(crate) fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn mat_vec(m: &M3, v: V3) -> V3 {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

/// `m' v`.
pub(crate) fn mat_t_vec(m: &M3, v: V3) -> V3 {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

pub(crate) fn mat_mul(a: &M3, b: &M3) -> M3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, o) in row.iter_mut().enumerate() {
            *o = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    out
}

/// `a b a'`.
pub(crate) fn congruence(a: &M3, b: &M3) -> M3 {
    let ab = mat_mul(a, b);
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, o) in row.iter_mut().enumerate() {
            *o = ab[i][0] * a[j][0] + ab[i][1] * a[j][1] + ab[i][2] * a[j][2];
        }
    }
    out
}

pub(crate) fn quat_to_matrix(q: [f64; 4]) -> M3 {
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
pub(crate) fn matrix_to_quat(m: &M3) -> [f64; 4] {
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
pub(crate) fn axis_angle(axis: V3, angle: f64) -> M3 {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let [x, y, z] = axis;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

/// A rigid transform: translation in metres, rotation as a unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Translation (m).
    pub translation: [f64; 3],
    /// Unit quaternion `[x, y, z, w]`.
    pub rotation: [f64; 4],
}

impl Transform {
    /// The identity transform.
    pub const IDENTITY: Transform = Transform {
        translation: [0.0; 3],
        rotation: [0.0, 0.0, 0.0, 1.0],
    };

    /// A URDF `<origin xyz rpy>`: fixed-axis roll, pitch, yaw, i.e. `Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let (sr, cr) = (rpy[0] / 2.0).sin_cos();
        let (sp, cp) = (rpy[1] / 2.0).sin_cos();
        let (sy, cy) = (rpy[2] / 2.0).sin_cos();
        let rotation = [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ];
        Transform {
            translation: xyz,
            rotation,
        }
    }

    /// Rotates a vector by this transform's rotation.
    pub fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let [x, y, z, w] = self.rotation;
        // v + 2 w (q x v) + 2 q x (q x v)
        let q = [x, y, z];
        let t = cross(q, v).map(|c| 2.0 * c);
        let qt = cross(q, t);
        [
            v[0] + w * t[0] + qt[0],
            v[1] + w * t[1] + qt[1],
            v[2] + w * t[2] + qt[2],
        ]
    }

    /// Maps a point from this transform's local frame to its parent frame.
    pub fn transform_point(&self, p: [f64; 3]) -> [f64; 3] {
        let r = self.rotate(p);
        [
            r[0] + self.translation[0],
            r[1] + self.translation[1],
            r[2] + self.translation[2],
        ]
    }
}

/// The principal moments of an inertia tensor `inertia` given in the rotated frame `frame`, and
/// the rotation `[x, y, z, w]` of its principal axes in the parent frame: `R diag R^T` is
/// `rotate_inertia(frame, inertia)`. A diagonal tensor is already principal: its moments are its
/// diagonal and its axes `frame`'s, exactly. Any other is decomposed in f64 (the axes right-handed,
/// a moment below zero from rounding taken as zero).
pub(crate) fn principal_inertia(frame: &Transform, inertia: &M3) -> (V3, [f64; 4]) {
    let off = [
        inertia[0][1],
        inertia[0][2],
        inertia[1][0],
        inertia[1][2],
        inertia[2][0],
        inertia[2][1],
    ];
    if off.iter().all(|v| *v == 0.0) {
        return (
            [inertia[0][0], inertia[1][1], inertia[2][2]],
            frame.rotation,
        );
    }
    let i = rotate_inertia(frame, inertia);
    let eigen = nalgebra::SymmetricEigen::new(nalgebra::Matrix3::from_fn(|r, c| {
        // Symmetric by construction up to rounding: the mean of the two halves.
        0.5 * (i[r][c] + i[c][r])
    }));
    let mut axes = eigen.eigenvectors;
    if axes.determinant() < 0.0 {
        axes.column_mut(2).neg_mut();
    }
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(
        &nalgebra::Rotation3::from_matrix_unchecked(axes),
    );
    let moments = eigen.eigenvalues.map(|e| e.max(0.0));
    ([moments[0], moments[1], moments[2]], [q.i, q.j, q.k, q.w])
}

/// The tensor `R diag(moments) R^T` of principal moments along the axes rotated by `axes`
/// (`[x, y, z, w]`): the other way of [`principal_inertia`].
pub(crate) fn principal_tensor(moments: V3, axes: [f64; 4]) -> M3 {
    let frame = Transform {
        translation: ZERO,
        rotation: axes,
    };
    let diag = [
        [moments[0], 0.0, 0.0],
        [0.0, moments[1], 0.0],
        [0.0, 0.0, moments[2]],
    ];
    rotate_inertia(&frame, &diag)
}

/// How far inertia tensor `a` is from `want`: the largest element of the difference over the
/// largest moment on `want`'s diagonal.
pub(crate) fn inertia_difference(a: &M3, want: &M3) -> f64 {
    let scale = (0..3).map(|i| want[i][i].abs()).fold(0.0, f64::max);
    let off = (0..9)
        .map(|k| (a[k / 3][k % 3] - want[k / 3][k % 3]).abs())
        .fold(0.0, f64::max);
    off / scale
}

/// An inertia tensor given in a rotated frame (`frame.rotation`) expressed in the parent frame:
/// `R I R^T`.
pub(crate) fn rotate_inertia(frame: &Transform, inertia: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let cols = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]].map(|e| frame.rotate(e));
    // R's columns are the rotated axes.
    let r = |i: usize, j: usize| cols[j][i];
    let mut out = [[0.0; 3]; 3];
    for (a, row) in out.iter_mut().enumerate() {
        for (b, v) in row.iter_mut().enumerate() {
            let mut sum = 0.0;
            for (k, irow) in inertia.iter().enumerate() {
                for (l, ikl) in irow.iter().enumerate() {
                    sum += r(a, k) * ikl * r(b, l);
                }
            }
            *v = sum;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both branches give the tensor back in the parent frame to f64 rounding, with unit,
    /// right-handed axes: diagonal tensors (rotated frame or not) exactly as given, full ones
    /// (and a diagonal one in a rotated frame that is full in the link frame) decomposed.
    #[test]
    fn principal_inertia_gives_the_tensor_back() {
        let wrist = [
            [1.338e-6, 0.0, 0.0],
            [0.0, 2.39e-7, 0.0],
            [0.0, 0.0, 1.338e-6],
        ];
        let full = [
            [0.004, 0.001, -0.0005],
            [0.001, 0.01, 0.002],
            [-0.0005, 0.002, 0.02],
        ];
        let frames = [
            Transform::IDENTITY,
            Transform::from_xyz_rpy([0.1, 0.0, 0.0], [0.3, -0.7, 1.1]),
            Transform::from_xyz_rpy(ZERO, [0.01, 0.0, 0.0]),
        ];
        for inertia in [wrist, full] {
            for frame in &frames {
                let (moments, axes) = principal_inertia(frame, &inertia);
                let want = rotate_inertia(frame, &inertia);
                let err = inertia_difference(&principal_tensor(moments, axes), &want);
                assert!(err <= 1e-14, "{inertia:?} in {frame:?}: {err:e}");
                let norm: f64 = axes.iter().map(|v| v * v).sum();
                assert!((norm - 1.0).abs() < 1e-14, "{axes:?}");
                assert!(moments.iter().all(|m| *m >= 0.0), "{moments:?}");
            }
        }
        // A diagonal tensor keeps its moments and its frame, bit for bit.
        let frame = &frames[1];
        let (moments, axes) = principal_inertia(frame, &wrist);
        assert_eq!(moments, [1.338e-6, 2.39e-7, 1.338e-6]);
        assert_eq!(axes, frame.rotation);
    }
}
