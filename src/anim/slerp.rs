//! Spherical linear interpolation of unit quaternions along the shorter arc.
//!
//! For key pairs less than 120° apart (|dot| ≥ 0.5, nearly every pair in real clips) the
//! coefficients sin((1-u)θ)/sin θ and sin(uθ)/sin θ come from David Eberly's polynomial in cos θ
//! ("A Fast and Accurate Algorithm for Computing SLERP", 2011), whose error there stays below
//! 1e-6; wider pairs take the trigonometric formula. Either way the result equals true slerp to
//! within f32 rounding, at a fraction of the cost of acos and two sines.

use glam::{Quat, Vec4};

const TERMS: usize = 8;
/// Eberly's correction of the last term, which folds the truncated tail of the series into it.
const TAIL: f32 = 1.852_981_1;
const U: [f32; TERMS] = {
    let mut u = [0.0; TERMS];
    let mut i = 0;
    while i < TERMS {
        let k = (i + 1) as f32;
        u[i] = 1.0 / (k * (2.0 * k + 1.0));
        i += 1;
    }
    u[TERMS - 1] *= TAIL;
    u
};
const V: [f32; TERMS] = {
    let mut v = [0.0; TERMS];
    let mut i = 0;
    while i < TERMS {
        let k = (i + 1) as f32;
        v[i] = k / (2.0 * k + 1.0);
        i += 1;
    }
    v[TERMS - 1] *= TAIL;
    v
};

/// sin(s·θ) / sin θ for cos θ = `cos_theta`, by the polynomial series.
#[inline(always)]
fn series(s: f32, cos_theta: f32) -> f32 {
    let xm1 = cos_theta - 1.0;
    let s2 = s * s;
    let mut acc = 1.0;
    let mut i = TERMS;
    while i > 0 {
        i -= 1;
        acc = 1.0 + (U[i] * s2 - V[i]) * xm1 * acc;
    }
    s * acc
}

/// Short-path slerp from `a` (u = 0) to `b` (u = 1), normalised.
#[inline]
pub fn slerp(a: Quat, b: Quat, u: f32) -> Quat {
    let a = Vec4::from(a);
    let mut b = Vec4::from(b);
    let mut cos_theta = a.dot(b);
    if cos_theta < 0.0 {
        b = -b;
        cos_theta = -cos_theta;
    }
    let (wa, wb) = if cos_theta >= 0.5 {
        (series(1.0 - u, cos_theta), series(u, cos_theta))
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
        for step in 0..=180 {
            let angle = (step as f32).to_radians() * 2.0;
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
