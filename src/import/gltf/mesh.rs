//! Meshes: vertex streams, influences, indices and topology, validated and normalised.

use super::accessor::{accessor_place, Accept, Data};
use crate::import::geometry::face_normals;
use crate::import::influences::{influence_sets, keep_strongest, Weights, MAX_INFLUENCES};
use crate::import::{Fault, Result};
use crate::model::{InfluenceSet, Material, Mesh, MorphTarget, Primitive, Topology};
use glam::{Vec2, Vec3, Vec4};
use gltf::accessor::Dimensions;
use gltf::mesh::{Mode, Semantic};

/// The primitives of `mesh`, each validated and normalised; `materials` (the file's, imported)
/// say which set a normal map's generated tangents follow.
pub(super) fn build(
    data: &Data,
    mesh: &gltf::Mesh,
    materials: &[Material],
    notes: &mut Vec<String>,
) -> Result<Mesh> {
    let primitives = mesh
        .primitives()
        .map(|p| {
            primitive(
                data,
                &p,
                materials,
                &format!("meshes[{}].primitives[{}]", mesh.index(), p.index()),
                notes,
            )
        })
        .collect::<Result<Vec<_>>>()?;
    let place = format!("meshes[{}]", mesh.index());
    let targets = primitives.first().map_or(0, |p| p.morph_targets.len());
    if let Some(p) = primitives
        .iter()
        .position(|p| p.morph_targets.len() != targets)
    {
        return Err(Fault::new(
            format!("{place}.primitives[{p}]"),
            format!(
                "{} morph targets, but primitive 0 has {targets} (all primitives of a mesh need the same number)",
                primitives[p].morph_targets.len()
            ),
        ));
    }
    let weights = match mesh.weights() {
        None => vec![0.0; targets],
        Some(w) => checked_weights(w, targets, &format!("{place}.weights"), "the mesh has")?,
    };
    Ok(Mesh {
        name: mesh.name().map(str::to_string),
        primitives,
        target_names: target_names(mesh, targets, &place, notes),
        weights,
    })
}

/// Morph-target weights given at `place` (a mesh's or a node's `weights`), checked to be
/// finite and one per target (`owner` says whose targets, for the message).
pub(super) fn checked_weights(
    weights: &[f32],
    targets: usize,
    place: &str,
    owner: &str,
) -> Result<Vec<f32>> {
    if weights.len() != targets {
        return Err(Fault::new(
            place,
            format!(
                "{} weights, but {owner} {targets} morph targets",
                weights.len()
            ),
        ));
    }
    match weights.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(Fault::new(
            format!("{place}[{i}]"),
            format!("is {} (weights must be finite)", weights[i]),
        )),
        None => Ok(weights.to_vec()),
    }
}

/// The targets' names from `extras.targetNames` (the convention Blender and three.js share),
/// or none; a list that does not fit is left out with a note, since names only label.
fn target_names(
    mesh: &gltf::Mesh,
    targets: usize,
    place: &str,
    notes: &mut Vec<String>,
) -> Vec<String> {
    let Some(extras) = mesh.extras() else {
        return Vec::new();
    };
    let names = serde_json::from_str::<serde_json::Value>(extras.get())
        .ok()
        .and_then(|v| v.get("targetNames").cloned());
    let Some(names) = names else {
        return Vec::new();
    };
    let list: Option<Vec<String>> = names
        .as_array()
        .and_then(|a| a.iter().map(|n| n.as_str().map(str::to_string)).collect());
    match list {
        Some(list) if list.len() == targets => list,
        _ => {
            notes.push(format!(
                "{place}.extras.targetNames: ignored (not a list of {targets} strings)"
            ));
            Vec::new()
        }
    }
}

/// The primitive's morph targets, each stream checked to have one finite delta per vertex.
fn morph_targets(
    data: &Data,
    primitive: &gltf::Primitive,
    vertices: usize,
    place: &str,
) -> Result<Vec<MorphTarget>> {
    primitive
        .morph_targets()
        .enumerate()
        .map(|(t, target)| {
            let stream = |accessor: Option<gltf::Accessor>, name: &str, accept| {
                let Some(a) = accessor else {
                    return Ok(None);
                };
                let at = format!("{place}.targets[{t}].{name}");
                let deltas = data.floats::<3>(&a, &at, Dimensions::Vec3, accept)?;
                if deltas.len() != vertices {
                    return Err(Fault::new(
                        accessor_place(&at, &a),
                        format!("{} elements, but POSITION has {vertices}", deltas.len()),
                    ));
                }
                Ok(Some(deltas.into_iter().map(Vec3::from).collect()))
            };
            Ok(MorphTarget {
                positions: stream(target.positions(), "POSITION", Accept::PositionDelta)?,
                normals: stream(target.normals(), "NORMAL", Accept::Direction)?,
                tangents: stream(target.tangents(), "TANGENT", Accept::Direction)?,
            })
        })
        .collect()
}

fn primitive(
    data: &Data,
    primitive: &gltf::Primitive,
    materials: &[Material],
    place: &str,
    notes: &mut Vec<String>,
) -> Result<Primitive> {
    let attribute = |name: &str| format!("{place}.attributes.{name}");
    let position_accessor = primitive
        .get(&Semantic::Positions)
        .ok_or_else(|| Fault::new(format!("{place}.attributes"), "no POSITION attribute"))?;
    let positions: Vec<Vec3> = data
        .floats::<3>(
            &position_accessor,
            &attribute("POSITION"),
            Dimensions::Vec3,
            Accept::Position,
        )?
        .into_iter()
        .map(Vec3::from)
        .collect();
    let vertices = positions.len();
    let same_count = |name: &str, n: usize| {
        if n == vertices {
            Ok(())
        } else {
            Err(Fault::new(
                attribute(name),
                format!("{n} elements, but POSITION has {vertices}"),
            ))
        }
    };

    let normals = match primitive.get(&Semantic::Normals) {
        Some(a) => {
            let n = data.floats::<3>(
                &a,
                &attribute("NORMAL"),
                Dimensions::Vec3,
                Accept::Direction,
            )?;
            same_count("NORMAL", n.len())?;
            Some(n.into_iter().map(Vec3::from).collect::<Vec<_>>())
        }
        None => None,
    };
    let uv_set = |set: u32| match primitive.get(&Semantic::TexCoords(set)) {
        Some(a) => {
            let name = format!("TEXCOORD_{set}");
            let uv = data.floats::<2>(&a, &attribute(&name), Dimensions::Vec2, Accept::TexCoord)?;
            same_count(&name, uv.len())?;
            Ok(Some(uv.into_iter().map(Vec2::from).collect::<Vec<_>>()))
        }
        None => Ok(None),
    };
    let uvs = uv_set(0)?;
    let uvs1 = uv_set(1)?;

    let tangents = match primitive.get(&Semantic::Tangents) {
        Some(a) => {
            let t = data.floats::<4>(
                &a,
                &attribute("TANGENT"),
                Dimensions::Vec4,
                Accept::Direction,
            )?;
            same_count("TANGENT", t.len())?;
            Some(t.into_iter().map(Vec4::from).collect::<Vec<_>>())
        }
        None => None,
    };

    let mut influences = Vec::new();
    for set in 0.. {
        let joints = primitive.get(&Semantic::Joints(set));
        let weights = primitive.get(&Semantic::Weights(set));
        let (j, w) = match (joints, weights) {
            (None, None) => break,
            (Some(j), Some(w)) => (j, w),
            (Some(_), None) => {
                return Err(Fault::new(
                    attribute(&format!("JOINTS_{set}")),
                    format!("has no matching WEIGHTS_{set}"),
                ))
            }
            (None, Some(_)) => {
                return Err(Fault::new(
                    attribute(&format!("WEIGHTS_{set}")),
                    format!("has no matching JOINTS_{set}"),
                ))
            }
        };
        let jname = format!("JOINTS_{set}");
        let wname = format!("WEIGHTS_{set}");
        let joints =
            data.uints::<4>(&j, &attribute(&jname), Dimensions::Vec4, Accept::SmallUint)?;
        let weights = data.floats::<4>(
            &w,
            &attribute(&wname),
            Dimensions::Vec4,
            Accept::FloatOrUnorm,
        )?;
        same_count(&jname, joints.len())?;
        same_count(&wname, weights.len())?;
        if let Some((v, w)) = weights
            .iter()
            .enumerate()
            .find(|(_, w)| w.iter().any(|&x| x < 0.0))
        {
            return Err(Fault::new(
                attribute(&wname),
                format!("vertex {v} has a negative weight: {w:?}"),
            ));
        }
        influences.push(InfluenceSet {
            joints: joints.iter().map(|j| j.map(|x| x as u16)).collect(),
            weights,
        });
    }
    normalise_weights(&mut influences, &attribute("WEIGHTS_0"))?;
    if influences.len() > MAX_INFLUENCES / 4 {
        influences = strongest_influences(&influences, place, notes);
    }

    let topology_and_indices = {
        let indices = match primitive.indices() {
            Some(a) => {
                let iplace = format!("{place}.indices");
                let raw = data.uints::<1>(&a, &iplace, Dimensions::Scalar, Accept::Uint)?;
                if let Some((i, bad)) = raw
                    .iter()
                    .enumerate()
                    .find(|(_, x)| x[0] as usize >= vertices)
                {
                    return Err(Fault::new(
                        accessor_place(&iplace, &a),
                        format!("index {i} is {}, but there are {vertices} vertices", bad[0]),
                    ));
                }
                Some(raw.into_iter().map(|x| x[0]).collect::<Vec<u32>>())
            }
            None => None,
        };
        expand(primitive.mode(), indices, vertices, place)?
    };
    let (topology, indices) = topology_and_indices;

    let (normals, normals_generated) = match normals {
        Some(n) => (n, false),
        None => (face_normals(&positions, topology, indices.as_deref()), true),
    };
    // Normal maps need tangents; glTF says to generate them with MikkTSpace when absent, from
    // the set the normal texture reads.
    let normal_set = primitive
        .material()
        .index()
        .and_then(|k| materials.get(k)?.normal_texture)
        .map(|r| r.tex_coord);
    let normal_uvs = match normal_set {
        Some(0) => uvs.as_ref(),
        Some(1) => uvs1.as_ref(),
        _ => None,
    };
    let (tangents, tangents_generated) = match (tangents, normal_uvs) {
        (Some(t), _) => (Some(t), false),
        (None, Some(uvs)) if topology == Topology::Triangles => (
            Some(mikk_tangents(&positions, &normals, uvs, indices.as_deref())),
            true,
        ),
        _ => (None, false),
    };
    let material = primitive.material().index().map(|m| m as u32);
    let (min, max) = positions
        .iter()
        .fold(None, |acc: Option<(Vec3, Vec3)>, &p| {
            Some(acc.map_or((p, p), |(lo, hi)| (lo.min(p), hi.max(p))))
        })
        .unwrap_or((Vec3::ZERO, Vec3::ZERO));
    Ok(Primitive {
        topology,
        positions,
        normals,
        normals_generated,
        uvs,
        uvs1,
        tangents,
        tangents_generated,
        influences,
        indices,
        material,
        morph_targets: morph_targets(data, primitive, vertices, place)?,
        min,
        max,
    })
}

/// Per-vertex tangents (xyz, handedness in w) by MikkTSpace over triangles; where faces disagree
/// on a shared vertex, the last face wins. Degenerate input leaves +X, right-handed.
fn mikk_tangents(
    positions: &[Vec3],
    normals: &[Vec3],
    uvs: &[Vec2],
    indices: Option<&[u32]>,
) -> Vec<Vec4> {
    struct Faces<'a> {
        positions: &'a [Vec3],
        normals: &'a [Vec3],
        uvs: &'a [Vec2],
        indices: Option<&'a [u32]>,
        tangents: Vec<Vec4>,
    }
    impl Faces<'_> {
        fn vertex(&self, face: usize, corner: usize) -> usize {
            let i = face * 3 + corner;
            self.indices.map_or(i, |ix| ix[i] as usize)
        }
    }
    impl bevy_mikktspace::Geometry for Faces<'_> {
        fn num_faces(&self) -> usize {
            self.indices.map_or(self.positions.len(), <[u32]>::len) / 3
        }
        fn num_vertices_of_face(&self, _face: usize) -> usize {
            3
        }
        fn position(&self, face: usize, corner: usize) -> [f32; 3] {
            self.positions[self.vertex(face, corner)].to_array()
        }
        fn normal(&self, face: usize, corner: usize) -> [f32; 3] {
            self.normals[self.vertex(face, corner)].to_array()
        }
        fn tex_coord(&self, face: usize, corner: usize) -> [f32; 2] {
            self.uvs[self.vertex(face, corner)].to_array()
        }
        fn set_tangent(
            &mut self,
            tangent: Option<bevy_mikktspace::TangentSpace>,
            face: usize,
            corner: usize,
        ) {
            let v = self.vertex(face, corner);
            if let Some(t) = tangent.map(|t| Vec4::from(t.tangent_encoded())) {
                if t.is_finite() {
                    self.tangents[v] = t;
                }
            }
        }
    }
    let mut faces = Faces {
        positions,
        normals,
        uvs,
        indices,
        tangents: vec![Vec4::new(1.0, 0.0, 0.0, 1.0); positions.len()],
    };
    // Degenerate geometry keeps the default tangents.
    let _ = bevy_mikktspace::generate_tangents(&mut faces);
    faces.tangents
}

/// More sets than the GPU vertex carries: each vertex's strongest [`MAX_INFLUENCES`], in as
/// few sets as they need, with a note of what was dropped.
fn strongest_influences(
    sets: &[InfluenceSet],
    place: &str,
    notes: &mut Vec<String>,
) -> Vec<InfluenceSet> {
    let vertices = sets[0].weights.len();
    let mut lists: Vec<Weights> = (0..vertices)
        .map(|v| {
            sets.iter()
                .flat_map(|s| s.joints[v].into_iter().zip(s.weights[v]))
                .filter(|&(_, w)| w > 0.0)
                .collect()
        })
        .collect();
    notes.extend(keep_strongest(&mut lists).note(place));
    influence_sets(&lists)
}

/// Scales each vertex's weights (over all sets) to sum to 1, and zeroes the joints of zero
/// weights so they can never index outside a palette.
fn normalise_weights(sets: &mut [InfluenceSet], place: &str) -> Result<()> {
    let Some(vertices) = sets.first().map(|s| s.weights.len()) else {
        return Ok(());
    };
    for v in 0..vertices {
        // In f64: weights near f32::MAX must not sum to infinity.
        let sum: f64 = sets.iter().flat_map(|s| s.weights[v]).map(f64::from).sum();
        if sum <= 0.0 {
            return Err(Fault::new(
                place,
                format!("vertex {v} has all-zero weights"),
            ));
        }
        for set in sets.iter_mut() {
            for k in 0..4 {
                set.weights[v][k] = (f64::from(set.weights[v][k]) / sum) as f32;
                if set.weights[v][k] == 0.0 {
                    set.joints[v][k] = 0;
                }
            }
        }
    }
    Ok(())
}

/// Turns strips, loops and fans into lists; non-indexed lists stay without indices.
fn expand(
    mode: Mode,
    indices: Option<Vec<u32>>,
    vertices: usize,
    place: &str,
) -> Result<(Topology, Option<Vec<u32>>)> {
    let element = |i: usize| indices.as_ref().map_or(i as u32, |x| x[i]);
    let n = indices.as_ref().map_or(vertices, Vec::len);
    let list = |topology, per: usize, name: &str| {
        if !n.is_multiple_of(per) {
            return Err(Fault::new(
                place,
                format!("{n} {name} indices is not a multiple of {per}"),
            ));
        }
        Ok((topology, indices.clone()))
    };
    match mode {
        Mode::Points => Ok((Topology::Points, indices.clone())),
        Mode::Lines => list(Topology::Lines, 2, "LINES"),
        Mode::Triangles => list(Topology::Triangles, 3, "TRIANGLES"),
        Mode::LineStrip | Mode::LineLoop => {
            let mut out = Vec::new();
            for i in 1..n {
                out.extend([element(i - 1), element(i)]);
            }
            if mode == Mode::LineLoop && n > 2 {
                out.extend([element(n - 1), element(0)]);
            }
            Ok((Topology::Lines, Some(out)))
        }
        Mode::TriangleStrip => {
            let mut out = Vec::new();
            for i in 2..n {
                if i % 2 == 0 {
                    out.extend([element(i - 2), element(i - 1), element(i)]);
                } else {
                    out.extend([element(i - 1), element(i - 2), element(i)]);
                }
            }
            Ok((Topology::Triangles, Some(out)))
        }
        Mode::TriangleFan => {
            let mut out = Vec::new();
            for i in 2..n {
                out.extend([element(i - 1), element(i), element(0)]);
            }
            Ok((Topology::Triangles, Some(out)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_become_lists() {
        let (t, i) = expand(Mode::TriangleStrip, None, 4, "p").unwrap();
        assert_eq!(t, Topology::Triangles);
        assert_eq!(i.unwrap(), vec![0, 1, 2, 2, 1, 3]);
        let (_, i) = expand(Mode::TriangleFan, Some(vec![5, 6, 7, 8]), 9, "p").unwrap();
        assert_eq!(i.unwrap(), vec![6, 7, 5, 7, 8, 5]);
        let (t, i) = expand(Mode::LineLoop, None, 3, "p").unwrap();
        assert_eq!(t, Topology::Lines);
        assert_eq!(i.unwrap(), vec![0, 1, 1, 2, 2, 0]);
        assert!(expand(Mode::Triangles, Some(vec![0, 1]), 2, "p").is_err());
    }

    #[test]
    fn weights_are_normalised_over_both_sets() {
        let mut sets = vec![
            InfluenceSet {
                joints: vec![[1, 2, 3, 4]],
                weights: vec![[1.0, 1.0, 0.0, 0.0]],
            },
            InfluenceSet {
                joints: vec![[5, 6, 7, 8]],
                weights: vec![[2.0, 0.0, 0.0, 0.0]],
            },
        ];
        normalise_weights(&mut sets, "p").unwrap();
        assert_eq!(sets[0].weights[0], [0.25, 0.25, 0.0, 0.0]);
        assert_eq!(sets[1].weights[0], [0.5, 0.0, 0.0, 0.0]);
        assert_eq!(sets[0].joints[0], [1, 2, 0, 0]);
        let mut zero = vec![InfluenceSet {
            joints: vec![[0; 4]],
            weights: vec![[0.0; 4]],
        }];
        assert!(normalise_weights(&mut zero, "p")
            .unwrap_err()
            .problem
            .contains("all-zero"));
    }
}
