//! Frame profiling: a crowd of one model drawn offscreen by one skinning path, warm-up frames
//! first, frames in flight overlapping as in a real frame loop, with every measured frame's
//! animation stages timed on the CPU and its passes timed on the GPU.
//!
//! Owns the measurement loop and what one frame's samples are. Summarises, reports and prints
//! nothing: the caller turns the samples into statistics.

use crate::gpu::{Context, GpuError, GpuTimer};
use crate::model::Model;
use crate::render::{
    Camera, Offscreen, Overlays, Skinning, Stage, FRAMES_IN_FLIGHT, OFFSCREEN_FORMAT,
};
use ash::vk;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// GPU timestamps per frame: start, after the work before the pass (compute skinning), after
/// the pass.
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
    pub skinning: Skinning,
    /// Image width and height in pixels.
    pub size: (u32, u32),
    /// Frames drawn before measuring (shader compilation, caches).
    pub warmup: u32,
    /// Frames measured.
    pub frames: u32,
    /// Textures off: materials drawn with their factors alone.
    pub plain: bool,
}

/// Every measured frame's times in milliseconds, one entry per frame in each series. The GPU
/// series are empty when the device cannot time its queue.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameSamples {
    /// Start of one frame to the start of the next, frames in flight overlapping.
    pub frame: Vec<f64>,
    /// CPU time of sampling the clips, summed over the threads that ran it.
    pub sample: Vec<f64>,
    /// CPU time of local-to-world, summed over threads.
    pub hierarchy: Vec<f64>,
    /// CPU time of the joint palettes, summed over threads.
    pub palette: Vec<f64>,
    /// Wall time of the whole animation step (all stages, all threads).
    pub animate_wall: Vec<f64>,
    /// Copying the palettes into the frame's GPU buffer.
    pub upload: Vec<f64>,
    /// Recording and submitting the frame's commands.
    pub record: Vec<f64>,
    /// GPU time of the compute skinning pass; 0 on the other paths.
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
            frame: series(),
            sample: series(),
            hierarchy: series(),
            palette: series(),
            animate_wall: series(),
            upload: series(),
            record: series(),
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
    pub samples: FrameSamples,
}

/// Draws `job.warmup + job.frames` frames of `job`'s crowd and times the last `job.frames`.
/// `warn` hears the model's warnings (images it could not use) before the first frame; `step`
/// is called after each frame is drawn, warm-up included. Checks for validation errors once
/// everything it created is gone.
pub fn measure(
    ctx: &Arc<Context>,
    job: &ProfileJob,
    warn: impl FnOnce(&[String]),
    mut step: impl FnMut(),
) -> Result<Profile, GpuError> {
    let (width, height) = job.size;
    let aspect = width as f32 / height as f32;
    let mut stage = Stage::new(ctx, OFFSCREEN_FORMAT, FRAMES_IN_FLIGHT, Some(job.skinning));
    let warnings = stage.add(
        job.model.clone(),
        None,
        job.clip,
        job.instances,
        job.mixed_clips,
    )?;
    warn(&warnings);
    let texture_upload = stage.actors[0].texture_upload();
    let (lo, hi) = stage.world_bounds().expect("one actor");
    let camera = Camera::framing(lo, hi, aspect, 30.0, 25.0);
    let timer = GpuTimer::new(ctx, FRAMES_IN_FLIGHT, MARKS)?;
    let overlays = Overlays {
        plain: job.plain,
        ..Overlays::default()
    };
    let mut target = Offscreen::new(ctx, vk::Extent2D { width, height }, FRAMES_IN_FLIGHT)?;
    let duration = job.clip.map_or(0.0, |c| job.model.clips[c].duration());
    let total = job.warmup + job.frames;
    let mut samples = FrameSamples::with_capacity(job.frames as usize);
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let mut frame_start = Instant::now();
    // Frames i and i + 1 are in flight together; frame i's GPU times are read when its slot
    // comes round again.
    for i in 0..total + FRAMES_IN_FLIGHT as u32 {
        let slot = i as usize % FRAMES_IN_FLIGHT;
        target.wait(slot)?;
        // The frame that last used this slot was frame i - FRAMES_IN_FLIGHT.
        if i >= FRAMES_IN_FLIGHT as u32 {
            let previous = i - FRAMES_IN_FLIGHT as u32;
            let marks = timer.as_ref().map(|t| t.read(slot)).transpose()?.flatten();
            if let (Some(marks), true) = (marks, previous >= job.warmup) {
                // Other paths record nothing between the first two marks.
                let compute = if job.skinning == Skinning::Compute {
                    marks[1]
                } else {
                    0.0
                };
                samples.gpu_compute.push(compute * 1e-6);
                samples.gpu_pass.push((marks[2] - marks[1]) * 1e-6);
                samples.gpu_total.push(marks[2] * 1e-6);
            }
        }
        let now = Instant::now();
        if i > job.warmup && i <= total {
            samples.frame.push(ms(now - frame_start));
        }
        frame_start = now;
        if i >= total {
            continue;
        }
        let t = i as f32 / CLIP_FPS;
        let t = if duration > 0.0 { t % duration } else { 0.0 };
        let times = stage.actors[0].animate((job.clip, t), None);
        let upload = stage.prepare(slot, overlays)?;
        let recording = Instant::now();
        target.draw(
            slot,
            BACKGROUND,
            false,
            |cmd| {
                if let Some(timer) = &timer {
                    timer.reset(cmd, slot);
                    timer.mark(cmd, slot, 0);
                }
                stage.record_before_pass(cmd, slot, overlays);
                if let Some(timer) = &timer {
                    timer.mark(cmd, slot, 1);
                }
            },
            |cmd, extent| {
                stage.draw(cmd, extent, slot, &camera, overlays);
                if let Some(timer) = &timer {
                    timer.mark(cmd, slot, 2);
                }
            },
        )?;
        if i >= job.warmup {
            samples.sample.push(ms(times.sample));
            samples.hierarchy.push(ms(times.hierarchy));
            samples.palette.push(ms(times.palette));
            samples.animate_wall.push(ms(times.wall));
            samples.upload.push(ms(upload));
            samples.record.push(ms(recording.elapsed()));
        }
        step();
    }
    drop((target, timer, stage));
    ctx.check_validation()?;
    Ok(Profile {
        texture_upload,
        samples,
    })
}
