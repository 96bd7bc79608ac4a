//! An animated PNG file through the `png` crate's APNG support: RGBA, sRGB, each frame
//! replacing the last (so transparent pixels stay transparent), looping forever.

use super::fraction;
use super::worker::Worker;
use crate::capture::FrameSink;
use crate::output::{check_writable, OutputError, PendingFile};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

type PngWriter = png::Writer<BufWriter<File>>;

/// The frames of a capture as one APNG file (one frame: a plain PNG), encoded on a thread of
/// its own and renamed into place when the last frame is in.
pub struct Apng {
    path: PathBuf,
    // Before `pending`, so that dropping an unfinished one ends the writing before the file goes.
    worker: Worker<PngWriter>,
    pending: Option<PendingFile>,
}

impl Apng {
    /// Starts `path` for `frames` frames of `size` at `fps` frames per second.
    pub fn new(
        path: &Path,
        size: (u32, u32),
        frames: usize,
        fps: f32,
    ) -> Result<Self, OutputError> {
        check_writable(path)?;
        let image_error = |source| OutputError::Image {
            path: path.to_path_buf(),
            source,
        };
        let pending = PendingFile::new(path);
        let file = pending.create().map_err(|source| OutputError::File {
            path: path.to_path_buf(),
            source,
        })?;
        let mut encoder = png::Encoder::new(file, size.0, size.1);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        if frames > 1 {
            let frames = u32::try_from(frames).unwrap_or(u32::MAX);
            encoder.set_animated(frames, 0).map_err(image_error)?;
            // A frame lasts 1/fps seconds.
            let (num, den) = fraction(f64::from(fps), u16::MAX as u32);
            encoder
                .set_frame_delay(den as u16, num as u16)
                .map_err(image_error)?;
            encoder
                .set_blend_op(png::BlendOp::Source)
                .map_err(image_error)?;
            encoder
                .set_dispose_op(png::DisposeOp::None)
                .map_err(image_error)?;
        }
        let writer = encoder.write_header().map_err(image_error)?;
        let at = path.to_path_buf();
        let worker = Worker::spawn("apng encoder", writer, move |writer, frame| {
            writer
                .write_image_data(&frame.rgba)
                .map_err(|source| OutputError::Image {
                    path: at.clone(),
                    source,
                })
        });
        Ok(Self {
            path: path.to_path_buf(),
            pending: Some(pending),
            worker,
        })
    }
}

impl FrameSink for Apng {
    fn frame(&mut self, index: usize, size: (u32, u32), rgba: Vec<u8>) {
        self.worker.send(index, size, rgba);
    }

    fn failed(&self) -> bool {
        self.worker.failed()
    }

    fn finish(&mut self) -> Result<(), OutputError> {
        let Some(writer) = self.worker.join() else {
            return Ok(());
        };
        let image_error = |source| OutputError::Image {
            path: self.path.clone(),
            source,
        };
        writer?.finish().map_err(image_error)?;
        let pending = self.pending.take().expect("finished once");
        pending.commit().map_err(|source| OutputError::File {
            path: self.path.clone(),
            source,
        })
    }

    fn abandon(&mut self) -> Result<(), OutputError> {
        let stored = self.worker.join();
        self.pending = None;
        match stored {
            Some(Err(e)) => Err(e),
            _ => Ok(()),
        }
    }
}
