//! Headless rendering: colour and depth targets, a readback buffer and a palette buffer per
//! frame in flight, so the CPU fills frame N+1's palette while the GPU still draws frame N.

use super::scene::{FrameView, SceneRenderer, COLOR_FORMAT, DEPTH_FORMAT};
use crate::gpu::{transition, Buffer, Context, DescriptorPool, FrameCommands, GpuError, Image};
use ash::vk;
use glam::Mat4;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// One frame in flight's resources.
pub struct Frame {
    color: Image,
    depth: Image,
    readback: Buffer,
    /// Written by the CPU for this frame only: the GPU may still read the other frame's copy.
    palette: Buffer,
    set: vk::DescriptorSet,
    /// True while a submitted frame's pixels have not been read back.
    pending: bool,
}

pub struct Offscreen {
    ctx: Arc<Context>,
    pub extent: vk::Extent2D,
    frames: Vec<Frame>,
    commands: FrameCommands,
    _descriptors: DescriptorPool,
}

impl Offscreen {
    pub fn new(
        ctx: &Arc<Context>,
        renderer: &SceneRenderer,
        extent: vk::Extent2D,
        in_flight: usize,
    ) -> Result<Self, GpuError> {
        let descriptors = DescriptorPool::new(ctx, in_flight as u32, 1)?;
        let mut frames = Vec::new();
        for f in 0..in_flight {
            let color = Image::new_2d(
                ctx,
                &format!("frame {f} colour"),
                extent,
                COLOR_FORMAT,
                vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
                vk::ImageAspectFlags::COLOR,
            )?;
            let depth = Image::new_2d(
                ctx,
                &format!("frame {f} depth"),
                extent,
                DEPTH_FORMAT,
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
                vk::ImageAspectFlags::DEPTH,
            )?;
            let bytes = extent.width as u64 * extent.height as u64 * 4;
            let readback = Buffer::new(
                ctx,
                &format!("frame {f} readback"),
                bytes,
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?;
            let palette_bytes = (renderer.palette.len.max(1) * std::mem::size_of::<Mat4>()) as u64;
            let palette = Buffer::new(
                ctx,
                &format!("frame {f} joint palette"),
                palette_bytes,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::CpuToGpu,
            )?;
            let set = descriptors.storage_set(renderer.pipeline.set_layout, &[&palette])?;
            frames.push(Frame {
                color,
                depth,
                readback,
                palette,
                set,
                pending: false,
            });
        }
        Ok(Self {
            ctx: ctx.clone(),
            extent,
            frames,
            commands: FrameCommands::new(ctx, in_flight as u32)?,
            _descriptors: descriptors,
        })
    }

    pub fn in_flight(&self) -> usize {
        self.frames.len()
    }

    /// Waits for slot `f` and returns the RGBA8 (sRGB) pixels of the frame it last drew, if any.
    pub fn take_pixels(&mut self, f: usize) -> Result<Option<Vec<u8>>, GpuError> {
        self.commands.wait(f)?;
        let frame = &mut self.frames[f];
        if !frame.pending {
            return Ok(None);
        }
        frame.pending = false;
        let len = self.extent.width as usize * self.extent.height as usize * 4;
        Ok(Some(frame.readback.read::<u8>(len)?))
    }

    /// Draws into slot `f` (whose pixels must have been taken) with `palette` and submits.
    pub fn draw(
        &mut self,
        f: usize,
        renderer: &SceneRenderer,
        palette: &[Mat4],
        view: &FrameView,
    ) -> Result<(), GpuError> {
        debug_assert!(!self.frames[f].pending);
        self.commands.wait(f)?;
        let frame = &mut self.frames[f];
        frame.palette.write(palette)?;
        let cmd = self.commands.begin(f)?;
        let device = &self.ctx.device;
        let color_aspect = vk::ImageAspectFlags::COLOR;
        let depth_aspect = vk::ImageAspectFlags::DEPTH;
        use vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};
        let depth_stages = S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS;
        let to_attachments = [
            transition(
                frame.color.raw,
                color_aspect,
                (L::UNDEFINED, S::COPY, A::TRANSFER_READ),
                (
                    L::COLOR_ATTACHMENT_OPTIMAL,
                    S::COLOR_ATTACHMENT_OUTPUT,
                    A::COLOR_ATTACHMENT_WRITE,
                ),
            ),
            transition(
                frame.depth.raw,
                depth_aspect,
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
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&to_attachments),
            )
        };
        renderer.record(cmd, &frame.color, &frame.depth, frame.set, view);
        let to_copy = [transition(
            frame.color.raw,
            color_aspect,
            (
                L::COLOR_ATTACHMENT_OPTIMAL,
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_WRITE,
            ),
            (L::TRANSFER_SRC_OPTIMAL, S::COPY, A::TRANSFER_READ),
        )];
        let region = [vk::BufferImageCopy::default()
            .image_subresource(
                vk::ImageSubresourceLayers::default()
                    .aspect_mask(color_aspect)
                    .layer_count(1),
            )
            .image_extent(vk::Extent3D {
                width: self.extent.width,
                height: self.extent.height,
                depth: 1,
            })];
        let to_host = [vk::MemoryBarrier2::default()
            .src_stage_mask(S::COPY)
            .src_access_mask(A::TRANSFER_WRITE)
            .dst_stage_mask(S::HOST)
            .dst_access_mask(A::HOST_READ)];
        unsafe {
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&to_copy),
            );
            device.cmd_copy_image_to_buffer(
                cmd,
                frame.color.raw,
                L::TRANSFER_SRC_OPTIMAL,
                frame.readback.raw,
                &region,
            );
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().memory_barriers(&to_host),
            );
        }
        self.commands.submit(f)?;
        frame.pending = true;
        Ok(())
    }
}
