//! The Vulkan layer, on ash: instance and device (with validation when asked), memory through
//! gpu-allocator with named allocations, RAII buffers, compute pipelines from the build's
//! SPIR-V, and one-shot command submission.
//!
//! Owns every Vulkan handle and its lifetime: each object has one owner whose `Drop` destroys
//! it, and the [`Context`] (shared as `Arc`) outlives them all. Knows nothing of animation,
//! models or files.

mod commands;
mod compute;
mod context;
mod image;
mod memory;
mod pipeline;
mod swapchain;
mod timer;

pub use commands::{submit_once, FrameCommands};
pub use compute::{Binding, ComputePipeline, DescriptorPool};
pub use context::{list_devices, Context, ContextOptions, DeviceInfo};
pub use image::{transition, Image, Sampler};
pub use memory::{Buffer, TexelView};
pub use pipeline::{GraphicsPipeline, GraphicsPipelineDesc, VertexAttribute};
pub use swapchain::{Acquired, PresentMode, Swapchain};
pub use timer::GpuTimer;

use ash::vk;

/// What went wrong on the GPU side, naming the object or step concerned.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no Vulkan loader ({0}); install libvulkan1, and mesa-vulkan-drivers for a CPU device"
    )]
    Loader(String),
    #[error("no Vulkan 1.3 device with a graphics and compute queue; install mesa-vulkan-drivers for lavapipe, a CPU device")]
    NoDevice,
    #[error("--device {index}: there are {count} Vulkan devices (see 'marrow devices')")]
    NoSuchDevice { index: usize, count: usize },
    #[error("device {index} ({name}) cannot be used: {why}")]
    Unsuitable {
        index: usize,
        name: String,
        why: String,
    },
    #[error("validation was asked for, but VK_LAYER_KHRONOS_validation is not installed (apt-get install vulkan-validationlayers)")]
    NoValidationLayer,
    #[error("{what}: {result}")]
    Vulkan { what: String, result: vk::Result },
    #[error("allocating {name}: {source}")]
    Allocation {
        name: String,
        source: gpu_allocator::AllocationError,
    },
    #[error("the GPU reported {0} validation errors")]
    Validation(usize),
    #[error(
        "allocating {name} ({size} bytes): the device memory budget of {budget} bytes is used up"
    )]
    OutOfMemory {
        name: String,
        size: u64,
        budget: u64,
    },
    #[error("{0}: the GPU device was lost (a driver reset or a hang); nothing more can be drawn")]
    DeviceLost(String),
    /// A request beyond what the device or marrow supports.
    #[error("{0}")]
    Unsupported(String),
    #[error("GPU memory still allocated at exit: {0}")]
    Leak(String),
}

/// Attaches what was being done to a raw Vulkan result.
pub trait Check<T> {
    fn check(self, what: impl Into<String>) -> Result<T, GpuError>;
}

impl<T> Check<T> for Result<T, vk::Result> {
    fn check(self, what: impl Into<String>) -> Result<T, GpuError> {
        self.map_err(|result| match result {
            vk::Result::ERROR_DEVICE_LOST => GpuError::DeviceLost(what.into()),
            result => GpuError::Vulkan {
                what: what.into(),
                result,
            },
        })
    }
}
