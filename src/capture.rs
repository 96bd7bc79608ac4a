//! Headless capture: a job's models posed at each of its clip times, drawn on an offscreen
//! target and handed frame by frame to a [`FrameSink`] ([`PngSequence`] writes PNG files).
//!
//! Owns the capture loop: the camera (framed on the models, turning, aimed, or a camera of the
//! file following its node) at each frame, frames in flight over the target's slots, stopping
//! between frames when asked, frames already drawn delivered whole even when drawing fails,
//! the annotations of those frames written whole beside them, and the teardown check. Parses
//! no arguments, prints nothing and installs no signal handler: the caller decides when to stop
//! and how to show progress.

use crate::annotate::{camera_record, model_record, Annotations, FrameRecord, ImageSize};
use crate::gpu::{Context, GpuError};
use crate::model::{Model, Projection};
use crate::output::{prepare_folder, write_png, write_whole, OutputError};
use crate::render::{
    default_samples, Camera, Framing, Offscreen, Overlays, Shot, Skinning, Stage, FRAMES_IN_FLIGHT,
    OFFSCREEN_FORMAT,
};
use ash::vk;
use glam::{Mat4, Vec3};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};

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
    pub skinning: Skinning,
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
    /// Clear colour, linear RGBA.
    pub background: [f32; 4],
    /// Textures off: materials drawn with their factors alone.
    pub plain: bool,
    /// Record each frame's camera and joints; instance 0 of each model stands for its crowd.
    pub annotations: Option<AnnotationsOut>,
}

/// Where a capture's frames go, in order of their index.
pub trait FrameSink {
    /// Takes frame `index` of the job: `size` pixels, RGBA8 sRGB, rows top to bottom. Must not
    /// keep the capture waiting on slow work (encoding, disk).
    fn frame(&mut self, index: usize, size: (u32, u32), rgba: Vec<u8>);
    /// Whether the sink has failed, so that more frames would be wasted; asked before each
    /// frame is drawn.
    fn failed(&self) -> bool;
    /// Waits until every frame taken is stored, and returns the first error.
    fn finish(&mut self) -> Result<(), OutputError>;
}

/// Frame i as `frame_{i:04}.png` in a folder (`frame_0000.png`, `frame_0001.png`, …), each
/// file whole or not at all, encoded on worker threads so that drawing never waits for
/// compression.
pub struct PngSequence {
    sender: Option<mpsc::SyncSender<Encode>>,
    workers: Vec<std::thread::JoinHandle<()>>,
    error: Arc<Mutex<Option<OutputError>>>,
}

/// One frame waiting for an encoder.
struct Encode {
    index: usize,
    size: (u32, u32),
    rgba: Vec<u8>,
}

impl PngSequence {
    /// Makes sure `dir` exists and takes files, then starts the encoders.
    pub fn new(dir: &Path) -> Result<Self, OutputError> {
        prepare_folder(dir)?;
        let threads = std::thread::available_parallelism()
            .map_or(2, |n| n.get())
            .clamp(1, 4);
        let (sender, receiver) = mpsc::sync_channel::<Encode>(threads * 2);
        let receiver = Arc::new(Mutex::new(receiver));
        let error = Arc::new(Mutex::new(None));
        let workers = (0..threads)
            .map(|_| {
                let receiver = receiver.clone();
                let error = error.clone();
                let dir = dir.to_path_buf();
                std::thread::spawn(move || loop {
                    let job = receiver.lock().unwrap_or_else(|p| p.into_inner()).recv();
                    let Ok(Encode { index, size, rgba }) = job else {
                        break;
                    };
                    if let Err(e) =
                        write_png(&dir.join(format!("frame_{index:04}.png")), size, &rgba)
                    {
                        error
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .get_or_insert(e);
                    }
                })
            })
            .collect();
        Ok(Self {
            sender: Some(sender),
            workers,
            error,
        })
    }

    /// Closes the queue and waits for the workers to write what is in it.
    fn join(&mut self) {
        self.sender = None;
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}

impl FrameSink for PngSequence {
    fn frame(&mut self, index: usize, size: (u32, u32), rgba: Vec<u8>) {
        if let Some(s) = &self.sender {
            let _ = s.send(Encode { index, size, rgba });
        }
    }

    fn failed(&self) -> bool {
        self.error
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .is_some()
    }

    fn finish(&mut self) -> Result<(), OutputError> {
        self.join();
        match self.error.lock().unwrap_or_else(|p| p.into_inner()).take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

impl Drop for PngSequence {
    fn drop(&mut self) {
        self.join();
    }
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
            job.skinning,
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
        let finished = sink.finish();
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
        let mut drawn = self.times.len();
        for (i, &t) in self.times.iter().enumerate() {
            let slot = i % slots;
            if let Some(rgba) = self.target.take_pixels(slot)? {
                sink.frame(i - slots, self.size, rgba);
            }
            if sink.failed() || stop.load(Ordering::Relaxed) {
                drawn = i;
                break;
            }
            for (actor, &(clip, duration)) in self.stage.actors.iter_mut().zip(&self.clips) {
                actor.animate((clip, clip_time(t, duration, looped)), None);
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
            self.stage.prepare(slot, overlays)?;
            let (stage, camera) = (&self.stage, &camera);
            self.target.draw(
                slot,
                self.background,
                true,
                |cmd| stage.record_before_pass(cmd, slot, overlays),
                |cmd, extent| stage.draw(cmd, extent, slot, camera, overlays),
            )?;
            progress(Progress::Drawn(i + 1));
        }
        for i in drawn.saturating_sub(slots)..drawn {
            if let Some(rgba) = self.target.take_pixels(i % slots)? {
                sink.frame(i, self.size, rgba);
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
