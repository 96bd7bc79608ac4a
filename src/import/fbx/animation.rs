//! Animations: every animation stack a clip named as in the file. ufbx evaluates the stack's
//! layers (cubic Hermite curves with their tangents, Euler rotations in each node's rotation
//! order, the transform model around them) and bakes each animated node into linearly
//! interpolated translation, rotation and scale keys, resampled at [`RESAMPLE_RATE`] and
//! reduced, so that sampling the clip's LINEAR tracks stays within the bound `tests/fbx.rs`
//! measures against ufbx's own evaluation.
//! Blend-channel weights (`DeformPercent`) become one weights track per node that draws the
//! mesh. Clip time 0 is the stack's start.

use super::geometry::Meshes;
use super::scene::{unit, Scene};
use super::{describe, element_place};
use crate::anim::{Clip, Interpolation, Timeline, Track};
use crate::import::{Fault, Result};
use glam::{Quat, Vec3};
use std::collections::HashMap;

/// Samples per second ufbx bakes at. FBX interpolates Euler angles channel by channel, which
/// slerp between samples follows with an error falling as the square of the rate; at 24 fps
/// keys kept as they are, or at 240 Hz, the test files stray past 1e-4 of their size
/// (docs/FBX.md). Key reduction then drops the samples linear interpolation does not need.
const RESAMPLE_RATE: f64 = 1920.0;
/// Keys at least this dense are kept as they are: above any exporter's frame rate, so every
/// curve is resampled.
const MINIMUM_SAMPLE_RATE: f64 = 1000.0;
/// The most samples between two keys of a curve, bounding what a hostile time span can cost.
const MAX_SEGMENTS: usize = 128;

/// Every animation stack of `scene` as a clip.
pub(super) fn clips(scene: &ufbx::Scene, nodes: &Scene, meshes: &Meshes) -> Result<Vec<Clip>> {
    scene
        .anim_stacks
        .iter()
        .map(|stack| clip(scene, stack, nodes, meshes))
        .collect()
}

/// Timelines shared by the tracks whose key times are equal.
#[derive(Default)]
struct Timelines {
    list: Vec<Timeline>,
    by_times: HashMap<Vec<u32>, u32>,
}

impl Timelines {
    fn index(&mut self, times: &[f32], place: &str) -> Result<u32> {
        let key: Vec<u32> = times.iter().map(|t| t.to_bits()).collect();
        if let Some(&i) = self.by_times.get(&key) {
            return Ok(i);
        }
        let timeline = Timeline::new(times.to_vec()).map_err(|e| Fault::new(place, e))?;
        self.list.push(timeline);
        let i = self.list.len() as u32 - 1;
        self.by_times.insert(key, i);
        Ok(i)
    }

    /// A LINEAR track of `width` values per key driving `node`, on the timeline of `times`.
    fn linear<T>(
        &mut self,
        times: &[f32],
        node: u32,
        width: usize,
        values: Vec<T>,
        place: &str,
    ) -> Result<Track<T>> {
        let ti = self.index(times, place)?;
        Track::new(
            node,
            ti,
            &self.list[ti as usize],
            Interpolation::Linear,
            width,
            values,
        )
        .map_err(|e| Fault::new(place, e))
    }
}

/// Baked keys as increasing f32 times from 0 and their values: keys before 0 folded into one at
/// 0 (the value there), keys whose times round together kept once (the later).
fn keys<T: Copy>(
    raw: impl Iterator<Item = (f64, T)>,
    at_zero: impl Fn() -> T,
) -> (Vec<f32>, Vec<T>) {
    let mut times: Vec<f32> = Vec::new();
    let mut values: Vec<T> = Vec::new();
    let mut before_zero = false;
    for (t, v) in raw {
        let t = t as f32;
        if t < 0.0 {
            before_zero = true;
            continue;
        }
        if times.is_empty() && before_zero && t > 0.0 {
            times.push(0.0);
            values.push(at_zero());
        }
        match times.last() {
            Some(&last) if t <= last => *values.last_mut().expect("one value per time") = v,
            _ => {
                times.push(t);
                values.push(v);
            }
        }
    }
    if times.is_empty() {
        times.push(0.0);
        values.push(at_zero());
    }
    (times, values)
}

/// One stack baked into a clip.
fn clip(
    scene: &ufbx::Scene,
    stack: &ufbx::AnimStack,
    nodes: &Scene,
    meshes: &Meshes,
) -> Result<Clip> {
    let place = element_place("animation stack", &stack.element);
    let opts = ufbx::BakeOpts {
        trim_start_time: true,
        resample_rate: RESAMPLE_RATE,
        minimum_sample_rate: MINIMUM_SAMPLE_RATE,
        key_reduction_enabled: true,
        key_reduction_rotation: true,
        max_keyframe_segments: MAX_SEGMENTS,
        ..Default::default()
    };
    let baked = ufbx::bake_anim(scene, &stack.anim, opts)
        .map_err(|e| Fault::new(&place, format!("cannot be baked: {}", describe(&e))))?;
    let mut timelines = Timelines::default();
    let (mut translations, mut rotations, mut scales, mut weights) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for node in baked.nodes.iter() {
        let Some(&index) = nodes.index.get(node.typed_id as usize) else {
            continue;
        };
        let v3 = |v: ufbx::Vec3| Vec3::new(v.x as f32, v.y as f32, v.z as f32);
        let (times, values) = keys(
            node.translation_keys.iter().map(|k| (k.time, v3(k.value))),
            || v3(ufbx::evaluate_baked_vec3(&node.translation_keys, 0.0)),
        );
        check_finite(values.iter().all(|v| v.is_finite()), &place)?;
        translations.push(timelines.linear(&times, index, 1, values, &place)?);
        let quat = |q: ufbx::Quat| Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32);
        let (times, mut values) = keys(
            node.rotation_keys.iter().map(|k| (k.time, quat(k.value))),
            || quat(ufbx::evaluate_baked_quat(&node.rotation_keys, 0.0)),
        );
        check_finite(values.iter().all(|q| q.is_finite()), &place)?;
        for k in 0..values.len() {
            values[k] = unit(values[k]);
            // Quaternions on the short path from key to key.
            if k > 0 && values[k].dot(values[k - 1]) < 0.0 {
                values[k] = -values[k];
            }
        }
        rotations.push(timelines.linear(&times, index, 1, values, &place)?);
        let (times, values) = keys(
            node.scale_keys.iter().map(|k| (k.time, v3(k.value))),
            || v3(ufbx::evaluate_baked_vec3(&node.scale_keys, 0.0)),
        );
        check_finite(values.iter().all(|v| v.is_finite()), &place)?;
        scales.push(timelines.linear(&times, index, 1, values, &place)?);
    }

    // Blend-channel weights, by the channel's element id.
    let mut deform: HashMap<u32, &[ufbx::BakedVec3]> = HashMap::new();
    for element in baked.elements.iter() {
        if let Some(p) = element.props.iter().find(|p| &*p.name == "DeformPercent") {
            deform.insert(element.element_id, &p.keys);
        }
    }
    for (m, channels) in meshes.channels.iter().enumerate() {
        let animated: Vec<Option<&[ufbx::BakedVec3]>> =
            channels.iter().map(|id| deform.get(id).copied()).collect();
        if animated.iter().all(Option::is_none) {
            continue;
        }
        let rest = &meshes.meshes[m].weights;
        let mut times: Vec<f32> = animated
            .iter()
            .flatten()
            .flat_map(|k| k.iter().map(|k| k.time as f32))
            .filter(|t| *t >= 0.0 && t.is_finite())
            .collect();
        times.push(0.0);
        times.sort_by(f32::total_cmp);
        times.dedup();
        let mut values = Vec::with_capacity(times.len() * channels.len());
        for &t in &times {
            for (c, keys) in animated.iter().enumerate() {
                values.push(match keys {
                    Some(k) => ufbx::evaluate_baked_vec3(k, t as f64).x as f32 / 100.0,
                    None => rest[c],
                });
            }
        }
        check_finite(values.iter().all(|w| w.is_finite()), &place)?;
        for (node, _) in meshes
            .node_mesh
            .iter()
            .enumerate()
            .filter(|(_, mesh)| **mesh == Some(m as u32))
        {
            weights.push(timelines.linear(
                &times,
                node as u32,
                channels.len(),
                values.clone(),
                &place,
            )?);
        }
    }
    Clip::new(
        super::name(&stack.element),
        timelines.list,
        translations,
        rotations,
        scales,
        weights,
    )
    .map_err(|e| Fault::new(place, e))
}

fn check_finite(ok: bool, place: &str) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(Fault::new(place, "a baked key is not finite"))
    }
}
