//! glTF 2.0 import (`.gltf` with external or data-URI buffers, `.glb`): the header check, the
//! gltf crate's validation, then every part of the document into [`crate::model`] data.
//!
//! No `gltf` type leaves this module; it knows nothing of COLLADA or of rendering.

mod accessor;
mod animation;
mod compression;
mod glb;
mod material;
mod mesh;
mod nodes;
mod source;

use crate::anim::Skeleton;
use crate::import::{Fault, Result};
use crate::model::Model;
use gltf::json::validation::Validate;
use std::path::Path;

/// The glTF extensions marrow reads. A file that requires any other is refused; other optional
/// ones are ignored, and the model lists them ([`Model::extensions_ignored`]).
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_materials_emissive_strength",
    "KHR_materials_unlit",
    "KHR_mesh_quantization",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
    "KHR_texture_transform",
];

/// Parses a glTF JSON file or a GLB container: the header, gltf-json's validation, then the
/// scene data built from the document.
pub(super) fn parse(file: &str, bytes: &[u8], base: Option<&Path>) -> Result<Model> {
    let (json, bin) = if bytes.starts_with(b"glTF") {
        let glb = glb::split(bytes)?;
        (glb.json, glb.bin)
    } else {
        (bytes, None)
    };
    let mut root: gltf::json::Root = gltf::json::deserialize::from_slice(json)
        .map_err(|e| Fault::whole(format!("not a glTF 2.0 file: {e}")))?;
    check_header(&root)?;
    let (extensions_read, extensions_ignored) = used_extensions(&root);
    // gltf-json refuses every required extension it has no feature of its own for;
    // check_header has already decided which ones marrow reads.
    let required = std::mem::take(&mut root.extensions_required);
    let mut faults = Vec::new();
    root.validate(&root, gltf::json::Path::new, &mut |path, error| {
        faults.push((path(), error))
    });
    if let Some((path, error)) = faults.into_iter().next() {
        return Err(Fault::new(path.to_string(), describe_validation(error)));
    }
    root.extensions_required = required;
    let document = gltf::Document::from_json_without_validation(root);
    let buffers = source::load_buffers(&document, bin, base)?;
    let quantized = document
        .extensions_used()
        .any(|e| e == "KHR_mesh_quantization");
    let data = accessor::Data::new(&buffers, quantized);

    let hierarchy = nodes::build(&document)?;
    let mut notes = Vec::new();
    let materials = material::materials(&document, &mut notes)?;
    let textures = material::textures(&document);
    let images = source::images(&document, &buffers, base);
    let meshes = document
        .meshes()
        .map(|m| mesh::build(&data, &m, &materials, &mut notes))
        .collect::<Result<Vec<_>>>()?;
    notes.extend(material::missing_sets(&meshes, &materials));
    let skins = nodes::skins(&document, &data, &hierarchy)?;
    let node_list = nodes::assign(&document, &hierarchy, &meshes, &skins)?;
    let rest_weights = nodes::rest_weights(&document, &hierarchy, &meshes)?;
    let cameras = nodes::cameras(&document, &hierarchy)?;
    let clips = document
        .animations()
        .map(|a| animation::build(&data, &document, &a, &hierarchy))
        .collect::<Result<Vec<_>>>()?;

    Ok(Model {
        name: file.to_string(),
        nodes: node_list,
        skeleton: Skeleton {
            rest_weights,
            ..hierarchy.skeleton
        },
        scene_roots: hierarchy.scene_roots,
        meshes,
        skins,
        clips,
        materials,
        textures,
        images,
        cameras,
        notes,
        extensions_read,
        extensions_ignored,
        // Filled for every format alike by `import::parse`.
        bounds: Default::default(),
    })
}

/// The extensions the file uses (`extensionsUsed`, and any `extensionsRequired` left out of
/// it), in the file's order: those marrow reads, then those it ignores.
fn used_extensions(root: &gltf::json::Root) -> (Vec<String>, Vec<String>) {
    let mut used: Vec<String> = Vec::new();
    for name in root.extensions_used.iter().chain(&root.extensions_required) {
        if !used.contains(name) {
            used.push(name.clone());
        }
    }
    used.into_iter()
        .partition(|name| SUPPORTED_EXTENSIONS.contains(&name.as_str()))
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
                    "required extension {ext} is not supported (marrow reads {})",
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
