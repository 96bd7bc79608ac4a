//! Sampling InterpolationTest.glb's nine clips against values computed by hand from its keys.
//!
//! Every clip has keys at 0, 0.5, 1, 1.5 and 2 s. Scale keys alternate 1, 0, 1, 0, 1; rotation
//! keys turn 0°, -45°, -90°, -135°, -180° about z; translation keys alternate y = 6.8 and 10.8.
//! Between keys the Hermite basis at s = 0.25 is h00 = 0.84375, h10 = 0.140625, h01 = 0.15625,
//! h11 = -0.046875, and at s = 0.5 it is 0.5, 0.125, 0.5, -0.125; tangents are scaled by the key
//! interval, 0.5 s. The scale and translation CUBICSPLINE clips have zero tangents, so there
//! p = v0 + (v1 - v0)·h01; the rotation clip's tangents are all (0, 0, 0, 1).

use glam::{Quat, Vec3};
use marrow::anim::{Pose, Transform};
use marrow::model::Model;

fn model() -> Model {
    marrow::import::load(std::path::Path::new(
        "tests/assets/InterpolationTest/glTF-Binary/InterpolationTest.glb",
    ))
    .unwrap()
}

/// The local transform of the node `clip` drives, at `time`.
fn local(model: &Model, clip: &str, node: &str, time: f32) -> Transform {
    let c = model
        .clips
        .iter()
        .position(|c| c.name() == Some(clip))
        .expect(clip);
    let n = model
        .nodes
        .iter()
        .position(|n| n.name.as_deref() == Some(node))
        .expect(node);
    let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
    pose.evaluate(&model.skeleton, &model.skins, &model.clips, Some(c), time);
    pose.locals()[n]
}

fn close3(got: Vec3, want: [f32; 3]) -> bool {
    got.abs_diff_eq(Vec3::from(want), 1e-5)
}

fn about_z(degrees: f64) -> Quat {
    let half = degrees.to_radians() / 2.0;
    Quat::from_xyzw(0.0, 0.0, half.sin() as f32, half.cos() as f32)
}

fn same_rotation(got: Quat, want: Quat) -> bool {
    got.dot(want).abs() > 1.0 - 1e-6
}

#[test]
fn step_holds_the_earlier_key() {
    let m = model();
    for (t, s) in [
        (-1.0, 1.0),
        (0.0, 1.0),
        (0.25, 1.0),
        (0.5, 0.0),
        (0.99, 0.0),
        (1.0, 1.0),
        (1.75, 0.0),
        (2.0, 1.0),
        (9.0, 1.0),
    ] {
        assert!(
            close3(local(&m, "Step Scale", "Cube", t).scale, [s; 3]),
            "t {t}"
        );
    }
    assert!(same_rotation(
        local(&m, "Step Rotation", "Cube.003", 0.75).rotation,
        about_z(-45.0)
    ));
    assert!(same_rotation(
        local(&m, "Step Rotation", "Cube.003", 1.5).rotation,
        about_z(-135.0)
    ));
    assert!(close3(
        local(&m, "Step Translation", "Cube.006", 0.6).translation,
        [0.0, 10.8, 0.0]
    ));
    assert!(close3(
        local(&m, "Step Translation", "Cube.006", 1.0).translation,
        [0.0, 6.8, 0.0]
    ));
}

#[test]
fn linear_interpolates_between_keys() {
    let m = model();
    for (t, s) in [(0.1, 0.8), (0.25, 0.5), (0.5, 0.0), (1.75, 0.5), (3.0, 1.0)] {
        assert!(
            close3(local(&m, "Linear Scale", "Cube.001", t).scale, [s; 3]),
            "t {t}"
        );
    }
    // Slerp: halfway from 0° to -45° is -22.5°, from -135° to -180° is -157.5°.
    assert!(same_rotation(
        local(&m, "Linear Rotation", "Cube.005", 0.25).rotation,
        about_z(-22.5)
    ));
    assert!(same_rotation(
        local(&m, "Linear Rotation", "Cube.005", 1.75).rotation,
        about_z(-157.5)
    ));
    assert!(same_rotation(
        local(&m, "Linear Rotation", "Cube.005", 5.0).rotation,
        about_z(-180.0)
    ));
    assert!(close3(
        local(&m, "Linear Translation", "Cube.009", 0.25).translation,
        [-3.4, 8.8, 0.0]
    ));
    assert!(close3(
        local(&m, "Linear Translation", "Cube.009", 1.125).translation,
        [-3.4, 7.8, 0.0]
    ));
}

#[test]
fn cubic_spline_follows_the_hermite_curve() {
    let m = model();
    // Scale keys 1 → 0 over [0, 0.5]: 1 - 0.15625 at s = 0.25, 0.5 at s = 0.5.
    assert!(close3(
        local(&m, "CubicSpline Scale", "Cube.002", 0.125).scale,
        [0.84375; 3]
    ));
    assert!(close3(
        local(&m, "CubicSpline Scale", "Cube.002", 0.25).scale,
        [0.5; 3]
    ));
    assert!(close3(
        local(&m, "CubicSpline Scale", "Cube.002", 0.5).scale,
        [0.0; 3]
    ));
    assert!(close3(
        local(&m, "CubicSpline Scale", "Cube.002", 0.625).scale,
        [0.15625; 3]
    ));
    assert!(close3(
        local(&m, "CubicSpline Scale", "Cube.002", -2.0).scale,
        [1.0; 3]
    ));
    // Rotation 0° → -45° at s = 0.25: z = 0.15625·(-0.382683) = -0.059794,
    // w = 0.84375 + 0.140625·0.5 + 0.15625·0.923880 - 0.046875·0.5 = 1.034981, normalised.
    let r = local(&m, "CubicSpline Rotation", "Cube.004", 0.125).rotation;
    assert!(
        same_rotation(r, Quat::from_xyzw(0.0, 0.0, -0.057_677_2, 0.998_335_3)),
        "{r}"
    );
    assert!((r.length() - 1.0).abs() < 1e-6);
    // At s = 0.5 the tangent terms cancel (0.125·0.5 - 0.125·0.5): halfway, -22.5°.
    let r = local(&m, "CubicSpline Rotation", "Cube.004", 0.25).rotation;
    assert!(same_rotation(r, about_z(-22.5)), "{r}");
    assert!(same_rotation(
        local(&m, "CubicSpline Rotation", "Cube.004", 2.5).rotation,
        about_z(-180.0)
    ));
    // Translation y 6.8 → 10.8: 6.8 + 4·0.15625 = 7.425.
    assert!(close3(
        local(&m, "CubicSpline Translation", "Cube.008", 0.125).translation,
        [3.4, 7.425, 0.0]
    ));
    assert!(close3(
        local(&m, "CubicSpline Translation", "Cube.008", 1.25).translation,
        [3.4, 8.8, 0.0]
    ));
}

#[test]
fn exact_key_times_return_the_keys_untouched() {
    let m = model();
    for t in [0.0f32, 0.5, 1.0, 1.5, 2.0] {
        let k = (t * 2.0) as i32;
        let s = if k % 2 == 0 { 1.0 } else { 0.0 };
        for (clip, node) in [("Step Scale", "Cube"), ("Linear Scale", "Cube.001")] {
            assert_eq!(
                local(&m, clip, node, t).scale,
                Vec3::splat(s),
                "{clip} t {t}"
            );
        }
        assert_eq!(
            local(&m, "CubicSpline Scale", "Cube.002", t).scale,
            Vec3::splat(s),
            "t {t}"
        );
        let y = if k % 2 == 0 { 6.8 } else { 10.8 };
        assert_eq!(
            local(&m, "Linear Translation", "Cube.009", t).translation,
            Vec3::new(-3.4, y, 0.0)
        );
    }
}
