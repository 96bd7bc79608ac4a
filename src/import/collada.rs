//! COLLADA 1.4.1 / 1.5 (`.dae`) import into the same scene data as glTF: the visual scene's
//! node tree (`matrix`, `translate`, `rotate`, `scale`), `instance_controller` skins,
//! triangulated geometry, animations resampled into TRS tracks, `library_animation_clips`,
//! `up_axis` and `unit`, and the common profile's diffuse and emissive colours and diffuse
//! texture. XML is read with roxmltree; every check names the element that fails it.

use super::{gltf::decompose, Fault, Result};
use crate::anim::{Clip, Interpolation, Skeleton, Skin, Timeline, Track, Transform, NO_PARENT};
use crate::model::{
    Image, ImageSource, InfluenceSet, Material, Mesh, Model, Node, Primitive, Sampler, Texture,
    TextureRef, Topology,
};
use glam::{Affine3A, Mat4, Quat, Vec2, Vec3, Vec4};
use roxmltree::{Document, Node as X};
use std::collections::HashMap;
use std::path::Path;

/// Influences kept per vertex (two sets of four), as for glTF.
const MAX_INFLUENCES: usize = 8;
/// Samples per key interval where a curve is not linear (BEZIER).
const SAMPLES_PER_INTERVAL: usize = 4;
/// The most a rotation angle may turn between two samples, in degrees.
const MAX_TURN: f32 = 45.0;
/// A bound on samples per key interval, whatever angles a file claims.
const MAX_PIECES: usize = 64;

/// Where an element is, for messages: its path of tag names and ids.
fn place(n: X) -> String {
    let mut parts: Vec<String> = n
        .ancestors()
        .filter(|a| a.is_element())
        .map(|a| match a.attribute("id") {
            Some(id) => format!("{}[@id='{id}']", a.tag_name().name()),
            None => a.tag_name().name().to_string(),
        })
        .collect();
    parts.reverse();
    // The COLLADA root says nothing.
    parts.into_iter().skip(1).collect::<Vec<_>>().join("/")
}

fn fault(n: X, problem: impl std::fmt::Display) -> Fault {
    Fault::new(place(n), problem)
}

fn child<'a, 'i>(n: X<'a, 'i>, tag: &str) -> Option<X<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(tag))
}

fn children<'a, 'i: 'a>(n: X<'a, 'i>, tag: &'a str) -> impl Iterator<Item = X<'a, 'i>> + 'a {
    n.children().filter(move |c| c.has_tag_name(tag))
}

fn input<'a, 'i>(parent: X<'a, 'i>, semantic: &str) -> Option<X<'a, 'i>> {
    parent
        .children()
        .find(|i| i.has_tag_name("input") && i.attribute("semantic") == Some(semantic))
}

/// Inputs read one index each at their offsets: how many indices a corner takes.
fn input_stride(inputs: &[X]) -> Result<usize> {
    let mut stride = 1;
    for i in inputs {
        if let Some(o) = i.attribute("offset") {
            match o.parse::<usize>() {
                Ok(o) if o < 64 => stride = stride.max(o + 1),
                _ => return Err(fault(*i, format!("offset '{o}' is not below 64"))),
            }
        }
    }
    Ok(stride)
}

fn need<'a, 'i>(n: X<'a, 'i>, tag: &str) -> Result<X<'a, 'i>> {
    child(n, tag).ok_or_else(|| fault(n, format!("has no <{tag}>")))
}

fn attribute<'a>(n: X<'a, '_>, name: &str) -> Result<&'a str> {
    n.attribute(name)
        .ok_or_else(|| fault(n, format!("has no '{name}' attribute")))
}

fn floats(n: X) -> Result<Vec<f32>> {
    let text = n.text().unwrap_or("");
    text.split_ascii_whitespace()
        .map(|w| {
            w.parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| fault(n, format!("'{w}' is not a finite number")))
        })
        .collect()
}

fn uints(n: X) -> Result<Vec<u32>> {
    let text = n.text().unwrap_or("");
    text.split_ascii_whitespace()
        .map(|w| {
            w.parse::<u32>()
                .map_err(|_| fault(n, format!("'{w}' is not an index")))
        })
        .collect()
}

/// COLLADA matrices are written row by row.
fn matrix(values: &[f32]) -> Mat4 {
    Mat4::from_cols_slice(values).transpose()
}

/// A `<source>`: its array and the accessor's stride and count.
struct Source<'a, 'i> {
    node: X<'a, 'i>,
    floats: Vec<f32>,
    names: Vec<String>,
    stride: usize,
    count: usize,
}

impl Source<'_, '_> {
    fn float_item(&self, i: usize) -> Result<&[f32]> {
        let start = i * self.stride;
        self.floats
            .get(start..start + self.stride)
            .filter(|_| i < self.count)
            .ok_or_else(|| fault(self.node, format!("no element {i} (it has {})", self.count)))
    }

    /// The first `count × stride` numbers, which must be there.
    fn numbers(&self) -> Result<&[f32]> {
        self.floats
            .get(..self.count * self.stride)
            .ok_or_else(|| fault(self.node, "needs a float_array"))
    }
}

struct Collada<'a, 'i> {
    ids: HashMap<&'a str, X<'a, 'i>>,
}

impl<'a, 'i> Collada<'a, 'i> {
    fn by_url(&self, from: X<'a, 'i>, url: &str) -> Result<X<'a, 'i>> {
        let id = url.strip_prefix('#').unwrap_or(url);
        self.ids
            .get(id)
            .copied()
            .ok_or_else(|| fault(from, format!("'{url}' names no element")))
    }

    fn source(&self, from: X<'a, 'i>, url: &str) -> Result<Source<'a, 'i>> {
        let node = self.by_url(from, url)?;
        if !node.has_tag_name("source") {
            return Err(fault(from, format!("'{url}' is not a <source>")));
        }
        let technique = need(node, "technique_common")?;
        let accessor = need(technique, "accessor")?;
        let stride = accessor
            .attribute("stride")
            .map_or(Ok(1), |s| s.parse::<usize>())
            .map_err(|_| fault(accessor, "bad stride"))?
            .max(1);
        let count: usize = attribute(accessor, "count")?
            .parse()
            .map_err(|_| fault(accessor, "bad count"))?;
        let (floats, names) = if let Some(a) = child(node, "float_array") {
            (floats(a)?, Vec::new())
        } else if let Some(a) = child(node, "Name_array").or_else(|| child(node, "IDREF_array")) {
            let names: Vec<String> = a
                .text()
                .unwrap_or("")
                .split_ascii_whitespace()
                .map(str::to_string)
                .collect();
            (Vec::new(), names)
        } else {
            return Err(fault(node, "has no float_array, Name_array or IDREF_array"));
        };
        let have = floats.len().max(names.len());
        if count.checked_mul(stride).is_none_or(|n| n > have) {
            return Err(fault(
                accessor,
                format!("{count} elements of {stride} need more than the {have} values there"),
            ));
        }
        Ok(Source {
            node,
            floats,
            names,
            stride,
            count,
        })
    }
}

/// One node of the visual scene, in depth-first order.
struct SceneNode<'a, 'i> {
    xml: X<'a, 'i>,
    parent: u32,
    /// Its transform elements in order: (sid, kind, values).
    elements: Vec<(Option<&'a str>, &'a str, Vec<f32>)>,
}

fn element_matrix(kind: &str, v: &[f32]) -> Mat4 {
    match kind {
        "matrix" => matrix(v),
        "translate" => Mat4::from_translation(Vec3::new(v[0], v[1], v[2])),
        "scale" => Mat4::from_scale(Vec3::new(v[0], v[1], v[2])),
        "rotate" => {
            let axis = Vec3::new(v[0], v[1], v[2]);
            if axis.length_squared() < 1e-12 {
                Mat4::IDENTITY
            } else {
                Mat4::from_axis_angle(axis.normalize(), v[3].to_radians())
            }
        }
        _ => Mat4::IDENTITY,
    }
}

fn compose(elements: &[(Option<&str>, &str, Vec<f32>)]) -> Mat4 {
    elements.iter().fold(Mat4::IDENTITY, |m, (_, kind, v)| {
        m * element_matrix(kind, v)
    })
}

fn to_transform(n: X, m: &Mat4) -> Result<Transform> {
    decompose(m).ok_or_else(|| fault(n, "the transform shears or projects; it cannot be posed"))
}

/// A curve of one channel: key times, values (`width` each), per-key interpolation and, for
/// BEZIER keys, tangents as (time, value) control points.
struct Curve {
    times: Vec<f32>,
    values: Vec<f32>,
    width: usize,
    interpolation: Vec<String>,
    in_tangents: Vec<f32>,
    out_tangents: Vec<f32>,
}

impl Curve {
    fn value(&self, t: f32, out: &mut [f32]) {
        let w = self.width;
        let n = self.times.len();
        let at = |k: usize| &self.values[k * w..k * w + w];
        if t <= self.times[0] || n == 1 {
            out.copy_from_slice(at(0));
            return;
        }
        if t >= self.times[n - 1] {
            out.copy_from_slice(at(n - 1));
            return;
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let u = (t - t0) / (t1 - t0);
        match self.interpolation.get(k).map(String::as_str) {
            Some("STEP") => out.copy_from_slice(at(k)),
            Some("BEZIER") if self.out_tangents.len() >= 2 * w * n => {
                // Each component is a 2D Bézier curve (time, value); find its parameter at t.
                for (c, value) in out.iter_mut().enumerate() {
                    let p0 = Vec2::new(t0, at(k)[c]);
                    let p3 = Vec2::new(t1, at(k + 1)[c]);
                    let o = 2 * (k * w + c);
                    let i = 2 * ((k + 1) * w + c);
                    let p1 = Vec2::new(self.out_tangents[o], self.out_tangents[o + 1]);
                    let p2 = Vec2::new(self.in_tangents[i], self.in_tangents[i + 1]);
                    let point = |s: f32| {
                        let r = 1.0 - s;
                        p0 * r * r * r
                            + p1 * 3.0 * r * r * s
                            + p2 * 3.0 * r * s * s
                            + p3 * s * s * s
                    };
                    let (mut lo, mut hi) = (0.0f32, 1.0f32);
                    for _ in 0..32 {
                        let mid = 0.5 * (lo + hi);
                        if point(mid).x < t {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    *value = point(0.5 * (lo + hi)).y;
                }
            }
            _ => {
                for (c, value) in out.iter_mut().enumerate() {
                    *value = at(k)[c] + (at(k + 1)[c] - at(k)[c]) * u;
                }
            }
        }
    }
}

/// A channel aimed at one transform element (or part of it) of a node.
struct Channel {
    node: u32,
    element: usize,
    /// Which of the element's values it drives (`None`: all of them).
    component: Option<usize>,
    curve: Curve,
    /// The `<animation>` (top-level) it belongs to, for clips.
    animation: usize,
}

pub(super) fn parse(file: &str, bytes: &[u8], base: Option<&Path>) -> Result<Model> {
    let text =
        std::str::from_utf8(bytes).map_err(|e| Fault::whole(format!("not UTF-8 XML: {e}")))?;
    let options = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: 50_000_000,
        ..roxmltree::ParsingOptions::default()
    };
    let doc = Document::parse_with_options(text, options)
        .map_err(|e| Fault::whole(format!("not well-formed XML: {e}")))?;
    let root = doc.root_element();
    if !root.has_tag_name("COLLADA") {
        return Err(Fault::whole(format!(
            "not a COLLADA file: the root element is <{}>",
            root.tag_name().name()
        )));
    }
    let mut ids = HashMap::new();
    for n in root.descendants().filter(X::is_element) {
        if let Some(id) = n.attribute("id") {
            ids.insert(id, n);
        }
    }
    let c = Collada { ids };

    // Z up becomes Y up and the unit becomes the metre in one synthetic root, as COLLADA2GLTF
    // does, so a .dae and its .glb land in the same place.
    let asset = child(root, "asset");
    let up = asset
        .and_then(|a| child(a, "up_axis"))
        .and_then(|u| u.text())
        .map(str::trim)
        .unwrap_or("Y_UP");
    let metre = asset
        .and_then(|a| child(a, "unit"))
        .and_then(|u| u.attribute("meter"))
        .map_or(Ok(1.0), |m| m.parse::<f32>())
        .map_err(|_| Fault::new("asset/unit", "bad 'meter'"))?;
    if !(metre.is_finite() && metre > 0.0) {
        return Err(Fault::new("asset/unit", "'meter' must be above 0"));
    }
    let axis = match up {
        "Y_UP" => Mat4::IDENTITY,
        "Z_UP" => Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2),
        "X_UP" => Mat4::from_rotation_z(std::f32::consts::FRAC_PI_2),
        other => {
            return Err(Fault::new(
                "asset/up_axis",
                format!("'{other}' is not X_UP, Y_UP or Z_UP"),
            ))
        }
    };
    let world = axis * Mat4::from_scale(Vec3::splat(metre));

    let scene_ref = child(root, "scene")
        .and_then(|s| child(s, "instance_visual_scene"))
        .ok_or_else(|| Fault::new("scene", "no <instance_visual_scene>"))?;
    let visual = c.by_url(scene_ref, attribute(scene_ref, "url")?)?;

    // Nodes, depth first; index 0 is the synthetic root.
    let mut nodes: Vec<SceneNode> = Vec::new();
    let mut stack: Vec<(X, u32)> = children(visual, "node").map(|n| (n, 0)).collect();
    stack.reverse();
    while let Some((n, parent)) = stack.pop() {
        if child(n, "instance_node").is_some() {
            return Err(fault(n, "<instance_node> is not supported"));
        }
        let mut elements = Vec::new();
        for e in n.children().filter(X::is_element) {
            let kind = e.tag_name().name();
            let width = match kind {
                "matrix" => 16,
                "translate" | "scale" => 3,
                "rotate" => 4,
                "lookat" | "skew" => return Err(fault(e, format!("<{kind}> is not supported"))),
                _ => continue,
            };
            let v = floats(e)?;
            if v.len() != width {
                return Err(fault(e, format!("{} values, need {width}", v.len())));
            }
            elements.push((e.attribute("sid"), kind, v));
        }
        let index = nodes.len() as u32 + 1;
        nodes.push(SceneNode {
            xml: n,
            parent,
            elements,
        });
        let mut kids: Vec<X> = children(n, "node").collect();
        kids.reverse();
        stack.extend(kids.into_iter().map(|k| (k, index)));
    }
    let count = nodes.len() + 1;
    let mut parents = vec![NO_PARENT];
    let root_name = match up {
        "Z_UP" => "Z_UP",
        "X_UP" => "X_UP",
        _ => "Y_UP",
    };
    let mut rest = vec![decompose(&world).ok_or_else(|| Fault::new("asset", "bad axis"))?];
    for n in &nodes {
        parents.push(n.parent);
        rest.push(to_transform(n.xml, &compose(&n.elements))?);
    }
    let find_node = |from: X, name: &str, within: Option<u32>| -> Result<u32> {
        let under = |i: usize| {
            within.is_none_or(|r| {
                let mut k = i as u32;
                loop {
                    if k == r {
                        return true;
                    }
                    k = parents[k as usize];
                    if k == NO_PARENT {
                        return false;
                    }
                }
            })
        };
        let hit = |key: &dyn Fn(&SceneNode) -> bool| {
            nodes
                .iter()
                .enumerate()
                .position(|(i, n)| under(i + 1) && key(n))
                .map(|i| i as u32 + 1)
        };
        hit(&|n| n.xml.attribute("sid") == Some(name))
            .or_else(|| hit(&|n| n.xml.attribute("id") == Some(name)))
            .or_else(|| hit(&|n| n.xml.attribute("name") == Some(name)))
            .ok_or_else(|| fault(from, format!("joint '{name}' names no node")))
    };

    // Materials: effect colours and the diffuse texture.
    let mut materials = Vec::new();
    let mut material_index: HashMap<&str, u32> = HashMap::new();
    let mut images: Vec<Image> = Vec::new();
    let mut textures: Vec<Texture> = Vec::new();
    if let Some(library) = child(root, "library_materials") {
        for m in children(library, "material") {
            let effect = need(m, "instance_effect")?;
            let effect = c.by_url(effect, attribute(effect, "url")?)?;
            let material = effect_material(&c, effect, base, &mut images, &mut textures)?;
            if let Some(id) = m.attribute("id") {
                material_index.insert(id, materials.len() as u32);
            }
            materials.push(Material {
                name: m
                    .attribute("name")
                    .or(m.attribute("id"))
                    .map(str::to_string),
                ..material
            });
        }
    }

    // Geometry and skins, per node that instances them.
    let mut meshes: Vec<Mesh> = Vec::new();
    let mut skins: Vec<Skin> = Vec::new();
    let mut notes = Vec::new();
    let mut node_mesh = vec![None; count];
    let mut node_skin = vec![None; count];
    for (i, n) in nodes.iter().enumerate() {
        let bindings = |instance: X| -> HashMap<String, u32> {
            instance
                .descendants()
                .filter(|d| d.has_tag_name("instance_material"))
                .filter_map(|im| {
                    let symbol = im.attribute("symbol")?;
                    let target = im.attribute("target")?.trim_start_matches('#');
                    Some((symbol.to_string(), *material_index.get(target)?))
                })
                .collect()
        };
        if let Some(instance) = child(n.xml, "instance_geometry") {
            let geometry = c.by_url(instance, attribute(instance, "url")?)?;
            let mesh = geometry_mesh(&c, geometry, &bindings(instance), None)?;
            node_mesh[i + 1] = Some(meshes.len() as u32);
            meshes.push(mesh);
        }
        if let Some(instance) = child(n.xml, "instance_controller") {
            let controller = c.by_url(instance, attribute(instance, "url")?)?;
            let skin_xml = child(controller, "skin").ok_or_else(|| {
                fault(
                    controller,
                    "has no <skin> (morph controllers are not supported)",
                )
            })?;
            let geometry = c.by_url(skin_xml, attribute(skin_xml, "source")?)?;
            let shape = match child(skin_xml, "bind_shape_matrix") {
                Some(b) => {
                    let v = floats(b)?;
                    if v.len() != 16 {
                        return Err(fault(b, "needs 16 values"));
                    }
                    matrix(&v)
                }
                None => Mat4::IDENTITY,
            };
            let joints_xml = need(skin_xml, "joints")?;
            let joint_names = input(joints_xml, "JOINT")
                .ok_or_else(|| fault(joints_xml, "has no JOINT input"))?;
            let joint_names = c.source(joint_names, attribute(joint_names, "source")?)?;
            let ibm = input(joints_xml, "INV_BIND_MATRIX")
                .ok_or_else(|| fault(joints_xml, "has no INV_BIND_MATRIX input"))?;
            let ibm = c.source(ibm, attribute(ibm, "source")?)?;
            if ibm.stride != 16 || ibm.count < joint_names.count {
                return Err(fault(
                    ibm.node,
                    format!("{} matrices for {} joints", ibm.count, joint_names.count),
                ));
            }
            let skeleton_root = match child(instance, "skeleton").and_then(|s| s.text()) {
                Some(url) => Some(find_node(
                    instance,
                    url.trim().trim_start_matches('#'),
                    None,
                )?),
                None => None,
            };
            // Joint indices are 16-bit on the GPU, and a skin needs a joint to follow.
            if joint_names.names.len() < joint_names.count {
                return Err(fault(
                    joint_names.node,
                    "joints need a Name_array or IDREF_array",
                ));
            }
            // One index more stays free for the bind shape (joint -1).
            if joint_names.count == 0 || joint_names.count >= u16::MAX as usize {
                return Err(fault(
                    joint_names.node,
                    format!("{} joints (need 1 to 65534)", joint_names.count),
                ));
            }
            let mut joints = Vec::new();
            let mut inverse_bind = Vec::new();
            for (j, name) in joint_names.names.iter().take(joint_names.count).enumerate() {
                let node = find_node(joint_names.node, name, skeleton_root)
                    .or_else(|_| find_node(joint_names.node, name, None))?;
                joints.push(node);
                let m = matrix(ibm.float_item(j)?) * shape;
                let affine = Affine3A::from_mat4(m);
                if !Mat4::from(affine).abs_diff_eq(
                    m,
                    1e-4 * m
                        .abs()
                        .to_cols_array()
                        .iter()
                        .fold(1.0f32, |a, b| a.max(*b)),
                ) {
                    return Err(fault(ibm.node, format!("matrix {j} is not affine")));
                }
                inverse_bind.push(affine);
            }
            // Weights per position index of the geometry.
            let weights_xml = need(skin_xml, "vertex_weights")?;
            let per_position = vertex_weights(&c, weights_xml, joints.len(), &mut notes)?;
            if per_position
                .iter()
                .flatten()
                .any(|&(j, _)| j as usize == joints.len())
            {
                // Influences on the bind shape follow the synthetic root (the axis and unit
                // conversion every joint's world starts with): they stay where the bind shape
                // puts them.
                joints.push(0);
                inverse_bind.push(Affine3A::from_mat4(shape));
            }
            let mesh = geometry_mesh(&c, geometry, &bindings(instance), Some(&per_position))?;
            node_mesh[i + 1] = Some(meshes.len() as u32);
            node_skin[i + 1] = Some(skins.len() as u32);
            meshes.push(mesh);
            skins.push(Skin {
                name: controller.attribute("name").map(str::to_string),
                joints,
                inverse_bind,
            });
        }
    }

    // Animations: every channel, then a clip per animation_clip (or one for the whole file).
    let mut channels: Vec<Channel> = Vec::new();
    let mut animation_ids: Vec<Option<&str>> = Vec::new();
    if let Some(library) = child(root, "library_animations") {
        for (a, animation) in children(library, "animation").enumerate() {
            animation_ids.push(animation.attribute("id"));
            for channel in animation
                .descendants()
                .filter(|d| d.has_tag_name("channel"))
            {
                channels.push(build_channel(&c, channel, &nodes, a)?);
            }
        }
    }
    let mut clips = Vec::new();
    let clip_library = child(root, "library_animation_clips");
    match clip_library {
        Some(library) => {
            for clip in children(library, "animation_clip") {
                let mut chosen = Vec::new();
                for instance in children(clip, "instance_animation") {
                    let url = attribute(instance, "url")?;
                    let id = url.trim_start_matches('#');
                    let a = animation_ids
                        .iter()
                        .position(|x| *x == Some(id))
                        .ok_or_else(|| fault(instance, format!("'{url}' names no animation")))?;
                    chosen.push(a);
                }
                let picked: Vec<&Channel> = channels
                    .iter()
                    .filter(|ch| chosen.contains(&ch.animation))
                    .collect();
                clips.push(build_clip(
                    clip,
                    clip.attribute("name").or(clip.attribute("id")),
                    &picked,
                    &nodes,
                )?);
            }
        }
        None if !channels.is_empty() => {
            let all: Vec<&Channel> = channels.iter().collect();
            clips.push(build_clip(root, None, &all, &nodes)?);
        }
        None => {}
    }

    let mut model_nodes = vec![Node {
        name: Some(root_name.to_string()),
        source: 0,
        mesh: None,
        skin: None,
    }];
    for (i, n) in nodes.iter().enumerate() {
        model_nodes.push(Node {
            name: n
                .xml
                .attribute("name")
                .or(n.xml.attribute("id"))
                .map(str::to_string),
            source: i as u32 + 1,
            mesh: node_mesh[i + 1],
            skin: node_skin[i + 1],
        });
    }
    Ok(Model {
        name: file.to_string(),
        nodes: model_nodes,
        skeleton: Skeleton { parents, rest },
        scene_roots: vec![0],
        meshes,
        skins,
        clips,
        materials,
        textures,
        images,
        notes,
    })
}

/// The common profile's colours and diffuse texture of `effect`.
fn effect_material(
    c: &Collada,
    effect: X,
    base: Option<&Path>,
    images: &mut Vec<Image>,
    textures: &mut Vec<Texture>,
) -> Result<Material> {
    let mut m = Material {
        // Phong-era materials are not metals.
        metallic: 0.0,
        roughness: 0.7,
        ..Material::default()
    };
    let Some(profile) = child(effect, "profile_COMMON") else {
        return Ok(m);
    };
    let Some(technique) = child(profile, "technique") else {
        return Ok(m);
    };
    let Some(shading) = ["phong", "blinn", "lambert", "constant"]
        .iter()
        .find_map(|s| child(technique, s))
    else {
        return Ok(m);
    };
    let colour = |n: X| -> Result<Option<Vec4>> {
        match child(n, "color") {
            Some(col) => {
                let v = floats(col)?;
                if v.len() < 3 {
                    return Err(fault(col, "needs 3 or 4 values"));
                }
                Ok(Some(Vec4::new(
                    v[0],
                    v[1],
                    v[2],
                    v.get(3).copied().unwrap_or(1.0),
                )))
            }
            None => Ok(None),
        }
    };
    if let Some(diffuse) = child(shading, "diffuse") {
        if let Some(col) = colour(diffuse)? {
            m.base_color = col;
        }
        if let Some(tex) = child(diffuse, "texture") {
            if let Some(image) = texture_image(c, profile, tex, base) {
                images.push(image);
                textures.push(Texture {
                    image: images.len() as u32 - 1,
                    sampler: Sampler::default(),
                });
                m.base_color = Vec4::ONE;
                m.base_color_texture = Some(TextureRef {
                    texture: textures.len() as u32 - 1,
                    tex_coord: 0,
                });
            }
        }
    }
    if let Some(emission) = child(shading, "emission") {
        if let Some(col) = colour(emission)? {
            m.emissive = col.truncate();
        }
    }
    if let Some(ambient) = child(shading, "ambient") {
        m.ambient = colour(ambient)?.map(Vec4::truncate);
    }
    m.double_sided = effect
        .descendants()
        .any(|d| d.has_tag_name("double_sided") && d.text().map(str::trim) == Some("1"));
    Ok(m)
}

/// `<texture texture="sampler">` → newparam sampler2D → surface → image → file.
fn texture_image(c: &Collada, profile: X, tex: X, base: Option<&Path>) -> Option<Image> {
    let param = |sid: &str| {
        profile
            .descendants()
            .find(|d| d.has_tag_name("newparam") && d.attribute("sid") == Some(sid))
    };
    let name = tex.attribute("texture")?;
    let image_id = match param(name) {
        Some(sampler) => {
            let source = sampler
                .descendants()
                .find(|d| d.has_tag_name("source"))
                .and_then(|s| s.text());
            match source.map(str::trim).and_then(param) {
                Some(surface) => surface
                    .descendants()
                    .find(|d| d.has_tag_name("init_from"))
                    .and_then(|i| i.text())?
                    .trim()
                    .to_string(),
                // COLLADA 1.5: the sampler names the image itself.
                None => sampler
                    .descendants()
                    .find(|d| d.has_tag_name("instance_image"))
                    .and_then(|i| i.attribute("url"))?
                    .trim_start_matches('#')
                    .to_string(),
            }
        }
        None => name.to_string(),
    };
    let image = c.ids.get(image_id.as_str())?;
    let init = image.descendants().find(|d| d.has_tag_name("init_from"))?;
    let uri = init
        .children()
        .find(|d| d.has_tag_name("ref"))
        .and_then(|r| r.text())
        .or(init.text())?
        .trim();
    let source = match base {
        Some(base) => {
            let relative = uri.strip_prefix("file://").unwrap_or(uri);
            if Path::new(relative).is_absolute() || relative.split(['/', '\\']).any(|p| p == "..") {
                ImageSource::Unreadable(format!("'{uri}' is not a file beside the model"))
            } else {
                ImageSource::File(base.join(relative))
            }
        }
        None => ImageSource::Unreadable("external files are not allowed here".into()),
    };
    Some(super::image::image(
        image
            .attribute("name")
            .or(image.attribute("id"))
            .map(str::to_string),
        None,
        source,
    ))
}

/// Each position's (joint, weight) list, the largest [`MAX_INFLUENCES`] kept.
fn vertex_weights(
    c: &Collada,
    weights: X,
    joints: usize,
    notes: &mut Vec<String>,
) -> Result<Vec<Vec<(u16, f32)>>> {
    let count: usize = attribute(weights, "count")?
        .parse()
        .map_err(|_| fault(weights, "bad count"))?;
    let inputs: Vec<X> = children(weights, "input").collect();
    let stride = input_stride(&inputs)?;
    let offset = |semantic: &str| -> Result<(usize, X)> {
        let i = inputs
            .iter()
            .find(|i| i.attribute("semantic") == Some(semantic))
            .ok_or_else(|| fault(weights, format!("has no {semantic} input")))?;
        let o = attribute(*i, "offset")?
            .parse::<usize>()
            .map_err(|_| fault(*i, "bad offset"))?;
        Ok((o, *i))
    };
    let (joint_at, _) = offset("JOINT")?;
    let (weight_at, weight_input) = offset("WEIGHT")?;
    let weight_source = c.source(weight_input, attribute(weight_input, "source")?)?;
    let vcount = uints(need(weights, "vcount")?)?;
    // Joint -1 means the bind shape itself, so <v> holds signed indices.
    let v_node = need(weights, "v")?;
    let v: Vec<i64> = v_node
        .text()
        .unwrap_or("")
        .split_ascii_whitespace()
        .map(|w| {
            w.parse::<i64>()
                .ok()
                .filter(|&x| x >= -1 && x <= u32::MAX as i64)
                .ok_or_else(|| fault(v_node, format!("'{w}' is not an index")))
        })
        .collect::<Result<_>>()?;
    if vcount.len() != count {
        return Err(fault(
            weights,
            format!("vcount has {} entries for {count} vertices", vcount.len()),
        ));
    }
    let total: usize = vcount.iter().map(|&n| n as usize).sum();
    if total.checked_mul(stride).is_none_or(|n| n != v.len()) {
        return Err(fault(
            weights,
            format!(
                "<v> has {} indices, vcount needs {} × {stride}",
                v.len(),
                total
            ),
        ));
    }
    let mut out = Vec::with_capacity(count);
    let mut at = 0;
    let mut trimmed = 0;
    for &n in &vcount {
        let mut list = Vec::with_capacity(n as usize);
        for _ in 0..n {
            // Joint -1 is the bind shape itself: index `joints`, which the caller makes a joint
            // that does not move.
            let j = match v[at + joint_at] {
                -1 => joints,
                j if (j as usize) < joints => j as usize,
                j => {
                    return Err(fault(
                        weights,
                        format!("joint index {j} is not below {joints}"),
                    ))
                }
            };
            let w = usize::try_from(v[at + weight_at])
                .map_err(|_| fault(weights, "a weight index of -1"))?;
            at += stride;
            let weight = *weight_source
                .floats
                .get(w)
                .ok_or_else(|| fault(weights, format!("weight index {w} is outside its source")))?;
            if weight < 0.0 {
                return Err(fault(weights, format!("negative weight {weight}")));
            }
            if weight > 0.0 {
                list.push((j as u16, weight));
            }
        }
        if list.len() > MAX_INFLUENCES {
            list.sort_by(|a, b| b.1.total_cmp(&a.1));
            list.truncate(MAX_INFLUENCES);
            trimmed += 1;
        }
        let sum: f32 = list.iter().map(|x| x.1).sum();
        for x in &mut list {
            x.1 /= sum.max(f32::MIN_POSITIVE);
        }
        out.push(list);
    }
    if trimmed > 0 {
        notes.push(format!(
            "{}: {trimmed} vertices had more than {MAX_INFLUENCES} influences; the {MAX_INFLUENCES} largest were kept and renormalised",
            place(weights)
        ));
    }
    Ok(out)
}

/// The source an input names, refused when its elements have fewer than `least` values.
fn with_stride<'a, 'i>(
    c: &Collada<'a, 'i>,
    found: Option<(usize, X<'a, 'i>)>,
    least: usize,
) -> Result<Option<(usize, Source<'a, 'i>)>> {
    match found {
        Some((o, i)) => {
            let s = c.source(i, attribute(i, "source")?)?;
            if s.stride < least {
                return Err(fault(s.node, format!("needs {least} values per element")));
            }
            Ok(Some((o, s)))
        }
        None => Ok(None),
    }
}

/// A geometry's triangles as one primitive per polygon list, with skin influences per position
/// when given.
fn geometry_mesh<'a, 'i>(
    c: &Collada<'a, 'i>,
    geometry: X<'a, 'i>,
    materials: &HashMap<String, u32>,
    influences: Option<&[Vec<(u16, f32)>]>,
) -> Result<Mesh> {
    let mesh = child(geometry, "mesh")
        .ok_or_else(|| fault(geometry, "has no <mesh> (only meshes are supported)"))?;
    let vertices = need(mesh, "vertices")?;
    let position_input = children(vertices, "input")
        .find(|i| i.attribute("semantic") == Some("POSITION"))
        .ok_or_else(|| fault(vertices, "has no POSITION input"))?;
    let positions = c.source(position_input, attribute(position_input, "source")?)?;
    if positions.stride < 3 {
        return Err(fault(positions.node, "positions need 3 values each"));
    }
    if let Some(w) = influences {
        if w.len() != positions.count {
            return Err(fault(
                mesh,
                format!(
                    "{} skinned vertices for {} positions",
                    w.len(),
                    positions.count
                ),
            ));
        }
    }
    let mut primitives = Vec::new();
    for list in mesh.children().filter(|n| {
        matches!(
            n.tag_name().name(),
            "triangles"
                | "polylist"
                | "polygons"
                | "trifans"
                | "tristrips"
                | "lines"
                | "linestrips"
        )
    }) {
        let kind = list.tag_name().name();
        if !matches!(kind, "triangles" | "polylist" | "polygons") {
            return Err(fault(list, format!("<{kind}> is not supported")));
        }
        let inputs: Vec<X> = children(list, "input").collect();
        let stride = input_stride(&inputs)?;
        let find = |semantic: &str| -> Result<Option<(usize, X)>> {
            match inputs.iter().find(|i| {
                i.attribute("semantic") == Some(semantic)
                    && (semantic != "TEXCOORD"
                        || i.attribute("set").is_none_or(|s| s == "0" || s == "1"))
            }) {
                Some(i) => Ok(Some((
                    attribute(*i, "offset")?
                        .parse()
                        .map_err(|_| fault(*i, "bad offset"))?,
                    *i,
                ))),
                None => Ok(None),
            }
        };
        let (vertex_at, _) = find("VERTEX")?.ok_or_else(|| fault(list, "has no VERTEX input"))?;
        let normal = with_stride(c, find("NORMAL")?, 3)?;
        let uv = with_stride(c, find("TEXCOORD")?, 2)?;
        // Polygons as lists of corners (each `stride` indices).
        let mut polygons: Vec<Vec<u32>> = Vec::new();
        match kind {
            "triangles" => {
                let p = uints(need(list, "p")?)?;
                polygons.extend(p.chunks(3 * stride).map(<[u32]>::to_vec));
            }
            "polylist" => {
                let vcount = uints(need(list, "vcount")?)?;
                let p = uints(need(list, "p")?)?;
                let mut at = 0;
                for &n in &vcount {
                    let len = n as usize * stride;
                    let corners = p.get(at..at + len).ok_or_else(|| {
                        fault(
                            list,
                            format!("<p> has {} indices, vcount needs more", p.len()),
                        )
                    })?;
                    polygons.push(corners.to_vec());
                    at += len;
                }
            }
            _ => {
                for p in children(list, "p") {
                    polygons.push(uints(p)?);
                }
            }
        }
        let mut prim_positions = Vec::new();
        let mut normals = Vec::new();
        let mut uvs = Vec::new();
        let mut weights: Vec<Vec<(u16, f32)>> = Vec::new();
        let mut indices = Vec::new();
        let mut seen: HashMap<Vec<u32>, u32> = HashMap::new();
        for polygon in &polygons {
            if polygon.len() % stride != 0 || polygon.len() < 3 * stride {
                return Err(fault(
                    list,
                    format!(
                        "a polygon of {} indices with {stride} inputs",
                        polygon.len()
                    ),
                ));
            }
            let mut corners = Vec::new();
            for corner in polygon.chunks(stride) {
                let key = corner.to_vec();
                let index = match seen.get(&key) {
                    Some(&i) => i,
                    None => {
                        let p = corner[vertex_at] as usize;
                        let xyz = positions.float_item(p)?;
                        prim_positions.push(Vec3::new(xyz[0], xyz[1], xyz[2]));
                        if let Some((o, s)) = &normal {
                            let n = s.float_item(corner[*o] as usize)?;
                            normals.push(Vec3::new(n[0], n[1], n[2]));
                        }
                        if let Some((o, s)) = &uv {
                            let t = s.float_item(corner[*o] as usize)?;
                            // COLLADA's v runs up the image, glTF's down.
                            uvs.push(Vec2::new(t[0], 1.0 - t[1]));
                        }
                        if let Some(w) = influences {
                            weights.push(w[p].clone());
                        }
                        let i = prim_positions.len() as u32 - 1;
                        seen.insert(key, i);
                        i
                    }
                };
                corners.push(index);
            }
            // A fan: polygons are convex in practice.
            for k in 1..corners.len() - 1 {
                indices.extend([corners[0], corners[k], corners[k + 1]]);
            }
        }
        let n = prim_positions.len();
        let sets = influences.map_or(0, |_| {
            weights
                .iter()
                .map(Vec::len)
                .max()
                .unwrap_or(0)
                .div_ceil(4)
                .max(1)
        });
        let mut influence_sets: Vec<InfluenceSet> = (0..sets)
            .map(|_| InfluenceSet {
                joints: vec![[0; 4]; n],
                weights: vec![[0.0; 4]; n],
            })
            .collect();
        for (v, list) in weights.iter().enumerate() {
            for (k, &(j, w)) in list.iter().enumerate() {
                influence_sets[k / 4].joints[v][k % 4] = j;
                influence_sets[k / 4].weights[v][k % 4] = w;
            }
            if list.is_empty() && sets > 0 {
                // Bound to the bind shape alone: follow the first joint.
                influence_sets[0].weights[v][0] = 1.0;
            }
        }
        let (normals, normals_generated) = if normals.len() == n {
            (normals, false)
        } else {
            (
                super::gltf::face_normals(&prim_positions, Topology::Triangles, Some(&indices)),
                true,
            )
        };
        let (min, max) = prim_positions.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(a, b), &p| (a.min(p), b.max(p)),
        );
        primitives.push(Primitive {
            topology: Topology::Triangles,
            positions: prim_positions,
            normals,
            normals_generated,
            uvs: (uvs.len() == n && n > 0).then_some(uvs),
            tangents: None,
            tangents_generated: false,
            influences: influence_sets,
            indices: Some(indices),
            material: list
                .attribute("material")
                .and_then(|s| materials.get(s).copied()),
            morph_targets: 0,
            min: if n > 0 { min } else { Vec3::ZERO },
            max: if n > 0 { max } else { Vec3::ZERO },
        });
    }
    Ok(Mesh {
        name: geometry
            .attribute("name")
            .or(geometry.attribute("id"))
            .map(str::to_string),
        primitives,
    })
}

/// A channel: its sampler's curve and the node element it drives (`node/sid`, `node/sid.ANGLE`,
/// `node/sid.X`, `node/sid(3)`).
fn build_channel(
    c: &Collada,
    channel: X,
    nodes: &[SceneNode],
    animation: usize,
) -> Result<Channel> {
    let target = attribute(channel, "target")?;
    let (node_id, rest) = target
        .split_once('/')
        .ok_or_else(|| fault(channel, format!("target '{target}' has no '/'")))?;
    let node = nodes
        .iter()
        .position(|n| n.xml.attribute("id") == Some(node_id))
        .ok_or_else(|| fault(channel, format!("target '{target}' names no node")))?;
    let (sid, member) = match rest.find(['.', '(']) {
        Some(k) => (&rest[..k], Some(&rest[k..])),
        None => (rest, None),
    };
    let element = nodes[node]
        .elements
        .iter()
        .position(|(s, _, _)| *s == Some(sid))
        .ok_or_else(|| {
            fault(
                channel,
                format!("target '{target}': node '{node_id}' has no transform '{sid}'"),
            )
        })?;
    let kind = nodes[node].elements[element].1;
    let component = match member {
        None => None,
        Some(m) => Some(match (kind, m) {
            ("rotate", ".ANGLE") => 3,
            (_, ".X") => 0,
            (_, ".Y") => 1,
            (_, ".Z") => 2,
            (_, m) if m.starts_with('(') => m
                .trim_matches(['(', ')'])
                .split(")(")
                .map(|p| p.parse::<usize>().ok())
                .collect::<Option<Vec<_>>>()
                .and_then(|ix| match ix[..] {
                    [i] => Some(i),
                    // matrix(row)(column)
                    [r, col] if r < 4 && col < 4 => Some(r * 4 + col),
                    _ => None,
                })
                .ok_or_else(|| fault(channel, format!("target '{target}': bad member")))?,
            _ => {
                return Err(fault(
                    channel,
                    format!("target '{target}': '{m}' is not supported"),
                ))
            }
        }),
    };
    let width_of_element = nodes[node].elements[element].2.len();
    if component.is_some_and(|k| k >= width_of_element) {
        return Err(fault(
            channel,
            format!("target '{target}' is outside its element"),
        ));
    }
    let sampler = c.by_url(channel, attribute(channel, "source")?)?;
    let source_of = |semantic: &str| -> Result<Option<Source>> {
        match input(sampler, semantic) {
            Some(i) => Ok(Some(c.source(i, attribute(i, "source")?)?)),
            None => Ok(None),
        }
    };
    let times = source_of("INPUT")?.ok_or_else(|| fault(sampler, "has no INPUT"))?;
    let values = source_of("OUTPUT")?.ok_or_else(|| fault(sampler, "has no OUTPUT"))?;
    let width = component.map_or(width_of_element, |_| 1);
    let keys = times.count;
    if keys == 0 {
        return Err(fault(times.node, "no keys"));
    }
    if values.count != keys || values.stride != width {
        return Err(fault(
            values.node,
            format!(
                "{} outputs of {} for {keys} keys of {width}",
                values.count, values.stride
            ),
        ));
    }
    if times.stride != 1 {
        return Err(fault(times.node, "key times need one value each"));
    }
    let key_times: Vec<f32> = times.numbers()?.to_vec();
    if let Some(k) = key_times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(fault(
            times.node,
            format!("key times decrease at key {}", k + 1),
        ));
    }
    let interpolation = match source_of("INTERPOLATION")? {
        Some(s) => {
            let names: Vec<String> = s.names.iter().take(keys).cloned().collect();
            if let Some(bad) = names
                .iter()
                .find(|n| !matches!(n.as_str(), "LINEAR" | "STEP" | "BEZIER"))
            {
                return Err(fault(
                    s.node,
                    format!("interpolation {bad} is not supported"),
                ));
            }
            names
        }
        None => vec!["LINEAR".into(); keys],
    };
    let tangents = |semantic: &str| -> Result<Vec<f32>> {
        Ok(source_of(semantic)?.map_or(Vec::new(), |s| s.floats))
    };
    let in_tangents = tangents("IN_TANGENT")?;
    let out_tangents = tangents("OUT_TANGENT")?;
    if interpolation.iter().any(|i| i == "BEZIER")
        && (in_tangents.len() < 2 * width * keys || out_tangents.len() < 2 * width * keys)
    {
        return Err(fault(
            sampler,
            "BEZIER keys need IN_TANGENT and OUT_TANGENT as (time, value) pairs",
        ));
    }
    Ok(Channel {
        node: node as u32 + 1,
        element,
        component,
        curve: Curve {
            times: key_times,
            values: values.numbers()?.to_vec(),
            width,
            interpolation,
            in_tangents,
            out_tangents,
        },
        animation,
    })
}

/// The times an animated node is sampled at, beyond its channels' keys: several per BEZIER
/// segment, enough that no rotation angle turns more than [`MAX_TURN`] degrees between samples
/// (so slerp between them follows the angle), and a sample just before each STEP key's end so
/// the hold survives linear interpolation between samples.
fn resample_times(keys: &[f32], channels: &[&Channel], node: &SceneNode) -> Vec<f32> {
    let angle_at = |ch: &Channel, t: f32| -> Option<f32> {
        let mut v = vec![0.0; ch.curve.width];
        ch.curve.value(t, &mut v);
        match (node.elements[ch.element].1, ch.component) {
            ("rotate", None) => Some(v[3]),
            ("rotate", Some(3)) => Some(v[0]),
            _ => None,
        }
    };
    let mut out = vec![keys[0]];
    for w in keys.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let mut pieces = 1usize;
        let mut hold = false;
        for ch in channels {
            let k = ch
                .curve
                .times
                .partition_point(|&x| x <= t0)
                .saturating_sub(1);
            match ch.curve.interpolation.get(k).map(String::as_str) {
                Some("BEZIER") if t0 >= ch.curve.times[0] => {
                    pieces = pieces.max(SAMPLES_PER_INTERVAL)
                }
                Some("STEP") if t0 >= ch.curve.times[0] => hold = true,
                _ => {}
            }
            if let (Some(a), Some(b)) = (angle_at(ch, t0), angle_at(ch, t1)) {
                let turns = ((b - a).abs() / MAX_TURN).ceil() as usize;
                pieces = pieces.max(turns.min(MAX_PIECES));
            }
        }
        for s in 1..pieces {
            out.push(t0 + (t1 - t0) * s as f32 / pieces as f32);
        }
        if hold {
            let last = *out.last().expect("not empty");
            let before = t1 - (t1 - last) * 1e-3;
            if before > last {
                out.push(before);
            }
        }
        out.push(t1);
    }
    out
}

/// A clip from `channels`: per animated node, its transform elements sampled at the union of
/// its channels' key times (more often across curved segments), composed and decomposed into
/// translation, rotation and scale keys.
fn build_clip(
    at: X,
    name: Option<&str>,
    channels: &[&Channel],
    nodes: &[SceneNode],
) -> Result<Clip> {
    let mut by_node: Vec<(u32, Vec<&Channel>)> = Vec::new();
    for ch in channels {
        match by_node.iter_mut().find(|(n, _)| *n == ch.node) {
            Some((_, list)) => list.push(ch),
            None => by_node.push((ch.node, vec![ch])),
        }
    }
    let mut timelines = Vec::new();
    let (mut translations, mut rotations, mut scales) = (Vec::new(), Vec::new(), Vec::new());
    for (node, list) in by_node {
        let mut times: Vec<f32> = list
            .iter()
            .flat_map(|c| c.curve.times.iter().copied())
            .collect();
        times.sort_by(f32::total_cmp);
        times.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
        let step = list
            .iter()
            .all(|c| c.curve.interpolation.iter().all(|i| i == "STEP"));
        let scene = &nodes[node as usize - 1];
        if !step {
            times = resample_times(&times, &list, scene);
        }
        let mut trs = Vec::with_capacity(times.len());
        for &t in &times {
            let mut elements = scene.elements.clone();
            for ch in &list {
                let e = &mut elements[ch.element].2;
                match ch.component {
                    Some(k) => ch.curve.value(t, &mut e[k..k + 1]),
                    None => ch.curve.value(t, e),
                }
            }
            trs.push(to_transform(scene.xml, &compose(&elements))?);
        }
        // Quaternions on the short path from key to key.
        for k in 1..trs.len() {
            if trs[k].rotation.dot(trs[k - 1].rotation) < 0.0 {
                trs[k].rotation = -trs[k].rotation;
            }
        }
        let timeline = Timeline::new(times.clone()).map_err(|e| fault(at, e))?;
        let ti = timelines.len() as u32;
        let interpolation = if step {
            Interpolation::Step
        } else {
            Interpolation::Linear
        };
        let track = |e: crate::anim::TrackError| fault(at, e);
        translations.push(
            Track::new(
                node,
                ti,
                &timeline,
                interpolation,
                1,
                trs.iter().map(|t| t.translation).collect(),
            )
            .map_err(track)?,
        );
        rotations.push(
            Track::new(
                node,
                ti,
                &timeline,
                interpolation,
                1,
                trs.iter().map(|t| t.rotation).collect::<Vec<Quat>>(),
            )
            .map_err(track)?,
        );
        scales.push(
            Track::new(
                node,
                ti,
                &timeline,
                interpolation,
                1,
                trs.iter().map(|t| t.scale).collect(),
            )
            .map_err(track)?,
        );
        timelines.push(timeline);
    }
    Clip::new(
        name.map(str::to_string),
        timelines,
        translations,
        rotations,
        scales,
        Vec::new(),
    )
    .map_err(|e| fault(at, e))
}
