//! Import paths the sample models do not reach: eight influences from two sets with UNSIGNED_BYTE
//! joints and normalized UNSIGNED_SHORT weights, a model whose nodes are listed children first,
//! texture transforms and a second texture coordinate set.

use base64::Engine;
use marrow::evaluate::cpu_pose;
use serde_json::json;

/// Eight joints under one root, joint i at x = i with identity inverse bind matrices, so joint
/// i's palette entry is a translation by i along x.
fn eight_joint_model() -> Vec<u8> {
    let mut b: Vec<u8> = Vec::new();
    // Two vertices at the origin.
    b.extend([0.0f32; 6].iter().flat_map(|x| x.to_le_bytes()));
    // JOINTS_0 / JOINTS_1 as bytes: vertex 0 uses all eight joints, vertex 1 joint 7 alone.
    b.extend([0u8, 1, 2, 3, 0, 0, 0, 0]);
    b.extend([4u8, 5, 6, 7, 7, 0, 0, 0]);
    // WEIGHTS_0 / WEIGHTS_1 as normalized shorts, deliberately not summing to 1: vertex 0 has
    // eight equal weights, 0.125 each after renormalisation; vertex 1 one weight, in set 1.
    let w = |v: [u16; 8]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    b.extend(w([3000, 3000, 3000, 3000, 0, 0, 0, 0]));
    b.extend(w([3000, 3000, 3000, 3000, 40000, 0, 0, 0]));
    let view = |offset: usize, length: usize| json!({"buffer": 0, "byteOffset": offset, "byteLength": length});
    let mut nodes = vec![json!({"name": "mesh", "mesh": 0, "skin": 0})];
    for i in 0..8 {
        nodes.push(json!({"name": format!("j{i}"), "translation": [i as f32, 0.0, 0.0]}));
    }
    // The root comes last, after the children it lists.
    nodes.push(json!({"name": "root", "children": [1, 2, 3, 4, 5, 6, 7, 8]}));
    let gltf = json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0, 9]}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "JOINTS_0": 1, "JOINTS_1": 2, "WEIGHTS_0": 3, "WEIGHTS_1": 4}, "mode": 0}]}],
        "skins": [{"joints": [1, 2, 3, 4, 5, 6, 7, 8]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0]},
            {"bufferView": 1, "byteOffset": 0, "componentType": 5121, "count": 2, "type": "VEC4"},
            {"bufferView": 1, "byteOffset": 8, "componentType": 5121, "count": 2, "type": "VEC4"},
            {"bufferView": 2, "byteOffset": 0, "componentType": 5123, "normalized": true, "count": 2, "type": "VEC4"},
            {"bufferView": 2, "byteOffset": 16, "componentType": 5123, "normalized": true, "count": 2, "type": "VEC4"}
        ],
        "bufferViews": [view(0, 24), view(24, 16), view(40, 32)],
        "buffers": [{"byteLength": b.len(), "uri": format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&b))}]
    });
    serde_json::to_vec(&gltf).unwrap()
}

#[test]
fn two_influence_sets_give_eight_influences() {
    let model = marrow::import::from_bytes("Eight.gltf", &eight_joint_model(), None).unwrap();
    let prim = &model.meshes[0].primitives[0];
    assert_eq!(prim.influences.len(), 2);
    assert_eq!(prim.max_influences(), 8);
    // 3000 / 65535 each, renormalised over both sets: exactly 1/8.
    for set in &prim.influences {
        for w in &set.weights[0] {
            assert!((w - 0.125).abs() < 1e-6, "{w}");
        }
    }
    let pose = cpu_pose(&model, None, 0.0);
    let p = &pose.meshes[0].positions;
    // Vertex 0: the mean of joints 0..7 along x, 3.5; vertex 1: joint 7 alone, from the second
    // set only (its first set is all zero), with its weight 40000/65535 renormalised to 1.
    assert!((p[0][0] - 3.5).abs() < 1e-5, "{p:?}");
    assert!((p[1][0] - 7.0).abs() < 1e-5, "{p:?}");
    assert!(pose.meshes[0].skinned);
}

#[test]
fn nodes_listed_children_first_still_pose_parent_first() {
    let model = marrow::import::from_bytes("Eight.gltf", &eight_joint_model(), None).unwrap();
    let pose = cpu_pose(&model, None, 0.0);
    // Output keeps the file's order and indices.
    assert_eq!(pose.nodes[9].name.as_deref(), Some("root"));
    assert_eq!(pose.nodes[3].parent, Some(9));
    assert_eq!(pose.nodes[3].world[12], 2.0);
    // Internally every parent precedes its children.
    assert!(model.skeleton.is_ordered());
    assert_eq!(
        model.nodes[model.scene_roots[1] as usize].name.as_deref(),
        Some("root")
    );
}

#[test]
fn external_files_need_a_folder() {
    let mut gltf: serde_json::Value = serde_json::from_slice(&eight_joint_model()).unwrap();
    gltf["buffers"][0]["uri"] = json!("data.bin");
    let err = marrow::import::from_bytes("Eight.gltf", &serde_json::to_vec(&gltf).unwrap(), None)
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "Eight.gltf: buffers[0]: refers to an external file, which this source cannot resolve"
    );
}

/// A normal-mapped primitive without TANGENT gets MikkTSpace tangents: along +u, unit length,
/// with the handedness its texture coordinates give; primitives without normal maps get none.
#[test]
fn normal_maps_get_generated_tangents() {
    let model = marrow::import::load(std::path::Path::new("tests/assets/Materials.gltf")).unwrap();
    let mut mapped = 0;
    for mesh in &model.meshes {
        for p in &mesh.primitives {
            let material = &model.materials[p.material.unwrap() as usize];
            match (&p.tangents, material.normal_texture) {
                (Some(t), Some(_)) => {
                    assert!(p.tangents_generated);
                    for t in t {
                        // The domes quad runs u along +x and v along +z, the normal +y.
                        assert!((t.truncate() - glam::Vec3::X).length() < 1e-5, "{t}");
                        assert_eq!(t.w, -1.0);
                    }
                    mapped += 1;
                }
                (None, None) => {}
                other => panic!(
                    "tangents {:?} for normal texture {:?}",
                    other.0.is_some(),
                    other.1
                ),
            }
        }
    }
    assert_eq!(mapped, 1);
}

/// Sixteen joints, joint i at x = i (identity inverse binds), and two vertices at the origin
/// whose influences come in four sets: vertex 0 has all sixteen (eight of 0.12 on joints 0..7,
/// eight of 0.005 on joints 8..15), vertex 1 only joint 15, from the fourth set.
fn sixteen_influence_model() -> Vec<u8> {
    let mut b: Vec<u8> = Vec::new();
    b.extend([0.0f32; 6].iter().flat_map(|x| x.to_le_bytes()));
    // JOINTS_0..3 as bytes, each accessor 8 bytes (two vertices).
    for set in 0..4u8 {
        b.extend([4 * set, 4 * set + 1, 4 * set + 2, 4 * set + 3]);
        b.extend(if set == 3 { [15, 0, 0, 0] } else { [0; 4] });
    }
    // WEIGHTS_0..3 as floats, each accessor 32 bytes.
    for set in 0..4 {
        let w = if set < 2 { 0.12f32 } else { 0.005 };
        let second = if set == 3 {
            [1.0f32, 0.0, 0.0, 0.0]
        } else {
            [0.0; 4]
        };
        b.extend([w; 4].iter().chain(&second).flat_map(|x| x.to_le_bytes()));
    }
    let mut nodes = vec![json!({"name": "mesh", "mesh": 0, "skin": 0})];
    for i in 0..16 {
        nodes.push(json!({"name": format!("j{i}"), "translation": [i as f32, 0.0, 0.0]}));
    }
    let mut attributes = json!({"POSITION": 0});
    let mut accessors = vec![
        json!({"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0]}),
    ];
    for set in 0..4 {
        attributes[format!("JOINTS_{set}")] = json!(accessors.len());
        accessors.push(json!({"bufferView": 1, "byteOffset": 8 * set, "componentType": 5121, "count": 2, "type": "VEC4"}));
        attributes[format!("WEIGHTS_{set}")] = json!(accessors.len());
        accessors.push(json!({"bufferView": 2, "byteOffset": 32 * set, "componentType": 5126, "count": 2, "type": "VEC4"}));
    }
    let view = |offset: usize, length: usize| json!({"buffer": 0, "byteOffset": offset, "byteLength": length});
    let gltf = json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": (0..17).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": attributes, "mode": 0}]}],
        "skins": [{"joints": (1..17).collect::<Vec<_>>()}],
        "accessors": accessors,
        "bufferViews": [view(0, 24), view(24, 32), view(56, 128)],
        "buffers": [{"byteLength": b.len(), "uri": format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&b))}]
    });
    serde_json::to_vec(&gltf).unwrap()
}

/// Four influence sets open: each vertex keeps its eight strongest influences, renormalised,
/// the import says what it dropped, and the pose stays within what the dropped weights can move
/// it from an evaluation with every influence.
#[test]
fn more_than_two_influence_sets_keep_the_strongest_eight() {
    let model =
        marrow::import::from_bytes("Sixteen.gltf", &sixteen_influence_model(), None).unwrap();
    let prim = &model.meshes[0].primitives[0];
    assert_eq!(prim.influences.len(), 2);
    assert_eq!(model.notes.len(), 1, "{:?}", model.notes);
    assert!(
        model.notes[0]
            .starts_with("meshes[0].primitives[0]: 1 vertices had more than 8 influences")
            && model.notes[0].ends_with("(largest weight dropped: 0.0050)"),
        "{}",
        model.notes[0]
    );
    let pose = cpu_pose(&model, None, 0.0);
    let p = &pose.meshes[0].positions;
    // Every influence: x = Σ wᵢ·i = 0.12·(0+…+7) + 0.005·(8+…+15) = 3.82. The eight kept,
    // renormalised to 0.125 each: 3.5; the dropped 0.04 of weight moves it at most 0.04 · 15.
    let every_influence = 0.12 * 28.0 + 0.005 * 92.0;
    assert!((p[0][0] - 3.5).abs() < 1e-5, "{p:?}");
    assert!((p[0][0] - every_influence).abs() <= 0.04 * 15.0);
    // Vertex 1's one influence is in the fourth set: nothing dropped, exactly joint 15.
    assert!((p[1][0] - 15.0).abs() < 1e-5, "{p:?}");
}

/// `TextureTransform.gltf`: TEXCOORD_1 is read where a primitive has it; each texture use keeps
/// its set (the extension's `texCoord` over the reference's, on `textureInfo` and on the normal
/// texture alike) and its offset, rotation and scale; a texture on set 2 is noted; tangents for
/// a normal map on set 1 follow set 1.
#[test]
fn texture_transforms_and_the_second_set_are_imported() {
    use glam::{Vec2, Vec3};
    use marrow::model::TextureTransform;
    let model =
        marrow::import::load(std::path::Path::new("tests/assets/TextureTransform.gltf")).unwrap();
    let prim = |m: usize| &model.meshes[m].primitives[0];
    assert!(prim(0).uvs1.is_none());
    // Corners from the bottom left, anticlockwise: set 1 runs u up the quad and v across it.
    let uv1: Vec<Vec2> = [[0.1, 0.3], [0.1, 0.9], [0.9, 0.9], [0.9, 0.3]]
        .map(Vec2::from)
        .to_vec();
    for (got, want) in prim(5).uvs1.as_ref().unwrap().iter().zip(&uv1) {
        assert!((*got - *want).length() < 1e-6, "{got} {want}");
    }
    let material = |m: usize| &model.materials[m];
    let identity = TextureTransform::default();
    let base = material(5).base_color_texture.unwrap();
    assert_eq!((base.tex_coord, base.transform), (1, identity));
    let overridden = material(6).base_color_texture.unwrap();
    assert_eq!(overridden.tex_coord, 1);
    assert_eq!(
        overridden.transform,
        TextureTransform {
            offset: Vec2::new(0.2, 0.0),
            rotation: -0.4,
            scale: Vec2::ONE,
        }
    );
    let normal = material(10).normal_texture.unwrap();
    assert_eq!(normal.tex_coord, 1);
    assert_eq!(
        normal.transform,
        TextureTransform {
            offset: Vec2::new(0.1, 0.2),
            rotation: 1.0,
            scale: Vec2::new(2.5, 1.0),
        }
    );
    let emissive = material(8).emissive_texture.unwrap();
    assert_eq!(emissive.tex_coord, 1);
    assert_eq!(emissive.transform.rotation, 0.8);
    let mr = material(9).metallic_roughness_texture.unwrap();
    assert_eq!((mr.tex_coord, mr.transform.scale), (0, Vec2::new(3.0, 1.5)));
    assert_eq!(material(7).base_color_texture.unwrap().tex_coord, 2);
    assert_eq!(
        model.notes,
        [
            "materials[7].pbrMetallicRoughness.baseColorTexture reads TEXCOORD_2, but only \
          TEXCOORD_0 and TEXCOORD_1 are imported: drawn with its factor alone"
        ]
    );
    // Set 1's u grows up the quad (+y), its v across it: MikkTSpace's tangent is +y, and the
    // bitangent, cross(normal, tangent) × w, is +x.
    let normal_mapped = prim(10);
    assert!(normal_mapped.tangents_generated);
    for t in normal_mapped.tangents.as_ref().unwrap() {
        assert!((t.truncate() - Vec3::Y).length() < 1e-5, "{t}");
        assert!(
            (Vec3::Z.cross(t.truncate()) * t.w - Vec3::X).length() < 1e-5,
            "{t}"
        );
    }
}

/// A texture on TEXCOORD_1 of a primitive without that set is one note per primitive, and a
/// normal map there gets no tangents (the renderer draws those textures' factors alone).
#[test]
fn textures_on_a_missing_second_set_are_noted() {
    let bytes = std::fs::read("tests/assets/TextureTransform.gltf").unwrap();
    let mut gltf: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
    gltf["materials"][8]["pbrMetallicRoughness"]["baseColorTexture"] =
        serde_json::json!({"index": 0, "texCoord": 1});
    for mesh in [5, 8, 10] {
        let attributes = gltf["meshes"][mesh]["primitives"][0]["attributes"]
            .as_object_mut()
            .unwrap();
        assert!(attributes.remove("TEXCOORD_1").is_some());
    }
    let bytes = serde_json::to_vec(&gltf).unwrap();
    let model = marrow::import::from_bytes("Without.gltf", &bytes, None).unwrap();
    let missing: Vec<&String> = model
        .notes
        .iter()
        .filter(|n| n.contains("no TEXCOORD_1"))
        .collect();
    assert_eq!(
        missing,
        [
            "meshes[5].primitives[0] has no TEXCOORD_1, which the base colour texture of \
             materials[5] reads: drawn with its factor alone",
            "meshes[8].primitives[0] has no TEXCOORD_1, which the base colour and emissive \
             textures of materials[8] read: drawn with their factors alone",
            "meshes[10].primitives[0] has no TEXCOORD_1, which the normal texture of \
             materials[10] reads: drawn with its factor alone",
        ]
    );
    assert!(model.meshes[10].primitives[0].tangents.is_none());
    let full =
        marrow::import::load(std::path::Path::new("tests/assets/TextureTransform.gltf")).unwrap();
    assert!(!full.notes.iter().any(|n| n.contains("no TEXCOORD_1")));
}
