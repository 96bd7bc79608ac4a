//! What baking costs in accuracy: a model played from a bake, evaluated on the CPU as the
//! shaders evaluate it (`shaders/baked.glsl`: palettes mixed row by row before skinning, or
//! skinned vertices mixed), and the largest distance between those positions and the exact
//! evaluation's ([`crate::evaluate`]) over every clip.
//!
//! Owns the CPU model of baked playback and the error search; the bake's sample times are
//! [`crate::anim::BakeTimes`]', its memory [`crate::render::bake_bytes`]. Knows nothing of
//! Vulkan.
#![warn(missing_docs)]

use crate::anim::{BakeTimes, Pose, SkinningMethod};
use crate::evaluate::{cpu_pose, cpu_positions, Placement};
use crate::model::Model;
use crate::render::Animation;
use glam::{Mat4, Vec3};
use rayon::prelude::*;

/// Sub-intervals each interval between two samples is searched at (besides the clip's key
/// times inside it, where piecewise-linear motion bends and its error peaks).
const STEPS: u32 = 8;

/// World-space positions of every primitive of `model` (as [`crate::evaluate::cpu_pose`]
/// orders its meshes) played from a bake by `animation` at `time` seconds of `clip`: exact
/// sampling for [`Animation::Exact`]; the two samples' palettes, morph weights and rigid
/// nodes' matrices mixed, then morphed and skinned, for [`Animation::Baked`]; the two
/// samples' skinned positions mixed for [`Animation::VertexBaked`].
pub fn baked_positions(
    model: &Model,
    animation: Animation,
    clip: Option<usize>,
    time: f32,
) -> Vec<Vec<Vec3>> {
    let exact = |t| positions(&cpu_pose(model, clip, t));
    let Some(fps) = animation.fps() else {
        return exact(time);
    };
    let times = BakeTimes::new(clip.map_or(0.0, |c| model.clips[c].duration()), fps as f32);
    let at = times.locate(time);
    let (ta, tb) = (times.time(at.a), times.time(at.b));
    match animation {
        Animation::VertexBaked { .. } => mix_positions(&exact(ta), &exact(tb), at.fraction),
        _ => {
            let pose = |t| {
                let mut p = Pose::new(&model.skeleton, &model.skins, &model.clips);
                p.evaluate(&model.skeleton, &model.skins, &model.clips, clip, t);
                p
            };
            mixed_pose_positions(model, &pose(ta), &pose(tb), at.fraction)
        }
    }
}

/// Each mesh's positions of a pose report, in its order.
fn positions(report: &crate::evaluate::PoseReport) -> Vec<Vec<Vec3>> {
    report
        .meshes
        .iter()
        .map(|m| m.positions.iter().map(|&p| Vec3::from(p)).collect())
        .collect()
}

fn mix_positions(a: &[Vec<Vec3>], b: &[Vec<Vec3>], f: f32) -> Vec<Vec<Vec3>> {
    a.iter()
        .zip(b)
        .map(|(a, b)| a.iter().zip(b).map(|(&a, &b)| a + f * (b - a)).collect())
        .collect()
}

fn mix_matrix(a: &Mat4, b: &Mat4, f: f32) -> Mat4 {
    *a + (*b - *a) * f
}

/// The positions of a palette bake between poses `a` and `b`, `f` of the way.
fn mixed_pose_positions(model: &Model, a: &Pose, b: &Pose, f: f32) -> Vec<Vec<Vec3>> {
    let palettes: Vec<Vec<Mat4>> = (0..model.skins.len())
        .map(|s| {
            a.palette(s)
                .iter()
                .zip(b.palette(s))
                .map(|(a, b)| mix_matrix(a, b, f))
                .collect()
        })
        .collect();
    let mut out = Vec::new();
    for i in model.by_source() {
        let i = i as usize;
        let node = &model.nodes[i];
        let Some(mesh) = node.mesh else { continue };
        let weights: Vec<f32> = a
            .weights(i)
            .iter()
            .zip(b.weights(i))
            .map(|(&a, &b)| a + f * (b - a))
            .collect();
        let world = mix_matrix(&Mat4::from(a.worlds()[i]), &Mat4::from(b.worlds()[i]), f);
        for prim in &model.meshes[mesh as usize].primitives {
            let placement = match node.skin {
                Some(s) => Placement::Skinned(&palettes[s as usize]),
                None => Placement::Rigid(world),
            };
            out.push(cpu_positions(
                prim,
                placement,
                &weights,
                SkinningMethod::Linear,
            ));
        }
    }
    out
}

/// The largest position error of a bake over every clip of a model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeError {
    /// The largest distance of a vertex from where exact sampling puts it, in model units.
    pub largest: f32,
    /// Where it was found: the clip and the time.
    pub at: Option<(usize, f32)>,
    /// The diagonal of the box around every exactly evaluated position: the model's size the
    /// error is measured against.
    pub size: f32,
}

impl BakeError {
    /// [`BakeError::largest`] as a share of [`BakeError::size`].
    pub fn relative(&self) -> f32 {
        self.largest / self.size.max(f32::MIN_POSITIVE)
    }
}

/// Searches every interval between two samples of every clip of `model` baked by `animation`
/// for its largest position error against exact sampling: at [`STEPS`] − 1 times inside each
/// and at every key time of the clip inside it. At the samples themselves the error is that of
/// float arithmetic alone. Runs on all cores.
pub fn bake_error(model: &Model, animation: Animation) -> BakeError {
    let Some(fps) = animation.fps() else {
        return BakeError {
            largest: 0.0,
            at: None,
            size: 0.0,
        };
    };
    let mut times: Vec<(usize, f32)> = Vec::new();
    for (c, clip) in model.clips.iter().enumerate() {
        let bake = BakeTimes::new(clip.duration(), fps as f32);
        for k in 0..bake.samples.saturating_sub(1) {
            let (from, to) = (bake.time(k), bake.time(k + 1));
            times.extend((1..STEPS).map(|j| (c, from + (to - from) * j as f32 / STEPS as f32)));
            let keys = clip.timelines().iter().flat_map(|t| t.times());
            times.extend(keys.filter(|&&t| from < t && t < to).map(|&t| (c, t)));
        }
    }
    let measured: Vec<(f32, (usize, f32), Vec3, Vec3)> = times
        .par_iter()
        .map(|&(c, t)| {
            let exact = positions(&cpu_pose(model, Some(c), t));
            let baked = baked_positions(model, animation, Some(c), t);
            let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
            let mut largest = 0.0f32;
            for (e, b) in exact.iter().flatten().zip(baked.iter().flatten()) {
                lo = lo.min(*e);
                hi = hi.max(*e);
                largest = largest.max(e.distance(*b));
            }
            (largest, (c, t), lo, hi)
        })
        .collect();
    let (lo, hi) = measured.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), m| (lo.min(m.2), hi.max(m.3)),
    );
    let worst = measured.iter().max_by(|a, b| a.0.total_cmp(&b.0));
    BakeError {
        largest: worst.map_or(0.0, |w| w.0),
        at: worst.map(|w| w.1),
        size: if lo.x <= hi.x {
            (hi - lo).length()
        } else {
            0.0
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fox() -> Model {
        crate::import::load(std::path::Path::new("assets/Fox.glb")).unwrap()
    }

    /// At its sample times a bake plays exactly what sampling gives; between them, no worse
    /// than the search found, and a denser bake is closer.
    #[test]
    fn baked_playback_is_exact_at_the_samples_and_bounded_between() {
        let model = fox();
        let kinds: [fn(u32) -> Animation; 2] = [
            |fps| Animation::Baked { fps },
            |fps| Animation::VertexBaked { fps },
        ];
        for kind in kinds {
            let animation = kind(15);
            let bound = bake_error(&model, animation);
            assert!(bound.largest > 0.0 && bound.size > 0.0, "{bound:?}");
            let c = 1;
            let times = BakeTimes::new(model.clips[c].duration(), 15.0);
            for k in 0..times.samples {
                let t = times.time(k);
                let exact = positions(&cpu_pose(&model, Some(c), t));
                let baked = baked_positions(&model, animation, Some(c), t);
                for (e, b) in exact.iter().flatten().zip(baked.iter().flatten()) {
                    assert!(
                        e.distance(*b) <= 1e-5 * bound.size,
                        "{animation} {k}: {e} {b}"
                    );
                }
            }
            // Times the search did not try: a third of the way into each interval.
            for k in 0..times.samples - 1 {
                let t = times.time(k) + (times.time(k + 1) - times.time(k)) / 3.0;
                let exact = positions(&cpu_pose(&model, Some(c), t));
                let baked = baked_positions(&model, animation, Some(c), t);
                for (e, b) in exact.iter().flatten().zip(baked.iter().flatten()) {
                    assert!(
                        e.distance(*b) <= bound.largest * 1.0001,
                        "{animation} t {t}"
                    );
                }
            }
            let finer = bake_error(&model, kind(60));
            assert!(finer.largest < bound.largest, "{finer:?} {bound:?}");
        }
    }
}
