//! Blending two sets of local transforms, for cross-fades between clips.

use super::slerp::slerp;
use super::transform::Transform;

/// Blends in place: `to[i]` becomes `from[i]` blended towards `to[i]` by `weight` (0: `from`,
/// 1: `to`): translations and scales linearly, rotations by short-path [`slerp`] (normalised).
///
/// `weight` is not clamped; keep it in `[0, 1]`. The slices have one entry per node and a
/// length mismatch panics. Allocates nothing.
pub fn blend(from: &[Transform], to: &mut [Transform], weight: f32) {
    assert_eq!(from.len(), to.len());
    for (a, b) in from.iter().zip(to.iter_mut()) {
        *b = Transform {
            translation: a.translation.lerp(b.translation, weight),
            rotation: slerp(a.rotation, b.rotation, weight),
            scale: a.scale.lerp(b.scale, weight),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};

    #[test]
    fn ends_and_middle() {
        let a = Transform {
            translation: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
        };
        let b = Transform {
            translation: Vec3::new(2.0, 0.0, 0.0),
            rotation: Quat::from_rotation_y(1.0),
            scale: Vec3::splat(3.0),
        };
        let mut out = [b];
        blend(&[a], &mut out, 0.5);
        assert_eq!(out[0].translation, Vec3::new(1.0, 0.0, 0.0));
        assert_eq!(out[0].scale, Vec3::splat(2.0));
        assert!(out[0]
            .rotation
            .abs_diff_eq(Quat::from_rotation_y(0.5), 1e-6));
        let mut end = [b];
        blend(&[a], &mut end, 1.0);
        assert!(end[0].rotation.abs_diff_eq(b.rotation, 1e-6));
    }
}
