//! Headless rendering: a colour and depth target and a readback buffer per frame in flight, so
//! one frame is drawn while the previous one is read back and encoded. Multisampled targets
//! draw into a multisampled colour and depth image and resolve into the colour image read back;
//! which sample counts a device offers for them is decided here.

use super::pass::{begin_pass, end_pass, ColorTarget, DEPTH_FORMAT};
use crate::gpu::{
    image_barriers, memory_barrier, transition, Buffer, Context, FrameCommands, GpuError, Image,
    PerFrame,
};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// The colour format offscreen frames are drawn and written in.
pub const OFFSCREEN_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;

/// The sample counts (1, 2, 4, …) `ctx`'s device can draw offscreen frames with: those its
/// framebuffers and both the colour ([`OFFSCREEN_FORMAT`]) and depth ([`DEPTH_FORMAT`]) formats
/// support as attachments.
pub fn sample_counts(ctx: &Context) -> Vec<u32> {
    let format_samples = |format, usage| {
        // SAFETY: `ctx.physical` was enumerated from `ctx.instance`; the query only reads.
        unsafe {
            ctx.instance.get_physical_device_image_format_properties(
                ctx.physical,
                format,
                vk::ImageType::TYPE_2D,
                vk::ImageTiling::OPTIMAL,
                usage,
                vk::ImageCreateFlags::empty(),
            )
        }
        .map_or(vk::SampleCountFlags::TYPE_1, |p| p.sample_counts)
    };
    let supported = ctx.limits.framebuffer_color_sample_counts
        & ctx.limits.framebuffer_depth_sample_counts
        & format_samples(OFFSCREEN_FORMAT, MULTISAMPLED_COLOR_USAGE)
        & format_samples(DEPTH_FORMAT, MULTISAMPLED_DEPTH_USAGE);
    (0..7)
        .map(|bit| 1u32 << bit)
        .filter(|&n| n == 1 || supported.contains(vk::SampleCountFlags::from_raw(n)))
        .collect()
}

/// The sample count captures use unless told otherwise: 4 where `ctx`'s device offers it (a
/// good edge for its cost), else the most it offers.
pub fn default_samples(ctx: &Context) -> u32 {
    let counts = sample_counts(ctx);
    if counts.contains(&4) {
        4
    } else {
        counts.last().copied().unwrap_or(1)
    }
}

const MULTISAMPLED_COLOR_USAGE: vk::ImageUsageFlags = vk::ImageUsageFlags::from_raw(
    vk::ImageUsageFlags::COLOR_ATTACHMENT.as_raw()
        | vk::ImageUsageFlags::TRANSIENT_ATTACHMENT.as_raw(),
);
const MULTISAMPLED_DEPTH_USAGE: vk::ImageUsageFlags = vk::ImageUsageFlags::from_raw(
    vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT.as_raw()
        | vk::ImageUsageFlags::TRANSIENT_ATTACHMENT.as_raw(),
);

struct Target {
    /// The image read back (the resolve target when multisampled).
    color: Image,
    /// The multisampled image drawn into, when there is one.
    multisampled: Option<Image>,
    depth: Image,
    readback: Buffer,
    /// True while a submitted frame's pixels have not been read back.
    pending: bool,
}

/// Frames drawn offscreen, `in_flight` at a time, each into its own target.
pub struct Offscreen {
    ctx: Arc<Context>,
    pub extent: vk::Extent2D,
    /// Samples per pixel its frames are drawn with.
    pub samples: vk::SampleCountFlags,
    commands: FrameCommands,
    targets: PerFrame<Target>,
}

impl Offscreen {
    /// Targets of `extent` for `in_flight` frames drawn with `samples` samples per pixel (one of
    /// [`sample_counts`]).
    pub fn new(
        ctx: &Arc<Context>,
        extent: vk::Extent2D,
        in_flight: usize,
        samples: u32,
    ) -> Result<Self, GpuError> {
        if !sample_counts(ctx).contains(&samples) {
            return Err(GpuError::Unsupported(format!(
                "{} cannot draw {samples} samples per pixel (it offers {})",
                ctx.info.name,
                sample_list(ctx)
            )));
        }
        let samples = vk::SampleCountFlags::from_raw(samples);
        let multi = samples != vk::SampleCountFlags::TYPE_1;
        let targets = PerFrame::new(in_flight, |f| {
            let color = Image::new_2d(
                ctx,
                &format!("frame {f} colour"),
                extent,
                OFFSCREEN_FORMAT,
                vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
                vk::ImageAspectFlags::COLOR,
            )?;
            let multisampled = multi
                .then(|| {
                    Image::new_multisampled(
                        ctx,
                        &format!("frame {f} colour samples"),
                        extent,
                        OFFSCREEN_FORMAT,
                        samples,
                        MULTISAMPLED_COLOR_USAGE,
                        vk::ImageAspectFlags::COLOR,
                    )
                })
                .transpose()?;
            let depth = Image::new_multisampled(
                ctx,
                &format!("frame {f} depth"),
                extent,
                DEPTH_FORMAT,
                samples,
                if multi {
                    MULTISAMPLED_DEPTH_USAGE
                } else {
                    vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT
                },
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
            Ok::<_, GpuError>(Target {
                color,
                multisampled,
                depth,
                readback,
                pending: false,
            })
        })?;
        Ok(Self {
            ctx: ctx.clone(),
            extent,
            samples,
            targets,
            commands: FrameCommands::new(ctx, in_flight as u32)?,
        })
    }

    /// How many frames can be in flight.
    pub fn in_flight(&self) -> usize {
        self.targets.in_flight()
    }

    /// Waits until slot `f`'s last frame has finished on the GPU.
    pub fn wait(&self, f: usize) -> Result<(), GpuError> {
        self.commands.wait(f)
    }

    /// Waits for slot `f` and returns the RGBA8 (sRGB) pixels of the frame it last drew, if any.
    /// Afterwards the slot, and whatever its frame read, is free for the next frame.
    pub fn take_pixels(&mut self, f: usize) -> Result<Option<Vec<u8>>, GpuError> {
        self.commands.wait(f)?;
        let target = &mut self.targets[f];
        if !target.pending {
            return Ok(None);
        }
        target.pending = false;
        let len = self.extent.width as usize * self.extent.height as usize * 4;
        Ok(Some(target.readback.read::<u8>(len)?))
    }

    /// Draws a frame into slot `f` (whose pixels must have been taken): lets `before_pass`
    /// record what precedes the pass, clears to `clear`, lets `draw` record its draws inside the
    /// pass, then, when `read_back`, copies the image for [`Offscreen::take_pixels`].
    pub fn draw(
        &mut self,
        f: usize,
        clear: [f32; 4],
        read_back: bool,
        before_pass: impl FnOnce(vk::CommandBuffer),
        draw: impl FnOnce(vk::CommandBuffer, vk::Extent2D),
    ) -> Result<(), GpuError> {
        debug_assert!(!self.targets[f].pending);
        self.commands.wait(f)?;
        let target = &mut self.targets[f];
        let cmd = self.commands.begin(f)?;
        before_pass(cmd);
        let color_aspect = vk::ImageAspectFlags::COLOR;
        use vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};
        let color = ColorTarget {
            image: target.color.raw,
            view: target.color.view,
            // Read by the copy, or only written when the last frame was not read back.
            last_use: (
                S::COPY | S::COLOR_ATTACHMENT_OUTPUT,
                A::TRANSFER_READ | A::COLOR_ATTACHMENT_WRITE,
            ),
            multisampled: target.multisampled.as_ref().map(|m| (m.raw, m.view)),
        };
        begin_pass(&self.ctx, cmd, &color, &target.depth, self.extent, clear);
        draw(cmd, self.extent);
        end_pass(&self.ctx, cmd);
        if !read_back {
            self.commands.submit(f)?;
            return Ok(());
        }
        let to_copy = [transition(
            target.color.raw,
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
        let device = &self.ctx.device;
        image_barriers(&self.ctx, cmd, &to_copy);
        // SAFETY: `cmd` is recording outside the pass, which has ended; the barrier left the
        // colour image in TRANSFER_SRC_OPTIMAL, the layout the copy names, and the readback
        // buffer (TRANSFER_DST usage) holds width × height × 4 bytes, the image's RGBA8 size.
        unsafe {
            device.cmd_copy_image_to_buffer(
                cmd,
                target.color.raw,
                L::TRANSFER_SRC_OPTIMAL,
                target.readback.raw,
                &region,
            );
        }
        memory_barrier(
            &self.ctx,
            cmd,
            (S::COPY, A::TRANSFER_WRITE),
            (S::HOST, A::HOST_READ),
        );
        self.commands.submit(f)?;
        target.pending = true;
        Ok(())
    }
}

/// The sample counts of [`sample_counts`], as "1, 2, 4".
pub fn sample_list(ctx: &Context) -> String {
    sample_counts(ctx)
        .iter()
        .map(u32::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

impl Drop for Offscreen {
    fn drop(&mut self) {
        // Frames in flight still write the targets; see "GPU lifetimes" in `crate::gpu`.
        let _ = self.commands.wait_all();
    }
}
