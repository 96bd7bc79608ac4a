//! `--reference`: each frame compared, as drawn, with the PNG of the same name in a folder
//! (`frame_0000.png`, … as a PNG sequence capture writes them), whatever the output format, so
//! that the check is of the rendering and not of a lossy encoder.
//!
//! The measure: a pixel's difference is the largest difference of its R, G, B or A byte, from
//! 0 to 255; a frame differs by the largest pixel difference in it. A frame over the threshold
//! gets a difference image beside the outputs: the frame in dim grey, its differing pixels in
//! red, the brighter the larger the difference.

use super::worker::{Frame, Worker};
use super::Format;
use crate::capture::FrameSink;
use crate::output::{write_png, OutputError};
use std::path::{Path, PathBuf};

/// How one frame differs from its reference image.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameDifference {
    /// The frame's index.
    pub index: usize,
    /// The largest channel difference of any pixel, from 0 to 255.
    pub largest: u8,
    /// Pixels with a channel that differs by more than the threshold.
    pub pixels_over: usize,
    /// Pixels in the frame.
    pub pixels: usize,
    /// The difference image written, for a frame over the threshold.
    pub image: Option<PathBuf>,
}

/// A sink that passes every frame on to another and compares it with its reference image on a
/// thread of its own.
pub struct ReferenceCheck {
    inner: Box<dyn FrameSink>,
    worker: Worker<Vec<FrameDifference>>,
    differences: Vec<FrameDifference>,
}

impl ReferenceCheck {
    /// Checks before anything is drawn that `reference` holds an image of `size` for each of
    /// `frames` frames, then passes frames on to `inner`, the sink writing `format` to `out`;
    /// a frame differing by more than `threshold` gets a difference image beside `out`.
    pub fn new(
        inner: Box<dyn FrameSink>,
        reference: &Path,
        threshold: u8,
        frames: usize,
        size: (u32, u32),
        out: &Path,
        format: Format,
    ) -> Result<Self, OutputError> {
        check_references(reference, frames, size)?;
        let reference = reference.to_path_buf();
        let out = out.to_path_buf();
        let worker = Worker::spawn(
            "reference check",
            Vec::new(),
            move |found: &mut Vec<FrameDifference>, frame: Frame| {
                let path = reference_image(&reference, frame.index);
                let expected = read_rgba(&path)?;
                let mut difference = compare(frame.index, &frame.rgba, &expected, threshold);
                if difference.largest > threshold {
                    let image = difference_image_path(&out, format, frame.index);
                    write_png(
                        &image,
                        frame.size,
                        &difference_image(&frame.rgba, &expected, threshold),
                    )?;
                    difference.image = Some(image);
                }
                if difference.largest > 0 {
                    found.push(difference);
                }
                Ok(())
            },
        );
        Ok(Self {
            inner,
            worker,
            differences: Vec::new(),
        })
    }

    /// The frames that differ at all from their references, in order, once the capture has
    /// finished.
    pub fn differences(&self) -> &[FrameDifference] {
        &self.differences
    }

    fn join(&mut self) -> Result<(), OutputError> {
        if let Some(found) = self.worker.join() {
            self.differences = found?;
        }
        Ok(())
    }
}

impl FrameSink for ReferenceCheck {
    fn frame(&mut self, index: usize, size: (u32, u32), rgba: Vec<u8>) {
        self.worker.send(index, size, rgba.clone());
        self.inner.frame(index, size, rgba);
    }

    fn failed(&self) -> bool {
        self.inner.failed() || self.worker.failed()
    }

    fn finish(&mut self) -> Result<(), OutputError> {
        let stored = self.inner.finish();
        let compared = self.join();
        stored.and(compared)
    }

    fn abandon(&mut self) -> Result<(), OutputError> {
        let stored = self.inner.abandon();
        let compared = self.join();
        stored.and(compared)
    }
}

/// Fails unless `dir` holds a readable reference image of `size` for each of `frames` frames;
/// quick (it reads their headers), so that a capture can check before it makes anything.
pub fn check_references(dir: &Path, frames: usize, size: (u32, u32)) -> Result<(), OutputError> {
    for index in 0..frames {
        let path = reference_image(dir, index);
        let found = image_size(&path)?;
        if found != size {
            return Err(OutputError::ReferenceSize {
                path,
                found,
                expected: size,
            });
        }
    }
    Ok(())
}

/// The reference for frame `index`: `frame_0000.png`, … in `dir`.
fn reference_image(dir: &Path, index: usize) -> PathBuf {
    dir.join(format!("frame_{index:04}.png"))
}

/// Where frame `index`'s difference image goes: `frame_0003.diff.png` in a PNG sequence's
/// folder, `NAME.frame_0003.diff.png` beside a single file `NAME.EXT`.
fn difference_image_path(out: &Path, format: Format, index: usize) -> PathBuf {
    if format.is_sequence() {
        out.join(format!("frame_{index:04}.diff.png"))
    } else {
        let stem = out
            .file_stem()
            .map_or_else(|| "out".into(), |s| s.to_string_lossy().into_owned());
        out.with_file_name(format!("{stem}.frame_{index:04}.diff.png"))
    }
}

fn decoder(path: &Path) -> Result<png::Reader<std::io::BufReader<std::fs::File>>, OutputError> {
    let file = std::fs::File::open(path).map_err(|_| OutputError::NoReference {
        path: path.to_path_buf(),
    })?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    decoder
        .read_info()
        .map_err(|source| OutputError::Reference {
            path: path.to_path_buf(),
            source,
        })
}

fn image_size(path: &Path) -> Result<(u32, u32), OutputError> {
    let reader = decoder(path)?;
    let info = reader.info();
    Ok((info.width, info.height))
}

/// The image at `path` as RGBA8, whatever its PNG colour type.
fn read_rgba(path: &Path) -> Result<Vec<u8>, OutputError> {
    let error = |source| OutputError::Reference {
        path: path.to_path_buf(),
        source,
    };
    let mut reader = decoder(path)?;
    let mut pixels = vec![0; reader.output_buffer_size().unwrap_or(0)];
    let info = reader.next_frame(&mut pixels).map_err(error)?;
    pixels.truncate(info.buffer_size());
    Ok(match info.color_type {
        png::ColorType::Rgba => pixels,
        png::ColorType::Rgb => pixels
            .chunks_exact(3)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect(),
        png::ColorType::GrayscaleAlpha => pixels
            .chunks_exact(2)
            .flat_map(|p| [p[0], p[0], p[0], p[1]])
            .collect(),
        // Grayscale; indexed images arrive expanded to RGB or RGBA.
        _ => pixels.iter().flat_map(|&g| [g, g, g, 255]).collect(),
    })
}

/// The largest channel difference of each pixel.
fn pixel_differences<'a>(frame: &'a [u8], expected: &'a [u8]) -> impl Iterator<Item = u8> + 'a {
    frame
        .chunks_exact(4)
        .zip(expected.chunks_exact(4))
        .map(|(p, q)| {
            p.iter()
                .zip(q)
                .map(|(a, b)| a.abs_diff(*b))
                .max()
                .unwrap_or(0)
        })
}

fn compare(index: usize, frame: &[u8], expected: &[u8], threshold: u8) -> FrameDifference {
    let (mut largest, mut pixels_over) = (0, 0);
    for d in pixel_differences(frame, expected) {
        largest = largest.max(d);
        pixels_over += usize::from(d > threshold);
    }
    FrameDifference {
        index,
        largest,
        pixels_over,
        pixels: frame.len() / 4,
        image: None,
    }
}

fn difference_image(frame: &[u8], expected: &[u8], threshold: u8) -> Vec<u8> {
    pixel_differences(frame, expected)
        .zip(frame.chunks_exact(4))
        .flat_map(|(d, p)| {
            if d > threshold {
                [128 + d / 2, 0, 0, 255]
            } else {
                let grey = ((p[0] as u16 * 2 + p[1] as u16 * 5 + p[2] as u16) / 24) as u8;
                [grey, grey, grey, 255]
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_differs_by_its_largest_channel_difference() {
        let frame = [10, 20, 30, 255, 0, 0, 0, 0, 200, 200, 200, 255];
        let expected = [10, 20, 30, 255, 0, 0, 0, 7, 190, 200, 230, 255];
        let d = compare(4, &frame, &expected, 7);
        assert_eq!((d.index, d.largest, d.pixels_over, d.pixels), (4, 30, 1, 3));
        let image = difference_image(&frame, &expected, 7);
        assert_eq!(&image[8..12], [143, 0, 0, 255], "the pixel over 7 is red");
        assert_eq!(image[4..7], [0, 0, 0], "the one within it is grey");
    }

    #[test]
    fn difference_images_go_beside_the_outputs() {
        assert_eq!(
            difference_image_path(Path::new("out"), Format::Png, 3),
            Path::new("out/frame_0003.diff.png")
        );
        assert_eq!(
            difference_image_path(Path::new("a/clip.mp4"), Format::Mp4, 12),
            Path::new("a/clip.frame_0012.diff.png")
        );
    }
}
