//! Draws and evaluates scene data with [`crate::gpu`]: today the GPU skinning readback that
//! tests check against the CPU reference; meshes, overlays and materials join it here.
//!
//! Owns the mapping from model data to GPU buffers and shaders. Parses no files, opens no
//! windows, and leaves animation to [`crate::anim`].

mod skin_readback;

pub use skin_readback::{Placement, SkinReadback};
