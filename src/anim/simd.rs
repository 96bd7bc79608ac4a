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

// The kernels read and write affine transforms and 4×4 matrices as 16 floats, four columns of
// four lanes each (an affine column's w lane unspecified).
#[cfg(target_arch = "x86_64")]
const _: () =
    assert!(std::mem::size_of::<Affine3A>() == 64 && std::mem::size_of::<glam::Mat4>() == 64);

/// An affine transform's columns in pairs: (x axis, y axis) and (z axis, translation).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(super) fn column_pairs(a: &Affine3A) -> [__m256; 2] {
    let p = (a as *const Affine3A).cast::<f32>();
    // SAFETY: an Affine3A is 16 floats (checked above), so both 8-float reads are inside it.
    unsafe { [_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8))] }
}

/// Column pairs as [`column_pairs`] returns them, stored as `out`'s 16 floats.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(super) fn store_pairs<T>(pairs: [__m256; 2], out: &mut T) {
    const { assert!(std::mem::size_of::<T>() == 64) };
    let p = (out as *mut T).cast::<f32>();
    // SAFETY: `out` is 16 floats' worth of bytes, both 8-float writes inside it; the callers'
    // types (Affine3A, Mat4) are plain floats, valid for any bits.
    unsafe {
        _mm256_storeu_ps(p, pairs[0]);
        _mm256_storeu_ps(p.add(8), pairs[1]);
    }
}

/// Column pairs as [`column_pairs`] returns them, stored as `out`'s four columns one by one.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(super) fn store_columns(pairs: [__m256; 2], out: &mut Affine3A) {
    let p = (out as *mut Affine3A).cast::<f32>();
    // SAFETY: an Affine3A is four 16-byte columns, aligned to 16.
    unsafe {
        _mm_store_ps(p, _mm256_castps256_ps128(pairs[0]));
        _mm_store_ps(p.add(4), _mm256_extractf128_ps::<1>(pairs[0]));
        _mm_store_ps(p.add(8), _mm256_castps256_ps128(pairs[1]));
        _mm_store_ps(p.add(12), _mm256_extractf128_ps::<1>(pairs[1]));
    }
}

/// The columns of `a × b`, both affine, in pairs as [`column_pairs`] gives `b`'s: two columns
/// per 256-bit multiply-add, `a`'s columns broadcast to both halves. Each column is summed in
/// the order x, y, z (then translation) by fused multiply-adds. Callers must have checked
/// [`avx2_fma`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(super) fn mul_affine_pairs(a: &Affine3A, b: [__m256; 2]) -> [__m256; 2] {
    let p = (a as *const Affine3A).cast::<__m128>();
    // SAFETY: an Affine3A is four 16-byte columns, aligned to 16.
    let [x, y, z, t] = unsafe { [0, 1, 2, 3].map(|i| _mm256_broadcast_ps(&*p.add(i))) };
    let translation_only = _mm256_blend_ps::<0xF0>(_mm256_setzero_ps(), t);
    let column = |b: __m256, start: __m256| {
        let sum = _mm256_fmadd_ps(x, _mm256_permute_ps::<0b00_00_00_00>(b), start);
        let sum = _mm256_fmadd_ps(y, _mm256_permute_ps::<0b01_01_01_01>(b), sum);
        _mm256_fmadd_ps(z, _mm256_permute_ps::<0b10_10_10_10>(b), sum)
    };
    [
        column(b[0], _mm256_setzero_ps()),
        column(b[1], translation_only),
    ]
}
