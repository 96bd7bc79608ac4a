//! `marrow capture`: headless frames of animated models to a PNG sequence, an animated PNG,
//! a GIF or a video, one capture or a batch of them (`--each`). Checks the flags, turns them
//! into a list of jobs (the single capture is a batch of one), runs each on one shared
//! [`Context`] with one progress bar, stops on Ctrl-C and prints a line per job, the summary and
//! the frames that differ from `--reference`. The capture itself is [`crate::capture`], the
//! formats [`crate::encode`]; the job list, templates, shards and manifest lines are
//! [`crate::batch`].

use super::{
    choose_clip, load_models, one_line, parse_model_spec, ClipsArg, CrowdArgs, ModelSpec,
    DEFAULT_MODEL_NAME,
};
use crate::batch::{Batch, ClipRef, JobSpec, ManifestLine, Outcome, Shard, Template};
use crate::capture::{
    open_sink, output_files, AnnotationsOut, Capture, CaptureJob, CaptureModel, FrameSink,
    OutputOptions, Progress, Viewpoint,
};
use crate::encode::{check_references, Format, ReferenceCheck};
use crate::gpu::{Context, ContextOptions, GpuError};
use crate::model::Model;
use crate::output::check_writable;
use crate::render::{sample_counts, sample_list, Framing};
use anyhow::{anyhow, bail, Result};
use clap::Args;
use glam::Vec3;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct CaptureArgs {
    /// glTF 2.0 (.gltf, .glb), COLLADA (.dae) or FBX (.fbx) models, side by side unless placed with MODEL@X,Y,Z[,YAW[,SCALE]]; without
    /// any, the bundled Fox.glb
    #[arg(value_name = "MODEL", value_parser = parse_model_spec)]
    models: Vec<ModelSpec>,
    /// A batch: one capture of each model file alone (× each clip with --all-clips), to the
    /// --out template, on one device; a model that fails is reported and the others go on
    #[arg(long, value_name = "MODEL", num_args = 1.., conflicts_with = "models")]
    each: Vec<PathBuf>,
    /// With --each: one job per clip of each model (default: --clip, else the first clip)
    #[arg(long, conflicts_with = "clip")]
    all_clips: bool,
    /// With --each: a JSON line per job of this run (skipped and failed ones too), written whole
    /// once the batch ends
    #[arg(long, value_name = "PATH.jsonl")]
    manifest: Option<PathBuf>,
    /// With --each: skip the jobs whose outputs all exist (a frame folder holding every frame)
    #[arg(long)]
    skip_existing: bool,
    /// With --each: only the jobs I, I+N, I+2N, … of the batch (0 <= I < N), for one of N
    /// machines
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    #[command(flatten)]
    clips: ClipsArg,
    /// Clip name or index, in every model that has it (default: each model's first clip)
    #[arg(long, value_name = "NAME|INDEX")]
    clip: Option<String>,
    /// Number of frames (default: the whole clip once at --fps)
    #[arg(long, value_name = "N")]
    frames: Option<u32>,
    /// Frames per second of clip time
    #[arg(long, value_name = "F", default_value_t = 30.0)]
    fps: f32,
    /// Clip time of the first frame, in seconds; later frames loop over the clip
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    start: f32,
    /// Render one frame at this clip time (clamped to the keys, like pose)
    #[arg(long, value_name = "SECONDS", conflicts_with_all = ["frames", "start"], allow_negative_numbers = true)]
    time: Option<f32>,
    /// Image size
    #[arg(long, value_name = "WxH", default_value = "960x540", value_parser = parse_size)]
    size: (u32, u32),
    /// Samples per pixel, averaged into each frame's pixels: 1 (aliased), 2, 4 or 8 (default
    /// 4 where the device offers it, else the most it offers)
    #[arg(long, value_name = "N", value_parser = parse_msaa)]
    msaa: Option<u32>,
    /// Where the frames go: a file whose extension names the format (.png or .apng, .gif,
    /// .mp4, .webm), else a folder for frame_0000.png, frame_0001.png, … (created if missing);
    /// with --each a template naming each job's output with {model} (file stem), {clip} (name,
    /// else index), {clip_index}, {index} (job number), e.g. 'renders/{model}/{clip}.mp4'
    #[arg(long, value_name = "DIR|FILE", default_value = "frames")]
    out: PathBuf,
    /// Output format, instead of the one --out's extension names: png (a folder of PNG
    /// files), apng, gif, mp4 (H.264) or webm (VP9); mp4 and webm need the ffmpeg program
    #[arg(long, value_name = "FORMAT", value_parser = Format::from_str_arg)]
    format: Option<Format>,
    /// Transparent background: RGBA frames with alpha 0 where no model is (not for mp4)
    #[arg(long, conflicts_with = "background")]
    transparent: bool,
    /// Compare each frame with the same-named PNG in DIR (frame_0000.png, …, as a PNG
    /// sequence capture writes them) and fail when one differs by more than --threshold
    #[arg(long, value_name = "DIR")]
    reference: Option<PathBuf>,
    /// Largest difference allowed of any channel of any pixel, from 0 to 255, for --reference
    /// (default 0: frames must match exactly)
    #[arg(long, value_name = "T")]
    threshold: Option<u8>,
    /// Camera angle around the vertical axis in degrees (default 30, framed on the clip)
    #[arg(long, allow_negative_numbers = true)]
    yaw: Option<f32>,
    /// Camera angle above the horizon in degrees (default 15)
    #[arg(long, allow_negative_numbers = true)]
    pitch: Option<f32>,
    /// Camera distance from the point it looks at (default: the whole clip in view)
    #[arg(long)]
    distance: Option<f32>,
    /// Turntable: the yaw advances evenly over the sequence, from --yaw on the first frame to
    /// --yaw + DEGREES on the last, round the middle of the models
    #[arg(long, value_name = "DEGREES", allow_negative_numbers = true)]
    orbit: Option<f32>,
    /// Vertical field of view in degrees (default 40)
    #[arg(long, value_name = "DEGREES")]
    fov: Option<f32>,
    /// Render through a camera of the (first) model's file, by name or index, following its
    /// node's animation; its vertical field of view (or ymag) is kept and the width follows
    /// from --size
    #[arg(long, value_name = "NAME|INDEX", conflicts_with_all = ["yaw", "pitch", "distance", "orbit", "fov", "look_at"])]
    camera: Option<String>,
    /// Look at this world point, from --from (+Y up)
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_point, allow_hyphen_values = true, requires = "from", conflicts_with_all = ["yaw", "pitch", "distance", "orbit"])]
    look_at: Option<Vec3>,
    /// Where the camera stands for --look-at
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_point, allow_hyphen_values = true, requires = "look_at")]
    from: Option<Vec3>,
    /// Write each frame's camera (OpenCV convention) and every model's joints and box to this
    /// JSON file
    #[arg(long, value_name = "PATH.json")]
    annotations: Option<PathBuf>,
    /// Background colour, #RRGGBB (sRGB)
    #[arg(long, value_name = "#RRGGBB", default_value = "#303038", value_parser = parse_color)]
    background: [f32; 4],
    #[command(flatten)]
    crowd: CrowdArgs,
    /// Textures off: materials drawn with their factors alone
    #[arg(long)]
    plain: bool,
    /// Vulkan device (an index from 'marrow devices')
    #[arg(long, value_name = "INDEX")]
    device: Option<usize>,
}

pub(super) fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("'{s}' is not WIDTHxHEIGHT, e.g. 1280x720 (1 to 16384 each)");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.parse().map_err(|_| bad())?;
    let h: u32 = h.parse().map_err(|_| bad())?;
    if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

/// `#RRGGBB` in sRGB, as a linear clear colour.
pub(super) fn parse_color(s: &str) -> Result<[f32; 4], String> {
    let hex = s.strip_prefix('#').unwrap_or(s);
    let bad = || format!("'{s}' is not a colour like #303038");
    if hex.len() != 6 {
        return Err(bad());
    }
    let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).map_err(|_| bad());
    let linear = |c: u8| {
        let c = c as f32 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    Ok([linear(byte(0)?), linear(byte(2)?), linear(byte(4)?), 1.0])
}

/// `X,Y,Z`: a point in world space.
fn parse_point(s: &str) -> Result<Vec3, String> {
    let bad = || format!("'{s}' is not a point X,Y,Z, e.g. 0,1.5,-2");
    let values: Vec<f32> = s
        .split(',')
        .map(|v| v.trim().parse::<f32>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    match values[..] {
        [x, y, z] if values.iter().all(|v| v.is_finite()) => Ok(Vec3::new(x, y, z)),
        _ => Err(bad()),
    }
}

/// The index of camera `wanted` (a name, else an index) of `model`, which a node must carry.
fn model_camera(model: &crate::model::Model, wanted: &str) -> Result<usize> {
    let index = model
        .cameras
        .iter()
        .position(|c| c.name.as_deref() == Some(wanted))
        .or_else(|| wanted.parse().ok().filter(|&i| i < model.cameras.len()));
    let Some(index) = index else {
        let names: Vec<String> = model
            .cameras
            .iter()
            .enumerate()
            .map(|(i, c)| c.name.clone().unwrap_or_else(|| format!("#{i}")))
            .collect();
        if names.is_empty() {
            bail!(
                "{}: no camera '{wanted}': the file has no cameras",
                model.name
            );
        }
        bail!(
            "{}: no camera '{wanted}' (cameras: {})",
            model.name,
            names.join(", ")
        );
    };
    if model.cameras[index].node.is_none() {
        bail!(
            "{}: camera '{wanted}' is carried by no node, so it stands nowhere",
            model.name
        );
    }
    Ok(index)
}

fn parse_msaa(s: &str) -> Result<u32, String> {
    match s.parse() {
        Ok(n @ (1 | 2 | 4 | 8)) => Ok(n),
        _ => Err(format!("'{s}' is not a sample count: 1, 2, 4 or 8")),
    }
}

/// Each model's clip for `--clip`: the named one where a model has it, else its first; an error
/// when no model has it.
fn clips_for(
    models: &[(Model, Option<glam::Mat4>)],
    wanted: Option<&str>,
) -> Result<Vec<Option<usize>>> {
    let strict: Vec<Result<Option<usize>>> =
        models.iter().map(|(m, _)| choose_clip(m, wanted)).collect();
    if strict.iter().all(Result::is_err) {
        if let Some(Err(e)) = strict.into_iter().next() {
            return Err(e);
        }
        return Ok(Vec::new());
    }
    Ok(strict
        .into_iter()
        .zip(models)
        .map(|(r, (m, _))| r.unwrap_or_else(|_| (!m.clips.is_empty()).then_some(0)))
        .collect())
}

pub fn run(args: &CaptureArgs) -> Result<()> {
    check_numbers(args)?;
    if args.each.is_empty() {
        run_single(args)
    } else {
        run_batch(args)
    }
}

fn check_numbers(args: &CaptureArgs) -> Result<()> {
    for (name, value) in [
        ("--fps", Some(args.fps)),
        ("--start", Some(args.start)),
        ("--time", args.time),
        ("--yaw", args.yaw),
        ("--pitch", args.pitch),
        ("--distance", args.distance),
        ("--orbit", args.orbit),
        ("--fov", args.fov),
    ] {
        if value.is_some_and(|v| !v.is_finite()) {
            bail!("{name} must be a finite number");
        }
    }
    if args.fps <= 0.0 {
        bail!("--fps must be above 0, not {}", args.fps);
    }
    if args.distance.is_some_and(|d| d <= 0.0) {
        bail!("--distance must be above 0");
    }
    if args.frames == Some(0) {
        bail!("--frames must be at least 1");
    }
    if args.fov.is_some_and(|f| !(f > 0.0 && f < 180.0)) {
        bail!("--fov must be between 0 and 180 degrees");
    }
    if args.look_at.is_some() && args.look_at == args.from {
        bail!("--from must differ from --look-at: the camera needs a direction to look in");
    }
    if args.annotations.is_some() && args.crowd.instances > 1 {
        bail!("--annotations records single models: leave out --instances");
    }
    if args.threshold.is_some() && args.reference.is_none() {
        bail!("--threshold needs --reference DIR");
    }
    Ok(())
}

/// The camera the flags ask for; `model_camera`: the index of the file's camera `--camera`
/// names.
fn viewpoint(args: &CaptureArgs, model_camera: Option<usize>) -> Viewpoint {
    let framing = Framing::default();
    let fov_y = args.fov.unwrap_or(framing.fov_y);
    match (model_camera, args.look_at.zip(args.from)) {
        (Some(index), _) => Viewpoint::ModelCamera(index),
        (None, Some((target, from))) => Viewpoint::LookAt {
            from,
            target,
            fov_y,
        },
        (None, None) => Viewpoint::Framed {
            framing: Framing {
                yaw: args.yaw.unwrap_or(framing.yaw),
                pitch: args.pitch.unwrap_or(framing.pitch),
                distance: args.distance,
                fov_y,
            },
            turn: args.orbit,
        },
    }
}

/// How the frames of a job of `frames` frames are stored.
fn output_options(args: &CaptureArgs, frames: usize) -> OutputOptions {
    OutputOptions {
        format: args.format,
        fps: args.fps,
        frames,
        size: args.size,
        transparent: args.transparent,
    }
}

/// Why a capture that stopped early left what it left.
fn interrupted(done: &Captured, out: &Path) -> String {
    if done.sequence {
        format!(
            "interrupted: {} of {} frames written whole to {}",
            done.written,
            done.frames,
            out.display()
        )
    } else {
        format!(
            "interrupted after {} of {} frames: {} not written",
            done.written,
            done.frames,
            out.display()
        )
    }
}

/// The clip time of each frame, for models whose longest clip lasts `longest` seconds.
fn frame_times(args: &CaptureArgs, longest: f32) -> Vec<f32> {
    match args.time {
        Some(t) => vec![t],
        None => {
            let frames = args
                .frames
                .unwrap_or_else(|| ((longest * args.fps).ceil() as u32).max(1));
            (0..frames)
                .map(|i| args.start + i as f32 / args.fps)
                .collect()
        }
    }
}

/// The capture without `--each`: every model in one scene, a batch of one job whose errors end
/// the run.
fn run_single(args: &CaptureArgs) -> Result<()> {
    for (flag, given) in [
        ("--all-clips", args.all_clips),
        ("--manifest", args.manifest.is_some()),
        ("--skip-existing", args.skip_existing),
        ("--shard", args.shard.is_some()),
    ] {
        if given {
            bail!("{flag} is for batches: give the models with --each");
        }
    }
    if let Some(path) = &args.annotations {
        check_writable(path)?;
    }
    let device = OpeningDevice::start(args.device);
    let models = load_models(&args.models, None, &args.clips)?;
    let model_camera = match &args.camera {
        Some(wanted) => Some(model_camera(&models[0].0, wanted)?),
        None => None,
    };
    let clips = clips_for(&models, args.clip.as_deref())?;
    let models: Vec<CaptureModel> = models
        .into_iter()
        .zip(clips)
        .map(|((model, placement), clip)| CaptureModel {
            model,
            placement,
            clip,
        })
        .collect();
    let longest = models
        .iter()
        .map(CaptureModel::clip_duration)
        .fold(0.0, f32::max);
    let times = frame_times(args, longest);
    Format::of(&args.out, args.format)?;
    let threshold = args.threshold.unwrap_or(0);
    if let Some(reference) = &args.reference {
        if same_folder(reference, &args.out) {
            bail!(
                "{}: --reference must not be the folder the capture writes",
                reference.display()
            );
        }
        check_references(reference, times.len(), args.size)?;
    }
    let annotations = args.annotations.as_ref().map(|path| AnnotationsOut {
        path: path.clone(),
        names: if args.models.is_empty() {
            vec![DEFAULT_MODEL_NAME.to_string()]
        } else {
            args.models
                .iter()
                .map(|m| m.path.display().to_string())
                .collect()
        },
    });
    let mut runner = Runner::new(args, times.len(), device);
    let done = runner.capture(
        models,
        times,
        &args.out,
        viewpoint(args, model_camera),
        annotations,
    )?;
    runner.bar.finish_and_clear();
    if done.written < done.frames {
        bail!("{}", interrupted(&done, &args.out));
    }
    let (width, height) = args.size;
    println!(
        "{} frames, {width}x{height}, {:.2} s, {:.1} frames/s, in {}",
        done.frames,
        done.seconds,
        done.frames as f64 / done.seconds.max(1e-9),
        args.out.display()
    );
    if let (Some(check), Some(dir)) = (&done.check, &args.reference) {
        report_differences(check, dir, threshold, done.frames)?;
    }
    Ok(())
}

/// A model of `--each` with the `--clips` files' clips added.
fn load_one(path: &Path, clips: &ClipsArg) -> Result<Model> {
    let mut model = crate::import::load(path)?;
    clips.add_to(&mut model)?;
    Ok(model)
}

/// The jobs of `--each`: for each model in the order given, one per clip (`--all-clips`) or
/// one for the clip `--clip` names (else its first); one failed job for a model that does not
/// load or lacks that clip. Each model is loaded here to list its clips and dropped again, so
/// that a batch holds one model at a time.
fn list_jobs(args: &CaptureArgs) -> Vec<JobSpec> {
    let mut specs = Vec::new();
    for path in &args.each {
        let failed = |error: String| JobSpec {
            model: path.clone(),
            clip: None,
            frames: 0,
            error: Some(error),
        };
        let model = match load_one(path, &args.clips) {
            Ok(model) => model,
            Err(e) => {
                specs.push(failed(one_line(&e)));
                continue;
            }
        };
        let clips: Vec<Option<usize>> = if args.all_clips && !model.clips.is_empty() {
            (0..model.clips.len()).map(Some).collect()
        } else {
            match choose_clip(&model, args.clip.as_deref()) {
                Ok(clip) => vec![clip],
                Err(e) => {
                    let e = one_line(&e);
                    // choose_clip names the model by its file name; the batch names it as typed.
                    let problem = e.strip_prefix(&format!("{}: ", model.name)).unwrap_or(&e);
                    specs.push(failed(format!("{}: {problem}", path.display())));
                    continue;
                }
            }
        };
        for clip in clips {
            let duration = clip.map_or(0.0, |c| model.clips[c].duration());
            specs.push(JobSpec {
                model: path.clone(),
                clip: clip.map(|index| ClipRef {
                    index,
                    name: model.clips[index].name().map(str::to_string),
                }),
                frames: frame_times(args, duration).len(),
                error: None,
            });
        }
    }
    specs
}

/// `capture --each`: the batch's jobs listed and checked before anything renders, this shard's
/// share run one after another on one device, a line per job, the manifest and a summary.
fn run_batch(args: &CaptureArgs) -> Result<()> {
    for (flag, given) in [
        ("--camera", args.camera.is_some()),
        ("--annotations", args.annotations.is_some()),
        ("--reference", args.reference.is_some()),
    ] {
        if given {
            bail!("{flag} is for a single capture: leave out --each");
        }
    }
    let device = OpeningDevice::start(args.device);
    let template = Template::parse(&args.out.to_string_lossy())?;
    let shard = args
        .shard
        .as_deref()
        .map(Shard::parse)
        .transpose()?
        .unwrap_or(Shard::ALL);
    if let Some(manifest) = &args.manifest {
        crate::output::check_writable(manifest)?;
    }
    let batch = Batch::new(list_jobs(args), &template)?;
    let jobs: Vec<_> = batch.shard(shard).collect();
    // What each job writes, and what is known of its fate before anything renders.
    let planned: Vec<(Vec<PathBuf>, Option<Outcome>)> = jobs
        .iter()
        .map(|job| match (&job.output, &job.spec.error) {
            (Some(out), None) => match output_files(out, &output_options(args, job.spec.frames)) {
                Ok(files) => {
                    let done = args.skip_existing && files.iter().all(|f| f.is_file());
                    (files, done.then_some(Outcome::Skipped))
                }
                Err(e) => (Vec::new(), Some(Outcome::Failed(e.to_string()))),
            },
            (_, error) => (
                Vec::new(),
                Some(Outcome::Failed(error.clone().unwrap_or_default())),
            ),
        })
        .collect();
    let to_draw = jobs
        .iter()
        .zip(&planned)
        .filter(|(_, (_, outcome))| outcome.is_none())
        .map(|(job, _)| job.spec.frames)
        .sum();
    let mut runner = Runner::new(args, to_draw, device);
    let started = Instant::now();
    let mut lines = Vec::with_capacity(jobs.len());
    let mut stopped = false;
    for (job, (files, known)) in jobs.iter().zip(planned) {
        let label = format!("job {}: {}", job.index, job.spec.describe());
        let outcome = match known {
            Some(outcome) => outcome,
            None if stopped => Outcome::Failed("not run: interrupted".into()),
            None => {
                let out = job
                    .output
                    .as_deref()
                    .expect("a job that runs has an output");
                runner.bar.set_message(label.clone());
                match runner.capture_job(job, out) {
                    Ok(done) if done.written < done.frames => {
                        stopped = true;
                        Outcome::Failed(interrupted(&done, out))
                    }
                    Ok(done) => {
                        runner.bar.suspend(|| {
                            println!(
                                "{label}: {} frames, {:.2} s, in {}",
                                done.frames,
                                done.seconds,
                                out.display()
                            )
                        });
                        Outcome::Written
                    }
                    Err(e) => Outcome::Failed(one_line(&e)),
                }
            }
        };
        match &outcome {
            Outcome::Written => {}
            Outcome::Skipped => {
                let out = job.output.as_deref().unwrap_or(Path::new(""));
                runner.bar.suspend(|| {
                    if files.as_slice() == [out] {
                        println!("{label}: skipped: {} exists", out.display())
                    } else {
                        println!(
                            "{label}: skipped: its {} frames are in {}",
                            files.len(),
                            out.display()
                        )
                    }
                })
            }
            // The model's own error names the file already.
            Outcome::Failed(e) if job.spec.error.is_some() => runner
                .bar
                .suspend(|| eprintln!("marrow: job {}: {e}", job.index)),
            Outcome::Failed(e) => runner.bar.suspend(|| eprintln!("marrow: {label}: {e}")),
        }
        lines.push(ManifestLine::new(job, &files, &outcome));
    }
    runner.bar.finish_and_clear();
    let count = |wanted: fn(&ManifestLine) -> bool| lines.iter().filter(|l| wanted(l)).count();
    let (skipped, failed) = (count(|l| l.skipped), count(|l| !l.ok));
    let written = lines.len() - skipped - failed;
    let of = if shard == Shard::ALL {
        String::new()
    } else {
        format!(" (shard {shard} of {} jobs)", batch.jobs.len())
    };
    let summary = format!(
        "batch: {} jobs{of}: {written} written, {skipped} skipped, {failed} failed, {:.2} s",
        lines.len(),
        started.elapsed().as_secs_f64()
    );
    if let Some(manifest) = &args.manifest {
        crate::output::write_whole(manifest, crate::batch::manifest(&lines).as_bytes())?;
    }
    if failed > 0 {
        return Err(anyhow!("{summary}"));
    }
    println!("{summary}");
    Ok(())
}

/// What one capture did.
struct Captured {
    /// Frames it was to draw.
    frames: usize,
    /// Frames written whole: all of them unless interrupted.
    written: usize,
    seconds: f64,
    /// The output is a folder of frames, each whole on its own.
    sequence: bool,
    /// The comparison with `--reference`, when asked for.
    check: Option<ReferenceCheck>,
}

/// Runs jobs one after another on one device, all under one progress bar, until Ctrl-C.
/// The device, opened on another thread from the start so that loading and checking the
/// models overlaps creating the Vulkan instance and device (tens of milliseconds each on
/// lavapipe); its error, if any, is reported when a job first needs it. Dropped unused, it
/// waits for that thread, so the process never exits midway through the driver's set-up.
struct OpeningDevice(Option<JoinHandle<Result<Arc<Context>, GpuError>>>);

impl OpeningDevice {
    fn start(device: Option<usize>) -> Self {
        let options = ContextOptions::from_env(device);
        Self(Some(std::thread::spawn(move || Context::new(&options))))
    }

    /// The opened device (to be asked for once).
    fn wait(&mut self) -> Result<Arc<Context>> {
        let opening = self
            .0
            .take()
            .ok_or_else(|| anyhow!("the device was asked for twice"))?;
        let opened = opening
            .join()
            .map_err(|_| anyhow!("opening the Vulkan device failed unexpectedly"))?;
        Ok(opened?)
    }
}

impl Drop for OpeningDevice {
    fn drop(&mut self) {
        if let Some(opening) = self.0.take() {
            let _ = opening.join();
        }
    }
}

struct Runner<'a> {
    args: &'a CaptureArgs,
    device: OpeningDevice,
    /// Taken from `device` at the first job that renders.
    ctx: Option<Arc<Context>>,
    /// Frames of every job to draw; shown only on a terminal.
    bar: ProgressBar,
    /// Frames drawn by the jobs before the current one.
    drawn_before: u64,
    interrupted: Arc<AtomicBool>,
}

impl<'a> Runner<'a> {
    /// A runner for jobs that draw `frames` frames in all.
    fn new(args: &'a CaptureArgs, frames: usize, device: OpeningDevice) -> Self {
        let bar = if frames > 1 && std::io::stderr().is_terminal() {
            let bar =
                ProgressBar::with_draw_target(Some(frames as u64), ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template("{wide_bar} {pos}/{len} frames, {eta} left {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar
        } else {
            ProgressBar::hidden()
        };
        // Ctrl-C stops the capture between frames; the frames already drawn are still written
        // whole, and nothing half-written is left.
        let interrupted = Arc::new(AtomicBool::new(false));
        {
            let interrupted = interrupted.clone();
            let _ = ctrlc::set_handler(move || interrupted.store(true, Ordering::Relaxed));
        }
        Self {
            args,
            device,
            ctx: None,
            bar,
            drawn_before: 0,
            interrupted,
        }
    }

    /// Loads a batch job's model again and captures it alone. The folders the template names
    /// above a single-file output are made, as a PNG sequence makes its own.
    fn capture_job(&mut self, job: &crate::batch::Job, out: &Path) -> Result<Captured> {
        let args = self.args;
        if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
            crate::output::prepare_folder(parent)?;
        }
        let model = load_one(&job.spec.model, &args.clips)?;
        let clip = job.spec.clip.as_ref().map(|c| c.index);
        let model = CaptureModel {
            model,
            placement: None,
            clip,
        };
        let times = frame_times(args, model.clip_duration());
        let frames = times.len() as u64;
        let captured = self.capture(vec![model], times, out, viewpoint(args, None), None);
        // A failed job's frames will not be drawn; the bar moves past them.
        self.drawn_before += frames;
        self.bar.set_position(self.drawn_before);
        captured
    }

    /// Draws `models` at `times` into the output `out`, through `camera`, with `annotations`
    /// and the `--reference` check when asked for.
    fn capture(
        &mut self,
        models: Vec<CaptureModel>,
        times: Vec<f32>,
        out: &Path,
        camera: Viewpoint,
        annotations: Option<AnnotationsOut>,
    ) -> Result<Captured> {
        let args = self.args;
        let ctx = match &self.ctx {
            Some(ctx) => ctx.clone(),
            None => {
                let ctx = self.device.wait()?;
                if let Some(n) = args.msaa.filter(|n| !sample_counts(&ctx).contains(n)) {
                    bail!(
                        "--msaa {n}: {} offers {} samples per pixel",
                        ctx.info.name,
                        sample_list(&ctx)
                    );
                }
                self.ctx.insert(ctx).clone()
            }
        };
        let format = Format::of(out, args.format)?;
        let frames = times.len();
        let sink = open_sink(out, &output_options(args, frames))?;
        let mut sink = match &args.reference {
            Some(dir) => Sink::Checked(ReferenceCheck::new(
                sink,
                dir,
                args.threshold.unwrap_or(0),
                frames,
                args.size,
                out,
                format,
            )?),
            None => Sink::Plain(sink),
        };
        let job = CaptureJob {
            models,
            instances: args.crowd.instances,
            mixed_clips: args.crowd.mixed_clips,
            setup: args.crowd.setup(),
            camera,
            times,
            looped: args.time.is_none(),
            size: args.size,
            msaa: args.msaa,
            background: if args.transparent {
                [0.0; 4]
            } else {
                args.background
            },
            plain: args.plain,
            cull: args.crowd.cull(),
            annotations,
        };
        let bar = &self.bar;
        let capture = Capture::new(&ctx, job, |w| bar.suspend(|| super::warn(w)))?;
        let started = Instant::now();
        let before = self.drawn_before;
        let written = capture.run(sink.as_sink(), &self.interrupted, |progress| {
            if let Progress::Drawn(n) = progress {
                bar.set_position(before + n as u64);
            }
        })?;
        Ok(Captured {
            frames,
            written,
            seconds: started.elapsed().as_secs_f64(),
            sequence: format.is_sequence(),
            check: match sink {
                Sink::Checked(check) => Some(check),
                Sink::Plain(_) => None,
            },
        })
    }
}

/// The sink of a capture, compared with reference images or not.
enum Sink {
    Plain(Box<dyn FrameSink>),
    Checked(ReferenceCheck),
}

impl Sink {
    fn as_sink(&mut self) -> &mut dyn FrameSink {
        match self {
            Sink::Plain(sink) => sink.as_mut(),
            Sink::Checked(check) => check,
        }
    }
}

/// A line per frame that differs from its reference image, and an error when one differs by
/// more than `threshold`.
fn report_differences(
    check: &ReferenceCheck,
    dir: &std::path::Path,
    threshold: u8,
    frames: usize,
) -> Result<()> {
    let mut over = 0;
    for d in check.differences() {
        let share = 100.0 * d.pixels_over as f64 / d.pixels.max(1) as f64;
        match &d.image {
            Some(image) => {
                over += 1;
                println!(
                    "frame {}: differs by {}/255 ({share:.2}% of pixels by more than {threshold}), difference image {}",
                    d.index,
                    d.largest,
                    image.display()
                );
            }
            None => println!(
                "frame {}: differs by {}/255, within --threshold {threshold}",
                d.index, d.largest
            ),
        }
    }
    if over > 0 {
        bail!(
            "{}: {over} of {frames} frames differ by more than {threshold}/255",
            dir.display()
        );
    }
    Ok(())
}

/// Whether `a` and `b` name the same existing folder.
fn same_folder(a: &std::path::Path, b: &std::path::Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}
