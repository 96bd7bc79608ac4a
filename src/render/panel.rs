//! The viewer's panel on the GPU: egui's tessellated output recorded by egui-ash-renderer into
//! the window's pass after the scene, with egui's textures uploaded and freed inside the rule
//! of frames in flight. Owns the egui renderer (its pipeline, textures and per-frame vertex
//! buffers, allocated through the context's shared allocator) and the pool its uploads use.
//! Knows nothing of what the panel shows or of the window's events.

use super::pass::DEPTH_FORMAT;
use crate::gpu::{CommandPool, Context, GpuError, PerFrame};
use ash::vk;
use egui::{ClippedPrimitive, TextureId, TexturesDelta};
use egui_ash_renderer::allocator::GpuAllocator;
use egui_ash_renderer::{DynamicRendering, Options, RenderMode, Renderer};
use std::sync::Arc;

/// Draws egui output into passes of one colour format.
pub struct PanelRenderer {
    ctx: Arc<Context>,
    /// `None` only while dropping: it must go before the context it was made from.
    renderer: Option<Renderer<GpuAllocator>>,
    uploads: CommandPool,
    /// The textures egui let go of in each slot's last frame: that frame may still draw with
    /// them, so they are freed when the slot comes round again, after its fence.
    released: PerFrame<Vec<TextureId>>,
}

fn failed(what: &str) -> impl Fn(egui_ash_renderer::RendererError) -> GpuError + '_ {
    move |e| GpuError::Unsupported(format!("{what}: {e}"))
}

impl PanelRenderer {
    /// A renderer drawing into passes of `color_format` (and [`DEPTH_FORMAT`], untested and
    /// unwritten) for `in_flight` frames.
    pub fn new(
        ctx: &Arc<Context>,
        color_format: vk::Format,
        in_flight: usize,
    ) -> Result<Self, GpuError> {
        let srgb = matches!(
            color_format,
            vk::Format::B8G8R8A8_SRGB | vk::Format::R8G8B8A8_SRGB
        );
        let renderer = Renderer::with_gpu_allocator(
            ctx.shared_allocator(),
            ctx.device.clone(),
            RenderMode::DynamicRendering(DynamicRendering {
                color_attachment_format: color_format,
                depth_attachment_format: Some(DEPTH_FORMAT),
                stencil_attachment_format: None,
            }),
            Options {
                in_flight_frames: in_flight,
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
            released: PerFrame::new(in_flight, |_| Ok::<_, GpuError>(Vec::new()))?,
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

    /// Records `primitives` (egui's tessellated shapes, `pixels_per_point` pixels to a point)
    /// over an `extent`-sized target, into a pass begun by the window target, after the
    /// scene; at most once a frame. The renderer writes one of its vertex buffers per frame in
    /// flight, in turn, on each call: drawn once a frame at most, the buffer it writes was last
    /// drawn from at least that many frames ago, which the caller waited for.
    pub fn draw(
        &mut self,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        pixels_per_point: f32,
        primitives: &[ClippedPrimitive],
    ) -> Result<(), GpuError> {
        self.renderer()
            .cmd_draw(cmd, extent, pixels_per_point, primitives)
            .map_err(failed("recording the panel"))
    }
}

impl Drop for PanelRenderer {
    fn drop(&mut self) {
        // Frames that draw the panel are submitted by the window target; see "GPU lifetimes"
        // in `crate::gpu`. A lost device runs nothing more, so its error needs no handling.
        let _ = self.ctx.wait_idle("waiting for frames before teardown");
        // Its pipeline, textures and buffers go now, while `ctx` keeps the device.
        self.renderer = None;
    }
}
