//! Headless capture: a job's models posed at each of its clip times, drawn on an offscreen
//! target and handed frame by frame to a [`FrameSink`] (one of [`crate::encode`]'s, chosen by
//! [`open_sink`]).
//!
//! Owns the capture loop: the camera (framed on the models, turning, aimed, or a camera of the
//! file following its node) at each frame, frames in flight over the target's slots, stopping
//! between frames when asked, frames already drawn delivered whole even when drawing fails,
//! transparent frames turned to straight alpha, the annotations of those frames written whole
//! beside them, and the teardown check. Parses no arguments, prints nothing and installs no
//! signal handler: the caller decides when to stop and how to show progress.

use crate::annotate::{camera_record, model_record, Annotations, FrameRecord, ImageSize};
use crate::encode::{Apng, Format, Gif, GifPalette, Video};
use crate::gpu::{Context, GpuError};
use crate::model::{Model, Projection};
use crate::output::{write_whole, OutputError};
use crate::render::{
    default_samples, premultiplied_to_straight, Camera, Framing, Offscreen, Overlays, Shot,
    SkinSetup, Stage, FRAMES_IN_FLIGHT, OFFSCREEN_FORMAT,
};
use ash::vk;
use glam::{Mat4, Vec3};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

pub use crate::encode::PngSequence;

/// One model of a capture: the model, where it stands and what it plays.
pub struct CaptureModel {
    pub model: Model,
    /// Model space to world; `None` puts it to the right of the models before it.
    pub placement: Option<Mat4>,
    /// Index of the clip it plays in `model.clips`; `None` for a model without clips.
    pub clip: Option<usize>,
}

impl CaptureModel {
    /// Length of its clip in seconds; 0 without one.
    pub fn clip_duration(&self) -> f32 {
        self.clip.map_or(0.0, |c| self.model.clips[c].duration())
    }
}

/// Where a capture's camera is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Viewpoint {
    /// An orbit framed on the models' skinned vertices over their clips; with `turn`, a
    /// turntable whose yaw advances evenly from `framing.yaw` on the first frame to
    /// `framing.yaw + turn` degrees on the last, at one distance that keeps the models in view
    /// all round.
    Framed { framing: Framing, turn: Option<f32> },
    /// Through camera `index` of the first model ([`Model::cameras`]), placed by its node as the
    /// model's clip moves it.
    ModelCamera(usize),
    /// From `from` looking at `target`, +Y up, `fov_y` degrees from the image's top to its
    /// bottom.
    LookAt {
        from: Vec3,
        target: Vec3,
        fov_y: f32,
    },
}

impl Default for Viewpoint {
    /// The default framing, standing still.
    fn default() -> Self {
        Self::Framed {
            framing: Framing::default(),
            turn: None,
        }
    }
}

/// Where a capture's annotations go ([`crate::annotate`]).
#[derive(Clone, Debug, PartialEq)]
pub struct AnnotationsOut {
    /// The JSON file, written whole once the frames are.
    pub path: PathBuf,
    /// Each model's file as the user typed it, in the job's order.
    pub names: Vec<String>,
}

/// Everything a capture draws, and how.
pub struct CaptureJob {
    /// Side by side unless placed; at least one.
    pub models: Vec<CaptureModel>,
    /// Instances of each model, on a grid, each at its own clip time (see [`crate::render::Crowd`]).
    pub instances: u32,
    /// In a crowd, instance i plays the clip i places after its model's own.
    pub mixed_clips: bool,
    /// The skinning path and method.
    pub setup: SkinSetup,
    pub camera: Viewpoint,
    /// Clip time of each frame, in seconds: one frame per entry.
    pub times: Vec<f32>,
    /// Each model loops its own clip (time t shows t modulo the clip's length); otherwise
    /// times outside a clip's keys are clamped to its end values.
    pub looped: bool,
    /// Image width and height in pixels.
    pub size: (u32, u32),
    /// Samples per pixel, resolved into each frame (one of [`crate::render::sample_counts`]);
    /// `None` takes [`crate::render::default_samples`].
    pub msaa: Option<u32>,
    /// Clear colour, linear RGBA, alpha not premultiplied. Below an alpha of 1 the frames are
    /// transparent there: they carry the coverage in alpha, with straight (unpremultiplied)
    /// colour, so that (0, 0, 0, 0) gives a model on nothing.
    pub background: [f32; 4],
    /// Textures off: materials drawn with their factors alone.
    pub plain: bool,
    /// Crowds draw only the instances whose bounds each frame's camera sees (the picture is the
    /// same; else every instance is drawn).
    pub cull: bool,
    /// Record each frame's camera and joints; instance 0 of each model stands for its crowd.
    pub annotations: Option<AnnotationsOut>,
}

/// Where a capture's frames go, in order of their index.
pub trait FrameSink {
    /// Takes frame `index` of the job: `size` pixels, RGBA8 sRGB with straight alpha, rows top
    /// to bottom. Must not keep the capture waiting on slow work (encoding, disk).
    fn frame(&mut self, index: usize, size: (u32, u32), rgba: Vec<u8>);
    /// Whether the sink has failed, so that more frames would be wasted; asked before each
    /// frame is drawn.
    fn failed(&self) -> bool;
    /// Waits until every frame taken is stored, and returns the first error.
    fn finish(&mut self) -> Result<(), OutputError>;
    /// The capture stopped before its last frame (asked to, or because drawing or this sink
    /// failed): keeps what is whole and throws away what is not, and returns the sink's error,
    /// if any. By default the same as [`FrameSink::finish`], for sinks whose frames are whole
    /// on their own; a single file of all the frames is removed instead.
    fn abandon(&mut self) -> Result<(), OutputError> {
        self.finish()
    }
}

/// What [`open_sink`] needs to know of a capture's frames and how to store them.
#[derive(Clone, Debug)]
pub struct OutputOptions {
    /// The format; `None` takes it from the output path (see [`Format::of`]).
    pub format: Option<Format>,
    /// Frames per second of the video or animation.
    pub fps: f32,
    /// How many frames will come.
    pub frames: usize,
    /// Frame width and height in pixels.
    pub size: (u32, u32),
    /// The frames carry alpha that must survive (refused by formats without it).
    pub transparent: bool,
}

/// The sink that stores frames as `options` says at `out`: a folder for a PNG sequence, else
/// one file written whole or not at all. Everything that can be checked before a frame is
/// drawn is: the format, the destination, transparency and, for videos, ffmpeg, which starts
/// now and waits for frames.
pub fn open_sink(out: &Path, options: &OutputOptions) -> Result<Box<dyn FrameSink>, OutputError> {
    let format = Format::of(out, options.format)?;
    Ok(match format {
        Format::Png => Box::new(PngSequence::new(out)?),
        Format::Apng => Box::new(Apng::new(out, options.size, options.frames, options.fps)?),
        Format::Gif => Box::new(Gif::new(
            out,
            options.fps,
            options.transparent,
            GifPalette::Global,
        )?),
        Format::Mp4 | Format::Webm => Box::new(Video::new(
            out,
            format,
            options.size,
            options.fps,
            options.transparent,
        )?),
    })
}

/// Every file the sink [`open_sink`] opens on `out` writes: each frame's PNG in a sequence's
/// folder, else the one file.
pub fn output_files(out: &Path, options: &OutputOptions) -> Result<Vec<PathBuf>, OutputError> {
    Ok(match Format::of(out, options.format)? {
        Format::Png => (0..options.frames)
            .map(|i| PngSequence::file(out, i))
            .collect(),
        _ => vec![out.to_path_buf()],
    })
}

/// How far a capture has come, for a progress display.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// This many frames have been drawn.
    Drawn(usize),
    /// Every frame drawn has reached the sink, which has finished; the teardown check is next.
    Delivered,
}

/// Why a capture failed.
#[derive(Debug, thiserror::Error)]
pub enum CaptureError {
    /// Drawing, reading back or tearing down on the GPU.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// Storing frames.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// A capture set up on the GPU: the job's models uploaded, the camera framed on them, ready to
/// draw its frames.
pub struct Capture {
    target: Offscreen,
    stage: Stage,
    ctx: Arc<Context>,
    camera: CameraPath,
    /// Each model's clip and that clip's length.
    clips: Vec<(Option<usize>, f32)>,
    times: Vec<f32>,
    looped: bool,
    size: (u32, u32),
    cull: bool,
    background: [f32; 4],
    overlays: Overlays,
    annotations: Option<(AnnotationsOut, Annotations)>,
}

/// The camera of each frame.
enum CameraPath {
    Still(Shot),
    /// The orbit camera at yaw `yaws[i]` for frame i.
    Turntable {
        camera: Camera,
        yaws: Vec<f32>,
    },
    /// Node `node` of actor 0 places the camera.
    Node {
        node: usize,
        projection: Projection,
    },
}

impl CameraPath {
    /// Frame `i`'s camera, the stage's actors posed for it.
    fn shot(&self, i: usize, stage: &Stage) -> Shot {
        match self {
            CameraPath::Still(shot) => *shot,
            CameraPath::Turntable { camera, yaws } => Camera {
                yaw: yaws[i],
                ..*camera
            }
            .shot(),
            CameraPath::Node { node, projection } => {
                let actor = &stage.actors[0];
                let world = actor.model_to_world() * Mat4::from(actor.pose().worlds()[*node]);
                Shot::placed(world, *projection)
            }
        }
    }
}

impl Capture {
    /// Uploads the job's models one after another, calling `warn` with each model's warnings
    /// (images it could not use, whose materials fall back to their factors) as it is added,
    /// then frames the camera on them all.
    ///
    /// # Panics
    /// When the job has no models.
    pub fn new(
        ctx: &Arc<Context>,
        job: CaptureJob,
        mut warn: impl FnMut(&[String]),
    ) -> Result<Self, GpuError> {
        let (width, height) = job.size;
        let samples = job.msaa.unwrap_or_else(|| default_samples(ctx));
        let target = Offscreen::new(
            ctx,
            vk::Extent2D { width, height },
            FRAMES_IN_FLIGHT,
            samples,
        )?;
        let mut stage = Stage::new(
            ctx,
            OFFSCREEN_FORMAT,
            target.samples,
            FRAMES_IN_FLIGHT,
            job.setup,
        );
        let mut clips = Vec::with_capacity(job.models.len());
        for model in job.models {
            clips.push((model.clip, model.clip_duration()));
            let warnings = stage.add(
                model.model,
                model.placement,
                model.clip,
                job.instances,
                job.mixed_clips,
            )?;
            warn(&warnings);
        }
        let aspect = width as f32 / height as f32;
        let camera = match job.camera {
            Viewpoint::Framed {
                framing,
                turn: None,
            } => CameraPath::Still(framing.camera(&stage.world_points(), aspect).shot()),
            Viewpoint::Framed {
                framing,
                turn: Some(turn),
            } => {
                let last = job.times.len().saturating_sub(1).max(1) as f32;
                let yaws: Vec<f32> = (0..job.times.len())
                    .map(|i| framing.yaw + turn * i as f32 / last)
                    .collect();
                let camera = framing.turntable(&stage.world_points(), aspect, &yaws);
                CameraPath::Turntable { camera, yaws }
            }
            Viewpoint::LookAt {
                from,
                target,
                fov_y,
            } => CameraPath::Still(Shot::look_at(from, target, Vec3::Y, fov_y)),
            Viewpoint::ModelCamera(index) => {
                let model = &stage.actors[0].model;
                let Some((camera, Some(node))) = model.cameras.get(index).map(|c| (c, c.node))
                else {
                    return Err(GpuError::Unsupported(format!(
                        "{}: no node carries a camera {index}",
                        model.name
                    )));
                };
                CameraPath::Node {
                    node: node as usize,
                    projection: camera.projection,
                }
            }
        };
        let annotations = job.annotations.map(|out| {
            let record = Annotations {
                image: ImageSize { width, height },
                frames: Vec::with_capacity(job.times.len()),
            };
            (out, record)
        });
        Ok(Self {
            target,
            stage,
            ctx: ctx.clone(),
            camera,
            clips,
            times: job.times,
            looped: job.looped,
            size: job.size,
            cull: job.cull,
            background: job.background,
            overlays: Overlays {
                plain: job.plain,
                ..Overlays::default()
            },
            annotations,
        })
    }

    /// Frames the job asks for.
    pub fn frames(&self) -> usize {
        self.times.len()
    }

    /// Draws the frames in order into `sink`, telling `progress` as it goes. Stops between
    /// frames once `stop` is raised or the sink has failed; the frames drawn until then still
    /// reach the sink whole, even when drawing fails. Then, with everything but the context
    /// gone, checks that teardown was clean.
    ///
    /// Returns how many frames reached the sink: all of them unless stopped.
    pub fn run(
        mut self,
        sink: &mut dyn FrameSink,
        stop: &AtomicBool,
        mut progress: impl FnMut(Progress),
    ) -> Result<usize, CaptureError> {
        let drawn = self.draw_frames(sink, stop, &mut progress);
        let finished = match drawn {
            Ok(n) if n == self.times.len() => sink.finish(),
            _ => sink.abandon(),
        };
        let drawn = drawn?;
        finished?;
        if let Some((out, mut record)) = self.annotations.take() {
            record.frames.truncate(drawn);
            let json = serde_json::to_vec(&record).expect("annotations serialise");
            write_whole(&out.path, &json)?;
        }
        progress(Progress::Delivered);
        let ctx = self.ctx.clone();
        drop(self);
        ctx.check_teardown()?;
        Ok(drawn)
    }

    /// Frame i renders in slot i % slots; its pixels are collected when the slot comes round
    /// again, so the GPU draws one frame while the CPU poses the next and the sink stores the
    /// one before. Returns how many frames were drawn and handed over.
    fn draw_frames(
        &mut self,
        sink: &mut dyn FrameSink,
        stop: &AtomicBool,
        progress: &mut impl FnMut(Progress),
    ) -> Result<usize, GpuError> {
        let slots = self.target.in_flight();
        let overlays = self.overlays;
        let looped = self.looped;
        let transparent = self.background[3] < 1.0;
        let straight = |mut rgba: Vec<u8>| {
            if transparent {
                premultiplied_to_straight(&mut rgba);
            }
            rgba
        };
        // Blending keeps colour premultiplied by coverage, so the clear colour is too.
        let [r, g, b, a] = self.background;
        let clear = [r * a, g * a, b * a, a];
        let mut drawn = self.times.len();
        for (i, &t) in self.times.iter().enumerate() {
            let slot = i % slots;
            if let Some(rgba) = self.target.take_pixels(slot)? {
                sink.frame(i - slots, self.size, straight(rgba));
            }
            if sink.failed() || stop.load(Ordering::Relaxed) {
                drawn = i;
                break;
            }
            // A camera on a node and the annotations read the first instance's pose.
            let posed =
                self.annotations.is_some() || matches!(self.camera, CameraPath::Node { .. });
            for (actor, &(clip, duration)) in self.stage.actors.iter_mut().zip(&self.clips) {
                actor.animate((clip, clip_time(t, duration, looped)), None);
                if posed {
                    actor.pose_first();
                }
            }
            let camera = self.camera.shot(i, &self.stage);
            if let Some((out, record)) = &mut self.annotations {
                record.frames.push(annotate(
                    &self.stage,
                    &out.names,
                    &self.clips,
                    (i, t, looped),
                    &camera,
                    self.size,
                ));
            }
            let (width, height) = self.size;
            let cull = self
                .cull
                .then(|| camera.view_projection(width as f32 / height.max(1) as f32));
            self.stage.prepare(slot, overlays, cull)?;
            let (stage, camera) = (&self.stage, &camera);
            self.target.draw(
                slot,
                clear,
                true,
                |cmd| stage.record_before_pass(cmd, slot, overlays),
                |cmd, extent| stage.draw(cmd, extent, slot, camera, overlays),
            )?;
            progress(Progress::Drawn(i + 1));
        }
        for i in drawn.saturating_sub(slots)..drawn {
            if let Some(rgba) = self.target.take_pixels(i % slots)? {
                sink.frame(i, self.size, straight(rgba));
            }
        }
        Ok(drawn)
    }
}

/// The record of frame `index` at time `t` of the stage, posed for it and seen by `camera`.
fn annotate(
    stage: &Stage,
    names: &[String],
    clips: &[(Option<usize>, f32)],
    (index, t, looped): (usize, f32, bool),
    camera: &Shot,
    size: (u32, u32),
) -> FrameRecord {
    let models = stage
        .actors
        .iter()
        .zip(clips)
        .enumerate()
        .map(|(n, (actor, &(clip, duration)))| {
            let model = &actor.model;
            let name = names.get(n).map_or(model.name.as_str(), String::as_str);
            let clip_name = clip.map(|c| {
                model.clips[c]
                    .name()
                    .map_or_else(|| c.to_string(), str::to_string)
            });
            model_record(
                name,
                model,
                actor.pose(),
                actor.model_to_world(),
                (clip_name, clip_time(t, duration, looped)),
                camera,
                size,
            )
        })
        .collect();
    FrameRecord {
        index,
        time: t,
        camera: camera_record(camera, size),
        models,
    }
}

/// Time `t` in a clip of `duration` seconds: looped over it, or as is (clamped when sampled).
fn clip_time(t: f32, duration: f32, looped: bool) -> f32 {
    if !looped {
        t
    } else if duration > 0.0 {
        t.rem_euclid(duration)
    } else {
        0.0
    }
}
