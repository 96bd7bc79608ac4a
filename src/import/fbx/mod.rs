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

/// ufbx's error as one line: its description, then what failed (the check, or what the parser
/// expected), the element being read and the file's top-level section, from ufbx's error stack
/// (compiled in by `.cargo/config.toml`; without it the description stands alone).
pub(super) fn describe(e: &ufbx::Error) -> String {
    let problem = e.description.to_string();
    let frames = &e.stack[..(e.stack_size as usize).min(e.stack.len())];
    let mut context: Vec<String> = Vec::new();
    // ufbx's specific descriptions ("Bad DEFLATE data") say more than the check behind them.
    let generic = problem == "Failed to load";
    if let Some(failed) = frames
        .first()
        .filter(|_| generic)
        .and_then(|f| what_failed(&f.description))
    {
        context.push(failed);
    }
    let functions = || frames.iter().map(|f| f.function.as_ref());
    if let Some(element) = functions().find_map(element_read_by) {
        context.push(format!("reading {element}"));
    }
    if let Some(section) = functions().find_map(section_read_by) {
        context.push(format!("in {section}"));
    }
    if context.is_empty() {
        problem
    } else {
        format!("{problem} ({})", context.join(", "))
    }
}

/// ufbx's checks that fail most often on broken files (found by the mutation sweep), in words.
const KNOWN_CHECKS: [(&str, &str); 9] = [
    ("!uc->eof", "the file ends early"),
    ("uc->read_fn", "the file ends early"),
    ("c != '\\0'", "the file ends early"),
    (
        "(size_t)ix < mesh->num_vertices",
        "a polygon's vertex index is beyond the vertices",
    ),
    (
        "end == token->str_data + token->str_len - 1",
        "a malformed number",
    ),
    (
        "current_offset == end_offset || end_offset == 0",
        "a node's contents do not end at its end offset",
    ),
    (
        "offset <= values_end_offset",
        "a node's values run past its end",
    ),
    (
        "encoded_size == decoded_data_size",
        "an array's size does not match its element count",
    ),
    (
        "times->size == values->size",
        "its key times and values differ in count",
    ),
];

/// The innermost frame of ufbx's error stack in words: a parser's expectation, a missing array,
/// a failed check; `None` for a frame that only calls another.
fn what_failed(check: &str) -> Option<String> {
    if let Some(token) = check.strip_prefix("ufbxi_ascii_accept(uc, '") {
        return Some(match token.chars().next()? {
            '}' => "expected '}'".to_string(),
            'N' => "expected a node name".to_string(),
            'I' => "expected an integer".to_string(),
            'F' => "expected a number".to_string(),
            'S' => "expected a string".to_string(),
            c => format!("expected '{c}'"),
        });
    }
    if let Some((_, words)) = KNOWN_CHECKS.iter().find(|(c, _)| *c == check) {
        return Some(words.to_string());
    }
    if let Some(array) = check
        .split_once("ufbxi_find_array(node, ufbxi_")
        .and_then(|(_, rest)| rest.split(',').next())
    {
        return Some(format!("no {array} array"));
    }
    if check.starts_with("ufbxi_") || check.contains("(uc") {
        return None;
    }
    if check.starts_with(|c: char| c.is_ascii_uppercase()) {
        return Some(check.trim().to_string());
    }
    let condition = check.replace("(size_t)", "").replace("uc->", "");
    Some(format!("`{}` does not hold", condition.trim()))
}

/// The kind of element a ufbx reader function reads (`ufbxi_read_mesh`: "mesh"), or the node
/// syntax for its parsers; `None` for the readers of whole sections and helpers.
fn element_read_by(function: &str) -> Option<String> {
    if let Some(kind) = function.strip_prefix("ufbxi_read_") {
        let helpers = ["root", "object", "to", "truncated_array"];
        return (section_read_by(function).is_none() && !helpers.contains(&kind)).then(|| {
            let kind = kind.replace('_', " ");
            let article = if kind.starts_with(['a', 'e', 'i', 'o', 'u']) {
                "an"
            } else {
                "a"
            };
            format!("{article} {kind}")
        });
    }
    match function {
        "ufbxi_ascii_parse_node" | "ufbxi_ascii_next_token" => Some("an ASCII node".to_string()),
        "ufbxi_binary_parse_node" | "ufbxi_binary_parse_multivalue_array" => {
            Some("a binary node".to_string())
        }
        _ => None,
    }
}

/// The top-level FBX node a ufbx reader function reads, by the name the file gives it.
fn section_read_by(function: &str) -> Option<&'static str> {
    Some(match function.strip_prefix("ufbxi_read_")? {
        "header_extension" => "FBXHeaderExtension",
        "document" => "Documents",
        "definitions" => "Definitions",
        "objects" => "Objects",
        "connections" => "Connections",
        "takes" => "Takes",
        _ => return None,
    })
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
