//! Skinned positions computed by the GPU (`skin_pose.comp`, built on the same `skinning.glsl`
//! as the renderer) and read back, and the whole pose evaluated that way ([`gpu_pose`]).

use super::palette::{rows, JointRows};
use crate::evaluate::{report, Placement, PoseReport};
use crate::gpu::{Buffer, ComputePipeline, Context, GpuError};
use crate::model::{Model, Primitive};
use ash::vk;
use glam::{UVec4, Vec3, Vec4};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

const WORKGROUP: u32 = 64;

pub struct SkinReadback {
    ctx: Arc<Context>,
    pipeline: ComputePipeline,
}

impl SkinReadback {
    pub fn new(ctx: &Arc<Context>) -> Result<Self, GpuError> {
        Ok(Self {
            ctx: ctx.clone(),
            pipeline: ComputePipeline::new(
                ctx,
                "skin_pose.comp",
                crate::shaders::SKIN_POSE_COMP,
                &[vk::DescriptorType::STORAGE_BUFFER; 5],
                12,
            )?,
        })
    }

    /// World-space positions of `primitive` placed by `placement`, computed on the GPU.
    pub fn positions(
        &self,
        primitive: &Primitive,
        placement: Placement,
    ) -> Result<Vec<Vec3>, GpuError> {
        let n = primitive.vertex_count();
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let (palette, sets): (Vec<JointRows>, usize) = match placement {
            Placement::Skinned(p) => (p.iter().map(rows).collect(), primitive.influences.len()),
            Placement::Rigid(m) => (vec![rows(&m)], 0),
        };
        // Per vertex, its sets one after another.
        let mut joints = Vec::with_capacity(n * sets);
        let mut weights = Vec::with_capacity(n * sets);
        for v in 0..n {
            for set in &primitive.influences[..sets] {
                joints.push(UVec4::from_array(set.joints[v].map(u32::from)));
                weights.push(Vec4::from_array(set.weights[v]));
            }
        }
        let positions: Vec<f32> = primitive
            .positions
            .iter()
            .flat_map(|p| p.to_array())
            .collect();
        let ctx = &self.ctx;
        let palette = Buffer::with_data(ctx, "skin readback palette", storage, &palette)?;
        let positions = Buffer::with_data(ctx, "skin readback positions", storage, &positions)?;
        let joints = Buffer::with_data(ctx, "skin readback joints", storage, &joints)?;
        let weights = Buffer::with_data(ctx, "skin readback weights", storage, &weights)?;
        let mut out = Buffer::new(
            ctx,
            "skin readback output",
            (n * 12) as u64,
            storage,
            MemoryLocation::GpuToCpu,
        )?;
        let push: [u32; 3] = [n as u32, sets as u32, 0];
        self.pipeline.run_once(
            &[&palette, &positions, &joints, &weights, &out],
            bytemuck::cast_slice(&push),
            (n as u32).div_ceil(WORKGROUP),
        )?;
        let flat: Vec<f32> = out.read(n * 3)?;
        Ok(flat.chunks_exact(3).map(Vec3::from_slice).collect())
    }
}

/// The pose of [`crate::evaluate::cpu_pose`] with positions skinned by the GPU through
/// `skinning.glsl` and read back; checks that every GPU object was released.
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
