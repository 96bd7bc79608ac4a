//! Immutable animation data: key timelines and the tracks sampled on them.
//!
//! A clip is shared read-only by every instance that plays it; per-instance state (key cursors)
//! lives in [`crate::anim::ClipCursor`]. Tracks that share key times share one [`Timeline`], so
//! finding the current key costs once per timeline, not once per channel. LINEAR tracks are
//! also kept four to a [`Lanes`] group, keys interleaved in playback order, for the sampler's
//! SIMD lanes. The constructors validate everything sampling relies on, so sampling never
//! indexes out of range.

use glam::{Quat, Vec3, Vec4};
use std::fmt;

/// How a track's values run between two keys (glTF 2.0 Appendix C).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Interpolation {
    /// The earlier key's value holds until the next key.
    Step,
    /// Componentwise for vectors, short-path slerp for rotations.
    Linear,
    /// Hermite spline; values hold `[in-tangent, value, out-tangent]` per key, and the tangents
    /// are scaled by the key interval in seconds when sampled.
    CubicSpline,
}

impl Interpolation {
    /// Values stored per key and per component.
    pub fn values_per_key(self) -> usize {
        match self {
            Interpolation::CubicSpline => 3,
            _ => 1,
        }
    }

    /// glTF's name for it (`STEP`, `LINEAR`, `CUBICSPLINE`), also its [`Display`](fmt::Display).
    pub fn name(self) -> &'static str {
        match self {
            Interpolation::Step => "STEP",
            Interpolation::Linear => "LINEAR",
            Interpolation::CubicSpline => "CUBICSPLINE",
        }
    }
}

/// The node property a track animates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Property {
    /// [`Transform::translation`](super::Transform::translation).
    Translation,
    /// [`Transform::rotation`](super::Transform::rotation).
    Rotation,
    /// [`Transform::scale`](super::Transform::scale).
    Scale,
    /// Morph-target weights: kept for the morphing stage, not sampled into node transforms.
    Weights,
}

impl Property {
    /// glTF's `target.path` name (`translation`, `rotation`, `scale`, `weights`).
    pub fn name(self) -> &'static str {
        match self {
            Property::Translation => "translation",
            Property::Rotation => "rotation",
            Property::Scale => "scale",
            Property::Weights => "weights",
        }
    }
}

/// Why a set of key times cannot be sampled.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TimelineError {
    /// There are no key times at all.
    #[error("no key times")]
    Empty,
    /// A key time is NaN or infinite.
    #[error("key time {index} is {time} (times must be finite)")]
    NotFinite {
        /// The first such key.
        index: usize,
        /// Its time.
        time: f32,
    },
    /// The first key time is below 0.
    #[error("key time 0 is {time} (times start at 0 or later)")]
    Negative {
        /// The first key's time, in seconds.
        time: f32,
    },
    /// A key time is not greater than the one before it.
    #[error("key times are not strictly increasing: time {index} is {time}, after {previous}")]
    NotIncreasing {
        /// The first such key.
        index: usize,
        /// The time of the key before it, in seconds.
        previous: f32,
        /// Its time, in seconds.
        time: f32,
    },
}

/// Strictly increasing, finite, non-negative key times in seconds; at least one. The first key
/// need not be at 0: before it, sampling holds the first key's values.
#[derive(Clone, Debug, PartialEq)]
pub struct Timeline {
    times: Box<[f32]>,
}

impl Timeline {
    /// Takes `times` (seconds) if they are non-empty, finite, start at 0 or later and strictly
    /// increase; the error names the first rule broken, checked in that order.
    pub fn new(times: Vec<f32>) -> Result<Self, TimelineError> {
        let first = *times.first().ok_or(TimelineError::Empty)?;
        if let Some(index) = times.iter().position(|t| !t.is_finite()) {
            return Err(TimelineError::NotFinite {
                index,
                time: times[index],
            });
        }
        if first < 0.0 {
            return Err(TimelineError::Negative { time: first });
        }
        if let Some(i) = times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(TimelineError::NotIncreasing {
                index: i + 1,
                previous: times[i],
                time: times[i + 1],
            });
        }
        Ok(Self {
            times: times.into_boxed_slice(),
        })
    }

    /// The key times, in seconds.
    pub fn times(&self) -> &[f32] {
        &self.times
    }

    /// The last key's time, in seconds.
    pub fn end(&self) -> f32 {
        self.times[self.times.len() - 1]
    }
}

/// Why a track's values do not fit its timeline.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{outputs} outputs for {keys} {} keys (need {need}{})", interpolation.name(), explain(*interpolation, *keys, *width))]
pub struct TrackError {
    /// The number of values given.
    pub outputs: usize,
    /// The number of key times in the timeline.
    pub keys: usize,
    /// Values per key asked for (0 is refused too).
    pub width: usize,
    /// The number of values the track needs: `keys × width`, times 3 for CUBICSPLINE.
    pub need: usize,
    /// The track's interpolation.
    pub interpolation: Interpolation,
}

fn explain(interpolation: Interpolation, keys: usize, width: usize) -> String {
    let mut factors = Vec::new();
    if interpolation == Interpolation::CubicSpline {
        factors.push("3".to_string());
    }
    if width != 1 {
        factors.push(format!("{width} targets"));
    }
    if factors.is_empty() {
        return String::new();
    }
    factors.push(keys.to_string());
    format!(" = {}", factors.join(" × "))
}

/// The keyed values of one animated property of one node, immutable once built.
///
/// `values` run key after key, `width` values per key (one vector per key for node transforms,
/// one weight per morph target for weights); CUBICSPLINE stores `width` in-tangents, `width`
/// values and `width` out-tangents per key. Rotation key values from the importers are unit
/// quaternions (normalised on import); tangents are as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct Track<T> {
    node: u32,
    timeline: u32,
    interpolation: Interpolation,
    /// Values per key (1 for node transforms, the morph-target count for weights).
    width: u32,
    values: Box<[T]>,
}

impl<T> Track<T> {
    /// A track on `timeline` (index `timeline_index` in its clip) driving `node`; `width` is the
    /// number of values per key (1 for translation, rotation and scale).
    ///
    /// Fails unless `values` holds exactly `keys × width` values (3× that for CUBICSPLINE) and
    /// `width` is above 0. `node` is in marrow's node order and is not checked here
    /// ([`Pose::new`](super::Pose::new) checks it against the skeleton). `timeline_index` must
    /// name `timeline` itself in the clip: [`Clip::new`] checks only that the index exists, and
    /// sampling a track against a timeline with more keys than its own panics.
    pub fn new(
        node: u32,
        timeline_index: u32,
        timeline: &Timeline,
        interpolation: Interpolation,
        width: usize,
        values: Vec<T>,
    ) -> Result<Self, TrackError> {
        let keys = timeline.times.len();
        let need = keys * width * interpolation.values_per_key();
        if values.len() != need || width == 0 {
            return Err(TrackError {
                outputs: values.len(),
                keys,
                width,
                need,
                interpolation,
            });
        }
        Ok(Self {
            node,
            timeline: timeline_index,
            interpolation,
            width: width as u32,
            values: values.into_boxed_slice(),
        })
    }

    /// The node it drives, in marrow's node order.
    pub fn node(&self) -> u32 {
        self.node
    }

    /// Its timeline's index in [`Clip::timelines`].
    pub fn timeline(&self) -> usize {
        self.timeline as usize
    }

    /// How its values run between keys.
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    /// Values per key (1 for node transforms, the morph-target count for weights).
    pub fn width(&self) -> usize {
        self.width as usize
    }

    /// The keyed values (and CUBICSPLINE tangents), laid out as the type's doc says.
    pub fn values(&self) -> &[T] {
        &self.values
    }
}

/// A description of one channel, for listing (see [`Clip::channels`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channel {
    /// The node it drives, in marrow's node order.
    pub node: u32,
    /// The property it drives.
    pub property: Property,
    /// How its values run between keys.
    pub interpolation: Interpolation,
    /// The number of keys on its timeline.
    pub keys: usize,
}

/// Why tracks cannot form a clip.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ClipError {
    /// A track names a timeline index the clip does not have.
    #[error("a track uses timeline {timeline}, but the clip has {count}")]
    MissingTimeline {
        /// The index the track names.
        timeline: usize,
        /// The number of timelines in the clip.
        count: usize,
    },
    /// Two tracks drive the same property of the same node.
    #[error("node {node} has two {} tracks", property.name())]
    DuplicateTarget {
        /// The node, in marrow's node order.
        node: u32,
        /// The property both tracks drive.
        property: Property,
    },
}

/// `timelines` without repeats (each kept where it first appears) and, for each timeline given,
/// its index among them.
fn merge_equal(timelines: Vec<Timeline>) -> (Vec<Timeline>, Vec<u32>) {
    let mut index_of = std::collections::HashMap::new();
    let mut kept = Vec::new();
    let mut merged = Vec::with_capacity(timelines.len());
    for timeline in timelines {
        let bits: Vec<u32> = timeline.times.iter().map(|t| t.to_bits()).collect();
        let index = *index_of.entry(bits).or_insert_with(|| {
            kept.push(timeline);
            kept.len() as u32 - 1
        });
        merged.push(index);
    }
    (kept, merged)
}

/// One animation: timelines and the translation, rotation, scale and weight tracks on them.
/// Immutable and shared by every instance that plays it; per-instance state lives in a
/// [`ClipCursor`](super::ClipCursor).
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    name: Option<String>,
    duration: f32,
    timelines: Vec<Timeline>,
    translations: Vec<Track<Vec3>>,
    rotations: Vec<Track<Quat>>,
    scales: Vec<Track<Vec3>>,
    weights: Vec<Track<f32>>,
    lanes: SamplingLanes,
}

/// Four LINEAR tracks of one property on one timeline, their keys interleaved lane by lane:
/// key k of all four is one block of `N` rows of four lanes (the x of each track, then the y,
/// ...), and blocks follow the keys, so sampling reads two neighbouring blocks and interpolates
/// the four tracks in SIMD lanes without gathering them. A group of fewer than four tracks
/// repeats its last track in the spare lanes (its node and keys), so a spare lane writes that
/// track's value again.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Lanes<const N: usize> {
    pub(super) timeline: u32,
    /// The node each lane drives.
    pub(super) nodes: [u32; 4],
    pub(super) keys: Box<[[Vec4; N]]>,
}

/// A clip's translation, rotation and scale tracks as the sampler reads them: the LINEAR ones
/// in [`Lanes`] groups, the others (STEP, CUBICSPLINE) by their index in the clip's lists.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct SamplingLanes {
    pub(super) translations: Vec<Lanes<3>>,
    pub(super) rotations: Vec<Lanes<4>>,
    pub(super) scales: Vec<Lanes<3>>,
    /// Indices of the translation, rotation and scale tracks not in a group, in that order.
    pub(super) single: [Vec<usize>; 3],
    /// One more than the largest node a translation, rotation or scale track drives (0 without
    /// such tracks): the locals sampling needs.
    pub(super) nodes: usize,
}

/// `tracks`' LINEAR ones grouped four at a time per timeline (in their order), each key's
/// value spread over `N` rows by `rows`; and the indices of the others.
fn group<T: Copy, const N: usize>(
    tracks: &[Track<T>],
    timelines: &[Timeline],
    rows: impl Fn(T) -> [f32; N],
) -> (Vec<Lanes<N>>, Vec<usize>) {
    let mut on_timeline: Vec<Vec<usize>> = vec![Vec::new(); timelines.len()];
    let mut single = Vec::new();
    for (i, track) in tracks.iter().enumerate() {
        if track.interpolation == Interpolation::Linear {
            on_timeline[track.timeline()].push(i);
        } else {
            single.push(i);
        }
    }
    let mut groups = Vec::new();
    for (timeline, members) in on_timeline.iter().enumerate() {
        for four in members.chunks(4) {
            let track = |lane: usize| &tracks[four[lane.min(four.len() - 1)]];
            let keys = (0..timelines[timeline].times.len())
                .map(|k| {
                    let mut block = [Vec4::ZERO; N];
                    for lane in 0..4 {
                        for (row, value) in block.iter_mut().zip(rows(track(lane).values[k])) {
                            row[lane] = value;
                        }
                    }
                    block
                })
                .collect();
            groups.push(Lanes {
                timeline: timeline as u32,
                nodes: std::array::from_fn(|lane| track(lane).node),
                keys,
            });
        }
    }
    (groups, single)
}

impl Clip {
    /// A clip of these tracks. Fails when a track names a timeline index outside `timelines`
    /// or two tracks drive the same property of one node; see [`Track::new`] for what is left
    /// to the caller. Timelines with the same key times are merged into one (the first of
    /// them), and the tracks on them renumbered, so each distinct set of times is searched
    /// once per frame.
    pub fn new(
        name: Option<String>,
        timelines: Vec<Timeline>,
        mut translations: Vec<Track<Vec3>>,
        mut rotations: Vec<Track<Quat>>,
        mut scales: Vec<Track<Vec3>>,
        mut weights: Vec<Track<f32>>,
    ) -> Result<Self, ClipError> {
        let count = timelines.len();
        let check = |timeline: usize| {
            if timeline < count {
                Ok(())
            } else {
                Err(ClipError::MissingTimeline { timeline, count })
            }
        };
        let mut targets = std::collections::HashSet::new();
        let mut claim = |node: u32, property: Property| {
            if targets.insert((node, property)) {
                Ok(())
            } else {
                Err(ClipError::DuplicateTarget { node, property })
            }
        };
        for t in &translations {
            check(t.timeline())?;
            claim(t.node, Property::Translation)?;
        }
        for t in &rotations {
            check(t.timeline())?;
            claim(t.node, Property::Rotation)?;
        }
        for t in &scales {
            check(t.timeline())?;
            claim(t.node, Property::Scale)?;
        }
        for t in &weights {
            check(t.timeline())?;
            claim(t.node, Property::Weights)?;
        }
        let (timelines, merged) = merge_equal(timelines);
        let renumber = |timeline: &mut u32| *timeline = merged[*timeline as usize];
        translations
            .iter_mut()
            .for_each(|t| renumber(&mut t.timeline));
        rotations.iter_mut().for_each(|t| renumber(&mut t.timeline));
        scales.iter_mut().for_each(|t| renumber(&mut t.timeline));
        weights.iter_mut().for_each(|t| renumber(&mut t.timeline));
        let (lane_translations, single_translations) =
            group(&translations, &timelines, |v: Vec3| v.to_array());
        let (lane_rotations, single_rotations) =
            group(&rotations, &timelines, |q: Quat| q.to_array());
        let (lane_scales, single_scales) = group(&scales, &timelines, |v: Vec3| v.to_array());
        let t = translations.iter().map(|t| t.node);
        let r = rotations.iter().map(|t| t.node);
        let nodes = t.chain(r).chain(scales.iter().map(|t| t.node)).max();
        let lanes = SamplingLanes {
            nodes: nodes.map_or(0, |n| n as usize + 1),
            translations: lane_translations,
            rotations: lane_rotations,
            scales: lane_scales,
            single: [single_translations, single_rotations, single_scales],
        };
        // Every timeline is used by some track, so the clip lasts until the latest last key.
        let duration = timelines.iter().map(Timeline::end).fold(0.0, f32::max);
        Ok(Self {
            name,
            duration,
            timelines,
            translations,
            rotations,
            scales,
            weights,
            lanes,
        })
    }

    /// The animation's name in the file, if any.
    pub fn name(&self) -> Option<&str> {
        self.name.as_deref()
    }

    /// Seconds from 0 to the last key of any timeline (the importers make a timeline only for
    /// a track, so: of any channel); 0 for a clip without timelines.
    pub fn duration(&self) -> f32 {
        self.duration
    }

    /// The distinct key-time sets its tracks share.
    pub fn timelines(&self) -> &[Timeline] {
        &self.timelines
    }

    /// Translation tracks.
    pub fn translations(&self) -> &[Track<Vec3>] {
        &self.translations
    }

    /// Rotation tracks.
    pub fn rotations(&self) -> &[Track<Quat>] {
        &self.rotations
    }

    /// Scale tracks.
    pub fn scales(&self) -> &[Track<Vec3>] {
        &self.scales
    }

    /// The translation, rotation and scale tracks as the sampler reads them.
    pub(super) fn lanes(&self) -> &SamplingLanes {
        &self.lanes
    }

    /// Morph-target weight tracks: kept for a morphing stage, never read by
    /// [`sample`](super::sample).
    pub fn weights(&self) -> &[Track<f32>] {
        &self.weights
    }

    /// Every channel, grouped by property (translations, rotations with LINEAR first, scales,
    /// weights), not in the file's order. Allocates the list.
    pub fn channels(&self) -> Vec<Channel> {
        fn describe<T>(clip: &Clip, tracks: &[Track<T>], property: Property) -> Vec<Channel> {
            tracks
                .iter()
                .map(|t| Channel {
                    node: t.node,
                    property,
                    interpolation: t.interpolation,
                    keys: clip.timelines[t.timeline()].times.len(),
                })
                .collect()
        }
        let mut all = describe(self, &self.translations, Property::Translation);
        all.extend(describe(self, &self.rotations, Property::Rotation));
        all.extend(describe(self, &self.scales, Property::Scale));
        all.extend(describe(self, &self.weights, Property::Weights));
        all
    }

    /// How many channels [`Clip::channels`] lists, without allocating the list.
    pub fn channel_count(&self) -> usize {
        self.translations.len() + self.rotations.len() + self.scales.len() + self.weights.len()
    }

    /// The largest node index any track (weights included) drives; `None` without tracks.
    pub fn max_node(&self) -> Option<u32> {
        let t = self.translations.iter().map(|t| t.node);
        let r = self.rotations.iter().map(|t| t.node);
        let s = self.scales.iter().map(|t| t.node);
        let w = self.weights.iter().map(|t| t.node);
        t.chain(r).chain(s).chain(w).max()
    }
}

impl fmt::Display for Interpolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_timelines_merge_into_the_first() {
        let times = || Timeline::new(vec![0.0, 0.5, 1.0]).unwrap();
        let other = Timeline::new(vec![0.0, 2.0]).unwrap();
        let timelines = vec![times(), other.clone(), times()];
        let translation = Track::new(
            0,
            2,
            &times(),
            Interpolation::Linear,
            1,
            vec![Vec3::ZERO; 3],
        )
        .unwrap();
        let scale = Track::new(1, 1, &other, Interpolation::Step, 1, vec![Vec3::ONE; 2]).unwrap();
        let rotation = Track::new(
            1,
            0,
            &times(),
            Interpolation::Linear,
            1,
            vec![Quat::IDENTITY; 3],
        )
        .unwrap();
        let clip = Clip::new(
            None,
            timelines,
            vec![translation],
            vec![rotation],
            vec![scale],
            vec![],
        )
        .unwrap();
        assert_eq!(clip.timelines(), [times(), other]);
        assert_eq!(clip.translations()[0].timeline(), 0);
        assert_eq!(clip.rotations()[0].timeline(), 0);
        assert_eq!(clip.scales()[0].timeline(), 1);
        assert_eq!(clip.duration(), 2.0);
    }
}
