//! The node hierarchy (reordered parent before child), rest transforms, scenes, skins and the
//! cameras nodes carry.

use super::accessor::{accessor_place, Accept, Data};
use super::mesh::checked_weights;
use crate::anim::{Skeleton, Skin, Transform, NO_PARENT};
use crate::import::geometry::decompose;
use crate::import::{Fault, Result};
use crate::model::{Mesh, Node, Projection, SceneCamera};
use glam::{Affine3A, Mat4, Quat, Vec3, Vec4};

/// The node order marrow uses, and how it maps to the file's.
pub(super) struct Hierarchy {
    /// Parents and rest transforms, in marrow's order.
    pub skeleton: Skeleton,
    /// `order[i]`: the file's index of marrow node `i`.
    pub order: Vec<u32>,
    /// `index_of[file index]`: marrow's index.
    pub index_of: Vec<u32>,
    /// The roots of the default scene (or of the first, or every root node), marrow's indices.
    pub scene_roots: Vec<u32>,
}

fn rest_transform(node: &gltf::Node) -> Result<Transform> {
    let place = format!("nodes[{}]", node.index());
    match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            let m = Mat4::from_cols_array_2d(&matrix);
            if !m.is_finite() {
                return Err(Fault::new(format!("{place}.matrix"), "is not finite"));
            }
            let t = decompose(&m).ok_or_else(|| {
                Fault::new(
                    format!("{place}.matrix"),
                    "cannot be decomposed into translation, rotation and scale (it shears or projects)",
                )
            })?;
            Ok(t)
        }
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => {
            let translation = Vec3::from(translation);
            let rotation = Quat::from_array(rotation);
            let scale = Vec3::from(scale);
            if !translation.is_finite() || !rotation.is_finite() || !scale.is_finite() {
                return Err(Fault::new(
                    place,
                    "translation, rotation or scale is not finite",
                ));
            }
            if rotation.length() < 1e-6 {
                return Err(Fault::new(
                    format!("{place}.rotation"),
                    "is a zero quaternion",
                ));
            }
            Ok(Transform {
                translation,
                rotation: rotation.normalize(),
                scale,
            })
        }
    }
}

/// The node hierarchy of `document`, refusing a node with two parents or a cycle.
pub(super) fn build(document: &gltf::Document) -> Result<Hierarchy> {
    let count = document.nodes().len();
    let mut parent = vec![NO_PARENT; count];
    for node in document.nodes() {
        for child in node.children() {
            let (p, c) = (node.index(), child.index());
            if c == p {
                return Err(Fault::new(
                    format!("nodes[{p}].children"),
                    format!("nodes[{p}] is its own child"),
                ));
            }
            if parent[c] != NO_PARENT {
                return Err(Fault::new(
                    format!("nodes[{p}].children"),
                    format!(
                        "nodes[{c}] is already a child of nodes[{}] (a node has one parent)",
                        parent[c]
                    ),
                ));
            }
            parent[c] = p as u32;
        }
    }
    let children: Vec<Vec<u32>> = document
        .nodes()
        .map(|n| n.children().map(|c| c.index() as u32).collect())
        .collect();
    // Depth-first from each root, so every subtree is contiguous and parents come first.
    let mut order = Vec::with_capacity(count);
    let mut stack = Vec::new();
    for root in (0..count).filter(|&i| parent[i] == NO_PARENT) {
        stack.push(root as u32);
        while let Some(n) = stack.pop() {
            order.push(n);
            stack.extend(children[n as usize].iter().rev());
        }
    }
    if order.len() < count {
        let mut seen = vec![false; count];
        for &n in &order {
            seen[n as usize] = true;
        }
        let first = seen.iter().position(|s| !s).unwrap_or(0);
        return Err(Fault::new(
            format!("nodes[{first}]"),
            "the node hierarchy has a cycle (this node is its own ancestor)",
        ));
    }
    let mut index_of = vec![0u32; count];
    for (i, &n) in order.iter().enumerate() {
        index_of[n as usize] = i as u32;
    }
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    let rest = order
        .iter()
        .map(|&n| rest_transform(&nodes[n as usize]))
        .collect::<Result<Vec<_>>>()?;
    let parents: Vec<u32> = order
        .iter()
        .map(|&n| match parent[n as usize] {
            NO_PARENT => NO_PARENT,
            p => index_of[p as usize],
        })
        .collect();

    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next());
    let scene_roots = match scene {
        Some(scene) => scene
            .nodes()
            .map(|n| {
                if parent[n.index()] != NO_PARENT {
                    return Err(Fault::new(
                        format!("scenes[{}].nodes", scene.index()),
                        format!(
                            "nodes[{}] has a parent; scene nodes must be roots",
                            n.index()
                        ),
                    ));
                }
                Ok(index_of[n.index()])
            })
            .collect::<Result<Vec<_>>>()?,
        None => (0..count)
            .filter(|&i| parent[i] == NO_PARENT)
            .map(|i| index_of[i])
            .collect(),
    };
    Ok(Hierarchy {
        skeleton: Skeleton {
            rest_weights: vec![Vec::new(); parents.len()],
            parents,
            rest,
        },
        order,
        index_of,
        scene_roots,
    })
}

/// Every skin, its joints in marrow's indices and its inverse bind matrices checked affine.
pub(super) fn skins(
    document: &gltf::Document,
    data: &Data,
    hierarchy: &Hierarchy,
) -> Result<Vec<Skin>> {
    document
        .skins()
        .map(|skin| {
            let place = format!("skins[{}]", skin.index());
            let joints: Vec<u32> = skin
                .joints()
                .map(|j| hierarchy.index_of[j.index()])
                .collect();
            if joints.len() > u16::MAX as usize + 1 {
                return Err(Fault::new(
                    format!("{place}.joints"),
                    format!(
                        "{} joints, at most {} are supported",
                        joints.len(),
                        u16::MAX as usize + 1
                    ),
                ));
            }
            let inverse_bind = match skin.inverse_bind_matrices() {
                None => vec![Affine3A::IDENTITY; joints.len()],
                Some(accessor) => {
                    let ibm_place = format!("{place}.inverseBindMatrices");
                    let matrices = data.floats::<16>(
                        &accessor,
                        &ibm_place,
                        gltf::accessor::Dimensions::Mat4,
                        Accept::Float,
                    )?;
                    if matrices.len() < joints.len() {
                        return Err(Fault::new(
                            ibm_place,
                            format!("{} matrices for {} joints", matrices.len(), joints.len()),
                        ));
                    }
                    matrices
                        .iter()
                        .take(joints.len())
                        .enumerate()
                        .map(|(i, m)| {
                            let m = Mat4::from_cols_array(m);
                            if !m.row(3).abs_diff_eq(Vec4::W, 1e-5) {
                                return Err(Fault::new(
                                    accessor_place(&ibm_place, &accessor),
                                    format!(
                                        "matrix {i} is not affine: its last row is {}",
                                        m.row(3)
                                    ),
                                ));
                            }
                            Ok(Affine3A::from_mat4(m))
                        })
                        .collect::<Result<Vec<_>>>()?
                }
            };
            Ok(Skin {
                name: skin.name().map(str::to_string),
                joints,
                inverse_bind,
            })
        })
        .collect()
}

/// Marrow's node list, checking that every skinned node's influences stay inside its skin.
pub(super) fn assign(
    document: &gltf::Document,
    hierarchy: &Hierarchy,
    meshes: &[Mesh],
    skins: &[Skin],
) -> Result<Vec<Node>> {
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    hierarchy
        .order
        .iter()
        .map(|&source| {
            let node = &nodes[source as usize];
            let mesh = node.mesh().map(|m| m.index() as u32);
            let mut skin = None;
            if let (Some(m), Some(s)) = (mesh, node.skin()) {
                let joint_count = skins[s.index()].joints.len();
                for (p, primitive) in meshes[m as usize].primitives.iter().enumerate() {
                    let place = format!("nodes[{source}]");
                    if primitive.influences.is_empty() {
                        return Err(Fault::new(
                            place,
                            format!("has skins[{}] but meshes[{m}].primitives[{p}] has no JOINTS_0/WEIGHTS_0", s.index()),
                        ));
                    }
                    for set in &primitive.influences {
                        for (v, (j, w)) in set.joints.iter().zip(&set.weights).enumerate() {
                            if let Some(k) = (0..4).find(|&k| w[k] != 0.0 && j[k] as usize >= joint_count) {
                                return Err(Fault::new(
                                    place,
                                    format!(
                                        "meshes[{m}].primitives[{p}] vertex {v} uses joint {} but skins[{}] has {joint_count} joints",
                                        j[k],
                                        s.index()
                                    ),
                                ));
                            }
                        }
                    }
                }
                skin = Some(s.index() as u32);
            }
            Ok(Node {
                name: node.name().map(str::to_string),
                source,
                mesh,
                skin,
            })
        })
        .collect()
}

/// Each node's morph-target weights at rest, marrow's order: the node's own `weights` where it
/// gives them, else its mesh's; empty without a mesh or without targets. A node's `weights` must
/// name a mesh with as many targets.
pub(super) fn rest_weights(
    document: &gltf::Document,
    hierarchy: &Hierarchy,
    meshes: &[Mesh],
) -> Result<Vec<Vec<f32>>> {
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    hierarchy
        .order
        .iter()
        .map(|&source| {
            let node = &nodes[source as usize];
            let mesh = node.mesh().map(|m| &meshes[m.index()]);
            let targets = mesh.map_or(0, Mesh::morph_targets);
            match node.weights() {
                Some(w) => checked_weights(
                    w,
                    targets,
                    &format!("nodes[{source}].weights"),
                    "its mesh has",
                ),
                None => Ok(mesh.map_or_else(Vec::new, |m| m.weights.clone())),
            }
        })
        .collect()
}

/// The file's cameras, each placed by the first node that carries it, refusing projections
/// that cannot draw (a field of view outside (0, π), planes out of order, a zero
/// magnification).
pub(super) fn cameras(
    document: &gltf::Document,
    hierarchy: &Hierarchy,
) -> Result<Vec<SceneCamera>> {
    let mut carrier = vec![None; document.cameras().len()];
    for node in document.nodes() {
        if let Some(camera) = node.camera() {
            carrier[camera.index()].get_or_insert(hierarchy.index_of[node.index()]);
        }
    }
    document
        .cameras()
        .map(|camera| {
            let place = format!("cameras[{}]", camera.index());
            let projection = match camera.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    let (yfov, znear, zfar) = (p.yfov(), p.znear(), p.zfar());
                    if !(yfov > 0.0 && yfov < std::f32::consts::PI) {
                        return Err(Fault::new(
                            format!("{place}.perspective.yfov"),
                            format!("is {yfov}, not between 0 and π"),
                        ));
                    }
                    if !(znear > 0.0 && znear.is_finite())
                        || zfar.is_some_and(|f| !(f > znear && f.is_finite()))
                    {
                        return Err(Fault::new(
                            format!("{place}.perspective"),
                            "needs 0 < znear < zfar",
                        ));
                    }
                    Projection::Perspective {
                        yfov,
                        aspect_ratio: p.aspect_ratio().filter(|a| *a > 0.0 && a.is_finite()),
                        znear,
                        zfar,
                    }
                }
                gltf::camera::Projection::Orthographic(o) => {
                    let (xmag, ymag, znear, zfar) = (o.xmag(), o.ymag(), o.znear(), o.zfar());
                    if !(xmag != 0.0 && ymag != 0.0 && xmag.is_finite() && ymag.is_finite()) {
                        return Err(Fault::new(
                            format!("{place}.orthographic"),
                            "needs finite, non-zero xmag and ymag",
                        ));
                    }
                    if !(znear >= 0.0 && zfar > znear && zfar.is_finite()) {
                        return Err(Fault::new(
                            format!("{place}.orthographic"),
                            "needs 0 <= znear < zfar",
                        ));
                    }
                    Projection::Orthographic {
                        xmag,
                        ymag,
                        znear,
                        zfar,
                    }
                }
            };
            Ok(SceneCamera {
                name: camera.name().map(str::to_string),
                node: carrier[camera.index()],
                projection,
            })
        })
        .collect()
}
