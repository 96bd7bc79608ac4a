//! The per-frame matrix kernels' instruction set, chosen once per process: the shipped binary
//! targets baseline x86-64 (SSE2), so AVX2 and FMA, where the CPU has them, are reached through
//! `#[target_feature]` functions that [`avx2_fma`] selects.

#[cfg(target_arch = "x86_64")]
use glam::Affine3A;
#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;
use std::sync::OnceLock;

/// True when this CPU runs AVX2 and FMA (found on the first call, then remembered).
pub fn avx2_fma() -> bool {
    static FOUND: OnceLock<bool> = OnceLock::new();
    *FOUND.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}

/// The instruction set the matrix kernels use here: `"avx2+fma"` or `"baseline"`.
pub fn kernel_isa() -> &'static str {
    if avx2_fma() {
        "avx2+fma"
    } else {
        "baseline"
    }
}

/// `a` (its three axes and translation) times the point or direction `v` (w ignored), plus
/// `start`: one multiply-add per axis.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn transform_fma(a: &[__m128; 4], v: __m128, start: __m128) -> __m128 {
    let x = _mm_permute_ps::<0b00_00_00_00>(v);
    let y = _mm_permute_ps::<0b01_01_01_01>(v);
    let z = _mm_permute_ps::<0b10_10_10_10>(v);
    _mm_fmadd_ps(a[2], z, _mm_fmadd_ps(a[1], y, _mm_fmadd_ps(a[0], x, start)))
}

/// An affine transform's columns: x, y and z axes, translation (w lanes unspecified).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) fn columns(a: &Affine3A) -> [__m128; 4] {
    [
        a.matrix3.x_axis.into(),
        a.matrix3.y_axis.into(),
        a.matrix3.z_axis.into(),
        a.translation.into(),
    ]
}

/// The columns of `a × b`, both affine, by fused multiply-adds (w lanes unspecified). Callers
/// must have checked [`avx2_fma`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(super) fn mul_affine_fma(a: &[__m128; 4], b: &[__m128; 4]) -> [__m128; 4] {
    let zero = _mm_setzero_ps();
    [
        transform_fma(a, b[0], zero),
        transform_fma(a, b[1], zero),
        transform_fma(a, b[2], zero),
        transform_fma(a, b[3], a[3]),
    ]
}
