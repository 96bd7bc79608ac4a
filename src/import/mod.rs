//! Model import: glTF 2.0 (`.gltf`, `.glb`), COLLADA (`.dae`) and FBX (`.fbx`) files into
//! [`crate::model`] data, validated once for everything downstream code relies on.
//!
//! This module only dispatches by content (FBX's magic bytes or header to `fbx`, XML to
//! `collada`, JSON or GLB to `gltf`, anything else by a `.fbx` name to `fbx`, else `gltf`) and owns the one error type: one-line
//! errors that name the file, the place and the problem. Each format's folder owns its parsing
//! and its checks; `image` decodes the images every format finds; `retarget` moves the clips of
//! animation files onto a character by node name. No `gltf`, XML or ufbx type
//! leaves `import`; nothing here knows about rendering.
#![warn(missing_docs)]

mod collada;
mod fbx;
mod geometry;
mod gltf;
mod image;
mod influences;
mod retarget;

/// The glTF extensions marrow reads.
pub use self::gltf::SUPPORTED_EXTENSIONS;
pub use self::retarget::{add_clips, base_name};

use crate::model::Model;
use std::fmt;
use std::path::Path;

/// Why a model could not be imported: `file: place: problem`, on one line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ImportError {
    /// The file as the caller named it (the path given to [`load`], the name given to
    /// [`from_bytes`]).
    pub file: String,
    /// Where in the file, e.g. `animations[1].samplers[3]`; empty for the file as a whole.
    pub place: String,
    /// What is wrong there, e.g. `accessors[7] does not exist (4 accessors)`.
    pub problem: String,
}

impl fmt::Display for ImportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.place.is_empty() {
            write!(f, "{}: {}", self.file, self.problem)
        } else {
            write!(f, "{}: {}: {}", self.file, self.place, self.problem)
        }
    }
}

impl std::error::Error for ImportError {}

/// A problem at a place, before the file name is attached.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Fault {
    place: String,
    problem: String,
}

impl Fault {
    /// `problem` at `place` (a JSON path or an element path), both made one line.
    pub(crate) fn new(place: impl Into<String>, problem: impl fmt::Display) -> Self {
        Self {
            place: one_line(&place.into()),
            problem: one_line(&problem.to_string()),
        }
    }

    /// `problem` of the file as a whole.
    pub(crate) fn whole(problem: impl fmt::Display) -> Self {
        Self::new("", problem)
    }
}

/// What every check in `import` returns.
pub(crate) type Result<T> = std::result::Result<T, Fault>;

/// Control characters a file smuggles into a message (a newline in an XML error, in a name)
/// written as escapes, so every error stays one line.
fn one_line(text: &str) -> String {
    if !text.chars().any(char::is_control) {
        return text.to_string();
    }
    text.chars()
        .map(|c| match c {
            '\n' => "\\n".to_string(),
            '\r' => "\\r".to_string(),
            '\t' => "\\t".to_string(),
            c if c.is_control() => format!("\\u{{{:x}}}", c as u32),
            c => c.to_string(),
        })
        .collect()
}

/// Loads and validates the model at `path`. Errors name `path` as given, so the user finds the
/// file they typed; the model itself is named by its file name.
pub fn load(path: &Path) -> std::result::Result<Model, ImportError> {
    let typed = one_line(&path.display().to_string());
    let attach = |fault: Fault| ImportError {
        file: typed.clone(),
        place: fault.place,
        problem: fault.problem,
    };
    let metadata = std::fs::metadata(path).map_err(|e| attach(Fault::whole(io_problem(&e))))?;
    if metadata.is_dir() {
        return Err(attach(Fault::whole("is a directory, not a model file")));
    }
    let bytes = std::fs::read(path).map_err(|e| attach(Fault::whole(io_problem(&e))))?;
    let name = path
        .file_name()
        .map_or_else(|| typed.clone(), |n| one_line(&n.to_string_lossy()));
    let base = path.parent().unwrap_or(Path::new("."));
    parse(&name, &bytes, Some(base)).map_err(attach)
}

/// Imports a model from its bytes; `base` is the folder external URIs are relative to (`None`
/// refuses external files).
pub fn from_bytes(
    file: &str,
    bytes: &[u8],
    base: Option<&Path>,
) -> std::result::Result<Model, ImportError> {
    parse(file, bytes, base).map_err(|fault| ImportError {
        file: file.to_string(),
        place: fault.place,
        problem: fault.problem,
    })
}

/// A read error as the problem of a message: `no such file`, `permission denied`, else the
/// error itself.
pub(crate) fn io_problem(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".to_string(),
        std::io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        _ => format!("cannot read: {e}"),
    }
}

/// Dispatches by content: FBX by its magic bytes or header, XML is COLLADA, JSON or GLB is
/// glTF; anything else is FBX when it is named `.fbx` (ASCII FBX need not open with its header
/// comment), else glTF.
fn parse(file: &str, bytes: &[u8], base: Option<&Path>) -> Result<Model> {
    let mut model = parse_format(file, bytes, base)?;
    model.update_bounds();
    Ok(model)
}

/// The model as its format's importer builds it, before the bounds every format shares.
fn parse_format(file: &str, bytes: &[u8], base: Option<&Path>) -> Result<Model> {
    if bytes.is_empty() {
        return Err(Fault::whole("empty file"));
    }
    if fbx::looks_like_fbx(bytes) {
        fbx::parse(file, bytes, base)
    } else if looks_like_xml(bytes) {
        collada::parse(file, bytes, base)
    } else if fbx::named_fbx(file) && !looks_like_gltf(bytes) {
        fbx::parse(file, bytes, base)
    } else {
        gltf::parse(file, bytes, base)
    }
}

/// GLB starts with its magic, glTF JSON with `{` (after a byte-order mark and whitespace).
fn looks_like_gltf(bytes: &[u8]) -> bool {
    let text = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    bytes.starts_with(b"glTF") || text.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{')
}

/// COLLADA is XML: a byte-order mark, whitespace, then `<`. glTF JSON starts with `{`.
fn looks_like_xml(bytes: &[u8]) -> bool {
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    bytes.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'<')
}
