//! What the overlays drawn over the scene share: a batch of coloured vertices (world or screen
//! space) assembled on the CPU each frame, streamed into that frame's host-visible vertex
//! buffer, and drawn without depth testing by `overlay.vert`/`overlay.frag`. Owns the overlay
//! pipeline and the per-frame buffers; what the vertices show is the overlays' own business.

use super::layout::{overlay_attributes, OverlayPush, OverlayVertex};
use super::pass::DEPTH_FORMAT;
use crate::gpu::{Buffer, Context, GpuError, GraphicsPipeline, GraphicsPipelineDesc, PerFrame};
use ash::vk;
use glam::Mat4;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// One frame's vertices on the GPU.
struct OverlayFrame {
    /// `None` until the first vertices are uploaded, where the batch starts without room.
    buffer: Option<Buffer>,
    count: u32,
}

/// Vertices of one primitive topology drawn over the pass: assembled in
/// [`OverlayBatch::vertices`], uploaded into frame `f`'s buffer by [`OverlayBatch::upload`]
/// (which grows it as needed), drawn by [`OverlayBatch::draw`].
pub struct OverlayBatch {
    ctx: Arc<Context>,
    /// What frame `f`'s buffer is called: `"{buffers}, frame {f}"`.
    buffers: String,
    pipeline: GraphicsPipeline,
    frames: PerFrame<OverlayFrame>,
    staging: Vec<OverlayVertex>,
}

impl OverlayBatch {
    /// A batch whose pipeline is named `name` and whose per-frame buffers `buffers`, drawing
    /// `topology` into `color_format` passes of `samples` samples per pixel, with room for
    /// `capacity` vertices in each of `in_flight` frames from the start.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        buffers: &str,
        color_format: vk::Format,
        samples: vk::SampleCountFlags,
        topology: vk::PrimitiveTopology,
        in_flight: usize,
        capacity: usize,
    ) -> Result<Self, GpuError> {
        let pipeline = GraphicsPipeline::new(
            ctx,
            &GraphicsPipelineDesc {
                name,
                vertex: crate::shaders::OVERLAY_VERT,
                fragment: crate::shaders::OVERLAY_FRAG,
                stride: std::mem::size_of::<OverlayVertex>() as u32,
                attributes: &overlay_attributes(),
                bindings: &[],
                fragment_bindings: &[],
                blend: false,
                specialization: &[],
                fragment_specialization: &[],
                push_bytes: std::mem::size_of::<OverlayPush>() as u32,
                instance_input: None,
                color_format,
                depth_format: DEPTH_FORMAT,
                samples,
                topology,
                depth_test: false,
                cull_back: false,
            },
        )?;
        let frames = PerFrame::new(in_flight, |f| {
            let buffer = match capacity {
                0 => None,
                _ => Some(Self::buffer(ctx, buffers, f, capacity)?),
            };
            Ok::<_, GpuError>(OverlayFrame { buffer, count: 0 })
        })?;
        Ok(Self {
            ctx: ctx.clone(),
            buffers: buffers.into(),
            pipeline,
            frames,
            staging: Vec::with_capacity(capacity),
        })
    }

    fn buffer(
        ctx: &Arc<Context>,
        name: &str,
        f: usize,
        vertices: usize,
    ) -> Result<Buffer, GpuError> {
        Buffer::new(
            ctx,
            &format!("{name}, frame {f}"),
            (vertices * std::mem::size_of::<OverlayVertex>()) as u64,
            vk::BufferUsageFlags::VERTEX_BUFFER,
            MemoryLocation::CpuToGpu,
        )
    }

    /// The next frame's vertices, emptied, to be filled before [`OverlayBatch::upload`].
    pub fn vertices(&mut self) -> &mut Vec<OverlayVertex> {
        self.staging.clear();
        &mut self.staging
    }

    /// Copies the assembled vertices into frame `f`'s buffer, which the GPU must be done with,
    /// making a larger one first if they do not fit.
    pub fn upload(&mut self, f: usize) -> Result<(), GpuError> {
        let bytes = (self.staging.len() * std::mem::size_of::<OverlayVertex>()) as u64;
        let frame = &mut self.frames[f];
        if frame.buffer.as_ref().is_none_or(|b| b.size < bytes) {
            frame.buffer = Some(Self::buffer(
                &self.ctx,
                &self.buffers,
                f,
                self.staging.len(),
            )?);
        }
        frame
            .buffer
            .as_mut()
            .expect("just made")
            .write(&self.staging)?;
        frame.count = self.staging.len() as u32;
        Ok(())
    }

    /// Records frame `f`'s vertices, transformed by `view_proj`, into a begun pass.
    pub fn draw(&self, cmd: vk::CommandBuffer, f: usize, view_proj: Mat4) {
        let frame = &self.frames[f];
        let Some(buffer) = frame.buffer.as_ref().filter(|_| frame.count > 0) else {
            return;
        };
        let device = &self.ctx.device;
        let push = OverlayPush {
            view_proj: view_proj.to_cols_array(),
        };
        // SAFETY: `cmd` is recording inside a pass (the recording contract in `gpu`'s module
        // comment) whose formats the pipeline was made for; `push` is `overlay.vert`'s push
        // block, and the buffer holds `count` vertices written by `upload`.
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.pipeline.raw);
            device.cmd_push_constants(
                cmd,
                self.pipeline.layout,
                vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
                0,
                bytemuck::bytes_of(&push),
            );
            device.cmd_bind_vertex_buffers(cmd, 0, &[buffer.raw], &[0]);
            device.cmd_draw(cmd, frame.count, 1, 0, 0);
        }
    }
}

impl Drop for OverlayBatch {
    fn drop(&mut self) {
        // Frames that draw the overlay are submitted by their targets; see "GPU lifetimes" in
        // `crate::gpu`.
        // A lost device runs nothing more, so its error needs no handling here.
        let _ = self.ctx.wait_idle("waiting for frames before teardown");
    }
}
