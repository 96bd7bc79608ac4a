//! Skinned positions computed by the GPU and read back, for the tests, `pose --gpu` and `bench`
//! to check against the CPU reference: one primitive at a time by `skin_pose.comp` (built on the
//! same `skinning.glsl` as the renderer), the whole pose evaluated that way ([`gpu_pose`]), a
//! crowd's instances as the renderer's own skinning paths compute them
//! ([`SceneRenderer::read_back_positions`]), with how far those are from the CPU reference
//! ([`reference_distances`], which `bench` reports), and the palettes a frame's draws read, as
//! the GPU holds them once the work before the pass has run
//! ([`SceneRenderer::read_back_palettes`]). Owns only the short-lived objects of each readback,
//! waited for before it returns.

use super::crowd::{ClipTime, Crowd};
use super::geometry::first_vertices;
use super::layout::{
    animation_code, morph_entry, skinning_attributes, MeshPush, SkinPosePush, SkinnedVertex,
    Vertex, INSTANCE_LOCATION, SKIN_POSE_WORKGROUP,
};
use super::material::MATERIAL_BINDINGS;
use super::morph::MorphLayout;
use super::palette::{JointForm, JointRows};
use super::pass::{begin_pass, end_pass, ColorTarget, DEPTH_FORMAT};
use super::scene::{DrawInputs, FrameView, SceneRenderer, Skinning};
use crate::anim::SkinningMethod;
use crate::evaluate::{cpu_pose_by, report, Placement, PoseReport};
use crate::gpu::{
    memory_barrier, submit_once, Binding, Buffer, ComputePipeline, Context, DescriptorPool,
    GpuError, GraphicsPipeline, GraphicsPipelineDesc, Image,
};
use crate::model::{Model, Primitive};
use ash::vk;
use glam::{UVec4, Vec3, Vec4};
use gpu_allocator::MemoryLocation;
use rayon::prelude::*;
use std::sync::Arc;

/// `skin_pose.comp` and what it runs with.
pub struct SkinReadback {
    ctx: Arc<Context>,
    pipeline: ComputePipeline,
    form: JointForm,
}

impl SkinReadback {
    /// Builds the `skin_pose.comp` pipeline for joints in `form`.
    pub fn new(ctx: &Arc<Context>, form: JointForm) -> Result<Self, GpuError> {
        let [joint_form, rows_per_joint] = form.constants();
        Ok(Self {
            ctx: ctx.clone(),
            pipeline: ComputePipeline::specialized(
                ctx,
                "skin_pose.comp",
                crate::shaders::SKIN_POSE_COMP,
                &[vk::DescriptorType::STORAGE_BUFFER; 6],
                std::mem::size_of::<SkinPosePush>() as u32,
                // skinning.glsl's constants 1 and 2.
                &[0, joint_form, rows_per_joint],
            )?,
            form,
        })
    }

    /// World-space positions of `primitive`, morphed by `weights` (one per target of its mesh)
    /// and placed by `placement`, computed on the GPU.
    pub fn positions(
        &self,
        primitive: &Primitive,
        placement: Placement,
        weights: &[f32],
    ) -> Result<Vec<Vec3>, GpuError> {
        let n = primitive.vertex_count();
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let (matrices, sets) = match placement {
            Placement::Skinned(p) => (p, primitive.influences.len()),
            Placement::Rigid(ref m) => (std::slice::from_ref(m), 0),
        };
        let per_joint = self.form.entries();
        let mut palette: Vec<JointRows> = vec![[Vec4::ZERO; 3]; matrices.len() * per_joint];
        for (m, slot) in matrices.iter().zip(palette.chunks_exact_mut(per_joint)) {
            self.form.write(m, slot);
        }
        // The target list follows the matrices; the deltas start at texel 0.
        let morph = MorphLayout::of(std::slice::from_ref(primitive));
        let morph_entry = morph_entry(morph.map(|_| palette.len() as u32));
        let mut deltas = vec![Vec4::ZERO];
        if let Some(layout) = morph {
            let first = palette.len();
            palette.resize(first + layout.list_entries() as usize, [Vec4::ZERO; 3]);
            layout.write_list(weights, &mut palette[first..]);
            deltas = layout.deltas(primitive);
        }
        // Per vertex, its sets one after another.
        let mut joints = Vec::with_capacity(n * sets);
        let mut influence_weights = Vec::with_capacity(n * sets);
        for v in 0..n {
            for set in &primitive.influences[..sets] {
                joints.push(UVec4::from_array(set.joints[v].map(u32::from)));
                influence_weights.push(Vec4::from_array(set.weights[v]));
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
        let influence_weights =
            Buffer::with_data(ctx, "skin readback weights", storage, &influence_weights)?;
        let deltas = Buffer::with_data(ctx, "skin readback morph deltas", storage, &deltas)?;
        let mut out = Buffer::new(
            ctx,
            "skin readback output",
            (n * 12) as u64,
            storage,
            MemoryLocation::GpuToCpu,
        )?;
        let push = SkinPosePush {
            vertex_count: n as u32,
            influence_sets: sets as u32,
            palette_base: 0,
            morph_entry,
        };
        self.pipeline.run_once(
            &[
                &palette,
                &positions,
                &joints,
                &influence_weights,
                &out,
                &deltas,
            ],
            bytemuck::bytes_of(&push),
            (n as u32).div_ceil(SKIN_POSE_WORKGROUP),
        )?;
        let flat: Vec<f32> = out.read(n * 3)?;
        Ok(flat.chunks_exact(3).map(Vec3::from_slice).collect())
    }
}

/// The pose of [`crate::evaluate::cpu_pose_by`] with positions skinned by `method` on the GPU
/// through `skinning.glsl` and read back; checks that every GPU object was released.
pub fn gpu_pose(
    ctx: &Arc<Context>,
    model: &Model,
    clip: Option<usize>,
    time: f32,
    method: SkinningMethod,
) -> Result<PoseReport, GpuError> {
    let readback = SkinReadback::new(ctx, JointForm::of(method, model))?;
    let report = report(model, clip, time, |prim, placement, weights| {
        readback.positions(prim, placement, weights)
    })?;
    drop(readback);
    ctx.check_teardown()?;
    Ok(report)
}

/// Per instance of a readback by [`SceneRenderer::read_back_positions`] (as many as it holds),
/// the largest distance of its vertices from the CPU reference: exact sampling of the
/// instance's clip time ([`Crowd::clip_time`] of `at`), morphed and skinned by `method`
/// ([`cpu_pose_by`]), placed at its grid offset. Vertices the readback leaves NaN (no draw uses
/// them) are skipped; `None` for an instance with none compared. Runs on all cores.
pub fn reference_distances(
    model: &Model,
    crowd: &Crowd,
    at: ClipTime,
    method: SkinningMethod,
    positions: &[Vec3],
) -> Vec<Option<f32>> {
    let origins = first_vertices(model);
    let total = model
        .meshes
        .iter()
        .flat_map(|m| &m.primitives)
        .map(|p| p.vertex_count())
        .sum::<usize>()
        .max(1);
    let drawn = model.drawn_nodes();
    let by_source = model.by_source();
    (0..positions.len() / total)
        .into_par_iter()
        .map(|i| {
            let (clip, time) = crowd.clip_time(model, i, at);
            let offset = crowd.offset(i as u32);
            let mut largest: Option<f32> = None;
            for m in &cpu_pose_by(model, clip, time, method).meshes {
                let node = by_source[m.node as usize] as usize;
                let Some(mesh) = model.nodes[node].mesh.filter(|_| drawn[node]) else {
                    continue;
                };
                let first = i * total + origins[mesh as usize][m.primitive] as usize;
                for (&gpu, &cpu) in positions[first..].iter().zip(&m.positions) {
                    if !gpu.is_nan() {
                        let d = gpu.distance(Vec3::from(cpu) + offset);
                        largest = Some(largest.map_or(d, |l| l.max(d)));
                    }
                }
            }
            largest
        })
        .collect()
}

/// Runs `write` (compute work that writes `source`) and copies `regions` of `source` into a new
/// host-visible buffer, one after the other in one submission, waited for: the copy back that
/// the readbacks of compute output share. `source` must have TRANSFER_SRC usage; the regions
/// are packed into the new buffer as they say (from offset 0 up to their furthest end).
fn copy_back(
    ctx: &Arc<Context>,
    name: &str,
    source: &Buffer,
    regions: &[vk::BufferCopy],
    write: impl FnOnce(vk::CommandBuffer),
) -> Result<Buffer, GpuError> {
    use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
    assert!(regions.iter().all(|r| r.src_offset + r.size <= source.size));
    let bytes = regions
        .iter()
        .map(|r| r.dst_offset + r.size)
        .max()
        .unwrap_or(0);
    let host = Buffer::new(
        ctx,
        name,
        bytes.max(1),
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
    )?;
    submit_once(ctx, |cmd| {
        write(cmd);
        memory_barrier(
            ctx,
            cmd,
            (S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE),
            (S::COPY, A::TRANSFER_READ),
        );
        // SAFETY: `cmd` is recording outside a pass (inside `submit_once`); every region lies
        // inside `source` (asserted above), which has TRANSFER_SRC usage, and inside `host`,
        // made with TRANSFER_DST usage to hold the furthest of them.
        unsafe {
            ctx.device
                .cmd_copy_buffer(cmd, source.raw, host.raw, regions)
        };
        memory_barrier(
            ctx,
            cmd,
            (S::COPY, A::TRANSFER_WRITE),
            (S::HOST, A::HOST_READ),
        );
    })?;
    Ok(host)
}

impl SceneRenderer {
    /// Frame `f`'s palettes as its draws read them, after what runs before the pass (a palette
    /// bake's mixing of the instances the frame draws, at the clock last set), copied to the
    /// host: instance i's palette from entry `i × palette.len`. Instances the frame does not
    /// draw are stale where the GPU mixes the palettes.
    pub fn read_back_palettes(&self, f: usize, crowd: &Crowd) -> Result<Vec<JointRows>, GpuError> {
        let ctx = &self.ctx;
        let palettes = self.palettes.buffer(f);
        // Every palette ring's buffers have TRANSFER_SRC usage.
        let mut host = copy_back(
            ctx,
            "palette readback",
            palettes,
            &[vk::BufferCopy::default().size(palettes.size)],
            |cmd| self.record_before_pass(cmd, f, crowd, None),
        )?;
        let count = palettes.size as usize / std::mem::size_of::<JointRows>();
        host.read(count)
    }

    /// The first `instances` instances' skinned vertex positions (every instance's when the
    /// crowd has no more) from frame `f`'s palettes (or the bake, at the clock last set) as
    /// this renderer's path computes them on the GPU, read back: instance i's copy of vertex v
    /// (of the model's shared vertex buffer) at `i × vertex count + v`, NaN for vertices no
    /// draw uses. The vertex path runs a variant of its vertex shader that also stores what it
    /// computes; the compute path's output is copied back. What it holds on the host and the
    /// device grows with `instances`, not with the crowd. Each mesh must be drawn by one node
    /// at most. Only the instances frame `f` draws are computed (all, unless the frame was
    /// prepared with culling); the others are NaN on the vertex path and stale on the compute
    /// path.
    pub fn read_back_positions(
        &self,
        f: usize,
        crowd: &Crowd,
        view: &FrameView,
        instances: u32,
    ) -> Result<Vec<Vec3>, GpuError> {
        let mut primitives: Vec<usize> = self.draws.iter().map(|d| d.primitive).collect();
        primitives.sort_unstable();
        if primitives.windows(2).any(|w| w[0] == w[1]) {
            return Err(GpuError::Unsupported(
                "a mesh drawn by several nodes has several skinned copies of each vertex, so \
                 its positions cannot be read back by vertex"
                    .into(),
            ));
        }
        let instances = instances.min(crowd.count) as usize;
        match self.setup.skinning {
            Skinning::Compute => self.read_back_compute(f, crowd, view, instances),
            Skinning::Vertex => self.read_back_vertex(f, crowd, view, instances),
            Skinning::None => Err(GpuError::Unsupported(
                "the unskinned path computes no skinned positions to read back".into(),
            )),
        }
    }

    /// The first `instances` instances' part of the compute path's output for frame `f`,
    /// copied to the host.
    fn read_back_compute(
        &self,
        f: usize,
        crowd: &Crowd,
        view: &FrameView,
        instances: usize,
    ) -> Result<Vec<Vec3>, GpuError> {
        let ctx = &self.ctx;
        let compute = self
            .compute
            .as_ref()
            .expect("the compute path has its outputs");
        let total = self.geometry.vertex_count as usize;
        let mut out = vec![Vec3::NAN; instances * total];
        let skinned = compute.output(f);
        // Per draw, its first instances' skinned copies (they follow each other), packed.
        let stride = std::mem::size_of::<SkinnedVertex>();
        let mut regions = Vec::new();
        let mut packed = 0;
        for draw in &self.draws {
            let copied = instances * self.geometry.primitives[draw.primitive].vertex_count as usize;
            if copied > 0 {
                regions.push(
                    vk::BufferCopy::default()
                        .src_offset((draw.first_out as usize * stride) as u64)
                        .dst_offset((packed * stride) as u64)
                        .size((copied * stride) as u64),
                );
            }
            packed += copied;
        }
        if regions.is_empty() {
            return Ok(out);
        }
        // The compute path's output has TRANSFER_SRC usage; the regions are a draw's
        // instances' copies inside it, packed one after another on the host.
        let mut host = copy_back(ctx, "skinned vertices readback", skinned, &regions, |cmd| {
            self.record_before_pass(cmd, f, crowd, view.heat_map)
        })?;
        let values: Vec<SkinnedVertex> = host.read(packed)?;
        let mut next = values.iter();
        for draw in &self.draws {
            let range = &self.geometry.primitives[draw.primitive];
            let per = range.vertex_count as usize;
            for i in 0..instances {
                for v in 0..per {
                    let skinned = next
                        .next()
                        .expect("one copied vertex per instance and vertex");
                    // The grid offset is added as the skinned copies are drawn.
                    out[i * total + range.first_vertex as usize + v] =
                        Vec3::from_slice(&skinned.position[..3]) + crowd.offset(i as u32);
                }
            }
        }
        Ok(out)
    }

    /// The vertex path's positions for frame `f`, stored by `mesh_record.vert` as it draws
    /// the first `instances` instances into a one-pixel target.
    fn read_back_vertex(
        &self,
        f: usize,
        crowd: &Crowd,
        view: &FrameView,
        instances: usize,
    ) -> Result<Vec<Vec3>, GpuError> {
        use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
        let ctx = &self.ctx;
        if ctx.features.vertex_pipeline_stores_and_atomics != vk::TRUE {
            return Err(GpuError::Unsupported(
                "this device's vertex shaders cannot store, so the vertex path cannot be read \
                 back"
                    .into(),
            ));
        }
        let vertex_count = self.geometry.vertex_count;
        let n = instances * vertex_count as usize;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let mut recorded = Buffer::with_data(
            ctx,
            "recorded vertex positions",
            storage,
            &vec![f32::NAN; 3 * n],
        )?;
        let attributes = skinning_attributes();
        let bindings = [
            vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
            vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
            vk::DescriptorType::STORAGE_BUFFER,
        ];
        let [joint_form, rows_per_joint] = self.palette.form.constants();
        let pipeline = GraphicsPipeline::new(
            ctx,
            &GraphicsPipelineDesc {
                name: "mesh, recording positions",
                vertex: crate::shaders::MESH_RECORD_VERT,
                fragment: crate::shaders::MESH_FRAG,
                stride: std::mem::size_of::<Vertex>() as u32,
                attributes: &attributes,
                bindings: &bindings,
                fragment_bindings: &MATERIAL_BINDINGS,
                blend: false,
                // RECORD_STRIDE, skinning.glsl's constants, then ANIMATION.
                specialization: &[
                    vertex_count,
                    joint_form,
                    rows_per_joint,
                    animation_code(self.setup.animation),
                ],
                // mesh.frag's OWN_UV left at 1: right for every material.
                fragment_specialization: &[],
                push_bytes: std::mem::size_of::<MeshPush>() as u32,
                instance_input: Some(INSTANCE_LOCATION),
                color_format: super::OFFSCREEN_FORMAT,
                depth_format: DEPTH_FORMAT,
                samples: vk::SampleCountFlags::TYPE_1,
                topology: vk::PrimitiveTopology::TRIANGLE_LIST,
                depth_test: true,
                cull_back: false,
            },
        )?;
        let pool = DescriptorPool::new(ctx, 1, 3)?;
        let set = pool.set(
            pipeline.set_layout,
            &[
                Binding::Texels(self.palette_view(f)),
                Binding::Texels(self.geometry.morph_deltas.raw),
                Binding::Storage(&recorded),
            ],
        )?;
        let extent = vk::Extent2D {
            width: 1,
            height: 1,
        };
        let image =
            |name, format, usage, aspect| Image::new_2d(ctx, name, extent, format, usage, aspect);
        let color = image(
            "recording colour",
            super::OFFSCREEN_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT,
            vk::ImageAspectFlags::COLOR,
        )?;
        let depth = image(
            "recording depth",
            DEPTH_FORMAT,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            vk::ImageAspectFlags::DEPTH,
        )?;
        let target = ColorTarget {
            image: color.raw,
            view: color.view,
            last_use: (S::NONE, A::NONE),
            multisampled: None,
        };
        // The frame's list names its instances in increasing order, so the entries below
        // `instances` come first and the shader stores nothing past the recording buffer.
        let listed = self.drawn.list(f);
        let first = listed
            .iter()
            .take_while(|&&i| (i as usize) < instances)
            .count();
        let inputs = DrawInputs {
            pipelines: [&pipeline; 8],
            set: Some(set),
            vertices: self.geometry.vertices.raw,
            drawn: &listed[..first],
            instances: self.drawn.buffer(f),
            indirect: None,
        };
        submit_once(ctx, |cmd| {
            self.record_before_pass(cmd, f, crowd, view.heat_map);
            begin_pass(ctx, cmd, &target, &depth, extent, [0.0; 4]);
            self.record_draws(cmd, extent, &inputs, crowd, view);
            end_pass(ctx, cmd);
            memory_barrier(
                ctx,
                cmd,
                (S::VERTEX_SHADER, A::SHADER_STORAGE_WRITE),
                (S::HOST, A::HOST_READ),
            );
        })?;
        let values: Vec<f32> = recorded.read(3 * n)?;
        let mut positions: Vec<Vec3> = values.chunks_exact(3).map(Vec3::from_slice).collect();
        // A vertex the draw never shades (its triangles name an identical earlier one) is
        // where that one is.
        for copy in positions.chunks_exact_mut(vertex_count as usize) {
            for range in &self.geometry.primitives {
                for &(v, earlier) in &range.drawn_as {
                    copy[(range.first_vertex + v) as usize] =
                        copy[(range.first_vertex + earlier) as usize];
                }
            }
        }
        Ok(positions)
    }
}
