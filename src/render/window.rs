//! A window target: a device opened on a window's surface, the swapchain and depth buffer that
//! follow the window's size, and the frames in flight that draw into them and present.
//!
//! Owns the per-frame acquire semaphores, recreation on resize or when the surface goes out of
//! date, and the barrier that hands each drawn image to presentation. Takes the window through
//! raw-window-handle: knows nothing of winit, of events, or of what is drawn.

use super::{begin_pass, end_pass, ColorTarget, DrawnImage, DEPTH_FORMAT, FRAMES_IN_FLIGHT};
use crate::gpu::{
    image_barriers, transition, Acquired, Check, Context, ContextOptions, FrameCommands, GpuError,
    Image, NativeWindow, PresentMode, Swapchain,
};
use ash::vk;
use std::sync::Arc;

/// Whether the window's surface is still there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    /// Still there: drawing goes on.
    Live,
    /// The window was destroyed behind the application's back: nothing more can be shown.
    Lost,
}

/// What [`WindowTarget::acquire`] gave.
pub enum Acquire {
    /// An image to draw and present.
    Frame(WindowFrame),
    /// Nothing to draw this time: the window is minimised, or its swapchain was just recreated.
    Skip,
    /// The window's surface is gone.
    Lost,
}

/// A swapchain image acquired for one frame, to be drawn and presented by
/// [`WindowTarget::present`].
#[must_use]
pub struct WindowFrame {
    /// The frame-in-flight slot: per-frame resources with this index are free for this frame.
    pub slot: usize,
    /// The image's size in pixels.
    pub extent: vk::Extent2D,
    image: u32,
    suboptimal: bool,
}

/// A window's swapchain and depth buffer (none while minimised) with frames in flight.
pub struct WindowTarget {
    ctx: Arc<Context>,
    swapchain: Option<Swapchain>,
    depth: Option<Image>,
    commands: FrameCommands,
    /// Per frame-in-flight slot: signalled when that frame's image is ready to be drawn.
    acquired: Vec<vk::Semaphore>,
    frame: usize,
    mode: PresentMode,
    color_format: vk::Format,
    /// The window's size as last given (a destroyed window can no longer be asked).
    size: vk::Extent2D,
}

impl WindowTarget {
    /// Opens a device that can present to `window` (see [`Context::with_window`]) and a
    /// swapchain of `size`, the window's inner size in pixels, presenting with `mode`.
    pub fn new(
        options: &ContextOptions,
        window: Arc<dyn NativeWindow>,
        size: vk::Extent2D,
        mode: PresentMode,
    ) -> Result<Self, GpuError> {
        let ctx = Context::with_window(options, window)?;
        let mut target = Self {
            ctx: ctx.clone(),
            swapchain: None,
            depth: None,
            commands: FrameCommands::new(&ctx, FRAMES_IN_FLIGHT as u32)?,
            acquired: Vec::new(),
            frame: 0,
            mode,
            color_format: vk::Format::B8G8R8A8_SRGB,
            size,
        };
        for _ in 0..FRAMES_IN_FLIGHT {
            // SAFETY: the device lives as long as `ctx`, and a default VkSemaphoreCreateInfo is
            // a valid binary semaphore description (vkCreateSemaphore: pCreateInfo must point
            // to a valid VkSemaphoreCreateInfo).
            let semaphore = unsafe {
                ctx.device
                    .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
            }
            .check("creating a semaphore")?;
            target.acquired.push(semaphore);
        }
        target.rebuild()?;
        if let Some(s) = &target.swapchain {
            target.color_format = s.format;
        }
        Ok(target)
    }

    /// The device, shared with everything drawn into this target.
    pub fn context(&self) -> &Arc<Context> {
        &self.ctx
    }

    /// The colour format pipelines drawing into this target must use.
    pub fn color_format(&self) -> vk::Format {
        self.color_format
    }

    /// Frames in flight: per-frame resources drawn here need one copy for each.
    pub fn in_flight(&self) -> usize {
        FRAMES_IN_FLIGHT
    }

    /// Whether the swapchain's images take copies (none yet: assume they will).
    pub fn takes_copies(&self) -> bool {
        self.swapchain.as_ref().is_none_or(|s| s.copy_target)
    }

    /// The window's size in pixels, as last given.
    pub fn size(&self) -> vk::Extent2D {
        self.size
    }

    /// Follows the window to `size`: recreates the swapchain (none while minimised).
    pub fn resize(&mut self, size: vk::Extent2D) -> Result<Surface, GpuError> {
        self.size = size;
        self.recreate()
    }

    /// Waits for the next frame-in-flight slot and acquires an image for it, recreating the
    /// swapchain first if there is none.
    pub fn acquire(&mut self) -> Result<Acquire, GpuError> {
        if self.swapchain.is_none() {
            if self.recreate()? == Surface::Lost {
                return Ok(Acquire::Lost);
            }
            if self.swapchain.is_none() {
                return Ok(Acquire::Skip);
            }
        }
        let slot = self.frame % FRAMES_IN_FLIGHT;
        // The slot's last frame waited on its acquire semaphore; it must be done first.
        self.commands.wait(slot)?;
        let swapchain = self.swapchain.as_ref().expect("checked above");
        match swapchain.acquire(self.acquired[slot])? {
            Acquired::Image { index, suboptimal } => Ok(Acquire::Frame(WindowFrame {
                slot,
                extent: swapchain.extent,
                image: index,
                suboptimal,
            })),
            Acquired::OutOfDate => Ok(match self.recreate()? {
                Surface::Live => Acquire::Skip,
                Surface::Lost => Acquire::Lost,
            }),
            Acquired::SurfaceLost => Ok(Acquire::Lost),
        }
    }

    /// Draws `frame` and presents it: lets `before_pass` record what precedes the pass, clears
    /// to `clear`, lets `draw` record the pass's draws, lets `after_pass` record what follows
    /// on the drawn image (which it finds, and must leave, in COLOR_ATTACHMENT_OPTIMAL, last
    /// written as a colour attachment), then submits once the image is ready and presents it.
    /// Recreates the swapchain when presenting found it stale or suboptimal.
    pub fn present(
        &mut self,
        frame: WindowFrame,
        clear: [f32; 4],
        before_pass: impl FnOnce(vk::CommandBuffer),
        draw: impl FnOnce(vk::CommandBuffer, vk::Extent2D),
        after_pass: impl FnOnce(vk::CommandBuffer, &DrawnImage),
    ) -> Result<Surface, GpuError> {
        let swapchain = self.swapchain.as_ref().expect("the frame came from it");
        let depth = self.depth.as_ref().expect("made with the swapchain");
        let image = swapchain.images[frame.image as usize];
        let cmd = self.commands.begin(frame.slot)?;
        before_pass(cmd);
        use vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};
        // The image was last read by the presentation engine, which the acquire semaphore
        // orders before colour output.
        let color = ColorTarget {
            image,
            view: swapchain.views[frame.image as usize],
            last_use: (S::COLOR_ATTACHMENT_OUTPUT, A::NONE),
            multisampled: None,
        };
        begin_pass(&self.ctx, cmd, &color, depth, frame.extent, clear);
        draw(cmd, frame.extent);
        end_pass(&self.ctx, cmd);
        after_pass(
            cmd,
            &DrawnImage {
                image,
                view: color.view,
                extent: frame.extent,
                copy_target: swapchain.copy_target,
            },
        );
        let to_present = [transition(
            image,
            vk::ImageAspectFlags::COLOR,
            (
                L::COLOR_ATTACHMENT_OPTIMAL,
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_WRITE,
            ),
            (L::PRESENT_SRC_KHR, S::NONE, A::NONE),
        )];
        image_barriers(&self.ctx, cmd, &to_present);
        self.commands.submit_waiting(
            frame.slot,
            &[self.acquired[frame.slot]],
            &[swapchain.render_finished[frame.image as usize]],
        )?;
        let stale = swapchain.present(frame.image)?;
        self.frame += 1;
        if stale || frame.suboptimal {
            return self.recreate();
        }
        Ok(Surface::Live)
    }

    /// [`WindowTarget::rebuild`], with a lost surface as a value: the window is gone.
    fn recreate(&mut self) -> Result<Surface, GpuError> {
        match self.rebuild() {
            Err(GpuError::Vulkan {
                result: vk::Result::ERROR_SURFACE_LOST_KHR,
                ..
            }) => Ok(Surface::Lost),
            other => other.map(|()| Surface::Live),
        }
    }

    /// (Re)creates the swapchain and depth buffer for the window's size; none while minimised.
    fn rebuild(&mut self) -> Result<(), GpuError> {
        // The depth buffer and the old swapchain's images may still be in use by the GPU.
        self.ctx
            .wait_idle("waiting before recreating the swapchain")?;
        self.depth = None;
        self.swapchain = Swapchain::new(&self.ctx, self.size, self.mode, self.swapchain.take())?;
        if let Some(s) = &self.swapchain {
            self.depth = Some(Image::new_2d(
                &self.ctx,
                "window depth",
                s.extent,
                DEPTH_FORMAT,
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
                vk::ImageAspectFlags::DEPTH,
            )?);
        }
        Ok(())
    }
}

impl Drop for WindowTarget {
    fn drop(&mut self) {
        // Submitted frames wait on the acquire semaphores and draw into the swapchain's images
        // and the depth buffer: the device finishes them before any of these goes.
        let _ = self
            .ctx
            .wait_idle("waiting before closing the window target");
        self.depth = None;
        self.swapchain = None;
        for &semaphore in &self.acquired {
            // SAFETY: the device is idle (vkDestroySemaphore: all submitted batches that refer
            // to the semaphore must have completed execution), and each semaphore was created
            // from this device and is destroyed once.
            unsafe { self.ctx.device.destroy_semaphore(semaphore, None) };
        }
    }
}
