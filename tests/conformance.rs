//! `pose` against an independent evaluation: three.js (GLTFLoader and its keyframe
//! interpolants) sampled the models in `tests/assets/` and the bundled Fox at times before,
//! at and between keys and past the end; `tools/reference/make_references.sh` wrote the data in
//! `tests/reference/`, normalising rotation keys as marrow does (three.js itself uses them as
//! stored). Every node world matrix, morph weight and sampled morphed and skinned position must
//! agree within 1e-6 of the model's size at key times and 1e-5 between keys (where the two
//! slerps round differently).

use marrow::evaluate::cpu_pose;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn model_path(name: &str) -> PathBuf {
    for direct in [
        Path::new("tests/assets").join(name),
        Path::new("assets").join(name),
    ] {
        if direct.exists() {
            return direct;
        }
    }
    for entry in std::fs::read_dir("tests/assets").expect("tests/assets") {
        for variant in std::fs::read_dir(entry.unwrap().path())
            .into_iter()
            .flatten()
        {
            let candidate = variant.unwrap().path().join(name);
            if candidate.exists() {
                return candidate;
            }
        }
    }
    panic!("no model {name}");
}

fn numbers(v: &Value) -> Vec<f32> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect()
}

#[derive(Default)]
struct Worst {
    at_keys: f32,
    between_keys: f32,
}

/// True when `time` is a key (or outside the keys) of every timeline of the clip.
fn at_key(model: &marrow::model::Model, clip: Option<usize>, time: f32) -> bool {
    let Some(c) = clip else { return true };
    model.clips[c].timelines().iter().all(|t| {
        let times = t.times();
        time <= times[0] || time >= t.end() || times.contains(&time)
    })
}

fn check(reference: &Path) -> Worst {
    let data: Value = serde_json::from_str(&std::fs::read_to_string(reference).unwrap()).unwrap();
    let name = data["model"].as_str().unwrap();
    let model = marrow::import::load(&model_path(name)).unwrap_or_else(|e| panic!("{e}"));
    let samples = data["samples"].as_array().unwrap();

    // The model's size: the diagonal of every reference position and node origin.
    let (mut lo, mut hi) = (glam::Vec3::splat(f32::MAX), glam::Vec3::splat(f32::MIN));
    for s in samples {
        for n in s["nodes"].as_array().unwrap() {
            let w = numbers(&n["world"]);
            let p = glam::Vec3::new(w[12], w[13], w[14]);
            lo = lo.min(p);
            hi = hi.max(p);
        }
        for m in s["meshes"].as_array().unwrap() {
            for v in m["vertices"].as_array().unwrap() {
                let p = glam::Vec3::from_slice(&numbers(&v["position"]));
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
    }
    let size = (hi - lo).length().max(1e-6);

    let mut worst = Worst::default();
    for s in samples {
        let clip = s["clip"].as_u64().map(|c| c as usize);
        let time = s["time"].as_f64().unwrap() as f32;
        let pose = cpu_pose(&model, clip, time);
        let at = format!("{name} clip {clip:?} t {time}");
        let keyed = at_key(&model, clip, time);
        let allowed = if keyed { 1e-6 } else { 1e-5 };
        let worst = if keyed {
            &mut worst.at_keys
        } else {
            &mut worst.between_keys
        };
        for n in s["nodes"].as_array().unwrap() {
            let index = n["index"].as_u64().unwrap() as usize;
            let want = numbers(&n["world"]);
            let got = pose.nodes[index].world;
            let scale = want[..12].iter().fold(1e-6f32, |a, x| a.max(x.abs()));
            for c in 0..16 {
                let err = if (12..15).contains(&c) {
                    (got[c] - want[c]).abs() / size
                } else {
                    (got[c] - want[c]).abs() / scale
                };
                *worst = worst.max(err);
                assert!(
                    err <= allowed,
                    "{at}: nodes[{index}].world[{c}] = {} but three.js gives {}",
                    got[c],
                    want[c]
                );
            }
        }
        for m in s["meshes"].as_array().unwrap() {
            let node = m["node"].as_u64().unwrap() as u32;
            let primitive = m["primitive"].as_u64().unwrap() as usize;
            let ours = pose
                .meshes
                .iter()
                .find(|p| p.node == node && p.primitive == primitive)
                .unwrap_or_else(|| panic!("{at}: no mesh for nodes[{node}] primitive {primitive}"));
            // Weights are listed only for models with morph targets.
            if let Some(want) = m.get("weights") {
                let got = &pose.nodes[node as usize].weights;
                let want = numbers(want);
                assert_eq!(got.len(), want.len(), "{at}: nodes[{node}] weight count");
                for (t, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        (g - w).abs() <= allowed,
                        "{at}: nodes[{node}] weight {t} is {g} but three.js gives {w}"
                    );
                }
            }
            for v in m["vertices"].as_array().unwrap() {
                let i = v["vertex"].as_u64().unwrap() as usize;
                let want = glam::Vec3::from_slice(&numbers(&v["position"]));
                let got = glam::Vec3::from_array(ours.positions[i]);
                let err = (got - want).length() / size;
                *worst = worst.max(err);
                assert!(
                    err <= allowed,
                    "{at}: nodes[{node}] primitive {primitive} vertex {i} at {got} but three.js gives {want} (size {size})"
                );
            }
        }
    }
    worst
}

#[test]
fn poses_match_three_js_on_every_reference_model() {
    let mut files: Vec<PathBuf> = std::fs::read_dir("tests/reference")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    assert!(files.len() >= 12, "reference data missing");
    for file in files {
        let worst = check(&file);
        println!(
            "{}: worst relative error {:.1e} at keys, {:.1e} between keys",
            file.display(),
            worst.at_keys,
            worst.between_keys
        );
    }
}

/// SimpleSkin stores keys up to 2.3e-4 off unit length; sampled at every one of its keys, it
/// matches the evaluation that normalises them.
#[test]
fn simple_skin_matches_at_every_key() {
    let reference = Path::new("tests/reference/SimpleSkin.json");
    let data: Value = serde_json::from_str(&std::fs::read_to_string(reference).unwrap()).unwrap();
    let sampled: Vec<f32> = data["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["time"].as_f64().unwrap() as f32)
        .collect();
    let model = marrow::import::load(&model_path("SimpleSkin.gltf")).unwrap();
    for &key in model.clips[0].timelines()[0].times() {
        assert!(sampled.contains(&key), "no reference sample at key {key}");
    }
    let worst = check(reference);
    assert!(worst.at_keys <= 1e-6, "{:e} at keys", worst.at_keys);
}
