//! `marrow pose`: the pose of every node and the skinned positions of every mesh at one time.

use super::{choose_clip, print_out, ModelArg};
use crate::anim::{skin_vertices, Pose, NO_PARENT};
use crate::gpu::{Context, ContextOptions, GpuError};
use crate::model::{Model, Primitive};
use crate::render::{Placement, SkinReadback};
use anyhow::{bail, Result};
use clap::Args;
use glam::{Mat4, Vec3};
use serde::Serialize;
use std::fmt::Write;
use std::sync::Arc;

#[derive(Args, Debug)]
pub struct PoseArgs {
    #[command(flatten)]
    model: ModelArg,
    /// Clip name or index (default: the first clip; a model without clips gives its rest pose)
    #[arg(long, value_name = "NAME|INDEX")]
    clip: Option<String>,
    /// Clip time in seconds; clamped to the clip's keys, never wrapped
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    time: f32,
    /// Print the full pose as JSON (otherwise a summary of node positions)
    #[arg(long)]
    json: bool,
    /// Skin on the GPU, with the renderer's skinning shader, and read the positions back
    #[arg(long)]
    gpu: bool,
    /// Vulkan device to use with --gpu (an index from 'marrow devices')
    #[arg(long, value_name = "INDEX", requires = "gpu")]
    device: Option<usize>,
}

#[derive(Serialize)]
pub struct PoseReport {
    pub model: String,
    pub clip: Option<String>,
    pub time: f32,
    pub nodes: Vec<NodePose>,
    pub meshes: Vec<MeshPose>,
}

#[derive(Serialize)]
pub struct NodePose {
    pub index: u32,
    pub name: Option<String>,
    pub parent: Option<u32>,
    pub world: [f32; 16],
}

#[derive(Serialize)]
pub struct MeshPose {
    pub node: u32,
    pub name: Option<String>,
    pub primitive: usize,
    pub skinned: bool,
    pub positions: Vec<[f32; 3]>,
}

/// The pose of `model` at `time` seconds of `clip`, in the file's node order, with each
/// primitive's world-space positions from `place` (the CPU or the GPU path).
fn report<E>(
    model: &Model,
    clip: Option<usize>,
    time: f32,
    mut place: impl FnMut(&Primitive, Placement) -> Result<Vec<Vec3>, E>,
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
                positions: place(prim, placement)?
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

/// The CPU pose: positions from the reference skinning in [`crate::anim`].
pub fn cpu_pose(model: &Model, clip: Option<usize>, time: f32) -> PoseReport {
    let placed = report(model, clip, time, |prim, placement| {
        Ok::<_, std::convert::Infallible>(match placement {
            Placement::Skinned(palette) => {
                let sets = prim.influence_views();
                let mut out = vec![Vec3::ZERO; prim.vertex_count()];
                let mut normals = vec![Vec3::ZERO; prim.vertex_count()];
                skin_vertices(
                    palette,
                    &sets,
                    &prim.positions,
                    &prim.normals,
                    &mut out,
                    &mut normals,
                );
                out
            }
            Placement::Rigid(world) => prim
                .positions
                .iter()
                .map(|&v| world.transform_point3(v))
                .collect(),
        })
    });
    match placed {
        Ok(r) => r,
        Err(never) => match never {},
    }
}

/// The same pose with positions skinned by the GPU through `skinning.glsl` and read back.
pub fn gpu_pose(
    ctx: &Arc<Context>,
    model: &Model,
    clip: Option<usize>,
    time: f32,
) -> Result<PoseReport, GpuError> {
    let readback = SkinReadback::new(ctx)?;
    let report = report(model, clip, time, |prim, placement| {
        readback.positions(prim, placement)
    })?;
    drop(readback);
    ctx.check_teardown()?;
    Ok(report)
}

pub fn run(args: &PoseArgs) -> Result<()> {
    if !args.time.is_finite() {
        bail!(
            "--time must be a finite number of seconds, not {}",
            args.time
        );
    }
    let model = args.model.load()?;
    let clip = choose_clip(&model, args.clip.as_deref())?;
    let report = if args.gpu {
        let ctx = Context::new(&ContextOptions::from_env(args.device))?;
        gpu_pose(&ctx, &model, clip, args.time)?
    } else {
        cpu_pose(&model, clip, args.time)
    };
    let mut text = if args.json {
        serde_json::to_string(&report)?
    } else {
        summary(&report)
    };
    text.push('\n');
    print_out(&text)
}

fn summary(report: &PoseReport) -> String {
    let mut out = format!(
        "{}, clip {}, t = {} s\n",
        report.model,
        report.clip.as_deref().unwrap_or("(rest pose)"),
        report.time
    );
    for n in &report.nodes {
        let _ = writeln!(
            out,
            "  nodes[{}] {:<24} at ({:9.4}, {:9.4}, {:9.4})",
            n.index,
            n.name.as_deref().unwrap_or("(unnamed)"),
            n.world[12],
            n.world[13],
            n.world[14]
        );
    }
    for m in &report.meshes {
        let _ = writeln!(
            out,
            "  mesh on nodes[{}] primitive {}: {} positions{}",
            m.node,
            m.primitive,
            m.positions.len(),
            if m.skinned { ", skinned" } else { "" }
        );
    }
    out
}
