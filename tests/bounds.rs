//! Bounds that hold while animating (`Model::bounds`): every vertex the CPU reference places
//! (`evaluate::cpu_pose`, morphed then skinned) lies inside the joint-derived box of its pose
//! and inside its clip's box, at many times of every clip of every test model, glTF, COLLADA
//! and FBX, morphing ones included; and each clip's box holds the joint-derived box of every
//! frame.

mod common;

use glam::Vec3;
use marrow::anim::{posed_bounds, Aabb, Pose};
use marrow::evaluate::cpu_pose;
use marrow::model::Model;
use std::path::PathBuf;

/// Every model of the tests with vertices: the sample models and the generated ones.
fn models() -> Vec<PathBuf> {
    let mut out = common::sample_models();
    for name in [
        "CandyWrapper.gltf",
        "ManyInfluences.gltf",
        "MorphSkin.gltf",
        "MorphSkin.fbx",
        "MorphSparse.gltf",
        "Quantized.gltf",
        "Tentacle.gltf",
        "millipede_64.glb",
    ] {
        out.push(common::asset(name));
    }
    out
}

/// Clip times checked: evenly spread, plus times that fall between any sampling grid.
fn times(duration: f32) -> Vec<f32> {
    let mut t: Vec<f32> = (0..=64).map(|k| duration * k as f32 / 64.0).collect();
    t.extend((0..32).map(|k| duration * ((k as f32 * 0.618_034 + 0.137).fract())));
    t
}

/// The CPU reference's positions of the default scene's meshes at `time` of `clip`.
fn drawn_positions(model: &Model, clip: Option<usize>, time: f32) -> Vec<Vec3> {
    let by_source = model.by_source();
    let drawn = model.drawn_nodes();
    cpu_pose(model, clip, time)
        .meshes
        .into_iter()
        .filter(|m| drawn[by_source[m.node as usize] as usize])
        .flat_map(|m| m.positions)
        .map(Vec3::from)
        .collect()
}

fn assert_inside(what: &str, b: &Aabb, points: &[Vec3], tolerance: f32) {
    for p in points {
        assert!(
            b.contains_point(*p, tolerance),
            "{what}: {p} outside {:?} to {:?}",
            b.min,
            b.max
        );
    }
}

#[test]
fn bounds_hold_every_skinned_vertex_of_every_clip_of_every_model() {
    let mut clips_checked = 0;
    let mut morphing = 0;
    for path in models() {
        let model = marrow::import::load(&path).unwrap();
        let name = path.display().to_string();
        let bounds = &model.bounds;
        assert_eq!(bounds.clips.len(), model.clips.len(), "{name}");
        let rest = drawn_positions(&model, None, 0.0);
        if rest.is_empty() {
            // A clip file (a skeleton without meshes) has nothing to bound.
            assert!(bounds.rest.is_empty() && bounds.nodes.is_empty(), "{name}");
            continue;
        }
        let size = bounds.rest.size().max_element().max(1e-3);
        let tolerance = 1e-4 * size;
        assert_inside(&format!("{name} at rest"), &bounds.rest, &rest, tolerance);
        if model.meshes.iter().any(|m| m.morph_targets() > 0) {
            morphing += 1;
        }
        let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
        for (c, clip) in model.clips.iter().enumerate() {
            let whole = bounds.clips[c];
            for t in times(clip.duration()) {
                pose.evaluate(&model.skeleton, &model.skins, &model.clips, Some(c), t);
                let now = posed_bounds(&bounds.nodes, pose.worlds());
                let points = drawn_positions(&model, Some(c), t);
                let what = format!("{name} clip {c} at {t} s");
                assert_inside(&format!("{what}, joint box"), &now, &points, tolerance);
                assert_inside(&format!("{what}, clip box"), &whole, &points, tolerance);
                assert!(
                    whole.contains(&now, tolerance),
                    "{what}: joint box {now:?} outside the clip box {whole:?}"
                );
            }
            clips_checked += 1;
        }
    }
    assert!(clips_checked >= 20, "{clips_checked} clips");
    assert!(morphing >= 4, "{morphing} morphing models");
}

/// A clip box holds the joint-derived box at every 1/1000 of the clip, far finer than the
/// import's sampling, for the Fox's three clips (a run, a walk and a survey).
#[test]
fn clip_boxes_hold_every_frame_between_their_samples() {
    let model = marrow::import::load(std::path::Path::new(common::FOX)).unwrap();
    let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
    let tolerance = 1e-5 * model.bounds.rest.size().max_element();
    for (c, clip) in model.clips.iter().enumerate() {
        let whole = model.bounds.clips[c];
        for k in 0..=1000 {
            let t = clip.duration() * k as f32 / 1000.0;
            pose.evaluate(&model.skeleton, &model.skins, &model.clips, Some(c), t);
            let now = posed_bounds(&model.bounds.nodes, pose.worlds());
            assert!(
                whole.contains(&now, tolerance),
                "clip {c} at {t}: {now:?} {whole:?}"
            );
        }
    }
}

/// `inspect` reports the bounds: the rest pose's box, each clip's, and the largest node box,
/// as text and as JSON, with the figures the import computed.
#[test]
fn inspect_reports_the_bounds() {
    let model = marrow::import::load(std::path::Path::new(common::FOX)).unwrap();
    let text = common::stdout(&common::marrow(&["inspect", common::FOX]));
    assert!(text.contains("\nbounds (model space"), "{text}");
    assert!(text.contains("  rest pose: [-12.5927"), "{text}");
    // The Survey clip turns the head far outside the rest box: the motivating case.
    let survey = text
        .lines()
        .find(|l| l.contains("clips[0] Survey: ["))
        .expect("Survey");
    assert!(survey.contains("outside it"), "{survey}");
    assert!(text.contains("largest node box: nodes["), "{text}");
    let json: serde_json::Value = serde_json::from_str(&common::stdout(&common::marrow(&[
        "inspect",
        common::FOX,
        "--json",
    ])))
    .unwrap();
    let bounds = &json["bounds"];
    let corner = |v: &serde_json::Value| -> Vec3 {
        let a: Vec<f32> = v
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        Vec3::from_slice(&a)
    };
    assert_eq!(corner(&bounds["rest"]["min"]), model.bounds.rest.min);
    let clips = bounds["clips"].as_array().unwrap();
    assert_eq!(clips.len(), 3);
    for (c, clip) in clips.iter().enumerate() {
        assert_eq!(corner(&clip["max"]), model.bounds.clips[c].max);
    }
    assert_eq!(bounds["node_boxes"], model.bounds.nodes.len());
    let largest = model.bounds.largest_node().unwrap();
    assert_eq!(
        bounds["largest_node_box"]["node"],
        model.nodes[largest.node as usize].source
    );
    // The Survey clip's box reaches well beyond the rest box on both sides.
    let (rest, survey) = (model.bounds.rest, model.bounds.clips[0]);
    assert!(survey.min.x < rest.min.x - 20.0 && survey.max.x > rest.max.x + 20.0);
}
