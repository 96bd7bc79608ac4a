//! A stage: several models, each placed in the world with its own pose, drawn in one pass.
//! `view`, `capture` and screenshots all draw through it.

use super::{animated_bounds, FrameView, PaletteRing, SceneRenderer, SkeletonOverlay};
use crate::anim::Pose;
use crate::gpu::{Context, GpuError};
use crate::model::Model;
use ash::vk;
use glam::{Mat4, Vec3};
use std::sync::Arc;

/// One model on the stage.
pub struct Actor {
    pub model: Model,
    pub pose: Pose,
    /// Model space to world.
    pub placement: Mat4,
    /// Bounds over the clip being played, in model space.
    pub bounds: (Vec3, Vec3),
    renderer: SceneRenderer,
    palettes: PaletteRing,
    skeleton: SkeletonOverlay,
}

impl Actor {
    /// Re-measures the bounds for `clip` (after a clip change).
    pub fn measure(&mut self, clip: Option<usize>) {
        self.bounds = animated_bounds(&self.model, clip, 32);
    }

    /// World-space bounds of the placed box.
    pub fn world_bounds(&self) -> (Vec3, Vec3) {
        let (lo, hi) = self.bounds;
        (0..8).fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(a, b), i| {
                let corner = Vec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                );
                let p = self.placement.transform_point3(corner);
                (a.min(p), b.max(p))
            },
        )
    }
}

/// What the overlays show this frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct Overlays {
    pub skeleton: bool,
    /// (actor, joint index in its first skin) whose weights are shown as a heat map.
    pub weights: Option<(usize, u32)>,
}

pub struct Stage {
    ctx: Arc<Context>,
    color_format: vk::Format,
    in_flight: usize,
    pub actors: Vec<Actor>,
}

impl Stage {
    pub fn new(ctx: &Arc<Context>, color_format: vk::Format, in_flight: usize) -> Self {
        Self {
            ctx: ctx.clone(),
            color_format,
            in_flight,
            actors: Vec::new(),
        }
    }

    /// Adds `model` at `placement`, or when `None`, to the right of the models already there
    /// (a gap of a tenth of the larger width), bounds measured over `clip`.
    pub fn add(
        &mut self,
        model: Model,
        placement: Option<Mat4>,
        clip: Option<usize>,
    ) -> Result<(), GpuError> {
        let bounds = animated_bounds(&model, clip, 32);
        let placement = placement.unwrap_or_else(|| match self.world_bounds() {
            None => Mat4::IDENTITY,
            Some((_, hi)) => {
                let width = self
                    .actors
                    .iter()
                    .map(|a| (a.bounds.1 - a.bounds.0).max_element())
                    .fold(0.0, f32::max);
                let gap = 0.1 * width.max((bounds.1 - bounds.0).max_element());
                Mat4::from_translation(Vec3::new(hi.x + gap - bounds.0.x, 0.0, 0.0))
            }
        });
        let renderer = SceneRenderer::new(&self.ctx, &model, self.color_format)?;
        let palettes = PaletteRing::new(&self.ctx, &renderer, self.in_flight)?;
        let skeleton = SkeletonOverlay::new(&self.ctx, &model, self.color_format, self.in_flight)?;
        let pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
        self.actors.push(Actor {
            model,
            pose,
            placement,
            bounds,
            renderer,
            palettes,
            skeleton,
        });
        Ok(())
    }

    /// The union of every actor's world bounds.
    pub fn world_bounds(&self) -> Option<(Vec3, Vec3)> {
        self.actors
            .iter()
            .map(Actor::world_bounds)
            .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
    }

    /// A stage of the same models and poses drawing into `color_format` (for screenshots).
    pub fn twin(&self, color_format: vk::Format, in_flight: usize) -> Result<Self, GpuError> {
        let mut twin = Self::new(&self.ctx, color_format, in_flight);
        for a in &self.actors {
            let renderer = SceneRenderer::new(&self.ctx, &a.model, color_format)?;
            let palettes = PaletteRing::new(&self.ctx, &renderer, in_flight)?;
            let skeleton = SkeletonOverlay::new(&self.ctx, &a.model, color_format, in_flight)?;
            twin.actors.push(Actor {
                model: a.model.clone(),
                pose: a.pose.clone(),
                placement: a.placement,
                bounds: a.bounds,
                renderer,
                palettes,
                skeleton,
            });
        }
        Ok(twin)
    }

    /// Writes frame `f`'s palettes (and overlay lines) from the actors' poses; the GPU must be
    /// done with frame `f`.
    pub fn prepare(&mut self, f: usize, overlays: Overlays) -> Result<(), GpuError> {
        for (n, a) in self.actors.iter_mut().enumerate() {
            a.palettes.update(f, &a.renderer, &a.pose)?;
            if overlays.skeleton {
                let size = 0.012 * (a.bounds.1 - a.bounds.0).length();
                let selected = match overlays.weights {
                    Some((actor, joint)) if actor == n => a
                        .model
                        .skins
                        .first()
                        .and_then(|s| s.joints.get(joint as usize))
                        .copied(),
                    _ => None,
                };
                a.skeleton.update(f, &a.model, &a.pose, size, selected)?;
            }
        }
        Ok(())
    }

    /// Records frame `f`'s draws into a begun pass.
    pub fn draw(
        &self,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        f: usize,
        view_proj: Mat4,
        light_direction: Vec3,
        overlays: Overlays,
    ) {
        let views: Vec<FrameView> = self
            .actors
            .iter()
            .enumerate()
            .map(|(n, a)| FrameView {
                view_proj: view_proj * a.placement,
                light_direction,
                weights_of: match overlays.weights {
                    Some((actor, joint)) if actor == n => Some((0, joint)),
                    // Everything else is neutral while weights are shown.
                    Some(_) => Some((u32::MAX, 0)),
                    None => None,
                },
            })
            .collect();
        for (a, view) in self.actors.iter().zip(&views) {
            a.renderer.draw(cmd, extent, a.palettes.set(f), view);
        }
        if overlays.skeleton {
            for (a, view) in self.actors.iter().zip(&views) {
                a.skeleton.draw(cmd, f, view.view_proj);
            }
        }
    }
}
