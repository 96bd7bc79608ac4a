//! The skeleton overlay: bones as lines from each joint to its parent and a small cross at every
//! joint, drawn over the mesh (no depth test) and sized to the model.

use super::layout::OverlayVertex;
use super::overlay::OverlayBatch;
use crate::anim::{Pose, NO_PARENT};
use crate::gpu::{Context, GpuError};
use crate::model::Model;
use ash::vk;
use glam::{Mat4, Vec3};
use std::sync::Arc;

const BONE: [f32; 4] = [0.2, 0.85, 1.0, 1.0];
const JOINT: [f32; 4] = [1.0, 1.0, 1.0, 1.0];
const SELECTED: [f32; 4] = [1.0, 0.85, 0.1, 1.0];

/// One model's joints and bones as lines, one batch per frame in flight.
pub struct SkeletonOverlay {
    lines: OverlayBatch,
    joints: Vec<bool>,
}

impl SkeletonOverlay {
    /// An overlay of `model`'s joints drawn into `color_format` passes.
    pub fn new(
        ctx: &Arc<Context>,
        model: &Model,
        color_format: vk::Format,
        in_flight: usize,
    ) -> Result<Self, GpuError> {
        let joints = model.joint_flags();
        // Per joint: a bone (2 vertices) and a cross of three lines (6).
        let capacity = joints.iter().filter(|&&j| j).count().max(1) * 8;
        let lines = OverlayBatch::new(
            ctx,
            "skeleton overlay",
            "skeleton lines",
            color_format,
            vk::PrimitiveTopology::LINE_LIST,
            in_flight,
            capacity,
        )?;
        Ok(Self { lines, joints })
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
        let lines = self.lines.vertices();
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
                lines.push(OverlayVertex {
                    position: from.to_array(),
                    color: BONE,
                });
                lines.push(OverlayVertex {
                    position: at.to_array(),
                    color: BONE,
                });
            }
            let half = size * if selected == Some(i as u32) { 1.0 } else { 0.5 };
            for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
                lines.push(OverlayVertex {
                    position: (at - axis * half).to_array(),
                    color,
                });
                lines.push(OverlayVertex {
                    position: (at + axis * half).to_array(),
                    color,
                });
            }
        }
        self.lines.upload(f)
    }

    /// Records frame `f`'s lines into a begun pass.
    pub fn draw(&self, cmd: vk::CommandBuffer, f: usize, view_proj: Mat4) {
        self.lines.draw(cmd, f, view_proj);
    }
}
