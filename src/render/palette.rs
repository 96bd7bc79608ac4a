//! Joint palettes on the GPU: where each skin's and rigid node's matrices and each morphing
//! node's list of active targets sit, and one palette buffer per frame in flight, because the CPU writes frame N+1's matrices while the GPU
//! may still read frame N's.

use super::morph::MorphLayout;
use crate::anim::Pose;
use crate::gpu::{Binding, Buffer, Context, DescriptorPool, GpuError, PerFrame, TexelView};
use crate::model::Model;
use ash::vk;
use glam::{Mat4, Vec4};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// A joint's skinning matrix as the shaders read it: the top three rows of the affine matrix
/// (`skinning.glsl`).
pub type JointRows = [Vec4; 3];

/// The shaders' form of an affine matrix.
pub fn rows(m: &Mat4) -> JointRows {
    [m.row(0), m.row(1), m.row(2)]
}

/// Palette rows (texels) per entry: per joint, rigid node or row triple of a morph list.
pub const ROWS_PER_JOINT: u32 = 3;

/// Where each skin's and each rigid node's matrices, and each morphing node's target list
/// (`super::morph`), sit in the frame's palette.
pub struct PaletteLayout {
    pub(super) skin_base: Vec<u32>,
    /// (node, entry) for mesh nodes drawn without a skin.
    pub(super) rigid: Vec<(usize, u32)>,
    /// (node, first entry of its list, its mesh's delta layout) for drawn nodes whose mesh has
    /// morph targets that move something.
    pub(super) morphs: Vec<(usize, u32, MorphLayout)>,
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
        let morphs = model
            .nodes
            .iter()
            .enumerate()
            .filter(|(i, _)| drawn[*i])
            .filter_map(|(i, n)| {
                let mesh = &model.meshes[n.mesh? as usize];
                Some((i, MorphLayout::of(&mesh.primitives)?))
            })
            .map(|(i, layout)| {
                let entry = len;
                len += layout.list_entries();
                (i, entry, layout)
            })
            .collect();
        Self {
            skin_base,
            rigid,
            morphs,
            len: len as usize,
        }
    }

    /// The first entry of node `node`'s list of active morph targets, if it has one.
    pub(super) fn morph_entry(&self, node: usize) -> Option<u32> {
        self.morphs
            .iter()
            .find(|(n, _, _)| *n == node)
            .map(|&(_, entry, _)| entry)
    }

    /// [`PaletteLayout::fill`] for a bake's sample: every morph list names every target, so
    /// that two samples' rows can be mixed row by row (`shaders/baked.glsl`).
    pub fn fill_baked(&self, pose: &Pose, out: &mut [JointRows]) {
        self.fill(pose, out);
        for &(node, entry, layout) in &self.morphs {
            let entries = &mut out[entry as usize..(entry + layout.list_entries()) as usize];
            layout.write_every(pose.weights(node), entries);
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
        for &(node, entry, layout) in &self.morphs {
            let entries = &mut out[entry as usize..(entry + layout.list_entries()) as usize];
            layout.write_list(pose.weights(node), entries);
        }
    }
}

/// The palettes of every instance of a model (instance i's at entries `i × layout.len`), one
/// buffer per frame in flight, each seen as a uniform texel buffer (one RGBA32F texel per row)
/// and, with a set layout, bound to its own descriptor set beside the model's morph deltas. The shaders read rows through the
/// texture units, which serve loads whose address differs per vertex better than storage
/// buffer loads do on CPU devices (see docs/PERFORMANCE.md).
pub struct PaletteRing {
    _pool: DescriptorPool,
    frames: PerFrame<PaletteFrame>,
    staging: Vec<JointRows>,
}

/// One frame's palettes, their texel view, and the set that binds it (with a set layout).
struct PaletteFrame {
    buffer: Buffer,
    view: TexelView,
    set: Option<vk::DescriptorSet>,
}

impl PaletteRing {
    /// Buffers for `instances` palettes of `entries` each; with `set`, each frame's descriptor
    /// set of that layout binds the palette (binding 0) and the morph deltas' view (binding 1).
    pub fn new(
        ctx: &Arc<Context>,
        entries: usize,
        instances: u32,
        in_flight: usize,
        set: Option<(vk::DescriptorSetLayout, vk::BufferView)>,
    ) -> Result<Self, GpuError> {
        let len = entries.max(1) * instances.max(1) as usize;
        let texels = 3 * len as u64;
        if texels > ctx.limits.max_texel_buffer_elements as u64 {
            return Err(GpuError::Unsupported(format!(
                "{instances} instances need {texels} palette rows, more than this device's \
                 texel buffers hold ({}); use fewer instances",
                ctx.limits.max_texel_buffer_elements
            )));
        }
        let pool = DescriptorPool::new(ctx, in_flight as u32, 2)?;
        let frames = PerFrame::new(in_flight, |f| {
            let buffer = Buffer::new(
                ctx,
                &format!("joint palette, frame {f}"),
                (len * std::mem::size_of::<JointRows>()) as u64,
                vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER,
                MemoryLocation::CpuToGpu,
            )?;
            let view = TexelView::new(ctx, &buffer, vk::Format::R32G32B32A32_SFLOAT)?;
            let set = match set {
                Some((layout, deltas)) => Some(pool.set(
                    layout,
                    &[Binding::Texels(view.raw), Binding::Texels(deltas)],
                )?),
                None => None,
            };
            Ok::<_, GpuError>(PaletteFrame { buffer, view, set })
        })?;
        Ok(Self {
            _pool: pool,
            frames,
            staging: vec![rows(&Mat4::IDENTITY); len],
        })
    }

    /// The descriptor set that binds frame `f`'s buffer, if there are sets.
    pub fn set(&self, f: usize) -> Option<vk::DescriptorSet> {
        self.frames[f].set
    }

    /// The texel view of frame `f`'s buffer.
    pub fn view(&self, f: usize) -> vk::BufferView {
        self.frames[f].view.raw
    }

    /// How many frames have their own palettes.
    pub fn in_flight(&self) -> usize {
        self.frames.in_flight()
    }

    /// Where the next frame's palettes are assembled before [`PaletteRing::upload`].
    pub fn staging_mut(&mut self) -> &mut [JointRows] {
        &mut self.staging
    }

    /// The palettes as last assembled.
    pub fn staging(&self) -> &[JointRows] {
        &self.staging
    }

    /// Copies the assembled palettes into frame `f`'s buffer, which the GPU must be done with.
    pub fn upload(&mut self, f: usize) -> Result<(), GpuError> {
        self.frames[f].buffer.write(&self.staging)
    }
}
