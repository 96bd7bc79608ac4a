//! What the overlays drawn over the scene share: coloured vertices (world or screen space),
//! the pipeline that draws them without depth testing, and the recording of one draw.

use super::scene::DEPTH_FORMAT;
use crate::gpu::{
    Buffer, Context, GpuError, GraphicsPipeline, GraphicsPipelineDesc, VertexAttribute,
};
use ash::vk;
use glam::Mat4;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct OverlayVertex {
    pub position: [f32; 3],
    pub color: [f32; 4],
}

/// `overlay.vert`/`overlay.frag` drawing `topology` over whatever the pass already holds.
pub fn overlay_pipeline(
    ctx: &std::sync::Arc<Context>,
    name: &str,
    color_format: vk::Format,
    topology: vk::PrimitiveTopology,
) -> Result<GraphicsPipeline, GpuError> {
    let f = |location, format, offset| VertexAttribute {
        location,
        format,
        offset,
    };
    GraphicsPipeline::new(
        ctx,
        &GraphicsPipelineDesc {
            name,
            vertex: crate::shaders::OVERLAY_VERT,
            fragment: crate::shaders::OVERLAY_FRAG,
            stride: std::mem::size_of::<OverlayVertex>() as u32,
            attributes: &[
                f(0, vk::Format::R32G32B32_SFLOAT, 0),
                f(1, vk::Format::R32G32B32A32_SFLOAT, 12),
            ],
            bindings: &[],
            fragment_bindings: &[],
            blend: false,
            specialization: &[],
            push_bytes: 64,
            color_format,
            depth_format: DEPTH_FORMAT,
            topology,
            depth_test: false,
            cull_back: false,
        },
    )
}

/// Records `count` vertices of `buffer` with `pipeline`, transformed by `view_proj`.
pub fn draw_overlay(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    pipeline: &GraphicsPipeline,
    buffer: &Buffer,
    count: u32,
    view_proj: Mat4,
) {
    if count == 0 {
        return;
    }
    let device = &ctx.device;
    unsafe {
        device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline.raw);
        device.cmd_push_constants(
            cmd,
            pipeline.layout,
            vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            0,
            bytemuck::bytes_of(&view_proj.to_cols_array()),
        );
        device.cmd_bind_vertex_buffers(cmd, 0, &[buffer.raw], &[0]);
        device.cmd_draw(cmd, count, 1, 0, 0);
    }
}
