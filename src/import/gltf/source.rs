//! Where bytes come from: the GLB binary chunk, data URIs and files beside the model, and
//! (through [`super::compression`]) meshopt-compressed views decoded from them.

use super::compression;
use crate::import::{io_problem, Fault, Result};
use crate::model::{Image, ImageSource};
use base64::Engine;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Decodes `data:[<mime>][;base64],<data>`; `None` when `uri` is not a data URI.
fn data_uri(uri: &str) -> Option<std::result::Result<Vec<u8>, String>> {
    let rest = uri.strip_prefix("data:")?;
    let Some((header, payload)) = rest.split_once(',') else {
        return Some(Err("data URI has no ',' before its data".into()));
    };
    if !header.ends_with(";base64") {
        return Some(Err("data URI is not base64-encoded".into()));
    }
    Some(
        base64::engine::general_purpose::STANDARD
            .decode(payload.trim_end())
            .map_err(|e| format!("data URI is not valid base64: {e}")),
    )
}

/// Resolves a relative URI reference to a path beside the model.
fn relative_path(uri: &str, base: Option<&Path>) -> std::result::Result<PathBuf, String> {
    if let Some((scheme, _)) = uri.split_once(':') {
        if scheme.len() > 1
            && scheme
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
        {
            return Err(format!("URI scheme '{scheme}:' is not supported (only files beside the model and data URIs)"));
        }
    }
    if uri.starts_with('/') || uri.starts_with('\\') {
        return Err(format!("absolute path '{uri}' is not a relative URI"));
    }
    let base = base.ok_or("refers to an external file, which this source cannot resolve")?;
    Ok(base.join(percent_decode(uri)?))
}

fn percent_decode(uri: &str) -> std::result::Result<String, String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("bad percent-escape in URI '{uri}'"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| format!("URI '{uri}' is not UTF-8 after decoding"))
}

/// A document's binary data: what each buffer holds, and each compressed view decoded.
pub(super) struct Buffers {
    /// Each buffer's bytes; empty for a buffer that is never read (a meshopt fallback).
    pub data: Vec<Vec<u8>>,
    /// Each buffer view's decoded bytes, `None` for a view that is not compressed.
    pub decoded: Vec<Option<Vec<u8>>>,
}

impl Buffers {
    /// The bytes of `view`: decoded if it is compressed, else its range of its buffer;
    /// `None` where that range lies outside the buffer's data.
    pub(super) fn view(&self, view: &gltf::buffer::View) -> Option<&[u8]> {
        if let Some(decoded) = &self.decoded[view.index()] {
            return Some(decoded);
        }
        self.data
            .get(view.buffer().index())?
            .get(view.offset()..view.offset().checked_add(view.length())?)
    }

    /// Bytes held in all, read and decoded.
    pub(super) fn total_len(&self) -> u64 {
        let views = self.decoded.iter().flatten();
        (self.data.iter().chain(views))
            .map(|b| b.len() as u64)
            .sum()
    }
}

/// Loads every buffer, checking that each holds at least the bytes it declares, except
/// meshopt fallback buffers, which are not read; then decodes the compressed views.
pub(super) fn load_buffers(
    document: &gltf::Document,
    bin: Option<&[u8]>,
    base: Option<&Path>,
) -> Result<Buffers> {
    let compressed = compression::Views::read(document)?;
    let unread = compressed.unread_buffers(document, bin.is_some())?;
    let data = document
        .buffers()
        .map(|buffer| {
            if unread[buffer.index()] {
                return Ok(Vec::new());
            }
            let place = format!("buffers[{}]", buffer.index());
            let fail = |problem: String| Fault::new(place.clone(), problem);
            let declared = buffer.length();
            let data = match buffer.source() {
                gltf::buffer::Source::Bin => match bin {
                    Some(b) if buffer.index() == 0 => b.to_vec(),
                    _ => return Err(fail("has no uri and there is no GLB binary chunk".into())),
                },
                gltf::buffer::Source::Uri(uri) => match data_uri(uri) {
                    Some(decoded) => decoded.map_err(fail)?,
                    None => {
                        let path = relative_path(uri, base).map_err(fail)?;
                        let io = |e: std::io::Error| fail(format!("{uri}: {}", io_problem(&e)));
                        let metadata = std::fs::metadata(&path).map_err(io)?;
                        if !metadata.is_file() {
                            return Err(fail(format!("{uri} is not a regular file")));
                        }
                        if metadata.len() < declared as u64 {
                            return Err(fail(format!(
                                "{uri} has {} bytes, but byteLength is {declared}",
                                metadata.len()
                            )));
                        }
                        // Only the declared bytes: a file may be shared by many buffers.
                        let mut data = Vec::with_capacity(declared);
                        std::fs::File::open(&path)
                            .and_then(|f| f.take(declared as u64).read_to_end(&mut data))
                            .map_err(io)?;
                        data
                    }
                },
            };
            if data.len() < declared {
                return Err(fail(format!(
                    "byteLength is {declared}, but the data has {} bytes",
                    data.len()
                )));
            }
            Ok(data)
        })
        .collect::<Result<Vec<_>>>()?;
    let decoded = compressed.decode(document, &data)?;
    Ok(Buffers { data, decoded })
}

/// Image references; an image that cannot be found is kept as such for the renderer to report.
/// Read from the JSON itself: the `gltf` crate's typed API unwraps a missing `mimeType` or a
/// missing source.
pub(super) fn images(
    document: &gltf::Document,
    buffers: &Buffers,
    base: Option<&Path>,
) -> Vec<Image> {
    let views: Vec<gltf::buffer::View> = document.views().collect();
    document
        .as_json()
        .images
        .iter()
        .map(|image| {
            let source = match (&image.buffer_view, &image.uri) {
                (Some(view), _) => {
                    let view = &views[view.value()];
                    match buffers.view(view) {
                        Some(b) => ImageSource::Embedded(Arc::from(b)),
                        None => ImageSource::Unreadable(format!(
                            "bufferViews[{}] lies outside its buffer",
                            view.index()
                        )),
                    }
                }
                (None, Some(uri)) => match data_uri(uri) {
                    Some(Ok(bytes)) => ImageSource::Embedded(Arc::from(bytes)),
                    Some(Err(problem)) => ImageSource::Unreadable(problem),
                    None => match relative_path(uri, base) {
                        Ok(path) => ImageSource::File(path),
                        Err(problem) => ImageSource::Unreadable(problem),
                    },
                },
                (None, None) => ImageSource::Unreadable("has neither uri nor bufferView".into()),
            };
            crate::import::image::image(
                image.name.clone(),
                image.mime_type.as_ref().map(|m| m.0.clone()),
                source,
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_data_uris() {
        assert_eq!(
            data_uri("data:application/octet-stream;base64,AAEC")
                .unwrap()
                .unwrap(),
            vec![0, 1, 2]
        );
        assert!(data_uri("data:application/octet-stream;base64,@@@")
            .unwrap()
            .is_err());
        assert!(data_uri("data:text/plain,hello").unwrap().is_err());
        assert!(data_uri("model.bin").is_none());
    }

    #[test]
    fn resolves_relative_uris_only() {
        let base = Path::new("/models");
        assert_eq!(
            relative_path("my%20mesh.bin", Some(base)).unwrap(),
            PathBuf::from("/models/my mesh.bin")
        );
        assert!(relative_path("https://example.com/a.bin", Some(base)).is_err());
        assert!(relative_path("a.bin", None).is_err());
        assert!(relative_path("bad%zz", Some(base)).is_err());
        assert!(relative_path("/dev/zero", Some(base)).is_err());
    }
}
