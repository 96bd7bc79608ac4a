//! The viewer's panel on the GPU: egui's tessellated output recorded by egui-ash-renderer, with
//! egui's textures uploaded and freed inside the rule of frames in flight. The docked panel is
//! drawn into an image of its own, where only what changed is redrawn (on lavapipe, blending
//! the whole panel each frame cost as much as the scene), and copied onto each frame after the
//! scene's pass; what egui draws beyond the dock (popups, tooltips) is drawn over the frame
//! after that copy. Owns the egui renderer (its pipeline, textures and
//! vertex buffers, allocated through the context's shared allocator), the dock's image and the
//! pool its uploads use. Knows nothing of what the panel shows or of the window's events.

use crate::gpu::{image_barriers, transition, CommandPool, Context, GpuError, Image, PerFrame};
use ash::vk;
use egui::epaint::Primitive;
use egui::{ClippedPrimitive, Rect, TextureId, TexturesDelta};
use egui_ash_renderer::allocator::GpuAllocator;
use egui_ash_renderer::{DynamicRendering, Options, RenderMode, Renderer};
use std::sync::Arc;

/// One frame of the panel, tessellated, for [`PanelRenderer::update`]. Rectangles are in
/// points, over the window.
pub struct PanelDraw {
    /// The docked panel: every pixel of it is drawn.
    pub dock: Rect,
    /// What of the dock's image to redraw, on whole pixels; none: it stands as drawn.
    pub dirty: Option<Rect>,
    /// The dock's shapes that reach into `dirty`, clipped to it.
    pub docked: Vec<ClippedPrimitive>,
    /// Everything after the dock's shapes (popups, tooltips reaching beyond it), drawn over the
    /// frame.
    pub beyond: Vec<ClippedPrimitive>,
    pub pixels_per_point: f32,
    /// The dock's background (linear RGBA), which what is redrawn of its image is cleared to:
    /// egui draws the panel's frame without a fill, so that its widest shape is a clear and
    /// not a blend.
    pub fill: [f32; 4],
}

/// The image a frame was drawn into, for [`PanelRenderer::composite`] after the pass.
pub struct DrawnImage {
    pub image: vk::Image,
    pub view: vk::ImageView,
    pub extent: vk::Extent2D,
    /// Copies may write it (the swapchain's images take transfer writes).
    pub copy_target: bool,
}

/// The dock drawn into its own image, where each frame's copy reads it.
struct Dock {
    image: Image,
    /// Where the image goes in the frame, in pixels.
    origin: vk::Offset2D,
    /// It has been drawn since it was made (its layout is then TRANSFER_SRC_OPTIMAL).
    ready: bool,
}

/// Draws egui output into frames of one colour format.
pub struct PanelRenderer {
    ctx: Arc<Context>,
    /// `None` only while dropping: it must go before the context it was made from.
    renderer: Option<Renderer<GpuAllocator>>,
    uploads: CommandPool,
    color_format: vk::Format,
    /// The textures egui let go of in each slot's last frame: that frame may still draw with
    /// them, so they are freed when the slot comes round again, after its fence.
    released: PerFrame<Vec<TextureId>>,
    dock: Option<Dock>,
    /// egui's textures changed since the dock was drawn: its glyphs may have moved.
    textures_changed: bool,
    /// This frame's primitives beyond the dock, drawn over the copy, and their scale.
    beyond: (Vec<ClippedPrimitive>, f32),
}

fn failed(what: &str) -> impl Fn(egui_ash_renderer::RendererError) -> GpuError + '_ {
    move |e| GpuError::Unsupported(format!("{what}: {e}"))
}

/// Draws egui records a frame at most: the dock's image and the frame's overlay.
const DRAWS_PER_FRAME: usize = 2;

impl PanelRenderer {
    /// A renderer drawing into images of `color_format` for `in_flight` frames.
    pub fn new(
        ctx: &Arc<Context>,
        color_format: vk::Format,
        in_flight: usize,
    ) -> Result<Self, GpuError> {
        let srgb = matches!(
            color_format,
            vk::Format::B8G8R8A8_SRGB | vk::Format::R8G8B8A8_SRGB
        );
        // The renderer writes one of its vertex buffers per frame in flight, in turn, on each
        // draw it records: at most DRAWS_PER_FRAME a frame, the buffer a draw writes was last
        // drawn from at least `in_flight` frames ago, which the caller waited for.
        let renderer = Renderer::with_gpu_allocator(
            ctx.shared_allocator(),
            ctx.device.clone(),
            RenderMode::DynamicRendering(DynamicRendering {
                color_attachment_format: color_format,
                depth_attachment_format: None,
                stencil_attachment_format: None,
            }),
            Options {
                in_flight_frames: in_flight * DRAWS_PER_FRAME,
                enable_depth_test: false,
                enable_depth_write: false,
                srgb_framebuffer: srgb,
            },
        )
        .map_err(failed("creating the panel renderer"))?;
        Ok(Self {
            ctx: ctx.clone(),
            renderer: Some(renderer),
            uploads: CommandPool::new(ctx)?,
            color_format,
            released: PerFrame::new(in_flight, |_| Ok::<_, GpuError>(Vec::new()))?,
            dock: None,
            textures_changed: false,
            beyond: (Vec::new(), 1.0),
        })
    }

    fn renderer(&mut self) -> &mut Renderer<GpuAllocator> {
        self.renderer.as_mut().expect("present until dropped")
    }

    /// Applies `textures` before frame `f` is recorded; the GPU must be done with frame `f`.
    /// Frees what egui released in frame `f`'s last output, then uploads the new or changed
    /// textures, which the renderer does in place (and whole replacements destroy the old
    /// image at once): the device is first left idle, since another frame in flight may sample
    /// them. egui changes textures on its first frame and when its font atlas grows, so the
    /// wait is rare.
    pub fn prepare(&mut self, f: usize, textures: &TexturesDelta) -> Result<(), GpuError> {
        for id in std::mem::take(&mut self.released[f]) {
            self.renderer()
                .free_texture(id)
                .map_err(failed("freeing a panel texture"))?;
        }
        if !textures.set.is_empty() {
            self.textures_changed = true;
            self.ctx
                .wait_idle("waiting before changing panel textures")?;
            let (queue, pool) = (self.ctx.queue, self.uploads.raw);
            for (id, deltas) in &textures.set {
                for delta in deltas {
                    self.renderer()
                        .set_texture(queue, pool, *id, delta)
                        .map_err(failed("uploading a panel texture"))?;
                }
            }
        }
        self.released[f].extend(textures.free.iter().copied());
        Ok(())
    }

    /// Whether the whole of `dock` (points, at `pixels_per_point`, over a window of `extent`
    /// pixels) must be drawn this frame: its image is not there, not drawn, elsewhere, or
    /// egui's textures changed since (its glyphs may have moved).
    pub fn needs_whole(&self, dock: Rect, pixels_per_point: f32, extent: vk::Extent2D) -> bool {
        let (origin, size) = dock_pixels(dock, pixels_per_point, extent);
        self.textures_changed
            || !self
                .dock
                .as_ref()
                .is_some_and(|d| d.ready && d.origin == origin && d.image.extent == size)
    }

    /// Takes this frame's panel over a window of `extent` pixels and records into `cmd`,
    /// outside a pass and before the frame's pass, the redraw of what changed in the dock's
    /// image. Once a frame at most, before [`PanelRenderer::composite`].
    pub fn update(
        &mut self,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        panel: PanelDraw,
    ) -> Result<(), GpuError> {
        let ppp = panel.pixels_per_point;
        self.beyond = (panel.beyond, ppp);
        let (origin, size) = dock_pixels(panel.dock, ppp, extent);
        if size.width == 0 || size.height == 0 {
            self.dock = None;
            return Ok(());
        }
        if !self
            .dock
            .as_ref()
            .is_some_and(|d| d.origin == origin && d.image.extent == size)
        {
            if self.dock.is_some() {
                // Frames in flight may still copy from the image it replaces.
                self.ctx.wait_idle("waiting before moving the panel")?;
            }
            self.dock = Some(Dock {
                image: Image::new_2d(
                    &self.ctx,
                    "panel",
                    size,
                    self.color_format,
                    vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
                    vk::ImageAspectFlags::COLOR,
                )?,
                origin,
                ready: false,
            });
        }
        let Some(dirty) = panel.dirty else {
            return Ok(());
        };
        let d = self.dock.as_ref().expect("made above");
        let (image, view, ready) = (d.image.raw, d.image.view, d.ready);
        // The dirty rectangle in the image's pixels.
        let x0 = ((dirty.min.x * ppp).round() as i32 - origin.x).clamp(0, size.width as i32);
        let y0 = ((dirty.min.y * ppp).round() as i32 - origin.y).clamp(0, size.height as i32);
        let x1 = ((dirty.max.x * ppp).round() as i32 - origin.x).clamp(x0, size.width as i32);
        let y1 = ((dirty.max.y * ppp).round() as i32 - origin.y).clamp(y0, size.height as i32);
        let area = vk::Rect2D {
            offset: vk::Offset2D { x: x0, y: y0 },
            extent: vk::Extent2D {
                width: (x1 - x0) as u32,
                height: (y1 - y0) as u32,
            },
        };
        use vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};
        // The last frames' copies read it before this; outside `area` it keeps what it shows.
        let last = match ready {
            true => (L::TRANSFER_SRC_OPTIMAL, S::COPY, A::NONE),
            false => (L::UNDEFINED, S::COPY, A::NONE),
        };
        let drawing = (
            L::COLOR_ATTACHMENT_OPTIMAL,
            S::COLOR_ATTACHMENT_OUTPUT,
            A::COLOR_ATTACHMENT_WRITE,
        );
        let aspect = vk::ImageAspectFlags::COLOR;
        image_barriers(&self.ctx, cmd, &[transition(image, aspect, last, drawing)]);
        self.begin_rendering(cmd, view, area, Some(panel.fill));
        let shift = -egui::vec2(origin.x as f32, origin.y as f32) / ppp;
        let moved: Vec<ClippedPrimitive> =
            panel.docked.iter().map(|p| moved_by(p, shift)).collect();
        let drawn = self
            .renderer()
            .cmd_draw(cmd, size, ppp, &moved)
            .map_err(failed("recording the panel"));
        // SAFETY: pairs the rendering begun above on the same recording `cmd`.
        unsafe { self.ctx.device.cmd_end_rendering(cmd) };
        drawn?;
        let copied = (L::TRANSFER_SRC_OPTIMAL, S::COPY, A::TRANSFER_READ);
        image_barriers(
            &self.ctx,
            cmd,
            &[transition(image, aspect, drawing, copied)],
        );
        self.dock.as_mut().expect("made above").ready = true;
        self.textures_changed = false;
        Ok(())
    }

    /// Records into `cmd`, after the frame's pass, the dock's copy onto `target` and then the
    /// rest of the panel over it. `target` is in COLOR_ATTACHMENT_OPTIMAL, last written as a
    /// colour attachment, and is left so.
    pub fn composite(
        &mut self,
        cmd: vk::CommandBuffer,
        target: &DrawnImage,
    ) -> Result<(), GpuError> {
        use vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};
        let attachment = (
            L::COLOR_ATTACHMENT_OPTIMAL,
            S::COLOR_ATTACHMENT_OUTPUT,
            A::COLOR_ATTACHMENT_WRITE | A::COLOR_ATTACHMENT_READ,
        );
        if let Some(d) = self.dock.as_ref().filter(|d| d.ready && target.copy_target) {
            let aspect = vk::ImageAspectFlags::COLOR;
            let into_copy = (L::TRANSFER_DST_OPTIMAL, S::COPY, A::TRANSFER_WRITE);
            image_barriers(
                &self.ctx,
                cmd,
                &[transition(target.image, aspect, attachment, into_copy)],
            );
            let x = d.origin.x.clamp(0, target.extent.width as i32);
            let y = d.origin.y.clamp(0, target.extent.height as i32);
            let layers = vk::ImageSubresourceLayers::default()
                .aspect_mask(aspect)
                .layer_count(1);
            let region = vk::ImageCopy::default()
                .src_subresource(layers)
                .dst_subresource(layers)
                .dst_offset(vk::Offset3D { x, y, z: 0 })
                .extent(vk::Extent3D {
                    width: d.image.extent.width.min(target.extent.width - x as u32),
                    height: d.image.extent.height.min(target.extent.height - y as u32),
                    depth: 1,
                });
            // SAFETY: `cmd` is recording outside a pass; the dock's image was left in
            // TRANSFER_SRC_OPTIMAL by its last draw and the target in TRANSFER_DST_OPTIMAL by
            // the barrier above; both are of the same format, and the region lies within both
            // (clamped to the target).
            unsafe {
                self.ctx.device.cmd_copy_image(
                    cmd,
                    d.image.raw,
                    L::TRANSFER_SRC_OPTIMAL,
                    target.image,
                    L::TRANSFER_DST_OPTIMAL,
                    &[region],
                )
            };
            image_barriers(
                &self.ctx,
                cmd,
                &[transition(target.image, aspect, into_copy, attachment)],
            );
        }
        let (beyond, ppp) = std::mem::take(&mut self.beyond);
        if beyond.is_empty() {
            return Ok(());
        }
        self.begin_rendering(cmd, target.view, target.extent.into(), None);
        let drawn = self
            .renderer()
            .cmd_draw(cmd, target.extent, ppp, &beyond)
            .map_err(failed("recording the panel"));
        // SAFETY: pairs the rendering begun above on the same recording `cmd`.
        unsafe { self.ctx.device.cmd_end_rendering(cmd) };
        drawn
    }

    /// Begins rendering into `area` of the colour attachment `view` alone, in
    /// COLOR_ATTACHMENT_OPTIMAL, the area cleared to `clear` or with its contents kept.
    fn begin_rendering(
        &self,
        cmd: vk::CommandBuffer,
        view: vk::ImageView,
        area: vk::Rect2D,
        clear: Option<[f32; 4]>,
    ) {
        let attachment = [vk::RenderingAttachmentInfo::default()
            .image_view(view)
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(match clear {
                Some(_) => vk::AttachmentLoadOp::CLEAR,
                None => vk::AttachmentLoadOp::LOAD,
            })
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue {
                color: vk::ClearColorValue {
                    float32: clear.unwrap_or_default(),
                },
            })];
        let rendering = vk::RenderingInfo::default()
            .render_area(area)
            .layer_count(1)
            .color_attachments(&attachment);
        // SAFETY: `cmd` is recording outside a pass; callers hand a view of an image with
        // attachment usage, covering `area` and in the layout named, in the format the
        // renderer's pipeline was made for, with no depth attachment, as the pipeline says; the
        // primitives drawn in it are clipped to `area`.
        unsafe { self.ctx.device.cmd_begin_rendering(cmd, &rendering) };
    }
}

/// Where `dock` (points, at `pixels_per_point`) lies in a window of `extent` pixels: its
/// first pixel and its size, on whole pixels.
fn dock_pixels(
    dock: Rect,
    pixels_per_point: f32,
    extent: vk::Extent2D,
) -> (vk::Offset2D, vk::Extent2D) {
    let px = |v: f32, most: u32| (v * pixels_per_point).round().clamp(0.0, most as f32) as u32;
    let (x0, y0) = (px(dock.min.x, extent.width), px(dock.min.y, extent.height));
    let (x1, y1) = (px(dock.max.x, extent.width), px(dock.max.y, extent.height));
    (
        vk::Offset2D {
            x: x0 as i32,
            y: y0 as i32,
        },
        vk::Extent2D {
            width: x1.saturating_sub(x0),
            height: y1.saturating_sub(y0),
        },
    )
}

/// `p` moved by `shift` points.
fn moved_by(p: &ClippedPrimitive, shift: egui::Vec2) -> ClippedPrimitive {
    let primitive = match &p.primitive {
        Primitive::Mesh(mesh) => {
            let mut mesh = mesh.clone();
            mesh.translate(shift);
            Primitive::Mesh(mesh)
        }
        other => other.clone(),
    };
    ClippedPrimitive {
        clip_rect: p.clip_rect.translate(shift),
        primitive,
    }
}

impl Drop for PanelRenderer {
    fn drop(&mut self) {
        // Frames that draw the panel are submitted by the window target; see "GPU lifetimes"
        // in `crate::gpu`. A lost device runs nothing more, so its error needs no handling.
        let _ = self.ctx.wait_idle("waiting for frames before teardown");
        // Its pipeline, textures and buffers go now, while `ctx` keeps the device.
        self.renderer = None;
        self.dock = None;
    }
}
