//! marrow: skinned glTF and COLLADA animation, sampled on the CPU and skinned on the GPU.
//!
//! The flow runs one way: [`import`] parses and validates files into [`model`] data, [`anim`]
//! turns that data into joint matrices each frame, [`evaluate`] states a whole pose as plain
//! data (the oracle the tests check against; [`diff`] compares two files' poses with it, and
//! [`bake_error`] measures baked playback against it), [`gpu`] wraps Vulkan and [`render`] draws and
//! skins scene data with it. [`capture`] and [`profile`] run headless frame loops on top of
//! [`render`] (frames to a sink, timings per frame), [`annotate`] records what each captured
//! frame shows; [`batch`] lists the jobs of a batch of captures; [`encode`] turns frames into
//! PNG, GIF and video files, which [`output`] writes whole.
//! [`cli`] only parses arguments, calls the library and prints. No module reaches back up the
//! chain.

pub mod anim;
pub mod annotate;
pub mod bake_error;
pub mod batch;
pub mod capture;
pub mod cli;
pub mod diff;
pub mod encode;
pub mod evaluate;
pub mod gpu;
pub mod import;
pub mod model;
pub mod output;
pub mod profile;
pub mod render;
pub mod shaders;
