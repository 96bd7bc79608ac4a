//! Animations: each becomes a [`Clip`], with one timeline per distinct input accessor (the clip
//! merges accessors that hold the same times).

use super::accessor::{accessor_place, Accept, Data};
use super::nodes::Hierarchy;
use crate::anim::{Clip, ClipError, Interpolation, Property, Timeline, Track};
use crate::import::{Fault, Result};
use glam::{Quat, Vec3};
use gltf::accessor::Dimensions;
use gltf::animation::Property as GltfProperty;
use std::collections::HashMap;

fn interpolation(i: gltf::animation::Interpolation) -> Interpolation {
    match i {
        gltf::animation::Interpolation::Step => Interpolation::Step,
        gltf::animation::Interpolation::Linear => Interpolation::Linear,
        gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
    }
}

/// Makes every key value (not the tangents) of a rotation track a unit quaternion: files store
/// keys rounded off unit length, and a rotation scaled by its length would scale the mesh.
fn normalise_rotation_keys(
    values: &mut [Quat],
    interpolation: Interpolation,
    place: &str,
) -> Result<()> {
    let per_key = interpolation.values_per_key();
    let middle = per_key / 2;
    for (k, q) in values.iter_mut().skip(middle).step_by(per_key).enumerate() {
        let length = q.length();
        if length < 1e-6 {
            return Err(Fault::new(
                place,
                format!("rotation key {k} is a zero quaternion"),
            ));
        }
        *q /= length;
    }
    Ok(())
}

/// Checks what the `gltf` crate's validation leaves out for channel targets, before the typed
/// API (which would panic) touches them.
fn check_targets(root: &gltf::json::Root, a: usize) -> Result<()> {
    for (c, channel) in root.animations[a].channels.iter().enumerate() {
        let place = format!("animations[{a}].channels[{c}].target");
        if channel.target.node.value() >= root.nodes.len() {
            return Err(Fault::new(
                format!("{place}.node"),
                format!(
                    "nodes[{}] does not exist ({} nodes)",
                    channel.target.node.value(),
                    root.nodes.len()
                ),
            ));
        }
        if matches!(
            channel.target.path,
            gltf::json::validation::Checked::Invalid
        ) {
            return Err(Fault::new(
                format!("{place}.path"),
                "is not translation, rotation, scale or weights",
            ));
        }
    }
    Ok(())
}

/// The clip of `animation`, its channels aimed at marrow's node indices.
pub(super) fn build(
    data: &Data,
    document: &gltf::Document,
    animation: &gltf::Animation,
    hierarchy: &Hierarchy,
) -> Result<Clip> {
    let a = animation.index();
    check_targets(document.as_json(), a)?;
    let mut timelines = Vec::new();
    let mut timeline_of = HashMap::new();
    let (mut translations, mut rotations, mut scales, mut weights) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for channel in animation.channels() {
        let sampler = channel.sampler();
        let s = sampler.index();
        let place = format!("animations[{a}].samplers[{s}]");
        let input = sampler.input();
        let timeline = match timeline_of.get(&input.index()) {
            Some(&t) => t,
            None => {
                let iplace = format!("{place}.input");
                let times = data.floats::<1>(&input, &iplace, Dimensions::Scalar, Accept::Float)?;
                let timeline = Timeline::new(times.into_iter().map(|t| t[0]).collect())
                    .map_err(|e| Fault::new(accessor_place(&iplace, &input), e))?;
                timelines.push(timeline);
                timeline_of.insert(input.index(), timelines.len() - 1);
                timelines.len() - 1
            }
        };
        let keys = &timelines[timeline];
        let target = channel.target().node();
        let node = hierarchy.index_of[target.index()];
        let mode = interpolation(sampler.interpolation());
        let output = sampler.output();
        let oplace = format!("{place}.output");
        let track_error = |e| Fault::new(place.clone(), e);
        match channel.target().property() {
            GltfProperty::Translation | GltfProperty::Scale => {
                let values: Vec<Vec3> = data
                    .floats::<3>(&output, &oplace, Dimensions::Vec3, Accept::Float)?
                    .into_iter()
                    .map(Vec3::from)
                    .collect();
                let track = Track::new(node, timeline as u32, keys, mode, 1, values)
                    .map_err(track_error)?;
                if channel.target().property() == GltfProperty::Translation {
                    translations.push(track);
                } else {
                    scales.push(track);
                }
            }
            GltfProperty::Rotation => {
                let mut values: Vec<Quat> = data
                    .floats::<4>(&output, &oplace, Dimensions::Vec4, Accept::FloatOrNorm)?
                    .into_iter()
                    .map(Quat::from_array)
                    .collect();
                if values.len() == keys.times().len() * mode.values_per_key() {
                    normalise_rotation_keys(&mut values, mode, &oplace)?;
                }
                let track = Track::new(node, timeline as u32, keys, mode, 1, values)
                    .map_err(track_error)?;
                rotations.push(track);
            }
            GltfProperty::MorphTargetWeights => {
                let targets = target
                    .mesh()
                    .and_then(|m| m.primitives().next())
                    .map_or(0, |p| p.morph_targets().len());
                if targets == 0 {
                    return Err(Fault::new(
                        format!("animations[{a}].channels[{}]", channel.index()),
                        format!(
                            "animates the weights of nodes[{}], which has no morph targets",
                            target.index()
                        ),
                    ));
                }
                let values: Vec<f32> = data
                    .floats::<1>(&output, &oplace, Dimensions::Scalar, Accept::FloatOrNorm)?
                    .into_iter()
                    .map(|v| v[0])
                    .collect();
                weights.push(
                    Track::new(node, timeline as u32, keys, mode, targets, values)
                        .map_err(track_error)?,
                );
            }
        }
    }
    Clip::new(
        animation.name().map(str::to_string),
        timelines,
        translations,
        rotations,
        scales,
        weights,
    )
    .map_err(|e| match e {
        ClipError::DuplicateTarget { node, property } => Fault::new(
            format!("animations[{a}]"),
            format!(
                "two channels animate nodes[{}].{}",
                hierarchy.order[node as usize],
                match property {
                    Property::Weights => "weights",
                    p => p.name(),
                }
            ),
        ),
        other => Fault::new(format!("animations[{a}]"), other),
    })
}
