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
        Self::with_levels(
            ctx,
            name,
            extent,
            format,
            usage,
            aspect,
            1,
            vk::SampleCountFlags::TYPE_1,
        )
    }

    /// A device-local 2D render target of `samples` samples per pixel, and a view of it.
    pub fn new_multisampled(
        ctx: &Arc<Context>,
        name: &str,
        extent: vk::Extent2D,
        format: vk::Format,
        samples: vk::SampleCountFlags,
        usage: vk::ImageUsageFlags,
        aspect: vk::ImageAspectFlags,
    ) -> Result<Self, GpuError> {
        Self::with_levels(ctx, name, extent, format, usage, aspect, 1, samples)
    }

    #[allow(clippy::too_many_arguments)]
    fn with_levels(
        ctx: &Arc<Context>,
        name: &str,
        extent: vk::Extent2D,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        aspect: vk::ImageAspectFlags,
        levels: u32,
        samples: vk::SampleCountFlags,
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
            .samples(samples)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(usage)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: `info` is a complete 2D image description (one layer, `levels` levels,
        // starting UNDEFINED as vkCreateImage requires) on a live device; callers ask for more
        // than one sample only of single-level attachments whose format and usage support it.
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
    /// colour or linear data, with a full mip chain (one level where the format cannot be
    /// filtered linearly), left in the shader-read layout. The chain is made on the CPU
    /// ([`mip_chain`]): a CPU device's blits take a hundred milliseconds or more for one
    /// 1024×1024 image, the CPU a few.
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
        let mipmapped = features.contains(vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR);
        let below = if mipmapped {
            mip_chain((extent.width, extent.height), rgba, srgb)
        } else {
            Vec::new()
        };
        let levels = 1 + below.len() as u32;
        let image = Self::with_levels(
            ctx,
            name,
            extent,
            format,
            vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            vk::ImageAspectFlags::COLOR,
            levels,
            vk::SampleCountFlags::TYPE_1,
        )?;
        let mut bytes =
            Vec::with_capacity(rgba.len() + below.iter().map(|l| l.1.len()).sum::<usize>());
        let mut copies = Vec::with_capacity(levels as usize);
        let chain = std::iter::once(((extent.width, extent.height), rgba))
            .chain(below.iter().map(|(size, level)| (*size, level.as_slice())));
        for (l, ((width, height), level)) in chain.enumerate() {
            copies.push(
                vk::BufferImageCopy::default()
                    .buffer_offset(bytes.len() as u64)
                    .image_subresource(
                        vk::ImageSubresourceLayers::default()
                            .aspect_mask(vk::ImageAspectFlags::COLOR)
                            .mip_level(l as u32)
                            .layer_count(1),
                    )
                    .image_extent(vk::Extent3D {
                        width,
                        height,
                        depth: 1,
                    }),
            );
            bytes.extend_from_slice(level);
        }
        let staging = super::Buffer::with_data(
            ctx,
            &format!("{name} (staging)"),
            vk::BufferUsageFlags::TRANSFER_SRC,
            &bytes,
        )?;
        let all = Self::range(vk::ImageAspectFlags::COLOR).level_count(levels);
        let copied = (L::TRANSFER_DST_OPTIMAL, S::COPY, A::TRANSFER_WRITE);
        let transition = |cmd, from, to| {
            super::image_barriers(
                ctx,
                cmd,
                &[super::transition_range(image.raw, all, from, to)],
            )
        };
        super::submit_once(ctx, |cmd| {
            transition(cmd, (L::UNDEFINED, S::NONE, A::NONE), copied);
            // SAFETY: `cmd` is recording outside a pass (inside `submit_once`); after the
            // barrier every level is in TRANSFER_DST_OPTIMAL, the layout the copy names, and
            // each region reads its level's width × height × 4 bytes of `staging`.
            unsafe {
                ctx.device.cmd_copy_buffer_to_image(
                    cmd,
                    staging.raw,
                    image.raw,
                    L::TRANSFER_DST_OPTIMAL,
                    &copies,
                );
            }
            let sampled = (
                L::SHADER_READ_ONLY_OPTIMAL,
                S::FRAGMENT_SHADER,
                A::SHADER_SAMPLED_READ,
            );
            transition(cmd, copied, sampled);
        })?;
        Ok(image)
    }
}

/// Linear light in 1/65535 steps to the nearest byte, sRGB-encoded or as is: exact to the byte
/// at every mip level. Made once per process, not per texture.
fn encoding_table(srgb: bool) -> &'static [u8] {
    static TABLES: [std::sync::OnceLock<Vec<u8>>; 2] =
        [std::sync::OnceLock::new(), std::sync::OnceLock::new()];
    TABLES[srgb as usize].get_or_init(|| {
        (0..=u16::MAX as u32)
            .map(|i| {
                let c = i as f32 / 65535.0;
                let e = if !srgb {
                    c
                } else if c <= 0.003_130_8 {
                    c * 12.92
                } else {
                    1.055 * c.powf(1.0 / 2.4) - 0.055
                };
                (e * 255.0).round() as u8
            })
            .collect()
    })
}

/// The levels below the base of an RGBA8 image of `size` pixels, each half the size of the one
/// above (rounded down, at least 1), down to 1×1: every texel the mean of the 2×2 texels above
/// it (the last row or column of an odd size folded into its neighbour's), what a linear blit
/// to half size makes. sRGB colour is averaged in linear light, as blits on sRGB formats do;
/// alpha and linear data as stored. The chain is carried in floating point so that rounding
/// does not build up from level to level.
fn mip_chain(size: (u32, u32), rgba: &[u8], srgb: bool) -> Vec<((u32, u32), Vec<u8>)> {
    use rayon::prelude::*;
    let decode: [f32; 256] = std::array::from_fn(|b| {
        let c = b as f32 / 255.0;
        if srgb && c > 0.04045 {
            ((c + 0.055) / 1.055).powf(2.4)
        } else if srgb {
            c / 12.92
        } else {
            c
        }
    });
    let encode = encoding_table(srgb);
    let (mut w, mut h) = (size.0 as usize, size.1 as usize);
    let mut above = vec![0.0f32; rgba.len()];
    for (linear, texel) in above.chunks_exact_mut(4).zip(rgba.chunks_exact(4)) {
        for c in 0..3 {
            linear[c] = decode[texel[c] as usize];
        }
        linear[3] = texel[3] as f32 / 255.0;
    }
    let mut levels = Vec::new();
    while w > 1 || h > 1 {
        let (lw, lh) = ((w / 2).max(1), (h / 2).max(1));
        let mut level = vec![0.0f32; lw * lh * 4];
        level
            .par_chunks_mut(lw * 4)
            .enumerate()
            .for_each(|(y, row)| {
                // Source rows and columns of each texel: 2y and 2y + 1, or the last three of an
                // odd size, or the one row of a level one texel high.
                let span = |i: usize, n: usize, ln: usize| {
                    let first = (2 * i).min(n - 1);
                    let last = if i + 1 == ln {
                        n - 1
                    } else {
                        (2 * i + 1).min(n - 1)
                    };
                    first..=last
                };
                let rows = span(y, h, lh);
                for x in 0..lw {
                    let cols = span(x, w, lw);
                    let mut sum = [0.0f32; 4];
                    let mut count = 0.0;
                    for sy in rows.clone() {
                        for sx in cols.clone() {
                            let t = &above[(sy * w + sx) * 4..][..4];
                            for c in 0..4 {
                                sum[c] += t[c];
                            }
                            count += 1.0;
                        }
                    }
                    for c in 0..4 {
                        row[x * 4 + c] = sum[c] / count;
                    }
                }
            });
        let mut bytes = vec![0u8; level.len()];
        for (byte, linear) in bytes.chunks_exact_mut(4).zip(level.chunks_exact(4)) {
            for c in 0..3 {
                byte[c] = encode[(linear[c].clamp(0.0, 1.0) * 65535.0).round() as usize];
            }
            byte[3] = (linear[3].clamp(0.0, 1.0) * 255.0).round() as u8;
        }
        levels.push(((lw as u32, lh as u32), bytes));
        (above, w, h) = (level, lw, lh);
    }
    levels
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

#[cfg(test)]
mod tests {
    use super::mip_chain;

    #[test]
    fn mip_levels_halve_down_to_one_texel() {
        let rgba = vec![128u8; 5 * 3 * 4];
        let sizes: Vec<(u32, u32)> = mip_chain((5, 3), &rgba, true).iter().map(|l| l.0).collect();
        assert_eq!(sizes, [(2, 1), (1, 1)]);
        // A flat image stays flat at every level, in either encoding.
        for srgb in [true, false] {
            for (_, level) in mip_chain((5, 3), &rgba, srgb) {
                assert!(level.iter().all(|&b| b == 128), "{level:?}");
            }
        }
        assert!(mip_chain((1, 1), &[1, 2, 3, 4], true).is_empty());
    }

    #[test]
    fn srgb_colour_is_averaged_in_linear_light_and_alpha_as_stored() {
        // Black and white texels: linear light 0.5 is sRGB byte 188; data and alpha average to
        // 128 (127.5 rounded).
        let rgba = [
            0, 0, 0, 0, 255, 255, 255, 255, 0, 0, 0, 0, 255, 255, 255, 255,
        ];
        let level = &mip_chain((2, 2), &rgba, true)[0];
        assert_eq!(level.0, (1, 1));
        assert_eq!(level.1, [188, 188, 188, 128]);
        let level = &mip_chain((2, 2), &rgba, false)[0];
        assert_eq!(level.1, [128, 128, 128, 128]);
    }

    #[test]
    fn an_odd_size_folds_its_last_column_into_the_texel_beside_it() {
        // One row of three texels, data: 0, 30, 90 become one texel of their mean.
        let rgba: Vec<u8> = [0u8, 30, 90].iter().flat_map(|&v| [v, v, v, 255]).collect();
        let level = &mip_chain((3, 1), &rgba, false)[0];
        assert_eq!(
            (level.0, level.1.as_slice()),
            ((1, 1), &[40, 40, 40, 255][..])
        );
    }
}
