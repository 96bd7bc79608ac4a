//! Baked animation on the GPU: every clip of a model (and its rest pose) sampled once at load,
//! at the times [`BakeTimes`] gives, into one texel buffer that the shaders play from
//! (`shaders/baked.glsl`: mixed into each frame's palettes by `super::palette_mix`, or, baked
//! vertices, read by the vertex shader in their place), so that a crowd is animated with no
//! CPU work per instance or per frame. A bake holds either each sample's palette, laid out as
//! [`PaletteLayout`] lays out a frame's ([`palette_bake`]), or each sample's morphed and
//! skinned vertices ([`vertex_bake`]: the explicit system).
//!
//! Owns the bake's layout, written here and in `baked.glsl`'s header comment (texel 0: clips,
//! texels per sample, texels per vertex; texel 1 + c: clip c's first texel, samples, duration,
//! samples per second; then the samples), its size cap, and its buffer and descriptor set.
//! Samples the clips through [`crate::anim`]; records no commands.

use super::geometry::first_vertices;
use super::palette::{JointForm, JointRows, PaletteLayout, ROWS_PER_ENTRY};
use super::Animation;
use crate::anim::{morph_vertices, skin_directions, skin_vertices, BakeTimes, Influences, Pose};
use crate::gpu::{Binding, Buffer, Context, DescriptorPool, GpuError, TexelView};
use crate::model::{Model, Primitive};
use ash::vk;
use glam::{Mat4, Vec3, Vec4};
use rayon::prelude::*;
use std::sync::Arc;

/// The most a bake may take: 256 MiB, 2^24 texels, which is also as far as the float indices
/// of its header stay exact.
pub const BAKE_CAP_BYTES: u64 = 1 << 28;

/// Bytes per texel of a bake.
const TEXEL_BYTES: u64 = 16;

/// What `baked.glsl` calls clip `clip` of a model with `clips` clips: its index, or `clips`
/// for the rest pose.
pub fn clip_code(clip: Option<usize>, clips: usize) -> u32 {
    clip.unwrap_or(clips) as u32
}

/// The sample times of every clip of `model` at `fps` per second, then the rest pose's (one
/// sample).
pub fn bake_times(model: &Model, fps: u32) -> Vec<BakeTimes> {
    model
        .clips
        .iter()
        .map(|c| c.duration())
        .chain([0.0])
        .map(|d| BakeTimes::new(d, fps as f32))
        .collect()
}

/// Texels per vertex of a vertex bake of `model`: position and normal, and the tangent where
/// a primitive has tangents.
pub fn texels_per_vertex(model: &Model) -> u32 {
    let tangents = model
        .meshes
        .iter()
        .flat_map(|m| &m.primitives)
        .any(|p| p.tangents.is_some());
    2 + tangents as u32
}

/// Texels of one sample of `model` baked by `animation` with joints in `form` (0 for
/// [`Animation::Exact`]).
fn texels_per_sample(model: &Model, animation: Animation, form: JointForm) -> u64 {
    match animation {
        Animation::Exact => 0,
        Animation::Baked { .. } => {
            let layout = PaletteLayout::new(model, &model.drawn_nodes(), form);
            ROWS_PER_ENTRY as u64 * layout.len.max(1) as u64
        }
        Animation::VertexBaked { .. } => {
            let vertices: u64 = model
                .meshes
                .iter()
                .flat_map(|m| &m.primitives)
                .map(|p| p.vertex_count() as u64)
                .sum();
            vertices * texels_per_vertex(model) as u64
        }
    }
}

/// The bytes a bake of `model` by `animation` takes with joints in `form` (0 for
/// [`Animation::Exact`]), header included: what [`Bake::new`] would allocate.
pub fn bake_bytes(model: &Model, animation: Animation, form: JointForm) -> u64 {
    let Some(fps) = animation.fps() else {
        return 0;
    };
    let times = bake_times(model, fps);
    let samples: u64 = times.iter().map(|t| t.samples as u64).sum();
    TEXEL_BYTES * (1 + times.len() as u64 + samples * texels_per_sample(model, animation, form))
}

/// The header of a bake whose samples take `per_sample` texels each (and `per_vertex` per
/// vertex), followed by room for the samples; returns it and each clip's first texel.
fn header(times: &[BakeTimes], per_sample: u64, per_vertex: u32) -> (Vec<Vec4>, Vec<u64>) {
    let clips = times.len() - 1;
    let mut first = 1 + times.len() as u64;
    let mut out = vec![Vec4::new(
        clips as f32,
        per_sample as f32,
        per_vertex as f32,
        0.0,
    )];
    let mut firsts = Vec::with_capacity(times.len());
    for t in times {
        out.push(Vec4::new(first as f32, t.samples as f32, t.duration, t.fps));
        firsts.push(first);
        first += t.samples as u64 * per_sample;
    }
    out.resize(first as usize, Vec4::ZERO);
    (out, firsts)
}

/// Runs `write` for every sample of every clip of `model` (the rest pose last) on all cores,
/// with a pose evaluated at the sample's time and the sample's `per_sample` texels in `texels`
/// (laid out by [`header`]).
fn for_each_sample(
    model: &Model,
    times: &[BakeTimes],
    firsts: &[u64],
    per_sample: u64,
    texels: &mut [Vec4],
    write: impl Fn(&Pose, &mut [Vec4]) + Sync,
) {
    let clips = model.clips.len();
    let body = &mut texels[firsts[0] as usize..];
    // (clip, sample) of each slice of `body`, in order.
    let samples: Vec<(Option<usize>, u32)> = times
        .iter()
        .enumerate()
        .flat_map(|(c, t)| (0..t.samples).map(move |k| ((c < clips).then_some(c), k)))
        .collect();
    body.par_chunks_mut(per_sample.max(1) as usize)
        .zip(samples.par_iter())
        .for_each_init(
            || Pose::new(&model.skeleton, &model.skins, &model.clips),
            |pose, (out, &(clip, k))| {
                let t = times[clip.unwrap_or(clips)].time(k);
                pose.evaluate(&model.skeleton, &model.skins, &model.clips, clip, t);
                write(pose, out);
            },
        );
}

/// A palette bake of `model` at `fps` samples per second: each sample the palette of
/// `layout` ([`PaletteLayout::fill_baked`]), after the header.
pub fn palette_bake(model: &Model, layout: &PaletteLayout, fps: u32) -> Vec<Vec4> {
    let times = bake_times(model, fps);
    let per_sample = ROWS_PER_ENTRY as u64 * layout.len.max(1) as u64;
    let (mut texels, firsts) = header(&times, per_sample, 0);
    for_each_sample(
        model,
        &times,
        &firsts,
        per_sample,
        &mut texels,
        |pose, out| {
            let entries: &mut [JointRows] = bytemuck::cast_slice_mut(out);
            layout.fill_baked(pose, &mut entries[..layout.len]);
        },
    );
    keep_quaternion_signs(&mut texels, &times, &firsts, per_sample, layout);
    texels
}

/// Turns each dual-quaternion joint of every sample to the sign nearer its value in the sample
/// before, clip by clip: a quaternion and its negation are one rotation, but two samples mixed
/// row by row (`mix_palettes.comp`) pass through the nearer pair only. Nothing to do for
/// matrices.
fn keep_quaternion_signs(
    texels: &mut [Vec4],
    times: &[BakeTimes],
    firsts: &[u64],
    per_sample: u64,
    layout: &PaletteLayout,
) {
    if layout.form == JointForm::Matrix {
        return;
    }
    // Each joint's real part, then its dual part, lead its first entry.
    let joints: Vec<usize> = layout
        .joint_entries()
        .map(|e| e * ROWS_PER_ENTRY as usize)
        .collect();
    for (t, &first) in times.iter().zip(firsts) {
        for k in 1..t.samples as u64 {
            let before = (first + (k - 1) * per_sample) as usize;
            let at = (first + k * per_sample) as usize;
            for &j in &joints {
                if texels[before + j].dot(texels[at + j]) < 0.0 {
                    texels[at + j] = -texels[at + j];
                    texels[at + j + 1] = -texels[at + j + 1];
                }
            }
        }
    }
}

/// A vertex bake of `model` at `fps` samples per second: each sample every vertex of the
/// model's packed vertex buffer (`super::geometry`) morphed and skinned (or placed by its
/// node) as the skinning shaders do it, [`texels_per_vertex`] texels each: position, normal
/// and tangent (w 0); vertices no drawn node uses stay 0. One line naming the mesh when a mesh
/// is drawn by more than one node, since each vertex has one place in a sample.
pub fn vertex_bake(model: &Model, fps: u32) -> Result<Vec<Vec4>, String> {
    let drawn = model.drawn_nodes();
    let mut drawn_by = vec![None; model.meshes.len()];
    for (i, node) in model.nodes.iter().enumerate() {
        let (Some(mesh), true) = (node.mesh, drawn[i]) else {
            continue;
        };
        if drawn_by[mesh as usize].replace(i).is_some() {
            let name = model.meshes[mesh as usize]
                .name
                .as_deref()
                .unwrap_or("(unnamed)");
            return Err(format!(
                "{}: mesh {mesh} ({name}) is drawn by more than one node, and a vertex bake \
                 holds each vertex once; use --animation baked",
                model.name
            ));
        }
    }
    let times = bake_times(model, fps);
    let per_vertex = texels_per_vertex(model);
    let origins = first_vertices(model);
    let per_sample = texels_per_sample(model, Animation::VertexBaked { fps }, JointForm::Matrix);
    let (mut texels, firsts) = header(&times, per_sample, per_vertex);
    for_each_sample(
        model,
        &times,
        &firsts,
        per_sample,
        &mut texels,
        |pose, out| {
            for (mesh, node) in drawn_by.iter().enumerate() {
                let Some(node) = *node else { continue };
                let n = &model.nodes[node];
                let world = [Mat4::from(pose.worlds()[node])];
                let palette = match n.skin {
                    Some(skin) => pose.palette(skin as usize),
                    None => &world[..],
                };
                for (prim, &origin) in model.meshes[mesh].primitives.iter().zip(&origins[mesh]) {
                    let at = origin as usize * per_vertex as usize;
                    let out = &mut out[at..at + prim.vertex_count() * per_vertex as usize];
                    skin_primitive(prim, palette, pose.weights(node), per_vertex, out);
                }
            }
        },
    );
    Ok(texels)
}

/// One primitive's vertices morphed by `weights`, then skinned by `palette` (a rigid node's
/// is its world matrix alone), into `out`, `per_vertex` texels each.
fn skin_primitive(
    prim: &Primitive,
    palette: &[Mat4],
    weights: &[f32],
    per_vertex: u32,
    out: &mut [Vec4],
) {
    let n = prim.vertex_count();
    let morph = |base: &[Vec3], stream: fn(&crate::model::MorphTarget) -> Option<&[Vec3]>| {
        let mut out = vec![Vec3::ZERO; n];
        let targets = prim
            .morph_targets
            .iter()
            .zip(weights)
            .filter_map(|(t, &w)| Some((w, stream(t)?)));
        morph_vertices(base, targets, &mut out);
        out
    };
    let positions = morph(&prim.positions, |t| t.positions.as_deref());
    let normals = morph(&prim.normals, |t| t.normals.as_deref());
    let tangents: Vec<Vec3> = prim.tangents.as_ref().map_or_else(
        || vec![Vec3::X; n],
        |t| t.iter().map(|t| t.truncate()).collect(),
    );
    let tangents = morph(&tangents, |t| t.tangents.as_deref());
    // The shaders' vertices without influences are placed whole by palette entry 0.
    let (whole_joints, whole_weights) = (vec![[0u16; 4]; n], vec![[1.0, 0.0, 0.0, 0.0]; n]);
    let sets = match prim.influence_views() {
        sets if sets.is_empty() => vec![Influences {
            joints: &whole_joints,
            weights: &whole_weights,
        }],
        sets => sets,
    };
    let (mut skinned, mut skinned_normals, mut skinned_tangents) = (
        vec![Vec3::ZERO; n],
        vec![Vec3::ZERO; n],
        vec![Vec3::ZERO; n],
    );
    skin_vertices(
        palette,
        &sets,
        &positions,
        &normals,
        &mut skinned,
        &mut skinned_normals,
    );
    skin_directions(palette, &sets, &tangents, &mut skinned_tangents);
    for (v, texels) in out.chunks_exact_mut(per_vertex as usize).enumerate() {
        texels[0] = skinned[v].extend(0.0);
        texels[1] = skinned_normals[v].extend(0.0);
        if per_vertex > 2 {
            texels[2] = skinned_tangents[v].extend(0.0);
        }
    }
}

/// A model's bake on the GPU, and (for a vertex bake) the descriptor set that binds it in
/// place of a frame's palettes.
pub struct Bake {
    _pool: DescriptorPool,
    view: TexelView,
    _buffer: Buffer,
    /// With a set layout: the bake (binding 0) beside the model's morph deltas (binding 1).
    set: Option<vk::DescriptorSet>,
    /// What it takes on the device.
    pub bytes: u64,
}

impl Bake {
    /// Bakes `model` as `animation` says (`None` for [`Animation::Exact`]) and uploads it;
    /// with `set`, a descriptor set of that layout binds it beside the morph deltas' view. One
    /// line naming the model, the size and the cap when it would take more than
    /// [`BAKE_CAP_BYTES`] or than the device's texel buffers hold.
    pub fn new(
        ctx: &Arc<Context>,
        model: &Model,
        layout: &PaletteLayout,
        animation: Animation,
        set: Option<(vk::DescriptorSetLayout, vk::BufferView)>,
    ) -> Result<Option<Self>, GpuError> {
        let Some(fps) = animation.fps() else {
            return Ok(None);
        };
        let bytes = bake_bytes(model, animation, layout.form);
        let device = ctx.limits.max_texel_buffer_elements as u64 * TEXEL_BYTES;
        let cap = BAKE_CAP_BYTES.min(device);
        if bytes > cap {
            let mib = |b: u64| b as f64 / (1 << 20) as f64;
            return Err(GpuError::Unsupported(format!(
                "{}: --animation {animation} would take {:.1} MiB, more than the bake's cap of \
                 {:.0} MiB{}; bake fewer samples per second{}",
                model.name,
                mib(bytes),
                mib(cap),
                if cap < BAKE_CAP_BYTES {
                    " (what this device's texel buffers hold)"
                } else {
                    ""
                },
                match animation {
                    Animation::VertexBaked { .. } => " or bake palettes (--animation baked)",
                    _ => "",
                }
            )));
        }
        let texels = match animation {
            Animation::Baked { .. } => palette_bake(model, layout, fps),
            _ => vertex_bake(model, fps).map_err(GpuError::Unsupported)?,
        };
        debug_assert_eq!(texels.len() as u64 * TEXEL_BYTES, bytes);
        let buffer = Buffer::upload(
            ctx,
            &format!("{} bake ({animation})", model.name),
            vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER,
            &texels,
        )?;
        let view = TexelView::new(ctx, &buffer, vk::Format::R32G32B32A32_SFLOAT)?;
        let pool = DescriptorPool::new(ctx, 1, 2)?;
        let set = match set {
            Some((set_layout, deltas)) => Some(pool.set(
                set_layout,
                &[Binding::Texels(view.raw), Binding::Texels(deltas)],
            )?),
            None => None,
        };
        Ok(Some(Self {
            _pool: pool,
            view,
            _buffer: buffer,
            set,
            bytes,
        }))
    }

    /// The texel view of the bake.
    pub fn view(&self) -> vk::BufferView {
        self.view.raw
    }

    /// The set binding the bake and the morph deltas, if made with a layout.
    pub fn set(&self) -> Option<vk::DescriptorSet> {
        self.set
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fox() -> Model {
        crate::import::load(std::path::Path::new("assets/Fox.glb")).unwrap()
    }

    #[test]
    fn the_header_lists_every_clip_then_the_rest_pose() {
        let model = fox();
        let layout = PaletteLayout::new(&model, &model.drawn_nodes(), JointForm::Matrix);
        let texels = palette_bake(&model, &layout, 30);
        assert_eq!(
            texels.len() as u64 * TEXEL_BYTES,
            bake_bytes(&model, Animation::Baked { fps: 30 }, JointForm::Matrix)
        );
        let clips = model.clips.len();
        let per_sample = 3 * layout.len;
        assert_eq!(
            texels[0],
            Vec4::new(clips as f32, per_sample as f32, 0.0, 0.0)
        );
        let mut first = 2 + clips;
        for (c, t) in bake_times(&model, 30).iter().enumerate() {
            let entry = texels[1 + c];
            assert_eq!(entry.x as usize, first, "clip {c}");
            assert_eq!(
                (entry.y as u32, entry.z, entry.w),
                (t.samples, t.duration, 30.0)
            );
            first += t.samples as usize * per_sample;
        }
        assert_eq!(first, texels.len());
        assert_eq!(texels[1 + clips].y, 1.0, "the rest pose: one sample");
    }

    /// Each sample is the palette of an exact evaluation at its time, the last at the clip's
    /// end itself.
    #[test]
    fn palette_samples_are_exact_poses_at_their_times() {
        let model = fox();
        let layout = PaletteLayout::new(&model, &model.drawn_nodes(), JointForm::Matrix);
        let texels = palette_bake(&model, &layout, 15);
        let times = bake_times(&model, 15);
        let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
        let mut expected = vec![[Vec4::ZERO; 3]; layout.len];
        for (c, t) in times.iter().enumerate().take(model.clips.len()) {
            for k in [0, 1, t.samples / 2, t.samples - 1] {
                pose.evaluate(
                    &model.skeleton,
                    &model.skins,
                    &model.clips,
                    Some(c),
                    t.time(k),
                );
                layout.fill_baked(&pose, &mut expected);
                let first = texels[1 + c].x as usize + k as usize * 3 * layout.len;
                let stored: &[JointRows] =
                    bytemuck::cast_slice(&texels[first..first + 3 * layout.len]);
                assert_eq!(stored, &expected[..], "clip {c} sample {k}");
            }
            assert_eq!(t.time(t.samples - 1), model.clips[c].duration());
        }
    }

    /// A dual-quaternion bake holds each sample's exact joints, each with the sign nearer the
    /// sample before in its clip, so that the mix of two neighbours is the shorter one.
    #[test]
    fn dual_quaternion_samples_keep_to_one_side() {
        let model = fox();
        let layout = PaletteLayout::new(&model, &model.drawn_nodes(), JointForm::DualQuat);
        let texels = palette_bake(&model, &layout, 15);
        assert_eq!(
            texels.len() as u64 * TEXEL_BYTES,
            bake_bytes(&model, Animation::Baked { fps: 15 }, JointForm::DualQuat)
        );
        let times = bake_times(&model, 15);
        let per_sample = 3 * layout.len;
        let joints: Vec<usize> = layout.joint_entries().map(|e| 3 * e).collect();
        assert_eq!(joints.len(), model.skins[0].joints.len());
        let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
        let mut exact = vec![[Vec4::ZERO; 3]; layout.len];
        let mut flipped = 0;
        for (c, t) in times.iter().enumerate().take(model.clips.len()) {
            let first = texels[1 + c].x as usize;
            for k in 0..t.samples as usize {
                let at = first + k * per_sample;
                pose.evaluate(
                    &model.skeleton,
                    &model.skins,
                    &model.clips,
                    Some(c),
                    t.time(k as u32),
                );
                layout.fill_baked(&pose, &mut exact);
                let exact: &[Vec4] = bytemuck::cast_slice(&exact);
                for &j in &joints {
                    let sign = if texels[at + j] == exact[j] {
                        1.0
                    } else {
                        -1.0
                    };
                    flipped += (sign < 0.0) as usize;
                    assert_eq!(texels[at + j], sign * exact[j], "clip {c} sample {k}");
                    assert_eq!(
                        texels[at + j + 1],
                        sign * exact[j + 1],
                        "clip {c} sample {k}"
                    );
                    if k > 0 {
                        let before = texels[at - per_sample + j];
                        assert!(before.dot(texels[at + j]) >= 0.0, "clip {c} sample {k}");
                    }
                }
            }
        }
        assert!(
            flipped > 0,
            "Fox's clips turn some joint's quaternion through w = 0"
        );
    }

    /// A vertex bake's sample holds what the CPU reference evaluation gives at its time.
    #[test]
    fn vertex_samples_are_the_reference_positions() {
        let model = fox();
        let texels = vertex_bake(&model, 10).unwrap();
        let per_vertex = texels_per_vertex(&model) as usize;
        let times = bake_times(&model, 10);
        let origins = first_vertices(&model);
        let c = 1;
        let t = &times[c];
        for k in [0, t.samples - 1] {
            let pose = crate::evaluate::cpu_pose(&model, Some(c), t.time(k));
            let first = texels[1 + c].x as usize + k as usize * texels[0].y as usize;
            for m in &pose.meshes {
                let node = model.nodes.iter().find(|n| n.source == m.node).unwrap();
                let origin = origins[node.mesh.unwrap() as usize][m.primitive] as usize;
                for (v, p) in m.positions.iter().enumerate() {
                    let stored = texels[first + (origin + v) * per_vertex].truncate();
                    assert!(
                        stored.abs_diff_eq(Vec3::from(*p), 1e-5),
                        "sample {k} vertex {v}: {stored} {p:?}"
                    );
                }
            }
        }
    }
}
