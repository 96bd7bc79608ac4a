//! Draws and evaluates scene data with [`crate::gpu`]: the pass helpers, the mesh pass with
//! its materials, packed geometry, morph targets and skinning paths (vertex shader or
//! compute), baked animation, the layouts the shaders read, crowds, overlays, the viewer's panel (egui's output,
//! drawn by egui-ash-renderer), offscreen and window targets (and turning transparent
//! readbacks into straight alpha), and
//! the GPU skinning readbacks and their distance from the CPU reference (which the tests check
//! and `bench` reports).
//!
//! Owns the mapping from model data to GPU buffers and shaders; its GPU objects follow the
//! lifetime rule written in [`crate::gpu`]. Parses no files, opens no windows (it draws into
//! one it is handed), and leaves animation to [`crate::anim`].

#![deny(clippy::undocumented_unsafe_blocks)]

mod baked;
mod camera;
mod compute_skinning;
mod crowd;
mod cull;
mod geometry;
mod layout;
mod material;
mod morph;
mod offscreen;
mod overlay;
mod palette;
mod palette_mix;
mod panel;
mod pass;
mod scene;
mod skeleton;
mod skin_readback;
mod stage;
mod straight_alpha;
mod text;
mod window;

pub use baked::{bake_bytes, Bake};
pub use camera::{animated_points, bounds, posed_vertices, Camera, Framing, Shot};
pub use crowd::{ClipTime, Crowd, StageTimes};
pub use cull::outside_view;
pub use geometry::first_vertices;
pub use offscreen::{default_samples, sample_counts, sample_list, Offscreen, OFFSCREEN_FORMAT};
pub use palette::{rows_per_joint, JointForm, PaletteLayout, PaletteRing, PaletteWriter};
pub use panel::{DrawnImage, PanelDraw, PanelRenderer};
pub use pass::{begin_pass, end_pass, ColorTarget, DEPTH_FORMAT};
pub use scene::{Animation, FrameView, HeatMap, SceneRenderer, SkinSetup, Skinning};
pub use skeleton::SkeletonOverlay;
pub use skin_readback::{gpu_pose, reference_distances, SkinReadback};
pub use stage::{Actor, Overlays, Stage};
pub use straight_alpha::premultiplied_to_straight;
pub use text::TextOverlay;
pub use window::{Acquire, Surface, WindowFrame, WindowTarget};

use crate::model::Model;

/// Frames recorded ahead of the GPU by the window target, captures and the profiler: two, so
/// the GPU draws one while the CPU poses and records the next.
pub const FRAMES_IN_FLIGHT: usize = 2;

/// Vertices the default scene draws: those of every mesh of every drawn node.
pub fn drawn_vertices(model: &Model) -> u64 {
    model
        .nodes
        .iter()
        .zip(model.drawn_nodes())
        .filter(|(_, drawn)| *drawn)
        .filter_map(|(n, _)| n.mesh)
        .flat_map(|m| &model.meshes[m as usize].primitives)
        .map(|p| p.vertex_count() as u64)
        .sum()
}
