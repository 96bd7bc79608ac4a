//! Reference linear-blend skinning on the CPU, the oracle the GPU path is tested against, and
//! the choice between it and dual quaternions.
//!
//! Each vertex blends its palette matrices by weight (up to two sets of four influences);
//! positions take the blended matrix, normals its cofactor matrix (the inverse transpose up to a
//! positive scale, so non-uniform scale and mirroring shade correctly), renormalised.

use glam::{Mat3, Mat4, Vec3};

/// How a vertex blends the matrices of its joints.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SkinningMethod {
    /// Linear blending of the matrices ([`skin_vertices`]): glTF's own definition.
    #[default]
    Linear,
    /// Dual quaternions ([`super::skin_vertices_dual_quat`]): no volume lost where joints twist.
    DualQuaternion,
}

impl SkinningMethod {
    /// The method's name on the command line and in reports (`linear`, `dual-quaternion`).
    pub fn name(self) -> &'static str {
        match self {
            SkinningMethod::Linear => "linear",
            SkinningMethod::DualQuaternion => "dual-quaternion",
        }
    }
}

/// One set of four joint influences per vertex (glTF `JOINTS_n` / `WEIGHTS_n`), borrowed; a
/// model's sets come from [`Primitive::influence_views`](crate::model::Primitive::influence_views).
#[derive(Clone, Copy, Debug)]
pub struct Influences<'a> {
    /// Per vertex, four indices into the skin's joints (and so into its palette).
    pub joints: &'a [[u16; 4]],
    /// Per vertex, the four weights of those joints.
    pub weights: &'a [[f32; 4]],
}

/// The normal matrix of `m`: cofactors of its upper 3×3, signed so mirrored matrices keep their
/// normals pointing outwards.
fn normal_matrix(m: &Mat4) -> Mat3 {
    let a = Mat3::from_mat4(*m);
    let cofactor = Mat3::from_cols(
        a.y_axis.cross(a.z_axis),
        a.z_axis.cross(a.x_axis),
        a.x_axis.cross(a.y_axis),
    );
    if a.determinant() < 0.0 {
        -cofactor
    } else {
        cofactor
    }
}

/// The vertex count, after checking that every stream and influence set has one entry per
/// vertex (a mismatch panics).
pub(super) fn one_per_vertex(
    sets: &[Influences],
    positions: &[Vec3],
    normals: &[Vec3],
    out_positions: &[Vec3],
    out_normals: &[Vec3],
) -> usize {
    let n = positions.len();
    assert!(normals.len() == n && out_positions.len() == n && out_normals.len() == n);
    assert!(sets
        .iter()
        .all(|s| s.joints.len() == n && s.weights.len() == n));
    n
}

/// Skins `positions` and `normals` with `palette` into `out_positions` and `out_normals`;
/// every slice has one entry per vertex (a mismatch panics).
///
/// Each vertex takes `Σ weight × palette[joint]` over all its sets. Joints with weight 0 are
/// skipped, so only joints with a non-zero weight must be inside `palette` (one outside
/// panics). The weights are used as given: the importers make them sum to 1. The input is in
/// the mesh's bind-pose space, the output in the palette's (the model's) space; output normals
/// are normalised, or zero where the blended matrix leaves them no direction. Allocates
/// nothing.
pub fn skin_vertices(
    palette: &[Mat4],
    sets: &[Influences],
    positions: &[Vec3],
    normals: &[Vec3],
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
) {
    let n = one_per_vertex(sets, positions, normals, out_positions, out_normals);
    for v in 0..n {
        let mut blended = Mat4::ZERO;
        for set in sets {
            for (&joint, &weight) in set.joints[v].iter().zip(&set.weights[v]) {
                if weight != 0.0 {
                    blended += palette[joint as usize] * weight;
                }
            }
        }
        out_positions[v] = blended.transform_point3(positions[v]);
        out_normals[v] = (normal_matrix(&blended) * normals[v]).normalize_or_zero();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blends_two_joints_halfway() {
        let palette = [
            Mat4::IDENTITY,
            Mat4::from_translation(Vec3::new(0.0, 2.0, 0.0)),
        ];
        let joints = [[0, 1, 0, 0]];
        let weights = [[0.5, 0.5, 0.0, 0.0]];
        let sets = [Influences {
            joints: &joints,
            weights: &weights,
        }];
        let mut p = [Vec3::ZERO];
        let mut n = [Vec3::ZERO];
        skin_vertices(&palette, &sets, &[Vec3::X], &[Vec3::Y], &mut p, &mut n);
        assert_eq!(p[0], Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(n[0], Vec3::Y);
    }

    #[test]
    fn eight_influences_use_both_sets() {
        let palette: Vec<Mat4> = (0..8)
            .map(|j| Mat4::from_translation(Vec3::new(j as f32, 0.0, 0.0)))
            .collect();
        let j0 = [[0, 1, 2, 3]];
        let j1 = [[4, 5, 6, 7]];
        let w = [[0.125; 4]];
        let sets = [
            Influences {
                joints: &j0,
                weights: &w,
            },
            Influences {
                joints: &j1,
                weights: &w,
            },
        ];
        let mut p = [Vec3::ZERO];
        let mut n = [Vec3::ZERO];
        skin_vertices(&palette, &sets, &[Vec3::ZERO], &[Vec3::Z], &mut p, &mut n);
        assert!((p[0].x - 3.5).abs() < 1e-6);
    }

    #[test]
    fn normals_use_the_inverse_transpose() {
        // Squash x by 4: a 45° normal in the xy plane must tilt towards x.
        let palette = [Mat4::from_scale(Vec3::new(0.25, 1.0, 1.0))];
        let joints = [[0, 0, 0, 0]];
        let weights = [[1.0, 0.0, 0.0, 0.0]];
        let sets = [Influences {
            joints: &joints,
            weights: &weights,
        }];
        let mut p = [Vec3::ZERO];
        let mut n = [Vec3::ZERO];
        let normal = Vec3::new(1.0, 1.0, 0.0).normalize();
        skin_vertices(&palette, &sets, &[Vec3::ZERO], &[normal], &mut p, &mut n);
        let want = Vec3::new(4.0, 1.0, 0.0).normalize();
        assert!(n[0].abs_diff_eq(want, 1e-6), "{:?}", n[0]);
    }
}
