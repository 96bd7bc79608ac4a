//! Pose fidelity between two files of one character (say, before and after an optimiser such
//! as gltfpack): every clip of the first sampled at its keys, the second's keys and midway
//! between them, and the largest deviation of a joint's world position and of a skinned vertex
//! from its counterpart in the second, relative to the model's size.
//!
//! Owns how clips, joints and vertices of the two files are paired and what a difference is
//! measured against. Evaluates poses only through [`crate::evaluate::cpu_pose`]; knows nothing
//! of Vulkan, files or printing.

use crate::evaluate::{cpu_pose, PoseReport};
use crate::model::Model;
use glam::Vec3;
use serde::Serialize;

/// Why two models cannot be compared: one line saying what differs.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum DiffError {
    /// The clip asked for is not in the first model.
    #[error("{model}: no clip '{wanted}' (clips: {clips})")]
    NoClip {
        model: String,
        wanted: String,
        clips: String,
    },
    /// A clip of the first model has no counterpart in the second.
    #[error("clips differ: {0}")]
    Clips(String),
    /// The skeletons are not the same joints.
    #[error("skeletons differ: {0}")]
    Skeleton(String),
}

/// How the things of the first model were paired with the second's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pairing {
    /// By their names in the files.
    Name,
    /// By their index in the files (some have no name).
    Index,
}

/// Where the largest deviation of one kind occurs.
#[derive(Clone, Debug, Serialize)]
pub struct Worst {
    /// Distance over the model's size.
    pub deviation: f32,
    /// Distance in the model's units.
    pub distance: f32,
    /// Clip seconds.
    pub time: f32,
    /// The joint's node index in the first file, or the vertex's index among every vertex of
    /// the first file's meshes (in the pose report's order).
    pub index: usize,
    /// The joint's name, or the vertex's place (`mesh NAME primitive P vertex V`).
    pub what: String,
}

/// One clip of the first model against its counterpart.
#[derive(Clone, Debug, Serialize)]
pub struct ClipDiff {
    /// The clip's name in the first file; `None` where unnamed or the models have no clips.
    pub clip: Option<String>,
    /// Its index in the first file, and its counterpart's in the second; `None` without clips
    /// (the rest poses are compared).
    pub index: Option<usize>,
    pub other_index: Option<usize>,
    /// Times compared.
    pub samples: usize,
    pub joint: Option<Worst>,
    pub vertex: Option<Worst>,
}

impl ClipDiff {
    /// The clip in words: its name, `#I` unnamed, `rest` without clips.
    pub fn label(&self) -> String {
        match (&self.clip, self.index) {
            (Some(name), _) => name.clone(),
            (None, Some(i)) => format!("#{i}"),
            (None, None) => "rest".into(),
        }
    }

    /// The larger of its joint and vertex deviations.
    pub fn largest(&self) -> f32 {
        [&self.joint, &self.vertex]
            .into_iter()
            .flatten()
            .map(|w| w.deviation)
            .fold(0.0, f32::max)
    }
}

/// Two models' poses compared.
#[derive(Clone, Debug, Serialize)]
pub struct PoseDiff {
    /// The bounding-box diagonal of the first model's vertices at rest (of its joints where it
    /// has no vertices): what deviations are relative to.
    pub size: f32,
    pub clips_paired_by: Pairing,
    pub joints_paired_by: Pairing,
    /// The joints compared: every joint of every skin (none in a model without skins, whose
    /// vertices alone are compared).
    pub joints: usize,
    /// Vertices of every mesh in each model.
    pub vertices: usize,
    pub other_vertices: usize,
    /// The farthest any vertex of the first model lies from its counterpart at rest, relative to
    /// the size: how well vertices were paired.
    pub farthest_pairing: f32,
    pub clips: Vec<ClipDiff>,
}

impl PoseDiff {
    /// The largest deviation of any clip, and that clip.
    pub fn largest(&self) -> (f32, Option<&ClipDiff>) {
        self.clips
            .iter()
            .map(|c| (c.largest(), Some(c)))
            .fold((0.0, None), |a, b| if b.0 > a.0 { b } else { a })
    }
}

/// Compares the poses of `b` with those of `a`, every clip of `a` or the one `clip` names (a
/// name, else an index).
///
/// Clips pair by name where every clip compared has one found in `b`, else by index; joints
/// (every skin's) likewise by node name, else by node index; each vertex of `a` pairs with the nearest vertex of `b` at rest, because optimisers
/// reorder, weld and quantise vertices, so that neither indices nor counts need agree.
pub fn compare(a: &Model, b: &Model, clip: Option<&str>) -> Result<PoseDiff, DiffError> {
    let (clips, clips_paired_by) = pair_clips(a, b, clip)?;
    let (joints, joints_paired_by) = pair_joints(a, b)?;
    let rest_a = cpu_pose(a, None, 0.0);
    let rest_b = cpu_pose(b, None, 0.0);
    let (va, vb) = (positions(&rest_a), positions(&rest_b));
    let places = vertex_places(&rest_a);
    let size = match diagonal(&va) {
        d if d > 0.0 => d,
        _ => diagonal(
            &joints
                .iter()
                .map(|&(j, _)| translation(&rest_a, j))
                .collect::<Vec<_>>(),
        ),
    };
    let size = if size > 0.0 { size } else { 1.0 };
    let pairs = if vb.is_empty() {
        Vec::new()
    } else {
        pair_vertices(&va, &vb)
    };
    let farthest_pairing = pairs
        .iter()
        .enumerate()
        .map(|(i, &j)| va[i].distance(vb[j]))
        .fold(0.0, f32::max)
        / size;
    let mut out = Vec::new();
    for (ca, cb) in clips {
        let times = sample_times(a, ca, b, cb);
        let mut diff = ClipDiff {
            clip: ca.and_then(|c| a.clips[c].name().map(str::to_string)),
            index: ca,
            other_index: cb,
            samples: times.len(),
            joint: None,
            vertex: None,
        };
        for &t in &times {
            let (pa, pb) = (cpu_pose(a, ca, t), cpu_pose(b, cb, t));
            for &(ja, jb) in &joints {
                let distance = translation(&pa, ja).distance(translation(&pb, jb));
                keep_worst(&mut diff.joint, distance, size, t, ja, || {
                    pa.nodes[ja]
                        .name
                        .clone()
                        .unwrap_or_else(|| format!("node {ja}"))
                });
            }
            let (qa, qb) = (positions(&pa), positions(&pb));
            for (i, &j) in pairs.iter().enumerate() {
                keep_worst(&mut diff.vertex, qa[i].distance(qb[j]), size, t, i, || {
                    places[i].clone()
                });
            }
        }
        out.push(diff);
    }
    Ok(PoseDiff {
        size,
        clips_paired_by,
        joints_paired_by,
        joints: joints.len(),
        vertices: va.len(),
        other_vertices: vb.len(),
        farthest_pairing,
        clips: out,
    })
}

fn keep_worst(
    worst: &mut Option<Worst>,
    distance: f32,
    size: f32,
    time: f32,
    index: usize,
    what: impl FnOnce() -> String,
) {
    if worst.as_ref().is_none_or(|w| distance > w.distance) {
        *worst = Some(Worst {
            deviation: distance / size,
            distance,
            time,
            index,
            what: what(),
        });
    }
}

/// The clips of `a` to compare, each with its counterpart in `b`; `[(None, None)]` when `a` has
/// none (the rest poses are compared).
#[allow(clippy::type_complexity)]
fn pair_clips(
    a: &Model,
    b: &Model,
    wanted: Option<&str>,
) -> Result<(Vec<(Option<usize>, Option<usize>)>, Pairing), DiffError> {
    let chosen: Vec<usize> = match wanted {
        None => (0..a.clips.len()).collect(),
        Some(w) => {
            let found = a
                .clips
                .iter()
                .position(|c| c.name() == Some(w))
                .or_else(|| w.parse().ok().filter(|&i| i < a.clips.len()));
            match found {
                Some(i) => vec![i],
                None => {
                    return Err(DiffError::NoClip {
                        model: a.name.clone(),
                        wanted: w.to_string(),
                        clips: clip_names(a),
                    })
                }
            }
        }
    };
    if chosen.is_empty() {
        return Ok((vec![(None, None)], Pairing::Index));
    }
    let by_name: Option<Vec<(Option<usize>, Option<usize>)>> = chosen
        .iter()
        .map(|&i| {
            let name = a.clips[i].name()?;
            let j = b.clips.iter().position(|c| c.name() == Some(name))?;
            Some((Some(i), Some(j)))
        })
        .collect();
    if let Some(pairs) = by_name {
        return Ok((pairs, Pairing::Name));
    }
    if let Some(&beyond) = chosen.iter().find(|&&i| i >= b.clips.len()) {
        return Err(DiffError::Clips(format!(
            "{} has no clip named like {} clip {}, nor a clip {beyond} ({} has {} clips: {})",
            b.name,
            a.name,
            a.clips[beyond]
                .name()
                .map_or(format!("#{beyond}"), |n| format!("'{n}'")),
            b.name,
            b.clips.len(),
            clip_names(b)
        )));
    }
    Ok((
        chosen.iter().map(|&i| (Some(i), Some(i))).collect(),
        Pairing::Index,
    ))
}

fn clip_names(model: &Model) -> String {
    if model.clips.is_empty() {
        return "none".into();
    }
    model
        .clips
        .iter()
        .enumerate()
        .map(|(i, c)| c.name().map_or(format!("#{i}"), str::to_string))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The nodes compared, as file indices: every skin's joints. (Rigid and morphed meshes are
/// compared by their vertices alone: optimisers merge and add plain nodes freely.)
fn joint_nodes(model: &Model) -> Vec<usize> {
    let mut nodes: Vec<usize> = model
        .skins
        .iter()
        .flat_map(|s| &s.joints)
        .map(|&j| model.nodes[j as usize].source as usize)
        .collect();
    nodes.sort_unstable();
    nodes.dedup();
    nodes
}

/// Each joint of `a` with its counterpart in `b` (file node indices): by name where every
/// joint of `a` has one, else by index.
#[allow(clippy::type_complexity)]
fn pair_joints(a: &Model, b: &Model) -> Result<(Vec<(usize, usize)>, Pairing), DiffError> {
    let (ja, jb) = (joint_nodes(a), joint_nodes(b));
    let name = |m: &Model, source: usize| {
        m.nodes
            .iter()
            .find(|n| n.source as usize == source)
            .and_then(|n| n.name.clone())
    };
    let names_a: Option<Vec<String>> = ja.iter().map(|&j| name(a, j)).collect();
    let pairs: Vec<(usize, usize)>;
    let pairing;
    if let Some(names_a) = names_a {
        let names_b: Vec<Option<String>> = jb.iter().map(|&j| name(b, j)).collect();
        let mut missing = Vec::new();
        let mut found = Vec::new();
        for (&j, n) in ja.iter().zip(&names_a) {
            match names_b.iter().position(|m| m.as_deref() == Some(n)) {
                Some(k) => found.push((j, jb[k])),
                None => missing.push(format!("'{n}'")),
            }
        }
        if !missing.is_empty() {
            let more = missing.len().saturating_sub(3);
            missing.truncate(3);
            return Err(DiffError::Skeleton(format!(
                "{} has no joint {}{} of {}",
                b.name,
                missing.join(", "),
                if more > 0 {
                    format!(" (and {more} more)")
                } else {
                    String::new()
                },
                a.name
            )));
        }
        pairs = found;
        pairing = Pairing::Name;
    } else {
        if ja != jb {
            return Err(DiffError::Skeleton(format!(
                "{} has unnamed joints and {} other joint nodes ({} joints against {})",
                a.name,
                b.name,
                ja.len(),
                jb.len()
            )));
        }
        pairs = ja.iter().map(|&j| (j, j)).collect();
        pairing = Pairing::Index;
    }
    if ja.len() != jb.len() {
        return Err(DiffError::Skeleton(format!(
            "{} has {} joints, {} has {}",
            a.name,
            ja.len(),
            b.name,
            jb.len()
        )));
    }
    Ok((pairs, pairing))
}

fn translation(pose: &PoseReport, node: usize) -> Vec3 {
    let w = &pose.nodes[node].world;
    Vec3::new(w[12], w[13], w[14])
}

/// Every vertex of every mesh, in the report's order.
fn positions(pose: &PoseReport) -> Vec<Vec3> {
    pose.meshes
        .iter()
        .flat_map(|m| m.positions.iter().map(|&p| Vec3::from(p)))
        .collect()
}

/// Where each vertex of [`positions`] is, in words.
fn vertex_places(pose: &PoseReport) -> Vec<String> {
    pose.meshes
        .iter()
        .flat_map(|m| {
            let mesh = m
                .name
                .clone()
                .unwrap_or_else(|| format!("of node {}", m.node));
            (0..m.positions.len())
                .map(move |v| format!("mesh {mesh} primitive {} vertex {v}", m.primitive))
        })
        .collect()
}

fn diagonal(points: &[Vec3]) -> f32 {
    if points.is_empty() {
        return 0.0;
    }
    let (lo, hi) = points
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(l, h), &p| (l.min(p), h.max(p)));
    (hi - lo).length()
}

/// For each point of `from`, the index of the nearest point of `to` (not empty), preferring
/// the same index where it is as near: a sweep along x over `to` sorted by x.
fn pair_vertices(from: &[Vec3], to: &[Vec3]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..to.len()).collect();
    order.sort_by(|&i, &j| to[i].x.total_cmp(&to[j].x));
    from.iter()
        .enumerate()
        .map(|(i, &p)| {
            let start = order.partition_point(|&k| to[k].x < p.x);
            let mut best = (f32::INFINITY, usize::MAX);
            let mut consider = |k: usize| {
                let d = p.distance_squared(to[k]);
                if d < best.0 || (d == best.0 && k < best.1) {
                    best = (d, k);
                }
                let dx = to[k].x - p.x;
                dx * dx <= best.0
            };
            for &k in &order[start..] {
                if !consider(k) {
                    break;
                }
            }
            for &k in order[..start].iter().rev() {
                if !consider(k) {
                    break;
                }
            }
            if i < to.len() && p.distance_squared(to[i]) <= best.0 {
                i
            } else {
                best.1
            }
        })
        .collect()
}

/// Every key time of both clips, and the midpoints between neighbours (where interpolation
/// differs most): `[0]` without a clip.
fn sample_times(a: &Model, ca: Option<usize>, b: &Model, cb: Option<usize>) -> Vec<f32> {
    let keys = |m: &Model, c: Option<usize>| -> Vec<f32> {
        c.map_or_else(Vec::new, |c| {
            m.clips[c]
                .timelines()
                .iter()
                .flat_map(|t| t.times().iter().copied())
                .collect()
        })
    };
    let mut keys: Vec<f32> = keys(a, ca).into_iter().chain(keys(b, cb)).collect();
    keys.push(0.0);
    keys.sort_by(f32::total_cmp);
    keys.dedup_by(|x, y| (*x - *y).abs() <= 1e-6 * y.abs().max(1.0));
    let mut times = Vec::with_capacity(keys.len() * 2);
    for pair in keys.windows(2) {
        times.push(pair[0]);
        times.push(0.5 * (pair[0] + pair[1]));
    }
    times.extend(keys.last());
    times
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertices_pair_with_the_nearest_preferring_their_own_index() {
        let to = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(5.0, 1.0, 0.0),
        ];
        let from = [
            Vec3::new(5.0, 0.9, 0.0),
            Vec3::new(0.9, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(-3.0, 0.0, 0.0),
        ];
        assert_eq!(pair_vertices(&from, &to), [3, 1, 2, 0]);
        let brute: Vec<usize> = from
            .iter()
            .map(|p| {
                (0..to.len())
                    .min_by(|&i, &j| p.distance(to[i]).total_cmp(&p.distance(to[j])))
                    .unwrap()
            })
            .collect();
        assert_eq!(brute[..2], pair_vertices(&from, &to)[..2]);
    }
}
