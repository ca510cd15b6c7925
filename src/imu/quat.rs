//! Small quaternion and 3 × 3 matrix helpers on plain arrays, shared by the orientation filters.
//!
//! Quaternions are `[w, x, y, z]` (Hamilton product); `rotate(q, v)` computes q ⊗ (0, v) ⊗ q̄, so a quaternion
//! that maps sensor coordinates to earth coordinates takes a sensor-frame vector to the earth frame. Matrices are
//! row-major `[f64; 9]`.

pub(crate) type Quat = [f64; 4];
pub(crate) type Vec3 = [f64; 3];
pub(crate) type Mat3 = [f64; 9];

pub(crate) const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

/// q1 ⊗ q2.
#[inline]
pub(crate) fn mul(a: &Quat, b: &Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// The conjugate (the inverse of a unit quaternion).
#[inline]
pub(crate) fn conj(q: &Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

/// q ⊗ (0, v) ⊗ q̄ for a unit quaternion q, written as R(q) v.
#[inline]
pub(crate) fn rotate(q: &Quat, v: &Vec3) -> Vec3 {
    let r = matrix(q);
    mat_vec(&r, v)
}

/// The rotation matrix R(q) of a unit quaternion (row-major).
#[inline]
pub(crate) fn matrix(q: &Quat) -> Mat3 {
    let [w, x, y, z] = *q;
    [
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    ]
}

/// The unit quaternion of a rotation matrix (Shepperd's method: the largest of w², x², y², z² is taken first,
/// so the result is accurate for every rotation). The returned quaternion has w ≥ 0.
pub(crate) fn from_matrix(r: &Mat3) -> Quat {
    let (m00, m01, m02, m10, m11, m12, m20, m21, m22) = (r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]);
    let trace = m00 + m11 + m22;
    let q = if trace >= m00.max(m11).max(m22) {
        let s = 2.0 * (1.0 + trace).sqrt();
        [0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s]
    } else if m00 >= m11 && m00 >= m22 {
        let s = 2.0 * (1.0 + m00 - m11 - m22).sqrt();
        [(m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s]
    } else if m11 >= m22 {
        let s = 2.0 * (1.0 + m11 - m00 - m22).sqrt();
        [(m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s]
    } else {
        let s = 2.0 * (1.0 + m22 - m00 - m11).sqrt();
        [(m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s]
    };
    let q = normalized4(&q);
    if q[0] < 0.0 { [-q[0], -q[1], -q[2], -q[3]] } else { q }
}

#[inline]
pub(crate) fn norm3(v: &Vec3) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[inline]
pub(crate) fn norm4(q: &Quat) -> f64 {
    (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt()
}

/// `v / |v|`, or `v` unchanged when |v| is below machine epsilon.
#[inline]
pub(crate) fn normalized3(v: &Vec3) -> Vec3 {
    let n = norm3(v);
    if n < f64::EPSILON { *v } else { [v[0] / n, v[1] / n, v[2] / n] }
}

/// `q / |q|`, or `q` unchanged when |q| is below machine epsilon.
#[inline]
pub(crate) fn normalized4(q: &Quat) -> Quat {
    let n = norm4(q);
    if n < f64::EPSILON { *q } else { [q[0] / n, q[1] / n, q[2] / n, q[3] / n] }
}

#[inline]
pub(crate) fn cross(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// [cos(δ/2), 0, 0, sin(δ/2)] ⊗ q: q followed by a rotation of δ (rad) about the earth's vertical axis.
#[inline]
pub(crate) fn apply_heading(q: &Quat, delta: f64) -> Quat {
    let (s, c) = (delta / 2.0).sin_cos();
    [c * q[0] - s * q[3], c * q[1] - s * q[2], c * q[2] + s * q[1], c * q[3] + s * q[0]]
}

#[inline]
pub(crate) fn mat_vec(m: &Mat3, v: &Vec3) -> Vec3 {
    [
        m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
        m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
        m[6] * v[0] + m[7] * v[1] + m[8] * v[2],
    ]
}

/// a · b.
pub(crate) fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            out[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
        }
    }
    out
}

pub(crate) fn transpose(a: &Mat3) -> Mat3 {
    [a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]]
}

pub(crate) fn scaled_identity(s: f64) -> Mat3 {
    [s, 0.0, 0.0, 0.0, s, 0.0, 0.0, 0.0, s]
}

/// The inverse by the adjugate, or `None` when |det| ≤ machine epsilon.
pub(crate) fn mat_inv(m: &Mat3) -> Option<Mat3> {
    let c00 = m[4] * m[8] - m[5] * m[7];
    let c01 = m[5] * m[6] - m[3] * m[8];
    let c02 = m[3] * m[7] - m[4] * m[6];
    let det = m[0] * c00 + m[1] * c01 + m[2] * c02;
    if det.abs() <= f64::EPSILON {
        return None;
    }
    let adj = [
        c00,
        m[2] * m[7] - m[1] * m[8],
        m[1] * m[5] - m[2] * m[4],
        c01,
        m[0] * m[8] - m[2] * m[6],
        m[2] * m[3] - m[0] * m[5],
        c02,
        m[1] * m[6] - m[0] * m[7],
        m[0] * m[4] - m[1] * m[3],
    ];
    Some(adj.map(|a| a / det))
}

/// Wraps an angle into [−π, π] by at most one turn (enough for the sum of two angles in that range).
#[inline]
pub(crate) fn wrap_once(a: f64) -> f64 {
    use std::f64::consts::PI;
    if a > PI {
        a - 2.0 * PI
    } else if a < -PI {
        a + 2.0 * PI
    } else {
        a
    }
}
