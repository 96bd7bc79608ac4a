//! Output formats: the [`crate::capture::FrameSink`]s that store a capture's frames as a PNG
//! sequence, an animated PNG, a GIF, or an MP4 or WebM video through the `ffmpeg` program, and
//! the check that compares frames with reference images.
//!
//! Owns how frames become files: palettes, frame delays, the ffmpeg command line, and keeping
//! the encoding beside the rendering (each sink works on threads of its own, fed through a short
//! queue). Every file goes through [`crate::output`], so it is written whole or not at all.
//! Knows nothing of Vulkan or of what the frames show.

mod apng;
mod ffmpeg;
mod gif;
mod png_sequence;
mod reference;
mod worker;

pub use apng::Apng;
pub use ffmpeg::Video;
pub use gif::{Gif, Palette as GifPalette};
pub use png_sequence::PngSequence;
pub use reference::{check_references, FrameDifference, ReferenceCheck};

use crate::output::OutputError;
use std::path::Path;

/// A way of storing a capture's frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `frame_0000.png`, `frame_0001.png`, … in a folder.
    Png,
    /// One animated PNG file (a plain PNG when there is one frame).
    Apng,
    /// One animated GIF, 256 colours, a transparent index for transparent pixels.
    Gif,
    /// H.264 in MP4, yuv420p, through ffmpeg.
    Mp4,
    /// VP9 in WebM, yuv420p (yuva420p when transparent), through ffmpeg.
    Webm,
}

impl Format {
    /// Every format, in the order the help lists them.
    pub const ALL: [Format; 5] = [
        Format::Png,
        Format::Apng,
        Format::Gif,
        Format::Mp4,
        Format::Webm,
    ];

    /// The name `--format` takes.
    pub fn name(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Apng => "apng",
            Format::Gif => "gif",
            Format::Mp4 => "mp4",
            Format::Webm => "webm",
        }
    }

    /// Whether transparent pixels survive it.
    pub fn carries_alpha(self) -> bool {
        self != Format::Mp4
    }

    /// Whether the output is a folder of files, one per frame, rather than one file.
    pub fn is_sequence(self) -> bool {
        self == Format::Png
    }

    /// The format for `out`: `chosen` when given (a format's own extension on `out` must
    /// agree), else the one its extension names (`.png` and `.apng` are animated PNG files,
    /// `.gif`, `.mp4`, `.webm`), else a PNG sequence in the folder `out` (any other name, such as
    /// `frames` or `walk_0.25`, and any existing folder).
    pub fn of(out: &Path, chosen: Option<Format>) -> Result<Format, OutputError> {
        let extension = out
            .extension()
            .filter(|_| !out.is_dir())
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        let named = match extension.as_deref() {
            Some("png") if chosen == Some(Format::Png) => None,
            Some("png" | "apng") => Some(Format::Apng),
            Some("gif") => Some(Format::Gif),
            Some("mp4") => Some(Format::Mp4),
            Some("webm") => Some(Format::Webm),
            _ => None,
        };
        match (chosen, named) {
            (Some(asked), Some(named)) if asked != named => Err(OutputError::FormatMismatch {
                path: out.to_path_buf(),
                named: named.name(),
                asked: asked.name(),
            }),
            (Some(format), _) | (None, Some(format)) => Ok(format),
            (None, None) => Ok(Format::Png),
        }
    }
}

impl Format {
    /// [`str::parse`] for a command-line parser.
    pub fn from_str_arg(s: &str) -> Result<Self, String> {
        s.parse()
    }
}

impl std::str::FromStr for Format {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Format::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("'{s}' is not one of png, apng, gif, mp4, webm"))
    }
}

/// `x` as a fraction `(numerator, denominator)` with both at most `max`: the closest one, by
/// continued fractions, stopping within `f32` precision (30 → 30/1, 29.97 → 2997/100).
pub(crate) fn fraction(x: f64, max: u32) -> (u32, u32) {
    let (mut p0, mut q0, mut p1, mut q1) = (0u64, 1u64, 1u64, 0u64);
    let mut rest = x;
    let mut best = ((x.round() as u64).clamp(1, max as u64), 1u64);
    for _ in 0..32 {
        let whole = rest.floor();
        let a = whole as u64;
        let (p2, q2) = (a * p1 + p0, a * q1 + q0);
        if p2 > max as u64 || q2 > max as u64 {
            break;
        }
        best = (p2.max(1), q2);
        (p0, q0, p1, q1) = (p1, q1, p2, q2);
        let frac = rest - whole;
        if frac < 1e-9 || (p2 as f64 / q2 as f64 - x).abs() <= 1e-7 * x {
            break;
        }
        rest = 1.0 / frac;
    }
    (best.0 as u32, best.1 as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_follow_the_extension_unless_chosen() {
        let of = |p: &str, f| Format::of(Path::new(p), f);
        assert_eq!(of("frames", None).unwrap(), Format::Png);
        assert_eq!(of("a/b.gif", None).unwrap(), Format::Gif);
        assert_eq!(of("a/b.MP4", None).unwrap(), Format::Mp4);
        assert_eq!(of("b.webm", None).unwrap(), Format::Webm);
        assert_eq!(of("b.png", None).unwrap(), Format::Apng);
        assert_eq!(of("b.apng", None).unwrap(), Format::Apng);
        assert_eq!(of("b.png", Some(Format::Png)).unwrap(), Format::Png);
        assert_eq!(of("out", Some(Format::Mp4)).unwrap(), Format::Mp4);
        assert_eq!(of("walk_0.25", None).unwrap(), Format::Png);
        assert_eq!(of("v1.2", Some(Format::Gif)).unwrap(), Format::Gif);
        assert!(matches!(
            of("b.gif", Some(Format::Mp4)),
            Err(OutputError::FormatMismatch { .. })
        ));
        assert_eq!("WebM".parse::<Format>().unwrap(), Format::Webm);
        assert!("avi".parse::<Format>().is_err());
    }

    #[test]
    fn frame_rates_become_exact_fractions_where_they_fit() {
        assert_eq!(fraction(30.0, 65535), (30, 1));
        assert_eq!(fraction(29.97, 65535), (2997, 100));
        assert_eq!(fraction(f64::from(29.97f32), 65535), (2997, 100));
        assert_eq!(fraction(0.5, 65535), (1, 2));
        let (n, d) = fraction(std::f64::consts::PI, 1000);
        assert!((n as f64 / d as f64 - std::f64::consts::PI).abs() < 1e-5);
    }
}
