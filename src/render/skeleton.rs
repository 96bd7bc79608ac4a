//! The skeleton overlay: bones as lines from each joint to its parent and a small cross at every
//! joint, drawn over the mesh (no depth test) and sized to the model; the selected joint and
//! its bone highlighted; and, when asked, the bind pose beside it: where each skin's inverse
//! bind matrices put its joints.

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
const BIND: [f32; 4] = [1.0, 0.3, 0.85, 1.0];

/// One model's joints and bones as lines, one batch per frame in flight.
pub struct SkeletonOverlay {
    lines: OverlayBatch,
    joints: Vec<bool>,
    /// Each skin joint's bind position (model space) and its nearest ancestor's in the same
    /// skin, if any.
    bind: Vec<(Vec3, Option<Vec3>)>,
}

/// Where each skin's inverse bind matrices put its joints, in the model space the skinned mesh
/// is drawn in (the mesh node's own transform is ignored, glTF §3.7.3.2), each with the bind
/// position of its nearest ancestor in the same skin.
fn bind_pose(model: &Model) -> Vec<(Vec3, Option<Vec3>)> {
    let mut out = Vec::new();
    for skin in &model.skins {
        let at: Vec<Vec3> = skin
            .inverse_bind
            .iter()
            .map(|m| Vec3::from(m.inverse().translation))
            .collect();
        for (j, &node) in skin.joints.iter().enumerate() {
            let mut up = model.skeleton.parents[node as usize];
            let parent = loop {
                if up == NO_PARENT {
                    break None;
                }
                if let Some(p) = skin.joints.iter().position(|&n| n == up) {
                    break Some(at[p]);
                }
                up = model.skeleton.parents[up as usize];
            };
            out.push((at[j], parent));
        }
    }
    out
}

impl SkeletonOverlay {
    /// An overlay of `model`'s joints drawn into `color_format` passes of `samples` samples per
    /// pixel.
    pub fn new(
        ctx: &Arc<Context>,
        model: &Model,
        color_format: vk::Format,
        samples: vk::SampleCountFlags,
        in_flight: usize,
    ) -> Result<Self, GpuError> {
        let joints = model.joint_flags();
        let bind = bind_pose(model);
        // Per joint: a bone (2 vertices) and a cross of three lines (6), twice with the bind
        // pose.
        let capacity = (joints.iter().filter(|&&j| j).count() + bind.len()).max(1) * 8;
        let lines = OverlayBatch::new(
            ctx,
            "skeleton overlay",
            "skeleton lines",
            color_format,
            samples,
            vk::PrimitiveTopology::LINE_LIST,
            in_flight,
            capacity,
        )?;
        Ok(Self {
            lines,
            joints,
            bind,
        })
    }

    /// Fills frame `f`'s lines from `pose`, and the bind pose's with `bind_pose`; `size` is the
    /// cross size in model units and `selected` the node drawn highlighted, with its bone.
    pub fn update(
        &mut self,
        f: usize,
        model: &Model,
        pose: &Pose,
        size: f32,
        selected: Option<u32>,
        bind_pose: bool,
    ) -> Result<(), GpuError> {
        let lines = self.lines.vertices();
        let worlds = pose.worlds();
        for (i, &is_joint) in self.joints.iter().enumerate() {
            if !is_joint {
                continue;
            }
            let at: Vec3 = worlds[i].translation.into();
            let (color, bone) = if selected == Some(i as u32) {
                (SELECTED, SELECTED)
            } else {
                (JOINT, BONE)
            };
            let parent = model.skeleton.parents[i];
            if parent != NO_PARENT && self.joints[parent as usize] {
                let from: Vec3 = worlds[parent as usize].translation.into();
                lines.push(OverlayVertex {
                    position: from.to_array(),
                    color: bone,
                });
                lines.push(OverlayVertex {
                    position: at.to_array(),
                    color: bone,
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
        if bind_pose {
            for &(at, parent) in &self.bind {
                let mut line = |a: Vec3, b: Vec3| {
                    lines.push(OverlayVertex {
                        position: a.to_array(),
                        color: BIND,
                    });
                    lines.push(OverlayVertex {
                        position: b.to_array(),
                        color: BIND,
                    });
                };
                if let Some(from) = parent {
                    line(from, at);
                }
                for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
                    line(at - axis * size * 0.5, at + axis * size * 0.5);
                }
            }
        }
        self.lines.upload(f)
    }

    /// Records frame `f`'s lines into a begun pass.
    pub fn draw(&self, cmd: vk::CommandBuffer, f: usize, view_proj: Mat4) {
        self.lines.draw(cmd, f, view_proj);
    }
}
