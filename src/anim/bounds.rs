//! Bounds that hold while animating: boxes fixed in node spaces (a joint's, or a rigid mesh
//! node's), placed each frame by the pose's world matrices, and a clip's box over all its times.
//!
//! A skinned vertex is a convex combination of its joints' matrices applied to it, so it lies
//! inside the union of its joints' boxes once each is placed by its joint's world matrix:
//! [`posed_bounds`] is one box transform per node, never a pass over vertices. Knows nothing
//! of meshes: the boxes are built from scene data by `crate::model`.

use super::clip::Clip;
use super::pose::Pose;
use super::skeleton::Skeleton;
use glam::{Affine3A, Vec3, Vec3A};

/// An axis-aligned box; empty when `min` exceeds `max` on some axis ([`Aabb::EMPTY`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// The lower corner.
    pub min: Vec3,
    /// The upper corner.
    pub max: Vec3,
}

impl Default for Aabb {
    /// [`Aabb::EMPTY`].
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    /// The box around nothing: the identity of [`Aabb::union`].
    pub const EMPTY: Self = Self {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// The box from `min` to `max`.
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    /// True for a box around nothing.
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// The box around `self` and `other`.
    pub fn union(self, other: Self) -> Self {
        Self {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// Grows the box to hold `p`.
    pub fn add_point(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// The box grown by `by` on every side (an empty box stays empty).
    pub fn grown(self, by: f32) -> Self {
        if self.is_empty() {
            return self;
        }
        Self {
            min: self.min - Vec3::splat(by),
            max: self.max + Vec3::splat(by),
        }
    }

    /// The box moved by `offset`.
    pub fn offset(self, offset: Vec3) -> Self {
        Self {
            min: self.min + offset,
            max: self.max + offset,
        }
    }

    /// The middle of the box.
    pub fn centre(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// Its extent along each axis (negative for an empty box).
    pub fn size(&self) -> Vec3 {
        self.max - self.min
    }

    /// Its eight corners, bit 0 of the index choosing x's end, bit 1 y's, bit 2 z's.
    pub fn corners(&self) -> [Vec3; 8] {
        std::array::from_fn(|i| {
            Vec3::new(
                if i & 1 == 0 { self.min.x } else { self.max.x },
                if i & 2 == 0 { self.min.y } else { self.max.y },
                if i & 4 == 0 { self.min.z } else { self.max.z },
            )
        })
    }

    /// The smallest box around this one carried by `m` (exact for the box's corners: the
    /// centre moves by `m`, the half-extents by `m`'s absolute 3×3).
    pub fn transformed(&self, m: &Affine3A) -> Self {
        if self.is_empty() {
            return *self;
        }
        let centre = m.transform_point3a(Vec3A::from(self.centre()));
        let half = Vec3A::from(0.5 * self.size());
        let a = m.matrix3;
        let extent = a.x_axis.abs() * half.x + a.y_axis.abs() * half.y + a.z_axis.abs() * half.z;
        Self {
            min: (centre - extent).into(),
            max: (centre + extent).into(),
        }
    }

    /// True when `p` is inside the box grown by `tolerance`.
    pub fn contains_point(&self, p: Vec3, tolerance: f32) -> bool {
        p.cmpge(self.min - tolerance).all() && p.cmple(self.max + tolerance).all()
    }

    /// True when `other` is inside the box grown by `tolerance` (an empty `other` always is).
    pub fn contains(&self, other: &Self, tolerance: f32) -> bool {
        other.is_empty()
            || (self.contains_point(other.min, tolerance)
                && self.contains_point(other.max, tolerance))
    }
}

/// A box in one node's space: around every vertex the node moves (as a joint, in the space its
/// inverse bind matrix takes the vertices to; as a rigid mesh's node, in its mesh's space).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NodeBox {
    /// The node, in marrow's order.
    pub node: u32,
    /// The box, in the node's space.
    pub aabb: Aabb,
}

/// The box around every vertex `boxes` hold, placed by `worlds` (a pose's world matrices, one
/// per node): one box transform per entry, no vertex visited. Empty without boxes.
pub fn posed_bounds(boxes: &[NodeBox], worlds: &[Affine3A]) -> Aabb {
    boxes.iter().fold(Aabb::EMPTY, |all, b| {
        all.union(b.aabb.transformed(&worlds[b.node as usize]))
    })
}

/// The longest time between two samples of [`clip_bounds`], in seconds.
pub const CLIP_SAMPLE_STEP: f32 = 1.0 / 120.0;

/// The most samples [`clip_bounds`] takes of one clip; a longer clip is sampled more sparsely
/// (its margin grows with the motion between samples, so the box still holds).
const MOST_CLIP_SAMPLES: usize = 20_000;

/// The times [`clip_bounds`] samples `clip` at, increasing: 0, every key time of every
/// timeline, the duration, and between each two of those evenly spaced times at most
/// [`CLIP_SAMPLE_STEP`] apart (wider for very long clips).
pub fn clip_sample_times(clip: &Clip) -> Vec<f32> {
    let mut keys: Vec<f32> = clip
        .timelines()
        .iter()
        .flat_map(|t| t.times().iter().copied())
        .chain([0.0, clip.duration()])
        .collect();
    keys.sort_by(f32::total_cmp);
    keys.dedup();
    let step = CLIP_SAMPLE_STEP.max(clip.duration() / MOST_CLIP_SAMPLES as f32);
    let mut times = Vec::with_capacity(keys.len());
    for pair in keys.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let parts = ((b - a) / step).ceil().max(1.0) as usize;
        times.extend((0..parts).map(|k| a + (b - a) * k as f32 / parts as f32));
    }
    times.extend(keys.last());
    times
}

/// The box around every vertex `boxes` hold at every time of `clips[clip]`, each instance
/// placed by its own world matrices (node transforms the clip does not drive hold their rest
/// values).
///
/// The clip is sampled at [`clip_sample_times`]: every key time (where STEP keys jump and
/// every other interpolation changes segment), and in between at most [`CLIP_SAMPLE_STEP`]
/// apart, so within one step each node turns and moves smoothly. Between two samples, each box
/// is grown by half the farthest any of its corners moved over the step: a point carried along
/// a circular arc of up to half a turn stays within half its chord of the chord, and a
/// straight move stays on it, so the placed boxes at both ends, grown by that margin, hold the
/// path. The tests check the result against the joint-derived box at many times between the
/// samples.
///
/// `skeleton` and `clips` are the model's; a clip index outside `clips` panics.
pub fn clip_bounds(skeleton: &Skeleton, clips: &[Clip], clip: usize, boxes: &[NodeBox]) -> Aabb {
    let mut pose = Pose::new(skeleton, &[], clips);
    let mut total = Aabb::EMPTY;
    let mut previous: Vec<(Affine3A, Aabb)> = Vec::with_capacity(boxes.len());
    for (k, t) in clip_sample_times(&clips[clip]).into_iter().enumerate() {
        pose.sample(skeleton, clips, Some(clip), t);
        pose.update_worlds(skeleton);
        for (i, b) in boxes.iter().enumerate() {
            let world = pose.worlds()[b.node as usize];
            let placed = b.aabb.transformed(&world);
            if k == 0 {
                previous.push((world, placed));
                total = total.union(placed);
                continue;
            }
            let (before, placed_before) = previous[i];
            let moved = b
                .aabb
                .corners()
                .iter()
                .map(|&c| {
                    world
                        .transform_point3(c)
                        .distance(before.transform_point3(c))
                })
                .fold(0.0, f32::max);
            let margin = 0.5 * moved;
            total = total
                .union(placed_before.grown(margin))
                .union(placed.grown(margin));
            previous[i] = (world, placed);
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::{Interpolation, Timeline, Track, Transform, NO_PARENT};
    use glam::Quat;

    #[test]
    fn a_placed_box_holds_its_placed_corners() {
        let b = Aabb::new(Vec3::new(-1.0, 0.0, 2.0), Vec3::new(3.0, 1.0, 2.5));
        let m = Affine3A::from_scale_rotation_translation(
            Vec3::new(2.0, -1.0, 0.5),
            Quat::from_euler(glam::EulerRot::XYZ, 0.3, -1.2, 2.0),
            Vec3::new(5.0, -3.0, 1.0),
        );
        let placed = b.transformed(&m);
        let mut exact = Aabb::EMPTY;
        for c in b.corners() {
            exact.add_point(m.transform_point3(c));
        }
        // The corners' box is the tightest: transformed() is exactly it.
        assert!(
            placed.min.abs_diff_eq(exact.min, 1e-5),
            "{placed:?} {exact:?}"
        );
        assert!(
            placed.max.abs_diff_eq(exact.max, 1e-5),
            "{placed:?} {exact:?}"
        );
        assert!(Aabb::EMPTY.transformed(&m).is_empty());
        assert!(Aabb::EMPTY.grown(1.0).is_empty());
        assert!(placed.contains(&Aabb::EMPTY, 0.0));
        assert!(!Aabb::EMPTY.contains(&placed, 0.0));
    }

    /// A node swinging a box at arm's length a whole turn between two keys: the straight
    /// line between the sampled ends would miss most of the circle, the clip box holds it.
    #[test]
    fn a_clip_box_holds_a_fast_swing_between_its_keys() {
        let skeleton = Skeleton {
            parents: vec![NO_PARENT],
            rest: vec![Transform::IDENTITY],
            rest_weights: vec![vec![]],
        };
        let timeline = Timeline::new(vec![0.0, 0.5, 1.0]).unwrap();
        let turn = Track::new(
            0,
            0,
            &timeline,
            Interpolation::Linear,
            1,
            vec![
                Quat::IDENTITY,
                Quat::from_rotation_y(std::f32::consts::PI * 0.99),
                Quat::from_rotation_y(std::f32::consts::PI * 1.98),
            ],
        )
        .unwrap();
        let clips = [Clip::new(None, vec![timeline], vec![], vec![turn], vec![], vec![]).unwrap()];
        let boxes = [NodeBox {
            node: 0,
            aabb: Aabb::new(Vec3::new(0.9, -0.1, -0.1), Vec3::new(1.1, 0.1, 0.1)),
        }];
        let clip = clip_bounds(&skeleton, &clips, 0, &boxes);
        let mut pose = Pose::new(&skeleton, &[], &clips);
        for k in 0..=1000 {
            pose.sample(&skeleton, &clips, Some(0), k as f32 / 1000.0);
            pose.update_worlds(&skeleton);
            let now = posed_bounds(&boxes, pose.worlds());
            assert!(clip.contains(&now, 1e-6), "{k}: {now:?} outside {clip:?}");
        }
        // It reaches round the whole circle.
        assert!(
            clip.min.x < -1.0 && clip.max.z > 1.0 && clip.min.z < -1.0,
            "{clip:?}"
        );
        let times = clip_sample_times(&clips[0]);
        assert_eq!((times[0], *times.last().unwrap()), (0.0, 1.0));
        assert!(times.contains(&0.5));
        assert!(times
            .windows(2)
            .all(|w| w[1] > w[0] && w[1] - w[0] <= CLIP_SAMPLE_STEP + 1e-6));
    }
}
