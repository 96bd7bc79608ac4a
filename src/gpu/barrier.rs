//! Pipeline barriers (synchronization2): image layout transitions, and global memory
//! dependencies between one stage's writes and another's reads.

use super::{Context, Image};
use ash::vk;

/// One side of a dependency: the stages and, in them, the memory accesses.
pub type StageAccess = (vk::PipelineStageFlags2, vk::AccessFlags2);

/// One side of a layout transition: the layout, and the stages and accesses around it.
pub type LayoutAccess = (vk::ImageLayout, vk::PipelineStageFlags2, vk::AccessFlags2);

/// A layout transition of a whole image, for `cmd_pipeline_barrier2`.
pub fn transition(
    image: vk::Image,
    aspect: vk::ImageAspectFlags,
    from: LayoutAccess,
    to: LayoutAccess,
) -> vk::ImageMemoryBarrier2<'static> {
    transition_range(image, Image::range(aspect), from, to)
}

/// A layout transition of `range` of an image (some of its mip levels), for
/// `cmd_pipeline_barrier2`.
pub fn transition_range(
    image: vk::Image,
    range: vk::ImageSubresourceRange,
    from: LayoutAccess,
    to: LayoutAccess,
) -> vk::ImageMemoryBarrier2<'static> {
    vk::ImageMemoryBarrier2::default()
        .image(image)
        .subresource_range(range)
        .old_layout(from.0)
        .src_stage_mask(from.1)
        .src_access_mask(from.2)
        .new_layout(to.0)
        .dst_stage_mask(to.1)
        .dst_access_mask(to.2)
}

/// Records `barriers` (layout transitions, from [`transition`] or [`transition_range`]) into
/// `cmd`, outside a pass. Each barrier's old layout must be the one its image is in when the
/// barrier runs, or UNDEFINED.
pub fn image_barriers(ctx: &Context, cmd: vk::CommandBuffer, barriers: &[vk::ImageMemoryBarrier2]) {
    let dependency = vk::DependencyInfo::default().image_memory_barriers(barriers);
    // SAFETY: `cmd` is recording, outside a render pass instance (the recording contract in
    // `gpu`'s module comment), and the caller names each image's current layout as its old
    // one (vkCmdPipelineBarrier2: oldLayout must match the layout at that point, or be
    // UNDEFINED).
    unsafe { ctx.device.cmd_pipeline_barrier2(cmd, &dependency) };
}

/// Records into `cmd`, outside a pass, a memory dependency over every resource: the accesses of
/// `to` wait for, and see, those of `from`.
pub fn memory_barrier(ctx: &Context, cmd: vk::CommandBuffer, from: StageAccess, to: StageAccess) {
    let barrier = [vk::MemoryBarrier2::default()
        .src_stage_mask(from.0)
        .src_access_mask(from.1)
        .dst_stage_mask(to.0)
        .dst_access_mask(to.1)];
    let dependency = vk::DependencyInfo::default().memory_barriers(&barrier);
    // SAFETY: `cmd` is recording, outside a render pass instance (the recording contract in
    // `gpu`'s module comment), where a barrier may name any stages.
    unsafe { ctx.device.cmd_pipeline_barrier2(cmd, &dependency) };
}
