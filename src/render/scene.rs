//! The mesh pass: a model's primitives uploaded once into one vertex and one index buffer,
//! its instances' palettes (one ring per frame in flight), and the commands that skin and draw
//! every instance into a colour and depth target by one of three [`Skinning`] paths.

use super::crowd::Crowd;
use super::material::{Materials, MATERIAL_BINDINGS};
use super::palette::{PaletteLayout, PaletteRing};
use crate::gpu::{
    submit_once, Binding, Buffer, ComputePipeline, Context, DescriptorPool, GpuError,
    GraphicsPipeline, GraphicsPipelineDesc, TexelView, VertexAttribute,
};
use crate::model::{AlphaMode, Model, Primitive, Topology};
use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Where vertices are skinned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Skinning {
    /// The vertex shader skins from the palette storage buffer as it draws.
    Vertex,
    /// A compute pass skins every instance into a vertex buffer first; the draw only places.
    Compute,
    /// No skinning: every instance drawn in bind pose (the baseline skinning is measured
    /// against).
    None,
}

impl Skinning {
    /// The path `marrow bench` measured fastest on devices like `ctx`'s for `vertices` skinned
    /// vertices a frame (docs/PERFORMANCE.md): on CPU devices, which shade vertices on one
    /// thread, the compute pass (spread over every core) from about a hundred Foxes up.
    pub fn fastest_on(ctx: &Context, vertices: u64) -> Self {
        const CPU_COMPUTE_FROM: u64 = 150_000;
        if ctx.info.kind == "CPU" && vertices >= CPU_COMPUTE_FROM {
            Skinning::Compute
        } else {
            Skinning::Vertex
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Skinning::Vertex => "vertex",
            Skinning::Compute => "compute",
            Skinning::None => "none",
        }
    }
}

/// The vertex layout of `mesh.vert`, interleaved; 96 bytes, so that `skin_vertices.comp` reads
/// it as six 16-byte texels.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    joints0: [u16; 4],
    weights0: [f32; 4],
    joints1: [u16; 4],
    uv: [f32; 2],
    weights1: [f32; 4],
    tangent: [f32; 4],
}

const VERTEX_TEXELS: u64 = 6;

/// What `skin_vertices.comp` writes per vertex (position, normal, texture coordinates,
/// tangent: four RGBA32F texels) and `mesh_unskinned.vert` reads.
const SKINNED_STRIDE: u32 = 64;

/// `mesh_push.glsl`, byte for byte.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MeshPush {
    view_proj: [f32; 16],
    camera: [f32; 4],
    light_direction: [f32; 4],
    palette_base: u32,
    weight_joint: i32,
    flags: u32,
    instance_joints: u32,
    grid_columns: u32,
    grid_spacing: f32,
}

/// The push constants of `skin_vertices.comp`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SkinPush {
    vertex_count: u32,
    first_vertex: u32,
    palette_base: u32,
    instance_joints: u32,
    first_out: u32,
    weight_joint: i32,
    first_instance: u32,
}

/// The `weight_joint` push constant of a draw of `skin`: the joint whose weights are shown,
/// `i32::MAX` (matches nothing) for other skins while weights are shown, -1 when they are not.
fn weight_joint(skin: Option<u32>, weights_of: Option<(u32, u32)>) -> i32 {
    match weights_of {
        Some((s, joint)) if skin == Some(s) => joint as i32,
        Some(_) => i32::MAX,
        None => -1,
    }
}

const SKIN_WORKGROUP: u32 = 64;

/// `VkDrawIndexedIndirectCommand`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct IndirectDraw {
    index_count: u32,
    instance_count: u32,
    first_index: u32,
    vertex_offset: i32,
    first_instance: u32,
}

pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// `mesh_push.glsl`'s flags.
const FLAT_NORMALS: u32 = 1;
const PLAIN: u32 = 2;

/// A primitive's place in the shared vertex and index buffers.
struct PrimitiveRange {
    first_vertex: u32,
    vertex_count: u32,
    first_index: u32,
    index_count: u32,
}

struct Draw {
    primitive: usize,
    palette_base: u32,
    skin: Option<u32>,
    material: Option<u32>,
    double_sided: bool,
    blend: bool,
    flat_normals: bool,
    /// The middle of the primitive's bounds, in its mesh's space: what blended draws are sorted
    /// by, once placed.
    centre: Vec3,
    /// Where the compute path writes this draw's skinned vertices (instance 0's first).
    first_out: u32,
}

/// The compute path's per-frame outputs and the sets that bind them.
struct ComputeSkinning {
    pipeline: ComputePipeline,
    sets: Vec<vk::DescriptorSet>,
    _pool: DescriptorPool,
    /// The vertices' view, and each frame's output view; dropped before what they view.
    _views: (TexelView, Vec<TexelView>),
    skinned: Vec<Buffer>,
    /// Per draw, one indexed draw per instance at its skinned copy's vertex offset, issued in one
    /// indirect call where the device draws many at once.
    indirect: Option<Buffer>,
}

/// What a model is seen with: camera (with the model's placement folded in) and light.
#[derive(Clone, Copy, Debug)]
pub struct FrameView {
    pub view_proj: Mat4,
    /// The eye, in the model space `view_proj` starts from.
    pub camera: Vec3,
    /// The direction the light travels, world space.
    pub light_direction: Vec3,
    /// Textures off: materials' factors alone.
    pub plain: bool,
    /// (skin, joint index in it) whose weights are drawn as a heat map instead of the material.
    pub weights_of: Option<(u32, u32)>,
}

/// [`Vertex`] as the pipelines see it.
fn vertex_attributes() -> [VertexAttribute; 8] {
    let f = |location, format, offset| VertexAttribute {
        location,
        format,
        offset,
    };
    [
        f(0, vk::Format::R32G32B32_SFLOAT, 0),
        f(1, vk::Format::R32G32B32_SFLOAT, 12),
        f(2, vk::Format::R16G16B16A16_UINT, 24),
        f(3, vk::Format::R32G32B32A32_SFLOAT, 32),
        f(4, vk::Format::R16G16B16A16_UINT, 48),
        f(5, vk::Format::R32G32B32A32_SFLOAT, 64),
        f(6, vk::Format::R32G32_SFLOAT, 56),
        f(7, vk::Format::R32G32B32A32_SFLOAT, 80),
    ]
}

/// A primitive's vertices as the mesh pass reads them.
fn vertices_of(prim: &Primitive) -> Vec<Vertex> {
    let set = |s: usize| prim.influences.get(s);
    (0..prim.vertex_count())
        .map(|v| Vertex {
            position: prim.positions[v].to_array(),
            normal: prim.normals[v].to_array(),
            joints0: set(0).map_or([0; 4], |s| s.joints[v]),
            // A mesh without influences is placed whole by palette entry 0.
            weights0: set(0).map_or([1.0, 0.0, 0.0, 0.0], |s| s.weights[v]),
            joints1: set(1).map_or([0; 4], |s| s.joints[v]),
            uv: prim.uvs.as_ref().map_or([0.0; 2], |uv| uv[v].to_array()),
            tangent: prim
                .tangents
                .as_ref()
                .map_or([1.0, 0.0, 0.0, 1.0], |t| t[v].to_array()),
            weights1: set(1).map_or([0.0; 4], |s| s.weights[v]),
        })
        .collect()
}

pub struct SceneRenderer {
    ctx: Arc<Context>,
    pub skinning: Skinning,
    /// Indexed by `double_sided + 2 × blend`: back faces culled or not, opaque or blended.
    /// Their layouts are identical, so the same sets bind to all of them.
    pipelines: [GraphicsPipeline; 4],
    materials: Materials,
    vertices: Buffer,
    vertex_count: u32,
    indices: Buffer,
    primitives: Vec<PrimitiveRange>,
    draws: Vec<Draw>,
    pub palette: PaletteLayout,
    pub palettes: PaletteRing,
    compute: Option<ComputeSkinning>,
}

impl SceneRenderer {
    /// Uploads `model` to draw `instances` of it by `skinning`, with palettes for `in_flight`
    /// frames.
    pub fn new(
        ctx: &Arc<Context>,
        model: &Model,
        color_format: vk::Format,
        skinning: Skinning,
        instances: u32,
        in_flight: usize,
    ) -> Result<Self, GpuError> {
        let skinned_attributes = vertex_attributes();
        let palette_texels = [vk::DescriptorType::UNIFORM_TEXEL_BUFFER];
        // mesh_unskinned.vert's constant 0: whether positions carry a heat-map weight.
        let (vertex, stride, attributes, bindings, weight_in_position) = match skinning {
            Skinning::Vertex => (
                crate::shaders::MESH_VERT,
                std::mem::size_of::<Vertex>() as u32,
                &skinned_attributes[..],
                &palette_texels[..],
                0,
            ),
            Skinning::Compute => (
                crate::shaders::MESH_UNSKINNED_VERT,
                SKINNED_STRIDE,
                &[
                    VertexAttribute {
                        format: vk::Format::R32G32B32A32_SFLOAT,
                        ..skinned_attributes[0]
                    },
                    VertexAttribute {
                        offset: 16,
                        ..skinned_attributes[1]
                    },
                    VertexAttribute {
                        location: 2,
                        offset: 32,
                        ..skinned_attributes[6]
                    },
                    VertexAttribute {
                        location: 3,
                        offset: 48,
                        ..skinned_attributes[7]
                    },
                ][..],
                &[][..],
                1,
            ),
            Skinning::None => (
                crate::shaders::MESH_UNSKINNED_VERT,
                std::mem::size_of::<Vertex>() as u32,
                &[
                    skinned_attributes[0],
                    skinned_attributes[1],
                    VertexAttribute {
                        location: 2,
                        ..skinned_attributes[6]
                    },
                    VertexAttribute {
                        location: 3,
                        ..skinned_attributes[7]
                    },
                ][..],
                &[][..],
                0,
            ),
        };
        let specialization = [weight_in_position];
        let desc = |name, cull_back, blend| GraphicsPipelineDesc {
            name,
            vertex,
            fragment: crate::shaders::MESH_FRAG,
            stride,
            attributes,
            bindings,
            fragment_bindings: &MATERIAL_BINDINGS,
            blend,
            specialization: &specialization,
            push_bytes: std::mem::size_of::<MeshPush>() as u32,
            color_format,
            depth_format: DEPTH_FORMAT,
            topology: vk::PrimitiveTopology::TRIANGLE_LIST,
            depth_test: true,
            cull_back,
        };
        let pipelines = [
            GraphicsPipeline::new(ctx, &desc("mesh", true, false))?,
            GraphicsPipeline::new(ctx, &desc("mesh, double-sided", false, false))?,
            GraphicsPipeline::new(ctx, &desc("mesh, blended", true, true))?,
            GraphicsPipeline::new(ctx, &desc("mesh, blended, double-sided", false, true))?,
        ];
        let materials = Materials::new(ctx, model, pipelines[0].fragment_set_layout)?;
        let drawn = super::drawn_nodes(model);
        let palette = PaletteLayout::new(model, &drawn);
        let mut primitives = Vec::new();
        let mut first_of_mesh = Vec::new();
        let mut vertices: Vec<Vertex> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        for mesh in &model.meshes {
            first_of_mesh.push(primitives.len());
            for prim in &mesh.primitives {
                let first_index = indices.len() as u32;
                match (&prim.indices, prim.topology) {
                    (_, Topology::Points | Topology::Lines) => {}
                    (Some(i), Topology::Triangles) => indices.extend_from_slice(i),
                    (None, Topology::Triangles) => indices.extend(0..prim.vertex_count() as u32),
                }
                primitives.push(PrimitiveRange {
                    first_vertex: vertices.len() as u32,
                    vertex_count: prim.vertex_count() as u32,
                    first_index,
                    index_count: indices.len() as u32 - first_index,
                });
                vertices.extend(vertices_of(prim));
            }
        }
        let mut draws = Vec::new();
        let mut skinned_vertices = 0u64;
        for (i, node) in model.nodes.iter().enumerate() {
            let (Some(mesh), true) = (node.mesh, drawn[i]) else {
                continue;
            };
            let palette_base = match node.skin {
                Some(s) => palette.skin_base[s as usize],
                None => palette
                    .rigid
                    .iter()
                    .find(|(n, _)| *n == i)
                    .map(|&(_, e)| e)
                    .expect("rigid node has an entry"),
            };
            for (p, prim) in model.meshes[mesh as usize].primitives.iter().enumerate() {
                let primitive = first_of_mesh[mesh as usize] + p;
                let range = &primitives[primitive];
                if range.index_count == 0 {
                    continue;
                }
                let material = prim.material.map(|m| &model.materials[m as usize]);
                draws.push(Draw {
                    primitive,
                    palette_base,
                    skin: node.skin,
                    material: prim.material,
                    flat_normals: prim.normals_generated,
                    double_sided: material.is_some_and(|m| m.double_sided),
                    blend: material.is_some_and(|m| m.alpha_mode == AlphaMode::Blend),
                    centre: 0.5 * (prim.min + prim.max),
                    first_out: skinned_vertices as u32,
                });
                skinned_vertices += range.vertex_count as u64 * instances.max(1) as u64;
            }
        }
        // Opaque before blended, and single-sided first within each, so the pipeline changes
        // at most three times per model.
        draws.sort_by_key(|d| (d.blend, d.double_sided));
        let vertex_count = vertices.len() as u32;
        let vertices = Buffer::upload(
            ctx,
            &format!("{} vertices", model.name),
            vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER,
            &vertices,
        )?;
        let indices = Buffer::upload(
            ctx,
            &format!("{} indices", model.name),
            vk::BufferUsageFlags::INDEX_BUFFER,
            &indices,
        )?;
        let palettes = PaletteRing::new(
            ctx,
            palette.len,
            instances,
            in_flight,
            (skinning == Skinning::Vertex).then_some(pipelines[0].set_layout),
        )?;
        let compute = match skinning {
            Skinning::Compute => {
                let limit = ctx.limits.max_texel_buffer_elements as u64;
                let texels = skinned_vertices * (SKINNED_STRIDE / 16) as u64;
                if texels > limit || VERTEX_TEXELS * vertex_count as u64 > limit {
                    return Err(GpuError::Unsupported(format!(
                        "{}: {skinned_vertices} skinned vertices need {texels} texels, more than \
                         this device's texel buffers hold ({limit}); use fewer instances or \
                         --skinning vertex",
                        model.name
                    )));
                }
                let pipeline = ComputePipeline::new(
                    ctx,
                    "skin_vertices.comp",
                    crate::shaders::SKIN_VERTICES_COMP,
                    &[
                        vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
                        vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
                        vk::DescriptorType::STORAGE_TEXEL_BUFFER,
                    ],
                    std::mem::size_of::<SkinPush>() as u32,
                )?;
                let pool = DescriptorPool::new(ctx, in_flight as u32, 3)?;
                let vertex_texels = TexelView::new(ctx, &vertices, vk::Format::R32G32B32A32_UINT)?;
                let mut skinned = Vec::new();
                let mut views = Vec::new();
                let mut sets = Vec::new();
                for f in 0..in_flight {
                    let buffer = Buffer::new(
                        ctx,
                        &format!("{} skinned vertices, frame {f}", model.name),
                        skinned_vertices * SKINNED_STRIDE as u64,
                        // Copied from only by `read_back_positions`.
                        vk::BufferUsageFlags::VERTEX_BUFFER
                            | vk::BufferUsageFlags::STORAGE_TEXEL_BUFFER
                            | vk::BufferUsageFlags::TRANSFER_SRC,
                        MemoryLocation::GpuOnly,
                    )?;
                    let view = TexelView::new(ctx, &buffer, vk::Format::R32G32B32A32_SFLOAT)?;
                    sets.push(pool.set(
                        pipeline.set_layout(),
                        &[
                            Binding::Texels(palettes.view(f)),
                            Binding::Texels(vertex_texels.raw),
                            Binding::StorageTexels(view.raw),
                        ],
                    )?);
                    views.push(view);
                    skinned.push(buffer);
                }
                // Each command names its instance by firstInstance.
                let many = ctx.features.multi_draw_indirect == vk::TRUE
                    && ctx.features.draw_indirect_first_instance == vk::TRUE
                    && instances <= ctx.limits.max_draw_indirect_count;
                let indirect = if many {
                    let commands: Vec<IndirectDraw> = draws
                        .iter()
                        .flat_map(|d| {
                            let range = &primitives[d.primitive];
                            (0..instances.max(1)).map(move |i| IndirectDraw {
                                index_count: range.index_count,
                                instance_count: 1,
                                first_index: range.first_index,
                                vertex_offset: (d.first_out + i * range.vertex_count) as i32,
                                first_instance: i,
                            })
                        })
                        .collect();
                    Some(Buffer::upload(
                        ctx,
                        &format!("{} instance draws", model.name),
                        vk::BufferUsageFlags::INDIRECT_BUFFER,
                        &commands,
                    )?)
                } else {
                    None
                };
                Some(ComputeSkinning {
                    pipeline,
                    sets,
                    _pool: pool,
                    _views: (vertex_texels, views),
                    skinned,
                    indirect,
                })
            }
            _ => None,
        };
        Ok(Self {
            ctx: ctx.clone(),
            skinning,
            pipelines,
            materials,
            vertices,
            vertex_count,
            indices,
            primitives,
            draws,
            palette,
            palettes,
            compute,
        })
    }

    /// One line per image of the model that could not be used.
    pub fn warnings(&self) -> &[String] {
        &self.materials.warnings
    }

    /// How long decoding and uploading the model's images took.
    pub fn texture_upload(&self) -> std::time::Duration {
        self.materials.upload
    }

    /// Records what must run before the pass for frame `f`: the compute path's skinning of every
    /// instance (with the weights of `weights_of` for the heat map), and the barrier that makes
    /// it visible to the draws. Nothing for other paths.
    pub fn record_before_pass(
        &self,
        cmd: vk::CommandBuffer,
        f: usize,
        crowd: &Crowd,
        weights_of: Option<(u32, u32)>,
    ) {
        let Some(compute) = &self.compute else {
            return;
        };
        // Instances go in the second dimension, in slices the device can dispatch.
        let per_dispatch = self.ctx.limits.max_compute_work_group_count[1].max(1);
        for draw in &self.draws {
            let range = &self.primitives[draw.primitive];
            for first_instance in (0..crowd.count).step_by(per_dispatch as usize) {
                let push = SkinPush {
                    vertex_count: range.vertex_count,
                    first_vertex: range.first_vertex,
                    palette_base: draw.palette_base,
                    instance_joints: self.palette.len as u32,
                    first_out: draw.first_out,
                    weight_joint: weight_joint(draw.skin, weights_of),
                    first_instance,
                };
                compute.pipeline.record(
                    cmd,
                    compute.sets[f],
                    bytemuck::bytes_of(&push),
                    [
                        range.vertex_count.div_ceil(SKIN_WORKGROUP),
                        (crowd.count - first_instance).min(per_dispatch),
                        1,
                    ],
                );
            }
        }
        use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
        let to_vertices = [vk::MemoryBarrier2::default()
            .src_stage_mask(S::COMPUTE_SHADER)
            .src_access_mask(A::SHADER_STORAGE_WRITE)
            .dst_stage_mask(S::VERTEX_ATTRIBUTE_INPUT)
            .dst_access_mask(A::VERTEX_ATTRIBUTE_READ)];
        unsafe {
            self.ctx.device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().memory_barriers(&to_vertices),
            )
        };
    }

    /// Records every instance's draws for frame `f` into a pass begun with [`begin_pass`]
    /// (after [`SceneRenderer::record_before_pass`]), with `view` for camera and light.
    pub fn draw(
        &self,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        f: usize,
        crowd: &Crowd,
        view: &FrameView,
    ) {
        let source = match &self.compute {
            Some(c) => c.skinned[f].raw,
            None => self.vertices.raw,
        };
        let [a, b, c, d] = &self.pipelines;
        let pipelines = [a, b, c, d];
        self.record_draws(
            cmd,
            extent,
            pipelines,
            self.palettes.set(f),
            source,
            crowd,
            view,
        );
    }

    /// The draws of [`SceneRenderer::draw`] through `pipelines` (as `self.pipelines`), with
    /// `set` bound and vertices from `source`: opaque draws first, then blended ones from the
    /// farthest to the nearest.
    #[allow(clippy::too_many_arguments)]
    fn record_draws(
        &self,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        pipelines: [&GraphicsPipeline; 4],
        set: Option<vk::DescriptorSet>,
        source: vk::Buffer,
        crowd: &Crowd,
        view: &FrameView,
    ) {
        let device = &self.ctx.device;
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipelines[0].raw);
            let viewport = vk::Viewport {
                x: 0.0,
                y: 0.0,
                width: extent.width as f32,
                height: extent.height as f32,
                min_depth: 0.0,
                max_depth: 1.0,
            };
            device.cmd_set_viewport(cmd, 0, &[viewport]);
            device.cmd_set_scissor(cmd, 0, &[extent.into()]);
            if let Some(set) = set {
                device.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    pipelines[0].layout,
                    0,
                    &[set],
                    &[],
                );
            }
            device.cmd_bind_vertex_buffers(cmd, 0, &[source], &[0]);
            device.cmd_bind_index_buffer(cmd, self.indices.raw, 0, vk::IndexType::UINT32);
            let opaque = self.draws.iter().take_while(|d| !d.blend).count();
            let mut order: Vec<usize> = (0..self.draws.len()).collect();
            // Each draw's centre placed by its first palette entry (a rigid node's world, a skin's
            // first joint) of instance 0, as last animated.
            let rows = self.palettes.staging();
            let depth = |d: &usize| {
                let draw = &self.draws[*d];
                let c = draw.centre.extend(1.0);
                let placed = rows
                    .get(draw.palette_base as usize)
                    .map_or(draw.centre, |r| {
                        Vec3::new(r[0].dot(c), r[1].dot(c), r[2].dot(c))
                    });
                view.view_proj.project_point3(placed).z
            };
            order[opaque..].sort_by(|a, b| depth(b).total_cmp(&depth(a)));
            let mut bound = 0;
            for d in order {
                let draw = &self.draws[d];
                let which = draw.double_sided as usize + 2 * draw.blend as usize;
                if which != bound {
                    bound = which;
                    let pipeline = pipelines[which];
                    device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline.raw);
                }
                device.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    pipelines[0].layout,
                    1,
                    &[self.materials.set(draw.material)],
                    &[],
                );
                let range = &self.primitives[draw.primitive];
                let flags = if draw.flat_normals { FLAT_NORMALS } else { 0 }
                    | if view.plain { PLAIN } else { 0 };
                let push = MeshPush {
                    view_proj: view.view_proj.to_cols_array(),
                    camera: view.camera.extend(1.0).to_array(),
                    light_direction: view.light_direction.extend(0.3).to_array(),
                    palette_base: draw.palette_base,
                    weight_joint: weight_joint(draw.skin, view.weights_of),
                    flags,
                    instance_joints: self.palette.len as u32,
                    grid_columns: crowd.columns,
                    grid_spacing: crowd.spacing,
                };
                device.cmd_push_constants(
                    cmd,
                    pipelines[0].layout,
                    vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
                    0,
                    bytemuck::bytes_of(&push),
                );
                let indirect = self.compute.as_ref().and_then(|c| c.indirect.as_ref());
                match (self.skinning, indirect) {
                    // Each instance's skinned copy sits at its own vertex offset.
                    (Skinning::Compute, Some(commands)) => {
                        let stride = std::mem::size_of::<IndirectDraw>();
                        device.cmd_draw_indexed_indirect(
                            cmd,
                            commands.raw,
                            (d * crowd.count as usize * stride) as u64,
                            crowd.count,
                            stride as u32,
                        );
                    }
                    (Skinning::Compute, None) => {
                        for i in 0..crowd.count {
                            let first = draw.first_out + i * range.vertex_count;
                            device.cmd_draw_indexed(
                                cmd,
                                range.index_count,
                                1,
                                range.first_index,
                                first as i32,
                                i,
                            );
                        }
                    }
                    _ => device.cmd_draw_indexed(
                        cmd,
                        range.index_count,
                        crowd.count,
                        range.first_index,
                        range.first_vertex as i32,
                        0,
                    ),
                }
            }
        }
    }

    /// Every instance's skinned vertex positions from frame `f`'s palettes as this renderer's
    /// path computes them on the GPU, read back: instance i's copy of vertex v (of the model's
    /// shared vertex buffer) at `i × vertex count + v`, NaN for vertices no draw uses. The
    /// vertex path runs a variant of its vertex shader that also stores what it computes; the
    /// compute path's output is copied back. Each mesh must be drawn by one node at most.
    pub fn read_back_positions(
        &self,
        f: usize,
        crowd: &Crowd,
        view: &FrameView,
    ) -> Result<Vec<Vec3>, GpuError> {
        use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
        let ctx = &self.ctx;
        let total = self.vertex_count as usize;
        let n = crowd.count as usize * total;
        let mut out = vec![Vec3::NAN; n];
        let to_host = |src_stage, src_access| {
            [vk::MemoryBarrier2::default()
                .src_stage_mask(src_stage)
                .src_access_mask(src_access)
                .dst_stage_mask(S::HOST)
                .dst_access_mask(A::HOST_READ)]
        };
        match &self.compute {
            Some(compute) => {
                let skinned = &compute.skinned[f];
                let mut host = Buffer::new(
                    ctx,
                    "skinned vertices readback",
                    skinned.size,
                    vk::BufferUsageFlags::TRANSFER_DST,
                    MemoryLocation::GpuToCpu,
                )?;
                submit_once(ctx, |cmd| unsafe {
                    self.record_before_pass(cmd, f, crowd, view.weights_of);
                    let to_copy = [vk::MemoryBarrier2::default()
                        .src_stage_mask(S::COMPUTE_SHADER)
                        .src_access_mask(A::SHADER_STORAGE_WRITE)
                        .dst_stage_mask(S::COPY)
                        .dst_access_mask(A::TRANSFER_READ)];
                    ctx.device.cmd_pipeline_barrier2(
                        cmd,
                        &vk::DependencyInfo::default().memory_barriers(&to_copy),
                    );
                    let region = [vk::BufferCopy::default().size(skinned.size)];
                    ctx.device
                        .cmd_copy_buffer(cmd, skinned.raw, host.raw, &region);
                    ctx.device.cmd_pipeline_barrier2(
                        cmd,
                        &vk::DependencyInfo::default()
                            .memory_barriers(&to_host(S::COPY, A::TRANSFER_WRITE)),
                    );
                })?;
                let values: Vec<f32> = host.read(skinned.size as usize / 4)?;
                for draw in &self.draws {
                    let range = &self.primitives[draw.primitive];
                    let per = range.vertex_count as usize;
                    for i in 0..crowd.count as usize {
                        for v in 0..per {
                            let at = 16 * (draw.first_out as usize + i * per + v);
                            // The grid offset is added as the skinned copies are drawn.
                            out[i * total + range.first_vertex as usize + v] =
                                Vec3::from_slice(&values[at..at + 3]) + crowd.offset(i as u32);
                        }
                    }
                }
            }
            None if self.skinning == Skinning::Vertex => {
                if ctx.features.vertex_pipeline_stores_and_atomics != vk::TRUE {
                    return Err(GpuError::Unsupported(
                        "this device's vertex shaders cannot store, so the vertex path cannot \
                         be read back"
                            .into(),
                    ));
                }
                let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
                let mut recorded = Buffer::with_data(
                    ctx,
                    "recorded vertex positions",
                    storage,
                    &vec![f32::NAN; 3 * n],
                )?;
                let attributes = vertex_attributes();
                let bindings = [
                    vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
                    vk::DescriptorType::STORAGE_BUFFER,
                ];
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
                        specialization: &[self.vertex_count],
                        push_bytes: std::mem::size_of::<MeshPush>() as u32,
                        color_format: super::OFFSCREEN_FORMAT,
                        depth_format: DEPTH_FORMAT,
                        topology: vk::PrimitiveTopology::TRIANGLE_LIST,
                        depth_test: true,
                        cull_back: false,
                    },
                )?;
                let pool = DescriptorPool::new(ctx, 1, 2)?;
                let view_of_palette = self.palettes.view(f);
                let set = pool.set(
                    pipeline.set_layout,
                    &[
                        Binding::Texels(view_of_palette),
                        Binding::Storage(&recorded),
                    ],
                )?;
                let extent = vk::Extent2D {
                    width: 1,
                    height: 1,
                };
                let image = |name, format, usage, aspect| {
                    crate::gpu::Image::new_2d(ctx, name, extent, format, usage, aspect)
                };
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
                };
                submit_once(ctx, |cmd| unsafe {
                    begin_pass(ctx, cmd, &target, &depth, extent, [0.0; 4]);
                    self.record_draws(
                        cmd,
                        extent,
                        [&pipeline; 4],
                        Some(set),
                        self.vertices.raw,
                        crowd,
                        view,
                    );
                    end_pass(ctx, cmd);
                    ctx.device.cmd_pipeline_barrier2(
                        cmd,
                        &vk::DependencyInfo::default()
                            .memory_barriers(&to_host(S::VERTEX_SHADER, A::SHADER_STORAGE_WRITE)),
                    );
                })?;
                let values: Vec<f32> = recorded.read(3 * n)?;
                for (p, xyz) in out.iter_mut().zip(values.chunks_exact(3)) {
                    *p = Vec3::from_slice(xyz);
                }
            }
            None => {
                return Err(GpuError::Unsupported(
                    "the unskinned path computes no skinned positions to read back".into(),
                ))
            }
        }
        Ok(out)
    }
}

/// A colour target for [`begin_pass`]: its image and view, and the stage and access of its
/// last use (what the transition into an attachment waits for; its contents are not kept).
pub struct ColorTarget {
    pub image: vk::Image,
    pub view: vk::ImageView,
    pub last_use: (vk::PipelineStageFlags2, vk::AccessFlags2),
}

/// Moves `color` and `depth` into attachment layouts and begins dynamic rendering into them,
/// cleared to `clear` and far depth.
pub fn begin_pass(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    color: &ColorTarget,
    depth: &crate::gpu::Image,
    extent: vk::Extent2D,
    clear: [f32; 4],
) {
    use vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};
    let depth_stages = S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS;
    let to_attachments = [
        crate::gpu::transition(
            color.image,
            vk::ImageAspectFlags::COLOR,
            (L::UNDEFINED, color.last_use.0, color.last_use.1),
            (
                L::COLOR_ATTACHMENT_OPTIMAL,
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_WRITE,
            ),
        ),
        crate::gpu::transition(
            depth.raw,
            vk::ImageAspectFlags::DEPTH,
            (
                L::UNDEFINED,
                depth_stages,
                A::DEPTH_STENCIL_ATTACHMENT_WRITE,
            ),
            (
                L::DEPTH_ATTACHMENT_OPTIMAL,
                depth_stages,
                A::DEPTH_STENCIL_ATTACHMENT_WRITE | A::DEPTH_STENCIL_ATTACHMENT_READ,
            ),
        ),
    ];
    unsafe {
        ctx.device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().image_memory_barriers(&to_attachments),
        )
    };
    let (color, depth) = (color.view, depth.view);
    let color_attachment = [vk::RenderingAttachmentInfo::default()
        .image_view(color)
        .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .store_op(vk::AttachmentStoreOp::STORE)
        .clear_value(vk::ClearValue {
            color: vk::ClearColorValue { float32: clear },
        })];
    let depth_attachment = vk::RenderingAttachmentInfo::default()
        .image_view(depth)
        .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .store_op(vk::AttachmentStoreOp::DONT_CARE)
        .clear_value(vk::ClearValue {
            depth_stencil: vk::ClearDepthStencilValue {
                depth: 1.0,
                stencil: 0,
            },
        });
    let rendering = vk::RenderingInfo::default()
        .render_area(extent.into())
        .layer_count(1)
        .color_attachments(&color_attachment)
        .depth_attachment(&depth_attachment);
    unsafe { ctx.device.cmd_begin_rendering(cmd, &rendering) };
}

pub fn end_pass(ctx: &Context, cmd: vk::CommandBuffer) {
    unsafe { ctx.device.cmd_end_rendering(cmd) };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `MeshPush` and `shaders/mesh_push.glsl` are one layout written twice; this keeps them in
    /// step (member order, types and std430 offsets).
    #[test]
    fn push_constants_match_the_shader() {
        let glsl = include_str!("../../shaders/mesh_push.glsl");
        let body = glsl
            .split('{')
            .nth(1)
            .and_then(|b| b.split('}').next())
            .expect("a block");
        let members: Vec<String> = body
            .lines()
            .map(|l| {
                l.split("//")
                    .next()
                    .unwrap()
                    .trim()
                    .trim_end_matches(';')
                    .to_string()
            })
            .filter(|l| !l.is_empty() && !l.starts_with("} push"))
            .collect();
        assert_eq!(
            members,
            [
                "mat4 view_proj",
                "vec4 camera",
                "vec4 light_direction",
                "uint palette_base",
                "int weight_joint",
                "uint flags",
                "uint instance_joints",
                "uint grid_columns",
                "float grid_spacing"
            ]
        );
        assert_eq!(std::mem::offset_of!(MeshPush, camera), 64);
        assert_eq!(std::mem::offset_of!(MeshPush, light_direction), 80);
        assert_eq!(std::mem::offset_of!(MeshPush, palette_base), 96);
        assert_eq!(std::mem::offset_of!(MeshPush, weight_joint), 100);
        assert_eq!(std::mem::offset_of!(MeshPush, flags), 104);
        assert_eq!(std::mem::offset_of!(MeshPush, instance_joints), 108);
        assert_eq!(std::mem::offset_of!(MeshPush, grid_spacing), 116);
        assert_eq!(std::mem::size_of::<MeshPush>(), 120);
    }
}
