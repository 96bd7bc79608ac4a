//! Immutable animation data: key timelines and the tracks sampled on them.
//!
//! A clip is shared read-only by every instance that plays it; per-instance state (key cursors)
//! lives in [`crate::anim::ClipCursor`]. Tracks that share key times share one [`Timeline`], so
//! finding the current key costs once per timeline, not once per channel. The constructors
//! validate everything sampling relies on, so sampling never indexes out of range.

use glam::{Quat, Vec3};
use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Interpolation {
    Step,
    Linear,
    /// Hermite spline; values hold `[in-tangent, value, out-tangent]` per key.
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

    pub fn name(self) -> &'static str {
        match self {
            Interpolation::Step => "STEP",
            Interpolation::Linear => "LINEAR",
            Interpolation::CubicSpline => "CUBICSPLINE",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Property {
    Translation,
    Rotation,
    Scale,
    /// Morph-target weights: kept for the morphing stage, not sampled into node transforms.
    Weights,
}

impl Property {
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
    #[error("no key times")]
    Empty,
    #[error("key time {index} is {time} (times must be finite)")]
    NotFinite { index: usize, time: f32 },
    #[error("key time 0 is {time} (times start at 0 or later)")]
    Negative { time: f32 },
    #[error("key times are not strictly increasing: time {index} is {time}, after {previous}")]
    NotIncreasing {
        index: usize,
        previous: f32,
        time: f32,
    },
}

/// Strictly increasing, finite, non-negative key times in seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Timeline {
    times: Box<[f32]>,
}

impl Timeline {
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

    pub fn times(&self) -> &[f32] {
        &self.times
    }

    pub fn end(&self) -> f32 {
        self.times[self.times.len() - 1]
    }
}

/// Why a track's values do not fit its timeline.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{outputs} outputs for {keys} {} keys (need {need}{})", interpolation.name(), explain(*interpolation, *keys, *width))]
pub struct TrackError {
    pub outputs: usize,
    pub keys: usize,
    pub width: usize,
    pub need: usize,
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

/// The keyed values of one animated property of one node.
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

    pub fn node(&self) -> u32 {
        self.node
    }

    pub fn timeline(&self) -> usize {
        self.timeline as usize
    }

    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    pub fn width(&self) -> usize {
        self.width as usize
    }

    pub fn values(&self) -> &[T] {
        &self.values
    }
}

/// A description of one channel, in the clip's own order, for listing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channel {
    pub node: u32,
    pub property: Property,
    pub interpolation: Interpolation,
    pub keys: usize,
}

/// Why tracks cannot form a clip.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ClipError {
    #[error("a track uses timeline {timeline}, but the clip has {count}")]
    MissingTimeline { timeline: usize, count: usize },
    #[error("node {node} has two {} tracks", property.name())]
    DuplicateTarget { node: u32, property: Property },
}

/// One animation: timelines and the translation, rotation, scale and weight tracks on them.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    name: Option<String>,
    duration: f32,
    timelines: Vec<Timeline>,
    translations: Vec<Track<Vec3>>,
    rotations: Vec<Track<Quat>>,
    scales: Vec<Track<Vec3>>,
    weights: Vec<Track<f32>>,
}

impl Clip {
    pub fn new(
        name: Option<String>,
        timelines: Vec<Timeline>,
        translations: Vec<Track<Vec3>>,
        rotations: Vec<Track<Quat>>,
        scales: Vec<Track<Vec3>>,
        weights: Vec<Track<f32>>,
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
        // LINEAR rotations first, so the sampler can take them four at a time.
        let mut rotations = rotations;
        rotations.sort_by_key(|t| t.interpolation != Interpolation::Linear);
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
        })
    }

    pub fn name(&self) -> Option<&str> {
        self.name.as_deref()
    }

    /// Seconds from 0 to the last key of any channel.
    pub fn duration(&self) -> f32 {
        self.duration
    }

    pub fn timelines(&self) -> &[Timeline] {
        &self.timelines
    }

    pub fn translations(&self) -> &[Track<Vec3>] {
        &self.translations
    }

    pub fn rotations(&self) -> &[Track<Quat>] {
        &self.rotations
    }

    pub fn scales(&self) -> &[Track<Vec3>] {
        &self.scales
    }

    pub fn weights(&self) -> &[Track<f32>] {
        &self.weights
    }

    /// Every channel, grouped by property.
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

    /// The largest node index any track drives, if any.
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
