//! Clips from other files: every clip of an animation file (FBX, glTF or COLLADA, with or without
//! a mesh) moved onto a character by node name, as Mixamo and asset stores ship a character and
//! its animations apart. Names match after their namespace (`mixamorig:`, `mixamorig1:`,
//! `Character1:`, anything up to the last `:` or `|`); a track whose node has no match is
//! dropped and named in one warning; a clip whose animated nodes mostly fail to match is
//! refused. Works on scene data only: no file format is read here.

use super::ImportError;
use crate::anim::{Clip, Timeline, Track};
use crate::model::Model;
use std::collections::HashMap;

/// A node name without its namespace: the part after the last `:` or `|`.
pub fn base_name(name: &str) -> &str {
    name.rsplit([':', '|']).next().unwrap_or(name)
}

/// Adds every clip of `source` (an animation file, named `file` in messages) to `model`, its
/// tracks moved to the nodes of `model` whose names match by [`base_name`]. Returns the
/// warnings to show: one per clip that left animated nodes unmatched, listing them. Fails,
/// naming `file` and the clip, when fewer than half of a clip's animated nodes match; `model`
/// is then unchanged.
pub fn add_clips(
    model: &mut Model,
    source: &Model,
    file: &str,
) -> Result<Vec<String>, ImportError> {
    let mut by_name: HashMap<&str, u32> = HashMap::new();
    for (i, node) in model.nodes.iter().enumerate() {
        if let Some(name) = &node.name {
            by_name.entry(base_name(name)).or_insert(i as u32);
        }
    }
    let fail = |place: String, problem: String| ImportError {
        file: file.to_string(),
        place,
        problem,
    };
    let mut clips = Vec::new();
    let mut warnings = Vec::new();
    for (c, clip) in source.clips.iter().enumerate() {
        let label = clip
            .name()
            .map_or(format!("clip {c}"), |n| format!("clip '{n}'"));
        // Source node -> model node, for every node the clip animates.
        let mut animated: Vec<u32> = clip.channels().iter().map(|ch| ch.node).collect();
        animated.sort_unstable();
        animated.dedup();
        let mut map: HashMap<u32, u32> = HashMap::new();
        let mut unmatched = Vec::new();
        for &n in &animated {
            let name = source.nodes[n as usize].name.as_deref();
            match name.and_then(|s| by_name.get(base_name(s))) {
                Some(&m) => {
                    map.insert(n, m);
                }
                None => unmatched.push(name.map_or(format!("#{n}"), str::to_string)),
            }
        }
        if map.len() * 2 < animated.len() || map.is_empty() {
            return Err(fail(
                label,
                format!(
                    "only {} of its {} animated nodes match {}'s nodes by name; its skeleton does not fit",
                    map.len(),
                    animated.len(),
                    model.name
                ),
            ));
        }
        if !unmatched.is_empty() {
            warnings.push(format!(
                "{file}: {label}: {} animated nodes match nothing in {} and are left out: {}",
                unmatched.len(),
                model.name,
                unmatched.join(", ")
            ));
        }
        clips.push(moved(clip, &map, model).map_err(|e| fail(label, e))?);
    }
    model.clips.extend(clips);
    model.update_bounds();
    Ok(warnings)
}

/// Timelines of a moved clip: only those its kept tracks use, renumbered.
#[derive(Default)]
struct Used {
    timelines: Vec<Timeline>,
    index: HashMap<usize, u32>,
}

impl Used {
    /// `track` on `node`, on its timeline's new index.
    fn track<T: Clone>(
        &mut self,
        clip: &Clip,
        node: u32,
        track: &Track<T>,
    ) -> Result<Track<T>, String> {
        let t = track.timeline();
        let ti = *self.index.entry(t).or_insert_with(|| {
            self.timelines.push(clip.timelines()[t].clone());
            self.timelines.len() as u32 - 1
        });
        Track::new(
            node,
            ti,
            &self.timelines[ti as usize],
            track.interpolation(),
            track.width(),
            track.values().to_vec(),
        )
        .map_err(|e| e.to_string())
    }

    /// The tracks of `tracks` whose nodes `map` moves and `keep` accepts, moved.
    fn tracks<T: Clone>(
        &mut self,
        clip: &Clip,
        tracks: &[Track<T>],
        map: &HashMap<u32, u32>,
        keep: impl Fn(u32, &Track<T>) -> bool,
    ) -> Result<Vec<Track<T>>, String> {
        tracks
            .iter()
            .filter_map(|t| map.get(&t.node()).map(|&n| (n, t)))
            .filter(|(n, t)| keep(*n, t))
            .map(|(n, t)| self.track(clip, n, t))
            .collect()
    }
}

/// `clip` with its mapped tracks on the model's nodes and only the timelines they use. Weight
/// tracks move only where the model's node has as many morph targets.
fn moved(clip: &Clip, map: &HashMap<u32, u32>, model: &Model) -> Result<Clip, String> {
    let mut used = Used::default();
    let translations = used.tracks(clip, clip.translations(), map, |_, _| true)?;
    let rotations = used.tracks(clip, clip.rotations(), map, |_, _| true)?;
    let scales = used.tracks(clip, clip.scales(), map, |_, _| true)?;
    let targets = |node: u32| {
        model.nodes[node as usize]
            .mesh
            .map_or(0, |m| model.meshes[m as usize].morph_targets())
    };
    let weights = used.tracks(clip, clip.weights(), map, |n, t| targets(n) == t.width())?;
    Clip::new(
        clip.name().map(str::to_string),
        used.timelines,
        translations,
        rotations,
        scales,
        weights,
    )
    .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::base_name;

    #[test]
    fn namespaces_are_dropped() {
        assert_eq!(base_name("mixamorig:Hips"), "Hips");
        assert_eq!(base_name("mixamorig1:LeftArm"), "LeftArm");
        assert_eq!(base_name("Character1|Rig:Spine"), "Spine");
        assert_eq!(base_name("b_Hip_01"), "b_Hip_01");
    }
}
