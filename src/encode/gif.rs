//! An animated GIF through the `gif` crate: a 256-colour palette made by NeuQuant
//! (`color_quant`), one for the file or one per frame ([`Palette`]), pixels under half
//! coverage mapped to a transparent index reserved for them, frame delays in hundredths of a
//! second that add up to the capture's frame rate.

use super::worker::{Frame, Worker};
use crate::capture::FrameSink;
use crate::output::{check_writable, OutputError, PendingFile};
use color_quant::NeuQuant;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

type GifEncoder = gif::Encoder<BufWriter<File>>;

/// How the palette is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Palette {
    /// Each frame its own, trained on a tenth of its pixels: follows colours that come and go,
    /// at the cost of training every frame.
    PerFrame,
    /// One for the file, trained on every pixel of the first frame: what `capture` writes.
    Global,
}

/// NeuQuant's sampling factor for a palette per frame: 10, its authors' balance of speed and
/// quality. The global palette is trained once, on every pixel of the first frame (factor 1):
/// see "GIF palettes" in docs/PERFORMANCE.md.
const FRAME_SAMPLING: i32 = 10;

/// Alpha from which a pixel is drawn rather than transparent (GIF transparency is one bit).
const OPAQUE_FROM: u8 = 128;

/// The frames of a capture as one looping GIF, quantised and compressed on a thread of its
/// own and renamed into place when the last frame is in.
pub struct Gif {
    path: PathBuf,
    worker: Worker<State>,
    pending: Option<PendingFile>,
}

struct State {
    path: PathBuf,
    file: Option<BufWriter<File>>,
    encoder: Option<GifEncoder>,
    /// The global palette's quantiser, when there is one.
    global: Option<Quantiser>,
    palette: Palette,
    fps: f32,
    transparent: bool,
}

impl Gif {
    /// Starts `path` for frames at `fps` frames per second; `transparent` reserves an index
    /// for transparent pixels.
    pub fn new(
        path: &Path,
        fps: f32,
        transparent: bool,
        palette: Palette,
    ) -> Result<Self, OutputError> {
        check_writable(path)?;
        let pending = PendingFile::new(path);
        let file = pending.create().map_err(|source| OutputError::File {
            path: path.to_path_buf(),
            source,
        })?;
        let state = State {
            path: path.to_path_buf(),
            file: Some(file),
            encoder: None,
            global: None,
            palette,
            fps,
            transparent,
        };
        Ok(Self {
            path: path.to_path_buf(),
            worker: Worker::spawn("gif encoder", state, State::store),
            pending: Some(pending),
        })
    }
}

impl State {
    fn store(&mut self, frame: Frame) -> Result<(), OutputError> {
        let gif_error = |path: &Path| {
            let path = path.to_path_buf();
            move |source| OutputError::Gif { path, source }
        };
        let (width, height) = (frame.size.0 as u16, frame.size.1 as u16);
        if self.encoder.is_none() {
            let file = self.file.take().expect("the file until the first frame");
            let global = match self.palette {
                Palette::Global => {
                    let q = Quantiser::train(&frame.rgba, self.transparent, 1);
                    let palette = q.palette();
                    self.global = Some(q);
                    palette
                }
                Palette::PerFrame => Vec::new(),
            };
            let mut encoder =
                gif::Encoder::new(file, width, height, &global).map_err(gif_error(&self.path))?;
            encoder
                .set_repeat(gif::Repeat::Infinite)
                .map_err(gif_error(&self.path))?;
            self.encoder = Some(encoder);
        }
        let local;
        let (quantiser, palette) = match &self.global {
            Some(q) => (q, None),
            None => {
                local = Quantiser::train(&frame.rgba, self.transparent, FRAME_SAMPLING);
                (&local, Some(local.palette()))
            }
        };
        let indices = quantiser.indices(&frame.rgba);
        let gif_frame = gif::Frame {
            width,
            height,
            delay: delay(frame.index, self.fps),
            // A transparent frame replaces the one before instead of being laid over it.
            dispose: if self.transparent {
                gif::DisposalMethod::Background
            } else {
                gif::DisposalMethod::Keep
            },
            transparent: quantiser.transparent,
            palette,
            buffer: indices.into(),
            ..gif::Frame::default()
        };
        let encoder = self.encoder.as_mut().expect("made above");
        encoder
            .write_frame(&gif_frame)
            .map_err(gif_error(&self.path))
    }
}

/// Hundredths of a second frame `index` lasts: the rounded end time minus the rounded start
/// time, so that the delays add up to the frame rate (30 fps: 3, 4, 3, 3, 4, 3, …).
fn delay(index: usize, fps: f32) -> u16 {
    let at = |i: usize| (i as f64 * 100.0 / f64::from(fps)).round();
    (at(index + 1) - at(index)).clamp(1.0, u16::MAX as f64) as u16
}

/// A palette for the opaque pixels, with one more index for the transparent ones when asked.
struct Quantiser {
    neuquant: Option<NeuQuant>,
    colours: usize,
    transparent: Option<u8>,
}

impl Quantiser {
    /// `sampling` is NeuQuant's: 1 trains on every pixel, 30 on one in 30.
    fn train(rgba: &[u8], transparent: bool, sampling: i32) -> Self {
        let opaque: Vec<u8> = rgba
            .chunks_exact(4)
            .filter(|p| p[3] >= OPAQUE_FROM)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect();
        let colours = if transparent { 255 } else { 256 };
        Self {
            neuquant: (!opaque.is_empty()).then(|| NeuQuant::new(sampling, colours, &opaque)),
            colours,
            transparent: transparent.then_some(colours as u8),
        }
    }

    /// `colours` RGB entries, then the transparent one (black).
    fn palette(&self) -> Vec<u8> {
        let mut palette = match &self.neuquant {
            Some(nq) => nq.color_map_rgb(),
            None => vec![0; self.colours * 3],
        };
        if self.transparent.is_some() {
            palette.extend([0, 0, 0]);
        }
        palette
    }

    fn indices(&self, rgba: &[u8]) -> Vec<u8> {
        rgba.chunks_exact(4)
            .map(|p| match (&self.neuquant, self.transparent) {
                (_, Some(t)) if p[3] < OPAQUE_FROM => t,
                (Some(nq), _) => nq.index_of(&[p[0], p[1], p[2], 255]) as u8,
                (None, _) => 0,
            })
            .collect()
    }
}

impl FrameSink for Gif {
    fn frame(&mut self, index: usize, size: (u32, u32), rgba: Vec<u8>) {
        self.worker.send(index, size, rgba);
    }

    fn failed(&self) -> bool {
        self.worker.failed()
    }

    fn finish(&mut self) -> Result<(), OutputError> {
        let Some(state) = self.worker.join() else {
            return Ok(());
        };
        let path = self.path.clone();
        let mut state = state?;
        let file_error = |source| OutputError::File {
            path: path.clone(),
            source,
        };
        if let Some(encoder) = state.encoder.take() {
            let mut file = encoder.into_inner().map_err(|source| OutputError::Gif {
                path: path.clone(),
                source,
            })?;
            std::io::Write::flush(&mut file).map_err(file_error)?;
        }
        let pending = self.pending.take().expect("finished once");
        pending.commit().map_err(file_error)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_add_up_to_the_frame_rate() {
        let delays: Vec<u16> = (0..6).map(|i| delay(i, 30.0)).collect();
        assert_eq!(delays, [3, 4, 3, 3, 4, 3]);
        let total: u32 = (0..300).map(|i| delay(i, 30.0) as u32).sum();
        assert_eq!(total, 1000);
        assert_eq!(delay(0, 10.0), 10);
        assert_eq!(
            delay(0, 1000.0),
            1,
            "never 0, which players read as 'as fast as you like'"
        );
    }

    #[test]
    fn transparent_pixels_get_their_own_index() {
        // Black opaque pixels and transparent ones must not share an index.
        let mut rgba = Vec::new();
        for i in 0..64u8 {
            rgba.extend([0, 0, 0, 255]);
            rgba.extend([i * 4, 255 - i * 4, 128, 255]);
            rgba.extend([0, 0, 0, 0]);
            rgba.extend([9, 9, 9, 100]);
        }
        let q = Quantiser::train(&rgba, true, 1);
        let indices = q.indices(&rgba);
        let t = q.transparent.unwrap();
        assert_eq!(t, 255);
        assert_eq!(q.palette().len(), 256 * 3);
        for (i, px) in indices.iter().enumerate() {
            assert_eq!(*px == t, i % 4 >= 2, "pixel {i}");
        }
    }
}
