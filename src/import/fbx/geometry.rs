//! Meshes: each ufbx mesh a marrow mesh, one indexed triangle primitive per material part, a
//! vertex per distinct (control point, normal, UV) so corners split only where they differ;
//! its skin deformer's clusters as a skin (joints, inverse bind matrices from the bind pose,
//! weights through the shared influence trimming); its blend-shape channels as morph targets.
//!
//! Vertex colours, tangents, UV sets past the first, edges and point or line faces are not
//! imported; in-between blend shapes, dual-quaternion skinning and more than one skin
//! deformer on a mesh are refused by name.

use super::material::Materials;
use super::scene::{affine, vec3, Scene};
use super::{element_place, name};
use crate::anim::Skin;
use crate::import::geometry::face_normals;
use crate::import::influences::{influence_sets, keep_strongest, Weights};
use crate::import::{Fault, Result};
use crate::model::{Mesh, MorphTarget, Primitive, Topology};
use glam::{Affine3A, Vec2, Vec3};
use std::collections::HashMap;

/// The meshes and skins the scene's nodes draw, and which node has which.
pub(super) struct Meshes {
    /// One per ufbx mesh a node draws, in the order nodes first draw them.
    pub meshes: Vec<Mesh>,
    /// One per skinned mesh.
    pub skins: Vec<Skin>,
    /// Per marrow node, its mesh.
    pub node_mesh: Vec<Option<u32>>,
    /// Per marrow node, its skin.
    pub node_skin: Vec<Option<u32>>,
    /// Per mesh, the element ids of the blend channels its targets come from, in target order.
    pub channels: Vec<Vec<u32>>,
    /// What the import changed on the way (influences trimmed, faces skipped).
    pub notes: Vec<String>,
}

/// Every mesh a node of `nodes` draws.
pub(super) fn meshes(scene: &ufbx::Scene, nodes: &Scene, materials: &Materials) -> Result<Meshes> {
    let mut out = Meshes {
        meshes: Vec::new(),
        skins: Vec::new(),
        node_mesh: vec![None; nodes.len()],
        node_skin: vec![None; nodes.len()],
        channels: Vec::new(),
        notes: Vec::new(),
    };
    // ufbx mesh typed id -> (marrow mesh, marrow skin).
    let mut built: HashMap<u32, (u32, Option<u32>)> = HashMap::new();
    for (i, &id) in nodes.order.iter().enumerate() {
        let Some(mesh) = scene.nodes[id as usize].mesh.as_ref() else {
            continue;
        };
        let key = mesh.element.typed_id;
        let (m, s) = match built.get(&key) {
            Some(&pair) => pair,
            None => {
                let skin = match mesh.skin_deformers.len() {
                    0 => None,
                    1 => Some(skin(
                        &mesh.skin_deformers[0],
                        mesh,
                        nodes,
                        i as u32,
                        &mut out,
                    )?),
                    n => {
                        return Err(Fault::new(
                            element_place("mesh", &mesh.element),
                            format!("has {n} skin deformers (one is supported)"),
                        ))
                    }
                };
                let (joints, weights) = match skin {
                    Some((skin, weights)) => {
                        out.skins.push(skin);
                        (Some(out.skins.len() as u32 - 1), Some(weights))
                    }
                    None => (None, None),
                };
                let (built_mesh, channels) = build(mesh, materials, weights.as_deref(), &mut out)?;
                out.meshes.push(built_mesh);
                out.channels.push(channels);
                let pair = (out.meshes.len() as u32 - 1, joints);
                built.insert(key, pair);
                pair
            }
        };
        out.node_mesh[i] = Some(m);
        out.node_skin[i] = s;
    }
    Ok(out)
}

/// A mesh's skin and each control point's (joint, weight) list, the eight largest kept; control
/// points no cluster weighs follow the mesh's node (`node`, a joint added for them).
fn skin(
    deformer: &ufbx::SkinDeformer,
    mesh: &ufbx::Mesh,
    nodes: &Scene,
    node: u32,
    out: &mut Meshes,
) -> Result<(Skin, Vec<Weights>)> {
    let place = element_place("skin", &deformer.element);
    match deformer.skinning_method {
        ufbx::SkinningMethod::Linear | ufbx::SkinningMethod::Rigid => {}
        other => {
            return Err(Fault::new(
                place,
                format!("{other:?} skinning is not supported (linear is)"),
            ))
        }
    }
    let clusters = deformer.clusters.len();
    // Joint indices are 16-bit, with one left for control points no cluster weighs.
    if clusters == 0 || clusters >= u16::MAX as usize {
        return Err(Fault::new(
            place,
            format!("{clusters} clusters (need 1 to 65534)"),
        ));
    }
    let mut joints = Vec::with_capacity(clusters);
    let mut inverse_bind = Vec::with_capacity(clusters);
    for cluster in &deformer.clusters {
        let at = || element_place("cluster", &cluster.element);
        let bone = cluster
            .bone_node
            .as_ref()
            .ok_or_else(|| Fault::new(at(), "is bound to no node"))?;
        joints.push(nodes.index[bone.element.typed_id as usize]);
        inverse_bind.push(
            affine(&cluster.geometry_to_bone)
                .ok_or_else(|| Fault::new(at(), "its bind matrix is not finite"))?,
        );
    }
    if deformer.vertices.len() != mesh.num_vertices {
        return Err(Fault::new(
            place,
            format!(
                "weighs {} control points of a mesh of {}",
                deformer.vertices.len(),
                mesh.num_vertices
            ),
        ));
    }
    let mut lists: Vec<Weights> = Vec::with_capacity(mesh.num_vertices);
    for v in deformer.vertices.iter() {
        let begin = v.weight_begin as usize;
        let span = deformer
            .weights
            .get(begin..begin + v.num_weights as usize)
            .ok_or_else(|| Fault::new(&place, "a control point's weights lie outside the list"))?;
        let mut list = Vec::with_capacity(span.len());
        for w in span {
            let weight = w.weight as f32;
            if !(weight >= 0.0 && weight.is_finite()) {
                return Err(Fault::new(
                    &place,
                    format!("weight {weight} (weights are 0 or more)"),
                ));
            }
            if w.cluster_index as usize >= clusters {
                return Err(Fault::new(
                    &place,
                    format!("cluster {} does not exist", w.cluster_index),
                ));
            }
            if weight > 0.0 {
                list.push((w.cluster_index as u16, weight));
            }
        }
        lists.push(list);
    }
    out.notes.extend(keep_strongest(&mut lists).note(&place));
    if lists.iter().any(Vec::is_empty) {
        // FBX leaves unweighted control points where the mesh's node puts them.
        let rigid = joints.len() as u16;
        joints.push(node);
        inverse_bind.push(Affine3A::IDENTITY);
        for list in lists.iter_mut().filter(|l| l.is_empty()) {
            list.push((rigid, 1.0));
        }
    }
    Ok((
        Skin {
            name: name(&deformer.element),
            joints,
            inverse_bind,
        },
        lists,
    ))
}

/// One blend-shape channel as a morph target, per control point.
struct Channel {
    element_id: u32,
    name: String,
    weight: f32,
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
}

/// The mesh's blend channels, each with one shape (in-between shapes are refused).
fn channels(mesh: &ufbx::Mesh) -> Result<Vec<Channel>> {
    let n = mesh.num_vertices;
    let mut out = Vec::new();
    for deformer in &mesh.blend_deformers {
        for channel in &deformer.channels {
            let place = || element_place("blend channel", &channel.element);
            let shape = match channel.keyframes.len() {
                0 => continue,
                1 => &channel.keyframes[0],
                k => {
                    let shapes = if k == 2 { "shape" } else { "shapes" };
                    return Err(Fault::new(
                        place(),
                        format!("has {} in-between {shapes} (they are not supported)", k - 1),
                    ));
                }
            };
            let full = shape.target_weight as f32;
            if !(full.is_finite() && full > 0.0) {
                return Err(Fault::new(
                    place(),
                    format!("full weight {full} (must be above 0)"),
                ));
            }
            let s = &shape.shape;
            let offsets = s.num_offsets;
            if s.offset_vertices.len() < offsets || s.position_offsets.len() < offsets {
                return Err(Fault::new(
                    place(),
                    "its shape's offsets are shorter than their count",
                ));
            }
            let mut positions = vec![Vec3::ZERO; n];
            let mut normals =
                (s.normal_offsets.len() >= offsets && offsets > 0).then(|| vec![Vec3::ZERO; n]);
            for k in 0..offsets {
                let v = s.offset_vertices[k] as usize;
                let scale = s.offset_weights.get(k).map_or(1.0, |w| *w as f32) / full;
                let delta = vec3(s.position_offsets[k]) * scale;
                let slot = positions.get_mut(v).ok_or_else(|| {
                    Fault::new(place(), format!("control point {v} does not exist"))
                })?;
                if !delta.is_finite() {
                    return Err(Fault::new(place(), "an offset is not finite"));
                }
                *slot = delta;
                if let Some(normals) = normals.as_mut() {
                    normals[v] = vec3(s.normal_offsets[k]) * scale;
                }
            }
            if normals
                .as_ref()
                .is_some_and(|n| n.iter().any(|d| !d.is_finite()))
            {
                return Err(Fault::new(place(), "a normal offset is not finite"));
            }
            let weight = channel.weight as f32;
            if !weight.is_finite() {
                return Err(Fault::new(place(), "its weight is not finite"));
            }
            out.push(Channel {
                element_id: channel.element.element_id,
                name: channel.element.name.to_string(),
                weight,
                positions,
                normals,
            });
        }
    }
    Ok(out)
}

/// The mesh's primitives (one per material part) and its targets' channels.
fn build(
    mesh: &ufbx::Mesh,
    materials: &Materials,
    weights: Option<&[Weights]>,
    out: &mut Meshes,
) -> Result<(Mesh, Vec<u32>)> {
    let place = element_place("mesh", &mesh.element);
    let channels = channels(mesh)?;
    let all_faces: Vec<u32>;
    let parts: Vec<(Option<u32>, &[u32])> = if mesh.material_parts.is_empty() {
        all_faces = (0..mesh.faces.len() as u32).collect();
        vec![(None, &all_faces)]
    } else {
        mesh.material_parts
            .iter()
            .map(|p| {
                let material = mesh
                    .materials
                    .get(p.index as usize)
                    .and_then(|m| materials.index_of(m));
                (material, p.face_indices.as_ref())
            })
            .collect()
    };
    let mut skipped = 0usize;
    let mut primitives = Vec::new();
    for (material, faces) in parts {
        let built = primitive(mesh, faces, &channels, weights, &place, &mut skipped)?;
        if let Some(mut p) = built {
            p.material = material;
            primitives.push(p);
        }
    }
    if skipped > 0 {
        out.notes.push(format!(
            "{place}: {skipped} point or line faces were skipped (only polygons are drawn)"
        ));
    }
    let named = channels.iter().all(|c| !c.name.is_empty());
    Ok((
        Mesh {
            name: name(&mesh.element),
            primitives,
            weights: channels.iter().map(|c| c.weight).collect(),
            target_names: if named {
                channels.iter().map(|c| c.name.clone()).collect()
            } else {
                Vec::new()
            },
        },
        channels.iter().map(|c| c.element_id).collect(),
    ))
}

/// The triangles of `faces` as one primitive, `None` when they have none.
fn primitive(
    mesh: &ufbx::Mesh,
    faces: &[u32],
    channels: &[Channel],
    weights: Option<&[Weights]>,
    place: &str,
    skipped: &mut usize,
) -> Result<Option<Primitive>> {
    let bad = |what: &str| Fault::new(place, format!("{what} index out of range"));
    let normal = mesh.vertex_normal.exists.then_some(&mesh.vertex_normal);
    let uv = mesh.vertex_uv.exists.then_some(&mesh.vertex_uv);
    let mut seen: HashMap<(u32, [u32; 3], [u32; 2]), u32> = HashMap::new();
    let mut points: Vec<u32> = Vec::new();
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    let mut indices = Vec::new();
    let mut corners = Vec::new();
    for &f in faces {
        let face = *mesh.faces.get(f as usize).ok_or_else(|| bad("face"))?;
        if face.num_indices < 3 {
            *skipped += 1;
            continue;
        }
        let end = face.index_begin as usize + face.num_indices as usize;
        if end > mesh.num_indices {
            return Err(bad("face corner"));
        }
        corners.resize((face.num_indices as usize - 2) * 3, 0);
        let triangles = ufbx::triangulate_face(&mut corners, mesh, face) as usize;
        for &ix in &corners[..triangles * 3] {
            let ix = ix as usize;
            let point = *mesh.vertex_indices.get(ix).ok_or_else(|| bad("vertex"))?;
            let p = mesh
                .vertex_position
                .indices
                .get(ix)
                .and_then(|&k| mesh.vertex_position.values.get(k as usize))
                .ok_or_else(|| bad("position"))?;
            let n = match normal {
                Some(a) => Some(vec3(
                    *a.indices
                        .get(ix)
                        .and_then(|&k| a.values.get(k as usize))
                        .ok_or_else(|| bad("normal"))?,
                )),
                None => None,
            };
            let t = match uv {
                Some(a) => {
                    let t = a
                        .indices
                        .get(ix)
                        .and_then(|&k| a.values.get(k as usize))
                        .ok_or_else(|| bad("UV"))?;
                    // FBX's v runs up the image, glTF's down.
                    Some(Vec2::new(t.x as f32, 1.0 - t.y as f32))
                }
                None => None,
            };
            let key = (
                point,
                n.unwrap_or(Vec3::ZERO).to_array().map(f32::to_bits),
                t.unwrap_or(Vec2::ZERO).to_array().map(f32::to_bits),
            );
            let index = *seen.entry(key).or_insert_with(|| {
                positions.push(vec3(*p));
                normals.extend(n);
                uvs.extend(t);
                points.push(point);
                positions.len() as u32 - 1
            });
            indices.push(index);
        }
    }
    if indices.is_empty() {
        return Ok(None);
    }
    if positions.iter().chain(&normals).any(|v| !v.is_finite())
        || uvs.iter().any(|t| !t.is_finite())
    {
        return Err(Fault::new(place, "a position, normal or UV is not finite"));
    }
    let influences = match weights {
        Some(w) => {
            let lists: Vec<Weights> = points.iter().map(|&p| w[p as usize].clone()).collect();
            influence_sets(&lists)
        }
        None => Vec::new(),
    };
    let morph_targets = channels
        .iter()
        .map(|c| MorphTarget {
            positions: Some(points.iter().map(|&p| c.positions[p as usize]).collect()),
            normals: c
                .normals
                .as_ref()
                .map(|n| points.iter().map(|&p| n[p as usize]).collect()),
            tangents: None,
        })
        .collect();
    let (normals, normals_generated) = if normal.is_some() {
        (normals, false)
    } else {
        (
            face_normals(&positions, Topology::Triangles, Some(&indices)),
            true,
        )
    };
    let (min, max) = positions.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(a, b), &p| (a.min(p), b.max(p)),
    );
    Ok(Some(Primitive {
        topology: Topology::Triangles,
        positions,
        normals,
        normals_generated,
        uvs: uv.map(|_| uvs),
        uvs1: None,
        tangents: None,
        tangents_generated: false,
        influences,
        indices: Some(indices),
        material: None,
        morph_targets,
        min,
        max,
    }))
}
