//! The skeleton overlay: bones as lines from each joint to its parent and a small cross at every
//! joint, drawn over the mesh (no depth test) and sized to the model.

use super::overlay::{draw_overlay, overlay_pipeline, OverlayVertex};
use crate::anim::{Pose, NO_PARENT};
use crate::gpu::{Buffer, Context, GpuError, GraphicsPipeline};
use crate::model::Model;
use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

const BONE: [f32; 4] = [0.2, 0.85, 1.0, 1.0];
const JOINT: [f32; 4] = [1.0, 1.0, 1.0, 1.0];
const SELECTED: [f32; 4] = [1.0, 0.85, 0.1, 1.0];

/// Line buffers per frame in flight, for one model's joints.
pub struct SkeletonOverlay {
    ctx: Arc<Context>,
    pipeline: GraphicsPipeline,
    buffers: Vec<Buffer>,
    counts: Vec<u32>,
    joints: Vec<bool>,
    staging: Vec<OverlayVertex>,
}

impl SkeletonOverlay {
    pub fn new(
        ctx: &Arc<Context>,
        model: &Model,
        color_format: vk::Format,
        in_flight: usize,
    ) -> Result<Self, GpuError> {
        let pipeline = overlay_pipeline(
            ctx,
            "skeleton overlay",
            color_format,
            vk::PrimitiveTopology::LINE_LIST,
        )?;
        let joints = model.joint_flags();
        // Per joint: a bone (2 vertices) and a cross of three lines (6).
        let capacity = joints.iter().filter(|&&j| j).count().max(1) * 8;
        let buffers = (0..in_flight)
            .map(|f| {
                Buffer::new(
                    ctx,
                    &format!("skeleton lines, frame {f}"),
                    (capacity * std::mem::size_of::<OverlayVertex>()) as u64,
                    vk::BufferUsageFlags::VERTEX_BUFFER,
                    MemoryLocation::CpuToGpu,
                )
            })
            .collect::<Result<_, _>>()?;
        Ok(Self {
            ctx: ctx.clone(),
            pipeline,
            buffers,
            counts: vec![0; in_flight],
            joints,
            staging: Vec::with_capacity(capacity),
        })
    }

    /// Fills frame `f`'s lines from `pose`; `size` is the cross size in model units and
    /// `selected` the node drawn highlighted.
    pub fn update(
        &mut self,
        f: usize,
        model: &Model,
        pose: &Pose,
        size: f32,
        selected: Option<u32>,
    ) -> Result<(), GpuError> {
        self.staging.clear();
        let worlds = pose.worlds();
        for (i, &is_joint) in self.joints.iter().enumerate() {
            if !is_joint {
                continue;
            }
            let at: Vec3 = worlds[i].translation.into();
            let color = if selected == Some(i as u32) {
                SELECTED
            } else {
                JOINT
            };
            let parent = model.skeleton.parents[i];
            if parent != NO_PARENT && self.joints[parent as usize] {
                let from: Vec3 = worlds[parent as usize].translation.into();
                self.staging.push(OverlayVertex {
                    position: from.to_array(),
                    color: BONE,
                });
                self.staging.push(OverlayVertex {
                    position: at.to_array(),
                    color: BONE,
                });
            }
            let half = size * if selected == Some(i as u32) { 1.0 } else { 0.5 };
            for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
                self.staging.push(OverlayVertex {
                    position: (at - axis * half).to_array(),
                    color,
                });
                self.staging.push(OverlayVertex {
                    position: (at + axis * half).to_array(),
                    color,
                });
            }
        }
        self.buffers[f].write(&self.staging)?;
        self.counts[f] = self.staging.len() as u32;
        Ok(())
    }

    /// Records frame `f`'s lines into a begun pass.
    pub fn draw(&self, cmd: vk::CommandBuffer, f: usize, view_proj: Mat4) {
        draw_overlay(
            &self.ctx,
            cmd,
            &self.pipeline,
            &self.buffers[f],
            self.counts[f],
            view_proj,
        );
    }
}
