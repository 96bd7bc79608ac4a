//! The oracle: a model's whole pose at one clip time — every node's world matrix and morph
//! weights, and every mesh's world-space positions (morphed, then skinned) — as plain data, the same for every caller (`marrow pose`, the
//! conformance, GPU and fuzz tests, other programs).
//!
//! Owns the report's shape and the CPU evaluation through [`crate::anim`]. Knows nothing of
//! Vulkan: the GPU evaluation ([`crate::render::gpu_pose`]) fills the same report through
//! [`report`] with positions skinned on the device.
#![warn(missing_docs)]

use crate::anim::{
    dual_quat_palette, morph_vertices, skin_vertices, skin_vertices_dual_quat, JointDualQuat, Pose,
    SkinningMethod, NO_PARENT,
};
use crate::model::{Model, Primitive};
use glam::{Mat4, Vec3};
use serde::Serialize;

/// A model's pose at one time, in the file's node order (by [`Node::source`], not marrow's
/// parent-before-child order). Positions and matrices are in the model's world space: metres,
/// Y up (see [`Model`]).
///
/// [`Node::source`]: crate::model::Node::source
#[derive(Clone, Debug, Serialize)]
pub struct PoseReport {
    /// The model's name (its file name).
    pub model: String,
    /// The clip's name, when it has one.
    pub clip: Option<String>,
    /// Clip seconds, as asked (sampling clamps to the keys).
    pub time: f32,
    /// Every node, `nodes[i]` being the file's node `i`.
    pub nodes: Vec<NodePose>,
    /// One entry per primitive of every node with a mesh, nodes in the file's order, then
    /// primitives in the mesh's.
    pub meshes: Vec<MeshPose>,
}

/// One node's place in the world.
#[derive(Clone, Debug, Serialize)]
pub struct NodePose {
    /// The node's index in the file.
    pub index: u32,
    /// The node's name in the file, if any.
    pub name: Option<String>,
    /// The parent's index in the file; `None` for a root.
    pub parent: Option<u32>,
    /// World matrix, column-major (`world[12..15]` is the translation).
    pub world: [f32; 16],
    /// The current weight of each morph target of its mesh (empty without targets).
    pub weights: Vec<f32>,
}

/// One primitive's vertices, placed in the world.
#[derive(Clone, Debug, Serialize)]
pub struct MeshPose {
    /// The file index of the node that carries the mesh.
    pub node: u32,
    /// The mesh's name.
    pub name: Option<String>,
    /// The primitive's index within its mesh.
    pub primitive: usize,
    /// Placed by a skin's joints (glTF §3.7.3.2: the node's own transform is ignored), or
    /// rigidly by the node's world matrix.
    pub skinned: bool,
    /// World-space positions, one per vertex.
    pub positions: Vec<[f32; 3]>,
}

/// How a primitive is placed: by a skin's joint palette, or rigidly by its node's world matrix.
#[derive(Clone, Copy, Debug)]
pub enum Placement<'a> {
    /// The node's skin's palette ([`Pose::palette`]): column-major, one matrix per joint, as the
    /// primitive's influences index them.
    Skinned(&'a [Mat4]),
    /// The node's column-major world matrix.
    Rigid(Mat4),
}

/// The pose of `model` at `time` seconds of `clip` (`None`: the rest pose), with each
/// primitive's world-space positions from `place`, which is given the primitive, its placement
/// and its node's current morph weights; the first error `place` returns ends it.
///
/// `clip` indexes `model.clips` (one outside panics); times before the first key or after the
/// last hold the end values, with no looping. Allocates a fresh [`Pose`] and the report each
/// call: a one-off evaluation, not a per-frame path.
pub fn report<E>(
    model: &Model,
    clip: Option<usize>,
    time: f32,
    mut place: impl FnMut(&Primitive, Placement, &[f32]) -> Result<Vec<Vec3>, E>,
) -> Result<PoseReport, E> {
    let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
    pose.evaluate(&model.skeleton, &model.skins, &model.clips, clip, time);
    let worlds = pose.worlds();
    let by_source = model.by_source();
    let nodes = by_source
        .iter()
        .map(|&i| {
            let node = &model.nodes[i as usize];
            let parent = model.skeleton.parents[i as usize];
            NodePose {
                index: node.source,
                name: node.name.clone(),
                parent: (parent != NO_PARENT).then(|| model.nodes[parent as usize].source),
                world: Mat4::from(worlds[i as usize]).to_cols_array(),
                weights: pose.weights(i as usize).to_vec(),
            }
        })
        .collect();
    let mut meshes = Vec::new();
    for &i in &by_source {
        let node = &model.nodes[i as usize];
        let Some(mesh) = node.mesh else { continue };
        let mesh = &model.meshes[mesh as usize];
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let placement = match node.skin {
                Some(skin) => Placement::Skinned(pose.palette(skin as usize)),
                None => Placement::Rigid(Mat4::from(worlds[i as usize])),
            };
            meshes.push(MeshPose {
                node: node.source,
                name: mesh.name.clone(),
                primitive: p,
                skinned: node.skin.is_some(),
                positions: place(prim, placement, pose.weights(i as usize))?
                    .iter()
                    .map(|v| v.to_array())
                    .collect(),
            });
        }
    }
    Ok(PoseReport {
        model: model.name.clone(),
        clip: clip.and_then(|c| model.clips[c].name().map(str::to_string)),
        time,
        nodes,
        meshes,
    })
}

/// [`report`] with positions from the CPU reference morphing ([`morph_vertices`]) and linear
/// blend skinning ([`skin_vertices`]) or, for rigid meshes, the node's world matrix.
pub fn cpu_pose(model: &Model, clip: Option<usize>, time: f32) -> PoseReport {
    cpu_pose_by(model, clip, time, SkinningMethod::Linear)
}

/// [`cpu_pose`] with skinned meshes blended by `method`.
pub fn cpu_pose_by(
    model: &Model,
    clip: Option<usize>,
    time: f32,
    method: SkinningMethod,
) -> PoseReport {
    let placed = report(model, clip, time, |prim, placement, weights| {
        Ok::<_, std::convert::Infallible>(cpu_positions(prim, placement, weights, method))
    });
    match placed {
        Ok(r) => r,
        Err(never) => match never {},
    }
}

/// World-space positions of `primitive`, morphed by `weights` (one per morph target; empty for
/// none) and placed by `placement` (skinned by `method`), on the CPU, one per vertex. Allocates
/// the result (and scratch: morphed positions, and when skinned dual quaternions and normals
/// that are discarded).
pub fn cpu_positions(
    primitive: &Primitive,
    placement: Placement,
    weights: &[f32],
    method: SkinningMethod,
) -> Vec<Vec3> {
    let morphed = morphed_positions(primitive, weights);
    let positions = morphed.as_deref().unwrap_or(&primitive.positions);
    match placement {
        Placement::Skinned(palette) => {
            let sets = primitive.influence_views();
            let mut out = vec![Vec3::ZERO; primitive.vertex_count()];
            let mut normals = vec![Vec3::ZERO; primitive.vertex_count()];
            match method {
                SkinningMethod::Linear => skin_vertices(
                    palette,
                    &sets,
                    positions,
                    &primitive.normals,
                    &mut out,
                    &mut normals,
                ),
                SkinningMethod::DualQuaternion => {
                    let mut joints = vec![JointDualQuat::IDENTITY; palette.len()];
                    dual_quat_palette(palette, &mut joints);
                    skin_vertices_dual_quat(
                        &joints,
                        &sets,
                        positions,
                        &primitive.normals,
                        &mut out,
                        &mut normals,
                    )
                }
            }
            out
        }
        Placement::Rigid(world) => positions
            .iter()
            .map(|&v| world.transform_point3(v))
            .collect(),
    }
}

/// The primitive's positions after its morph targets at `weights`; `None` where no target with a
/// non-zero weight moves them, so the bind-pose positions stand.
pub fn morphed_positions(primitive: &Primitive, weights: &[f32]) -> Option<Vec<Vec3>> {
    let moving = || {
        primitive
            .morph_targets
            .iter()
            .zip(weights)
            .filter_map(|(t, &w)| Some((w, t.positions.as_deref()?)))
            .filter(|&(w, _)| w != 0.0)
    };
    moving().next()?;
    let mut out = vec![Vec3::ZERO; primitive.vertex_count()];
    morph_vertices(&primitive.positions, moving(), &mut out);
    Some(out)
}
