//! The joint palette: one skinning matrix per joint of a skin.

use super::simd;
use glam::{Affine3A, Mat4};
use std::ops::Range;

/// `out[i] = worlds[joints[i]] × inverse_bind[i]` (glTF §3.7.3.2: the skinned mesh node's own
/// transform takes no part), as column-major 4×4 matrices ready for the GPU: each takes a
/// bind-pose vertex to the model's space.
///
/// `joints` are indices into `worlds`, in marrow's node order (as
/// [`Skin::joints`](super::Skin::joints) holds them); `inverse_bind` and `out` have one entry
/// per joint. A length mismatch or a joint outside `worlds` panics. Allocates nothing.
pub fn palette(joints: &[u32], inverse_bind: &[Affine3A], worlds: &[Affine3A], out: &mut [Mat4]) {
    palette_of(joints, inverse_bind, worlds, out, 0..joints.len());
}

/// [`palette`] for the joints at indices `which` alone, the other matrices of `out` left as they
/// are. Panics as [`palette`] does, and for `which` beyond the joints.
pub(super) fn palette_of(
    joints: &[u32],
    inverse_bind: &[Affine3A],
    worlds: &[Affine3A],
    out: &mut [Mat4],
    which: Range<usize>,
) {
    assert!(inverse_bind.len() == joints.len() && out.len() == joints.len());
    let (joints, inverse_bind, out) = (
        &joints[which.clone()],
        &inverse_bind[which.clone()],
        &mut out[which],
    );
    #[cfg(target_arch = "x86_64")]
    if simd::avx2_fma() {
        // SAFETY: the CPU has AVX2 and FMA.
        return unsafe { palette_fma(joints, inverse_bind, worlds, out) };
    }
    for ((out, &joint), ibm) in out.iter_mut().zip(joints).zip(inverse_bind) {
        *out = Mat4::from(worlds[joint as usize] * *ibm);
    }
}

/// [`palette`] by fused multiply-adds two columns at a time, the fourth row written as
/// (0, 0, 0, 1) by blends.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn palette_fma(joints: &[u32], inverse_bind: &[Affine3A], worlds: &[Affine3A], out: &mut [Mat4]) {
    use std::arch::x86_64::*;
    let zero = _mm256_setzero_ps();
    let last_row = _mm256_set_ps(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for ((out, &joint), ibm) in out.iter_mut().zip(joints).zip(inverse_bind) {
        let [xy, zt] = simd::mul_affine_pairs(&worlds[joint as usize], simd::column_pairs(ibm));
        let matrix = [
            _mm256_blend_ps::<0b1000_1000>(xy, zero),
            _mm256_blend_ps::<0b1000_1000>(zt, last_row),
        ];
        simd::store_pairs(matrix, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn bind_pose_gives_identity() {
        let worlds = [
            Affine3A::from_translation(Vec3::new(0.0, 1.0, 0.0)),
            Affine3A::from_rotation_x(0.7) * Affine3A::from_translation(Vec3::new(0.0, 2.0, 0.0)),
        ];
        let inverse_bind: Vec<Affine3A> = worlds.iter().rev().map(Affine3A::inverse).collect();
        let mut out = [Mat4::ZERO; 2];
        palette(&[1, 0], &inverse_bind, &worlds, &mut out);
        for m in out {
            assert!(m.abs_diff_eq(Mat4::IDENTITY, 1e-6));
        }
    }
}
