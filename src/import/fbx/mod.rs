//! FBX (`.fbx`, binary and ASCII, versions 6100 to 7700) import into the same scene data as
//! glTF, through [ufbx](https://github.com/ufbx/ufbx): its loader parses the file and evaluates
//! FBX's transform model (pre- and post-rotation, pivots, offsets, rotation order, inherit
//! modes, geometric transforms) and converts it to glTF's space: metres, +Y up, right-handed.
//!
//! This file only loads the scene with the options that conversion needs, turns ufbx's errors
//! into one-line faults and wires the parts, each of which owns its elements and their checks:
//! `scene` (the node tree and rest pose), `material` (materials, textures, images), `geometry`
//! (meshes, their skins' weights and blend shapes) and `animation` (stacks baked into clips).
//! No ufbx type leaves this folder.

mod animation;
mod geometry;
mod material;
mod scene;

use crate::import::{Fault, Result};
use crate::model::Model;
use std::path::Path;

/// Bytes that start a binary FBX file.
const BINARY_MAGIC: &[u8] = b"Kaydara FBX Binary  \0";

/// True for a binary FBX file or an ASCII one that opens with its `; FBX` comment or its header
/// node.
pub(super) fn looks_like_fbx(bytes: &[u8]) -> bool {
    if bytes.starts_with(BINARY_MAGIC) {
        return true;
    }
    let text = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    let start = text.iter().position(|b| !b.is_ascii_whitespace());
    let text = start.map_or(&[][..], |s| &text[s..]);
    text.starts_with(b"; FBX") || text.starts_with(b"FBXHeaderExtension")
}

/// True for a file named `.fbx`.
pub(super) fn named_fbx(file: &str) -> bool {
    Path::new(file)
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("fbx"))
}

/// Parses an FBX file; images it names rather than embeds are relative to `base` (`None`
/// refuses them).
pub(super) fn parse(file: &str, bytes: &[u8], base: Option<&Path>) -> Result<Model> {
    let scene = load(bytes)?;
    let nodes = scene::Scene::read(&scene)?;
    let materials = material::Materials::read(&scene, base);
    let meshes = geometry::meshes(&scene, &nodes, &materials)?;
    let clips = animation::clips(&scene, &nodes, &meshes)?;
    let material::Materials {
        materials,
        textures,
        images,
        ..
    } = materials;
    Ok(Model {
        name: file.to_string(),
        nodes: nodes.model_nodes(&meshes),
        skeleton: nodes.skeleton(&meshes),
        scene_roots: vec![0],
        meshes: meshes.meshes,
        skins: meshes.skins,
        clips,
        materials,
        textures,
        images,
        cameras: Vec::new(),
        notes: meshes.notes,
        extensions_read: Vec::new(),
        extensions_ignored: Vec::new(),
        // Filled for every format alike by `import::parse`.
        bounds: Default::default(),
    })
}

/// The most memory ufbx may allocate for one file, temporary and result each: far above any
/// character, far below what a hostile count could claim.
const MEMORY_LIMIT: usize = 1 << 30;

/// The scene, converted by ufbx to metres, +Y up and right-handed; geometric transforms folded
/// into the meshes and non-standard scale inheritance compensated, so every node is a plain
/// T·R·S under its parent.
fn load(bytes: &[u8]) -> Result<ufbx::SceneRoot> {
    let mut opts = ufbx::LoadOpts {
        target_axes: ufbx::CoordinateAxes::right_handed_y_up(),
        target_unit_meters: 1.0,
        space_conversion: ufbx::SpaceConversion::ModifyGeometry,
        geometry_transform_handling: ufbx::GeometryTransformHandling::ModifyGeometry,
        inherit_mode_handling: ufbx::InheritModeHandling::Compensate,
        pivot_handling: ufbx::PivotHandling::Retain,
        index_error_handling: ufbx::IndexErrorHandling::AbortLoading,
        file_format: ufbx::FileFormat::Fbx,
        normalize_normals: true,
        generate_missing_normals: false,
        load_external_files: false,
        ..Default::default()
    };
    opts.temp_allocator.memory_limit = MEMORY_LIMIT;
    opts.result_allocator.memory_limit = MEMORY_LIMIT;
    ufbx::load_memory(bytes, opts)
        .map_err(|e| Fault::whole(format!("not a readable FBX file: {}", describe(&e))))
}

/// ufbx's error: its description, and what it was reading when it failed.
pub(super) fn describe(e: &ufbx::Error) -> String {
    let mut problem = e.description.to_string();
    let frames = (e.stack_size as usize).min(e.stack.len());
    if let Some(frame) = e.stack[..frames]
        .iter()
        .map(|f| f.description.to_string())
        .find(|d| !d.is_empty() && *d != problem)
    {
        problem = format!("{problem} ({frame})");
    }
    problem
}

/// An element's name for messages: `kind 'name'`, or `kind #id` where it has none.
pub(super) fn element_place(kind: &str, element: &ufbx::Element) -> String {
    if element.name.is_empty() {
        format!("{kind} #{}", element.typed_id)
    } else {
        format!("{kind} '{}'", &*element.name)
    }
}

/// An element's name, `None` where it has none.
pub(super) fn name(element: &ufbx::Element) -> Option<String> {
    (!element.name.is_empty()).then(|| element.name.to_string())
}
