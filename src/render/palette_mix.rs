//! A palette bake's pass: before frame `f` is drawn, `mix_palettes.comp` gives every instance
//! the frame draws its palette at its own clip time (each row the mix of the bake's two samples
//! around it) in frame `f`'s palette buffer, laid out as exact animation's upload lays it out,
//! so that both skinning paths read it as they read exact palettes: instances × rows mixed once
//! a frame instead of every vertex mixing every row it reads. Owns the pipeline and each
//! frame's set; records the dispatches and the barrier that makes their writes visible to the
//! shaders that read palettes. No CPU work per instance.

use super::baked::Bake;
use super::cull::InstanceList;
use super::layout::{MixPush, MIX_WORKGROUP};
use super::palette::{PaletteRing, ROWS_PER_ENTRY};
use crate::gpu::{
    memory_barrier, Binding, ComputePipeline, Context, DescriptorPool, GpuError, PerFrame,
};
use ash::vk;
use std::sync::Arc;

/// The pipeline of `mix_palettes.comp` and each frame's set: the bake, that frame's palettes
/// and that frame's list of drawn instances.
pub struct PaletteMix {
    ctx: Arc<Context>,
    pipeline: ComputePipeline,
    _pool: DescriptorPool,
    sets: PerFrame<vk::DescriptorSet>,
    /// Palette rows per instance.
    rows: u32,
}

impl PaletteMix {
    /// The pass mixing `bake` into `palettes`, `entries` entries per instance, for the
    /// instances `drawn` lists each frame; one line naming `name` when one instance's rows are
    /// more than this device dispatches at once.
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        bake: &Bake,
        palettes: &PaletteRing,
        entries: usize,
        drawn: &InstanceList,
    ) -> Result<Self, GpuError> {
        let rows = ROWS_PER_ENTRY * entries.max(1) as u32;
        let most = ctx.limits.max_compute_work_group_count[0];
        if rows.div_ceil(MIX_WORKGROUP) > most {
            return Err(GpuError::Unsupported(format!(
                "{name}: a palette of {rows} rows is more than this device mixes in one \
                 dispatch ({most} workgroups of {MIX_WORKGROUP})"
            )));
        }
        let pipeline = ComputePipeline::new(
            ctx,
            "mix_palettes.comp",
            crate::shaders::MIX_PALETTES_COMP,
            &[
                vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
                vk::DescriptorType::STORAGE_TEXEL_BUFFER,
                vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
            ],
            std::mem::size_of::<MixPush>() as u32,
        )?;
        let in_flight = palettes.in_flight();
        let pool = DescriptorPool::new(ctx, in_flight as u32, 3)?;
        let sets = PerFrame::new(in_flight, |f| {
            pool.set(
                pipeline.set_layout(),
                &[
                    Binding::Texels(bake.view()),
                    Binding::StorageTexels(palettes.view(f)),
                    Binding::Texels(drawn.view(f)),
                ],
            )
        })?;
        Ok(Self {
            ctx: ctx.clone(),
            pipeline,
            _pool: pool,
            sets,
            rows,
        })
    }

    /// Records the mixing of the `drawn` instances frame `f`'s list names (`drawn` is its
    /// length), playing `clock` (the clip's number in the bake and the time; with `mixed`,
    /// instance i plays the clip i places after it), into frame `f`'s palettes, and the
    /// barrier that makes them visible to the vertex and compute shaders that read them.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        f: usize,
        drawn: u32,
        (clip, clock): (u32, f32),
        mixed: bool,
    ) {
        // Instances go in the second dimension, in slices the device can dispatch.
        let per_dispatch = self.ctx.limits.max_compute_work_group_count[1].max(1);
        for first_instance in (0..drawn).step_by(per_dispatch as usize) {
            let push = MixPush {
                rows: self.rows,
                first_instance,
                clock,
                clip,
                mixed_clips: mixed as u32,
            };
            self.pipeline.record(
                cmd,
                self.sets[f],
                bytemuck::bytes_of(&push),
                [
                    self.rows.div_ceil(MIX_WORKGROUP),
                    (drawn - first_instance).min(per_dispatch),
                    1,
                ],
            );
        }
        use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
        memory_barrier(
            &self.ctx,
            cmd,
            (S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE),
            (S::VERTEX_SHADER | S::COMPUTE_SHADER, A::SHADER_SAMPLED_READ),
        );
    }
}
