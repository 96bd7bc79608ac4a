//! Images and their views: render targets, and sampled textures with mipmaps and samplers.

use super::{Check, Context, GpuError};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

pub struct Image {
    ctx: Arc<Context>,
    pub raw: vk::Image,
    pub view: vk::ImageView,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    pub levels: u32,
    allocation: Option<Allocation>,
}

impl Image {
    /// A device-local 2D image with one mip level and a view of it.
    pub fn new_2d(
        ctx: &Arc<Context>,
        name: &str,
        extent: vk::Extent2D,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        aspect: vk::ImageAspectFlags,
    ) -> Result<Self, GpuError> {
        Self::with_levels(ctx, name, extent, format, usage, aspect, 1)
    }

    fn with_levels(
        ctx: &Arc<Context>,
        name: &str,
        extent: vk::Extent2D,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        aspect: vk::ImageAspectFlags,
        levels: u32,
    ) -> Result<Self, GpuError> {
        let device = &ctx.device;
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(format)
            .extent(vk::Extent3D {
                width: extent.width,
                height: extent.height,
                depth: 1,
            })
            .mip_levels(levels)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(usage)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: `info` is a complete 2D image description (one layer, `levels` levels, one
        // sample, starting UNDEFINED as vkCreateImage requires) on a live device.
        let raw =
            unsafe { device.create_image(&info, None) }.check(format!("creating image {name}"))?;
        // SAFETY: `raw` is an image of this device.
        let requirements = unsafe { device.get_image_memory_requirements(raw) };
        let allocation = match ctx.allocate(&AllocationCreateDesc {
            name,
            requirements,
            location: MemoryLocation::GpuOnly,
            linear: false,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        }) {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: `raw` was never used by any command.
                unsafe { device.destroy_image(raw, None) };
                return Err(e);
            }
        };
        let mut image = Self {
            ctx: ctx.clone(),
            raw,
            view: vk::ImageView::null(),
            format,
            extent,
            levels,
            allocation: Some(allocation),
        };
        let a = image.allocation.as_ref().expect("just set");
        // SAFETY: the image has no memory bound yet, and the allocation was made for its
        // requirements (size, alignment and memory type).
        unsafe { device.bind_image_memory(raw, a.memory(), a.offset()) }
            .check(format!("binding memory to {name}"))?;
        let view = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(format)
            .subresource_range(Self::range(aspect).level_count(levels));
        // SAFETY: the image has memory bound, as a view requires, and the range covers exactly
        // its levels and its one layer.
        image.view = unsafe { device.create_image_view(&view, None) }
            .check(format!("creating the view of {name}"))?;
        Ok(image)
    }

    pub fn range(aspect: vk::ImageAspectFlags) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange::default()
            .aspect_mask(aspect)
            .level_count(1)
            .layer_count(1)
    }
}

impl Image {
    /// A sampled RGBA8 texture of `rgba` (`extent.width × extent.height × 4` bytes), sRGB-encoded
    /// colour or linear data, with a full mip chain made on the device by linear blits (one
    /// level where the format cannot be blitted linearly), left in the shader-read layout.
    pub fn texture(
        ctx: &Arc<Context>,
        name: &str,
        extent: vk::Extent2D,
        rgba: &[u8],
        srgb: bool,
    ) -> Result<Self, GpuError> {
        use vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};
        let format = if srgb {
            vk::Format::R8G8B8A8_SRGB
        } else {
            vk::Format::R8G8B8A8_UNORM
        };
        assert_eq!(
            rgba.len() as u64,
            extent.width as u64 * extent.height as u64 * 4
        );
        // SAFETY: `ctx.physical` was enumerated from `ctx.instance`.
        let features = unsafe {
            ctx.instance
                .get_physical_device_format_properties(ctx.physical, format)
        }
        .optimal_tiling_features;
        let blits = features.contains(
            vk::FormatFeatureFlags::BLIT_SRC
                | vk::FormatFeatureFlags::BLIT_DST
                | vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR,
        );
        let levels = if blits {
            32 - extent.width.max(extent.height).max(1).leading_zeros()
        } else {
            1
        };
        let image = Self::with_levels(
            ctx,
            name,
            extent,
            format,
            vk::ImageUsageFlags::SAMPLED
                | vk::ImageUsageFlags::TRANSFER_DST
                | vk::ImageUsageFlags::TRANSFER_SRC,
            vk::ImageAspectFlags::COLOR,
            levels,
        )?;
        let staging = super::Buffer::with_data(
            ctx,
            &format!("{name} (staging)"),
            vk::BufferUsageFlags::TRANSFER_SRC,
            rgba,
        )?;
        let level = |l: u32| {
            vk::ImageSubresourceRange::default()
                .aspect_mask(vk::ImageAspectFlags::COLOR)
                .base_mip_level(l)
                .level_count(1)
                .layer_count(1)
        };
        let barrier = |l: u32, from: (L, S, A), to: (L, S, A)| {
            super::transition_range(image.raw, level(l), from, to)
        };
        let device = &ctx.device;
        let size = |l: u32| {
            (
                (extent.width >> l).max(1) as i32,
                (extent.height >> l).max(1) as i32,
            )
        };
        super::submit_once(ctx, |cmd| {
            let all = [vk::ImageMemoryBarrier2::default()
                .image(image.raw)
                .subresource_range(Self::range(vk::ImageAspectFlags::COLOR).level_count(levels))
                .old_layout(L::UNDEFINED)
                .src_stage_mask(S::NONE)
                .new_layout(L::TRANSFER_DST_OPTIMAL)
                .dst_stage_mask(S::COPY | S::BLIT)
                .dst_access_mask(A::TRANSFER_WRITE)];
            let copy = vk::BufferImageCopy::default()
                .image_subresource(
                    vk::ImageSubresourceLayers::default()
                        .aspect_mask(vk::ImageAspectFlags::COLOR)
                        .layer_count(1),
                )
                .image_extent(vk::Extent3D {
                    width: extent.width,
                    height: extent.height,
                    depth: 1,
                });
            super::image_barriers(ctx, cmd, &all);
            // SAFETY: `cmd` is recording outside a pass (inside `submit_once`); after the
            // barrier every level is in TRANSFER_DST_OPTIMAL, the layout the copy names, and
            // the copy reads `staging`'s width × height × 4 bytes into level 0.
            unsafe {
                device.cmd_copy_buffer_to_image(
                    cmd,
                    staging.raw,
                    image.raw,
                    L::TRANSFER_DST_OPTIMAL,
                    &[copy],
                );
            }
            // Level l - 1, written, becomes the source of level l.
            for l in 1..levels {
                let to_source = [barrier(
                    l - 1,
                    (
                        L::TRANSFER_DST_OPTIMAL,
                        S::COPY | S::BLIT,
                        A::TRANSFER_WRITE,
                    ),
                    (L::TRANSFER_SRC_OPTIMAL, S::BLIT, A::TRANSFER_READ),
                )];
                let layers = |l| {
                    vk::ImageSubresourceLayers::default()
                        .aspect_mask(vk::ImageAspectFlags::COLOR)
                        .mip_level(l)
                        .layer_count(1)
                };
                let ((sw, sh), (dw, dh)) = (size(l - 1), size(l));
                let blit = vk::ImageBlit::default()
                    .src_subresource(layers(l - 1))
                    .src_offsets([vk::Offset3D::default(), vk::Offset3D { x: sw, y: sh, z: 1 }])
                    .dst_subresource(layers(l))
                    .dst_offsets([vk::Offset3D::default(), vk::Offset3D { x: dw, y: dh, z: 1 }]);
                super::image_barriers(ctx, cmd, &to_source);
                // SAFETY: after the barrier level l - 1 is in TRANSFER_SRC_OPTIMAL and level l
                // still in TRANSFER_DST_OPTIMAL, the layouts the blit names; the format supports
                // linear blits (`blits`, else there is one level and no blit).
                unsafe {
                    device.cmd_blit_image(
                        cmd,
                        image.raw,
                        L::TRANSFER_SRC_OPTIMAL,
                        image.raw,
                        L::TRANSFER_DST_OPTIMAL,
                        &[blit],
                        vk::Filter::LINEAR,
                    );
                }
            }
            let to_shaders: Vec<vk::ImageMemoryBarrier2> = (0..levels)
                .map(|l| {
                    let from = if l + 1 < levels {
                        (L::TRANSFER_SRC_OPTIMAL, S::BLIT, A::TRANSFER_READ)
                    } else {
                        (
                            L::TRANSFER_DST_OPTIMAL,
                            S::COPY | S::BLIT,
                            A::TRANSFER_WRITE,
                        )
                    };
                    barrier(
                        l,
                        from,
                        (
                            L::SHADER_READ_ONLY_OPTIMAL,
                            S::FRAGMENT_SHADER,
                            A::SHADER_SAMPLED_READ,
                        ),
                    )
                })
                .collect();
            // Each level's old layout is the one the commands above left it in.
            super::image_barriers(ctx, cmd, &to_shaders);
        })?;
        Ok(image)
    }
}

/// A texture sampler.
pub struct Sampler {
    ctx: Arc<Context>,
    pub raw: vk::Sampler,
}

impl Sampler {
    /// `mipmap`: how levels are blended, or `None` to sample the base level only.
    pub fn new(
        ctx: &Arc<Context>,
        mag: vk::Filter,
        min: vk::Filter,
        mipmap: Option<vk::SamplerMipmapMode>,
        wrap: [vk::SamplerAddressMode; 2],
    ) -> Result<Self, GpuError> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(mag)
            .min_filter(min)
            .mipmap_mode(mipmap.unwrap_or(vk::SamplerMipmapMode::NEAREST))
            .address_mode_u(wrap[0])
            .address_mode_v(wrap[1])
            .address_mode_w(vk::SamplerAddressMode::REPEAT)
            .min_lod(0.0)
            .max_lod(if mipmap.is_some() {
                vk::LOD_CLAMP_NONE
            } else {
                0.0
            });
        // SAFETY: `info` is a complete sampler description; no anisotropy or compare is asked
        // for, so no device feature is needed.
        let raw = unsafe { ctx.device.create_sampler(&info, None) }.check("creating a sampler")?;
        Ok(Self {
            ctx: ctx.clone(),
            raw,
        })
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        // SAFETY: the GPU is done with the sampler (the lifetime rule in `gpu`'s module comment).
        unsafe { self.ctx.device.destroy_sampler(self.raw, None) };
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        let device = &self.ctx.device;
        // SAFETY: the GPU is done with the image (the lifetime rule in `gpu`'s module comment);
        // a view not made yet is null, which destroying ignores.
        unsafe {
            device.destroy_image_view(self.view, None);
            device.destroy_image(self.raw, None);
        }
        if let Some(a) = self.allocation.take() {
            self.ctx.free(a);
        }
    }
}
