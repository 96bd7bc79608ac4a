//! The Vulkan layer, on ash: instance and device (with validation when asked), memory through
//! gpu-allocator with named allocations, RAII buffers, images and pipelines from the build's
//! SPIR-V, values kept per frame in flight, barriers, one-shot and per-frame command
//! submission, swapchains and timestamps. Knows nothing of animation, models or files.
//!
//! # GPU lifetimes
//!
//! Who owns each Vulkan object and when it may be destroyed is written here once; `gpu` and
//! `render` follow it, and nothing relies on the order of struct fields.
//!
//! - **One owner.** Every Vulkan object belongs to the one value that created it, whose `Drop`
//!   destroys it: [`Buffer`], [`TexelView`], [`Image`] (with its view), [`Sampler`],
//!   [`DescriptorPool`] (with the sets allocated from it), [`ComputePipeline`] and
//!   [`GraphicsPipeline`] (with their layouts), [`FrameCommands`] (with its command buffers and
//!   fences), [`CommandPool`], [`Swapchain`] (with its views and semaphores), [`GpuTimer`]. Raw handles handed out
//!   (`raw`, `view`, descriptor sets) are borrowed: they are not used once their owner is gone.
//! - **The context outlives everything.** Every owner holds an `Arc<Context>`, so the device,
//!   its allocator and the instance go last, when the last owner is dropped (a clone of the
//!   allocator handed out by [`Context::shared_allocator`] is dropped by its holder before the
//!   context it also holds); `Context`'s `Drop`
//!   waits for the device to be idle, frees the allocator's memory, then destroys the device,
//!   the surface, the debug messenger and the instance, children before their parent.
//! - **Nothing is destroyed while the GPU may still use it.** Work recorded through
//!   [`submit_once`] has finished when it returns, so what only it used may go at once. A frame
//!   in flight uses its own slot of each [`PerFrame`] value: frame `f`'s slot is rewritten only
//!   after waiting for frame `f`'s fence ([`FrameCommands::wait`]), and `FrameCommands` waits
//!   for every frame it submitted when it is dropped. An owner of what frames read, whose frames
//!   someone else submits ([`GpuTimer`], `render`'s `SceneRenderer`, overlays and panel renderer), waits for the device to be
//!   idle ([`Context::wait_idle`]) in its own `Drop`, before its fields go; so its caller may
//!   drop it before or after the frames' `FrameCommands`.
//! - **Otherwise the order of destruction is free.** Vulkan lets an object be destroyed while
//!   others that refer to it (a view of a buffer, a descriptor set naming a view) still exist,
//!   as long as those are not used again except to be destroyed (the specification's "Object
//!   Lifetime"). Only parents and children are ordered, as above.
//!
//! Functions that record commands (`memory_barrier`, [`ComputePipeline::record`], `render`'s
//! passes and draws) take a `vk::CommandBuffer` that their caller began
//! ([`FrameCommands::begin`], or inside [`submit_once`]) and has not yet ended; their `unsafe`
//! blocks rely on that contract, and each says in a `// SAFETY:` line what else it relies on.

#![deny(clippy::undocumented_unsafe_blocks)]

mod barrier;
mod commands;
mod compute;
mod context;
mod image;
mod memory;
mod per_frame;
mod pipeline;
mod swapchain;
mod timer;

pub use barrier::{
    image_barriers, memory_barrier, transition, transition_range, LayoutAccess, StageAccess,
};
pub use commands::{submit_once, CommandPool, FrameCommands};
pub use compute::{Binding, ComputePipeline, DescriptorPool};
pub use context::{list_devices, Context, ContextOptions, DeviceInfo, NativeWindow};
pub use image::{Image, Sampler};
pub use memory::{Buffer, TexelView};
pub use per_frame::PerFrame;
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
