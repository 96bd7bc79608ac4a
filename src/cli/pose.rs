//! `marrow pose`: the pose of every node and the skinned positions of every mesh at one time.

use super::{choose_clip, print_out, ClipsArg, ModelArg, SkinningMethodFlag};
use crate::evaluate::{cpu_pose_by, PoseReport};
use crate::gpu::{Context, ContextOptions};
use crate::render::gpu_pose;
use anyhow::{bail, Result};
use clap::Args;
use std::fmt::Write;

#[derive(Args, Debug)]
pub struct PoseArgs {
    #[command(flatten)]
    model: ModelArg,
    #[command(flatten)]
    clips: ClipsArg,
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
    #[command(flatten)]
    method: SkinningMethodFlag,
    /// Vulkan device to use with --gpu (an index from 'marrow devices')
    #[arg(long, value_name = "INDEX", requires = "gpu")]
    device: Option<usize>,
}

pub fn run(args: &PoseArgs) -> Result<()> {
    if !args.time.is_finite() {
        bail!(
            "--time must be a finite number of seconds, not {}",
            args.time
        );
    }
    let method = args.method.method();
    let mut model = args.model.load()?;
    args.clips.add_to(&mut model)?;
    let clip = choose_clip(&model, args.clip.as_deref())?;
    let report = if args.gpu {
        let ctx = Context::new(&ContextOptions::from_env(args.device))?;
        gpu_pose(&ctx, &model, clip, args.time, method)?
    } else {
        cpu_pose_by(&model, clip, args.time, method)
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
