//! Annotations of a capture, for machine-learning pipelines: for every frame, the camera in
//! OpenCV's convention and, for every model, the image box of its skinned vertices and every
//! joint's world position, pixel and depth.
//!
//! The convention: camera space looks down +Z with +X right and +Y down in the image; pixel
//! (0, 0) is the top-left corner of the top-left pixel, so a perspective camera sees world point
//! `w` at `K · (R · w + t)` divided by its depth, with `K` from `fx, fy, cx, cy` and `[R | t]`
//! the column-major `world_to_camera`. An orthographic camera leaves out the division
//! (`u = fx · x + cx`). Owns the records and their JSON shape; computes from a posed model and
//! a [`Shot`] and draws nothing.

use crate::anim::Pose;
use crate::model::{Model, Projection};
use crate::render::{posed_vertices, Shot};
use glam::Mat4;
use serde::Serialize;

/// Every frame of a capture, as `--annotations` writes it.
#[derive(Clone, Debug, Serialize)]
pub struct Annotations {
    pub image: ImageSize,
    pub frames: Vec<FrameRecord>,
}

/// The frames' size in pixels.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ImageSize {
    pub width: u32,
    pub height: u32,
}

/// One frame: which, when, seen how, and what is in it.
#[derive(Clone, Debug, Serialize)]
pub struct FrameRecord {
    /// The frame's index, as in its file name.
    pub index: usize,
    /// The capture's clock at this frame, in seconds (each model's clip time is in its record).
    pub time: f32,
    pub camera: CameraRecord,
    /// In the order the models were given.
    pub models: Vec<ModelRecord>,
}

/// A camera in OpenCV's convention (see the module's top comment).
#[derive(Clone, Debug, Serialize)]
pub struct CameraRecord {
    /// `"perspective"` or `"orthographic"`.
    pub projection: &'static str,
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    /// World to camera space, a rigid 4×4 matrix, column-major.
    pub world_to_camera: [f32; 16],
    /// Depths of the near and far planes; `far` is `null` for an infinitely far one.
    pub near: f32,
    pub far: Option<f32>,
}

/// One model in one frame.
#[derive(Clone, Debug, Serialize)]
pub struct ModelRecord {
    /// The model's file as the user typed it.
    pub model: String,
    /// The clip it plays, by name (else its index), and the time of it shown.
    pub clip: Option<String>,
    pub clip_time: f32,
    /// `[u0, v0, u1, v1]`: the pixel box of its skinned vertices in front of the camera (it may
    /// reach past the image's edges); `null` when none is in front.
    pub bbox: Option<[f32; 4]>,
    /// Every joint of its skins, by node index in the file.
    pub joints: Vec<JointRecord>,
}

/// One joint of one model in one frame.
#[derive(Clone, Debug, Serialize)]
pub struct JointRecord {
    /// Its node's index in the file (as `marrow pose` reports it).
    pub node: u32,
    pub name: Option<String>,
    /// The joint's origin in world space.
    pub world: [f32; 3],
    /// Where that origin lands on the image.
    pub pixel: [f32; 2],
    /// Its depth along the camera's +Z (negative behind the camera).
    pub depth: f32,
    /// In front of the camera and inside the image (hidden behind a surface or not).
    pub in_image: bool,
}

/// `shot`'s record for an image of `size`.
pub fn camera_record(shot: &Shot, size: (u32, u32)) -> CameraRecord {
    let [fx, fy, cx, cy] = shot.intrinsics(size);
    let (projection, near, far) = match shot.projection {
        Projection::Perspective { znear, zfar, .. } => ("perspective", znear, zfar),
        Projection::Orthographic { znear, zfar, .. } => ("orthographic", znear, Some(zfar)),
    };
    CameraRecord {
        projection,
        fx,
        fy,
        cx,
        cy,
        world_to_camera: shot.opencv_world_to_camera().to_cols_array(),
        near,
        far,
    }
}

/// The record of `model`, posed as `pose` and placed by `model_to_world`, seen by `shot` on an
/// image of `size`; `name`, `clip` and `clip_time` are recorded as given.
pub fn model_record(
    name: &str,
    model: &Model,
    pose: &Pose,
    model_to_world: Mat4,
    (clip, clip_time): (Option<String>, f32),
    shot: &Shot,
    size: (u32, u32),
) -> ModelRecord {
    let (width, height) = (size.0 as f32, size.1 as f32);
    let mut joints: Vec<u32> = model.skins.iter().flat_map(|s| s.joints.clone()).collect();
    joints.sort_by_key(|&j| model.nodes[j as usize].source);
    joints.dedup();
    let joints = joints
        .into_iter()
        .map(|j| {
            let node = &model.nodes[j as usize];
            let world =
                model_to_world.transform_point3(pose.worlds()[j as usize].translation.into());
            let (pixel, depth) = shot.project(world, size);
            JointRecord {
                node: node.source,
                name: node.name.clone(),
                world: world.to_array(),
                pixel: pixel.to_array(),
                depth,
                in_image: depth > 0.0
                    && (0.0..width).contains(&pixel.x)
                    && (0.0..height).contains(&pixel.y),
            }
        })
        .collect();
    let mut bbox: Option<[f32; 4]> = None;
    for p in posed_vertices(model, pose) {
        let (pixel, depth) = shot.project(model_to_world.transform_point3(p), size);
        if depth <= 0.0 || !pixel.is_finite() {
            continue;
        }
        let b = bbox.get_or_insert([pixel.x, pixel.y, pixel.x, pixel.y]);
        *b = [
            b[0].min(pixel.x),
            b[1].min(pixel.y),
            b[2].max(pixel.x),
            b[3].max(pixel.y),
        ];
    }
    ModelRecord {
        model: name.to_string(),
        clip,
        clip_time,
        bbox,
        joints,
    }
}
