//! Skinning methods on the CPU reference: dual quaternions against an independent evaluation
//! (`tools/reference/dual_quat_pose.py`, written from the paper) on a generated candy-wrapper
//! cylinder, and the twist that makes linear blending collapse while dual quaternions keep the
//! radius, on the CPU and on every GPU path (`tests/gpu.rs` checks every method on every path
//! against the CPU on every test model).

mod common;
use common::validated_context;
use marrow::anim::SkinningMethod;
use marrow::evaluate::cpu_pose_by;
use marrow::gpu::Context;
use marrow::render::{gpu_pose, Overlays, SkinSetup, Skinning, Stage, OFFSCREEN_FORMAT};
use serde_json::Value;

const CANDY: &str = "tests/assets/CandyWrapper.gltf";
const RADIUS: f32 = 0.1;

/// The distance from the tip joint's turning axis (x = z = 0) of each vertex of the ring at
/// height 0.5, where both joints weigh half, from the cylinder's positions.
fn ring_radii(positions: impl IntoIterator<Item = glam::Vec3>) -> Vec<f32> {
    // Ring 8 of 17, twelve vertices each.
    positions
        .into_iter()
        .skip(8 * 12)
        .take(12)
        .map(|p| glam::Vec2::new(p.x, p.z).length())
        .collect()
}

fn middle_ring_radii(method: SkinningMethod, clip: usize, time: f32) -> Vec<f32> {
    let model = marrow::import::load(std::path::Path::new(CANDY)).unwrap();
    let pose = cpu_pose_by(&model, Some(clip), time, method);
    ring_radii(pose.meshes[0].positions.iter().map(|&p| p.into()))
}

/// The middle ring's radii as each GPU path skins it by `method`: `pose --gpu`'s readback, then
/// the renderer's vertex and compute paths.
fn gpu_middle_ring_radii(
    ctx: &std::sync::Arc<Context>,
    method: SkinningMethod,
    time: f32,
) -> Vec<(&'static str, Vec<f32>)> {
    let model = marrow::import::load(std::path::Path::new(CANDY)).unwrap();
    let pose = gpu_pose(ctx, &model, Some(0), time, method).unwrap();
    let mut out = vec![(
        "skin_pose.comp",
        ring_radii(pose.meshes[0].positions.iter().map(|&p| p.into())),
    )];
    for skinning in [Skinning::Vertex, Skinning::Compute] {
        let setup = SkinSetup {
            method,
            ..SkinSetup::new(skinning)
        };
        let mut stage = Stage::new(
            ctx,
            OFFSCREEN_FORMAT,
            ash::vk::SampleCountFlags::TYPE_1,
            1,
            setup,
        );
        stage.add(model.clone(), None, Some(0), 1, false).unwrap();
        stage.actors[0].animate((Some(0), time), None);
        stage.prepare(0, Overlays::default(), None).unwrap();
        let positions = stage.actors[0].read_back_positions(0, 1).unwrap();
        out.push((skinning.name(), ring_radii(positions)));
    }
    out
}

#[test]
fn a_twist_collapses_linear_blending_and_not_dual_quaternions() {
    // The Twist clip turns the tip 170° about the cylinder's axis at 1 s.
    for r in middle_ring_radii(SkinningMethod::Linear, 0, 1.0) {
        assert!(r < 0.1 * RADIUS, "linear blending keeps radius {r}");
    }
    for r in middle_ring_radii(SkinningMethod::DualQuaternion, 0, 1.0) {
        assert!(
            (r - RADIUS).abs() < 1e-6,
            "dual quaternions change the radius to {r}"
        );
    }
    // Without a twist the two agree.
    let rest_linear = middle_ring_radii(SkinningMethod::Linear, 0, 0.0);
    let rest_dq = middle_ring_radii(SkinningMethod::DualQuaternion, 0, 0.0);
    assert_eq!(rest_linear.len(), 12);
    for (a, b) in rest_linear.iter().zip(&rest_dq) {
        assert!((a - b).abs() < 1e-6 && (a - RADIUS).abs() < 1e-6);
    }
}

#[test]
fn on_every_gpu_path_a_twist_collapses_linear_blending_and_not_dual_quaternions() {
    let ctx = validated_context();
    for (path, radii) in gpu_middle_ring_radii(&ctx, SkinningMethod::Linear, 1.0) {
        assert_eq!(radii.len(), 12, "{path}");
        for r in radii {
            assert!(r < 0.1 * RADIUS, "{path}: linear blending keeps radius {r}");
        }
    }
    for (path, radii) in gpu_middle_ring_radii(&ctx, SkinningMethod::DualQuaternion, 1.0) {
        assert_eq!(radii.len(), 12, "{path}");
        for r in radii {
            assert!(
                (r - RADIUS).abs() < 1e-5, // of the cylinder's length, 1
                "{path}: dual quaternions change the radius to {r}"
            );
        }
    }
    assert_eq!(ctx.validation_errors(), 0);
}

#[test]
fn dual_quaternion_poses_match_an_independent_evaluation() {
    let model = marrow::import::load(std::path::Path::new(CANDY)).unwrap();
    let data: Value = serde_json::from_str(
        &std::fs::read_to_string("tests/reference/dual_quat/CandyWrapper.json").unwrap(),
    )
    .unwrap();
    // The cylinder is 1 long: positions are compared relative to that.
    let size = 1.0;
    let mut worst = 0.0f32;
    let samples = data["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 15);
    for s in samples {
        let clip = s["clip"].as_u64().unwrap() as usize;
        let time = s["time"].as_f64().unwrap() as f32;
        let pose = cpu_pose_by(&model, Some(clip), time, SkinningMethod::DualQuaternion);
        let ours = &pose.meshes[0].positions;
        let want = s["positions"].as_array().unwrap();
        assert_eq!(ours.len(), want.len());
        for (v, (got, want)) in ours.iter().zip(want).enumerate() {
            let want: Vec<f32> = want
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() as f32)
                .collect();
            let err =
                (glam::Vec3::from_array(*got) - glam::Vec3::from_slice(&want)).length() / size;
            worst = worst.max(err);
            assert!(
                err <= 1e-5,
                "clip {clip} t {time} vertex {v}: {got:?} but the reference gives {want:?}"
            );
        }
    }
    println!("dual quaternions against the reference: worst {worst:.1e} of the size");
}
