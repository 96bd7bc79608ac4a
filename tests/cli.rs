//! `marrow inspect` and `marrow pose` on every sample model, and their bad-input paths.

mod common;
use common::*;
use serde_json::{json, Value};
use std::path::PathBuf;

#[test]
fn inspect_every_sample_model_as_text_and_json() {
    for model in sample_models() {
        let path = model.to_str().unwrap();
        let text = marrow(&["inspect", path]);
        assert!(text.status.success(), "{path}: {}", stderr(&text));
        let name = model.file_name().unwrap().to_str().unwrap();
        assert!(stdout(&text).starts_with(&format!("{name}: ")));
        let json = marrow(&["inspect", path, "--json"]);
        assert!(json.status.success(), "{path}: {}", stderr(&json));
        let v: Value = serde_json::from_str(&stdout(&json)).unwrap();
        assert_eq!(v["model"], name);
        assert!(!v["nodes"].as_array().unwrap().is_empty());
    }
}

#[test]
fn inspect_reports_what_the_files_hold() {
    let out = marrow(&["inspect", PathBuf::from(FOX).to_str().unwrap(), "--json"]);
    let v: Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(v["nodes"].as_array().unwrap().len(), 26);
    assert_eq!(v["skins"][0]["joints"].as_array().unwrap().len(), 24);
    let clips: Vec<&str> = v["clips"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(clips, ["Survey", "Walk", "Run"]);
    assert_eq!(v["clips"][1]["channels"], 21);
    assert_eq!(v["clips"][1]["interpolation"][0], "LINEAR");
    assert_eq!(v["meshes"][0]["primitives"][0]["vertices"], 1728);
    assert_eq!(v["meshes"][0]["primitives"][0]["max_influences"], 4);
    let joints = v["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|n| n["joint"] == true)
        .count();
    assert_eq!(joints, 24);

    let out = marrow(&[
        "inspect",
        asset("InterpolationTest/glTF-Binary/InterpolationTest.glb")
            .to_str()
            .unwrap(),
    ]);
    let text = stdout(&out);
    for mode in ["STEP", "LINEAR", "CUBICSPLINE"] {
        assert_eq!(text.matches(&format!("({mode})")).count(), 3, "{text}");
    }
    let out = marrow(&[
        "inspect",
        asset("RiggedSimple/glTF-Binary/RiggedSimple.glb")
            .to_str()
            .unwrap(),
    ]);
    assert!(stdout(&out).contains("160 vertices"));
}

/// Optional extensions marrow does not read are listed and ignored, beside those it reads; the
/// same extension required is refused by name, in one line.
#[test]
fn inspect_lists_the_extensions_read_and_ignored() {
    let original = asset("SimpleSkin/glTF-Embedded/SimpleSkin.gltf");
    let text = stdout(&marrow(&["inspect", original.to_str().unwrap()]));
    assert!(!text.contains("extensions:"), "{text}");
    let v: Value = serde_json::from_str(&stdout(&marrow(&[
        "inspect",
        original.to_str().unwrap(),
        "--json",
    ])))
    .unwrap();
    assert_eq!(v["extensions"], json!({"read": [], "ignored": []}));

    let dir = scratch("extensions");
    let mut g: Value = serde_json::from_slice(&std::fs::read(&original).unwrap()).unwrap();
    g["extensionsUsed"] = json!([
        "KHR_lights_punctual",
        "KHR_materials_emissive_strength",
        "EXT_frobnicate"
    ]);
    g["extensions"] = json!({"KHR_lights_punctual": {"lights": [{"type": "directional"}]}});
    g["nodes"][1]["extensions"] = json!({"KHR_lights_punctual": {"light": 0}});
    let optional = dir.join("optional.gltf");
    std::fs::write(&optional, serde_json::to_vec(&g).unwrap()).unwrap();
    let path = optional.to_str().unwrap();
    let out = marrow(&["inspect", path]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains("\nextensions:\n  read: KHR_materials_emissive_strength\n  ignored (optional, not read): KHR_lights_punctual, EXT_frobnicate\n"),
        "{text}"
    );
    let v: Value = serde_json::from_str(&stdout(&marrow(&["inspect", path, "--json"]))).unwrap();
    assert_eq!(
        v["extensions"],
        json!({"read": ["KHR_materials_emissive_strength"], "ignored": ["KHR_lights_punctual", "EXT_frobnicate"]})
    );

    g["extensionsRequired"] = json!(["EXT_frobnicate"]);
    let required = dir.join("required.gltf");
    std::fs::write(&required, serde_json::to_vec(&g).unwrap()).unwrap();
    let path = required.to_str().unwrap();
    for args in [&["inspect", path][..], &["pose", path, "--time", "0"]] {
        assert_one_line_error(
            &marrow(args),
            1,
            path,
            "extensionsRequired[0]: required extension EXT_frobnicate is not supported",
        );
    }
}

/// Unlit materials are marked, and the extension is among those read.
#[test]
fn inspect_shows_unlit_materials() {
    let path = asset("Unlit.gltf");
    let path = path.to_str().unwrap();
    let text = stdout(&marrow(&["inspect", path]));
    let unlit: Vec<&str> = text
        .lines()
        .filter(|l| l.contains("materials[") && l.ends_with(", unlit (base colour alone)"))
        .collect();
    assert_eq!(unlit.len(), 2, "{text}");
    assert!(
        unlit[0].starts_with("  materials[0] unlit orange:"),
        "{text}"
    );
    assert!(
        unlit[1].starts_with("  materials[2] unlit texture:"),
        "{text}"
    );
    assert!(text.contains("  read: KHR_materials_unlit\n"), "{text}");
    let v: Value = serde_json::from_str(&stdout(&marrow(&["inspect", path, "--json"]))).unwrap();
    let flags: Vec<&Value> = v["materials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| &m["unlit"])
        .collect();
    assert_eq!(flags, [true, false, true, false]);
    assert_eq!(
        v["extensions"],
        json!({"read": ["KHR_materials_unlit"], "ignored": []})
    );
}

/// Each material texture's set and transform are shown where they are not set 0 as stored,
/// and in JSON always; so are the sets each primitive has.
#[test]
fn inspect_shows_texture_sets_and_transforms() {
    let path = asset("TextureTransform.gltf");
    let path = path.to_str().unwrap();
    let text = stdout(&marrow(&["inspect", path]));
    let lines: Vec<&str> = text.lines().collect();
    let after = |material: &str| {
        let at = lines
            .iter()
            .position(|l| l.starts_with(material))
            .unwrap_or_else(|| panic!("no {material}: {text}"));
        lines.get(at + 1).copied().unwrap_or("")
    };
    assert!(
        after("  materials[0] identity:").starts_with("  materials[1]"),
        "{text}"
    );
    assert_eq!(
        after("  materials[5] TEXCOORD_1:"),
        "    base colour texture 0: TEXCOORD_1"
    );
    assert_eq!(
        after("  materials[6] texCoord override:"),
        "    base colour texture 0: TEXCOORD_1, offset (0.200, 0.000), rotation -0.400 rad, scale (1.000, 1.000)"
    );
    assert_eq!(
        after("  materials[10] normal on TEXCOORD_1:"),
        "    normal texture 2: TEXCOORD_1, offset (0.100, 0.200), rotation 1.000 rad, scale (2.500, 1.000)"
    );
    assert!(
        text.contains("  read: KHR_materials_unlit, KHR_texture_transform\n"),
        "{text}"
    );
    assert!(
        after("  meshes[5] TEXCOORD_1").ends_with(", uv sets 0 and 1, material 5"),
        "{text}"
    );
    let v: Value = serde_json::from_str(&stdout(&marrow(&["inspect", path, "--json"]))).unwrap();
    assert_eq!(
        v["materials"][9]["textures"],
        json!([{"use": "metallic-roughness", "texture": 1, "tex_coord": 0, "offset": [0.0, 0.0], "rotation": 0.800000011920929, "scale": [3.0, 1.5]}])
    );
    assert_eq!(v["meshes"][0]["primitives"][0]["uv1"], json!(false));
    assert_eq!(v["meshes"][5]["primitives"][0]["uv1"], json!(true));
}

#[test]
fn inspect_without_a_model_shows_the_bundled_fox() {
    let out = marrow(&["inspect"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).starts_with("Fox.glb: 26 nodes (24 joints)"));
    let help = stdout(&marrow(&["inspect", "--help"]));
    assert!(help.contains("bundled Fox.glb"));
}

#[test]
fn pose_json_has_the_documented_shape_on_every_sample_model() {
    for model in sample_models() {
        let path = model.to_str().unwrap();
        let out = marrow(&["pose", path, "--time", "0.5", "--json"]);
        assert!(out.status.success(), "{path}: {}", stderr(&out));
        let v: Value = serde_json::from_str(&stdout(&out)).unwrap();
        let inspect: Value =
            serde_json::from_str(&stdout(&marrow(&["inspect", path, "--json"]))).unwrap();
        let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
        assert_eq!(keys.len(), 5, "{path}: {keys:?}");
        assert_eq!(v["model"], model.file_name().unwrap().to_str().unwrap());
        assert_eq!(v["time"], 0.5);
        let nodes = v["nodes"].as_array().unwrap();
        assert_eq!(nodes.len(), inspect["nodes"].as_array().unwrap().len());
        for (i, n) in nodes.iter().enumerate() {
            assert_eq!(n["index"], i);
            assert_eq!(n["world"].as_array().unwrap().len(), 16);
            assert_eq!(n["parent"], inspect["nodes"][i]["parent"]);
            let targets = match inspect["nodes"][i]["mesh"].as_u64() {
                Some(m) => inspect["meshes"][m as usize]["weights"]
                    .as_array()
                    .unwrap()
                    .len(),
                None => 0,
            };
            assert_eq!(n["weights"].as_array().unwrap().len(), targets, "{path}");
            assert_eq!(n.as_object().unwrap().len(), 5);
        }
        for m in v["meshes"].as_array().unwrap() {
            let node = m["node"].as_u64().unwrap() as usize;
            let mesh = inspect["nodes"][node]["mesh"].as_u64().unwrap() as usize;
            let p = m["primitive"].as_u64().unwrap() as usize;
            let vertices = &inspect["meshes"][mesh]["primitives"][p]["vertices"];
            assert_eq!(
                m["positions"].as_array().unwrap().len() as u64,
                vertices.as_u64().unwrap()
            );
            assert_eq!(m["skinned"], inspect["nodes"][node]["skin"].is_number());
            assert_eq!(m.as_object().unwrap().len(), 5);
        }
    }
}

fn pose(args: &[&str]) -> Value {
    let out = marrow(args);
    assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    serde_json::from_str(&stdout(&out)).unwrap()
}

#[test]
fn pose_clamps_instead_of_wrapping() {
    let fox = PathBuf::from(FOX);
    let fox = fox.to_str().unwrap();
    let inspect: Value =
        serde_json::from_str(&stdout(&marrow(&["inspect", fox, "--json"]))).unwrap();
    let duration = inspect["clips"][1]["duration"].as_f64().unwrap();
    let at = |t: String| pose(&["pose", fox, "--clip", "Walk", "--time", &t, "--json"]);
    // Later times hold the last key, earlier ones the first; a wrapped time would not.
    let end = at(duration.to_string());
    let late = at("100".into());
    let once_more = at((1.5 * duration).to_string());
    assert!(
        end["nodes"] == late["nodes"] && end["meshes"] == late["meshes"],
        "after the end"
    );
    assert!(
        end["meshes"] == once_more["meshes"],
        "half a period later is still the end"
    );
    let start = at("0".into());
    let early = at("-3".into());
    assert!(start["meshes"] == early["meshes"], "before the start");
    // Walk is a cycle, so its ends match; the middle differs.
    assert!(
        start["meshes"] != at((duration / 2.0).to_string())["meshes"],
        "the clip moves"
    );
}

#[test]
fn pose_picks_clips_by_name_or_index() {
    let fox = PathBuf::from(FOX);
    let fox = fox.to_str().unwrap();
    let by_name = pose(&["pose", fox, "--clip", "Run", "--time", "0.3", "--json"]);
    let by_index = pose(&["pose", fox, "--clip", "2", "--time", "0.3", "--json"]);
    assert_eq!(by_name, by_index);
    assert_eq!(by_name["clip"], "Run");
    let first = pose(&["pose", fox, "--time", "0.3", "--json"]);
    assert_eq!(first["clip"], "Survey");
    let bad = marrow(&["pose", fox, "--clip", "Swim", "--time", "0"]);
    assert_one_line_error(
        &bad,
        1,
        "Fox.glb",
        "no clip 'Swim' (clips: Survey, Walk, Run)",
    );
}

#[test]
fn pose_of_a_model_without_clips_is_the_rest_pose() {
    let dir = scratch("noclips");
    let src = std::fs::read_to_string(asset("SimpleSkin/glTF-Embedded/SimpleSkin.gltf")).unwrap();
    let mut v: Value = serde_json::from_str(&src).unwrap();
    v.as_object_mut().unwrap().remove("animations");
    let path = dir.join("Still.gltf");
    std::fs::write(&path, v.to_string()).unwrap();
    let p = pose(&["pose", path.to_str().unwrap(), "--time", "2", "--json"]);
    assert_eq!(p["clip"], Value::Null);
    // At rest the skin reproduces the bind pose: the file's own positions.
    let positions = p["meshes"][0]["positions"].as_array().unwrap();
    assert_eq!(positions[2], serde_json::json!([-0.5, 0.5, 0.0]));
}

#[test]
fn pose_text_summarises_nodes() {
    let out = marrow(&["pose", "--time", "0.2", "--clip", "Walk"]);
    assert!(out.status.success());
    let text = stdout(&out);
    assert!(text.starts_with("Fox.glb, clip Walk, t = 0.2 s"));
    assert!(text.contains("b_Head_05"));
}

#[test]
fn bad_command_lines_exit_2_with_one_line() {
    for args in [
        &["pose", "--time"][..],
        &["pose"],
        &["pose", "--time", "soon"],
        &["inspect", "--frobnicate"],
        &["dance"],
    ] {
        let out = marrow(args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("marrow: "), "{err}");
    }
    let out = marrow(&["pose", "--time", "NaN"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("--time must be a finite number"));
}

#[test]
fn missing_folders_and_unsupported_files_are_refused() {
    let dir = scratch("refuse");
    let missing = dir.join("nope.glb");
    for cmd in [&["inspect"][..], &["pose", "--time", "0"]] {
        let mut args = cmd.to_vec();
        let m = missing.to_str().unwrap();
        args.insert(1, m);
        let out = marrow(&args);
        assert_one_line_error(&out, 1, m, "no such file");
        assert!(stderr(&out).starts_with(&format!("marrow: {m}: no such file")));
        let d = dir.to_str().unwrap();
        args[1] = d;
        assert_one_line_error(&marrow(&args), 1, "marrow-test", "is a directory");
    }
}

#[test]
fn readme_quick_start_matches_ci() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let ci = std::fs::read_to_string(".ci/run").unwrap();
    let blocks: Vec<&str> = readme
        .split("```sh\n")
        .skip(1)
        .map(|b| b.split("```").next().unwrap().trim())
        .collect();
    assert_eq!(blocks.len(), 2, "two quick-start commands");
    assert!(blocks[0].contains("capture"));
    assert!(
        ci.lines().any(|l| l.trim() == blocks[1]),
        "CI runs the README's test command '{}'",
        blocks[1]
    );
}

#[test]
fn morph_targets_are_listed_and_posed() {
    let file = "tests/assets/MorphSparse.gltf";
    let out = marrow(&["inspect", file]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains("targets (default weights): 0 lift 0.25, 1 twist 0, 2 bulge 0.5"),
        "{text}"
    );
    assert!(
        text.contains("petal_override  mesh 0  weights [1.0, 0.5, 0.0]"),
        "{text}"
    );
    assert!(
        text.contains("weights of nodes[2] petal_cubic: 3 targets, CUBICSPLINE, 3 keys"),
        "{text}"
    );
    let json: Value = serde_json::from_str(&stdout(&marrow(&["inspect", file, "--json"]))).unwrap();
    assert_eq!(
        json["meshes"][0]["target_names"],
        serde_json::json!(["lift", "twist", "bulge"])
    );
    assert_eq!(
        json["meshes"][0]["weights"],
        serde_json::json!([0.25, 0.0, 0.5])
    );
    assert_eq!(
        json["meshes"][0]["primitives"][0]["morph_streams"],
        serde_json::json!(["POSITION", "NORMAL", "TANGENT"])
    );
    assert_eq!(
        json["clips"][0]["weight_channels"][0]["interpolation"],
        "CUBICSPLINE"
    );
    // At 0.875 s the cubic weights are [0.6125, 0.15625, 0.05] (worked by hand from the keys in
    // tools/make_morph_targets.py); the override and the default hold.
    let v = pose(&["pose", file, "--clip", "0", "--time", "0.875", "--json"]);
    let weights = |n: usize| -> Vec<f64> {
        v["nodes"][n]["weights"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| w.as_f64().unwrap())
            .collect()
    };
    for (got, want) in weights(2).iter().zip([0.6125, 0.15625, 0.05]) {
        assert!((got - want).abs() < 1e-6, "{:?}", weights(2));
    }
    assert_eq!(weights(1), [1.0, 0.5, 0.0]);
    assert_eq!(weights(0), [0.25, 0.0, 0.5]);
    // petal_cubic's vertex 7 moves to (0, 0.515625, 0.3675).
    let cubic = v["meshes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["node"] == 2)
        .unwrap();
    let p: Vec<f64> = cubic["positions"][7]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for (got, want) in p.iter().zip([0.0, 0.515625, 0.3675]) {
        assert!((got - want).abs() < 1e-6, "{p:?}");
    }
}

#[test]
fn pose_takes_a_skinning_method() {
    let file = "tests/assets/CandyWrapper.gltf";
    // `pose` by a method, on the CPU or with `--gpu` by the renderer's shader.
    let posed = |method: &str, gpu: bool| -> Value {
        let mut args = vec![
            "pose",
            file,
            "--clip",
            "Twist",
            "--time",
            "1",
            "--skinning-method",
            method,
            "--json",
        ];
        if gpu {
            args.push("--gpu");
        }
        pose(&args)
    };
    let at = |method: &str| posed(method, false);
    // Vertex 96 is on the middle ring, both joints weighing half: linear blending pulls it
    // to the axis, dual quaternions keep it at the radius.
    let radius = |v: &Value| {
        let p = &v["meshes"][0]["positions"][96];
        (p[0].as_f64().unwrap().powi(2) + p[2].as_f64().unwrap().powi(2)).sqrt()
    };
    assert!(radius(&at("linear")) < 0.01);
    assert!((radius(&at("dual-quaternion")) - 0.1).abs() < 1e-6);
    // `pose --gpu` skins by either method with the renderer's shader.
    let gpu = |method: &str| posed(method, true);
    assert!(radius(&gpu("linear")) < 0.01);
    assert!((radius(&gpu("dual-quaternion")) - 0.1).abs() < 1e-5);
    let bad = marrow(&["pose", "--skinning-method", "quadratic", "--time", "0"]);
    assert_eq!(bad.status.code(), Some(2));
}
