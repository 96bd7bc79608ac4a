//! A stage: several models, each placed in the world as one instance or a crowd of them, each
//! instance with its own pose (posed on the CPU, or played on the GPU from a bake), drawn in
//! one pass; the instances the camera cannot see (by their joint-derived bounds this frame, or
//! a baked instance's box over its whole clip) are left out of the draws. `view`, `capture`,
//! `bench` and screenshots all draw through it.

use super::camera::{animated_points, bounds};
use super::crowd::{animate, ClipTime, Crowd, StageTimes};
use super::cull::outside_view;
use super::palette::JointRows;
use super::{
    Animation, FrameView, HeatMap, SceneRenderer, Shot, SkeletonOverlay, SkinSetup, Skinning,
};
use crate::anim::{Aabb, Pose, SkinningMethod, WeightOverride};
use crate::gpu::{Context, GpuError};
use crate::model::Model;
use ash::vk;
use glam::{Mat4, Vec3};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// One model on the stage: a single instance or a crowd.
pub struct Actor {
    pub model: Model,
    /// One per instance; the first is the one the skeleton overlay shows.
    poses: Vec<Pose>,
    /// Model space to world (of the crowd's centre).
    pub placement: Mat4,
    /// Bounds of one instance over the clip being played, in model space.
    pub bounds: (Vec3, Vec3),
    /// One instance's skinned vertices over the clip being played (thinned, see
    /// [`animated_points`]), in model space: what framing keeps in view.
    pub points: Vec<Vec3>,
    pub crowd: Crowd,
    /// Each instance's bounds as last animated, in model space before its grid offset: the
    /// model's node boxes placed by its pose (no vertex visited).
    pub instance_bounds: Vec<Aabb>,
    /// Baked, the clip [`Actor::instance_bounds`] were made for (each instance's clip box).
    baked_bounds_clip: Option<Option<usize>>,
    /// How many instances the last [`Stage::prepare`] left to draw.
    pub drawn: u32,
    /// How long choosing them took (the frustum test of every instance's bounds).
    pub cull_time: Duration,
    /// Morph-target weights set by hand, in place of what the clip gives, on every instance.
    pub weight_overrides: Vec<WeightOverride>,
    renderer: SceneRenderer,
    skeleton: SkeletonOverlay,
}

impl Actor {
    /// The first instance's pose.
    pub fn pose(&self) -> &Pose {
        &self.poses[0]
    }

    /// Poses every instance for `to` (cross-faded from `fade`'s clip time by its weight; see
    /// [`Crowd::clip_time`] for what each instance plays) into the palettes of the next
    /// [`Stage::prepare`]. Baked, it only sets the clock the shaders play from `to` and poses
    /// nothing (a bake cannot cross-fade: `fade` is ignored); [`Actor::pose_first`] poses the
    /// first instance where the CPU needs its pose.
    pub fn animate(&mut self, to: ClipTime, fade: Option<(ClipTime, f32)>) -> StageTimes {
        if self.baked() {
            let started = Instant::now();
            if self.baked_bounds_clip != Some(to.0) {
                // No pose on the CPU: each instance is bounded by its clip's box over all times.
                for (i, b) in self.instance_bounds.iter_mut().enumerate() {
                    *b = self
                        .model
                        .bounds
                        .clip(self.crowd.clip_time(&self.model, i, to).0);
                }
                self.baked_bounds_clip = Some(to.0);
            }
            self.renderer.set_clock(to);
            return StageTimes {
                wall: started.elapsed(),
                ..StageTimes::default()
            };
        }
        animate(
            &self.model,
            &self.crowd,
            &self.renderer.palette,
            &mut self.poses,
            self.renderer.palettes.staging_mut(),
            &mut self.instance_bounds,
            to,
            fade,
            &self.weight_overrides,
        )
    }

    /// Whether the GPU plays this crowd from a bake, with no pose on the CPU.
    pub fn baked(&self) -> bool {
        self.renderer.setup.animation != Animation::Exact
    }

    /// Baked, poses the first instance on the CPU at the clock (what [`Actor::pose`] returns
    /// then: for the skeleton overlay, a camera on a node, read-outs); animated exactly, it is
    /// posed already and this does nothing.
    pub fn pose_first(&mut self) {
        if self.baked() {
            let (clip, time) = self.renderer.clock;
            let m = &self.model;
            self.poses[0].evaluate(&m.skeleton, &m.skins, &m.clips, clip, time);
        }
    }

    /// The first `instances` instances' skinned positions from frame `f`'s palettes as the GPU
    /// computes them (see [`SceneRenderer::read_back_positions`]), in model space plus each
    /// instance's grid offset.
    pub fn read_back_positions(&self, f: usize, instances: u32) -> Result<Vec<Vec3>, GpuError> {
        let view = FrameView {
            view_proj: Mat4::IDENTITY,
            camera: Vec3::Z,
            light_direction: Vec3::NEG_Y,
            plain: false,
            heat_map: None,
        };
        self.renderer
            .read_back_positions(f, &self.crowd, &view, instances)
    }

    /// Frame `f`'s palettes as its draws read them (see [`SceneRenderer::read_back_palettes`]):
    /// instance i's from entry `i × palette entries`.
    pub fn read_back_palettes(&self, f: usize) -> Result<Vec<JointRows>, GpuError> {
        self.renderer.read_back_palettes(f, &self.crowd)
    }

    /// Palette entries per instance.
    pub fn palette_entries(&self) -> usize {
        self.renderer.palette.len
    }

    /// How long decoding and uploading this model's images took.
    pub fn texture_upload(&self) -> Duration {
        self.renderer.texture_upload()
    }

    /// The bytes this model's animation keeps on the device ([`SceneRenderer::animation_bytes`]).
    pub fn animation_bytes(&self) -> u64 {
        self.renderer.animation_bytes()
    }

    /// Vertices skinned each frame (none when drawn in bind pose) and draw calls recorded for
    /// the meshes of every instance.
    pub fn workload(&self) -> (u64, u32) {
        let vertices = match self.renderer.setup.skinning {
            Skinning::None => 0,
            _ => super::drawn_vertices(&self.model) * self.crowd.count as u64,
        };
        (vertices, self.renderer.draw_calls(&self.crowd))
    }

    /// Instance 0's model space to world.
    pub fn model_to_world(&self) -> Mat4 {
        self.placement * self.crowd.centring()
    }

    /// Re-measures the points and bounds for `clip` (after a clip change).
    pub fn measure(&mut self, clip: Option<usize>) {
        (self.points, self.bounds) = measure(&self.model, clip);
    }

    /// [`Actor::points`] of the instances at the crowd's corners ([`Crowd::corners`]), in
    /// world space: points whose convex hull holds every instance's.
    pub fn world_points(&self) -> Vec<Vec3> {
        let to_world = self.model_to_world();
        self.crowd
            .corners()
            .into_iter()
            .flat_map(|i| {
                let offset = self.crowd.offset(i);
                self.points
                    .iter()
                    .map(move |&p| to_world.transform_point3(p + offset))
            })
            .collect()
    }

    /// World-space bounds of the placed box around every instance.
    pub fn world_bounds(&self) -> (Vec3, Vec3) {
        let (lo, hi) = self.crowd.bounds(self.bounds);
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

/// Skinned vertices of `model` over `clip`, and their bounds (a unit box without any).
fn measure(model: &Model, clip: Option<usize>) -> (Vec<Vec3>, (Vec3, Vec3)) {
    let points = animated_points(model, clip, 32);
    let bounds = bounds(&points).unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
    (points, bounds)
}

/// What the overlays show this frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct Overlays {
    pub skeleton: bool,
    /// With the skeleton: the bind pose beside it (where the inverse bind matrices put each
    /// joint).
    pub bind_pose: bool,
    /// The (actor, joint index in its first skin) highlighted in the skeleton overlay, when it
    /// is not the one the heat map shows.
    pub selected: Option<(usize, u32)>,
    /// Textures off: materials drawn with their factors alone.
    pub plain: bool,
    /// The bone-weight heat map, when shown: the (actor, joint index in its first skin) whose
    /// weights it shows, or none (no joint selected: every mesh drawn neutral).
    pub weights: Option<Option<(usize, u32)>>,
}

/// The heat map actor `n` is drawn with, while one is shown: the selected joint of its first
/// skin when it is the selected actor, no joint (every vertex neutral) otherwise.
fn heat_map(n: usize, overlays: Overlays) -> Option<HeatMap> {
    overlays.weights.map(|selected| HeatMap {
        joint: selected
            .filter(|&(actor, _)| actor == n)
            .map(|(_, joint)| (0, joint)),
    })
}

pub struct Stage {
    ctx: Arc<Context>,
    color_format: vk::Format,
    /// Samples per pixel of the passes it draws into.
    samples: vk::SampleCountFlags,
    in_flight: usize,
    setup: SkinSetup,
    pub actors: Vec<Actor>,
}

impl Stage {
    /// An empty stage drawing into `color_format` passes of `samples` samples per pixel, with
    /// `in_flight` frames of palettes, every model skinned and animated as `setup` says.
    pub fn new(
        ctx: &Arc<Context>,
        color_format: vk::Format,
        samples: vk::SampleCountFlags,
        in_flight: usize,
        setup: SkinSetup,
    ) -> Self {
        Self {
            ctx: ctx.clone(),
            color_format,
            samples,
            in_flight,
            setup,
            actors: Vec::new(),
        }
    }

    /// Adds `instances` of `model` (a crowd when more than one; `mixed_clips`: see [`Crowd`])
    /// at `placement`, or when `None`, to the right of the models already there (a gap of a
    /// tenth of the larger width), bounds measured over `clip`. Returns the warnings of images
    /// that could not be used (their materials fall back to their factors).
    pub fn add(
        &mut self,
        model: Model,
        placement: Option<Mat4>,
        clip: Option<usize>,
        instances: u32,
        mixed_clips: bool,
    ) -> Result<Vec<String>, GpuError> {
        // The CPU skinning every vertex at many times of the clip, and the uploads, pipelines
        // and mip chains of the renderer, need nothing of each other: they run side by side.
        let ((points, bounds), renderer) = rayon::join(
            || measure(&model, clip),
            || {
                SceneRenderer::new(
                    &self.ctx,
                    &model,
                    self.color_format,
                    self.samples,
                    self.setup,
                    Crowd::instance_count(instances),
                    self.in_flight,
                )
            },
        );
        let renderer = renderer?;
        let crowd = Crowd::new(instances, bounds, mixed_clips);
        let placement = placement.unwrap_or_else(|| match self.world_bounds() {
            None => Mat4::IDENTITY,
            Some((_, hi)) => {
                let (lo, top) = crowd.bounds(bounds);
                let width = self
                    .actors
                    .iter()
                    .map(|a| {
                        let (lo, hi) = a.crowd.bounds(a.bounds);
                        (hi - lo).max_element()
                    })
                    .fold(0.0, f32::max);
                let gap = 0.1 * width.max((top - lo).max_element());
                Mat4::from_translation(Vec3::new(hi.x + gap - lo.x, 0.0, 0.0))
            }
        });
        let skeleton = SkeletonOverlay::new(
            &self.ctx,
            &model,
            self.color_format,
            self.samples,
            self.in_flight,
        )?;
        let pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
        // Until the first animation, the box of the whole clip holds every instance.
        let instance_bounds = vec![model.bounds.clip(clip); crowd.count as usize];
        self.actors.push(Actor {
            poses: vec![pose; crowd.count as usize],
            model,
            placement,
            bounds,
            points,
            crowd,
            instance_bounds,
            baked_bounds_clip: None,
            drawn: crowd.count,
            cull_time: Duration::ZERO,
            weight_overrides: Vec::new(),
            renderer,
            skeleton,
        });
        Ok(self
            .actors
            .last()
            .expect("just added")
            .renderer
            .warnings()
            .to_vec())
    }

    /// Takes actor `n` off the stage (the GPU finishes with its buffers first).
    pub fn remove(&mut self, n: usize) {
        self.actors.remove(n);
    }

    /// Every actor's [`Actor::world_points`]: what framing the whole stage keeps in view.
    pub fn world_points(&self) -> Vec<Vec3> {
        self.actors.iter().flat_map(Actor::world_points).collect()
    }

    /// Instances the last [`Stage::prepare`] left to draw, and instances on the stage.
    pub fn drawn_instances(&self) -> (u32, u32) {
        self.actors
            .iter()
            .fold((0, 0), |(d, n), a| (d + a.drawn, n + a.crowd.count))
    }

    /// The union of every actor's world bounds.
    pub fn world_bounds(&self) -> Option<(Vec3, Vec3)> {
        self.actors
            .iter()
            .map(Actor::world_bounds)
            .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
    }

    /// A stage of the same models and poses drawing into single-sampled `color_format` passes
    /// (for screenshots).
    pub fn twin(&self, color_format: vk::Format, in_flight: usize) -> Result<Self, GpuError> {
        let one = vk::SampleCountFlags::TYPE_1;
        let mut twin = Self::new(&self.ctx, color_format, one, in_flight, self.setup);
        for a in &self.actors {
            let mut renderer = SceneRenderer::new(
                &self.ctx,
                &a.model,
                color_format,
                one,
                self.setup,
                a.crowd.count,
                in_flight,
            )?;
            renderer
                .palettes
                .staging_mut()
                .copy_from_slice(a.renderer.palettes.staging());
            renderer.set_clock(a.renderer.clock);
            let skeleton = SkeletonOverlay::new(&self.ctx, &a.model, color_format, one, in_flight)?;
            twin.actors.push(Actor {
                model: a.model.clone(),
                poses: a.poses.clone(),
                placement: a.placement,
                bounds: a.bounds,
                points: a.points.clone(),
                crowd: a.crowd,
                instance_bounds: a.instance_bounds.clone(),
                baked_bounds_clip: a.baked_bounds_clip,
                drawn: a.drawn,
                cull_time: a.cull_time,
                weight_overrides: a.weight_overrides.clone(),
                renderer,
                skeleton,
            });
        }
        Ok(twin)
    }

    /// Uploads frame `f`'s palettes as the actors were last animated (and writes the overlay
    /// lines, posing a baked actor's first instance for them); the GPU must be done with frame
    /// `f`. With `cull`, the world-to-clip-space matrix of the camera frame `f` is drawn with
    /// (its [`Shot::view_projection`] at the image's aspect), frame `f` draws only the instances
    /// whose bounds reach into its view (see [`Actor::drawn`]); without it, for an actor with a
    /// morph weight set by hand outside 0 to 1, or skinned by dual quaternions (which its bounds
    /// do not cover), every instance. Returns the time the palette uploads took (none for a
    /// bake).
    pub fn prepare(
        &mut self,
        f: usize,
        overlays: Overlays,
        cull: Option<Mat4>,
    ) -> Result<Duration, GpuError> {
        let mut upload = Duration::ZERO;
        for (n, a) in self.actors.iter_mut().enumerate() {
            if !a.baked() {
                let started = Instant::now();
                a.renderer.palettes.upload(f)?;
                upload += started.elapsed();
            }
            let started = Instant::now();
            // The node boxes hold linear blends of morph weights between 0 and 1 (and those the
            // clips reach); a weight typed in beyond them may move vertices outside, and a dual
            // quaternion blend swings a vertex along an arc that may leave every box, so then
            // nothing is culled.
            let boxes_hold = a.renderer.setup.method == SkinningMethod::Linear
                && a.weight_overrides
                    .iter()
                    .all(|o| (0.0..=1.0).contains(&o.weight));
            a.drawn = match cull.filter(|_| boxes_hold) {
                Some(view_proj) => {
                    let clip_from_model = view_proj * a.model_to_world();
                    let (bounds, crowd) = (&a.instance_bounds, a.crowd);
                    a.renderer.set_drawn(f, |i| {
                        let placed = bounds[i as usize].offset(crowd.offset(i));
                        !outside_view(&clip_from_model, &placed)
                    })?
                }
                None => a.renderer.set_drawn(f, |_| true)?,
            };
            a.cull_time = started.elapsed();
            if overlays.skeleton {
                a.pose_first();
                let size = 0.012 * (a.bounds.1 - a.bounds.0).length();
                let selected = match overlays.weights.flatten().or(overlays.selected) {
                    Some((actor, joint)) if actor == n => a
                        .model
                        .skins
                        .first()
                        .and_then(|s| s.joints.get(joint as usize))
                        .copied(),
                    _ => None,
                };
                a.skeleton
                    .update(f, &a.model, &a.poses[0], size, selected, overlays.bind_pose)?;
            }
        }
        Ok(upload)
    }

    /// Records what frame `f` runs before its pass (the compute path's skinning).
    pub fn record_before_pass(&self, cmd: vk::CommandBuffer, f: usize, overlays: Overlays) {
        for (n, a) in self.actors.iter().enumerate() {
            a.renderer
                .record_before_pass(cmd, f, &a.crowd, heat_map(n, overlays));
        }
    }

    /// Records frame `f`'s draws, seen by `camera`, into a pass begun after
    /// [`Stage::record_before_pass`].
    pub fn draw(
        &self,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        f: usize,
        camera: &Shot,
        overlays: Overlays,
    ) {
        let view_proj = camera.view_projection(extent.width as f32 / extent.height.max(1) as f32);
        let views: Vec<FrameView> = self
            .actors
            .iter()
            .enumerate()
            .map(|(n, a)| FrameView {
                view_proj: view_proj * a.model_to_world(),
                camera: a.model_to_world().inverse().transform_point3(camera.eye()),
                light_direction: camera.light_direction(),
                plain: overlays.plain,
                heat_map: heat_map(n, overlays),
            })
            .collect();
        for (a, view) in self.actors.iter().zip(&views) {
            a.renderer.draw(cmd, extent, f, &a.crowd, view);
        }
        if overlays.skeleton {
            for (a, view) in self.actors.iter().zip(&views) {
                a.skeleton.draw(cmd, f, view.view_proj);
            }
        }
    }
}
