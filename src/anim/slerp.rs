//! Spherical linear interpolation of unit quaternions along the shorter arc.
//!
//! The weights sin((1-u)θ)/sin θ and sin(uθ)/sin θ come from David Eberly's polynomial in
//! cos θ ("A Fast and Accurate Algorithm for Computing SLERP", 2011), truncated to as few terms
//! as the angle between the keys allows, with the tail correction of the last term refitted for
//! each range: two terms for |dot| ≥ 0.97 (keys less than about 28° apart, nearly every pair in
//! real clips), four for |dot| ≥ 0.8 (74°); the error stays below 1e-7, under f32 rounding.
//! Wider pairs take the trigonometric formula. Both weights are computed in one vector, so a
//! rotation costs a few multiply-adds instead of acos and two sines.

use glam::{Mat4, Quat, Vec4};

/// Eberly's coefficients u_k = 1 / (k (2k + 1)) and v_k = k / (2k + 1), k = 1..N, with the
/// last pair scaled by `tail` to stand in for the terms left out.
const fn coefficients<const N: usize>(tail: f32) -> ([f32; N], [f32; N]) {
    let mut u = [0.0; N];
    let mut v = [0.0; N];
    let mut i = 0;
    while i < N {
        let k = (i + 1) as f32;
        u[i] = 1.0 / (k * (2.0 * k + 1.0));
        v[i] = k / (2.0 * k + 1.0);
        i += 1;
    }
    u[N - 1] *= tail;
    v[N - 1] *= tail;
    (u, v)
}

/// Two terms, fitted for cos θ in [0.97, 1].
const NEAR: ([f32; 2], [f32; 2]) = coefficients::<2>(1.012);
const NEAR_FROM: f32 = 0.97;
/// Four terms, fitted for cos θ in [0.8, 1].
const WIDE: ([f32; 4], [f32; 4]) = coefficients::<4>(1.0928);
const WIDE_FROM: f32 = 0.8;

/// `s · Σ`, the series for sin(sθ)/sin θ, lane by lane, with `xm1` = cos θ - 1 per lane.
#[inline(always)]
fn series<const N: usize>(terms: &([f32; N], [f32; N]), s: Vec4, xm1: Vec4) -> Vec4 {
    let s2 = s * s;
    let mut acc = Vec4::ONE;
    let mut i = N;
    while i > 0 {
        i -= 1;
        acc = Vec4::ONE + (s2 * terms.0[i] - Vec4::splat(terms.1[i])) * xm1 * acc;
    }
    s * acc
}

/// Short-path slerp from `a` (u = 0) to `b` (u = 1), normalised: where `a · b < 0`, `b` is
/// negated first (the same rotation), so the path takes the shorter way between the two
/// orientations. `a` and `b` should be unit quaternions;
/// `u` should lie in `[0, 1]`. The ends give the keys up to rounding (not bit for bit: the
/// sampler returns stored keys itself). Allocates nothing.
#[inline]
pub fn slerp(a: Quat, b: Quat, u: f32) -> Quat {
    let a = Vec4::from(a);
    let mut b = Vec4::from(b);
    let mut cos_theta = a.dot(b);
    if cos_theta < 0.0 {
        b = -b;
        cos_theta = -cos_theta;
    }
    // Both weights at once: lane x is 1 - u, lane y is u.
    let s = Vec4::new(1.0 - u, u, 0.0, 0.0);
    let xm1 = Vec4::splat(cos_theta - 1.0);
    let (wa, wb) = if cos_theta >= NEAR_FROM {
        let w = series(&NEAR, s, xm1);
        (w.x, w.y)
    } else if cos_theta >= WIDE_FROM {
        let w = series(&WIDE, s, xm1);
        (w.x, w.y)
    } else {
        let theta = cos_theta.acos();
        let inv_sin = 1.0 / theta.sin();
        (
            ((1.0 - u) * theta).sin() * inv_sin,
            (u * theta).sin() * inv_sin,
        )
    };
    Quat::from_vec4((a * wa + b * wb).normalize())
}

/// Four slerps at once, one per lane of `u`, laid out across lanes as ozz-animation does, so
/// one pass of the series serves four tracks. `None` when a pair is too far apart for the
/// polynomial (`|a · b| < 0.8` in any lane: rotations about 74° apart); the caller then takes
/// [`slerp`] lane by lane.
/// Each lane agrees with [`slerp`] within 2e-6.
#[inline]
pub fn slerp4(a: [Quat; 4], b: [Quat; 4], u: Vec4) -> Option<[Quat; 4]> {
    let rows = |q: [Quat; 4]| {
        let m = Mat4::from_cols(q[0].into(), q[1].into(), q[2].into(), q[3].into()).transpose();
        [m.x_axis, m.y_axis, m.z_axis, m.w_axis]
    };
    let r = slerp4_rows(&rows(a), &rows(b), u)?;
    let r = Mat4::from_cols(r[0], r[1], r[2], r[3]).transpose();
    Some([
        Quat::from_vec4(r.x_axis),
        Quat::from_vec4(r.y_axis),
        Quat::from_vec4(r.z_axis),
        Quat::from_vec4(r.w_axis),
    ])
}

/// [`slerp4`] on quaternions already spread over rows: `a[0]` holds the x of the four, `a[1]`
/// the y, and so on; the result comes in the same rows.
#[inline(always)]
pub(super) fn slerp4_rows(a: &[Vec4; 4], b: &[Vec4; 4], u: Vec4) -> Option<[Vec4; 4]> {
    let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    let sign = Vec4::select(dot.cmplt(Vec4::ZERO), Vec4::NEG_ONE, Vec4::ONE);
    let cos_theta = dot * sign;
    let xm1 = cos_theta - Vec4::ONE;
    let nearest = cos_theta.min_element();
    let (wa, wb) = if nearest >= NEAR_FROM {
        (series(&NEAR, Vec4::ONE - u, xm1), series(&NEAR, u, xm1))
    } else if nearest >= WIDE_FROM {
        (series(&WIDE, Vec4::ONE - u, xm1), series(&WIDE, u, xm1))
    } else {
        return None;
    };
    let wb = wb * sign;
    let x = a[0] * wa + b[0] * wb;
    let y = a[1] * wa + b[1] * wb;
    let z = a[2] * wa + b[2] * wb;
    let w = a[3] * wa + b[3] * wb;
    let inv_len = (x * x + y * y + z * z + w * w).sqrt().recip();
    Some([x * inv_len, y * inv_len, z * inv_len, w * inv_len])
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn reference(a: Quat, b: Quat, u: f64) -> [f64; 4] {
        let a: [f64; 4] = Vec4::from(a).to_array().map(f64::from);
        let mut b: [f64; 4] = Vec4::from(b).to_array().map(f64::from);
        let mut d: f64 = (0..4).map(|i| a[i] * b[i]).sum();
        if d < 0.0 {
            b = b.map(|x| -x);
            d = -d;
        }
        let d = d.min(1.0);
        let theta = d.acos();
        let (wa, wb) = if theta < 1e-12 {
            (1.0 - u, u)
        } else {
            (
                ((1.0 - u) * theta).sin() / theta.sin(),
                (u * theta).sin() / theta.sin(),
            )
        };
        let r: [f64; 4] = std::array::from_fn(|i| a[i] * wa + b[i] * wb);
        let n = r.iter().map(|x| x * x).sum::<f64>().sqrt();
        r.map(|x| x / n)
    }

    #[test]
    fn matches_trigonometric_slerp_over_all_angles() {
        let axis = Vec3::new(0.3, -0.8, 0.52).normalize();
        let a = Quat::from_axis_angle(Vec3::new(1.0, 0.2, 0.0).normalize(), 0.4);
        for step in 0..=720 {
            let angle = (step as f32 * 0.5).to_radians();
            let b = Quat::from_axis_angle(axis, angle) * a;
            for k in 0..=16 {
                let u = k as f32 / 16.0;
                let got = slerp(a, b, u).to_array();
                let want = reference(a, b, u as f64);
                for i in 0..4 {
                    assert!(
                        (got[i] as f64 - want[i]).abs() < 2e-6,
                        "angle {angle} u {u}: {got:?} vs {want:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn four_lanes_match_one_at_a_time() {
        let axis = Vec3::new(-0.2, 0.9, 0.4).normalize();
        for step in 0..60 {
            let base = Quat::from_axis_angle(Vec3::X, step as f32 * 0.1);
            let a = [base, -base, base, Quat::from_rotation_z(0.3)];
            let b = [
                Quat::from_axis_angle(axis, 0.01 * step as f32) * base,
                Quat::from_axis_angle(axis, 0.02 * step as f32) * base,
                -(Quat::from_axis_angle(axis, 0.005 * step as f32) * base),
                Quat::from_rotation_z(0.3 + 0.01 * step as f32),
            ];
            let u = Vec4::new(0.1, 0.5, 0.9, 0.33);
            match slerp4(a, b, u) {
                Some(four) => {
                    for i in 0..4 {
                        let one = slerp(a[i], b[i], u[i]);
                        assert!(
                            four[i].abs_diff_eq(one, 2e-6),
                            "{step} {i}: {} vs {one}",
                            four[i]
                        );
                    }
                }
                None => assert!(
                    step as f32 * 0.02 > 0.6,
                    "{step}: fell back though keys are close"
                ),
            }
        }
    }

    #[test]
    fn takes_the_short_path() {
        let a = Quat::from_rotation_z(0.0);
        let b = -Quat::from_rotation_z(0.5);
        let mid = slerp(a, b, 0.5);
        let want = Quat::from_rotation_z(0.25);
        assert!(mid.dot(want).abs() > 1.0 - 1e-6 && mid.dot(want) > 0.0);
    }

    #[test]
    fn ends_are_the_keys() {
        let a = Quat::from_rotation_y(0.3);
        let b = Quat::from_rotation_x(1.1);
        assert!(slerp(a, b, 0.0).dot(a) > 1.0 - 1e-7);
        assert!(slerp(a, b, 1.0).dot(b) > 1.0 - 1e-7);
    }
}
