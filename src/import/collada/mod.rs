//! COLLADA 1.4.1 / 1.5 (`.dae`) import into the same scene data as glTF: the visual scene's
//! node tree (`matrix`, `translate`, `rotate`, `scale`), `instance_controller` skins,
//! triangulated geometry, animations resampled into TRS tracks, `library_animation_clips`,
//! `up_axis` and `unit`, and the common profile's diffuse and emissive colours and diffuse
//! texture. XML is read with roxmltree; every check names the element that fails it.
//!
//! This file only wires the parts, each of which owns its elements and their checks: `xml`
//! (reading the document, `<source>`, the ids), `scene` (the node tree, up axis and unit),
//! `material` (effects and images), `geometry` (polygon lists), `skin` (controllers and vertex
//! weights) and `animation` (curves and clips).

mod animation;
mod geometry;
mod material;
mod scene;
mod skin;
mod xml;

use crate::anim::Skin;
use crate::import::Result;
use crate::model::{Mesh, Model};
use material::Materials;
use scene::Scene;
use std::path::Path;
use xml::{attribute, child, Collada};

/// Parses a COLLADA document; external images are relative to `base` (`None` refuses them).
pub(super) fn parse(file: &str, bytes: &[u8], base: Option<&Path>) -> Result<Model> {
    let doc = xml::document(bytes)?;
    let root = doc.root_element();
    let c = Collada::new(root);
    let scene = Scene::read(&c, root)?;
    let materials = Materials::read(&c, root, base)?;
    let instances = instances(&c, &scene, &materials)?;
    let clips = animation::clips(&c, root, &scene.nodes)?;
    let nodes = scene.model_nodes(&instances.node_mesh, &instances.node_skin);
    let Materials {
        materials,
        textures,
        images,
        ..
    } = materials;
    Ok(Model {
        name: file.to_string(),
        nodes,
        skeleton: scene.skeleton,
        scene_roots: vec![0],
        meshes: instances.meshes,
        skins: instances.skins,
        clips,
        materials,
        textures,
        images,
        cameras: Vec::new(),
        notes: instances.notes,
        extensions_read: Vec::new(),
        extensions_ignored: Vec::new(),
        // Filled for every format alike by `import::parse`.
        bounds: Default::default(),
    })
}

/// The meshes and skins the scene's nodes instance, and which node has which.
struct Instances {
    meshes: Vec<Mesh>,
    skins: Vec<Skin>,
    /// Per skeleton node, its mesh.
    node_mesh: Vec<Option<u32>>,
    /// Per skeleton node, its skin.
    node_skin: Vec<Option<u32>>,
    /// What the import changed on the way (influences dropped past the limit).
    notes: Vec<String>,
}

/// Each node's `instance_geometry` and `instance_controller`, in node order.
fn instances(c: &Collada, scene: &Scene, materials: &Materials) -> Result<Instances> {
    let count = scene.nodes.len() + 1;
    let mut out = Instances {
        meshes: Vec::new(),
        skins: Vec::new(),
        node_mesh: vec![None; count],
        node_skin: vec![None; count],
        notes: Vec::new(),
    };
    for (i, n) in scene.nodes.iter().enumerate() {
        if let Some(instance) = child(n.xml, "instance_geometry") {
            let geometry = c.by_url(instance, attribute(instance, "url")?)?;
            let mesh = geometry::mesh(c, geometry, &materials.bindings(instance), None)?;
            out.node_mesh[i + 1] = Some(out.meshes.len() as u32);
            out.meshes.push(mesh);
        }
        if let Some(instance) = child(n.xml, "instance_controller") {
            let controller = skin::controller(c, instance, scene, &mut out.notes)?;
            let bindings = materials.bindings(instance);
            let mesh =
                geometry::mesh(c, controller.geometry, &bindings, Some(&controller.weights))?;
            out.node_mesh[i + 1] = Some(out.meshes.len() as u32);
            out.node_skin[i + 1] = Some(out.skins.len() as u32);
            out.meshes.push(mesh);
            out.skins.push(controller.skin);
        }
    }
    Ok(out)
}
