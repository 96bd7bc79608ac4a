//! A text panel drawn over the frame (the viewer's key list): 8×8 bitmap glyphs from font8x8,
//! each row's runs of lit pixels turned into quads in screen space.

use super::layout::OverlayVertex;
use super::overlay::OverlayBatch;
use crate::gpu::{Context, GpuError};
use ash::vk;
use glam::Mat4;
use std::sync::Arc;

const TEXT: [f32; 4] = [0.92, 0.92, 0.92, 1.0];
const PANEL: [f32; 4] = [0.004, 0.004, 0.006, 1.0];

/// A panel of text lines, one batch of quads per frame in flight.
pub struct TextOverlay {
    quads: OverlayBatch,
}

impl TextOverlay {
    /// A panel drawn into `color_format` passes; its buffers grow with the text.
    pub fn new(
        ctx: &Arc<Context>,
        color_format: vk::Format,
        in_flight: usize,
    ) -> Result<Self, GpuError> {
        Ok(Self {
            quads: OverlayBatch::new(
                ctx,
                "text overlay",
                "text",
                color_format,
                // Text is drawn on screen and in screenshots only, never multisampled.
                vk::SampleCountFlags::TYPE_1,
                vk::PrimitiveTopology::TRIANGLE_LIST,
                in_flight,
                0,
            )?,
        })
    }

    /// Lays `lines` out from the top-left corner of an `extent`-sized frame into frame `f`'s
    /// buffer, glyph pixels `scale` screen pixels wide, on a dark panel.
    pub fn update(
        &mut self,
        f: usize,
        lines: &[&str],
        extent: vk::Extent2D,
        scale: f32,
    ) -> Result<(), GpuError> {
        let quads = self.quads.vertices();
        let (w, h) = (extent.width.max(1) as f32, extent.height.max(1) as f32);
        let mut quad = |x0: f32, y0: f32, x1: f32, y1: f32, color: [f32; 4]| {
            // Pixels to Vulkan's normalised device coordinates (y down).
            let p = |x: f32, y: f32| OverlayVertex {
                position: [2.0 * x / w - 1.0, 2.0 * y / h - 1.0, 0.0],
                color,
            };
            quads.extend([
                p(x0, y0),
                p(x1, y0),
                p(x1, y1),
                p(x0, y0),
                p(x1, y1),
                p(x0, y1),
            ]);
        };
        let glyph = 8.0 * scale;
        let line_height = glyph + 2.0 * scale;
        let margin = glyph;
        let columns = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f32;
        quad(
            margin * 0.5,
            margin * 0.5,
            margin * 1.5 + columns * glyph,
            margin * 1.5 + lines.len() as f32 * line_height,
            PANEL,
        );
        for (row, line) in lines.iter().enumerate() {
            for (column, c) in line.chars().enumerate() {
                let bitmap = font8x8::legacy::BASIC_LEGACY
                    .get(c as usize)
                    .copied()
                    .unwrap_or([0; 8]);
                let x = margin + column as f32 * glyph;
                let y = margin + row as f32 * line_height;
                for (gy, bits) in bitmap.iter().enumerate() {
                    // Runs of lit pixels (bit 0 is the leftmost) become one quad each.
                    let mut gx = 0;
                    while gx < 8 {
                        if bits & (1 << gx) == 0 {
                            gx += 1;
                            continue;
                        }
                        let start = gx;
                        while gx < 8 && bits & (1 << gx) != 0 {
                            gx += 1;
                        }
                        let top = y + gy as f32 * scale;
                        quad(
                            x + start as f32 * scale,
                            top,
                            x + gx as f32 * scale,
                            top + scale,
                            TEXT,
                        );
                    }
                }
            }
        }
        self.quads.upload(f)
    }

    /// Records frame `f`'s panel into a begun pass.
    pub fn draw(&self, cmd: vk::CommandBuffer, f: usize) {
        // Vertices are already in clip space.
        self.quads.draw(cmd, f, Mat4::IDENTITY);
    }
}
