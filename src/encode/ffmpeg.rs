//! MP4 (H.264) and WebM (VP9) videos by piping raw RGBA frames into the `ffmpeg` program,
//! which runs beside the capture from its first frame to its last and writes a hidden
//! temporary file that is renamed into place only when ffmpeg succeeds.

use super::worker::Worker;
use super::{fraction, Format};
use crate::capture::FrameSink;
use crate::output::{check_writable, OutputError, PendingFile};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::thread::JoinHandle;

/// The frames of a capture encoded by an `ffmpeg` process as they come.
pub struct Video {
    path: PathBuf,
    feeder: Worker<ChildStdin>,
    child: Option<Child>,
    stderr: Option<JoinHandle<String>>,
    pending: Option<PendingFile>,
}

impl Video {
    /// Starts ffmpeg writing `format` (MP4 or WebM) to `path`, for frames of `size` at `fps`
    /// frames per second; `transparent` keeps alpha (WebM only).
    ///
    /// An MP4 of odd width or height is one pixel wider or taller, its last column or row
    /// repeated: H.264 in yuv420p needs even sizes.
    pub fn new(
        path: &Path,
        format: Format,
        size: (u32, u32),
        fps: f32,
        transparent: bool,
    ) -> Result<Self, OutputError> {
        assert!(matches!(format, Format::Mp4 | Format::Webm));
        if transparent && !format.carries_alpha() {
            return Err(OutputError::NoAlpha {
                path: path.to_path_buf(),
                format: "MP4 (H.264)",
            });
        }
        check_writable(path)?;
        let pending = PendingFile::new(path);
        let even = format == Format::Mp4;
        let encoded = if even {
            (size.0 + size.0 % 2, size.1 + size.1 % 2)
        } else {
            size
        };
        let (num, den) = fraction(f64::from(fps), 1_000_000);
        let mut command = Command::new("ffmpeg");
        command
            .args(["-hide_banner", "-loglevel", "error", "-y"])
            .args(["-f", "rawvideo", "-pix_fmt", "rgba"])
            .args(["-video_size", &format!("{}x{}", encoded.0, encoded.1)])
            .args(["-framerate", &format!("{num}/{den}"), "-i", "pipe:0"])
            // The frames are sRGB: convert with the BT.709 matrix and say so.
            .args(["-vf", "scale=out_color_matrix=bt709:out_range=tv"])
            .args(["-colorspace", "bt709", "-color_primaries", "bt709"])
            .args(["-color_trc", "bt709", "-color_range", "tv"]);
        match format {
            Format::Mp4 => command
                .args(["-c:v", "libx264", "-pix_fmt", "yuv420p"])
                .args(["-preset", "veryfast", "-crf", "18"])
                .args(["-movflags", "+faststart", "-f", "mp4"]),
            _ => command
                .args(["-c:v", "libvpx-vp9"])
                .args(["-pix_fmt", if transparent { "yuva420p" } else { "yuv420p" }])
                .args(["-b:v", "0", "-crf", "32", "-row-mt", "1"])
                .args(["-deadline", "realtime", "-cpu-used", "8"])
                .args(["-f", "webm"]),
        };
        command
            .arg(pending.temporary())
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        // Its own process group: Ctrl-C reaches marrow, which stops ffmpeg itself and removes
        // the unfinished file, rather than ffmpeg finishing a file of its own.
        #[cfg(unix)]
        std::os::unix::process::CommandExt::process_group(&mut command, 0);
        let mut child = command.spawn().map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                OutputError::NoFfmpeg {
                    path: path.to_path_buf(),
                    format: if even { "MP4" } else { "WebM" },
                }
            } else {
                OutputError::Ffmpeg {
                    path: path.to_path_buf(),
                    message: format!("cannot start it: {e}"),
                }
            }
        })?;
        let stdin = child.stdin.take().expect("piped");
        let mut stderr = child.stderr.take().expect("piped");
        let stderr = std::thread::spawn(move || {
            let mut text = String::new();
            let _ = stderr.read_to_string(&mut text);
            text
        });
        let at = path.to_path_buf();
        let mut padded = Vec::new();
        let feeder = Worker::spawn("ffmpeg feeder", stdin, move |stdin, frame| {
            let bytes = if encoded == frame.size {
                &frame.rgba
            } else {
                pad(&frame.rgba, frame.size, encoded, &mut padded);
                &padded
            };
            stdin.write_all(bytes).map_err(|e| OutputError::Ffmpeg {
                path: at.clone(),
                message: format!("it stopped taking frames ({e})"),
            })
        });
        Ok(Self {
            path: path.to_path_buf(),
            feeder,
            child: Some(child),
            stderr: Some(stderr),
            pending: Some(pending),
        })
    }

    /// Ends ffmpeg's input and waits for it; its last line of errors when it failed.
    fn wait(&mut self, fed: Result<(), OutputError>) -> Result<(), OutputError> {
        let Some(mut child) = self.child.take() else {
            return fed;
        };
        let status = child.wait();
        let said = self
            .stderr
            .take()
            .and_then(|t| t.join().ok())
            .unwrap_or_default();
        let last_words = said.lines().rev().find(|l| !l.trim().is_empty());
        match status {
            Ok(s) if s.success() => fed,
            Ok(s) => Err(OutputError::Ffmpeg {
                path: self.path.clone(),
                message: last_words.map_or_else(|| format!("it exited with {s}"), str::to_string),
            }),
            Err(e) => Err(OutputError::Ffmpeg {
                path: self.path.clone(),
                message: e.to_string(),
            }),
        }
    }
}

/// `rgba` of `size` into `to` of the larger size `encoded`, the last column and row repeated.
fn pad(rgba: &[u8], size: (u32, u32), encoded: (u32, u32), to: &mut Vec<u8>) {
    let (w, h) = (size.0 as usize, size.1 as usize);
    let (ew, eh) = (encoded.0 as usize, encoded.1 as usize);
    to.clear();
    for y in 0..eh {
        let row = &rgba[y.min(h - 1) * w * 4..][..w * 4];
        to.extend_from_slice(row);
        for _ in w..ew {
            to.extend_from_slice(&row[(w - 1) * 4..]);
        }
    }
}

impl FrameSink for Video {
    fn frame(&mut self, index: usize, size: (u32, u32), rgba: Vec<u8>) {
        self.feeder.send(index, size, rgba);
    }

    fn failed(&self) -> bool {
        self.feeder.failed()
    }

    fn finish(&mut self) -> Result<(), OutputError> {
        // Joining the feeder closes ffmpeg's input: it ends the file and exits.
        let fed = match self.feeder.join() {
            Some(Ok(stdin)) => {
                drop(stdin);
                Ok(())
            }
            Some(Err(e)) => Err(e),
            None => return Ok(()),
        };
        self.wait(fed)?;
        let pending = self.pending.take().expect("finished once");
        pending.commit().map_err(|source| OutputError::File {
            path: self.path.clone(),
            source,
        })
    }

    fn abandon(&mut self) -> Result<(), OutputError> {
        // When ffmpeg stopped taking frames, it failed by itself: wait for its reason.
        let failed = self.feeder.failed();
        if !failed {
            if let Some(child) = &mut self.child {
                let _ = child.kill();
            }
        }
        let fed = match self.feeder.join() {
            Some(Err(e)) => Err(e),
            _ => Ok(()),
        };
        let ended = self.wait(fed);
        self.pending = None;
        if failed {
            ended
        } else {
            Ok(())
        }
    }
}

impl Drop for Video {
    fn drop(&mut self) {
        let _ = self.abandon();
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn padding_repeats_the_last_column_and_row() {
        let rgba: Vec<u8> = (0..3 * 4).map(|i| i as u8).collect(); // 3×1 pixels
        let mut to = Vec::new();
        super::pad(&rgba, (3, 1), (4, 2), &mut to);
        let row = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 8, 9, 10, 11];
        assert_eq!(to, [row, row].concat());
    }
}
