//! Joint palettes on the GPU: where each skin's and rigid node's matrices sit, and one
//! palette buffer per frame in flight, because the CPU writes frame N+1's matrices while the GPU
//! may still read frame N's.

use super::scene::SceneRenderer;
use crate::anim::Pose;
use crate::gpu::{Buffer, Context, DescriptorPool, GpuError};
use crate::model::Model;
use ash::vk;
use glam::{Mat4, Vec4};

/// A joint's skinning matrix as the shaders read it: the top three rows of the affine matrix
/// (`skinning.glsl`).
pub type JointRows = [Vec4; 3];

/// The shaders' form of an affine matrix.
pub fn rows(m: &Mat4) -> JointRows {
    [m.row(0), m.row(1), m.row(2)]
}
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Where each skin's and each rigid node's matrices sit in the frame's palette.
pub struct PaletteLayout {
    pub(super) skin_base: Vec<u32>,
    /// (node, entry) for mesh nodes drawn without a skin.
    pub(super) rigid: Vec<(usize, u32)>,
    pub len: usize,
}

impl PaletteLayout {
    pub(super) fn new(model: &Model, drawn: &[bool]) -> Self {
        let mut len = 0u32;
        let skin_base = model
            .skins
            .iter()
            .map(|s| {
                let base = len;
                len += s.joints.len() as u32;
                base
            })
            .collect();
        let rigid = model
            .nodes
            .iter()
            .enumerate()
            .filter(|(i, n)| drawn[*i] && n.mesh.is_some() && n.skin.is_none())
            .map(|(i, _)| {
                len += 1;
                (i, len - 1)
            })
            .collect();
        Self {
            skin_base,
            rigid,
            len: len as usize,
        }
    }

    /// Fills `out` (`len` entries) from an evaluated pose.
    pub fn fill(&self, pose: &Pose, out: &mut [JointRows]) {
        for (skin, &base) in self.skin_base.iter().enumerate() {
            let p = pose.palette(skin);
            for (slot, m) in out[base as usize..base as usize + p.len()]
                .iter_mut()
                .zip(p)
            {
                *slot = rows(m);
            }
        }
        for &(node, entry) in &self.rigid {
            out[entry as usize] = rows(&Mat4::from(pose.worlds()[node]));
        }
    }
}

/// A model's palette buffers, one per frame in flight, each bound to its own descriptor set.
pub struct PaletteRing {
    buffers: Vec<Buffer>,
    sets: Vec<vk::DescriptorSet>,
    staging: Vec<JointRows>,
    _pool: DescriptorPool,
}

impl PaletteRing {
    pub fn new(
        ctx: &Arc<Context>,
        renderer: &SceneRenderer,
        in_flight: usize,
    ) -> Result<Self, GpuError> {
        let pool = DescriptorPool::new(ctx, in_flight as u32, 1)?;
        let len = renderer.palette.len.max(1);
        let mut buffers = Vec::new();
        let mut sets = Vec::new();
        for f in 0..in_flight {
            let buffer = Buffer::new(
                ctx,
                &format!("joint palette, frame {f}"),
                (len * std::mem::size_of::<JointRows>()) as u64,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::CpuToGpu,
            )?;
            sets.push(pool.storage_set(renderer.pipeline.set_layout, &[&buffer])?);
            buffers.push(buffer);
        }
        Ok(Self {
            buffers,
            sets,
            staging: vec![rows(&Mat4::IDENTITY); len],
            _pool: pool,
        })
    }

    /// Writes `pose`'s palettes into frame `f`'s buffer (which the GPU must be done with) and
    /// returns the set that binds it.
    /// The descriptor set that binds frame `f`'s buffer.
    pub fn set(&self, f: usize) -> vk::DescriptorSet {
        self.sets[f]
    }

    pub fn update(
        &mut self,
        f: usize,
        renderer: &SceneRenderer,
        pose: &Pose,
    ) -> Result<vk::DescriptorSet, GpuError> {
        renderer.palette.fill(pose, &mut self.staging);
        self.buffers[f].write(&self.staging)?;
        Ok(self.sets[f])
    }
}
