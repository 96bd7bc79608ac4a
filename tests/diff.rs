//! `marrow diff A B`: a file against itself is exactly equal; gltfpack's copies of CesiumMan
//! stay within the default tolerance; a copy with one rotation key turned is caught at that
//! key, naming the clip and a joint it moves; gltfpack's BoxAnimated, whose half-turn flips
//! direction between two keys, is caught there; skeletons that differ are one line.

mod common;
use common::*;
use serde_json::Value;

const CESIUM_MAN: &str = "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb";

fn json_of(args: &[&str]) -> (std::process::Output, Value) {
    let mut all = vec!["diff"];
    all.extend_from_slice(args);
    all.extend(["--json", "-"]);
    let out = marrow(&all);
    let report = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}{}", stdout(&out), stderr(&out)));
    (out, report)
}

#[test]
fn a_file_against_itself_differs_by_nothing() {
    for model in [FOX, CESIUM_MAN] {
        let out = marrow(&["diff", model, model]);
        assert!(out.status.success(), "{}", stderr(&out));
        let table = stdout(&out);
        assert!(
            table.contains("largest: 0.000e0, within --tolerance 0.001"),
            "{table}"
        );
        let (out, report) = json_of(&[model, model]);
        assert!(out.status.success());
        assert_eq!(report["largest"], 0.0);
        assert_eq!(report["within_tolerance"], true);
        assert_eq!(report["farthest_pairing"], 0.0);
        for clip in report["clips"].as_array().unwrap() {
            assert_eq!(clip["joint"]["deviation"], 0.0, "{clip}");
            assert_eq!(clip["vertex"]["deviation"], 0.0, "{clip}");
        }
    }
    let (_, fox) = json_of(&[FOX, FOX]);
    assert_eq!(fox["clips_paired_by"], "name");
    assert_eq!(fox["joints_paired_by"], "name");
    let names: Vec<&str> = fox["clips"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["clip"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["Survey", "Walk", "Run"]);
}

#[test]
fn gltfpack_copies_of_cesium_man_stay_within_the_default_tolerance() {
    for copy in [
        "tests/assets/CesiumMan/glTF-Packed/CesiumMan_Quantized.glb",
        "tests/assets/CesiumMan/glTF-Packed/CesiumMan_Meshopt.glb",
        "tests/assets/CesiumMan/glTF-Packed/CesiumMan_MeshoptKHR.glb",
    ] {
        let (out, report) = json_of(&[CESIUM_MAN, copy]);
        assert!(out.status.success(), "{copy}: {}", stderr(&out));
        let largest = report["largest"].as_f64().unwrap();
        // Measured: 4.1e-4 to 4.4e-4 of the size, from 14-bit positions and 16-bit rotations;
        // the joints alone stay within 4e-5.
        assert!(largest > 1e-5 && largest < 6e-4, "{copy}: {largest}");
        let clip = &report["clips"][0];
        assert!(
            clip["joint"]["deviation"].as_f64().unwrap() < 1e-4,
            "{clip}"
        );
        assert_eq!(report["joints"], 19);
        assert_eq!(report["joints_paired_by"], "name");
        // CesiumMan's one clip has no name: it pairs by index.
        assert_eq!(report["clips_paired_by"], "index");
        assert!(report["other_vertices"] != report["vertices"] || copy.contains("Quantized"));
    }
}

#[test]
fn a_turned_rotation_key_is_caught_at_its_time_naming_the_clip_and_a_joint_it_moves() {
    let dir = scratch("diff_turned");
    let turned = dir.join("CesiumMan_turned.glb");
    // Key 20 of leg_joint_L_2's rotation, turned 30 degrees about X: its children
    // leg_joint_L_3 and leg_joint_L_5 move, at that key's time.
    let mut key_time = 0.0;
    let bytes = std::fs::read(CESIUM_MAN).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let json: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let animation = &json["animations"][0];
    let channel = animation["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| {
            c["target"]["path"] == "rotation"
                && json["nodes"][c["target"]["node"].as_u64().unwrap() as usize]["name"]
                    == "leg_joint_L_2"
        })
        .unwrap();
    let sampler = &animation["samplers"][channel["sampler"].as_u64().unwrap() as usize];
    let offset_of = |accessor: &Value, index: usize, size: usize| {
        let view = &json["bufferViews"][accessor["bufferView"].as_u64().unwrap() as usize];
        view["byteOffset"].as_u64().unwrap_or(0) as usize
            + accessor["byteOffset"].as_u64().unwrap_or(0) as usize
            + index * size
    };
    let input = &json["accessors"][sampler["input"].as_u64().unwrap() as usize];
    let output = &json["accessors"][sampler["output"].as_u64().unwrap() as usize];
    assert_eq!(output["componentType"], 5126);
    let file = edited_glb(
        CESIUM_MAN,
        |_| {},
        |bin| {
            let t = offset_of(input, 20, 4);
            key_time = f32::from_le_bytes(bin[t..t + 4].try_into().unwrap());
            let at = offset_of(output, 20, 16);
            let q: Vec<f32> = (0..4)
                .map(|i| f32::from_le_bytes(bin[at + 4 * i..at + 4 * i + 4].try_into().unwrap()))
                .collect();
            let q = glam::Quat::from_xyzw(q[0], q[1], q[2], q[3]);
            let turned = (q * glam::Quat::from_rotation_x(30f32.to_radians())).normalize();
            for (i, c) in turned.to_array().iter().enumerate() {
                bin[at + 4 * i..at + 4 * i + 4].copy_from_slice(&c.to_le_bytes());
            }
        },
    );
    std::fs::write(&turned, file).unwrap();
    let turned = turned.to_str().unwrap();
    let out = marrow(&["diff", CESIUM_MAN, turned]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with(&format!("marrow: {turned} differs from {CESIUM_MAN} by ")),
        "{err}"
    );
    assert!(err.contains("above --tolerance 0.001"), "{err}");
    assert!(
        err.contains(&format!("clip #0 at {key_time:.4} s")),
        "{err}"
    );
    assert!(
        stdout(&out).contains("ABOVE --tolerance"),
        "{}",
        stdout(&out)
    );
    let (_, report) = json_of(&[CESIUM_MAN, turned]);
    assert_eq!(report["within_tolerance"], false);
    let joint = &report["clips"][0]["joint"];
    assert!(
        ["leg_joint_L_3", "leg_joint_L_5"].contains(&joint["what"].as_str().unwrap()),
        "{joint}"
    );
    assert_eq!(joint["time"].as_f64().unwrap() as f32, key_time);
    assert!(joint["deviation"].as_f64().unwrap() > 1e-2, "{joint}");
    // A looser tolerance lets it pass.
    let out = marrow(&["diff", CESIUM_MAN, turned, "--tolerance", "0.5"]);
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn gltfpacks_box_animated_flips_its_half_turn_between_two_keys() {
    // The inner box turns 180 degrees between its keys at 1.25 s and 2.5 s, where a key's w
    // is 4.5e-11: quantized to 0, the short path goes the other way round, which shows midway.
    let out = marrow(&[
        "diff",
        "tests/assets/BoxAnimated/glTF-Embedded/BoxAnimated.gltf",
        "tests/assets/BoxAnimated/glTF-Packed/BoxAnimated_Meshopt.glb",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(err.contains("clip #0 at 1.8750 s, mesh inner_box"), "{err}");
    assert!(stdout(&out).contains("joints: none (no skin): vertices alone compared"));
}

#[test]
fn what_cannot_be_compared_is_one_line() {
    let out = marrow(&["diff", CESIUM_MAN, FOX]);
    assert_one_line_error(
        &out,
        1,
        CESIUM_MAN,
        "skeletons differ: Fox.glb has no joint 'Skeleton_torso_joint_1'",
    );
    let out = marrow(&["diff", FOX, FOX, "--clip", "Jump"]);
    assert_one_line_error(&out, 1, FOX, "no clip 'Jump' (clips: Survey, Walk, Run)");
    let out = marrow(&["diff", FOX, "missing.glb"]);
    assert_one_line_error(&out, 1, "missing.glb", "");
    let out = marrow(&["diff", FOX, FOX, "--tolerance", "-1"]);
    assert_one_line_error(&out, 1, "--tolerance", "at least 0");
    let out = marrow(&[
        "diff",
        FOX,
        FOX,
        "--clip",
        "Walk",
        "--json",
        "/nonexistent/d.json",
    ]);
    assert_one_line_error(&out, 1, "/nonexistent/d.json", "does not exist");
    let dir = scratch("diff_json");
    let path = dir.join("d.json");
    let out = marrow(&[
        "diff",
        FOX,
        FOX,
        "--clip",
        "1",
        "--json",
        path.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert!(stdout(&out).contains("Walk "), "{}", stdout(&out));
    let report: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(report["clips"].as_array().unwrap().len(), 1);
    assert_eq!(report["clips"][0]["clip"], "Walk");
}
