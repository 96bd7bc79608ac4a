//! Transparent frames read back with straight alpha. Blending (source alpha over, alpha by
//! `1 − source alpha`) onto a clear of alpha below 1 leaves each pixel's linear colour
//! premultiplied by its coverage, and multisample resolves average such pixels as they are;
//! the sRGB target then stores that premultiplied colour sRGB-encoded. Dividing by alpha in
//! linear light, not on the encoded bytes, gives the straight colour image files expect, for
//! any coverage and any sample count.

/// Turns RGBA8 pixels whose colour is sRGB-encoded linear colour premultiplied by alpha into
/// sRGB-encoded straight colour. Opaque pixels are left as they are; fully transparent ones
/// become (0, 0, 0, 0).
pub fn premultiplied_to_straight(rgba: &mut [u8]) {
    let decode = srgb_to_linear_table();
    for pixel in rgba.chunks_exact_mut(4) {
        match pixel[3] {
            255 => {}
            0 => pixel.copy_from_slice(&[0, 0, 0, 0]),
            a => {
                let alpha = f32::from(a) / 255.0;
                for c in &mut pixel[..3] {
                    let straight = (decode[*c as usize] / alpha).min(1.0);
                    *c = linear_to_srgb_byte(straight);
                }
            }
        }
    }
}

fn srgb_to_linear_table() -> &'static [f32; 256] {
    static TABLE: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|i| {
            let c = i as f32 / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        })
    })
}

fn linear_to_srgb_byte(linear: f32) -> u8 {
    let c = if linear <= 0.003_130_8 {
        linear * 12.92
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    };
    (c * 255.0).round().clamp(0.0, 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_divides_out_in_linear_light() {
        // A colour of linear 0.5 (sRGB byte 188) at a quarter coverage (alpha 64) is stored as
        // the sRGB encoding of 0.5 × 64/255 (99); straight again it is 188 to within the 8-bit
        // store's rounding, where dividing the byte would give 99 × 255/64, clamped to 255.
        let mut rgba = [99, 188, 255, 64, 1, 2, 3, 255, 50, 60, 70, 0];
        premultiplied_to_straight(&mut rgba);
        assert!(rgba[0].abs_diff(188) <= 1, "{}", rgba[0]);
        assert_eq!(rgba[1], 255, "over-bright premultiplied values are clamped");
        assert_eq!(rgba[3], 64);
        assert_eq!(rgba[4..8], [1, 2, 3, 255], "opaque pixels untouched");
        assert_eq!(rgba[8..12], [0, 0, 0, 0]);
        for byte in 0..=255u8 {
            let linear = srgb_to_linear_table()[byte as usize];
            assert_eq!(linear_to_srgb_byte(linear), byte, "round trip of {byte}");
        }
    }
}
