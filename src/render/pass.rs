//! The pass every target draws in: a colour and a depth attachment moved into their layouts,
//! cleared, and rendered to with dynamic rendering; a multisampled colour attachment is
//! resolved into the target's image as the pass ends. Owns no GPU objects; targets (offscreen
//! images, swapchain images) belong to their callers.

use crate::gpu::{image_barriers, transition, Context, Image};
use ash::vk;

/// The depth format of every pass.
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// A colour target for [`begin_pass`]: its image and view, and the stage and access of its
/// last use (what the transition into an attachment waits for; its contents are not kept).
pub struct ColorTarget {
    pub image: vk::Image,
    pub view: vk::ImageView,
    pub last_use: (vk::PipelineStageFlags2, vk::AccessFlags2),
    /// The multisampled image and view drawn into instead, averaged into `image` as the pass
    /// ends (its samples are not kept); `None` draws into `image` itself. The depth attachment
    /// has the same sample count.
    pub multisampled: Option<(vk::Image, vk::ImageView)>,
}

/// Moves `color` and `depth` into attachment layouts and begins dynamic rendering into them,
/// cleared to `clear` and far depth.
pub fn begin_pass(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    color: &ColorTarget,
    depth: &Image,
    extent: vk::Extent2D,
    clear: [f32; 4],
) {
    use vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};
    let depth_stages = S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS;
    let mut to_attachments = vec![
        transition(
            color.image,
            vk::ImageAspectFlags::COLOR,
            (L::UNDEFINED, color.last_use.0, color.last_use.1),
            (
                L::COLOR_ATTACHMENT_OPTIMAL,
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_WRITE,
            ),
        ),
        transition(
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
    let attachment = vk::RenderingAttachmentInfo::default()
        .image_layout(L::COLOR_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .clear_value(vk::ClearValue {
            color: vk::ClearColorValue { float32: clear },
        });
    let attachment = match color.multisampled {
        None => attachment
            .image_view(color.view)
            .store_op(vk::AttachmentStoreOp::STORE),
        Some((image, view)) => {
            // Only ever an attachment: its last use was the previous pass's drawing.
            to_attachments.push(transition(
                image,
                vk::ImageAspectFlags::COLOR,
                (
                    L::UNDEFINED,
                    S::COLOR_ATTACHMENT_OUTPUT,
                    A::COLOR_ATTACHMENT_WRITE,
                ),
                (
                    L::COLOR_ATTACHMENT_OPTIMAL,
                    S::COLOR_ATTACHMENT_OUTPUT,
                    A::COLOR_ATTACHMENT_WRITE,
                ),
            ));
            attachment
                .image_view(view)
                .store_op(vk::AttachmentStoreOp::DONT_CARE)
                .resolve_mode(vk::ResolveModeFlags::AVERAGE)
                .resolve_image_view(color.view)
                .resolve_image_layout(L::COLOR_ATTACHMENT_OPTIMAL)
        }
    };
    let color_attachment = [attachment];
    let depth = depth.view;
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
    image_barriers(ctx, cmd, &to_attachments);
    // SAFETY: `cmd` is recording outside a pass (the recording contract in `gpu`'s module
    // comment); the barriers left every image in the layout its attachment names, the views
    // are of images with attachment usage and at least `extent` in size, a multisampled colour
    // attachment resolves into a single-sample image of its format (AVERAGE suits every colour
    // format), and pipelines drawn in the pass are made for these formats and sample count.
    unsafe { ctx.device.cmd_begin_rendering(cmd, &rendering) };
}

/// Ends the pass [`begin_pass`] began.
pub fn end_pass(ctx: &Context, cmd: vk::CommandBuffer) {
    // SAFETY: callers pair it with `begin_pass` on the same recording `cmd`.
    unsafe { ctx.device.cmd_end_rendering(cmd) };
}
