//! Cameras: the orbit camera (framed on a model's animated vertices, turned, panned and
//! zoomed by pointer drags and the wheel), and [`Shot`], a camera at one moment whatever made
//! it (an orbit, a look-at, a camera of the file), with its projection onto the image and its
//! OpenCV description for annotations.

use crate::anim::{Pose, SkinningMethod};
use crate::evaluate::{cpu_positions, Placement};
use crate::model::{Model, Projection};
use glam::{Mat4, Vec2, Vec3};
use std::collections::HashSet;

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
        self.target - forward(self.yaw, self.pitch) * self.distance
    }

    pub fn forward(&self) -> Vec3 {
        forward(self.yaw, self.pitch)
    }

    /// The camera as it is now: near and far planes at a hundredth and ten times its distance.
    pub fn shot(&self) -> Shot {
        Shot::look_at(self.eye(), self.target, up_hint(self.pitch), self.fov_y)
    }

    /// Projection × view in Vulkan's conventions (y down, depth 0..1), right-handed, +Y up.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        self.shot().view_projection(aspect)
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
}

/// The direction a camera at `yaw`, `pitch` (degrees) looks in.
fn forward(yaw: f32, pitch: f32) -> Vec3 {
    let (yaw, pitch) = (yaw.to_radians(), pitch.to_radians());
    -Vec3::new(
        yaw.sin() * pitch.cos(),
        pitch.sin(),
        yaw.cos() * pitch.cos(),
    )
}

/// The up direction a view at `pitch` degrees is turned to: +Y, or +Z looking straight up or
/// down.
fn up_hint(pitch: f32) -> Vec3 {
    if pitch.abs() > 89.9 {
        Vec3::Z
    } else {
        Vec3::Y
    }
}

/// A camera at one moment: where it stands, where it looks and how it projects.
///
/// Camera space is glTF's: the camera at the origin looking down -Z, +X right, +Y up. The
/// image's aspect ratio decides the horizontal extent: a perspective projection keeps its
/// vertical field of view and an orthographic one its `ymag`, and the width follows from the
/// image (a file's `aspectRatio` and `xmag` are not used), so nothing is stretched.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shot {
    /// World to camera space; rigid (no scale).
    pub world_to_camera: Mat4,
    pub projection: Projection,
}

impl Shot {
    /// A perspective camera at `from` looking at `target`, turned so that `up` points up in the
    /// image, `fov_y` degrees from the image's top to its bottom, its near and far planes at a
    /// hundredth and ten times the distance to the target.
    pub fn look_at(from: Vec3, target: Vec3, up: Vec3, fov_y: f32) -> Self {
        let distance = from.distance(target).max(1e-4);
        let near = (distance * 0.01).max(1e-4);
        let forward = (target - from).normalize_or(Vec3::NEG_Z);
        // Looking along `up` itself, any other axis will do.
        let up = if forward.cross(up).length_squared() < 1e-8 {
            Vec3::Z
        } else {
            up
        };
        Self {
            world_to_camera: glam::camera::rh::view::look_at_mat4(from, target, up),
            projection: Projection::Perspective {
                yfov: fov_y.to_radians(),
                aspect_ratio: None,
                znear: near,
                zfar: Some(distance * 10.0 + near),
            },
        }
    }

    /// A camera placed by `camera_to_world` (its scale, if any, left out) projecting by
    /// `projection`.
    pub fn placed(camera_to_world: Mat4, projection: Projection) -> Self {
        let (_, rotation, translation) = camera_to_world.to_scale_rotation_translation();
        Self {
            world_to_camera: Mat4::from_rotation_translation(rotation.normalize(), translation)
                .inverse(),
            projection,
        }
    }

    pub fn eye(&self) -> Vec3 {
        self.world_to_camera.inverse().w_axis.truncate()
    }

    pub fn forward(&self) -> Vec3 {
        -self
            .world_to_camera
            .inverse()
            .z_axis
            .truncate()
            .normalize_or(Vec3::Z)
    }

    /// The direction of a light from above, behind the camera's left shoulder.
    pub fn light_direction(&self) -> Vec3 {
        let forward = self.forward();
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        (forward + right * 0.4 - Vec3::Y * 0.8).normalize()
    }

    /// Camera space to Vulkan's clip space (y down, depth 0..1) for an image of `aspect`
    /// (width over height).
    pub fn projection_matrix(&self, aspect: f32) -> Mat4 {
        use glam::camera::rh::proj::vulkan::{orthographic, perspective, perspective_infinite};
        match self.projection {
            Projection::Perspective {
                yfov, znear, zfar, ..
            } => match zfar {
                Some(far) => perspective(yfov, aspect, znear, far),
                None => perspective_infinite(yfov, aspect, znear),
            },
            Projection::Orthographic {
                ymag, znear, zfar, ..
            } => {
                let xmag = ymag * aspect;
                orthographic(-xmag, xmag, -ymag, ymag, znear, zfar)
            }
        }
    }

    /// World space to Vulkan's clip space for an image of `aspect`.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        self.projection_matrix(aspect) * self.world_to_camera
    }

    /// World to camera space in OpenCV's axes: looking down +Z, +X right, +Y down.
    pub fn opencv_world_to_camera(&self) -> Mat4 {
        Mat4::from_diagonal(glam::Vec4::new(1.0, -1.0, -1.0, 1.0)) * self.world_to_camera
    }

    /// `[fx, fy, cx, cy]` in pixels for an image of `size`: with `(x, y, z)` in the axes of
    /// [`Shot::opencv_world_to_camera`], a perspective camera draws a point at pixel
    /// `(fx·x/z + cx, fy·y/z + cy)` and an orthographic one at `(fx·x + cx, fy·y + cy)`, pixel
    /// (0, 0) being the top-left corner of the top-left pixel.
    pub fn intrinsics(&self, (width, height): (u32, u32)) -> [f32; 4] {
        let (w, h) = (width as f32, height as f32);
        let f = match self.projection {
            Projection::Perspective { yfov, .. } => 0.5 * h / (0.5 * yfov).tan(),
            Projection::Orthographic { ymag, .. } => 0.5 * h / ymag,
        };
        [f, f, 0.5 * w, 0.5 * h]
    }

    /// Where a world point lands on an image of `size`: its pixel (as [`Shot::intrinsics`]
    /// says) and its depth along the view (negative behind the camera).
    pub fn project(&self, world: Vec3, size: (u32, u32)) -> (Vec2, f32) {
        let p = self.opencv_world_to_camera().transform_point3(world);
        let [fx, fy, cx, cy] = self.intrinsics(size);
        let scale = match self.projection {
            Projection::Perspective { .. } => 1.0 / p.z,
            Projection::Orthographic { .. } => 1.0,
        };
        (Vec2::new(fx * p.x * scale + cx, fy * p.y * scale + cy), p.z)
    }
}

/// Every drawn vertex, morphed and skinned as the CPU reference places it ([`cpu_positions`]),
/// at `samples` evenly spaced times over the clip (without one, the rest pose): what a camera
/// must keep in view all through. Points closer than a 1024th of the largest extent to one
/// already taken are left out.
pub fn animated_points(model: &Model, clip: Option<usize>, samples: usize) -> Vec<Vec3> {
    let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
    let duration = clip.map_or(0.0, |c| model.clips[c].duration());
    let steps = if duration > 0.0 { samples.max(2) } else { 1 };
    let mut points = Vec::new();
    for s in 0..steps {
        let t = duration * s as f32 / (steps - 1).max(1) as f32;
        pose.evaluate(&model.skeleton, &model.skins, &model.clips, clip, t);
        points.extend(
            posed_vertices(model, &pose)
                .into_iter()
                .filter(|p| p.is_finite()),
        );
    }
    let Some((lo, hi)) = bounds(&points) else {
        return points;
    };
    let cell = ((hi - lo).max_element() / 1024.0).max(1e-9);
    let mut taken = HashSet::new();
    points.retain(|p| taken.insert(((*p - lo) / cell).as_ivec3().to_array()));
    points
}

/// Every vertex the default scene draws ([`Model::drawn_nodes`]), morphed and skinned by the CPU
/// reference ([`cpu_positions`]) as `pose` places it, in model space.
pub fn posed_vertices(model: &Model, pose: &Pose) -> Vec<Vec3> {
    let drawn = model.drawn_nodes();
    let mut out = Vec::new();
    for (i, node) in model.nodes.iter().enumerate() {
        let (Some(mesh), true) = (node.mesh, drawn[i]) else {
            continue;
        };
        for prim in &model.meshes[mesh as usize].primitives {
            let placement = match node.skin {
                Some(skin) => Placement::Skinned(pose.palette(skin as usize)),
                None => Placement::Rigid(Mat4::from(pose.worlds()[i])),
            };
            out.extend(cpu_positions(
                prim,
                placement,
                pose.weights(i),
                SkinningMethod::Linear,
            ));
        }
    }
    out
}

/// The box around `points`; `None` without any.
pub fn bounds(points: &[Vec3]) -> Option<(Vec3, Vec3)> {
    let first = *points.first()?;
    Some(
        points
            .iter()
            .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))),
    )
}

/// Share of the image's half-width (or half-height) the framed points may reach: the rest is
/// the margin.
const FILL: f32 = 0.96;

/// Where the camera looks from: an orbit, aimed at the models' skinned vertices over their clips.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Framing {
    /// Degrees around the vertical axis (0 looks from +Z).
    pub yaw: f32,
    /// Degrees above the horizon, clamped to ±90.
    pub pitch: f32,
    /// Distance from the target; `None` is just far enough back to keep every point in view.
    pub distance: Option<f32>,
    /// Vertical field of view in degrees.
    pub fov_y: f32,
}

impl Default for Framing {
    /// 30° round, 15° up, a 40° field of view, the whole clip in view.
    fn default() -> Self {
        Self {
            yaw: 30.0,
            pitch: 15.0,
            distance: None,
            fov_y: 40.0,
        }
    }
}

impl Framing {
    /// The camera for this framing of `points` seen at `aspect` (width over height): as close
    /// as keeps every point inside the frame with a small margin, and moved sideways so that
    /// they sit in its middle; the axis they fill first touches the margin on both sides.
    pub fn camera(&self, points: &[Vec3], aspect: f32) -> Camera {
        let pitch = self.pitch.clamp(-90.0, 90.0);
        let points = or_unit_box(points);
        let (forward, right, up) = basis(self.yaw, pitch);
        let (tan_x, tan_y) = self.half_tangents(aspect);
        // Each frustum side is a plane through the farthest point on its side; the eye goes
        // back to where the left and right planes meet, or the top and bottom ones, whichever
        // is farther back, so the points on that axis touch its edges.
        let local: Vec<Vec3> = points
            .iter()
            .map(|p| Vec3::new(p.dot(right), p.dot(up), p.dot(forward)))
            .collect();
        let mut k = [f32::MIN; 4];
        let (mut near, mut far) = (f32::MAX, f32::MIN);
        for &Vec3 { x: a, y: b, z: c } in &local {
            k[0] = k[0].max(a - tan_x * c);
            k[1] = k[1].max(-a - tan_x * c);
            k[2] = k[2].max(b - tan_y * c);
            k[3] = k[3].max(-b - tan_y * c);
            near = near.min(c);
            far = far.max(c);
        }
        let size = (far - near).max(1e-3);
        let back = (-(k[0] + k[1]) / (2.0 * tan_x))
            .min(-(k[2] + k[3]) / (2.0 * tan_y))
            .min(near - 1e-3 * size);
        // Then sideways on each axis until its extremes are as far from the middle of the image.
        let across = centre(local.iter().map(|p| (p.x, p.z - back)));
        let down = centre(local.iter().map(|p| (p.y, p.z - back)));
        let eye = right * across + up * down + forward * back;
        let distance = (0.5 * (near + far) - back).max(1e-3);
        Camera {
            target: eye + forward * distance,
            distance: self.distance.unwrap_or(distance),
            yaw: self.yaw,
            pitch,
            fov_y: self.fov_y,
        }
    }

    /// A turntable of `points` at `aspect`: the camera at the first of `yaws` (degrees) looking
    /// at the middle of the points' box, from one distance that keeps every point in view from
    /// each of them.
    pub fn turntable(&self, points: &[Vec3], aspect: f32, yaws: &[f32]) -> Camera {
        let pitch = self.pitch.clamp(-90.0, 90.0);
        let points = or_unit_box(points);
        let (lo, hi) = bounds(points).expect("at least one point");
        let target = 0.5 * (lo + hi);
        let (tan_x, tan_y) = self.half_tangents(aspect);
        let mut distance = 1e-3 * (hi - lo).max_element().max(1e-3);
        for &yaw in yaws {
            let (forward, right, up) = basis(yaw, pitch);
            for &p in points {
                let q = p - target;
                let along = q.dot(forward);
                distance = distance
                    .max(q.dot(right).abs() / tan_x - along)
                    .max(q.dot(up).abs() / tan_y - along);
            }
        }
        Camera {
            target,
            distance: self.distance.unwrap_or(distance),
            yaw: yaws.first().copied().unwrap_or(self.yaw),
            pitch,
            fov_y: self.fov_y,
        }
    }

    /// Tangents of the half-angles the framed points may fill, across and up.
    fn half_tangents(&self, aspect: f32) -> (f32, f32) {
        let tan_y = (self.fov_y * 0.5).to_radians().tan() * FILL;
        (tan_y * aspect, tan_y)
    }
}

/// The offset `x` across the view at which points at (offset, depth) `points` reach as far to
/// either side of the middle: `max (a - x) / d = max (x - a) / d`. Seen from any `x`, the
/// points reaching farthest to either side are corners of the points' convex hull (every depth
/// is above 0), so the bisection ([`bisect_centre`]) looks at those alone.
fn centre(points: impl Iterator<Item = (f32, f32)>) -> f32 {
    bisect_centre(&hull_corners(
        points.map(|(a, d)| Vec2::new(a, d.max(1e-6))).collect(),
    ))
}

/// [`centre`] of `points` (offset, depth above 0) found by bisection over every one of them.
fn bisect_centre(points: &[Vec2]) -> f32 {
    let spread = |x: f32| {
        let (mut above, mut below) = (f32::MIN, f32::MIN);
        for &Vec2 { x: a, y: d } in points {
            above = above.max((a - x) / d);
            below = below.max((x - a) / d);
        }
        above - below
    };
    let (mut lo, mut hi) = points.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| {
        (lo.min(p.x), hi.max(p.x))
    });
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if spread(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A superset of the corners of the convex hull of `points`: Andrew's monotone chain, keeping
/// points on the hull's edges. The points strictly inside the polygon of the extremes along
/// the axes and diagonals are left out before the sort, which for a dense cloud is nearly all.
fn hull_corners(mut points: Vec<Vec2>) -> Vec<Vec2> {
    if let Some(&first) = points.first() {
        // The extremes along +x, +x+y, +y, -x+y, -x, -x-y, -y and +x-y, counter-clockwise.
        let directions = [
            Vec2::X,
            Vec2::ONE,
            Vec2::Y,
            Vec2::new(-1.0, 1.0),
            Vec2::NEG_X,
            Vec2::NEG_ONE,
            Vec2::NEG_Y,
            Vec2::new(1.0, -1.0),
        ];
        let mut extremes = [first; 8];
        for &p in &points {
            for (e, d) in extremes.iter_mut().zip(directions) {
                if p.dot(d) > e.dot(d) {
                    *e = p;
                }
            }
        }
        let inside = |p: Vec2| (0..8).all(|i| turn(extremes[i], extremes[(i + 1) % 8], p) > 0.0);
        points.retain(|&p| !inside(p));
    }
    points.sort_unstable_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    points.dedup();
    let mut corners = half_hull(points.iter().copied());
    corners.extend(half_hull(points.iter().rev().copied()));
    corners
}

/// One half of the monotone chain over `points` in sorted order: every point but those where
/// the chain would turn clockwise.
fn half_hull(points: impl Iterator<Item = Vec2>) -> Vec<Vec2> {
    let mut chain: Vec<Vec2> = Vec::new();
    for p in points {
        while let [.., a, b] = chain[..] {
            if turn(a, b, p) >= 0.0 {
                break;
            }
            chain.pop();
        }
        chain.push(p);
    }
    chain
}

/// Above 0 where `o`, `a`, `b` turn counter-clockwise, below where clockwise.
fn turn(o: Vec2, a: Vec2, b: Vec2) -> f32 {
    (a - o).perp_dot(b - o)
}

/// `points`, or the corners of the box from -1 to 1 without any.
fn or_unit_box(points: &[Vec3]) -> &[Vec3] {
    const UNIT: [Vec3; 2] = [Vec3::splat(-1.0), Vec3::splat(1.0)];
    if points.is_empty() {
        &UNIT
    } else {
        points
    }
}

/// Forward, right and up of a camera at `yaw`, `pitch` (degrees), as [`Shot::look_at`] turns
/// it.
fn basis(yaw: f32, pitch: f32) -> (Vec3, Vec3, Vec3) {
    let forward = forward(yaw, pitch);
    let right = forward.cross(up_hint(pitch)).normalize();
    (forward, right, right.cross(forward))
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

    /// Points of an L-shaped cloud, deterministic.
    fn cloud() -> Vec<Vec3> {
        (0..400)
            .map(|i| {
                let t = i as f32 * 0.618_034;
                let (u, v) = (t.fract(), (t * 7.3).fract());
                if i % 2 == 0 {
                    Vec3::new(3.0 * u - 1.0, 0.2 * v, 0.5 * v)
                } else {
                    Vec3::new(-1.0 + 0.3 * v, 2.5 * u, 0.4 * u - 0.2)
                }
            })
            .collect()
    }

    /// Normalised device coordinates of `p` seen by `shot` at `aspect`.
    fn ndc(shot: &Shot, aspect: f32, p: Vec3) -> Vec3 {
        shot.view_projection(aspect).project_point3(p)
    }

    #[test]
    fn framing_keeps_every_point_inside_and_fills_one_axis_centred() {
        let points = cloud();
        for (yaw, pitch, aspect) in [(30.0, 15.0, 1.5), (-120.0, 40.0, 0.6), (0.0, 90.0, 1.0)] {
            let framing = Framing {
                yaw,
                pitch,
                ..Framing::default()
            };
            let shot = framing.camera(&points, aspect).shot();
            let (mut lo, mut hi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
            for &p in &points {
                let q = ndc(&shot, aspect, p);
                assert!(q.z > 0.0 && q.z < 1.0, "{p} is clipped: {q}");
                lo = lo.min(q.truncate());
                hi = hi.max(q.truncate());
            }
            assert!(lo.min_element() >= -FILL - 1e-3 && hi.max_element() <= FILL + 1e-3);
            // One axis reaches the margin on both sides; the other is centred.
            let filled = [(lo.x, hi.x), (lo.y, hi.y)]
                .iter()
                .filter(|(l, h)| *l < -FILL + 1e-3 && *h > FILL - 1e-3)
                .count();
            assert!(filled >= 1, "{yaw} {pitch}: {lo} to {hi}");
            assert!(
                (lo + hi).abs().max_element() < 1e-3,
                "{yaw} {pitch}: {lo} to {hi}"
            );
        }
    }

    #[test]
    fn the_centre_from_the_hull_is_the_centre_from_every_point() {
        // The bisection over every point, as `centre` ran before it looked at the hull alone.
        let every_point = |points: &[(f32, f32)]| {
            let points: Vec<Vec2> = points
                .iter()
                .map(|&(a, d)| Vec2::new(a, d.max(1e-6)))
                .collect();
            bisect_centre(&points)
        };
        let cloud = cloud();
        for (axis, depth) in [(0, 2), (1, 2), (2, 0), (1, 0)] {
            for back in [-1.0, -4.0, -40.0] {
                let points: Vec<(f32, f32)> =
                    cloud.iter().map(|p| (p[axis], p[depth] - back)).collect();
                let (want, got) = (every_point(&points), centre(points.iter().copied()));
                assert_eq!(want, got, "axis {axis}, depth {depth}, back {back}");
            }
        }
        // A square's corners only, points on one line, one point.
        let square = [(0.0, 1.0), (2.0, 1.0), (2.0, 3.0), (0.0, 3.0), (1.0, 2.0)];
        assert_eq!(centre(square.into_iter()), every_point(&square));
        let line: Vec<(f32, f32)> = (0..9).map(|i| (i as f32, 1.0 + 0.5 * i as f32)).collect();
        assert_eq!(centre(line.iter().copied()), every_point(&line));
        assert_eq!(centre([(3.0, 2.0)].into_iter()), 3.0);
    }

    #[test]
    fn hull_corners_hold_the_hull_and_leave_out_the_inside() {
        let points: Vec<Vec2> = cloud().iter().map(|p| Vec2::new(p.x, p.y)).collect();
        let corners = hull_corners(points.clone());
        assert!(
            corners.len() < points.len() / 4,
            "{} corners",
            corners.len()
        );
        // Every point is on the inner side of every edge of the chain, or on it.
        for pair in corners.windows(2) {
            for &p in &points {
                assert!(turn(pair[0], pair[1], p) >= -1e-5, "{p} outside {pair:?}");
            }
        }
    }

    #[test]
    fn a_turntable_keeps_every_point_inside_from_every_yaw() {
        let points = cloud();
        let yaws: Vec<f32> = (0..12).map(|i| 30.0 * i as f32).collect();
        let camera = Framing::default().turntable(&points, 1.2, &yaws);
        for &yaw in &yaws {
            let shot = Camera { yaw, ..camera }.shot();
            for &p in &points {
                let q = ndc(&shot, 1.2, p);
                assert!(
                    q.x.abs() <= FILL + 1e-3 && q.y.abs() <= FILL + 1e-3,
                    "{yaw}: {q}"
                );
            }
        }
    }

    #[test]
    fn opencv_projection_lands_where_vulkan_draws() {
        let (w, h) = (320u32, 200u32);
        let aspect = w as f32 / h as f32;
        let perspective = Shot::look_at(Vec3::new(1.0, 2.0, 5.0), Vec3::ZERO, Vec3::Y, 35.0);
        let orthographic = Shot::placed(
            Mat4::from_scale_rotation_translation(
                Vec3::splat(3.0),
                glam::Quat::from_rotation_y(0.3),
                Vec3::new(0.5, 1.0, 4.0),
            ),
            Projection::Orthographic {
                xmag: 9.0,
                ymag: 2.0,
                znear: 0.1,
                zfar: 50.0,
            },
        );
        for shot in [perspective, orthographic] {
            for p in cloud() {
                let q = ndc(&shot, aspect, p);
                let want = Vec2::new((q.x + 1.0) * 0.5 * w as f32, (q.y + 1.0) * 0.5 * h as f32);
                let (pixel, depth) = shot.project(p, (w, h));
                assert!((pixel - want).length() < 1e-2, "{pixel} against {want}");
                assert!(depth > 0.0);
            }
        }
    }
}
