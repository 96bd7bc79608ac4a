//! Properties of the animation core over random inputs.

use glam::{Affine3A, Quat, Vec3, Vec4};
use marrow::anim::{
    local_to_world, sample, Clip, ClipCursor, Interpolation, Timeline, Track, Transform, NO_PARENT,
};
use proptest::prelude::*;

fn unit_quat() -> impl Strategy<Value = Quat> {
    (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)
        .prop_filter("not near zero", |(x, y, z, w)| {
            Vec4::new(*x, *y, *z, *w).length() > 0.1
        })
        .prop_map(|(x, y, z, w)| Quat::from_vec4(Vec4::new(x, y, z, w).normalize()))
}

fn times(n: usize) -> impl Strategy<Value = Vec<f32>> {
    proptest::collection::vec(0.01f32..1.0, n).prop_map(|gaps| {
        let mut t = 0.0;
        gaps.iter()
            .map(|g| {
                let now = t;
                t += g;
                now
            })
            .collect()
    })
}

fn rotation_clip(interpolation: Interpolation, times: Vec<f32>, values: Vec<Quat>) -> Clip {
    let tl = Timeline::new(times).unwrap();
    let track = Track::new(0, 0, &tl, interpolation, 1, values).unwrap();
    Clip::new(None, vec![tl], vec![], vec![track], vec![], vec![]).unwrap()
}

proptest! {
    #[test]
    fn linear_rotations_stay_unit_length(keys in proptest::collection::vec(unit_quat(), 2..8), t in -1.0f32..10.0, seed in times(8)) {
        let n = keys.len();
        let clip = rotation_clip(Interpolation::Linear, seed[..n].to_vec(), keys);
        let mut cursor = ClipCursor::new(&clip);
        let mut locals = [Transform::IDENTITY];
        sample(&clip, t, &mut cursor, &mut locals);
        prop_assert!((locals[0].rotation.length() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn cubic_rotations_stay_unit_length(keys in proptest::collection::vec(unit_quat(), 2..6), tangents in proptest::collection::vec(unit_quat(), 12), t in 0.0f32..5.0, seed in times(6)) {
        let n = keys.len();
        let mut values = Vec::new();
        for (k, q) in keys.iter().enumerate() {
            values.extend([tangents[2 * k] * 0.3, *q, tangents[2 * k + 1] * 0.3]);
        }
        let clip = rotation_clip(Interpolation::CubicSpline, seed[..n].to_vec(), values);
        let mut cursor = ClipCursor::new(&clip);
        let mut locals = [Transform::IDENTITY];
        sample(&clip, t, &mut cursor, &mut locals);
        prop_assert!((locals[0].rotation.length() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn a_cursor_never_changes_the_result(keys in proptest::collection::vec(unit_quat(), 2..30), walk in proptest::collection::vec(-2.0f32..20.0, 1..40), seed in times(30)) {
        let n = keys.len();
        let clip = rotation_clip(Interpolation::Linear, seed[..n].to_vec(), keys);
        let mut kept = ClipCursor::new(&clip);
        for t in walk {
            let mut a = [Transform::IDENTITY];
            let mut b = [Transform::IDENTITY];
            sample(&clip, t, &mut kept, &mut a);
            sample(&clip, t, &mut ClipCursor::new(&clip), &mut b);
            prop_assert_eq!(a, b);
        }
    }

    #[test]
    fn a_roots_world_is_its_local(t in proptest::array::uniform3(-100.0f32..100.0), r in unit_quat(), s in proptest::array::uniform3(0.01f32..10.0)) {
        let local = Transform { translation: Vec3::from(t), rotation: r, scale: Vec3::from(s) };
        let mut worlds = [Affine3A::ZERO; 2];
        local_to_world(&[NO_PARENT, 0], &[local, Transform::IDENTITY], &mut worlds);
        prop_assert_eq!(worlds[0], local.to_affine());
        prop_assert_eq!(worlds[1], worlds[0]);
    }
}
