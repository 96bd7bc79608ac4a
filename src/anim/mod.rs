//! The skeleton module: pure math on glam that turns immutable animation data into joint matrices.
//!
//! Owns clips and their sampling (node transforms and morph-target weights), node hierarchies,
//! joint palettes, bounds placed by a pose (and over a whole clip), playback clocks (with the
//! cross-fade between clips), baked playback's sample times and interpolation, and the CPU
//! reference morphing and skinning (linear blending and dual quaternions). Must not touch Vulkan, file
//! formats or I/O, and must not allocate inside the per-frame calls: callers own every buffer
//! (see [`Pose`]) and reuse it frame after frame.
//!
//! Per frame, one character runs three stages over slices:
//! [`sample`] (clip → local TRS), [`local_to_world`] (one forward pass over parent-before-child
//! nodes) and [`palette`] (`world(joint) × inverse bind`).
#![warn(missing_docs)]

mod bake;
mod blend;
mod bounds;
mod clip;
mod crossfade;
mod dual_quat;
mod hierarchy;
mod morph;
mod palette;
mod playback;
mod pose;
mod sample;
mod simd;
mod skeleton;
mod skin_cpu;
mod slerp;
mod transform;

pub use bake::{lerp_rows, skin_directions, BakeTimes, Between};
pub use blend::blend;
pub use bounds::{clip_bounds, clip_sample_times, posed_bounds, Aabb, NodeBox, CLIP_SAMPLE_STEP};
pub use clip::{
    Channel, Clip, ClipError, Interpolation, Property, Timeline, TimelineError, Track, TrackError,
};
pub use crossfade::{CrossFadeClock, FadeSample};
pub use dual_quat::{
    dual_quat_palette, palettes_may_scale, skin_vertices_dual_quat, JointDualQuat,
};
pub use hierarchy::{local_to_world, NO_PARENT};
pub use morph::morph_vertices;
pub use palette::palette;
pub use playback::{LoopMode, Playback};
pub use pose::{Pose, WeightOverride};
pub use sample::{sample, sample_weights, ClipCursor};
pub use simd::kernel_isa;
pub use skeleton::{Skeleton, Skin};
pub use skin_cpu::{skin_vertices, Influences, SkinningMethod};
pub use slerp::{slerp, slerp4};
pub use transform::Transform;
