//! marrow: skinned glTF animation, sampled on the CPU and skinned on the GPU.
//!
//! The flow runs one way: [`import`] parses and validates files into [`model`] data, [`anim`]
//! turns that data into joint matrices each frame. No module reaches back up the chain.

pub mod anim;
pub mod cli;
pub mod gpu;
pub mod import;
pub mod model;
pub mod render;
pub mod shaders;
