//! Crowd culling: which instances of a crowd the camera can see, from each instance's
//! joint-derived box this frame (`crate::anim::posed_bounds`), and the per-frame list of the
//! visible ones that instanced draws read (`mesh_push.glsl`'s `instance_index()`: draw
//! instance k is the list's k-th entry, read as a per-instance vertex attribute). Owns the
//! frustum test and the lists' buffers; records no commands.

use crate::anim::Aabb;
use crate::gpu::{Buffer, Context, GpuError, PerFrame, TexelView};
use ash::vk;
use glam::{Mat4, Vec4};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// True when `b` (in the space `clip_from_box` starts from) lies wholly outside the view
/// volume of Vulkan's clip space (x and y in [-w, w], depth in [0, w]): all eight corners
/// beyond one of its planes. Each plane is linear in homogeneous coordinates, so a box whose
/// corners are all beyond it is too, whatever side of the eye its corners lie on. A box that
/// only straddles two planes outside a corner of the view is kept: never a visible one culled.
pub fn outside_view(clip_from_box: &Mat4, b: &Aabb) -> bool {
    if b.is_empty() {
        return true;
    }
    let corners = b.corners().map(|c| *clip_from_box * c.extend(1.0));
    let beyond = |side: fn(Vec4) -> bool| corners.iter().all(|&c| side(c));
    beyond(|c| c.x < -c.w)
        || beyond(|c| c.x > c.w)
        || beyond(|c| c.y < -c.w)
        || beyond(|c| c.y > c.w)
        || beyond(|c| c.z < 0.0)
        || beyond(|c| c.z > c.w)
}

/// The instances each frame draws, in increasing order, one buffer of `u32` per frame in
/// flight (a vertex buffer read once per drawn instance, and seen as texels by the compute
/// path, which skins only these), and the same list on the CPU for the draws that name
/// instances one by one.
pub struct InstanceList {
    frames: PerFrame<(Buffer, TexelView)>,
    lists: Vec<Vec<u32>>,
}

impl InstanceList {
    /// Lists for `instances` instances, every frame's holding them all.
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        instances: u32,
        in_flight: usize,
    ) -> Result<Self, GpuError> {
        let all: Vec<u32> = (0..instances.max(1)).collect();
        let frames = PerFrame::new(in_flight, |f| {
            let mut buffer = Buffer::new(
                ctx,
                &format!("{name} drawn instances, frame {f}"),
                std::mem::size_of_val(&all[..]) as u64,
                vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER,
                MemoryLocation::CpuToGpu,
            )?;
            buffer.write(&all)?;
            let view = TexelView::new(ctx, &buffer, vk::Format::R32_UINT)?;
            Ok::<_, GpuError>((buffer, view))
        })?;
        Ok(Self {
            frames,
            lists: vec![all; in_flight],
        })
    }

    /// Makes frame `f` draw the instances `keep` says yes to (the GPU must be done with frame
    /// `f`); returns how many.
    pub fn set(&mut self, f: usize, keep: impl Fn(u32) -> bool) -> Result<u32, GpuError> {
        let capacity = (self.frames[f].0.size / 4) as u32;
        let list = &mut self.lists[f];
        list.clear();
        list.extend((0..capacity).filter(|&i| keep(i)));
        self.frames[f].0.write(list)?;
        Ok(list.len() as u32)
    }

    /// How many instances the lists choose from.
    pub fn instances(&self) -> u32 {
        (self.frames[0].0.size / 4) as u32
    }

    /// The instances frame `f` draws.
    pub fn list(&self, f: usize) -> &[u32] {
        &self.lists[f]
    }

    /// Frame `f`'s list as the vertex buffer the draws bind.
    pub fn buffer(&self, f: usize) -> vk::Buffer {
        self.frames[f].0.raw
    }

    /// Frame `f`'s list as `R32_UINT` texels.
    pub fn view(&self, f: usize) -> vk::BufferView {
        self.frames[f].1.raw
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn boxes_outside_the_view_are_culled_and_others_kept() {
        let camera =
            glam::camera::rh::view::look_at_mat4(Vec3::new(0.0, 0.0, 10.0), Vec3::ZERO, Vec3::Y);
        let projection = glam::camera::rh::proj::vulkan::perspective(1.0, 1.0, 0.1, 100.0);
        let clip = projection * camera;
        let unit = |at: Vec3| Aabb::new(at - 0.5, at + 0.5);
        assert!(!outside_view(&clip, &unit(Vec3::ZERO)));
        // Far to the side, behind the eye, beyond the far plane.
        assert!(outside_view(&clip, &unit(Vec3::new(50.0, 0.0, 0.0))));
        assert!(outside_view(&clip, &unit(Vec3::new(0.0, 0.0, 20.0))));
        assert!(outside_view(&clip, &unit(Vec3::new(0.0, 0.0, -200.0))));
        // Straddling the left edge of the view, and around the eye itself.
        let edge = 10.0 * (0.5f32).tan();
        assert!(!outside_view(&clip, &unit(Vec3::new(-edge, 0.0, 0.0))));
        assert!(!outside_view(
            &clip,
            &Aabb::new(Vec3::splat(-20.0), Vec3::splat(20.0))
        ));
        assert!(outside_view(&clip, &Aabb::EMPTY));
    }
}
