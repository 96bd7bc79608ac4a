//! Quantized (`KHR_mesh_quantization`) and meshopt-compressed (`EXT_meshopt_compression`,
//! `KHR_meshopt_compression`) files read as the data they encode.
//!
//! gltfpack's copies of sample models (`tools/make_packed.py`) pose as their originals do
//! within the error their quantization bits allow (tests/quantized.rs has every encoding the
//! quantization extension allows). Compressed data that does not decode, or breaks one of the
//! extension's rules, is refused in one line naming the bufferView.

mod common;
use common::*;
use glam::{Vec2, Vec3};
use marrow::evaluate::cpu_pose;
use marrow::model::{Model, Primitive};
use serde_json::{json, Value};
use std::path::Path;

/// How a copy stores POSITION: integers of `bits` bits, or unsigned normalized shorts.
#[derive(Clone, Copy)]
enum Positions {
    Integer(u32),
    Unorm16,
}

/// A gltfpack copy: its original, itself, how it stores positions, and the times to compare
/// at. BoxAnimated's rotation turns 180° between its keys at 1.25 s and 2.5 s, a path whose
/// direction the sign of a key's tiny w (4.5e-11, 0 once quantized) decides: it is compared at
/// and outside those keys.
struct Packed {
    original: &'static str,
    copy: &'static str,
    positions: Positions,
    times: &'static [f32],
}

const COPIES: &[Packed] = &[
    Packed {
        original: "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb",
        copy: "tests/assets/CesiumMan/glTF-Packed/CesiumMan_Quantized.glb",
        positions: Positions::Integer(14),
        times: &[0.0, 0.37, 0.9, 1.5, 2.0],
    },
    Packed {
        original: "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb",
        copy: "tests/assets/CesiumMan/glTF-Packed/CesiumMan_Meshopt.glb",
        positions: Positions::Integer(14),
        times: &[0.0, 0.37, 0.9, 1.5, 2.0],
    },
    Packed {
        original: "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb",
        copy: "tests/assets/CesiumMan/glTF-Packed/CesiumMan_MeshoptKHR.glb",
        positions: Positions::Unorm16,
        times: &[0.0, 0.37, 0.9, 1.5, 2.0],
    },
    Packed {
        original: "tests/assets/BoxAnimated/glTF-Embedded/BoxAnimated.gltf",
        copy: "tests/assets/BoxAnimated/glTF-Packed/BoxAnimated_Meshopt.glb",
        positions: Positions::Integer(12),
        times: &[0.0, 0.6, 1.25, 2.5, 3.1, 3.708],
    },
    Packed {
        original: "tests/assets/SimpleMorph/glTF/SimpleMorph.gltf",
        copy: "tests/assets/SimpleMorph/glTF-Packed/SimpleMorph_Meshopt.glb",
        positions: Positions::Integer(14),
        times: &[0.0, 1.0, 1.7, 3.0, 4.0],
    },
];

/// Rotation keys are 16-bit (gltfpack -ar 16): a stored component is within 1/32767 of the
/// original (normalized rounding and, under the quaternion filter, its two roundings), so a
/// key is within |Δq| ≤ 2/32767 and its rotation within twice that angle.
const ROTATION_ERROR: f32 = 4.0 / 32767.0;

fn load(path: &str) -> Model {
    marrow::import::load(Path::new(path)).unwrap_or_else(|e| panic!("{e}"))
}

/// Each primitive's world-space positions (in the pose report's order).
fn placed(model: &Model, clip: Option<usize>, t: f32) -> Vec<Vec<Vec3>> {
    cpu_pose(model, clip, t)
        .meshes
        .iter()
        .map(|m| m.positions.iter().map(|&p| Vec3::from(p)).collect())
        .collect()
}

fn primitives(model: &Model) -> Vec<&Primitive> {
    cpu_pose(model, None, 0.0)
        .meshes
        .iter()
        .map(|m| {
            let node = model.nodes.iter().find(|n| n.source == m.node).unwrap();
            &model.meshes[node.mesh.unwrap() as usize].primitives[m.primitive]
        })
        .collect()
}

fn nearest(p: Vec3, set: &[Vec3]) -> (usize, f32) {
    set.iter()
        .enumerate()
        .map(|(i, q)| (i, p.distance(*q)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap()
}

fn diagonal(points: &[Vec3]) -> f32 {
    let (lo, hi) = points
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(l, h), &p| (l.min(p), h.max(p)));
    (hi - lo).length()
}

/// The world length of one quantization step of a copy's primitive: its dequantization scale
/// (world size over stored size, at rest) times the stored unit, after checking the stored
/// integers use no more than the stated bits.
fn world_step(primitive: &Primitive, rest: &[Vec3], positions: Positions) -> f32 {
    let stored = &primitive.positions;
    let unit = match positions {
        Positions::Integer(bits) => {
            let top = ((1u32 << bits) - 1) as f32;
            for p in stored {
                assert!(
                    p.min_element() >= 0.0 && p.max_element() <= top && *p == p.round(),
                    "{p} is not a {bits}-bit integer"
                );
            }
            1.0
        }
        Positions::Unorm16 => 1.0 / 65535.0,
    };
    diagonal(rest) / diagonal(stored) * unit
}

/// For each vertex of `from`, the nearest vertex of `to`.
fn correspondence(from: &[Vec3], to: &[Vec3]) -> Vec<usize> {
    from.iter().map(|&p| nearest(p, to).0).collect()
}

/// The largest distance from a vertex of `a` to its counterpart in `b`, and from any vertex of
/// `b` to the nearest of `a`.
fn worst(a: &[Vec3], b: &[Vec3], matched: &[usize]) -> f32 {
    let forward = a
        .iter()
        .zip(matched)
        .map(|(p, &j)| p.distance(b[j]))
        .fold(0.0, f32::max);
    let back = b.iter().map(|&q| nearest(q, a).1).fold(0.0, f32::max);
    forward.max(back)
}

/// Half a step along each axis, for the base positions and each morph target's deltas
/// (weights of at most 1, quantized on the same grid), plus f32 rounding of the model's size.
fn vertex_bound(step: f32, primitive: &Primitive, size: f32) -> f32 {
    0.5 * 3f32.sqrt() * step * (1 + primitive.morph_targets.len()) as f32 + 1e-6 * size
}

#[test]
fn copies_at_rest_are_their_originals_within_half_a_step() {
    for c in COPIES {
        let (original, copy) = (load(c.original), load(c.copy));
        let (a, b) = (placed(&original, None, 0.0), placed(&copy, None, 0.0));
        assert_eq!(a.len(), b.len(), "{}", c.copy);
        for ((a, b), primitive) in a.iter().zip(&b).zip(primitives(&copy)) {
            let step = world_step(primitive, b, c.positions);
            let bound = vertex_bound(step, primitive, diagonal(a));
            let error = worst(a, b, &correspondence(a, b));
            println!(
                "{}: {} vertices ({} in the original), step {step:.3e}, error {error:.3e} <= {bound:.3e}",
                c.copy,
                b.len(),
                a.len()
            );
            assert!(error <= bound, "{}: {error} > {bound}", c.copy);
        }
    }
}

/// The longest chain of nodes with a rotation track, over the whole skeleton.
fn rotated_depth(model: &Model) -> usize {
    let clip = &model.clips[0];
    let parents = &model.skeleton.parents;
    let rotated: Vec<bool> = (0..parents.len())
        .map(|n| clip.rotations().iter().any(|t| t.node() as usize == n))
        .collect();
    (0..parents.len())
        .map(|mut n| {
            let mut depth = 0;
            loop {
                depth += usize::from(rotated[n]);
                match parents[n] {
                    marrow::anim::NO_PARENT => break depth,
                    p => n = p as usize,
                }
            }
        })
        .max()
        .unwrap_or(0)
}

/// `original` with the copy's skin weights, vertex by vertex: gltfpack stores weights in 8
/// bits, a change of data the weight test below checks on its own.
fn with_copied_weights(original: &Model, copy: &Model, matched: &[Vec<usize>]) -> Model {
    let mut mixed = original.clone();
    let by_name = |model: &Model, skin: usize, j: u16| {
        let node = model.skins[skin].joints[j as usize] as usize;
        model.nodes[node].name.clone().unwrap()
    };
    let copied = primitives(copy);
    let targets: Vec<(usize, usize)> = cpu_pose(original, None, 0.0)
        .meshes
        .iter()
        .map(|m| {
            let node = original.nodes.iter().find(|n| n.source == m.node).unwrap();
            (node.mesh.unwrap() as usize, m.primitive)
        })
        .collect();
    for (((mesh, p), from), matched) in targets.iter().zip(copied).zip(matched) {
        let to = &mut mixed.meshes[*mesh].primitives[*p];
        if to.influences.is_empty() {
            continue;
        }
        for (set, source) in to.influences.iter_mut().zip(&from.influences) {
            for (v, &j) in matched.iter().enumerate() {
                set.weights[v] = source.weights[j];
                set.joints[v] = source.joints[j].map(|joint| {
                    let name = by_name(copy, 0, joint);
                    original.skins[0]
                        .joints
                        .iter()
                        .position(|&n| original.nodes[n as usize].name.as_ref() == Some(&name))
                        .unwrap() as u16
                });
            }
        }
    }
    mixed
}

#[test]
fn copies_pose_as_their_originals_at_several_times() {
    for c in COPIES {
        let (original, copy) = (load(c.original), load(c.copy));
        let (rest_a, rest_b) = (placed(&original, None, 0.0), placed(&copy, None, 0.0));
        let matched: Vec<Vec<usize>> = rest_a
            .iter()
            .zip(&rest_b)
            .map(|(a, b)| correspondence(a, b))
            .collect();
        let reference = with_copied_weights(&original, &copy, &matched);
        let depth = rotated_depth(&original);
        for &t in c.times {
            let (a, b) = (placed(&reference, Some(0), t), placed(&copy, Some(0), t));
            for (((a, b), rest), (primitive, matched)) in a
                .iter()
                .zip(&b)
                .zip(&rest_b)
                .zip(primitives(&copy).into_iter().zip(&matched))
            {
                let step = world_step(primitive, rest, c.positions);
                let size = diagonal(a);
                // Each rotated node on a vertex's chain turns it by at most ROTATION_ERROR
                // about a point within the model's size.
                let bound =
                    vertex_bound(step, primitive, size) + depth as f32 * ROTATION_ERROR * size;
                let error = worst(a, b, matched);
                println!("{} t = {t}: error {error:.3e} <= {bound:.3e}", c.copy);
                assert!(error <= bound, "{} at {t}: {error} > {bound}", c.copy);
            }
        }
    }
}

#[test]
fn skinned_copies_keep_every_weight_to_8_bits() {
    for c in COPIES.iter().filter(|c| c.original.contains("CesiumMan")) {
        let (original, copy) = (load(c.original), load(c.copy));
        let (a, b) = (placed(&original, None, 0.0), placed(&copy, None, 0.0));
        let matched = correspondence(&a[0], &b[0]);
        let (from, to) = (primitives(&original)[0], primitives(&copy)[0]);
        let named = |model: &Model, p: &Primitive, v: usize| -> Vec<(String, f32)> {
            let mut w: Vec<(String, f32)> = p
                .influences
                .iter()
                .flat_map(|s| s.joints[v].into_iter().zip(s.weights[v]))
                .filter(|&(_, w)| w > 0.0)
                .map(|(j, w)| {
                    let node = model.skins[0].joints[j as usize] as usize;
                    (model.nodes[node].name.clone().unwrap(), w)
                })
                .collect();
            w.sort_by(|x, y| x.0.cmp(&y.0));
            w
        };
        let mut largest = 0f32;
        for (v, &j) in matched.iter().enumerate() {
            let (want, got) = (named(&original, from, v), named(&copy, to, j));
            for (name, w) in &want {
                let stored = got.iter().find(|g| &g.0 == name).map_or(0.0, |g| g.1);
                largest = largest.max((stored - w).abs());
            }
            for (name, w) in &got {
                assert!(
                    want.iter().any(|x| &x.0 == name) || *w <= 1.0 / 255.0,
                    "{}: vertex {v} gained joint {name}",
                    c.copy
                );
            }
        }
        // Rounding to 1/255, and the sum kept at 255/255 by moving the rounding of the others
        // onto one weight.
        println!("{}: largest weight change {largest:.3e}", c.copy);
        assert!(largest <= 2.0 / 255.0, "{}: {largest}", c.copy);
    }
}

/// The GLB's JSON chunk.
fn glb_json(path: &str) -> Value {
    let bytes = std::fs::read(path).unwrap();
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&bytes[20..20 + len]).unwrap()
}

#[test]
fn quantized_texture_coordinates_are_the_originals_through_their_texture_transform() {
    for c in COPIES.iter().filter(|c| c.original.contains("CesiumMan")) {
        let (original, copy) = (load(c.original), load(c.copy));
        let json = glb_json(c.copy);
        let transform = &json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]
            ["extensions"]["KHR_texture_transform"];
        let v2 =
            |v: &Value| Vec2::new(v[0].as_f64().unwrap() as f32, v[1].as_f64().unwrap() as f32);
        let (offset, scale) = (v2(&transform["offset"]), v2(&transform["scale"]));
        let (a, b) = (placed(&original, None, 0.0), placed(&copy, None, 0.0));
        let matched = correspondence(&a[0], &b[0]);
        let (from, to) = (primitives(&original)[0], primitives(&copy)[0]);
        let (want, got) = (from.uvs.as_ref().unwrap(), to.uvs.as_ref().unwrap());
        // 12-bit coordinates (gltfpack -vt 12) in normalized shorts: k / 65535, k < 4096.
        assert!(got
            .iter()
            .all(|uv| uv.max_element() <= 4095.0 / 65535.0 + 1e-7));
        let step = scale.max_element() / 65535.0;
        let bound = 0.5 * 2f32.sqrt() * step + 1e-6;
        // Vertices gltfpack merged once quantized share a position but may not share texture
        // coordinates: each original vertex is compared with the closest copy at its place.
        let mut error = 0f32;
        for (v, &j) in matched.iter().enumerate() {
            let here = b[0][j];
            let closest = (0..got.len())
                .filter(|&k| b[0][k].distance(here) < 1e-6)
                .map(|k| (offset + got[k] * scale).distance(want[v]))
                .fold(f32::MAX, f32::min);
            error = error.max(closest);
        }
        println!(
            "{}: texture coordinate error {error:.3e} <= {bound:.3e}",
            c.copy
        );
        assert!(error <= bound, "{}: {error} > {bound}", c.copy);
    }
}

/// The angle between two directions, as the chord between their unit vectors (exact to f32
/// precision where `acos` of the dot product is not, below about 3e-4).
fn chord(a: Vec3, b: Vec3) -> f32 {
    a.normalize().distance(b.normalize())
}

#[test]
fn quantized_and_octahedral_normals_keep_their_direction() {
    // (copy, the largest angle its normal encoding allows, radians): 16-bit normalized
    // components (½ / 32767 each) and 8-bit octahedral vectors (½ / 127 in each of the two
    // octahedral coordinates, stretched up to 2x onto the sphere, then ½ / 127 per component
    // when stored).
    let cases = [
        (
            "tests/assets/CesiumMan/glTF-Packed/CesiumMan_Quantized.glb",
            2.0 * 3f32.sqrt() * 0.5 / 32767.0,
        ),
        (
            "tests/assets/CesiumMan/glTF-Packed/CesiumMan_Meshopt.glb",
            (2.0 * 2f32.sqrt() + 3f32.sqrt()) * 0.5 / 127.0,
        ),
        (
            "tests/assets/CesiumMan/glTF-Packed/CesiumMan_MeshoptKHR.glb",
            (2.0 * 2f32.sqrt() + 3f32.sqrt()) * 0.5 / 127.0,
        ),
    ];
    let original = load("tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb");
    let a = placed(&original, None, 0.0);
    let from = primitives(&original)[0];
    for (path, bound) in cases {
        let copy = load(path);
        let b = placed(&copy, None, 0.0);
        let to = primitives(&copy)[0];
        let mut error = 0f32;
        for (v, &j) in correspondence(&a[0], &b[0]).iter().enumerate() {
            let here = b[0][j];
            let closest = (0..to.normals.len())
                .filter(|&k| b[0][k].distance(here) < 1e-6)
                .map(|k| chord(to.normals[k], from.normals[v]))
                .fold(f32::MAX, f32::min);
            error = error.max(closest);
        }
        println!("{path}: normal error {error:.3e} rad <= {bound:.3e}");
        assert!(error <= bound, "{path}: {error} > {bound}");
    }
}

#[test]
fn a_fallback_buffer_is_never_read() {
    let packed = "tests/assets/BoxAnimated/glTF-Packed/BoxAnimated_Meshopt.glb";
    let json = glb_json(packed);
    assert_eq!(
        json["buffers"][1]["uri"],
        "BoxAnimated_Meshopt.fallback.bin"
    );
    assert_eq!(
        json["buffers"][1]["extensions"]["EXT_meshopt_compression"]["fallback"],
        true
    );
    // Alone in a folder, without the fallback file it names, the copy poses as it does beside it.
    let dir = scratch("fallback");
    let alone = dir.join("BoxAnimated_Meshopt.glb");
    std::fs::copy(packed, &alone).unwrap();
    let beside = load(packed);
    let alone = load(alone.to_str().unwrap());
    for t in [0.0, 1.0, 3.0] {
        assert_eq!(placed(&alone, Some(0), t), placed(&beside, Some(0), t));
    }
}

/// The first bufferView compressed with `mode` and `filter` (`None`: no filter).
fn compressed_view(json: &Value, extension: &str, mode: &str, filter: Option<&str>) -> usize {
    json["bufferViews"]
        .as_array()
        .unwrap()
        .iter()
        .position(|v| {
            let e = &v["extensions"][extension];
            let f = e["filter"].as_str().unwrap_or("NONE");
            e["mode"] == mode && f == filter.unwrap_or("NONE")
        })
        .unwrap_or_else(|| panic!("no {mode} view"))
}

#[test]
fn malformed_compressed_views_are_refused_in_one_line() {
    const EXT: &str = "tests/assets/CesiumMan/glTF-Packed/CesiumMan_Meshopt.glb";
    const KHR: &str = "tests/assets/CesiumMan/glTF-Packed/CesiumMan_MeshoptKHR.glb";
    let json = glb_json(EXT);
    let attributes = compressed_view(
        &json,
        "EXT_meshopt_compression",
        "ATTRIBUTES",
        Some("OCTAHEDRAL"),
    );
    let plain = compressed_view(&json, "EXT_meshopt_compression", "ATTRIBUTES", None);
    let triangles = compressed_view(&json, "EXT_meshopt_compression", "TRIANGLES", None);
    let khr = glb_json(KHR);
    let khr_attributes = khr["bufferViews"]
        .as_array()
        .unwrap()
        .iter()
        .position(|v| v["extensions"]["KHR_meshopt_compression"]["mode"] == "ATTRIBUTES")
        .unwrap();
    fn ext(json: &mut Value, view: usize) -> &mut Value {
        &mut json["bufferViews"][view]["extensions"]["EXT_meshopt_compression"]
    }
    let offset_of = |json: &Value, view: usize| {
        let e = &json["bufferViews"][view]["extensions"]["EXT_meshopt_compression"];
        e["byteOffset"].as_u64().unwrap_or(0) as usize
    };
    let (a, t) = (attributes, triangles);
    type Case = (
        &'static str,
        &'static str,
        Box<dyn FnOnce(&mut Value)>,
        Box<dyn FnOnce(&mut Vec<u8>)>,
        String,
    );
    let keep = || Box::new(|_: &mut Vec<u8>| {}) as Box<dyn FnOnce(&mut Vec<u8>)>;
    let a_offset = offset_of(&json, a);
    let t_offset = offset_of(&json, t);
    let cases: Vec<Case> = vec![
        ("truncated.glb", EXT, Box::new(move |j| { let e = ext(j, a); e["byteLength"] = json!(e["byteLength"].as_u64().unwrap() - 9); }), keep(),
            format!("bufferViews[{a}]: EXT_meshopt_compression ATTRIBUTES data")),
        ("truncated_triangles.glb", EXT, Box::new(move |j| { let e = ext(j, t); e["byteLength"] = json!(e["byteLength"].as_u64().unwrap() / 2); }), keep(),
            format!("bufferViews[{t}]: EXT_meshopt_compression TRIANGLES")),
        ("zeroed_stream.glb", EXT, Box::new(|_| {}), Box::new(move |b| b[a_offset + 1..a_offset + 40].fill(0xff)),
            format!("bufferViews[{a}]: EXT_meshopt_compression ATTRIBUTES data")),
        ("wrong_mode.glb", EXT, Box::new(move |j| ext(j, plain)["mode"] = json!("TRIANGLES")), keep(),
            format!("bufferViews[{plain}]: EXT_meshopt_compression TRIANGLES")),
        ("indices_for_triangles.glb", EXT, Box::new(move |j| ext(j, t)["mode"] = json!("INDICES")), keep(),
            format!("bufferViews[{t}]: EXT_meshopt_compression INDICES of 14016 indices need more than")),
        ("unknown_mode.glb", EXT, Box::new(move |j| ext(j, a)["mode"] = json!("MESHLETS")), keep(),
            format!("bufferViews[{a}].extensions.EXT_meshopt_compression: unknown variant `MESHLETS`")),
        ("bad_count.glb", EXT, Box::new(move |j| { let e = ext(j, a); e["count"] = json!(e["count"].as_u64().unwrap() + 1); }), keep(),
            format!("bufferViews[{a}]: byteLength")),
        ("bad_count_and_length.glb", EXT, Box::new(move |j| {
                let count = ext(j, a)["count"].as_u64().unwrap();
                ext(j, a)["count"] = json!(count * 2);
                j["bufferViews"][a]["byteLength"] = json!(count * 2 * 4);
                j["buffers"][1]["byteLength"] = json!(1 << 24);
            }), keep(),
            format!("bufferViews[{a}]: EXT_meshopt_compression ATTRIBUTES data")),
        ("huge_count.glb", EXT, Box::new(move |j| {
                ext(j, a)["count"] = json!(1u64 << 40);
                j["bufferViews"][a]["byteLength"] = json!(4u64 << 40);
            }), keep(),
            format!("bufferViews[{a}]: EXT_meshopt_compression claims 1099511627776 elements")),
        ("triangles_count.glb", EXT, Box::new(move |j| {
                let e = ext(j, t);
                let count = e["count"].as_u64().unwrap() - 1;
                e["count"] = json!(count);
                j["bufferViews"][t]["byteLength"] = json!(count * 2);
            }), keep(),
            format!("bufferViews[{t}]: EXT_meshopt_compression TRIANGLES count")),
        ("filter_stride.glb", EXT, Box::new(move |j| ext(j, a)["filter"] = json!("QUATERNION")), keep(),
            format!("bufferViews[{a}]: EXT_meshopt_compression filter QUATERNION cannot apply to a byteStride of 4")),
        ("color_in_ext.glb", EXT, Box::new(move |j| ext(j, a)["filter"] = json!("COLOR")), keep(),
            format!("bufferViews[{a}]: EXT_meshopt_compression has no COLOR filter")),
        ("triangles_filter.glb", EXT, Box::new(move |j| ext(j, t)["filter"] = json!("OCTAHEDRAL")), keep(),
            format!("bufferViews[{t}]: EXT_meshopt_compression TRIANGLES cannot have a filter")),
        ("outside.glb", EXT, Box::new(move |j| ext(j, a)["byteOffset"] = json!(1u64 << 32)), keep(),
            format!("bufferViews[{a}]: EXT_meshopt_compression data spans bytes 4294967296..")),
        ("from_fallback.glb", EXT, Box::new(move |j| ext(j, a)["buffer"] = json!(1)), keep(),
            format!("bufferViews[{a}]: EXT_meshopt_compression data spans bytes")),
        ("plain_view_of_fallback.glb", EXT, Box::new(move |j| { j["bufferViews"][a]["extensions"] = json!({}); }), keep(),
            format!("bufferViews[{a}]: buffers[1] is a meshopt fallback buffer, but this view is not compressed")),
        ("both_extensions.glb", EXT, Box::new(move |j| {
                let e = ext(j, a).clone();
                j["bufferViews"][a]["extensions"]["KHR_meshopt_compression"] = e;
            }), keep(),
            format!("bufferViews[{a}]: uses both EXT_meshopt_compression and KHR_meshopt_compression")),
        ("v1_in_ext.glb", KHR, Box::new(|j| {
                let text = serde_json::to_string(j).unwrap().replace("KHR_meshopt_compression", "EXT_meshopt_compression");
                *j = serde_json::from_str(&text).unwrap();
            }), keep(),
            format!("bufferViews[{khr_attributes}]: EXT_meshopt_compression ATTRIBUTES data is in codec version 1, which only KHR_meshopt_compression allows")),
        ("bad_header.glb", EXT, Box::new(|_| {}), Box::new(move |b| b[t_offset] = 0xe0),
            format!("bufferViews[{t}]: EXT_meshopt_compression TRIANGLES data must start with byte 0xe1, not 0xe0")),
    ];
    let dir = scratch("meshopt");
    for (name, source, edit, bin, problem) in cases {
        let path = dir.join(name);
        std::fs::write(&path, edited_glb(source, edit, bin)).unwrap();
        let file = path.to_str().unwrap();
        let err = marrow::import::load(&path).expect_err(name).to_string();
        assert!(err.starts_with(&format!("{file}: ")), "{err}");
        assert!(
            err.contains(&problem),
            "{name}: expected '{problem}', got '{err}'"
        );
        assert!(!err.contains('\n'), "{err}");
        assert_one_line_error(&marrow(&["inspect", file]), 1, file, &problem);
    }
}

#[test]
fn quantized_attributes_need_the_extension() {
    let path = "tests/assets/CesiumMan/glTF-Packed/CesiumMan_Quantized.glb";
    let dir = scratch("unquantized");
    let without = dir.join("without_extension.glb");
    let edit = |j: &mut Value| {
        j.as_object_mut().unwrap().remove("extensionsRequired");
        j["extensionsUsed"] = json!(["KHR_texture_transform"]);
    };
    std::fs::write(&without, edited_glb(path, edit, |_| {})).unwrap();
    let err = marrow::import::load(&without).unwrap_err().to_string();
    assert!(
        err.contains("attributes.POSITION (accessors[2]): is VEC3 of UNSIGNED_SHORT, need VEC3 of FLOAT (KHR_mesh_quantization allows it, but the file does not use that extension)"),
        "{err}"
    );
}

fn png_pixels(path: &Path) -> Vec<u8> {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    pixels.truncate(info.buffer_size());
    pixels
}

#[test]
fn copies_draw_as_their_originals() {
    let dir = scratch("packed_capture");
    // Without textures (gltfpack's copies carry a grey one): the same camera, shapes and
    // shading, up to pixels along edges and the normals' 8 bits.
    let draw = |model: &str, out: &Path| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_marrow"))
            .args([
                "capture", model, "--plain", "--time", "1.0", "--size", "160x120",
            ])
            .args(["--out", out.to_str().unwrap()])
            .env("MARROW_VALIDATION", "1")
            .output()
            .unwrap();
        assert!(out.status.success(), "{model}: {}", stderr(&out));
        assert!(!stderr(&out).contains("validation"), "{}", stderr(&out));
    };
    for (i, c) in COPIES.iter().enumerate() {
        let (a, b) = (dir.join(format!("{i}a")), dir.join(format!("{i}b")));
        draw(c.original, &a);
        draw(c.copy, &b);
        let (a, b) = (
            png_pixels(&a.join("frame_0000.png")),
            png_pixels(&b.join("frame_0000.png")),
        );
        let share = differing(&a, &b, 24);
        println!(
            "{}: {:.2}% of pixels differ by more than 24",
            c.copy,
            share * 100.0
        );
        assert!(share < 0.002, "{}: {share}", c.copy);
    }
}
