//! Local to world: one forward pass over nodes stored parent before child.
//!
//! World transforms are affine (TRS products never project), so they are kept as 3×4
//! [`Affine3A`]: a quarter fewer multiplies per node than full 4×4 matrices.

use super::simd;
use super::transform::Transform;
use glam::Affine3A;
use std::ops::Range;

/// The parent index of a root node.
pub const NO_PARENT: u32 = u32::MAX;

/// `worlds[i] = worlds[parents[i]] × locals[i]`, roots take their local matrix: world here is
/// the model's space, the space the scene's root nodes are placed in.
///
/// Every parent index must be smaller than its child's (the importer orders nodes so; checked
/// only in debug builds, a release build reads whatever the parent's slot holds); the three
/// slices have one entry per node, and a length mismatch panics. Allocates nothing.
pub fn local_to_world(parents: &[u32], locals: &[Transform], worlds: &mut [Affine3A]) {
    local_to_world_of(parents, locals, worlds, 0..parents.len());
}

/// [`local_to_world`] for `nodes` alone, the others' worlds left as they are: a parent outside
/// `nodes` must hold its world already. Panics as [`local_to_world`] does, and for `nodes`
/// beyond the slices.
pub(super) fn local_to_world_of(
    parents: &[u32],
    locals: &[Transform],
    worlds: &mut [Affine3A],
    nodes: Range<usize>,
) {
    assert!(locals.len() == parents.len() && worlds.len() == parents.len());
    assert!(nodes.end <= parents.len());
    #[cfg(target_arch = "x86_64")]
    if simd::avx2_fma() {
        // SAFETY: the CPU has AVX2 and FMA.
        return unsafe { local_to_world_fma(parents, locals, worlds, nodes) };
    }
    local_to_world_baseline(parents, locals, worlds, nodes);
}

/// [`local_to_world_of`] in baseline x86-64 (or the target's own) instructions.
fn local_to_world_baseline(
    parents: &[u32],
    locals: &[Transform],
    worlds: &mut [Affine3A],
    nodes: Range<usize>,
) {
    for i in nodes {
        let local = locals[i].to_affine();
        worlds[i] = match parents[i] {
            NO_PARENT => local,
            p => {
                debug_assert!((p as usize) < i, "node {i} comes before its parent {p}");
                worlds[p as usize] * local
            }
        };
    }
}

/// [`local_to_world_of`] with AVX2 encodings and the parent product by fused multiply-adds,
/// two columns at a time.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn local_to_world_fma(
    parents: &[u32],
    locals: &[Transform],
    worlds: &mut [Affine3A],
    nodes: Range<usize>,
) {
    use std::arch::x86_64::_mm256_set_m128;
    for i in nodes {
        let local = locals[i].to_affine();
        match parents[i] {
            NO_PARENT => worlds[i] = local,
            p => {
                debug_assert!((p as usize) < i, "node {i} comes before its parent {p}");
                let [x, y, z] = [
                    local.matrix3.x_axis,
                    local.matrix3.y_axis,
                    local.matrix3.z_axis,
                ];
                let t = local.translation;
                let local = [
                    _mm256_set_m128(y.into(), x.into()),
                    _mm256_set_m128(t.into(), z.into()),
                ];
                let world = simd::mul_affine_pairs(&worlds[p as usize], local);
                // Column by column, as a child reads them back (a 16-byte load from half of a
                // 32-byte store forwards less well).
                simd::store_columns(world, &mut worlds[i]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};

    #[test]
    fn chains_multiply_parent_first() {
        let parents = [NO_PARENT, 0, 1];
        let locals = [
            Transform {
                translation: Vec3::new(1.0, 0.0, 0.0),
                rotation: Quat::from_rotation_z(std::f32::consts::FRAC_PI_2),
                scale: Vec3::ONE,
            },
            Transform {
                translation: Vec3::new(2.0, 0.0, 0.0),
                ..Transform::IDENTITY
            },
            Transform {
                scale: Vec3::splat(3.0),
                ..Transform::IDENTITY
            },
        ];
        let mut worlds = [Affine3A::ZERO; 3];
        local_to_world(&parents, &locals, &mut worlds);
        // The child's +2 x is turned by the root's quarter turn into +2 y.
        let origin = worlds[1].transform_point3(Vec3::ZERO);
        assert!(origin.abs_diff_eq(Vec3::new(1.0, 2.0, 0.0), 1e-6));
        let tip = worlds[2].transform_point3(Vec3::X);
        assert!(tip.abs_diff_eq(Vec3::new(1.0, 5.0, 0.0), 1e-5));
        assert_eq!(worlds[0], locals[0].to_affine());
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_fma_kernel_agrees_with_the_baseline() {
        if !simd::avx2_fma() {
            return;
        }
        let n = 40;
        let parents: Vec<u32> = (0..n as u32)
            .map(|i| if i % 7 == 0 { NO_PARENT } else { i / 2 })
            .collect();
        let locals: Vec<Transform> = (0..n)
            .map(|i| {
                let f = i as f32;
                Transform {
                    translation: Vec3::new(f.sin(), 0.3 * f, -f.cos()),
                    rotation: Quat::from_euler(glam::EulerRot::XYZ, 0.1 * f, -0.2 * f, 0.05 * f),
                    scale: Vec3::new(1.0 + 0.01 * f, 0.9, 1.1),
                }
            })
            .collect();
        let (mut a, mut b) = (vec![Affine3A::ZERO; n], vec![Affine3A::ZERO; n]);
        local_to_world_baseline(&parents, &locals, &mut a, 0..n);
        // SAFETY: checked above.
        unsafe { local_to_world_fma(&parents, &locals, &mut b, 0..n) };
        for (a, b) in a.iter().zip(&b) {
            assert!(a.abs_diff_eq(*b, 1e-5), "{a} vs {b}");
        }
    }
}
