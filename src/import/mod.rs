//! Model import: parses glTF 2.0 (`.gltf` with external or data-URI buffers, `.glb`) and COLLADA
//! (`.dae`) into [`crate::model`] data and validates everything downstream code relies on, once.
//!
//! Owns every check a file can fail and the one-line errors that name the file, the place and
//! the problem. No `gltf` type leaves this module; nothing here knows about rendering.

mod accessor;
mod animation;
mod collada;
mod glb;
mod image;
mod material;
mod mesh;
mod nodes;
mod source;

use crate::model::Model;
use gltf::json::validation::Validate;
use std::fmt;
use std::path::Path;

/// Required extensions marrow implements.
pub const SUPPORTED_EXTENSIONS: &[&str] = &["KHR_materials_emissive_strength"];

/// Why a model could not be imported: `file: place: problem`, on one line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ImportError {
    /// The file as the caller named it (the path given to [`load`], the name given to
    /// [`from_bytes`]).
    pub file: String,
    /// Where in the file, e.g. `animations[1].samplers[3]`; empty for the file as a whole.
    pub place: String,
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
    pub(crate) fn new(place: impl Into<String>, problem: impl fmt::Display) -> Self {
        Self {
            place: one_line(&place.into()),
            problem: one_line(&problem.to_string()),
        }
    }

    pub(crate) fn whole(problem: impl fmt::Display) -> Self {
        Self::new("", problem)
    }
}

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

pub(crate) fn io_problem(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".to_string(),
        std::io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        _ => format!("cannot read: {e}"),
    }
}

fn parse(file: &str, bytes: &[u8], base: Option<&Path>) -> Result<Model> {
    if bytes.is_empty() {
        return Err(Fault::whole("empty file"));
    }
    if looks_like_xml(bytes) {
        return collada::parse(file, bytes, base);
    }
    let (json, bin) = if bytes.starts_with(b"glTF") {
        let glb = glb::split(bytes)?;
        (glb.json, glb.bin)
    } else {
        (bytes, None)
    };
    let root: gltf::json::Root = gltf::json::deserialize::from_slice(json)
        .map_err(|e| Fault::whole(format!("not a glTF 2.0 file: {e}")))?;
    check_header(&root)?;
    let mut faults = Vec::new();
    root.validate(&root, gltf::json::Path::new, &mut |path, error| {
        faults.push((path(), error))
    });
    if let Some((path, error)) = faults.into_iter().next() {
        return Err(Fault::new(path.to_string(), describe_validation(error)));
    }
    let document = gltf::Document::from_json_without_validation(root);
    let buffers = source::load_buffers(&document, bin, base)?;
    let data = accessor::Data::new(&buffers);

    let hierarchy = nodes::build(&document)?;
    let materials = material::materials(&document);
    let textures = material::textures(&document);
    let images = source::images(&document, &buffers, base);
    let meshes = document
        .meshes()
        .map(|m| mesh::build(&data, &m))
        .collect::<Result<Vec<_>>>()?;
    let skins = nodes::skins(&document, &data, &hierarchy)?;
    let node_list = nodes::assign(&document, &hierarchy, &meshes, &skins)?;
    let clips = document
        .animations()
        .map(|a| animation::build(&data, &document, &a, &hierarchy))
        .collect::<Result<Vec<_>>>()?;

    Ok(Model {
        name: file.to_string(),
        nodes: node_list,
        skeleton: hierarchy.skeleton,
        scene_roots: hierarchy.scene_roots,
        meshes,
        skins,
        clips,
        materials,
        textures,
        images,
        notes: Vec::new(),
    })
}

/// COLLADA is XML: a byte-order mark, whitespace, then `<`. glTF JSON starts with `{`.
fn looks_like_xml(bytes: &[u8]) -> bool {
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    bytes.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'<')
}

fn check_header(root: &gltf::json::Root) -> Result<()> {
    let version = &root.asset.version;
    if version.split('.').next() != Some("2") {
        return Err(Fault::new(
            "asset.version",
            format!("version {version} is not glTF 2"),
        ));
    }
    for (i, ext) in root.extensions_required.iter().enumerate() {
        if !SUPPORTED_EXTENSIONS.contains(&ext.as_str()) {
            return Err(Fault::new(
                format!("extensionsRequired[{i}]"),
                format!(
                    "required extension {ext} is not supported (marrow supports {})",
                    SUPPORTED_EXTENSIONS.join(", ")
                ),
            ));
        }
    }
    // gltf-json's own validation indexes the accessors with an unchecked POSITION index.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let position = gltf::json::validation::Checked::Valid(gltf::Semantic::Positions);
            if let Some(index) = primitive.attributes.get(&position) {
                if index.value() >= root.accessors.len() {
                    return Err(Fault::new(
                        format!("meshes[{m}].primitives[{p}].attributes.POSITION"),
                        format!(
                            "accessors[{}] does not exist ({} accessors)",
                            index.value(),
                            root.accessors.len()
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

fn describe_validation(error: gltf::json::validation::Error) -> &'static str {
    use gltf::json::validation::Error;
    match error {
        Error::IndexOutOfBounds => "refers to an index that does not exist",
        Error::Invalid => "invalid value",
        Error::Missing => "required value is missing",
        Error::Oversize => "size or offset is too large",
        Error::Unsupported => "not supported",
    }
}
