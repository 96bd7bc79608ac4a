//! Joint palettes on the GPU: what a joint's rows hold for each skinning method ([`JointForm`],
//! mirrored by `skinning.glsl`), where each skin's and rigid node's joints and each morphing
//! node's list of active targets sit, and one palette buffer per frame in flight, because frame
//! N+1's palettes are written (by the CPU, or by a palette bake's pass on the GPU) while the
//! GPU may still read frame N's.

use super::morph::MorphLayout;
use crate::anim::{palettes_may_scale, JointDualQuat, Pose, SkinningMethod};
use crate::gpu::{Binding, Buffer, Context, DescriptorPool, GpuError, PerFrame, TexelView};
use crate::model::Model;
use ash::vk;
use glam::{Mat4, Vec3, Vec4};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// One palette entry: three rows, the unit palettes are counted in (a linear-blending joint's
/// matrix, a morph list's rows, a dual-quaternion joint's half or whole; `skinning.glsl`).
pub type JointRows = [Vec4; 3];

/// The shaders' form of an affine matrix: its top three rows.
pub fn rows(m: &Mat4) -> JointRows {
    [m.row(0), m.row(1), m.row(2)]
}

/// Palette rows (texels) per entry, [`JointRows`]: a joint takes one or two entries
/// ([`JointForm::entries`]), a rigid node one, a morph list one per three targets.
pub const ROWS_PER_ENTRY: u32 = 3;

/// What a joint's rows hold, as the skinning shaders are specialised for it (their constant
/// `JOINT_FORM`; `skinning.glsl` says the rows' layout): one per skinning method, dual
/// quaternions in two forms so that a model whose palettes never scale pays for no linear part.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum JointForm {
    /// Linear blending: the matrix's top three rows ([`rows`]).
    Matrix,
    /// Dual quaternions of rigid joints: the real part, the dual part, a spare row.
    DualQuat,
    /// Dual quaternions after a linear part ([`JointDualQuat`]): the real part, the dual part,
    /// the linear part's three rows, a spare row.
    DualQuatLinear,
}

impl JointForm {
    /// The form `method` skins `model` with: dual quaternions without linear parts where no
    /// palette matrix of the model can scale ([`palettes_may_scale`]).
    pub fn of(method: SkinningMethod, model: &Model) -> Self {
        match method {
            SkinningMethod::Linear => JointForm::Matrix,
            SkinningMethod::DualQuaternion
                if palettes_may_scale(&model.skeleton, &model.skins, &model.clips) =>
            {
                JointForm::DualQuatLinear
            }
            SkinningMethod::DualQuaternion => JointForm::DualQuat,
        }
    }

    /// The skinning shaders' specialization constants 1 and 2: `JOINT_FORM` and
    /// `ROWS_PER_JOINT`.
    pub fn constants(self) -> [u32; 2] {
        let form = match self {
            JointForm::Matrix => 0,
            JointForm::DualQuat => 1,
            JointForm::DualQuatLinear => 2,
        };
        [form, rows_per_joint(self)]
    }

    /// Palette entries one joint takes.
    pub fn entries(self) -> usize {
        (rows_per_joint(self) / 3) as usize
    }

    /// Writes skinning matrix `m` in this form into `out` ([`JointForm::entries`] entries).
    pub fn write(self, m: &Mat4, out: &mut [JointRows]) {
        match self {
            JointForm::Matrix => out[0] = rows(m),
            JointForm::DualQuat => {
                let q = JointDualQuat::from_matrix(m);
                out[0] = [q.real, q.dual, Vec4::ZERO];
            }
            JointForm::DualQuatLinear => {
                let q = JointDualQuat::from_matrix(m);
                let l = q.linear.transpose();
                let row = |v: Vec3| v.extend(0.0);
                out[0] = [q.real, q.dual, row(l.x_axis)];
                out[1] = [row(l.y_axis), row(l.z_axis), Vec4::ZERO];
            }
        }
    }

    /// Where the joint [`JointForm::write`] wrote into `entries` puts point `p`.
    pub fn transform_point(self, entries: &[JointRows], p: Vec3) -> Vec3 {
        let dot3 = |r: Vec4| r.truncate().dot(p);
        let rigid = |real: Vec4, dual: Vec4, p: Vec3| {
            let (rv, dv) = (real.truncate(), dual.truncate());
            let translation = 2.0 * (real.w * dv - dual.w * rv + rv.cross(dv));
            glam::Quat::from_vec4(real) * p + translation
        };
        match self {
            JointForm::Matrix => {
                let c = p.extend(1.0);
                let r = &entries[0];
                Vec3::new(r[0].dot(c), r[1].dot(c), r[2].dot(c))
            }
            JointForm::DualQuat => rigid(entries[0][0], entries[0][1], p),
            JointForm::DualQuatLinear => {
                let linear = Vec3::new(
                    dot3(entries[0][2]),
                    dot3(entries[1][0]),
                    dot3(entries[1][1]),
                );
                rigid(entries[0][0], entries[0][1], linear)
            }
        }
    }
}

/// Palette rows one joint takes in `form`: `ROWS_PER_JOINT` of `skinning.glsl`, which
/// [`JointForm::constants`] sets.
pub const fn rows_per_joint(form: JointForm) -> u32 {
    match form {
        JointForm::Matrix | JointForm::DualQuat => 3,
        JointForm::DualQuatLinear => 6,
    }
}

/// Where each skin's and each rigid node's joints (in [`PaletteLayout::form`]), and each
/// morphing node's target list (`super::morph`), sit in the frame's palette, in entries.
pub struct PaletteLayout {
    /// What each joint's entries hold.
    pub form: JointForm,
    pub(super) skin_base: Vec<u32>,
    /// (node, entry) for mesh nodes drawn without a skin.
    pub(super) rigid: Vec<(usize, u32)>,
    /// (node, first entry of its list, its mesh's delta layout) for drawn nodes whose mesh has
    /// morph targets that move something.
    pub(super) morphs: Vec<(usize, u32, MorphLayout)>,
    pub len: usize,
}

impl PaletteLayout {
    pub(super) fn new(model: &Model, drawn: &[bool], form: JointForm) -> Self {
        let per_joint = form.entries() as u32;
        let mut len = 0u32;
        let skin_base = model
            .skins
            .iter()
            .map(|s| {
                let base = len;
                len += s.joints.len() as u32 * per_joint;
                base
            })
            .collect();
        let rigid = model
            .nodes
            .iter()
            .enumerate()
            .filter(|(i, n)| drawn[*i] && n.mesh.is_some() && n.skin.is_none())
            .map(|(i, _)| {
                len += per_joint;
                (i, len - per_joint)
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
            form,
            skin_base,
            rigid,
            morphs,
            len: len as usize,
        }
    }

    /// The first entry of every joint: each skin's joints, then each rigid node's.
    pub(super) fn joint_entries(&self) -> impl Iterator<Item = usize> + '_ {
        let skins_end = self
            .rigid
            .first()
            .map(|r| r.1)
            .or(self.morphs.first().map(|m| m.1))
            .unwrap_or(self.len as u32) as usize;
        (0..skins_end)
            .step_by(self.form.entries())
            .chain(self.rigid.iter().map(|r| r.1 as usize))
    }

    /// The first entry of node `node`'s list of active morph targets, if it has one.
    pub(super) fn morph_entry(&self, node: usize) -> Option<u32> {
        self.morphs
            .iter()
            .find(|(n, _, _)| *n == node)
            .map(|&(_, entry, _)| entry)
    }

    /// [`PaletteLayout::fill`] for a bake's sample: every morph list names every target, so
    /// that two samples' rows can be mixed row by row (`shaders/baked.glsl`), and the mix is
    /// a palette as [`PaletteLayout::fill`] lays one out.
    pub fn fill_baked(&self, pose: &Pose, out: &mut [JointRows]) {
        self.fill(pose, out);
        for &(node, entry, layout) in &self.morphs {
            let entries = &mut out[entry as usize..(entry + layout.list_entries()) as usize];
            layout.write_every(pose.weights(node), entries);
        }
    }

    /// Fills `out` (`len` entries) from an evaluated pose.
    pub fn fill(&self, pose: &Pose, out: &mut [JointRows]) {
        let per_joint = self.form.entries();
        for (skin, &base) in self.skin_base.iter().enumerate() {
            let p = pose.palette(skin);
            let joints = &mut out[base as usize..base as usize + p.len() * per_joint];
            for (slot, m) in joints.chunks_exact_mut(per_joint).zip(p) {
                self.form.write(m, slot);
            }
        }
        for &(node, entry) in &self.rigid {
            let slot = &mut out[entry as usize..entry as usize + per_joint];
            self.form.write(&Mat4::from(pose.worlds()[node]), slot);
        }
        for &(node, entry, layout) in &self.morphs {
            let entries = &mut out[entry as usize..(entry + layout.list_entries()) as usize];
            layout.write_list(pose.weights(node), entries);
        }
    }
}

/// Who fills a [`PaletteRing`]'s buffers each frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PaletteWriter {
    /// The CPU, from the staging copy ([`PaletteRing::upload`]): exact animation.
    Cpu,
    /// A pass on the GPU (`super::palette_mix`, a palette bake's): the buffers sit in device
    /// memory, writable as storage texels, and the staging copy holds one instance's palette,
    /// which is never uploaded.
    Gpu,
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
    /// Buffers for `instances` palettes of `entries` each, filled by `writer`; with `set`, each
    /// frame's descriptor set of that layout binds the palette (binding 0) and the morph
    /// deltas' view (binding 1).
    pub fn new(
        ctx: &Arc<Context>,
        entries: usize,
        instances: u32,
        in_flight: usize,
        set: Option<(vk::DescriptorSetLayout, vk::BufferView)>,
        writer: PaletteWriter,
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
        let (usage, location, staged) = match writer {
            PaletteWriter::Cpu => (
                // Copied from only by `read_back_palettes`.
                vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::CpuToGpu,
                len,
            ),
            PaletteWriter::Gpu => (
                vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER
                    | vk::BufferUsageFlags::STORAGE_TEXEL_BUFFER
                    // Copied from only by `read_back_palettes`.
                    | vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::GpuOnly,
                entries.max(1),
            ),
        };
        let frames = PerFrame::new(in_flight, |f| {
            let buffer = Buffer::new(
                ctx,
                &format!("joint palette, frame {f}"),
                (len * std::mem::size_of::<JointRows>()) as u64,
                usage,
                location,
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
            staging: vec![rows(&Mat4::IDENTITY); staged],
        })
    }

    /// The descriptor set that binds frame `f`'s buffer, if there are sets.
    pub fn set(&self, f: usize) -> Option<vk::DescriptorSet> {
        self.frames[f].set
    }

    /// The texel view of frame `f`'s buffer (a storage texel view too, when the GPU writes
    /// it).
    pub fn view(&self, f: usize) -> vk::BufferView {
        self.frames[f].view.raw
    }

    /// Frame `f`'s buffer.
    pub fn buffer(&self, f: usize) -> &Buffer {
        &self.frames[f].buffer
    }

    /// How many frames have their own palettes.
    pub fn in_flight(&self) -> usize {
        self.frames.in_flight()
    }

    /// The bytes every frame's palette buffer takes on the device, together.
    pub fn bytes(&self) -> u64 {
        (0..self.in_flight())
            .map(|f| self.frames[f].buffer.size)
            .sum()
    }

    /// Where the next frame's palettes are assembled before [`PaletteRing::upload`] (where the
    /// GPU writes them, one instance's palette, which the CPU never poses).
    pub fn staging_mut(&mut self) -> &mut [JointRows] {
        &mut self.staging
    }

    /// The palettes as last assembled.
    pub fn staging(&self) -> &[JointRows] {
        &self.staging
    }

    /// Copies the assembled palettes into frame `f`'s buffer, which the GPU must be done with
    /// (a ring the CPU writes: [`PaletteWriter::Cpu`]).
    pub fn upload(&mut self, f: usize) -> Result<(), GpuError> {
        self.frames[f].buffer.write(&self.staging)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{EulerRot, Quat};

    #[test]
    fn each_form_places_points_as_its_matrix_does() {
        let rotation = Quat::from_euler(EulerRot::XYZ, 0.4, -2.1, 1.3);
        let rigid = Mat4::from_rotation_translation(rotation, Vec3::new(1.0, -2.0, 0.5));
        let scaled = rigid * Mat4::from_scale(Vec3::new(2.0, 0.5, -1.5));
        let p = Vec3::new(0.3, 0.8, -0.6);
        for (form, m) in [
            (JointForm::Matrix, scaled),
            (JointForm::DualQuat, rigid),
            (JointForm::DualQuatLinear, scaled),
        ] {
            assert_eq!(rows_per_joint(form) as usize, 3 * form.entries());
            let mut entries = vec![[Vec4::splat(f32::NAN); 3]; form.entries()];
            form.write(&m, &mut entries);
            let got = form.transform_point(&entries, p);
            assert!(
                got.abs_diff_eq(m.transform_point3(p), 1e-5),
                "{form:?}: {got}"
            );
        }
    }
}
