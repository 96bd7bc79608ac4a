//! A node's local transform as translation, rotation and scale, composed T·R·S.

use glam::{Affine3A, Mat4, Quat, Vec3, Vec3A, Vec4, Vec4Swizzles};

/// A node's transform relative to its parent (a root's relative to the model's space), applied
/// to a point as scale, then rotation, then translation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Offset in the parent's space, in the file's units (glTF's are metres).
    pub translation: Vec3,
    /// A unit quaternion: rest rotations and stored rotation keys are normalised at import,
    /// interpolated ones when sampled. [`Transform::to_mat4`] and [`Transform::to_affine`] use
    /// it as it is.
    pub rotation: Quat,
    /// Per-axis scale; may be zero, or negative where the file mirrors (a mirror decomposed
    /// from a matrix is a negative x scale).
    pub scale: Vec3,
}

impl Transform {
    /// No translation, no rotation, unit scale: the default.
    pub const IDENTITY: Self = Self {
        translation: Vec3::ZERO,
        rotation: Quat::IDENTITY,
        scale: Vec3::ONE,
    };

    /// The column-major matrix T·R·S (glTF §3.5.3).
    #[inline]
    pub fn to_mat4(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }

    /// The same T·R·S as a 3×4 affine transform.
    #[inline]
    pub fn to_affine(&self) -> Affine3A {
        // Rotation matrix terms from a handful of vector products (as DirectXMath does).
        let q = Vec4::from(self.rotation);
        let q2 = q + q;
        let squares = q * q2; // 2xx 2yy 2zz 2ww
        let diagonal = Vec3A::ONE - Vec3A::from(squares.yxx()) - Vec3A::from(squares.zzy());
        let a = Vec3A::from(q.xxy() * q2.zyz()); // 2xz 2xy 2yz
        let b = Vec3A::from(q.yzx() * q2.w); // 2wy 2wz 2wx
        let plus = a + b; // 2xz+2wy 2xy+2wz 2yz+2wx
        let minus = a - b; // 2xz-2wy 2xy-2wz 2yz-2wx
        let x = Vec3A::new(diagonal.x, plus.y, minus.x) * self.scale.x;
        let y = Vec3A::new(minus.y, diagonal.y, plus.z) * self.scale.y;
        let z = Vec3A::new(plus.x, minus.z, diagonal.z) * self.scale.z;
        Affine3A::from_cols(x, y, z, self.translation.into())
    }
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn affine_matches_the_matrix() {
        let t = Transform {
            translation: Vec3::new(1.0, -2.0, 3.5),
            rotation: Quat::from_euler(glam::EulerRot::XYZ, 0.3, -1.2, 2.0),
            scale: Vec3::new(0.5, 2.0, 3.0),
        };
        assert!(Mat4::from(t.to_affine()).abs_diff_eq(t.to_mat4(), 1e-6));
    }
}
