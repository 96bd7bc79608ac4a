//! Reference morphing on the CPU (glTF 2.0 §3.7.2.2): a stream's morphed value is its base
//! value plus every target's delta times that target's weight. Runs before skinning; the GPU
//! paths mirror it in `morphing.glsl`.

use glam::Vec3;

/// Writes `base + Σ weight × deltas` into `out`, one entry per vertex; targets whose weight is
/// 0 are skipped. Every slice has one entry per vertex (a mismatch panics). Allocates nothing.
pub fn morph_vertices<'a>(
    base: &[Vec3],
    targets: impl IntoIterator<Item = (f32, &'a [Vec3])>,
    out: &mut [Vec3],
) {
    assert_eq!(base.len(), out.len());
    out.copy_from_slice(base);
    for (weight, deltas) in targets {
        if weight == 0.0 {
            continue;
        }
        assert_eq!(deltas.len(), out.len());
        for (o, &d) in out.iter_mut().zip(deltas) {
            *o += d * weight;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adds_weighted_deltas_and_skips_zero_weights() {
        let base = [Vec3::ZERO, Vec3::X];
        let up = [Vec3::Y, Vec3::Y];
        let bad = [Vec3::NAN];
        let mut out = [Vec3::ZERO; 2];
        morph_vertices(&base, [(0.5, &up[..]), (0.0, &bad[..])], &mut out);
        assert_eq!(out, [Vec3::new(0.0, 0.5, 0.0), Vec3::new(1.0, 0.5, 0.0)]);
    }
}
