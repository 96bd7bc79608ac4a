//! The skinned mesh pass: a model's primitives uploaded once, one palette slice per skin and per
//! rigid node, and the commands that draw them into a colour and depth target.

use super::palette::PaletteLayout;
use crate::gpu::{
    Buffer, Context, GpuError, GraphicsPipeline, GraphicsPipelineDesc, VertexAttribute,
};
use crate::model::{Model, Topology};
use ash::vk;
use glam::{Mat4, Vec3, Vec4};
use std::sync::Arc;

/// The vertex layout of `mesh.vert`: 72 bytes, interleaved.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    joints0: [u16; 4],
    weights0: [f32; 4],
    joints1: [u16; 4],
    weights1: [f32; 4],
}

/// `mesh_push.glsl`, byte for byte.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MeshPush {
    view_proj: [f32; 16],
    base_color: [f32; 4],
    light_direction: [f32; 4],
    palette_base: u32,
    weight_joint: i32,
    flat_normals: u32,
}

pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

struct PrimitiveBuffers {
    vertices: Buffer,
    indices: Buffer,
    index_count: u32,
}

struct Draw {
    primitive: usize,
    palette_base: u32,
    skin: Option<u32>,
    base_color: Vec4,
    double_sided: bool,
    flat_normals: bool,
}

/// What a model is seen with: camera (with the model's placement folded in) and light.
#[derive(Clone, Copy, Debug)]
pub struct FrameView {
    pub view_proj: Mat4,
    /// The direction the light travels, world space.
    pub light_direction: Vec3,
    /// (skin, joint index in it) whose weights are drawn as a heat map instead of the material.
    pub weights_of: Option<(u32, u32)>,
}

pub struct SceneRenderer {
    ctx: Arc<Context>,
    /// Back faces culled; its set layout is the one palettes are bound with.
    pub pipeline: GraphicsPipeline,
    /// For double-sided materials; its layouts are identical, so the same sets bind to it.
    double_sided: GraphicsPipeline,
    primitives: Vec<PrimitiveBuffers>,
    draws: Vec<Draw>,
    pub palette: PaletteLayout,
}

impl SceneRenderer {
    pub fn new(
        ctx: &Arc<Context>,
        model: &Model,
        color_format: vk::Format,
    ) -> Result<Self, GpuError> {
        let f = |location, format, offset| VertexAttribute {
            location,
            format,
            offset,
        };
        let attributes = [
            f(0, vk::Format::R32G32B32_SFLOAT, 0),
            f(1, vk::Format::R32G32B32_SFLOAT, 12),
            f(2, vk::Format::R16G16B16A16_UINT, 24),
            f(3, vk::Format::R32G32B32A32_SFLOAT, 32),
            f(4, vk::Format::R16G16B16A16_UINT, 48),
            f(5, vk::Format::R32G32B32A32_SFLOAT, 56),
        ];
        let desc = |name, cull_back| GraphicsPipelineDesc {
            name,
            vertex: crate::shaders::MESH_VERT,
            fragment: crate::shaders::MESH_FRAG,
            stride: std::mem::size_of::<Vertex>() as u32,
            attributes: &attributes,
            storage_buffers: 1,
            push_bytes: std::mem::size_of::<MeshPush>() as u32,
            color_format,
            depth_format: DEPTH_FORMAT,
            topology: vk::PrimitiveTopology::TRIANGLE_LIST,
            depth_test: true,
            cull_back,
        };
        let pipeline = GraphicsPipeline::new(ctx, &desc("mesh", true))?;
        let double_sided = GraphicsPipeline::new(ctx, &desc("mesh, double-sided", false))?;
        let drawn = super::drawn_nodes(model);
        let palette = PaletteLayout::new(model, &drawn);
        let mut primitives = Vec::new();
        let mut first_of_mesh = Vec::new();
        for (m, mesh) in model.meshes.iter().enumerate() {
            first_of_mesh.push(primitives.len());
            for (p, prim) in mesh.primitives.iter().enumerate() {
                let set = |s: usize| prim.influences.get(s);
                let vertices: Vec<Vertex> = (0..prim.vertex_count())
                    .map(|v| Vertex {
                        position: prim.positions[v].to_array(),
                        normal: prim.normals[v].to_array(),
                        joints0: set(0).map_or([0; 4], |s| s.joints[v]),
                        // A mesh without influences is placed whole by palette entry 0.
                        weights0: set(0).map_or([1.0, 0.0, 0.0, 0.0], |s| s.weights[v]),
                        joints1: set(1).map_or([0; 4], |s| s.joints[v]),
                        weights1: set(1).map_or([0.0; 4], |s| s.weights[v]),
                    })
                    .collect();
                let indices: Vec<u32> = match (&prim.indices, prim.topology) {
                    (_, Topology::Points | Topology::Lines) => Vec::new(),
                    (Some(i), Topology::Triangles) => i.clone(),
                    (None, Topology::Triangles) => (0..prim.vertex_count() as u32).collect(),
                };
                let name = format!("meshes[{m}].primitives[{p}]");
                primitives.push(PrimitiveBuffers {
                    vertices: Buffer::upload(
                        ctx,
                        &format!("{name} vertices"),
                        vk::BufferUsageFlags::VERTEX_BUFFER,
                        &vertices,
                    )?,
                    indices: Buffer::upload(
                        ctx,
                        &format!("{name} indices"),
                        vk::BufferUsageFlags::INDEX_BUFFER,
                        &indices,
                    )?,
                    index_count: indices.len() as u32,
                });
            }
        }
        let mut draws = Vec::new();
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
                if primitives[primitive].index_count == 0 {
                    continue;
                }
                let base_color = prim
                    .material
                    .map_or(Vec4::ONE, |m| model.materials[m as usize].base_color);
                draws.push(Draw {
                    primitive,
                    palette_base,
                    skin: node.skin,
                    base_color,
                    flat_normals: prim.normals_generated,
                    double_sided: prim
                        .material
                        .is_some_and(|m| model.materials[m as usize].double_sided),
                });
            }
        }
        // Single-sided draws first, so the pipeline changes at most once per model.
        draws.sort_by_key(|d| d.double_sided);
        Ok(Self {
            ctx: ctx.clone(),
            pipeline,
            double_sided,
            primitives,
            draws,
            palette,
        })
    }

    /// Records this model's draws into a pass begun with [`begin_pass`], with `palette_set`
    /// bound and `view` for camera and light.
    pub fn draw(
        &self,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        palette_set: vk::DescriptorSet,
        view: &FrameView,
    ) {
        let device = &self.ctx.device;
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.pipeline.raw);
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
            device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.pipeline.layout,
                0,
                &[palette_set],
                &[],
            );
            let mut double_sided = false;
            for draw in &self.draws {
                if draw.double_sided != double_sided {
                    double_sided = draw.double_sided;
                    let pipeline = if double_sided {
                        &self.double_sided
                    } else {
                        &self.pipeline
                    };
                    device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline.raw);
                }
                let prim = &self.primitives[draw.primitive];
                let push = MeshPush {
                    view_proj: view.view_proj.to_cols_array(),
                    base_color: draw.base_color.to_array(),
                    light_direction: view.light_direction.extend(0.3).to_array(),
                    palette_base: draw.palette_base,
                    weight_joint: match view.weights_of {
                        Some((skin, joint)) if draw.skin == Some(skin) => joint as i32,
                        Some(_) => i32::MAX,
                        None => -1,
                    },
                    flat_normals: draw.flat_normals as u32,
                };
                device.cmd_push_constants(
                    cmd,
                    self.pipeline.layout,
                    vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
                    0,
                    bytemuck::bytes_of(&push),
                );
                device.cmd_bind_vertex_buffers(cmd, 0, &[prim.vertices.raw], &[0]);
                device.cmd_bind_index_buffer(cmd, prim.indices.raw, 0, vk::IndexType::UINT32);
                device.cmd_draw_indexed(cmd, prim.index_count, 1, 0, 0, 0);
            }
        }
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
            .filter(|l| !l.is_empty())
            .collect();
        assert_eq!(
            members,
            [
                "mat4 view_proj",
                "vec4 base_color",
                "vec4 light_direction",
                "uint palette_base",
                "int weight_joint",
                "uint flat_normals"
            ]
        );
        assert_eq!(std::mem::offset_of!(MeshPush, base_color), 64);
        assert_eq!(std::mem::offset_of!(MeshPush, light_direction), 80);
        assert_eq!(std::mem::offset_of!(MeshPush, palette_base), 96);
        assert_eq!(std::mem::offset_of!(MeshPush, weight_joint), 100);
        assert_eq!(std::mem::offset_of!(MeshPush, flat_normals), 104);
        assert_eq!(std::mem::size_of::<MeshPush>(), 108);
    }
}
