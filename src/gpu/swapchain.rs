//! The swapchain of a window surface: creation and recreation, acquire and present, with
//! out-of-date and suboptimal returned as values for the caller to recreate.

use super::{Check, Context, GpuError};
use ash::vk;
use std::sync::Arc;

/// How frames reach the screen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PresentMode {
    /// Wait for vertical blank (never tears; always available).
    Fifo,
    /// Replace the queued frame at each blank (no tearing, no waiting).
    Mailbox,
    /// Present at once (may tear; for measuring).
    Immediate,
}

impl PresentMode {
    fn raw(self) -> vk::PresentModeKHR {
        match self {
            PresentMode::Fifo => vk::PresentModeKHR::FIFO,
            PresentMode::Mailbox => vk::PresentModeKHR::MAILBOX,
            PresentMode::Immediate => vk::PresentModeKHR::IMMEDIATE,
        }
    }
}

/// What acquiring an image gave.
pub enum Acquired {
    Image {
        index: u32,
        suboptimal: bool,
    },
    /// The surface changed: recreate the swapchain and try again.
    OutOfDate,
    /// The window is gone (destroyed behind the application's back).
    SurfaceLost,
}

pub struct Swapchain {
    ctx: Arc<Context>,
    loader: ash::khr::swapchain::Device,
    raw: vk::SwapchainKHR,
    pub images: Vec<vk::Image>,
    pub views: Vec<vk::ImageView>,
    /// Signalled when rendering to image i is done; presenting waits on it.
    pub render_finished: Vec<vk::Semaphore>,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    /// Its images take transfer writes (copies), where the surface allows them.
    pub copy_target: bool,
}

impl Swapchain {
    /// A swapchain of `window_extent` (used when the surface leaves the size to the caller);
    /// `old` is handed over and retired. A zero extent (minimised) gives `Ok(None)`.
    pub fn new(
        ctx: &Arc<Context>,
        window_extent: vk::Extent2D,
        mode: PresentMode,
        old: Option<Swapchain>,
    ) -> Result<Option<Self>, GpuError> {
        let (surface_loader, surface) = ctx.surface.as_ref().expect("a context made with_window");
        // SAFETY: the surface belongs to `ctx.instance`, as does `ctx.physical`.
        let caps = unsafe {
            surface_loader.get_physical_device_surface_capabilities(ctx.physical, *surface)
        }
        .check("reading surface capabilities")?;
        let extent = if caps.current_extent.width != u32::MAX {
            caps.current_extent
        } else {
            vk::Extent2D {
                width: window_extent
                    .width
                    .clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: window_extent
                    .height
                    .clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        };
        if extent.width == 0 || extent.height == 0 {
            return Ok(None);
        }
        // SAFETY: as above.
        let formats =
            unsafe { surface_loader.get_physical_device_surface_formats(ctx.physical, *surface) }
                .check("reading surface formats")?;
        let srgb = |f: &&vk::SurfaceFormatKHR| {
            matches!(
                f.format,
                vk::Format::B8G8R8A8_SRGB | vk::Format::R8G8B8A8_SRGB
            ) && f.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR
        };
        let format = *formats
            .iter()
            .find(srgb)
            .or(formats.first())
            .ok_or(GpuError::Vulkan {
                what: "the surface offers no formats".into(),
                result: vk::Result::ERROR_FORMAT_NOT_SUPPORTED,
            })?;
        // SAFETY: as above.
        let modes = unsafe {
            surface_loader.get_physical_device_surface_present_modes(ctx.physical, *surface)
        }
        .check("reading present modes")?;
        let present_mode = if modes.contains(&mode.raw()) {
            mode.raw()
        } else {
            vk::PresentModeKHR::FIFO
        };
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let copy_target = caps
            .supported_usage_flags
            .contains(vk::ImageUsageFlags::TRANSFER_DST);
        let usage = match copy_target {
            true => vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_DST,
            false => vk::ImageUsageFlags::COLOR_ATTACHMENT,
        };
        let loader = ash::khr::swapchain::Device::new(&ctx.instance, &ctx.device);
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(*surface)
            .min_image_count(count)
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(usage)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(vk::CompositeAlphaFlagsKHR::OPAQUE)
            .present_mode(present_mode)
            .clipped(true)
            .old_swapchain(old.as_ref().map_or(vk::SwapchainKHR::null(), |o| o.raw));
        // SAFETY: the image count, extent, format, colour space, usage, transform and present
        // mode come from what the surface reports, and the surface's queue family can present
        // (checked when the device was chosen); `old`, if any, was made for this surface.
        let raw =
            unsafe { loader.create_swapchain(&info, None) }.check("creating the swapchain")?;
        // The old swapchain is retired by the new one; its images may still be in use until the
        // device is idle.
        if old.is_some() {
            ctx.wait_idle("waiting before retiring the swapchain")?;
        }
        drop(old);
        let mut me = Self {
            ctx: ctx.clone(),
            loader,
            raw,
            images: Vec::new(),
            views: Vec::new(),
            render_finished: Vec::new(),
            format: format.format,
            extent,
            copy_target,
        };
        // SAFETY: `raw` is a swapchain of this device.
        me.images =
            unsafe { me.loader.get_swapchain_images(raw) }.check("listing swapchain images")?;
        for &image in &me.images {
            let view = vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(me.format)
                .subresource_range(super::Image::range(vk::ImageAspectFlags::COLOR));
            // SAFETY: `image` is a swapchain image, bound to memory by the swapchain, and the
            // view matches its format and single layer.
            let view = unsafe { ctx.device.create_image_view(&view, None) }
                .check("creating a swapchain image view")?;
            me.views.push(view);
            // SAFETY: a plain binary semaphore.
            let finished = unsafe {
                ctx.device
                    .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
            }
            .check("creating a semaphore")?;
            me.render_finished.push(finished);
        }
        Ok(Some(me))
    }

    /// Acquires the next image, signalling `ready` when it can be drawn to.
    pub fn acquire(&self, ready: vk::Semaphore) -> Result<Acquired, GpuError> {
        // SAFETY: `ready` is unsignalled with no pending signal (callers wait for the frame
        // that last used it before acquiring with it again), as vkAcquireNextImageKHR requires.
        let acquired = unsafe {
            self.loader
                .acquire_next_image(self.raw, u64::MAX, ready, vk::Fence::null())
        };
        match acquired {
            Ok((index, suboptimal)) => Ok(Acquired::Image { index, suboptimal }),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(Acquired::OutOfDate),
            Err(vk::Result::ERROR_SURFACE_LOST_KHR) => Ok(Acquired::SurfaceLost),
            Err(result) => Err(GpuError::Vulkan {
                what: "acquiring a swapchain image".into(),
                result,
            }),
        }
    }

    /// Presents image `index` once `render_finished[index]` is signalled; true when the
    /// swapchain should be recreated (a lost surface is reported by the next acquire).
    pub fn present(&self, index: u32) -> Result<bool, GpuError> {
        let waits = [self.render_finished[index as usize]];
        let swapchains = [self.raw];
        let indices = [index];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&waits)
            .swapchains(&swapchains)
            .image_indices(&indices);
        // SAFETY: image `index` was acquired and a submitted frame signals its semaphore; the
        // queue can present to the surface (checked when the device was chosen).
        let presented = unsafe { self.loader.queue_present(self.ctx.queue, &info) };
        match presented {
            Ok(suboptimal) => Ok(suboptimal),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR | vk::Result::ERROR_SURFACE_LOST_KHR) => Ok(true),
            Err(result) => Err(GpuError::Vulkan {
                what: "presenting".into(),
                result,
            }),
        }
    }
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        let device = &self.ctx.device;
        // A lost device runs nothing more, so its error needs no handling here.
        let _ = self
            .ctx
            .wait_idle("waiting before destroying the swapchain");
        // SAFETY: once the device is idle no submission or presentation still uses the
        // semaphores, views or images; marrow uses the queue from one thread.
        unsafe {
            for &s in &self.render_finished {
                device.destroy_semaphore(s, None);
            }
            for &v in &self.views {
                device.destroy_image_view(v, None);
            }
            self.loader.destroy_swapchain(self.raw, None);
        }
    }
}
