//! One animated instance's buffers, allocated once and reused every frame.

use super::blend::blend;
use super::clip::Clip;
use super::hierarchy::{local_to_world, local_to_world_of};
use super::palette::{palette, palette_of};
use super::sample::{sample, sample_weights, ClipCursor};
use super::skeleton::{Skeleton, Skin};
use super::transform::Transform;
use glam::{Affine3A, Mat4};
use std::ops::Range;

/// Per-instance animation state: a key cursor per clip, local transforms and morph-target
/// weights, world matrices and a joint palette per skin. [`Pose::evaluate`] runs sample → local to world → palette without
/// allocating.
///
/// Every method takes the same `skeleton`, `skins` and `clips` that [`Pose::new`] was given;
/// node indices are marrow's (parent before child), clip indices index `clips`, and `None` for
/// a clip means the rest pose. Times are clip seconds, clamped to the keys by sampling.
#[derive(Clone, Debug)]
pub struct Pose {
    cursors: Vec<ClipCursor>,
    locals: Vec<Transform>,
    /// Each node's morph-target weights (empty lists for nodes without targets).
    weights: Vec<Vec<f32>>,
    worlds: Vec<Affine3A>,
    palettes: Vec<Vec<Mat4>>,
    /// What last wrote `locals` and `weights`, so the rest pose is restored only when that
    /// changes.
    locals_hold: Locals,
    /// The outgoing clip's locals and weights during a cross-fade.
    blend_from: Vec<Transform>,
    blend_from_weights: Vec<Vec<f32>>,
    /// Per clip, what its sampling can move.
    moving: Vec<Moving>,
    /// What `locals` held when `worlds` were last computed, and what `worlds` held when the
    /// palettes were: while both stay on one clip, only what that clip moves is computed again.
    worlds_hold: Locals,
    palettes_hold: Locals,
}

/// The nodes a clip's tracks drive, with every node below them, and the skins' joints among
/// them, as runs of consecutive indices. The rest stay in the rest pose whatever the time, so
/// their world and palette matrices are computed once when the clip starts playing.
#[derive(Clone, Debug)]
struct Moving {
    nodes: Vec<Range<usize>>,
    /// Per skin, runs of joint indices (in the skin's joint order).
    joints: Vec<Vec<Range<usize>>>,
}

impl Moving {
    fn new(skeleton: &Skeleton, skins: &[Skin], clip: &Clip) -> Self {
        let mut moves = vec![false; skeleton.len()];
        let driven = clip.translations().iter().map(|t| t.node());
        let driven = driven.chain(clip.rotations().iter().map(|t| t.node()));
        for node in driven.chain(clip.scales().iter().map(|t| t.node())) {
            moves[node as usize] = true;
        }
        // Parents come first, so one pass carries motion down every chain.
        for i in 0..moves.len() {
            let parent = skeleton.parents[i];
            if parent != super::NO_PARENT && moves[parent as usize] {
                moves[i] = true;
            }
        }
        Self {
            joints: skins
                .iter()
                .map(|s| runs(s.joints.iter().map(|&j| moves[j as usize])))
                .collect(),
            nodes: runs(moves.into_iter()),
        }
    }
}

/// The runs of consecutive indices whose flag is set.
fn runs(flags: impl Iterator<Item = bool>) -> Vec<Range<usize>> {
    let mut out: Vec<Range<usize>> = Vec::new();
    for (i, set) in flags.enumerate() {
        match out.last_mut() {
            Some(run) if set && run.end == i => run.end = i + 1,
            _ if set => out.push(i..i + 1),
            _ => {}
        }
    }
    out
}

/// One morph-target weight set by hand in place of the sampled one ([`Pose::override_weights`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WeightOverride {
    /// The node, in marrow's order.
    pub node: usize,
    /// The target, in its mesh's order.
    pub target: usize,
    /// What the target's weight is instead.
    pub weight: f32,
}

/// What a [`Pose`]'s local transforms hold (and, for its worlds and palettes, what the locals
/// held when they were computed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Locals {
    /// The rest pose.
    Rest,
    /// The rest pose overwritten by the tracks of this clip.
    Clip(usize),
    /// Written by more than one clip's sampling (a cross-fade writes every local; overridden
    /// weights): the next sampling starts from the rest pose, and the next worlds and palettes
    /// are computed whole.
    Blended,
}

impl Pose {
    /// Allocates every buffer for one instance, holding the rest pose (worlds and palettes are
    /// identity until the first evaluation). Panics unless the skeleton is ordered parent
    /// first, every clip's nodes and every skin's joints are nodes of it, and every weight
    /// track has as many weights per key as its node's rest weights.
    pub fn new(skeleton: &Skeleton, skins: &[Skin], clips: &[Clip]) -> Self {
        assert!(
            skeleton.is_ordered(),
            "skeleton nodes must come parent first"
        );
        let nodes = skeleton.len();
        for clip in clips {
            assert!(clip.max_node().is_none_or(|n| (n as usize) < nodes));
            for track in clip.weights() {
                assert_eq!(
                    track.width(),
                    skeleton.rest_weights[track.node() as usize].len(),
                    "weight track of node {}",
                    track.node()
                );
            }
        }
        for skin in skins {
            assert!(skin.joints.iter().all(|&j| (j as usize) < nodes));
        }
        Self {
            cursors: clips.iter().map(ClipCursor::new).collect(),
            locals: skeleton.rest.clone(),
            weights: skeleton.rest_weights.clone(),
            worlds: vec![Affine3A::IDENTITY; nodes],
            palettes: skins
                .iter()
                .map(|s| vec![Mat4::IDENTITY; s.joints.len()])
                .collect(),
            locals_hold: Locals::Rest,
            blend_from: skeleton.rest.clone(),
            blend_from_weights: skeleton.rest_weights.clone(),
            moving: clips
                .iter()
                .map(|c| Moving::new(skeleton, skins, c))
                .collect(),
            // Nothing computed yet: the first update computes everything.
            worlds_hold: Locals::Blended,
            palettes_hold: Locals::Blended,
        }
    }

    /// Poses every node at `time` seconds of `clips[clip]` (the rest pose for `None`) and updates
    /// every skin's palette. `skeleton`, `skins` and `clips` must be the ones given to `new`; a
    /// clip index outside `clips` panics. Allocates nothing.
    pub fn evaluate(
        &mut self,
        skeleton: &Skeleton,
        skins: &[Skin],
        clips: &[Clip],
        clip: Option<usize>,
        time: f32,
    ) {
        self.sample(skeleton, clips, clip, time);
        self.update_worlds(skeleton);
        self.update_palettes(skins);
    }

    /// Like [`Pose::evaluate`], cross-fading from `from` (clip, time) to `to` by `weight`
    /// (0: `from` alone, 1: `to` alone; not clamped). Either side may be `None` (the rest pose)
    /// or the same clip at another time. Allocates nothing.
    pub fn evaluate_blend(
        &mut self,
        skeleton: &Skeleton,
        skins: &[Skin],
        clips: &[Clip],
        from: (Option<usize>, f32),
        to: (Option<usize>, f32),
        weight: f32,
    ) {
        self.sample_blend(skeleton, clips, from, to, weight);
        self.update_worlds(skeleton);
        self.update_palettes(skins);
    }

    /// The sampling stage of [`Pose::evaluate_blend`].
    pub fn sample_blend(
        &mut self,
        skeleton: &Skeleton,
        clips: &[Clip],
        from: (Option<usize>, f32),
        to: (Option<usize>, f32),
        weight: f32,
    ) {
        self.sample(skeleton, clips, from.0, from.1);
        self.blend_from.copy_from_slice(&self.locals);
        for (from, now) in self.blend_from_weights.iter_mut().zip(&self.weights) {
            from.copy_from_slice(now);
        }
        self.sample(skeleton, clips, to.0, to.1);
        blend(&self.blend_from, &mut self.locals, weight);
        for (from, to) in self.blend_from_weights.iter().zip(&mut self.weights) {
            for (a, b) in from.iter().zip(to.iter_mut()) {
                *b = a + (*b - a) * weight;
            }
        }
        // The blend overwrote every local, so the next sample must restore the rest pose.
        self.locals_hold = Locals::Blended;
    }

    /// The first of [`Pose::evaluate`]'s three stages, for callers that time them apart:
    /// local transforms and morph-target weights at `time` of `clips[clip]` (the rest pose for
    /// `None`). Properties the clip does not drive hold their rest values.
    pub fn sample(&mut self, skeleton: &Skeleton, clips: &[Clip], clip: Option<usize>, time: f32) {
        // A clip overwrites the same properties every frame, so the rest pose is restored only
        // when the clip changes.
        let wanted = clip.map_or(Locals::Rest, Locals::Clip);
        if self.locals_hold != Locals::Rest && self.locals_hold != wanted {
            self.locals.copy_from_slice(&skeleton.rest);
            for (now, rest) in self.weights.iter_mut().zip(&skeleton.rest_weights) {
                now.copy_from_slice(rest);
            }
        }
        if let Some(c) = clip {
            sample(&clips[c], time, &mut self.cursors[c], &mut self.locals);
            if !clips[c].weights().is_empty() {
                sample_weights(&clips[c], time, &mut self.cursors[c], &mut self.weights);
            }
        }
        self.locals_hold = wanted;
    }

    /// Puts `overrides` in place of the sampled morph-target weights, until the next
    /// sampling, which starts again from the rest weights (so an override taken away leaves
    /// nothing behind). Call between sampling and the stages after it; a node or target outside
    /// the skeleton's panics.
    pub fn override_weights(&mut self, overrides: &[WeightOverride]) {
        if overrides.is_empty() {
            return;
        }
        for o in overrides {
            self.weights[o.node][o.target] = o.weight;
        }
        self.locals_hold = Locals::Blended;
    }

    /// The second stage: world matrices from the sampled locals ([`local_to_world`]). While
    /// one clip plays, the nodes it cannot move keep the worlds computed when it started.
    pub fn update_worlds(&mut self, skeleton: &Skeleton) {
        match (self.locals_hold, self.worlds_hold) {
            (Locals::Clip(c), Locals::Clip(w)) if c == w => {
                for nodes in &self.moving[c].nodes {
                    let nodes = nodes.clone();
                    local_to_world_of(&skeleton.parents, &self.locals, &mut self.worlds, nodes);
                }
            }
            (Locals::Rest, Locals::Rest) => {}
            _ => local_to_world(&skeleton.parents, &self.locals, &mut self.worlds),
        }
        self.worlds_hold = self.locals_hold;
    }

    /// The third stage: every skin's palette from the world matrices ([`palette`]). While one
    /// clip plays, the joints it cannot move keep the matrices computed when it started.
    pub fn update_palettes(&mut self, skins: &[Skin]) {
        let playing = match (self.worlds_hold, self.palettes_hold) {
            (Locals::Clip(c), Locals::Clip(p)) if c == p => Some(&self.moving[c]),
            (Locals::Rest, Locals::Rest) => return,
            _ => None,
        };
        for (s, (skin, out)) in skins.iter().zip(&mut self.palettes).enumerate() {
            let (joints, ibm) = (&skin.joints, &skin.inverse_bind);
            match playing {
                Some(moving) => {
                    for which in &moving.joints[s] {
                        palette_of(joints, ibm, &self.worlds, out, which.clone());
                    }
                }
                None => palette(joints, ibm, &self.worlds, out),
            }
        }
        self.palettes_hold = self.worlds_hold;
    }

    /// Each node's local transform from the last sampling, one per node.
    pub fn locals(&self) -> &[Transform] {
        &self.locals
    }

    /// The morph-target weights of node `node` from the last sampling (empty for a node without
    /// morph targets); panics for a node outside the skeleton.
    pub fn weights(&self, node: usize) -> &[f32] {
        &self.weights[node]
    }

    /// Each node's world matrix (in the model's space) from the last [`Pose::update_worlds`],
    /// one per node.
    pub fn worlds(&self) -> &[Affine3A] {
        &self.worlds
    }

    /// The joint matrices of `skins[skin]` from the last [`Pose::update_palettes`], column-major,
    /// one per joint in the skin's joint order (what a vertex's joint indices name). Panics for a
    /// skin index outside `skins`.
    pub fn palette(&self, skin: usize) -> &[Mat4] {
        &self.palettes[skin]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::{Interpolation, Timeline, Track};
    use glam::{Quat, Vec3};

    #[test]
    fn overridden_weights_last_until_the_next_sampling() {
        let skeleton = Skeleton {
            parents: vec![crate::anim::NO_PARENT],
            rest: vec![Transform::IDENTITY],
            rest_weights: vec![vec![0.25, 0.5]],
        };
        let mut pose = Pose::new(&skeleton, &[], &[]);
        pose.sample(&skeleton, &[], None, 0.0);
        let lift = WeightOverride {
            node: 0,
            target: 1,
            weight: 0.9,
        };
        pose.override_weights(&[lift]);
        assert_eq!(pose.weights(0), [0.25, 0.9]);
        // Still held through a sampling that keeps the override, gone after one without.
        pose.sample(&skeleton, &[], None, 0.0);
        pose.override_weights(&[lift]);
        assert_eq!(pose.weights(0), [0.25, 0.9]);
        pose.sample(&skeleton, &[], None, 0.0);
        assert_eq!(pose.weights(0), [0.25, 0.5]);
    }

    #[test]
    fn switching_clips_restores_what_the_new_clip_does_not_drive() {
        let skeleton = Skeleton {
            parents: vec![crate::anim::NO_PARENT],
            rest: vec![Transform {
                translation: Vec3::new(1.0, 2.0, 3.0),
                ..Transform::IDENTITY
            }],
            rest_weights: vec![vec![]],
        };
        let tl = || Timeline::new(vec![0.0, 1.0]).unwrap();
        let moves = Track::new(
            0,
            0,
            &tl(),
            Interpolation::Linear,
            1,
            vec![Vec3::ZERO, Vec3::X],
        )
        .unwrap();
        let turns = Track::new(
            0,
            0,
            &tl(),
            Interpolation::Step,
            1,
            vec![Quat::from_rotation_y(1.0); 2],
        )
        .unwrap();
        let clips = [
            Clip::new(None, vec![tl()], vec![moves], vec![], vec![], vec![]).unwrap(),
            Clip::new(None, vec![tl()], vec![], vec![turns], vec![], vec![]).unwrap(),
        ];
        let mut pose = Pose::new(&skeleton, &[], &clips);
        pose.evaluate(&skeleton, &[], &clips, Some(0), 1.0);
        assert_eq!(pose.locals()[0].translation, Vec3::X);
        pose.evaluate(&skeleton, &[], &clips, Some(1), 0.5);
        assert_eq!(pose.locals()[0].translation, Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(pose.locals()[0].rotation, Quat::from_rotation_y(1.0));
        pose.evaluate(&skeleton, &[], &clips, None, 0.5);
        assert_eq!(pose.locals()[0], skeleton.rest[0]);
        // Halfway through a fade from "moves" at 1 s to "turns": half the move, half the turn.
        pose.evaluate_blend(&skeleton, &[], &clips, (Some(0), 1.0), (Some(1), 0.0), 0.5);
        let halfway = pose.locals()[0];
        assert!(
            halfway
                .translation
                .abs_diff_eq(Vec3::new(1.0, 1.0, 1.5), 1e-6),
            "{halfway:?}"
        );
        assert!(halfway
            .rotation
            .abs_diff_eq(Quat::from_rotation_y(0.5), 1e-6));
        // After a blend, a plain evaluation starts again from the rest pose.
        pose.evaluate(&skeleton, &[], &clips, Some(1), 0.5);
        assert_eq!(pose.locals()[0].translation, Vec3::new(1.0, 2.0, 3.0));
    }
}
