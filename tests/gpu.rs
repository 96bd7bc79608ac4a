//! GPU = CPU: positions skinned by `skinning.glsl` on the Vulkan device (lavapipe in CI) and
//! read back equal the CPU reference skinning of the same method (linear blending, dual
//! quaternions) within 1e-5 of the model's size, with the validation layer on and no validation
//! error.

mod common;
use common::*;
use marrow::anim::SkinningMethod;
use marrow::evaluate::cpu_pose_by;
use marrow::render::gpu_pose;
use std::path::PathBuf;

fn models() -> Vec<PathBuf> {
    let mut m = sample_models();
    m.push("tests/assets/Tentacle.gltf".into());
    m.push("tests/assets/millipede_64.glb".into());
    m.push("tests/assets/ManyInfluences.gltf".into());
    m.push("tests/assets/MorphSparse.gltf".into());
    m.push("tests/assets/MorphSkin.gltf".into());
    m.push("tests/assets/CandyWrapper.gltf".into());
    m.push("tests/assets/Quantized.gltf".into());
    m.push("tests/assets/MorphSkin.fbx".into());
    m.push("tests/assets/TextureTransform.gltf".into());
    m
}

const METHODS: [SkinningMethod; 2] = [SkinningMethod::Linear, SkinningMethod::DualQuaternion];

#[test]
fn gpu_skinning_equals_cpu_skinning() {
    let ctx = validated_context();
    for path in models() {
        let model = marrow::import::load(&path).unwrap();
        let clips: Vec<Option<usize>> = if model.clips.is_empty() {
            vec![None]
        } else {
            (0..model.clips.len()).map(Some).collect()
        };
        for (clip, method) in clips.iter().flat_map(|&c| METHODS.map(|m| (c, m))) {
            let d = clip.map_or(0.0, |c| model.clips[c].duration());
            for t in [0.0, d * 0.3, d * 0.77] {
                let cpu = cpu_pose_by(&model, clip, t, method);
                let gpu = gpu_pose(&ctx, &model, clip, t, method)
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                let (mut lo, mut hi) = (glam::Vec3::splat(f32::MAX), glam::Vec3::splat(f32::MIN));
                for m in &cpu.meshes {
                    for p in &m.positions {
                        lo = lo.min(glam::Vec3::from(*p));
                        hi = hi.max(glam::Vec3::from(*p));
                    }
                }
                let size = (hi - lo).length().max(1e-6);
                for (c, g) in cpu.meshes.iter().zip(&gpu.meshes) {
                    assert_eq!((c.node, c.primitive), (g.node, g.primitive));
                    for (i, (a, b)) in c.positions.iter().zip(&g.positions).enumerate() {
                        let err = (glam::Vec3::from(*a) - glam::Vec3::from(*b)).length() / size;
                        assert!(
                            err <= 1e-5,
                            "{} {method:?} clip {clip:?} t {t}: vertex {i} cpu {a:?} gpu {b:?}",
                            path.display()
                        );
                    }
                }
            }
        }
    }
    assert_eq!(ctx.validation_errors(), 0);
}

#[test]
fn pose_gpu_on_the_command_line() {
    let fox = PathBuf::from(FOX);
    let fox = fox.to_str().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_marrow"))
        .args([
            "pose", fox, "--clip", "Run", "--time", "0.4", "--json", "--gpu",
        ])
        .env("MARROW_VALIDATION", "1")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!stderr(&out).contains("validation"), "{}", stderr(&out));
    let gpu: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cpu: serde_json::Value = serde_json::from_str(&stdout(&marrow(&[
        "pose", fox, "--clip", "Run", "--time", "0.4", "--json",
    ])))
    .unwrap();
    assert_eq!(gpu["nodes"], cpu["nodes"]);
    assert_eq!(
        gpu["meshes"][0]["positions"].as_array().unwrap().len(),
        1728
    );
}

#[test]
fn devices_are_listed_and_bad_choices_refused() {
    let out = marrow(&["devices"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stdout(&out).lines().any(|l| l.starts_with("* ")),
        "{}",
        stdout(&out)
    );
    let bad = marrow(&["pose", "--time", "0", "--gpu", "--device", "99"]);
    assert_eq!(bad.status.code(), Some(1));
    let err = stderr(&bad);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("--device 99: there are"), "{err}");
    let without_gpu = marrow(&["pose", "--time", "0", "--device", "0"]);
    assert_eq!(without_gpu.status.code(), Some(2));
}

#[test]
fn validation_errors_are_counted() {
    // Proves the layer and the messenger are live: a zero-sized buffer breaks a valid-usage rule.
    let ctx = validated_context();
    assert_eq!(ctx.validation_errors(), 0);
    let info = ash::vk::BufferCreateInfo::default()
        .size(0)
        .usage(ash::vk::BufferUsageFlags::STORAGE_BUFFER);
    if let Ok(buffer) = unsafe { ctx.device.create_buffer(&info, None) } {
        unsafe { ctx.device.destroy_buffer(buffer, None) };
    }
    assert!(ctx.validation_errors() > 0);
    assert!(ctx.check_validation().is_err());
}

#[test]
fn no_vulkan_driver_names_the_package_to_install() {
    for args in [
        &["pose", "--time", "0", "--gpu"][..],
        &["devices"],
        &["capture", "--out", "/nonexistent/never-created"],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_marrow"))
            .args(args)
            .env("VK_DRIVER_FILES", "/nonexistent.json")
            .env("VK_ICD_FILENAMES", "/nonexistent.json")
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = stderr(&out);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(
            err.contains("no Vulkan 1.3 device") && err.contains("mesa-vulkan-drivers"),
            "{err}"
        );
    }
}

#[test]
fn running_out_of_device_memory_is_one_clear_line() {
    let dir = scratch("oom");
    for (args, budget) in [
        (
            vec!["capture", "--frames", "2", "--out", dir.to_str().unwrap()],
            "200000",
        ),
        (vec!["pose", "--time", "0", "--gpu"], "1000"),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_marrow"))
            .args(&args)
            .env("MARROW_GPU_MEMORY_BUDGET", budget)
            .env("MARROW_VALIDATION", "1")
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}: {}", stderr(&out));
        let err = stderr(&out);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(
            err.contains("device memory budget") && err.contains("bytes"),
            "{err}"
        );
        assert!(
            !err.contains("validation") && !err.contains("panicked"),
            "{err}"
        );
    }
    // Nothing half-written: the capture failed before any frame.
    assert!(std::fs::read_dir(&dir).map_or(true, |d| d.count() == 0));
}

/// A device lost mid-run (rehearsed with MARROW_LOSE_DEVICE_AT): one line, exit 1, no panic
/// and no validation error on the way out; the frames captured before it are whole.
#[test]
fn a_lost_device_is_one_clear_line_and_a_clean_exit() {
    let dir = scratch("device_lost");
    let run = |args: &[&str], at: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_marrow"))
            .args(args)
            .env("MARROW_LOSE_DEVICE_AT", at)
            .env("MARROW_VALIDATION", "1")
            .output()
            .unwrap()
    };
    let out = dir.join("frames");
    let capture = ["capture", "--frames", "8", "--size", "160x90", "--out"];
    // Setup submits a few uploads first; the loss comes a few frames in.
    let o = run(&[&capture[..], &[out.to_str().unwrap()]].concat(), "10");
    assert_one_line_error(&o, 1, "submitting a frame", "the GPU device was lost");
    let mut written: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    written.sort();
    assert!((1..8).contains(&written.len()), "{written:?}");
    for (i, name) in written.iter().enumerate() {
        assert_eq!(name, &format!("frame_{i:04}.png"));
    }
    for name in &written {
        let decoder = png::Decoder::new(std::io::BufReader::new(
            std::fs::File::open(out.join(name)).unwrap(),
        ));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        reader.next_frame(&mut buf).expect("a whole PNG");
    }
    for at in ["1", "40"] {
        let o = run(&["bench", "--frames", "30", "--size", "160x90"], at);
        assert_one_line_error(&o, 1, "", "the GPU device was lost");
        let o = run(&["pose", "--gpu", "--time", "0"], at);
        if at == "1" {
            assert_one_line_error(&o, 1, "", "the GPU device was lost");
        }
    }
}

/// Every vertex of every instance of a crowd, as the vertex path's shader and the compute
/// path's pass compute it on the GPU (read back) by each method, equals the CPU reference
/// skinning by that method of that instance's clip time plus its grid offset, within 1e-5 of
/// the model's size; a readback of the first instances alone holds the same for them.
#[test]
fn crowd_skinning_paths_equal_cpu_skinning() {
    use marrow::render::{
        reference_distances, Overlays, SkinSetup, Skinning, Stage, OFFSCREEN_FORMAT,
    };
    let ctx = validated_context();
    let mut checked = 0;
    for path in models() {
        let model = marrow::import::load(&path).unwrap();
        // The readback keys positions by vertex, so each mesh must be drawn once; an
        // animation file without a mesh has nothing to read back.
        let mut drawn = vec![0; model.meshes.len()];
        for n in &model.nodes {
            if let Some(m) = n.mesh {
                drawn[m as usize] += 1;
            }
        }
        if drawn.iter().any(|&d| d > 1) || model.meshes.is_empty() {
            continue;
        }
        let total: usize = model
            .meshes
            .iter()
            .flat_map(|m| &m.primitives)
            .map(|p| p.vertex_count())
            .sum();
        let clip = (!model.clips.is_empty()).then_some(0);
        let t = clip.map_or(0.0, |c| model.clips[c].duration() * 0.4);
        let instances = 5;
        let mut readbacks = Vec::new();
        let setups = [Skinning::Vertex, Skinning::Compute]
            .into_iter()
            .flat_map(|skinning| {
                METHODS.map(|method| SkinSetup {
                    method,
                    ..SkinSetup::new(skinning)
                })
            });
        for setup in setups {
            let mut stage = Stage::new(
                &ctx,
                OFFSCREEN_FORMAT,
                ash::vk::SampleCountFlags::TYPE_1,
                1,
                setup,
            );
            stage
                .add(model.clone(), None, clip, instances, true)
                .unwrap();
            let actor = &mut stage.actors[0];
            actor.animate((clip, t), None);
            let crowd = actor.crowd;
            stage.prepare(0, Overlays::default(), None).unwrap();
            let positions = stage.actors[0]
                .read_back_positions(0, instances)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(positions.len(), instances as usize * total);
            // Reading back the first instances alone gives what the whole readback holds for
            // them.
            let first = stage.actors[0].read_back_positions(0, 2).unwrap();
            let bits = |p: &[glam::Vec3]| {
                p.iter()
                    .map(|v| v.to_array().map(f32::to_bits))
                    .collect::<Vec<_>>()
            };
            assert_eq!(
                bits(&first),
                bits(&positions[..2 * total]),
                "{} {setup:?}",
                path.display()
            );
            readbacks.push((setup, positions, crowd));
        }
        for (setup, gpu, crowd) in &readbacks {
            let distances = reference_distances(&model, crowd, (clip, t), setup.method, gpu);
            assert_eq!(distances.len(), instances as usize);
            for (i, distance) in distances.into_iter().enumerate() {
                let (clip, t) = crowd.clip_time(&model, i, (clip, t));
                let cpu = cpu_pose_by(&model, clip, t, setup.method);
                let (mut lo, mut hi) = (glam::Vec3::splat(f32::MAX), glam::Vec3::splat(f32::MIN));
                for p in cpu.meshes.iter().flat_map(|m| &m.positions) {
                    lo = lo.min(glam::Vec3::from(*p));
                    hi = hi.max(glam::Vec3::from(*p));
                }
                let size = (hi - lo).length().max(1e-6);
                let distance =
                    distance.unwrap_or_else(|| panic!("{}: nothing drawn", path.display()));
                assert!(
                    distance / size <= 1e-5,
                    "{} {setup:?} instance {i}: a vertex {distance} from the CPU's, model size \
                     {size}",
                    path.display()
                );
            }
        }
        checked += 1;
    }
    assert!(checked >= 5, "only {checked} models checked");
    assert_eq!(ctx.validation_errors(), 0);
}
