//! The camera: an orbit around a target, framed on a model's animated bounds, and turned,
//! panned and zoomed by pointer drags and the wheel.

use crate::anim::{Pose, SkinningMethod};
use crate::evaluate::{cpu_positions, Placement};
use crate::model::Model;
use glam::{Mat4, Vec2, Vec3};

/// Orbit camera: looks at `target` from `distance`, `yaw` degrees around +Y (0 = from +Z),
/// `pitch` degrees above the horizon.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub target: Vec3,
    pub distance: f32,
    pub yaw: f32,
    pub pitch: f32,
    /// Vertical field of view in degrees.
    pub fov_y: f32,
}

impl Camera {
    pub fn eye(&self) -> Vec3 {
        let (yaw, pitch) = (self.yaw.to_radians(), self.pitch.to_radians());
        let dir = Vec3::new(
            yaw.sin() * pitch.cos(),
            pitch.sin(),
            yaw.cos() * pitch.cos(),
        );
        self.target + dir * self.distance
    }

    pub fn forward(&self) -> Vec3 {
        (self.target - self.eye()).normalize_or(Vec3::NEG_Z)
    }

    /// The direction of a light from above, behind the camera's left shoulder.
    pub fn light_direction(&self) -> Vec3 {
        let right = self.forward().cross(Vec3::Y).normalize_or(Vec3::X);
        (self.forward() + right * 0.4 - Vec3::Y * 0.8).normalize()
    }

    /// Projection × view in Vulkan's conventions (y down, depth 0..1), right-handed, +Y up.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        use glam::camera::rh::{proj::vulkan::perspective, view::look_at_mat4};
        let up = if self.pitch.abs() > 89.9 {
            Vec3::Z
        } else {
            Vec3::Y
        };
        let view = look_at_mat4(self.eye(), self.target, up);
        let near = (self.distance * 0.01).max(1e-4);
        let far = self.distance * 10.0 + near;
        perspective(self.fov_y.to_radians(), aspect, near, far) * view
    }

    /// Turns around the target for a pointer drag of `pixels`: 0.3° a pixel, the pitch held
    /// short of straight up or down.
    pub fn orbit(&mut self, pixels: Vec2) {
        self.yaw -= pixels.x * 0.3;
        self.pitch = (self.pitch + pixels.y * 0.3).clamp(-89.0, 89.0);
    }

    /// Moves the target in the view plane for a pointer drag of `pixels` over a view `height`
    /// pixels tall, so that what is under the pointer stays under it.
    pub fn pan(&mut self, pixels: Vec2, height: u32) {
        let forward = self.forward();
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        let up = right.cross(forward);
        // One view height of drag moves the target by the visible height at its distance.
        let scale =
            2.0 * self.distance * (self.fov_y * 0.5).to_radians().tan() / height.max(1) as f32;
        self.target += (-right * pixels.x + up * pixels.y) * scale;
    }

    /// Moves 10% closer for each wheel line (negative lines move away).
    pub fn zoom(&mut self, lines: f32) {
        self.distance = (self.distance * 0.9f32.powf(lines)).max(1e-4);
    }

    /// A camera looking from `yaw`, `pitch` (degrees) at the centre of the box `min`..`max`,
    /// just far enough back that all eight corners are in view at `aspect`.
    pub fn framing(min: Vec3, max: Vec3, aspect: f32, yaw: f32, pitch: f32) -> Self {
        let mut camera = Self {
            target: (min + max) * 0.5,
            distance: 1.0,
            yaw,
            pitch,
            fov_y: 40.0,
        };
        let forward = camera.forward();
        let up_hint = if pitch.abs() > 89.9 { Vec3::Z } else { Vec3::Y };
        let right = forward.cross(up_hint).normalize();
        let up = right.cross(forward);
        let tan_y = (camera.fov_y * 0.5).to_radians().tan();
        let tan_x = tan_y * aspect;
        let half = (max - min) * 0.5;
        let mut distance = half.length().max(1e-3) * 0.1;
        for i in 0..8 {
            let corner = Vec3::new(
                if i & 1 == 0 { -half.x } else { half.x },
                if i & 2 == 0 { -half.y } else { half.y },
                if i & 4 == 0 { -half.z } else { half.z },
            );
            // Depth of the corner is distance + corner·forward; it must cover both extents.
            let along = corner.dot(forward);
            distance = distance
                .max(corner.dot(right).abs() / tan_x - along)
                .max(corner.dot(up).abs() / tan_y - along);
        }
        camera.distance = distance * 1.08;
        camera
    }
}

/// Bounds of every drawn vertex, morphed and skinned as the CPU reference places it
/// ([`cpu_positions`]), over the whole clip (`samples` evenly spaced times), so a camera framed
/// on them keeps the model in view all through. Without a clip, the rest pose.
pub fn animated_bounds(model: &Model, clip: Option<usize>, samples: usize) -> (Vec3, Vec3) {
    let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
    let duration = clip.map_or(0.0, |c| model.clips[c].duration());
    let steps = if duration > 0.0 { samples.max(2) } else { 1 };
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    let drawn = super::drawn_nodes(model);
    for s in 0..steps {
        let t = duration * s as f32 / (steps - 1).max(1) as f32;
        pose.evaluate(&model.skeleton, &model.skins, &model.clips, clip, t);
        for (i, node) in model.nodes.iter().enumerate() {
            let (Some(mesh), true) = (node.mesh, drawn[i]) else {
                continue;
            };
            for prim in &model.meshes[mesh as usize].primitives {
                let placement = match node.skin {
                    Some(skin) => Placement::Skinned(pose.palette(skin as usize)),
                    None => Placement::Rigid(Mat4::from(pose.worlds()[i])),
                };
                for p in cpu_positions(prim, placement, pose.weights(i), SkinningMethod::Linear) {
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
            }
        }
    }
    if lo.x > hi.x {
        return (Vec3::splat(-1.0), Vec3::splat(1.0));
    }
    (lo, hi)
}

/// Where the camera looks from: an orbit around the centre of the models' bounds over their
/// clips.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Framing {
    /// Degrees around the vertical axis (0 looks from +Z).
    pub yaw: f32,
    /// Degrees above the horizon, clamped to ±90.
    pub pitch: f32,
    /// Distance from the centre; `None` is just far enough back to keep the bounds in view.
    pub distance: Option<f32>,
}

impl Default for Framing {
    /// 30° round, 15° up, the whole clip in view.
    fn default() -> Self {
        Self {
            yaw: 30.0,
            pitch: 15.0,
            distance: None,
        }
    }
}

impl Framing {
    /// The camera for this framing of the box `lo`..`hi` seen at `aspect` (width over height).
    pub fn camera(&self, (lo, hi): (Vec3, Vec3), aspect: f32) -> Camera {
        let pitch = self.pitch.clamp(-90.0, 90.0);
        let mut camera = Camera::framing(lo, hi, aspect, self.yaw, pitch);
        camera.distance = self.distance.unwrap_or(camera.distance);
        camera
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            target: Vec3::ZERO,
            distance: 10.0,
            yaw: 0.0,
            pitch: 0.0,
            fov_y: 40.0,
        }
    }

    #[test]
    fn orbit_turns_and_stops_short_of_the_poles() {
        let mut c = camera();
        c.orbit(Vec2::new(100.0, 100.0));
        assert!(
            (c.yaw + 30.0).abs() < 1e-4 && (c.pitch - 30.0).abs() < 1e-4,
            "{c:?}"
        );
        c.orbit(Vec2::new(0.0, 1000.0));
        assert_eq!(c.pitch, 89.0);
        c.orbit(Vec2::new(0.0, -2000.0));
        assert_eq!(c.pitch, -89.0);
    }

    #[test]
    fn a_drag_of_the_view_height_pans_by_the_visible_height() {
        let mut c = camera();
        let visible = 2.0 * c.distance * 20f32.to_radians().tan();
        c.pan(Vec2::new(0.0, 500.0), 500);
        assert!(
            (c.target - Vec3::Y * visible).length() < 1e-4,
            "{}",
            c.target
        );
        // Seen from +Z, the right is +X: dragging right moves the target left.
        let mut c = camera();
        c.pan(Vec2::new(250.0, 0.0), 500);
        assert!(
            (c.target + Vec3::X * visible * 0.5).length() < 1e-4,
            "{}",
            c.target
        );
    }

    #[test]
    fn zoom_scales_the_distance_and_stays_positive() {
        let mut c = camera();
        c.zoom(1.0);
        assert!((c.distance - 9.0).abs() < 1e-5);
        c.zoom(-1.0);
        assert!((c.distance - 10.0).abs() < 1e-5);
        c.zoom(1e6);
        assert_eq!(c.distance, 1e-4);
    }
}
