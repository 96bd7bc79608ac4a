//! A model's bounds that hold while it animates, built once from its scene data (at import, for
//! every format alike): a box per node in that node's space around every vertex it moves, the
//! rest pose's box, and each clip's box over all its times.

use super::Model;
use crate::anim::{clip_bounds, posed_bounds, Aabb, Interpolation, NodeBox, Pose};

/// Where a model's drawn vertices can be (model space: metres, Y up), for any pose its clips
/// give: see [`ModelBounds::of`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelBounds {
    /// One box per node that moves vertices of the default scene, in that node's space, in
    /// node order: for a joint, around every vertex it influences taken through its inverse
    /// bind matrix; for a rigid mesh's node, around its mesh. Placed by a pose's world matrices
    /// ([`crate::anim::posed_bounds`]) they hold that pose's morphed and linear-blend-skinned
    /// vertices, with every morph target's weight anywhere between 0, 1 and the weights the
    /// rest pose and the clips give.
    pub nodes: Vec<NodeBox>,
    /// The rest pose's box (placed [`ModelBounds::nodes`]); empty without vertices.
    pub rest: Aabb,
    /// Per clip of [`Model::clips`], same index: the box over every time of the clip
    /// ([`crate::anim::clip_bounds`]).
    pub clips: Vec<Aabb>,
}

impl ModelBounds {
    /// The bounds of `model`'s default scene ([`Model::drawn_nodes`]). Each vertex is taken as
    /// a box, its position plus each morph target's delta times any weight in the target's
    /// range, and that box is carried into the space of every joint with a weight on it.
    pub fn of(model: &Model) -> Self {
        let nodes = node_boxes(model);
        let mut pose = Pose::new(&model.skeleton, &[], &model.clips);
        pose.sample(&model.skeleton, &model.clips, None, 0.0);
        pose.update_worlds(&model.skeleton);
        let rest = posed_bounds(&nodes, pose.worlds());
        let clips = (0..model.clips.len())
            .map(|c| clip_bounds(&model.skeleton, &model.clips, c, &nodes))
            .collect();
        Self { nodes, rest, clips }
    }

    /// The box over `clip` (the rest pose for `None`).
    pub fn clip(&self, clip: Option<usize>) -> Aabb {
        clip.map_or(self.rest, |c| self.clips[c])
    }

    /// The box over the rest pose and every time of every clip: where the model's vertices can
    /// be whatever it plays.
    pub fn animated(&self) -> Aabb {
        self.clips
            .iter()
            .fold(self.rest, |all, clip| all.union(*clip))
    }

    /// The node box with the longest diagonal, if any.
    pub fn largest_node(&self) -> Option<&NodeBox> {
        self.nodes
            .iter()
            .max_by(|a, b| a.aabb.size().length().total_cmp(&b.aabb.size().length()))
    }
}

fn node_boxes(model: &Model) -> Vec<NodeBox> {
    let mut boxes = vec![Aabb::EMPTY; model.nodes.len()];
    let drawn = model.drawn_nodes();
    for (n, node) in model.nodes.iter().enumerate() {
        let (Some(mesh), true) = (node.mesh, drawn[n]) else {
            continue;
        };
        let ranges = weight_ranges(model, n);
        for prim in &model.meshes[mesh as usize].primitives {
            for v in 0..prim.vertex_count() {
                let mut vertex = Aabb::new(prim.positions[v], prim.positions[v]);
                for (target, &(low, high)) in prim.morph_targets.iter().zip(&ranges) {
                    if let Some(deltas) = &target.positions {
                        let (a, b) = (deltas[v] * low, deltas[v] * high);
                        vertex.min += a.min(b);
                        vertex.max += a.max(b);
                    }
                }
                let Some(skin) = node.skin else {
                    boxes[n] = boxes[n].union(vertex);
                    continue;
                };
                let skin = &model.skins[skin as usize];
                for set in &prim.influences {
                    for (&j, &w) in set.joints[v].iter().zip(&set.weights[v]) {
                        if w > 0.0 {
                            let joint = skin.joints[j as usize] as usize;
                            let placed = vertex.transformed(&skin.inverse_bind[j as usize]);
                            boxes[joint] = boxes[joint].union(placed);
                        }
                    }
                }
            }
        }
    }
    (0u32..)
        .zip(boxes)
        .filter(|(_, b)| !b.is_empty())
        .map(|(node, aabb)| NodeBox { node, aabb })
        .collect()
}

/// For each morph target of node `n`'s mesh, the lowest and highest weight it can take: 0 and 1
/// (the viewer's sliders), the rest weight, and every value a clip's weight track can reach
/// (a CUBICSPLINE segment stays inside its Bézier control points).
fn weight_ranges(model: &Model, n: usize) -> Vec<(f32, f32)> {
    let mut ranges: Vec<(f32, f32)> = model.skeleton.rest_weights[n]
        .iter()
        .map(|&w| (w.min(0.0), w.max(1.0)))
        .collect();
    let mut widen = |i: usize, w: f32| {
        if let Some(r) = ranges.get_mut(i) {
            *r = (r.0.min(w), r.1.max(w));
        }
    };
    for clip in &model.clips {
        for track in clip.weights().iter().filter(|t| t.node() as usize == n) {
            let width = track.width();
            let v = track.values();
            let times = clip.timelines()[track.timeline()].times();
            match track.interpolation() {
                Interpolation::CubicSpline => {
                    for (k, &t) in times.iter().enumerate() {
                        let key = 3 * k * width;
                        let dt_in = if k > 0 { t - times[k - 1] } else { 0.0 };
                        let dt_out = times.get(k + 1).map_or(0.0, |&next| next - t);
                        for i in 0..width {
                            let value = v[key + width + i];
                            widen(i, value);
                            widen(i, value - v[key + i] * dt_in / 3.0);
                            widen(i, value + v[key + 2 * width + i] * dt_out / 3.0);
                        }
                    }
                }
                _ => {
                    for (k, &w) in v.iter().enumerate() {
                        widen(k % width, w);
                    }
                }
            }
        }
    }
    ranges
}

impl Model {
    /// Recomputes [`Model::bounds`] after its meshes, skins, nodes or clips changed.
    pub fn update_bounds(&mut self) {
        self.bounds = ModelBounds::of(self);
    }

    /// Nodes the default scene draws: its roots and everything below them, one flag per node.
    pub fn drawn_nodes(&self) -> Vec<bool> {
        let mut drawn = vec![false; self.nodes.len()];
        for &r in &self.scene_roots {
            drawn[r as usize] = true;
        }
        // Parents come first, so one forward pass reaches every descendant.
        for i in 0..self.nodes.len() {
            let p = self.skeleton.parents[i];
            if p != crate::anim::NO_PARENT && drawn[p as usize] {
                drawn[i] = true;
            }
        }
        drawn
    }
}
