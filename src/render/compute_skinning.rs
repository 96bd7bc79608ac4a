//! The compute skinning path: before the pass, `skin_vertices.comp` morphs and skins every
//! draw's vertices for every instance the frame draws into this frame's vertex buffer of
//! [`SkinnedVertex`] from each frame's palettes (however they were filled: on the CPU, or by
//! a palette bake's mix pass), and the draws only place them (`mesh_unskinned.vert`). Owns the pipeline, each frame's output buffer
//! and the set that binds it, and each frame's indirect draw commands (for the instances it
//! draws, the only ones it skins); records the dispatches and the
//! barrier that makes their output visible to the draws.

use super::cull::InstanceList;
use super::geometry::Geometry;
use super::layout::{
    weight_joint, IndirectDraw, SkinPush, SkinnedVertex, SKINNED_TEXELS, SKIN_WORKGROUP,
    VERTEX_TEXELS,
};
use super::palette::PaletteLayout;
use super::scene::Draw;
use super::HeatMap;
use crate::gpu::{
    memory_barrier, Binding, Buffer, ComputePipeline, Context, DescriptorPool, GpuError, PerFrame,
    TexelView,
};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// One frame's skinned vertices and the set that binds them (with that frame's palettes).
struct SkinnedFrame {
    output: Buffer,
    _view: TexelView,
    set: vk::DescriptorSet,
}

/// One dispatch per draw: its push constants but for the instance slice and the heat map.
struct Dispatch {
    push: SkinPush,
    skin: Option<u32>,
}

/// The compute path's pipeline, per-frame outputs and indirect draws.
pub struct ComputeSkinning {
    ctx: Arc<Context>,
    pipeline: ComputePipeline,
    _pool: DescriptorPool,
    /// The model's vertex buffer seen as texels, which every frame's set binds.
    _vertex_texels: TexelView,
    frames: PerFrame<SkinnedFrame>,
    dispatches: Vec<Dispatch>,
    /// Per frame, per draw, one indexed draw per drawn instance at its skinned copy's vertex
    /// offset (the draw's commands one after another, as many each as the frame draws
    /// instances), issued in one indirect call where the device draws many at once.
    indirect: Option<PerFrame<Buffer>>,
    /// Per draw, its command for instance 0 as drawn first.
    commands: Vec<IndirectDraw>,
}

impl ComputeSkinning {
    /// Outputs for a copy of every draw of `draws` (in the order they are drawn) for each
    /// instance `drawn` chooses from, one per frame in flight, frame f's reading its instance's
    /// palette, laid out as `palette`, from `palettes[f]`.
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        geometry: &Geometry,
        draws: &[Draw],
        palettes: &[vk::BufferView],
        palette: &PaletteLayout,
        drawn: &InstanceList,
    ) -> Result<Self, GpuError> {
        let instances = drawn.instances();
        let instance_joints = palette.len as u32;
        let skinned_vertices: u64 = draws
            .iter()
            .map(|d| geometry.primitives[d.primitive].vertex_count as u64)
            .sum::<u64>()
            * instances.max(1) as u64;
        let limit = ctx.limits.max_texel_buffer_elements as u64;
        let texels = skinned_vertices * SKINNED_TEXELS;
        if texels > limit || VERTEX_TEXELS * geometry.vertex_count as u64 > limit {
            return Err(GpuError::Unsupported(format!(
                "{name}: {skinned_vertices} skinned vertices need {texels} texels, more than \
                 this device's texel buffers hold ({limit}); use fewer instances or \
                 --skinning vertex"
            )));
        }
        let [joint_form, rows_per_joint] = palette.form.constants();
        let pipeline = ComputePipeline::specialized(
            ctx,
            "skin_vertices.comp",
            crate::shaders::SKIN_VERTICES_COMP,
            &[
                vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
                vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
                vk::DescriptorType::STORAGE_TEXEL_BUFFER,
                vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
                vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
            ],
            std::mem::size_of::<SkinPush>() as u32,
            // skinning.glsl's constants 1 and 2.
            &[0, joint_form, rows_per_joint],
        )?;
        let in_flight = palettes.len();
        let pool = DescriptorPool::new(ctx, in_flight as u32, 5)?;
        let vertex_texels = TexelView::new(ctx, &geometry.vertices, vk::Format::R32G32B32A32_UINT)?;
        let frames = PerFrame::new(in_flight, |f| {
            let output = Buffer::new(
                ctx,
                &format!("{name} skinned vertices, frame {f}"),
                skinned_vertices * std::mem::size_of::<SkinnedVertex>() as u64,
                // Copied from only by `read_back_positions`.
                vk::BufferUsageFlags::VERTEX_BUFFER
                    | vk::BufferUsageFlags::STORAGE_TEXEL_BUFFER
                    | vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::GpuOnly,
            )?;
            let view = TexelView::new(ctx, &output, vk::Format::R32G32B32A32_SFLOAT)?;
            let set = pool.set(
                pipeline.set_layout(),
                &[
                    Binding::Texels(palettes[f]),
                    Binding::Texels(vertex_texels.raw),
                    Binding::StorageTexels(view.raw),
                    Binding::Texels(geometry.morph_deltas.raw),
                    Binding::Texels(drawn.view(f)),
                ],
            )?;
            Ok(SkinnedFrame {
                output,
                _view: view,
                set,
            })
        })?;
        // Each command names its instance by firstInstance.
        let many = ctx.features.multi_draw_indirect == vk::TRUE
            && ctx.features.draw_indirect_first_instance == vk::TRUE
            && instances <= ctx.limits.max_draw_indirect_count;
        let commands: Vec<IndirectDraw> = draws
            .iter()
            .map(|d| {
                let range = &geometry.primitives[d.primitive];
                IndirectDraw {
                    index_count: range.index_count,
                    instance_count: 1,
                    first_index: range.first_index,
                    vertex_offset: d.first_out as i32,
                    first_instance: 0,
                }
            })
            .collect();
        let indirect = if many {
            let every = commands.len() * instances.max(1) as usize;
            let indirect = PerFrame::new(in_flight, |f| {
                Buffer::new(
                    ctx,
                    &format!("{name} instance draws, frame {f}"),
                    (every * std::mem::size_of::<IndirectDraw>()) as u64,
                    vk::BufferUsageFlags::INDIRECT_BUFFER,
                    MemoryLocation::CpuToGpu,
                )
            })?;
            Some(indirect)
        } else {
            None
        };
        let dispatches = draws
            .iter()
            .map(|draw| {
                let range = &geometry.primitives[draw.primitive];
                Dispatch {
                    push: SkinPush {
                        vertex_count: range.vertex_count,
                        first_vertex: range.first_vertex,
                        palette_base: draw.palette_base,
                        instance_joints,
                        first_out: draw.first_out,
                        weight_joint: 0,
                        first_instance: 0,
                        morph_entry: draw.morph_entry,
                        morph_origin: draw.morph_origin,
                    },
                    skin: draw.skin,
                }
            })
            .collect::<Vec<_>>();
        let most = ctx.limits.max_compute_work_group_count[0];
        if let Some(big) = dispatches
            .iter()
            .find(|d| d.push.vertex_count.div_ceil(SKIN_WORKGROUP) > most)
        {
            return Err(GpuError::Unsupported(format!(
                "{name}: a primitive of {} vertices is more than this device skins in one \
                 dispatch ({most} workgroups of {SKIN_WORKGROUP})",
                big.push.vertex_count
            )));
        }
        Ok(Self {
            ctx: ctx.clone(),
            pipeline,
            _pool: pool,
            _vertex_texels: vertex_texels,
            frames,
            dispatches,
            indirect,
            commands,
        })
    }

    /// Writes frame `f`'s indirect commands (where the device takes them) for the instances
    /// `drawn` lists: draw instance k of each draw is instance `drawn[k]`'s skinned copy. The
    /// GPU must be done with frame `f`.
    pub fn set_drawn(&mut self, f: usize, drawn: &[u32]) -> Result<(), GpuError> {
        let Some(indirect) = &mut self.indirect else {
            return Ok(());
        };
        let commands: Vec<IndirectDraw> = self
            .commands
            .iter()
            .zip(&self.dispatches)
            .flat_map(|(c, d)| {
                let per = d.push.vertex_count;
                (0u32..).zip(drawn).map(move |(k, &i)| IndirectDraw {
                    vertex_offset: c.vertex_offset + (i * per) as i32,
                    first_instance: k,
                    ..*c
                })
            })
            .collect();
        indirect[f].write(&commands)
    }

    /// Frame `f`'s skinned vertices: instance i's copy of a draw's vertices from its
    /// `first_out + i × vertex count`.
    pub fn output(&self, f: usize) -> &Buffer {
        &self.frames[f].output
    }

    /// The bytes every frame's skinned vertices take on the device, together.
    pub fn output_bytes(&self) -> u64 {
        (0..self.frames.in_flight())
            .map(|f| self.frames[f].output.size)
            .sum()
    }

    /// Frame `f`'s indirect draw commands, where the device takes them.
    pub fn indirect(&self, f: usize) -> Option<&Buffer> {
        self.indirect.as_ref().map(|frames| &frames[f])
    }

    /// Records the skinning of the `drawn` instances frame `f`'s list names (`drawn` is its
    /// length) into frame `f`'s output (with the weights `heat_map` shows), and the barrier
    /// that makes it visible to vertex input.
    pub fn record(&self, cmd: vk::CommandBuffer, f: usize, drawn: u32, heat_map: Option<HeatMap>) {
        // Instances go in the second dimension, in slices the device can dispatch.
        let per_dispatch = self.ctx.limits.max_compute_work_group_count[1].max(1);
        for dispatch in &self.dispatches {
            let vertices = dispatch.push.vertex_count;
            for first_instance in (0..drawn).step_by(per_dispatch as usize) {
                let push = SkinPush {
                    weight_joint: weight_joint(dispatch.skin, heat_map),
                    first_instance,
                    ..dispatch.push
                };
                self.pipeline.record(
                    cmd,
                    self.frames[f].set,
                    bytemuck::bytes_of(&push),
                    [
                        vertices.div_ceil(SKIN_WORKGROUP),
                        (drawn - first_instance).min(per_dispatch),
                        1,
                    ],
                );
            }
        }
        use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
        memory_barrier(
            &self.ctx,
            cmd,
            (S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE),
            (S::VERTEX_ATTRIBUTE_INPUT, A::VERTEX_ATTRIBUTE_READ),
        );
    }
}
