//! Dual-quaternion skinning (Kavan, Collins, Žára and O'Sullivan 2008) on the CPU: the reference
//! the GPU paths are tested against, beside the linear blending of [`super::skin_vertices`].
//!
//! Each joint's skinning matrix is split as the paper's scale/shear extension does, `M = Q · S`:
//! a rigid part (a unit dual quaternion `Q`) applied after a linear part `S` (scale, shear or a
//! mirror; the identity for joints that only rotate and move). A vertex blends the `S` of its
//! joints linearly and their `Q` as dual quaternions, each one's sign chosen to lie in the same
//! hemisphere as its first influence's (the antipodality fix), then normalises: rotations
//! twist and bend without the volume loss of linear blending.

use super::clip::{Clip, Interpolation};
use super::skeleton::{Skeleton, Skin};
use super::skin_cpu::{one_per_vertex, Influences};
use glam::{Affine3A, Mat3, Mat4, Quat, Vec3, Vec4};

/// How far from the identity a linear part may be and still be left out: its effect on a
/// point is at most this fraction of the point's distance from the joint.
const RIGID_TOLERANCE: f32 = 1e-6;

/// One joint's skinning matrix as a unit dual quaternion after a linear part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointDualQuat {
    /// The rotation, a unit quaternion (x, y, z, w).
    pub real: Vec4,
    /// Half the translation times the rotation: `0.5 · (t, 0) · real`.
    pub dual: Vec4,
    /// What the matrix does before the rigid part (identity without scale or shear).
    pub linear: Mat3,
}

impl JointDualQuat {
    /// The identity: no rotation, no translation, no scale.
    pub const IDENTITY: Self = Self {
        real: Vec4::W,
        dual: Vec4::ZERO,
        linear: Mat3::IDENTITY,
    };

    /// Splits an affine skinning matrix so that `m · p = Q · (linear · p)` for every point.
    pub fn from_matrix(m: &Mat4) -> Self {
        let a = Mat3::from_mat4(*m);
        let rotation = rotation_of(a);
        let translation = m.w_axis.truncate();
        let dual = quat_mul(Vec4::from((translation, 0.0)), Vec4::from(rotation)) * 0.5;
        Self {
            real: Vec4::from(rotation),
            dual,
            linear: Mat3::from_quat(rotation).transpose() * a,
        }
    }
}

/// The rotation of a linear map: its columns made orthonormal (Gram-Schmidt from x), with a
/// mirror left to the linear part; degenerate columns fall back to any perpendicular axis.
fn rotation_of(a: Mat3) -> Quat {
    let flip = if a.determinant() < 0.0 { -1.0 } else { 1.0 };
    let x = (a.x_axis * flip).try_normalize().unwrap_or(Vec3::X);
    let y = (a.y_axis - x * x.dot(a.y_axis))
        .try_normalize()
        .unwrap_or_else(|| x.any_orthonormal_vector());
    Quat::from_mat3(&Mat3::from_cols(x, y, x.cross(y))).normalize()
}

/// True when some skinning matrix of these nodes and skins may have a linear part other than the
/// identity, in some pose of some clip: a node's rest scale or a scale key (or CUBICSPLINE
/// tangent) away from 1 (0 for tangents), or an inverse bind matrix that is not a rotation and a
/// translation. When false, every palette matrix built from them — a skin's joint or a mesh
/// node's world — is rigid and dual quaternions alone carry it (the linear parts are the
/// identity within [`RIGID_TOLERANCE`]). Rotations and translations never scale, and blending
/// unit scales gives unit scales, so no pose is missed.
pub fn palettes_may_scale(skeleton: &Skeleton, skins: &[Skin], clips: &[Clip]) -> bool {
    let unit = |s: Vec3| s.abs_diff_eq(Vec3::ONE, RIGID_TOLERANCE);
    let rest = skeleton.rest.iter().any(|t| !unit(t.scale));
    let keys = clips.iter().flat_map(Clip::scales).any(|track| {
        let values = track.values();
        match track.interpolation() {
            Interpolation::CubicSpline => values.chunks(3).any(|key| {
                let flat = |tangent: Vec3| tangent.abs().max_element() <= RIGID_TOLERANCE;
                !flat(key[0]) || !unit(key[1]) || !flat(key[2])
            }),
            _ => values.iter().any(|&v| !unit(v)),
        }
    });
    let binds = skins
        .iter()
        .flat_map(|s| &s.inverse_bind)
        .any(|m| !is_rigid(m));
    rest || keys || binds
}

/// True when `m`'s linear part is a rotation (orthonormal, not mirrored) within
/// [`RIGID_TOLERANCE`].
fn is_rigid(m: &Affine3A) -> bool {
    let a = Mat3::from(m.matrix3);
    (a.transpose() * a).abs_diff_eq(Mat3::IDENTITY, 2.0 * RIGID_TOLERANCE) && a.determinant() > 0.0
}

/// The Hamilton product of two quaternions stored (x, y, z, w).
fn quat_mul(a: Vec4, b: Vec4) -> Vec4 {
    let (av, bv) = (a.truncate(), b.truncate());
    Vec4::from((a.w * bv + b.w * av + av.cross(bv), a.w * b.w - av.dot(bv)))
}

/// Splits every matrix of a palette ([`JointDualQuat::from_matrix`]) into `out`, one per joint
/// (a length mismatch panics). Allocates nothing.
pub fn dual_quat_palette(palette: &[Mat4], out: &mut [JointDualQuat]) {
    assert_eq!(palette.len(), out.len());
    for (m, o) in palette.iter().zip(out) {
        *o = JointDualQuat::from_matrix(m);
    }
}

/// Skins `positions` and `normals` by dual quaternions into `out_positions` and `out_normals`;
/// every slice has one entry per vertex (a mismatch panics), and influences work as for
/// [`super::skin_vertices`] (weights used as given, weight-0 joints skipped, so only joints with
/// a non-zero weight must be inside `joints`).
///
/// Per vertex: the linear parts blended by weight, then the dual quaternions blended with the
/// antipodality fix against the first influence and normalised; positions take the blended
/// linear part, then the rigid motion; normals the linear part's cofactor matrix (signed as in
/// linear blending), then the blended rotation, renormalised (zero where nothing is left).
/// Allocates nothing.
pub fn skin_vertices_dual_quat(
    joints: &[JointDualQuat],
    sets: &[Influences],
    positions: &[Vec3],
    normals: &[Vec3],
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
) {
    let n = one_per_vertex(sets, positions, normals, out_positions, out_normals);
    for v in 0..n {
        let (mut real, mut dual, mut linear) = (Vec4::ZERO, Vec4::ZERO, Mat3::ZERO);
        let mut pivot = None;
        for set in sets {
            for (&joint, &weight) in set.joints[v].iter().zip(&set.weights[v]) {
                if weight == 0.0 {
                    continue;
                }
                let q = &joints[joint as usize];
                let first = *pivot.get_or_insert(q.real);
                let w = if first.dot(q.real) < 0.0 {
                    -weight
                } else {
                    weight
                };
                real += q.real * w;
                dual += q.dual * w;
                linear += q.linear * weight;
            }
        }
        let length = real.length();
        if length == 0.0 || !length.is_finite() {
            out_positions[v] = Vec3::ZERO;
            out_normals[v] = Vec3::ZERO;
            continue;
        }
        let (real, dual) = (real / length, dual / length);
        let rotation = Quat::from_vec4(real);
        // t = 2 · dual · conjugate(real), the vector part.
        let (rv, dv) = (real.truncate(), dual.truncate());
        let translation = 2.0 * (real.w * dv - dual.w * rv + rv.cross(dv));
        out_positions[v] = rotation * (linear * positions[v]) + translation;
        out_normals[v] = (rotation * (cofactor(&linear) * normals[v])).normalize_or_zero();
    }
}

/// The cofactor matrix (the inverse transpose up to a positive factor), signed so mirrored
/// maps keep normals outward.
fn cofactor(a: &Mat3) -> Mat3 {
    let c = Mat3::from_cols(
        a.y_axis.cross(a.z_axis),
        a.z_axis.cross(a.x_axis),
        a.x_axis.cross(a.y_axis),
    );
    if a.determinant() < 0.0 {
        -c
    } else {
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn skin(palette: &[Mat4], joints: [u16; 4], weights: [f32; 4], p: Vec3) -> (Vec3, Vec3) {
        let mut dq = vec![JointDualQuat::IDENTITY; palette.len()];
        dual_quat_palette(palette, &mut dq);
        let (j, w) = ([joints], [weights]);
        let sets = [Influences {
            joints: &j,
            weights: &w,
        }];
        let (mut out, mut normal) = ([Vec3::ZERO], [Vec3::ZERO]);
        skin_vertices_dual_quat(&dq, &sets, &[p], &[Vec3::Y], &mut out, &mut normal);
        (out[0], normal[0])
    }

    #[test]
    fn one_joint_is_its_matrix_exactly() {
        let m = Mat4::from_scale_rotation_translation(
            Vec3::new(2.0, -0.5, 1.5),
            Quat::from_euler(glam::EulerRot::XYZ, 0.3, -1.2, 2.0),
            Vec3::new(1.0, 2.0, -3.0),
        ) * Mat4::from_cols_array(&[
            1.0, 0.2, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ]);
        let p = Vec3::new(0.3, -0.7, 0.2);
        let (got, _) = skin(&[m], [0; 4], [1.0, 0.0, 0.0, 0.0], p);
        assert!(got.abs_diff_eq(m.transform_point3(p), 1e-5), "{got}");
    }

    #[test]
    fn a_half_twist_keeps_the_radius_where_linear_blending_collapses() {
        // Two joints at the origin, the second turned 170° about the cylinder's axis (+Y).
        let palette = [Mat4::IDENTITY, Mat4::from_rotation_y(170f32.to_radians())];
        let p = Vec3::new(1.0, 0.0, 0.0);
        let (dq, _) = skin(&palette, [0, 1, 0, 0], [0.5, 0.5, 0.0, 0.0], p);
        assert!((dq.length() - 1.0).abs() < 1e-5, "{dq}");
        let linear = (palette[0] * 0.5 + palette[1] * 0.5).transform_point3(p);
        assert!(linear.length() < 0.1, "{linear}");
    }

    #[test]
    fn palettes_scale_with_a_scaled_node_key_or_bind_matrix() {
        use crate::anim::{Timeline, Track, Transform};
        let skeleton = |scale: Vec3| Skeleton {
            parents: vec![crate::anim::NO_PARENT],
            rest: vec![Transform {
                scale,
                ..Transform::IDENTITY
            }],
            rest_weights: vec![Vec::new()],
        };
        let skin = |m: Affine3A| Skin {
            name: None,
            joints: vec![0],
            inverse_bind: vec![m],
        };
        let clip = |keys: Vec<Vec3>| {
            let timeline = Timeline::new(vec![0.0, 1.0]).unwrap();
            let track = Track::new(0, 0, &timeline, Interpolation::Linear, 1, keys).unwrap();
            Clip::new(
                None,
                vec![timeline],
                Vec::new(),
                Vec::new(),
                vec![track],
                Vec::new(),
            )
            .unwrap()
        };
        let rigid = Affine3A::from_rotation_translation(Quat::from_rotation_z(0.7), Vec3::X);
        let unit = clip(vec![Vec3::ONE; 2]);
        assert!(!palettes_may_scale(
            &skeleton(Vec3::ONE),
            &[skin(rigid)],
            std::slice::from_ref(&unit)
        ));
        assert!(palettes_may_scale(
            &skeleton(Vec3::splat(2.0)),
            &[skin(rigid)],
            &[]
        ));
        let mirror = Affine3A::from_scale(Vec3::new(-1.0, 1.0, 1.0));
        assert!(palettes_may_scale(
            &skeleton(Vec3::ONE),
            &[skin(mirror)],
            &[]
        ));
        let keys = clip(vec![Vec3::ONE, Vec3::new(1.0, 1.5, 1.0)]);
        assert!(palettes_may_scale(
            &skeleton(Vec3::ONE),
            &[skin(rigid)],
            &[unit, keys]
        ));
    }

    #[test]
    fn antipodal_quaternions_blend_the_short_way() {
        let palette = [Mat4::IDENTITY, Mat4::from_rotation_z(0.2)];
        let mut dq = vec![JointDualQuat::IDENTITY; 2];
        dual_quat_palette(&palette, &mut dq);
        // The same rotation with its quaternion negated must blend the same.
        let mut flipped = dq.clone();
        flipped[1].real = -flipped[1].real;
        flipped[1].dual = -flipped[1].dual;
        let (j, w) = ([[0u16, 1, 0, 0]], [[0.5f32, 0.5, 0.0, 0.0]]);
        let sets = [Influences {
            joints: &j,
            weights: &w,
        }];
        let (mut a, mut b, mut n) = ([Vec3::ZERO], [Vec3::ZERO], [Vec3::ZERO]);
        skin_vertices_dual_quat(&dq, &sets, &[Vec3::X], &[Vec3::Y], &mut a, &mut n);
        skin_vertices_dual_quat(&flipped, &sets, &[Vec3::X], &[Vec3::Y], &mut b, &mut n);
        assert!(a[0].abs_diff_eq(b[0], 1e-6));
        assert!(a[0].abs_diff_eq(Quat::from_rotation_z(0.1) * Vec3::X, 1e-6));
    }
}
