//! Draws and evaluates scene data with [`crate::gpu`]: the mesh pass with its materials and
//! skinning paths, crowds, overlays, offscreen and window targets, and the GPU skinning
//! readbacks that tests check against the CPU reference.
//!
//! Owns the mapping from model data to GPU buffers and shaders. Parses no files, opens no
//! windows (it draws into one it is handed), and leaves animation to [`crate::anim`].

mod camera;
mod crowd;
mod material;
mod offscreen;
mod overlay;
mod palette;
mod scene;
mod skeleton;
mod skin_readback;
mod stage;
mod text;
mod window;

pub use camera::{animated_bounds, Camera};
pub use crowd::{ClipTime, Crowd, StageTimes};
pub use offscreen::{Offscreen, OFFSCREEN_FORMAT};
pub use palette::{PaletteLayout, PaletteRing};
pub use scene::{
    begin_pass, end_pass, ColorTarget, FrameView, SceneRenderer, Skinning, DEPTH_FORMAT,
};
pub use skeleton::SkeletonOverlay;
pub use skin_readback::{gpu_pose, SkinReadback};
pub use stage::{Actor, Overlays, Stage};
pub use text::TextOverlay;
pub use window::{Acquire, Surface, WindowFrame, WindowTarget};

use crate::model::Model;

/// Vertices the default scene draws: those of every mesh of every drawn node.
pub fn drawn_vertices(model: &Model) -> u64 {
    model
        .nodes
        .iter()
        .zip(drawn_nodes(model))
        .filter(|(_, drawn)| *drawn)
        .filter_map(|(n, _)| n.mesh)
        .flat_map(|m| &model.meshes[m as usize].primitives)
        .map(|p| p.vertex_count() as u64)
        .sum()
}

/// Nodes the default scene draws: its roots and everything below them.
pub fn drawn_nodes(model: &Model) -> Vec<bool> {
    let mut drawn = vec![false; model.nodes.len()];
    for &r in &model.scene_roots {
        drawn[r as usize] = true;
    }
    // Parents come first, so one forward pass reaches every descendant.
    for i in 0..model.nodes.len() {
        let p = model.skeleton.parents[i];
        if p != crate::anim::NO_PARENT && drawn[p as usize] {
            drawn[i] = true;
        }
    }
    drawn
}
