//! Frame profiling: a crowd of one model drawn offscreen by one skinning path, warm-up frames
//! first, then timed batches of frames in flight overlapping as in a real frame loop, with
//! every timed frame's animation stages timed on the CPU and its passes timed on the GPU
//! (several configurations live side by side so that their batches can take turns); and the
//! animation step alone ([`animation_step`]), which needs no device.
//!
//! Owns the measurement loops and what one frame's samples are, and reads a configuration's
//! skinned positions back between its batches ([`Profiler::read_back`]). Summarises, reports
//! and prints nothing: the caller turns the samples into statistics.

use crate::anim::{LoopMode, Playback, Pose};
use crate::gpu::{Context, GpuError, GpuTimer};
use crate::model::Model;
use crate::render::{
    Crowd, Framing, Offscreen, Overlays, Shot, SkinSetup, Skinning, Stage, FRAMES_IN_FLIGHT,
    OFFSCREEN_FORMAT,
};
use ash::vk;
use glam::Vec3;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// GPU timestamps per frame: start, after the work before the pass (a palette bake's mix,
/// compute skinning), after the pass.
const MARKS: u32 = 3;
const BACKGROUND: [f32; 4] = [0.03, 0.03, 0.04, 1.0];
/// Clip time advances as if frames came at this rate, whatever the real frame rate.
const CLIP_FPS: f32 = 60.0;

/// One configuration to measure.
#[derive(Clone, Copy, Debug)]
pub struct ProfileJob<'a> {
    pub model: &'a Model,
    /// Index of the clip played in `model.clips`; `None` for a model without clips.
    pub clip: Option<usize>,
    /// Instances in the crowd.
    pub instances: u32,
    /// Instance i plays the clip i places after `clip`.
    pub mixed_clips: bool,
    /// The skinning path and method.
    pub setup: SkinSetup,
    /// Image width and height in pixels.
    pub size: (u32, u32),
    /// Frames drawn before measuring (shader compilation, caches).
    pub warmup: u32,
    /// Frames measured.
    pub frames: u32,
    /// Textures off: materials drawn with their factors alone.
    pub plain: bool,
    /// Draw only the instances whose bounds the camera sees (else every instance).
    pub cull: bool,
    /// How far the camera is moved to the right of the crowd it frames, as a share of the
    /// image's width (0.5: about half the crowd off screen).
    pub pan: f32,
}

/// Every measured frame's times in milliseconds, one entry per frame in each series. The GPU
/// series are empty when the device cannot time its queue.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameSamples {
    /// When each frame started on the CPU (after waiting for its slot), for laying frames out
    /// on one clock.
    pub start: Vec<Instant>,
    /// Start of one frame to the start of the next, frames in flight overlapping.
    pub frame: Vec<f64>,
    /// CPU time of sampling the clips, summed over the threads that ran it.
    pub sample: Vec<f64>,
    /// CPU time of local-to-world, summed over threads.
    pub hierarchy: Vec<f64>,
    /// CPU time of the joint palettes, summed over threads.
    pub palette: Vec<f64>,
    /// CPU time of every instance's bounds from its pose, summed over threads.
    pub bounds: Vec<f64>,
    /// Wall time of the whole animation step (all stages, all threads).
    pub animate_wall: Vec<f64>,
    /// Choosing the instances in view (the frustum test of every instance's bounds).
    pub cull: Vec<f64>,
    /// Instances drawn (the rest culled).
    pub drawn: Vec<f64>,
    /// Copying the palettes into the frame's GPU buffer.
    pub upload: Vec<f64>,
    /// Recording and submitting the frame's commands.
    pub record: Vec<f64>,
    /// Waiting, at the frame's end, for the GPU to finish the frame that last used the next
    /// frame's slot.
    pub wait: Vec<f64>,
    /// GPU time of the work before the pass (a palette bake's mix, compute skinning); 0 where
    /// there is none.
    pub gpu_compute: Vec<f64>,
    /// GPU time of the render pass.
    pub gpu_pass: Vec<f64>,
    /// GPU time of the whole frame.
    pub gpu_total: Vec<f64>,
}

impl FrameSamples {
    fn with_capacity(frames: usize) -> Self {
        let series = || Vec::with_capacity(frames);
        Self {
            start: Vec::with_capacity(frames),
            frame: series(),
            sample: series(),
            hierarchy: series(),
            palette: series(),
            bounds: series(),
            animate_wall: series(),
            cull: series(),
            drawn: series(),
            upload: series(),
            record: series(),
            wait: series(),
            gpu_compute: series(),
            gpu_pass: series(),
            gpu_total: series(),
        }
    }
}

/// What measuring one configuration found.
#[derive(Clone, Debug)]
pub struct Profile {
    /// Uploading the model's images (decoded at import), once, before the first frame.
    pub texture_upload: Duration,
    /// The bytes the crowd's animation keeps on the device (palettes per frame in flight, the
    /// bake, the compute path's skinned vertices).
    pub animation_bytes: u64,
    pub samples: FrameSamples,
    /// How many of `samples.frame` each measured batch added, in the order they ran.
    pub batches: Vec<usize>,
}

/// One configuration set up to be measured: its crowd uploaded, its camera framed and its own
/// offscreen target, so that several can be measured in turn, a batch of frames each, and drift
/// of the machine's speed falls on all of them alike.
pub struct Profiler<'a> {
    ctx: Arc<Context>,
    job: ProfileJob<'a>,
    stage: Stage,
    timer: Option<GpuTimer>,
    target: Offscreen,
    camera: Shot,
    overlays: Overlays,
    /// Length of the clip played, in seconds; 0 without one.
    duration: f32,
    /// Frames drawn so far, warm-up included: the clip time of the next one.
    drawn: u32,
    texture_upload: Duration,
    samples: FrameSamples,
    batches: Vec<usize>,
}

impl<'a> Profiler<'a> {
    /// Uploads `job`'s crowd and draws its `job.warmup` frames. `warn` hears the model's
    /// warnings (images it could not use); `step` is called after each warm-up frame.
    pub fn new(
        ctx: &Arc<Context>,
        job: ProfileJob<'a>,
        warn: impl FnOnce(&[String]),
        step: impl FnMut(),
    ) -> Result<Self, GpuError> {
        let (width, height) = job.size;
        let aspect = width as f32 / height as f32;
        let mut stage = Stage::new(
            ctx,
            OFFSCREEN_FORMAT,
            vk::SampleCountFlags::TYPE_1,
            FRAMES_IN_FLIGHT,
            job.setup,
        );
        let warnings = stage.add(
            job.model.clone(),
            None,
            job.clip,
            job.instances,
            job.mixed_clips,
        )?;
        warn(&warnings);
        let texture_upload = stage.actors[0].texture_upload();
        let mut camera = Framing {
            pitch: 25.0,
            ..Framing::default()
        }
        .camera(&stage.world_points(), aspect);
        camera.pan(glam::Vec2::new(-job.pan * width as f32, 0.0), height);
        let camera = camera.shot();
        let mut profiler = Self {
            camera,
            timer: GpuTimer::new(ctx, FRAMES_IN_FLIGHT, MARKS)?,
            overlays: Overlays {
                plain: job.plain,
                ..Overlays::default()
            },
            target: Offscreen::new(ctx, vk::Extent2D { width, height }, FRAMES_IN_FLIGHT, 1)?,
            duration: job.clip.map_or(0.0, |c| job.model.clips[c].duration()),
            stage,
            ctx: ctx.clone(),
            job,
            drawn: 0,
            texture_upload,
            samples: FrameSamples::with_capacity(job.frames as usize),
            batches: Vec::new(),
        };
        profiler.draw(job.warmup, false, step)?;
        Ok(profiler)
    }

    /// Draws and times a batch of `frames` frames. The batch starts with the GPU idle, so its
    /// first frames in flight fill the queue untimed; it ends with every frame finished.
    /// `step` is called after each timed frame is drawn.
    pub fn measure(&mut self, frames: u32, step: impl FnMut()) -> Result<(), GpuError> {
        let before = self.samples.frame.len();
        self.draw(frames, true, step)?;
        self.batches.push(self.samples.frame.len() - before);
        Ok(())
    }

    /// The first `instances` instances' skinned positions at clip time `time` of the clip
    /// played, as this configuration's renderer computes them
    /// ([`crate::render::Actor::read_back_positions`]), with the crowd they belong to. The
    /// frame is prepared with every instance drawn, culled or not; called between batches, it
    /// adds no sample and moves no frame's clock.
    pub fn read_back(&mut self, time: f32, instances: u32) -> Result<(Vec<Vec3>, Crowd), GpuError> {
        let actor = &mut self.stage.actors[0];
        actor.animate((self.job.clip, time), None);
        let crowd = actor.crowd;
        // Every frame of the last batch has finished, so slot 0 is free.
        self.stage.prepare(0, self.overlays, None)?;
        Ok((
            self.stage.actors[0].read_back_positions(0, instances)?,
            crowd,
        ))
    }

    /// Every measured frame's samples, with what it created gone and the validation checked.
    pub fn finish(self) -> Result<Profile, GpuError> {
        let ctx = self.ctx.clone();
        let profile = Profile {
            texture_upload: self.texture_upload,
            animation_bytes: self.stage.actors[0].animation_bytes(),
            samples: self.samples,
            batches: self.batches,
        };
        drop((self.target, self.timer, self.stage));
        ctx.check_validation()?;
        Ok(profile)
    }

    /// Draws `frames` frames, frames in flight overlapping, then waits for the last. Timed
    /// (`measured`), it first draws as many untimed frames as are in flight, so that every
    /// timed frame waits for an earlier one as in a running frame loop.
    fn draw(
        &mut self,
        frames: u32,
        measured: bool,
        mut step: impl FnMut(),
    ) -> Result<(), GpuError> {
        let in_flight = FRAMES_IN_FLIGHT as u32;
        let lead = if measured && frames > 0 { in_flight } else { 0 };
        let total = lead + frames;
        let base = self.drawn;
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let mut frame_start = Instant::now();
        // Frame j of the batch draws in slot (base + j) % in_flight; its GPU times are read when
        // that slot comes round again, at step j + in_flight, which the last frames reach after
        // the loop has stopped drawing.
        for j in 0..total + in_flight {
            let slot = ((base + j) % in_flight) as usize;
            let waiting = Instant::now();
            self.target.wait(slot)?;
            let waited = waiting.elapsed();
            if measured && j >= in_flight + lead {
                let marks = self
                    .timer
                    .as_ref()
                    .map(|t| t.read(slot))
                    .transpose()?
                    .flatten();
                if let Some(marks) = marks {
                    // Other paths record nothing between the first two marks.
                    let compute = if self.job.setup.skinning == Skinning::Compute {
                        marks[1]
                    } else {
                        0.0
                    };
                    self.samples.gpu_compute.push(compute * 1e-6);
                    self.samples.gpu_pass.push((marks[2] - marks[1]) * 1e-6);
                    self.samples.gpu_total.push(marks[2] * 1e-6);
                }
            }
            let now = Instant::now();
            if measured && j > lead && j <= total {
                self.samples.frame.push(ms(now - frame_start));
                self.samples.wait.push(ms(waited));
            }
            frame_start = now;
            if j >= total {
                continue;
            }
            let t = (base + j) as f32 / CLIP_FPS;
            let t = if self.duration > 0.0 {
                t % self.duration
            } else {
                0.0
            };
            let times = self.stage.actors[0].animate((self.job.clip, t), None);
            let (width, height) = self.job.size;
            let cull = self.job.cull.then(|| {
                self.camera
                    .view_projection(width as f32 / height.max(1) as f32)
            });
            let upload = self.stage.prepare(slot, self.overlays, cull)?;
            let recording = Instant::now();
            let (stage, timer, camera, overlays) =
                (&self.stage, &self.timer, &self.camera, self.overlays);
            self.target.draw(
                slot,
                BACKGROUND,
                false,
                |cmd| {
                    if let Some(timer) = timer {
                        timer.reset(cmd, slot);
                        timer.mark(cmd, slot, 0);
                    }
                    stage.record_before_pass(cmd, slot, overlays);
                    if let Some(timer) = timer {
                        timer.mark(cmd, slot, 1);
                    }
                },
                |cmd, extent| {
                    stage.draw(cmd, extent, slot, camera, overlays);
                    if let Some(timer) = timer {
                        timer.mark(cmd, slot, 2);
                    }
                },
            )?;
            if measured && j >= lead {
                self.samples.start.push(now);
                self.samples.sample.push(ms(times.sample));
                self.samples.hierarchy.push(ms(times.hierarchy));
                self.samples.palette.push(ms(times.palette));
                self.samples.bounds.push(ms(times.bounds));
                self.samples.cull.push(ms(self.stage.actors[0].cull_time));
                self.samples.drawn.push(self.stage.actors[0].drawn as f64);
                self.samples.animate_wall.push(ms(times.wall));
                self.samples.upload.push(ms(upload));
                self.samples.record.push(ms(recording.elapsed()));
            }
            if !measured || j >= lead {
                step();
            }
        }
        self.drawn = base + total;
        Ok(())
    }
}

/// The animation step alone, as the CPU runs it for a crowd: no device, no drawing.
#[derive(Clone, Copy, Debug)]
pub struct AnimationJob<'a> {
    pub model: &'a Model,
    /// Index of the clip every character plays in `model.clips`.
    pub clip: usize,
    /// Characters, each with its own [`Pose`] and [`Playback`] clock.
    pub characters: u32,
    /// Threads the characters are split over each frame; 1 runs them on the calling thread.
    pub threads: usize,
    /// Frames run before measuring (caches, branch predictors, cursors settled).
    pub warmup: u32,
    /// Frames measured.
    pub frames: u32,
}

/// Runs `job.warmup + job.frames` frames of `job` and returns the wall time of each of the last
/// `job.frames`, in nanoseconds, for all characters together. Per frame every character
/// advances its own looping clock by 1/60 s and evaluates its pose at the clock's time: sample,
/// local to world, palette ([`Pose::evaluate`]). Character i starts at the fraction
/// `frac(i × 0.618…)` of the clip (the golden-ratio sequence), so the characters sit at spread
/// phases and read different keys. Allocates only before the first frame.
pub fn animation_step(job: &AnimationJob) -> Result<Vec<f64>, rayon::ThreadPoolBuildError> {
    use rayon::prelude::*;
    let model = job.model;
    let duration = model.clips[job.clip].duration();
    let mut characters: Vec<(Pose, Playback)> = (0..job.characters)
        .map(|i| {
            let mut clock = Playback::new(duration, LoopMode::Loop);
            clock.seek((i as f64 * 0.618_033_988_7).fract() as f32 * duration);
            let pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
            (pose, clock)
        })
        .collect();
    let step = |(pose, clock): &mut (Pose, Playback)| {
        clock.advance(1.0 / CLIP_FPS);
        pose.evaluate(
            &model.skeleton,
            &model.skins,
            &model.clips,
            Some(job.clip),
            clock.clip_time(),
        );
    };
    let pool = (job.threads > 1)
        .then(|| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(job.threads)
                .build()
        })
        .transpose()?;
    let per_thread = characters.len().div_ceil(job.threads.max(1)).max(1);
    let mut frame_ns = Vec::with_capacity(job.frames as usize);
    for i in 0..job.warmup + job.frames {
        let start = Instant::now();
        match &pool {
            None => characters.iter_mut().for_each(step),
            Some(pool) => pool.install(|| {
                characters
                    .par_chunks_mut(per_thread)
                    .for_each(|chunk| chunk.iter_mut().for_each(step))
            }),
        }
        let elapsed = start.elapsed();
        if i >= job.warmup {
            frame_ns.push(elapsed.as_secs_f64() * 1e9);
        }
    }
    std::hint::black_box(&characters);
    Ok(frame_ns)
}
