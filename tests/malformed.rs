//! Every kind of malformed model is refused with one line naming the file and the problem, by
//! the importer and by `inspect`, `pose`, `capture` and `view`, and never with a panic.
//!
//! The corpus is generated here from one small valid skinned, animated glTF whose byte layout
//! is known, each case breaking one thing, plus GLB cases cut from the bundled Fox and FBX
//! cases cut from or edited into the FBX test files.

mod common;
use base64::Engine;
use common::*;
use serde_json::{json, Value};
use std::f32::consts::FRAC_1_SQRT_2;
use std::path::Path;

/// Byte offsets of the sections of the valid model's buffer.
const POSITIONS: usize = 0; // 3 × VEC3 f32
const NORMALS: usize = 36; // 3 × VEC3 f32
const JOINTS: usize = 72; // 3 × VEC4 u16
const WEIGHTS: usize = 96; // 3 × VEC4 f32
const INDICES: usize = 144; // 3 × u16 (+2 padding)
const IBMS: usize = 152; // 2 × MAT4 f32
const TIMES: usize = 280; // 2 × f32
const ROTATIONS: usize = 288; // 2 × VEC4 f32
const CUBIC: usize = 320; // 6 × VEC3 f32 (in, value, out per key)
const END: usize = 392;

fn put(buffer: &mut [u8], at: usize, values: &[f32]) {
    for (i, v) in values.iter().enumerate() {
        buffer[at + 4 * i..at + 4 * i + 4].copy_from_slice(&v.to_le_bytes());
    }
}

/// A skinned triangle on two joints with a LINEAR rotation and a CUBICSPLINE translation.
fn valid() -> (Value, Vec<u8>) {
    let mut b = vec![0u8; END];
    put(
        &mut b,
        POSITIONS,
        &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    );
    put(
        &mut b,
        NORMALS,
        &[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0],
    );
    for (v, j) in [[0u16, 1, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]]
        .iter()
        .enumerate()
    {
        for (k, x) in j.iter().enumerate() {
            b[JOINTS + 8 * v + 2 * k..][..2].copy_from_slice(&x.to_le_bytes());
        }
    }
    put(
        &mut b,
        WEIGHTS,
        &[1.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
    );
    for (i, x) in [0u16, 1, 2].iter().enumerate() {
        b[INDICES + 2 * i..][..2].copy_from_slice(&x.to_le_bytes());
    }
    let identity = glam::Mat4::IDENTITY.to_cols_array();
    let second = glam::Mat4::from_translation(glam::Vec3::new(0.0, -1.0, 0.0)).to_cols_array();
    put(&mut b, IBMS, &identity);
    put(&mut b, IBMS + 64, &second);
    put(&mut b, TIMES, &[0.0, 1.0]);
    put(
        &mut b,
        ROTATIONS,
        &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, FRAC_1_SQRT_2, FRAC_1_SQRT_2],
    );
    put(
        &mut b,
        CUBIC,
        &[
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
            0.0,
        ],
    );
    let view = |offset: usize, length: usize| json!({"buffer": 0, "byteOffset": offset, "byteLength": length});
    let gltf = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"name": "skinned", "mesh": 0, "skin": 0},
            {"name": "hip", "children": [2]},
            {"name": "knee", "translation": [0.0, 1.0, 0.0]}
        ],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "JOINTS_0": 2, "WEIGHTS_0": 3},
            "indices": 4
        }]}],
        "skins": [{"joints": [1, 2], "inverseBindMatrices": 5}],
        "animations": [{
            "name": "bend",
            "samplers": [
                {"input": 6, "output": 7, "interpolation": "LINEAR"},
                {"input": 6, "output": 8, "interpolation": "CUBICSPLINE"}
            ],
            "channels": [
                {"sampler": 0, "target": {"node": 2, "path": "rotation"}},
                {"sampler": 1, "target": {"node": 1, "path": "translation"}}
            ]
        }],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5123, "count": 3, "type": "VEC4"},
            {"bufferView": 3, "componentType": 5126, "count": 3, "type": "VEC4"},
            {"bufferView": 4, "componentType": 5123, "count": 3, "type": "SCALAR"},
            {"bufferView": 5, "componentType": 5126, "count": 2, "type": "MAT4"},
            {"bufferView": 6, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1]},
            {"bufferView": 7, "componentType": 5126, "count": 2, "type": "VEC4"},
            {"bufferView": 8, "componentType": 5126, "count": 6, "type": "VEC3"}
        ],
        "bufferViews": [
            view(POSITIONS, 36), view(NORMALS, 36), view(JOINTS, 24), view(WEIGHTS, 48),
            view(INDICES, 6), view(IBMS, 128), view(TIMES, 8), view(ROTATIONS, 32), view(CUBIC, 72)
        ],
        "buffers": [{"byteLength": END}]
    });
    (gltf, b)
}

fn encode(mut gltf: Value, buffer: &[u8]) -> Vec<u8> {
    if gltf.is_object() && gltf["buffers"][0].get("uri").is_none() {
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(buffer)
        );
        gltf["buffers"][0]["uri"] = json!(uri);
    }
    serde_json::to_vec(&gltf).unwrap()
}

type Mutation = fn(&mut Value, &mut Vec<u8>);

/// Gives the triangle `material`, whose texture 0 is an image file that is not there (which
/// import keeps as a warning for the renderer).
fn with_material(g: &mut Value, material: Value) {
    g["materials"] = json!([material]);
    g["textures"] = json!([{"source": 0}]);
    g["images"] = json!([{"uri": "missing.png"}]);
    g["meshes"][0]["primitives"][0]["material"] = json!(0);
}

/// (file name, what to break, what the error must say)
fn json_cases() -> Vec<(&'static str, Mutation, &'static str)> {
    vec![
        ("version1.gltf", |g, _| g["asset"]["version"] = json!("1.0"), "asset.version: version 1.0 is not glTF 2"),
        ("draco.gltf", |g, _| g["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]), "extensionsRequired[0]: required extension KHR_draco_mesh_compression is not supported"),
        ("missing_bin.gltf", |g, _| g["buffers"][0]["uri"] = json!("missing.bin"), "buffers[0]: missing.bin: no such file"),
        ("absolute_bin.gltf", |g, _| g["buffers"][0]["uri"] = json!("/dev/zero"), "buffers[0]: absolute path '/dev/zero' is not a relative URI"),
        ("http_bin.gltf", |g, _| g["buffers"][0]["uri"] = json!("https://example.com/a.bin"), "buffers[0]: URI scheme 'https:' is not supported"),
        ("bad_base64.gltf", |g, _| g["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,@@@@"), "buffers[0]: data URI is not valid base64"),
        ("short_buffer.gltf", |g, _| g["buffers"][0]["byteLength"] = json!(4000), "buffers[0]: byteLength is 4000, but the data has 392 bytes"),
        ("view_outside.gltf", |g, _| g["bufferViews"][0]["byteOffset"] = json!(380), "bufferViews[0] spans bytes 380..+36 of buffers[0], which has 392"),
        ("accessor_outside.gltf", |g, _| g["accessors"][0]["count"] = json!(4), "4 elements of 12 bytes (stride 12, offset 0) do not fit in bufferViews[0] (36 bytes)"),
        ("offset_overflow.gltf", |g, _| g["accessors"][0]["byteOffset"] = json!(4611686018427387904u64), "do not fit in bufferViews[0]"),
        ("count_2_31.gltf", |g, _| g["accessors"][1]["count"] = json!(2147483647u64), "2147483647 elements of 12 bytes"),
        ("zero_filled_huge.gltf", |g, _| { g["accessors"][1].as_object_mut().unwrap().remove("bufferView"); g["accessors"][1]["count"] = json!(2147483640u64); g["accessors"][1]["sparse"] = json!({"count": 1, "indices": {"bufferView": 4, "componentType": 5123}, "values": {"bufferView": 0}}); }, "claims 2147483640 elements with no bufferView"),
        ("stride_small.gltf", |g, _| g["bufferViews"][0]["byteStride"] = json!(8), "byteStride 8 is smaller than one element (12 bytes)"),
        ("position_vec2.gltf", |g, _| g["accessors"][0]["type"] = json!("VEC2"), "meshes[0].primitives[0].attributes.POSITION (accessors[0]): is VEC2 of FLOAT, need VEC3 of FLOAT"),
        ("ushort_position.gltf", |g, _| g["accessors"][0]["componentType"] = json!(5123), "attributes.POSITION (accessors[0]): is VEC3 of UNSIGNED_SHORT, need VEC3 of FLOAT (KHR_mesh_quantization allows it, but the file does not use that extension)"),
        ("uint_position_quantized.gltf", |g, _| { g["extensionsUsed"] = json!(["KHR_mesh_quantization"]); g["extensionsRequired"] = json!(["KHR_mesh_quantization"]); g["accessors"][0]["componentType"] = json!(5125); }, "attributes.POSITION (accessors[0]): is VEC3 of UNSIGNED_INT, need VEC3 of FLOAT, or BYTE/UNSIGNED_BYTE/SHORT/UNSIGNED_SHORT normalized or not"),
        ("byte_normal_quantized.gltf", |g, _| { g["extensionsUsed"] = json!(["KHR_mesh_quantization"]); g["accessors"][1]["componentType"] = json!(5120); }, "attributes.NORMAL (accessors[1]): is VEC3 of BYTE, need VEC3 of FLOAT or normalized BYTE/SHORT"),
        ("meshopt_missing_buffer.gltf", |g, _| g["bufferViews"][0]["extensions"] = json!({"EXT_meshopt_compression": {"buffer": 5, "byteLength": 10, "byteStride": 12, "count": 3, "mode": "ATTRIBUTES"}}), "bufferViews[0]: EXT_meshopt_compression refers to buffers[5], which does not exist (1 buffers)"),
        ("meshopt_no_mode.gltf", |g, _| g["bufferViews"][0]["extensions"] = json!({"EXT_meshopt_compression": {"buffer": 0, "byteLength": 10, "byteStride": 12, "count": 3}}), "bufferViews[0].extensions.EXT_meshopt_compression: missing field `mode`"),
        ("no_position.gltf", |g, _| { g["meshes"][0]["primitives"][0]["attributes"].as_object_mut().unwrap().remove("POSITION"); }, r#"attributes["POSITION"]: required value is missing"#),
        ("normal_count.gltf", |g, _| g["accessors"][1]["count"] = json!(2), "attributes.NORMAL: 2 elements, but POSITION has 3"),
        ("joints_float.gltf", |g, _| g["accessors"][2]["componentType"] = json!(5126), "JOINTS_0 (accessors[2]): is VEC4 of FLOAT, need VEC4 of UNSIGNED_BYTE or UNSIGNED_SHORT"),
        ("weights_no_joints.gltf", |g, _| { g["meshes"][0]["primitives"][0]["attributes"].as_object_mut().unwrap().remove("JOINTS_0"); }, "WEIGHTS_0: has no matching JOINTS_0"),
        ("index_too_big.gltf", |_, b| b[INDICES + 4..INDICES + 6].copy_from_slice(&99u16.to_le_bytes()), "indices (accessors[4]): index 2 is 99, but there are 3 vertices"),
        ("indices_not_triangles.gltf", |g, _| g["accessors"][4]["count"] = json!(2), "2 TRIANGLES indices is not a multiple of 3"),
        ("joint_too_big.gltf", |_, b| b[JOINTS + 8..JOINTS + 10].copy_from_slice(&7u16.to_le_bytes()), "nodes[0]: meshes[0].primitives[0] vertex 1 uses joint 7 but skins[0] has 2 joints"),
        ("nan_position.gltf", |_, b| put(b, POSITIONS + 16, &[f32::NAN]), "attributes.POSITION (accessors[0]): element 1 is not finite"),
        ("inf_normal.gltf", |_, b| put(b, NORMALS, &[f32::INFINITY]), "attributes.NORMAL (accessors[1]): element 0 is not finite"),
        ("negative_weight.gltf", |_, b| put(b, WEIGHTS + 20, &[-0.5]), "attributes.WEIGHTS_0: vertex 1 has a negative weight"),
        ("nan_weight.gltf", |_, b| put(b, WEIGHTS + 16, &[f32::NAN]), "WEIGHTS_0 (accessors[3]): element 1 is not finite"),
        ("zero_weights.gltf", |_, b| put(b, WEIGHTS + 32, &[0.0, 0.0, 0.0, 0.0]), "WEIGHTS_0: vertex 2 has all-zero weights"),
        ("ibm_vec4.gltf", |g, _| { g["accessors"][5]["type"] = json!("VEC4"); g["accessors"][5]["count"] = json!(8); }, "skins[0].inverseBindMatrices (accessors[5]): is VEC4 of FLOAT, need MAT4 of FLOAT"),
        ("ibm_too_few.gltf", |g, _| g["accessors"][5]["count"] = json!(1), "skins[0].inverseBindMatrices: 1 matrices for 2 joints"),
        ("ibm_nan.gltf", |_, b| put(b, IBMS + 64 + 52, &[f32::NAN]), "skins[0].inverseBindMatrices (accessors[5]): element 1 is not finite"),
        ("cycle.gltf", |g, _| g["nodes"][2]["children"] = json!([1]), "the node hierarchy has a cycle"),
        ("self_child.gltf", |g, _| g["nodes"][2]["children"] = json!([2]), "nodes[2].children: nodes[2] is its own child"),
        ("two_parents.gltf", |g, _| g["nodes"][0]["children"] = json!([2]), "nodes[2] is already a child of nodes[0]"),
        ("scene_child.gltf", |g, _| g["scenes"][0]["nodes"] = json!([0, 2]), "scenes[0].nodes: nodes[2] has a parent; scene nodes must be roots"),
        ("missing_node.gltf", |g, _| g["animations"][0]["channels"][0]["target"]["node"] = json!(9), "animations[0].channels[0].target.node: nodes[9] does not exist (3 nodes)"),
        ("bad_path.gltf", |g, _| g["animations"][0]["channels"][0]["target"]["path"] = json!("colour"), "animations[0].channels[0].target.path: is not translation, rotation, scale or weights"),
        ("missing_accessor.gltf", |g, _| g["meshes"][0]["primitives"][0]["indices"] = json!(40), "meshes[0].primitives[0].indices: refers to an index that does not exist"),
        ("nan_time.gltf", |_, b| put(b, TIMES + 4, &[f32::NAN]), "animations[0].samplers[0].input (accessors[6]): element 1 is not finite"),
        ("decreasing_time.gltf", |_, b| put(b, TIMES, &[2.0, 1.0]), "animations[0].samplers[0].input (accessors[6]): key times are not strictly increasing: time 1 is 1, after 2"),
        ("repeated_time.gltf", |_, b| put(b, TIMES, &[1.0, 1.0]), "key times are not strictly increasing"),
        ("negative_time.gltf", |_, b| put(b, TIMES, &[-1.0]), "key time 0 is -1 (times start at 0 or later)"),
        ("cubic_count.gltf", |g, _| g["accessors"][8]["count"] = json!(4), "animations[0].samplers[1]: 4 outputs for 2 CUBICSPLINE keys (need 6 = 3 × 2)"),
        ("linear_count.gltf", |g, _| g["accessors"][7]["count"] = json!(1), "animations[0].samplers[0]: 1 outputs for 2 LINEAR keys (need 2)"),
        ("zero_rotation_key.gltf", |_, b| put(b, ROTATIONS, &[0.0, 0.0, 0.0, 0.0]), "animations[0].samplers[0].output: rotation key 0 is a zero quaternion"),
        ("rotation_vec3.gltf", |g, _| g["accessors"][7]["type"] = json!("VEC3"), "animations[0].samplers[0].output (accessors[7]): is VEC3 of FLOAT, need VEC4"),
        ("same_target.gltf", |g, _| g["animations"][0]["channels"][1] = json!({"sampler": 0, "target": {"node": 2, "path": "rotation"}}), "animations[0]: two channels animate nodes[2].rotation"),
        ("weights_no_morph.gltf", |g, _| g["animations"][0]["channels"][0]["target"]["path"] = json!("weights"), "animations[0].channels[0]: animates the weights of nodes[2], which has no morph targets"),
        ("shear_far_away.gltf", |g, _| g["nodes"][1]["matrix"] = json!([1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 10000, 1, 0, 1]), "nodes[1].matrix: cannot be decomposed"),
        ("shear_matrix.gltf", |g, _| g["nodes"][1]["matrix"] = json!([1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]), "nodes[1].matrix: cannot be decomposed into translation, rotation and scale"),
        ("zero_node_rotation.gltf", |g, _| g["nodes"][2]["rotation"] = json!([0, 0, 0, 0]), "nodes[2].rotation: is a zero quaternion"),
        ("sparse_outside.gltf", |g, b| { b[INDICES..INDICES + 2].copy_from_slice(&99u16.to_le_bytes()); g["accessors"][0]["sparse"] = json!({"count": 1, "indices": {"bufferView": 4, "componentType": 5123}, "values": {"bufferView": 0}}); }, "sparse index 0 is 99: indices must increase and stay below 3"),
        ("skin_without_joints_attr.gltf", |g, _| { let a = g["meshes"][0]["primitives"][0]["attributes"].as_object_mut().unwrap(); a.remove("JOINTS_0"); a.remove("WEIGHTS_0"); }, "nodes[0]: has skins[0] but meshes[0].primitives[0] has no JOINTS_0/WEIGHTS_0"),
        ("morph_mesh_weights.gltf", |g, _| { g["meshes"][0]["primitives"][0]["targets"] = json!([{"POSITION": 1}]); g["meshes"][0]["weights"] = json!([0.5, 0.5]); }, "meshes[0].weights: 2 weights, but the mesh has 1 morph targets"),
        ("morph_node_weights.gltf", |g, _| { g["meshes"][0]["primitives"][0]["targets"] = json!([{"POSITION": 1}]); g["nodes"][0]["weights"] = json!([1, 0, 0]); }, "nodes[0].weights: 3 weights, but its mesh has 1 morph targets"),
        ("morph_primitives.gltf", |g, _| { let p = g["meshes"][0]["primitives"][0].clone(); g["meshes"][0]["primitives"][0]["targets"] = json!([{"POSITION": 1}]); g["meshes"][0]["primitives"].as_array_mut().unwrap().push(p); }, "meshes[0].primitives[1]: 0 morph targets, but primitive 0 has 1"),
        ("morph_target_count.gltf", |g, _| { g["accessors"].as_array_mut().unwrap().push(json!({"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC3"})); g["meshes"][0]["primitives"][0]["targets"] = json!([{"NORMAL": 1}, {"POSITION": 9}]); }, "meshes[0].primitives[0].targets[1].POSITION (accessors[9]): 2 elements, but POSITION has 3"),
        ("morph_nan_delta.gltf", |g, b| { put(b, CUBIC + 16, &[f32::NAN]); g["accessors"].as_array_mut().unwrap().push(json!({"bufferView": 8, "componentType": 5126, "count": 3, "type": "VEC3"})); g["meshes"][0]["primitives"][0]["targets"] = json!([{"POSITION": 9}]); }, "meshes[0].primitives[0].targets[0].POSITION (accessors[9]): element 1 is not finite"),
        ("morph_track_width.gltf", |g, _| { g["meshes"][0]["primitives"][0]["targets"] = json!([{"POSITION": 1}, {"POSITION": 1}]); g["animations"][0]["channels"][0]["target"] = json!({"node": 0, "path": "weights"}); g["animations"][0]["samplers"][0]["output"] = json!(9); g["accessors"].as_array_mut().unwrap().push(json!({"bufferView": 6, "componentType": 5126, "count": 2, "type": "SCALAR"})); }, "animations[0].samplers[0]: 2 outputs for 2 LINEAR keys (need 4 = 2 targets × 2)"),
        ("texcoord1_count.gltf", |g, _| { g["accessors"].as_array_mut().unwrap().push(json!({"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC2"})); g["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = json!(9); }, "meshes[0].primitives[0].attributes.TEXCOORD_1: 2 elements, but POSITION has 3"),
        ("transform_inf.gltf", |g, _| with_material(g, json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "extensions": {"KHR_texture_transform": {"rotation": 1e39}}}}})), "materials[0].pbrMetallicRoughness.baseColorTexture.extensions.KHR_texture_transform.rotation: is inf (it must be finite)"),
        ("normal_transform_inf.gltf", |g, _| with_material(g, json!({"normalTexture": {"index": 0, "extensions": {"KHR_texture_transform": {"scale": [1e39, 1.0]}}}})), "materials[0].normalTexture.extensions.KHR_texture_transform.scale: is inf"),
        ("normal_transform_offset.gltf", |g, _| with_material(g, json!({"normalTexture": {"index": 0, "extensions": {"KHR_texture_transform": {"offset": [0.5]}}}})), "materials[0].normalTexture.extensions.KHR_texture_transform: invalid length 1"),
        ("json_array.gltf", |g, _| *g = json!([1, 2, 3]), "not a glTF 2.0 file"),
    ]
}

/// Checks one file with the importer and with both commands: each names it as given.
fn refused(path: &Path, problem: &str) {
    let file = path.to_str().unwrap();
    let err = marrow::import::load(path).expect_err(file).to_string();
    assert!(err.starts_with(&format!("{file}: ")), "{err}");
    assert!(
        err.contains(problem),
        "{file}: expected '{problem}', got '{err}'"
    );
    assert!(!err.contains('\n'), "{err}");
    let p = path.to_str().unwrap();
    assert_one_line_error(&marrow(&["inspect", p]), 1, file, problem);
    assert_one_line_error(
        &marrow(&["pose", p, "--time", "0.5", "--json"]),
        1,
        file,
        problem,
    );
}

#[test]
fn the_valid_base_model_loads_and_poses() {
    let dir = scratch("valid");
    let (g, b) = valid();
    let path = dir.join("valid.gltf");
    std::fs::write(&path, encode(g, &b)).unwrap();
    let model = marrow::import::load(&path).unwrap();
    assert_eq!(model.clips[0].duration(), 1.0);
    let out = marrow(&["pose", path.to_str().unwrap(), "--time", "1", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: Value = serde_json::from_str(&stdout(&out)).unwrap();
    // At t = 1 the hip has moved 1 along x and the knee turned 90° about z: vertex 0, bound
    // wholly to the hip, moves to (1, 0, 0); vertex 2, bound wholly to the knee at its pivot,
    // to the knee's origin (1, 1, 0).
    let p = &v["meshes"][0]["positions"];
    let close = |got: &Value, want: [f32; 3]| {
        (0..3).all(|i| (got[i].as_f64().unwrap() as f32 - want[i]).abs() < 1e-6)
    };
    assert!(close(&p[0], [1.0, 0.0, 0.0]), "{p}");
    assert!(close(&p[2], [1.0, 1.0, 0.0]), "{p}");
}

#[test]
fn odd_but_valid_inputs_load() {
    let dir = scratch("odd");
    let pose_of = |name: &str, g: Value, b: &[u8]| -> Value {
        let path = dir.join(name);
        std::fs::write(&path, encode(g, b)).unwrap();
        let out = marrow(&["pose", path.to_str().unwrap(), "--time", "1", "--json"]);
        assert!(out.status.success(), "{name}: {}", stderr(&out));
        serde_json::from_str(&stdout(&out)).unwrap()
    };
    // A node matrix that scales to nothing hides the node: accepted like scale [0, 0, 0].
    let (mut g, b) = valid();
    g["nodes"][1]["matrix"] = json!([0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 3, 4, 1]);
    g["animations"][0]["channels"].as_array_mut().unwrap().pop();
    let p = pose_of("hidden.gltf", g, &b);
    assert_eq!(p["meshes"][0]["positions"][0], json!([2.0, 3.0, 4.0]));
    // A rotation key far from unit length is normalised: (0.5, 0, 0, 0) is a half turn about x.
    let (g, mut b) = valid();
    put(&mut b, ROTATIONS + 16, &[0.5, 0.0, 0.0, 0.0]);
    let p = pose_of("long_key.gltf", g, &b);
    let knee = &p["nodes"][2]["world"];
    assert_eq!(
        (knee[5].as_f64().unwrap(), knee[10].as_f64().unwrap()),
        (-1.0, -1.0),
        "{knee}"
    );
    // Weights near f32::MAX still normalise instead of collapsing to zero.
    let (g, mut b) = valid();
    put(&mut b, WEIGHTS + 16, &[3e38, 3e38]);
    let model = marrow::import::from_bytes("big.gltf", &encode(g, &b), None).unwrap();
    assert_eq!(
        model.meshes[0].primitives[0].influences[0].weights[1],
        [0.5, 0.5, 0.0, 0.0]
    );
}

#[test]
fn every_malformed_json_model_is_refused() {
    let dir = scratch("malformed");
    for (name, mutate, problem) in json_cases() {
        let (mut g, mut b) = valid();
        mutate(&mut g, &mut b);
        let path = dir.join(name);
        std::fs::write(&path, encode(g, &b)).unwrap();
        refused(&path, problem);
    }
}

#[test]
fn broken_files_and_glb_containers_are_refused() {
    let dir = scratch("glb");
    let fox = std::fs::read(FOX).unwrap();
    let mut cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.glb", vec![], "empty file"),
        (
            "random.glb",
            (0..4096u32)
                .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
                .collect(),
            "not a glTF 2.0 file",
        ),
        (
            "truncated_json.gltf",
            br#"{"asset": {"version": "2.0"}, "nodes": [{"#.to_vec(),
            "not a glTF 2.0 file",
        ),
        (
            "header_only.glb",
            fox[..10].to_vec(),
            "GLB header: truncated: 10 bytes",
        ),
        (
            "truncated.glb",
            fox[..fox.len() / 2].to_vec(),
            "GLB header: claims 162852 bytes, but the file has 81426",
        ),
    ];
    let mut lying_chunk = fox.clone();
    lying_chunk[12..16].copy_from_slice(&0x7fff_fff0u32.to_le_bytes());
    cases.push((
        "lying_chunk.glb",
        lying_chunk,
        "GLB chunk 0: claims 2147483632 bytes",
    ));
    let mut version = fox.clone();
    version[4] = 1;
    cases.push((
        "version1.glb",
        version,
        "GLB header: container version 1, need 2",
    ));
    let mut bin_first = fox.clone();
    bin_first[16..20].copy_from_slice(&0x004E_4942u32.to_le_bytes());
    cases.push(("bin_first.glb", bin_first, "the first chunk must be JSON"));
    let mut no_bin = fox.clone();
    let json_len = u32::from_le_bytes(fox[12..16].try_into().unwrap()) as usize;
    no_bin.truncate(20 + json_len);
    let len = no_bin.len() as u32;
    no_bin[8..12].copy_from_slice(&len.to_le_bytes());
    cases.push((
        "no_bin.glb",
        no_bin,
        "buffers[0]: has no uri and there is no GLB binary chunk",
    ));
    // A GLB file with a .gltf name still loads: the content decides, not the name.
    let mislabelled = dir.join("fox_really.gltf");
    std::fs::write(&mislabelled, &fox).unwrap();
    assert!(marrow::import::load(&mislabelled).is_ok());
    for (name, bytes, problem) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        refused(&path, problem);
    }
}

#[test]
fn external_buffers_are_checked_against_their_real_size() {
    let dir = scratch("external");
    let (mut g, b) = valid();
    g["buffers"][0]["uri"] = json!("tri%20data.bin");
    std::fs::write(dir.join("tri data.bin"), &b).unwrap();
    let ok = dir.join("external.gltf");
    std::fs::write(&ok, encode(g.clone(), &b)).unwrap();
    assert!(marrow::import::load(&ok).is_ok());
    std::fs::write(dir.join("tri data.bin"), &b[..100]).unwrap();
    refused(
        &ok,
        "buffers[0]: tri%20data.bin has 100 bytes, but byteLength is 392",
    );
}

/// `text` with the first match of `from` after `marker` replaced by `to`.
fn edit_after(text: &str, marker: &str, from: &str, to: &str) -> String {
    let start = text.find(marker).expect(marker);
    let at = start + text[start..].find(from).expect(from);
    format!("{}{to}{}", &text[..at], &text[at + from.len()..])
}

#[test]
fn malformed_fbx_files_are_refused_in_one_line() {
    let dir = scratch("fbx");
    let binary = std::fs::read(asset("RiggedSimple/FBX/RiggedSimple.fbx")).unwrap();
    let ascii = std::fs::read_to_string(asset("RiggedSimple/FBX/RiggedSimple_ascii.fbx")).unwrap();
    let morph = std::fs::read_to_string(asset("SimpleMorph/FBX/SimpleMorph_ascii.fbx")).unwrap();
    let mut cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "truncated.fbx",
            binary[..binary.len() / 2].to_vec(),
            "not a readable FBX file: Bad DEFLATE data",
        ),
        (
            "header_only.fbx",
            binary[..30].to_vec(),
            "not a readable FBX file: Truncated file",
        ),
        (
            "not_fbx.fbx",
            (0..4096u32)
                .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
                .collect(),
            "not a readable FBX file: Not an FBX file",
        ),
        (
            "truncated_ascii.fbx",
            ascii.as_bytes()[..ascii.len() / 2].to_vec(),
            "not a readable FBX file: Failed to load (expected '}', reading an ASCII node, in Objects)",
        ),
    ];
    // An array that claims 2^28 doubles: refused before it is allocated.
    let mut huge = binary.clone();
    let at = huge.windows(8).position(|w| w == b"Vertices").unwrap() + 9;
    huge[at..at + 4].copy_from_slice(&0x1000_0000u32.to_le_bytes());
    cases.push((
        "huge_array.fbx",
        huge,
        "not a readable FBX file: Memory limit exceeded",
    ));
    let curve = "AnimationCurve: 448782061, \"AnimCurve::\", \"\" {";
    let edits: [(&str, String, &str); 8] = [
        (
            "bad_number.fbx",
            ascii.replacen("a: -1.3435878543077706e-07,", "a: -1.34.358e-07,", 1),
            "Failed to load (a malformed number, reading an ASCII node, in Objects)",
        ),
        (
            "no_key_times.fbx",
            edit_after(&ascii, curve, "KeyTime: *51", "KeyTimes: *51"),
            "Failed to load (no KeyTime array, reading an animation curve, in Objects)",
        ),
        (
            "key_count.fbx",
            {
                // The curve's values lose their last entry.
                let start = ascii.find(curve).unwrap();
                let values = start + ascii[start..].find("KeyValueFloat: *51").unwrap();
                let end = values + ascii[values..].find("\n\t\t}").unwrap();
                let comma = values + ascii[values..end].rfind(',').unwrap();
                format!("{}{}", &ascii[..comma], &ascii[end..])
            },
            "Failed to load (its key times and values differ in count, reading an animation curve, in Objects)",
        ),
        (
            "cycle.fbx",
            // The armature's parent becomes its own grandchild.
            ascii.replacen(
                "C: \"OO\", 905621649, 542343780",
                "C: \"OO\", 905621649, 303175550",
                1,
            ),
            "not a readable FBX file: Cyclic node hierarchy",
        ),
        (
            "no_vertices.fbx",
            {
                let start = ascii.find("Vertices: *480 {").unwrap();
                let end = start + ascii[start..].find('}').unwrap();
                format!(
                    "{}Vertices: *0 {{\n\t\t\ta: \n\t\t{}",
                    &ascii[..start],
                    &ascii[end..]
                )
            },
            "not a readable FBX file: Failed to load (a polygon's vertex index is beyond the vertices, reading a mesh, in Objects)",
        ),
        (
            "negative_weight.fbx",
            edit_after(
                &ascii,
                "\"SubDeformer::Bone\", \"Cluster\"",
                "Weights: *96 {\n\t\t\ta: 1,",
                "Weights: *96 {\n\t\t\ta: -0.5,",
            ),
            "skin 'Armature': weight -0.5 (weights are 0 or more)",
        ),
        (
            "dual_quaternion.fbx",
            ascii.replacen(
                "\"Deformer::Armature\", \"Skin\" {",
                "\"Deformer::Armature\", \"Skin\" {\n\t\tSkinningType: \"DualQuaternion\"",
                1,
            ),
            "skin 'Armature': DualQuaternion skinning is not supported (linear is)",
        ),
        (
            "in_between.fbx",
            {
                // A second shape on channel target_0, reached at 50 % before the first at 100 %.
                let start = morph.find("\tGeometry: 511268800").unwrap();
                let end = start + morph[start..].find("\n\t}\n").unwrap() + 4;
                let half = morph[start..end]
                    .replace("511268800", "511268801")
                    .replace("Geometry::target_0", "Geometry::target_0_half");
                let text = format!("{}{half}{}", &morph[..end], &morph[end..]);
                let text = edit_after(
                    &text,
                    "\"SubDeformer::target_0\", \"BlendShapeChannel\"",
                    "FullWeights: *1 {\n\t\t\ta: 100",
                    "FullWeights: *2 {\n\t\t\ta: 50,100",
                );
                text.replacen(
                    "C: \"OO\", 511268800, 671170374",
                    "C: \"OO\", 511268801, 671170374\n\tC: \"OO\", 511268800, 671170374",
                    1,
                )
            },
            "blend channel 'target_0': has 1 in-between shape (they are not supported)",
        ),
    ];
    for (name, text, problem) in edits {
        cases.push((name, text.into_bytes(), problem));
    }
    for (name, bytes, problem) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        refused(&path, problem);
    }
    // ASCII array counts are hints: a count that lies about values that are all there loads.
    let lying = dir.join("lying_count.fbx");
    std::fs::write(
        &lying,
        ascii.replacen("Vertices: *480 {", "Vertices: *9999999 {", 1),
    )
    .unwrap();
    assert!(marrow::import::load(&lying).is_ok());
}
