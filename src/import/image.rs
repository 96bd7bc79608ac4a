//! Images: the encoded bytes an importer found, read and decoded (PNG, JPEG) into RGBA8 pixels
//! once, at import, so that the renderer only uploads. An image that cannot be read or decoded
//! keeps the reason, for the renderer's warning; it never fails the import.

use super::io_problem;
use crate::model::{Image, ImageSource, Pixels};
use std::sync::Arc;

/// The largest image side accepted (Vulkan guarantees 4096; marrow refuses more than this to
/// bound memory before decoding).
const MAX_SIDE: u32 = 16384;

/// The image `source` names, decoded.
pub(super) fn image(name: Option<String>, mime_type: Option<String>, source: ImageSource) -> Image {
    let pixels = read(&source).and_then(|bytes| decode(&bytes)).map(Arc::new);
    Image {
        name,
        mime_type,
        source,
        pixels,
    }
}

/// Decodes a PNG or JPEG (by content, whatever the MIME type says) to RGBA8.
fn decode(bytes: &[u8]) -> Result<Pixels, String> {
    let too_big = |w: u32, h: u32| {
        (w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE)
            .then(|| format!("{w}x{h} pixels is outside 1 to {MAX_SIDE} a side"))
    };
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = decoder.read_info().map_err(|e| format!("bad PNG: {e}"))?;
        let (w, h) = (reader.info().width, reader.info().height);
        if let Some(e) = too_big(w, h) {
            return Err(e);
        }
        let size = reader
            .output_buffer_size()
            .ok_or_else(|| "bad PNG: no size".to_string())?;
        let mut buf = vec![0; size];
        let frame = reader
            .next_frame(&mut buf)
            .map_err(|e| format!("bad PNG: {e}"))?;
        buf.truncate(frame.buffer_size());
        let rgba = match frame.color_type {
            png::ColorType::Rgba => buf,
            png::ColorType::Rgb => buf
                .chunks_exact(3)
                .flat_map(|p| [p[0], p[1], p[2], 255])
                .collect(),
            png::ColorType::GrayscaleAlpha => buf
                .chunks_exact(2)
                .flat_map(|p| [p[0], p[0], p[0], p[1]])
                .collect(),
            png::ColorType::Grayscale => buf.iter().flat_map(|&g| [g, g, g, 255]).collect(),
            png::ColorType::Indexed => return Err("bad PNG: palette not expanded".into()),
        };
        return Ok(Pixels {
            width: w,
            height: h,
            rgba,
        });
    }
    if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        use zune_core::colorspace::ColorSpace;
        use zune_core::options::DecoderOptions;
        let options = DecoderOptions::default()
            .jpeg_set_out_colorspace(ColorSpace::RGBA)
            .set_max_width(MAX_SIDE as usize)
            .set_max_height(MAX_SIDE as usize);
        let mut decoder = zune_jpeg::JpegDecoder::new_with_options(bytes, options);
        decoder
            .decode_headers()
            .map_err(|e| format!("bad JPEG: {e:?}"))?;
        let (w, h) = decoder
            .dimensions()
            .ok_or_else(|| "bad JPEG: no size".to_string())?;
        if let Some(e) = too_big(w as u32, h as u32) {
            return Err(e);
        }
        let rgba = decoder.decode().map_err(|e| format!("bad JPEG: {e:?}"))?;
        if rgba.len() != w * h * 4 {
            return Err("bad JPEG: short image data".into());
        }
        return Ok(Pixels {
            width: w as u32,
            height: h as u32,
            rgba,
        });
    }
    Err("neither PNG nor JPEG".into())
}

/// The encoded bytes of `source`.
fn read(source: &ImageSource) -> Result<Vec<u8>, String> {
    match source {
        ImageSource::Embedded(bytes) => Ok(bytes.to_vec()),
        ImageSource::File(path) => std::fs::read(path).map_err(|e| io_problem(&e)),
        ImageSource::Unreadable(why) => Err(why.clone()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(width: u32, height: u32, color: png::ColorType, data: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(color);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().unwrap();
        writer.write_image_data(data).unwrap();
        writer.finish().unwrap();
        out
    }

    #[test]
    fn widens_every_png_colour_type_to_rgba() {
        let rgb = decode(&png(2, 1, png::ColorType::Rgb, &[1, 2, 3, 4, 5, 6])).unwrap();
        assert_eq!((rgb.width, rgb.height), (2, 1));
        assert_eq!(rgb.rgba, [1, 2, 3, 255, 4, 5, 6, 255]);
        let grey = decode(&png(1, 1, png::ColorType::GrayscaleAlpha, &[7, 8])).unwrap();
        assert_eq!(grey.rgba, [7, 7, 7, 8]);
    }

    #[test]
    fn keeps_the_reason_an_image_is_unusable() {
        let missing = image(None, None, ImageSource::File("/nonexistent/a.png".into()));
        assert_eq!(missing.pixels.unwrap_err(), "no such file");
        let garbage = image(None, None, ImageSource::Embedded(Arc::from(&b"GIF89a"[..])));
        assert_eq!(garbage.pixels.unwrap_err(), "neither PNG nor JPEG");
        let truncated = png(4, 4, png::ColorType::Rgba, &[0; 64]);
        let cut = image(
            None,
            None,
            ImageSource::Embedded(Arc::from(&truncated[..40])),
        );
        assert!(cut.pixels.unwrap_err().starts_with("bad PNG"));
    }
}
