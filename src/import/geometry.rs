//! Geometry every importer derives the same way, whatever the format: node matrices split
//! into translation, rotation and scale, and normals for meshes that have none.

use crate::anim::Transform;
use crate::model::Topology;
use glam::{Mat3, Mat4, Quat, Vec3, Vec4};

/// Splits an affine T·R·S matrix (glTF §5.25: a node matrix must be decomposable), including
/// ones that scale some axes to zero; `None` for shear, projection or a bad last row. The 3×3
/// part and the translation are checked each against its own magnitude.
pub(super) fn decompose(m: &Mat4) -> Option<Transform> {
    if !m.row(3).abs_diff_eq(Vec4::W, 1e-6) {
        return None;
    }
    let basis = Mat3::from_mat4(*m);
    let columns = [basis.x_axis, basis.y_axis, basis.z_axis];
    let mut scale = Vec3::from_array(columns.map(Vec3::length));
    let size = scale.max_element();
    let present = columns.map(|c| c.length() > 1e-6 * size.max(f32::MIN_POSITIVE));
    let unit = |i: usize| columns[i] / scale[i];
    // Directions of the axes, completing zero-scaled ones to a right-handed frame.
    let axes = match present {
        [true, true, true] => [unit(0), unit(1), unit(2)],
        [false, true, true] => [unit(1).cross(unit(2)), unit(1), unit(2)],
        [true, false, true] => [unit(0), unit(2).cross(unit(0)), unit(2)],
        [true, true, false] => [unit(0), unit(1), unit(0).cross(unit(1))],
        _ => {
            // One axis or none left: the rotation that carries that axis onto its column.
            let Some(i) = present.iter().position(|&p| p) else {
                return Some(Transform {
                    translation: m.w_axis.truncate(),
                    rotation: Quat::IDENTITY,
                    scale: Vec3::ZERO,
                });
            };
            let rotation = Quat::from_rotation_arc(Vec3::AXES[i], unit(i));
            let frame = Mat3::from_quat(rotation);
            [frame.x_axis, frame.y_axis, frame.z_axis]
        }
    };
    let mut frame = Mat3::from_cols(axes[0], axes[1], axes[2]);
    if frame.determinant() < 0.0 {
        // A mirror: fold it into a negative x scale.
        scale.x = -scale.x;
        frame.x_axis = -frame.x_axis;
    }
    let rotation = Quat::from_mat3(&frame).normalize();
    let t = Transform {
        translation: m.w_axis.truncate(),
        rotation,
        scale,
    };
    let rebuilt = t.to_mat4();
    let fits = Mat3::from_mat4(rebuilt).abs_diff_eq(basis, 1e-4 * size.max(1e-30))
        && rebuilt
            .w_axis
            .abs_diff_eq(m.w_axis, 1e-5 * m.w_axis.abs().max_element().max(1.0));
    fits.then_some(t)
}

/// Area-weighted vertex normals from the triangles; +Z where a vertex touches no face.
pub(super) fn face_normals(
    positions: &[Vec3],
    topology: Topology,
    indices: Option<&[u32]>,
) -> Vec<Vec3> {
    let mut sums = vec![Vec3::ZERO; positions.len()];
    if topology == Topology::Triangles {
        let count = indices.map_or(positions.len(), <[u32]>::len);
        let at = |i: usize| indices.map_or(i, |x| x[i] as usize);
        for t in 0..count / 3 {
            let [a, b, c] = [at(3 * t), at(3 * t + 1), at(3 * t + 2)];
            let n = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
            sums[a] += n;
            sums[b] += n;
            sums[c] += n;
        }
    }
    sums.into_iter()
        .map(|n| n.try_normalize().unwrap_or(Vec3::Z))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trs(t: [f32; 3], r: Quat, s: [f32; 3]) -> Mat4 {
        Mat4::from_scale_rotation_translation(Vec3::from(s), r, Vec3::from(t))
    }

    #[test]
    fn decomposes_rotation_scale_and_mirrors() {
        let r = Quat::from_euler(glam::EulerRot::ZYX, 0.4, -1.0, 2.2);
        for s in [[1.0, 2.0, 3.0], [-1.0, 1.0, 1.0], [0.5, -2.0, 1.0]] {
            let m = trs([1.0, -2.0, 30.0], r, s);
            let t = decompose(&m).unwrap();
            assert!(t.to_mat4().abs_diff_eq(m, 1e-5), "{s:?}");
        }
    }

    #[test]
    fn zero_scales_are_transforms_too() {
        let r = Quat::from_rotation_y(0.7);
        for s in [[0.0, 0.0, 0.0], [1.0, 0.0, 2.0], [0.0, 0.0, 3.0]] {
            let m = trs([4.0, 5.0, 6.0], r, s);
            let t = decompose(&m).unwrap();
            assert!(t.to_mat4().abs_diff_eq(m, 1e-5), "{s:?}: {t:?}");
        }
    }

    #[test]
    fn shear_is_refused_even_beside_a_large_translation() {
        let mut m = Mat4::IDENTITY;
        m.y_axis.x = 0.5;
        assert!(decompose(&m).is_none());
        m.w_axis = glam::Vec4::new(10000.0, 1.0, 0.0, 1.0);
        assert!(decompose(&m).is_none());
        let mut projective = Mat4::IDENTITY;
        projective.x_axis.w = 0.1;
        assert!(decompose(&projective).is_none());
    }

    #[test]
    fn generated_normals_face_counter_clockwise() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert_eq!(
            face_normals(&p, Topology::Triangles, None),
            vec![Vec3::Z; 3]
        );
    }
}
