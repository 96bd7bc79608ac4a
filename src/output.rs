//! Result files on disk: output folders made and probed before any work starts, and files
//! written whole or not at all (a [`PendingFile`]: a hidden temporary file beside the target,
//! renamed into place), so that an interrupted or failed run never leaves a half-written file.
//!
//! Owns the error messages for output paths and formats (every [`OutputError`]). Knows nothing
//! of how frames are encoded: callers bring the bytes or the pixels, [`crate::encode`] the
//! formats.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Why an output folder or file cannot be written, naming the path.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The output folder could not be created.
    #[error("{}: cannot create the output folder", dir.display())]
    CreateFolder {
        dir: PathBuf,
        source: std::io::Error,
    },
    /// The output folder exists but takes no new files.
    #[error("{}: cannot write to the output folder", dir.display())]
    FolderNotWritable {
        dir: PathBuf,
        source: std::io::Error,
    },
    /// The folder an output file would go in does not exist.
    #[error("{}: the folder {} does not exist", path.display(), dir.display())]
    NoFolder { path: PathBuf, dir: PathBuf },
    /// An output file names a folder.
    #[error("{}: is a folder, not a file", path.display())]
    IsFolder { path: PathBuf },
    /// The folder an output file would go in takes no new files.
    #[error("{}: cannot write in {}", path.display(), dir.display())]
    CannotWriteIn {
        path: PathBuf,
        dir: PathBuf,
        source: std::io::Error,
    },
    /// Writing or renaming an output file failed.
    #[error("{}: cannot write", path.display())]
    File {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Encoding, writing or renaming a PNG image failed.
    #[error("{}: cannot write the image", path.display())]
    Image {
        path: PathBuf,
        source: png::EncodingError,
    },
    /// Encoding or writing a GIF failed.
    #[error("{}: cannot write the GIF", path.display())]
    Gif {
        path: PathBuf,
        source: gif::EncodingError,
    },
    /// The output's extension names another format than the one asked for.
    #[error("{}: the extension says {named}, not {asked}", path.display())]
    FormatMismatch {
        path: PathBuf,
        named: &'static str,
        asked: &'static str,
    },
    /// A transparent capture asked of a format without an alpha channel.
    #[error(
        "{}: {format} cannot carry transparency (WebM, APNG, GIF and PNG sequences can)",
        path.display()
    )]
    NoAlpha { path: PathBuf, format: &'static str },
    /// A video format needs the `ffmpeg` program, and it is not on `PATH`.
    #[error(
        "{}: writing {format} needs the ffmpeg program, which is not on PATH (Debian: apt install ffmpeg)",
        path.display()
    )]
    NoFfmpeg { path: PathBuf, format: &'static str },
    /// `ffmpeg` could not be started or stopped with an error: its last words.
    #[error("{}: ffmpeg failed: {message}", path.display())]
    Ffmpeg { path: PathBuf, message: String },
    /// A reference image a frame is compared with is missing.
    #[error("{}: no such reference image", path.display())]
    NoReference { path: PathBuf },
    /// A reference image could not be decoded.
    #[error("{}: cannot read the reference image: {source}", path.display())]
    Reference {
        path: PathBuf,
        source: png::DecodingError,
    },
    /// A reference image has another size than the frames.
    #[error(
        "{}: the reference image is {}x{}, the frames {}x{}",
        path.display(), found.0, found.1, expected.0, expected.1
    )]
    ReferenceSize {
        path: PathBuf,
        found: (u32, u32),
        expected: (u32, u32),
    },
}

/// Makes sure the folder `dir` exists (creating it and its parents) and takes new files.
pub fn prepare_folder(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::CreateFolder {
        dir: dir.to_path_buf(),
        source,
    })?;
    probe(dir, ".marrow-write-test").map_err(|source| OutputError::FolderNotWritable {
        dir: dir.to_path_buf(),
        source,
    })
}

/// Fails now if the file `path` could not be written later: its folder must exist and take new
/// files, and `path` must not be a folder.
pub fn check_writable(path: &Path) -> Result<(), OutputError> {
    let dir = folder_of(path);
    if !dir.is_dir() {
        return Err(OutputError::NoFolder {
            path: path.to_path_buf(),
            dir: dir.to_path_buf(),
        });
    }
    if path.is_dir() {
        return Err(OutputError::IsFolder {
            path: path.to_path_buf(),
        });
    }
    probe(dir, &format!(".{}.marrow-write-test", file_name(path))).map_err(|source| {
        OutputError::CannotWriteIn {
            path: path.to_path_buf(),
            dir: dir.to_path_buf(),
            source,
        }
    })
}

/// Writes `bytes` to `path` whole or not at all.
pub fn write_whole(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    replace_whole(path, |file| file.write_all(bytes)).map_err(|source| OutputError::File {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes an RGBA8 sRGB image of `(width, height)` pixels, rows top to bottom, to `path` as
/// PNG, whole or not at all.
pub fn write_png(path: &Path, (width, height): (u32, u32), rgba: &[u8]) -> Result<(), OutputError> {
    replace_whole(path, |file| {
        let mut encoder = png::Encoder::new(file, width, height);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        encoder.set_compression(png::Compression::Fast);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(rgba)?;
        writer.finish()
    })
    .map_err(|source| OutputError::Image {
        path: path.to_path_buf(),
        source,
    })
}

/// Lets `write` fill a hidden temporary file beside `path`, then renames it into place; on any
/// failure the temporary file is removed and `path` is left as it was.
fn replace_whole<E: From<std::io::Error>>(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<(), E>,
) -> Result<(), E> {
    let pending = PendingFile::new(path);
    let mut file = pending.create()?;
    write(&mut file)?;
    file.flush()?;
    drop(file);
    pending.commit()?;
    Ok(())
}

/// A file on its way to `target`: written under a hidden temporary name beside it, renamed
/// into place by [`PendingFile::commit`], and removed when dropped uncommitted, so that the
/// target is only ever absent, as it was, or whole.
pub struct PendingFile {
    target: PathBuf,
    temporary: PathBuf,
    committed: bool,
}

impl PendingFile {
    /// Names the temporary file for `target` (`.NAME.tmp` in the same folder); creates nothing.
    pub fn new(target: &Path) -> Self {
        Self {
            target: target.to_path_buf(),
            temporary: folder_of(target).join(format!(".{}.tmp", file_name(target))),
            committed: false,
        }
    }

    /// Where the file is written until it is committed.
    pub fn temporary(&self) -> &Path {
        &self.temporary
    }

    /// Creates (or empties) the temporary file for writing.
    pub fn create(&self) -> std::io::Result<BufWriter<File>> {
        Ok(BufWriter::new(File::create(&self.temporary)?))
    }

    /// Renames the finished temporary file onto the target.
    pub fn commit(mut self) -> std::io::Result<()> {
        std::fs::rename(&self.temporary, &self.target)?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temporary);
        }
    }
}

/// Creates and removes the empty file `name` in `dir`.
fn probe(dir: &Path, name: &str) -> std::io::Result<()> {
    let probe = dir.join(name);
    std::fs::write(&probe, b"")?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// The folder `path` is in; `.` for a bare file name.
fn folder_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pending_file_reaches_its_target_only_when_committed() {
        let dir = std::env::temp_dir().join(format!("marrow-pending-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("clip.gif");
        std::fs::write(&target, "old").unwrap();
        {
            let pending = PendingFile::new(&target);
            assert_eq!(pending.temporary(), dir.join(".clip.gif.tmp"));
            pending.create().unwrap().write_all(b"half").unwrap();
            assert!(pending.temporary().exists());
        }
        assert!(!dir.join(".clip.gif.tmp").exists(), "dropped: removed");
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "old");
        let pending = PendingFile::new(&target);
        let mut file = pending.create().unwrap();
        file.write_all(b"new").unwrap();
        file.flush().unwrap();
        drop(file);
        pending.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        assert!(!dir.join(".clip.gif.tmp").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
