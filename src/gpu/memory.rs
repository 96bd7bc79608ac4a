//! Buffers with named allocations, freed by their owner.

use super::{Check, Context, GpuError};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// A buffer and its memory; `raw` is the Vulkan handle.
pub struct Buffer {
    ctx: Arc<Context>,
    pub raw: vk::Buffer,
    pub size: u64,
    allocation: Option<Allocation>,
    name: String,
}

impl Buffer {
    /// A buffer of `size` bytes (at least 1) named `name` in the allocator's reports.
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Self, GpuError> {
        let size = size.max(1);
        let device = &ctx.device;
        let info = vk::BufferCreateInfo::default()
            .size(size)
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: `info` asks for at least one byte (`size.max(1)`, vkCreateBuffer forbids 0),
        // used by one queue family, on a live device.
        let raw = unsafe { device.create_buffer(&info, None) }
            .check(format!("creating buffer {name}"))?;
        // SAFETY: `raw` is a buffer of this device.
        let requirements = unsafe { device.get_buffer_memory_requirements(raw) };
        let allocation = ctx.allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: `raw` was never used by any command.
                unsafe { device.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        // SAFETY: the buffer has no memory bound yet, and the allocation was made for its
        // requirements (size, alignment and memory type).
        let bound =
            unsafe { device.bind_buffer_memory(raw, allocation.memory(), allocation.offset()) };
        if let Err(e) = bound.check(format!("binding memory to {name}")) {
            ctx.free(allocation);
            // SAFETY: `raw` was never used by any command.
            unsafe { device.destroy_buffer(raw, None) };
            return Err(e);
        }
        Ok(Self {
            ctx: ctx.clone(),
            raw,
            size,
            allocation: Some(allocation),
            name: name.into(),
        })
    }

    /// A host-visible buffer holding `data`.
    pub fn with_data<T: bytemuck::Pod>(
        ctx: &Arc<Context>,
        name: &str,
        usage: vk::BufferUsageFlags,
        data: &[T],
    ) -> Result<Self, GpuError> {
        let mut buffer = Self::new(
            ctx,
            name,
            std::mem::size_of_val(data) as u64,
            usage,
            MemoryLocation::CpuToGpu,
        )?;
        buffer.write(data)?;
        Ok(buffer)
    }

    fn mapped(&mut self) -> Result<&mut [u8], GpuError> {
        let name = &self.name;
        self.allocation
            .as_mut()
            .and_then(Allocation::mapped_slice_mut)
            .ok_or_else(|| GpuError::Vulkan {
                what: format!("mapping {name} (not host-visible)"),
                result: vk::Result::ERROR_MEMORY_MAP_FAILED,
            })
    }

    /// Copies `data` to the start of a host-visible buffer.
    pub fn write<T: bytemuck::Pod>(&mut self, data: &[T]) -> Result<(), GpuError> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        self.mapped()?[..bytes.len()].copy_from_slice(bytes);
        Ok(())
    }

    /// Reads `count` elements from the start of a host-visible buffer.
    pub fn read<T: bytemuck::Pod>(&mut self, count: usize) -> Result<Vec<T>, GpuError> {
        let bytes = &self.mapped()?[..count * std::mem::size_of::<T>()];
        Ok(bytes
            .chunks_exact(std::mem::size_of::<T>())
            .map(bytemuck::pod_read_unaligned)
            .collect())
    }

    pub fn name(&self) -> &str {
        &self.name
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // SAFETY: the GPU is done with the buffer (the lifetime rule in `gpu`'s module comment).
        unsafe { self.ctx.device.destroy_buffer(self.raw, None) };
        if let Some(allocation) = self.allocation.take() {
            self.ctx.free(allocation);
        }
    }
}

impl Buffer {
    /// A device-local buffer filled with `data` through a staging copy.
    pub fn upload<T: bytemuck::Pod>(
        ctx: &Arc<Context>,
        name: &str,
        usage: vk::BufferUsageFlags,
        data: &[T],
    ) -> Result<Self, GpuError> {
        let size = std::mem::size_of_val(data) as u64;
        let staging = Self::with_data(
            ctx,
            &format!("{name} (staging)"),
            vk::BufferUsageFlags::TRANSFER_SRC,
            data,
        )?;
        let buffer = Self::new(
            ctx,
            name,
            size,
            usage | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        super::submit_once(ctx, |cmd| {
            let region = [vk::BufferCopy::default().size(size.max(1))];
            // SAFETY: `cmd` is recording outside a pass (inside `submit_once`); both buffers hold
            // at least `size.max(1)` bytes, with TRANSFER_SRC and TRANSFER_DST usage.
            unsafe {
                ctx.device
                    .cmd_copy_buffer(cmd, staging.raw, buffer.raw, &region)
            };
        })?;
        Ok(buffer)
    }
}

/// A view of a whole buffer as texels of one format, for texel-buffer descriptors.
pub struct TexelView {
    ctx: Arc<Context>,
    pub raw: vk::BufferView,
}

impl TexelView {
    pub fn new(ctx: &Arc<Context>, buffer: &Buffer, format: vk::Format) -> Result<Self, GpuError> {
        // SAFETY: callers make `buffer` with a texel-buffer usage and check that it holds no
        // more texels of `format` than maxTexelBufferElements, as vkCreateBufferView requires.
        let raw = unsafe {
            ctx.device.create_buffer_view(
                &vk::BufferViewCreateInfo::default()
                    .buffer(buffer.raw)
                    .format(format)
                    .range(vk::WHOLE_SIZE),
                None,
            )
        }
        .check(format!("creating a texel view of {}", buffer.name))?;
        Ok(Self {
            ctx: ctx.clone(),
            raw,
        })
    }
}

impl Drop for TexelView {
    fn drop(&mut self) {
        // SAFETY: the GPU is done with the view (the lifetime rule in `gpu`'s module comment).
        unsafe { self.ctx.device.destroy_buffer_view(self.raw, None) };
    }
}
