//! `marrow capture`: headless frames of an animated model to a PNG sequence, an animated PNG,
//! a GIF or a video. Checks and maps the flags onto a [`CaptureJob`] and [`OutputOptions`],
//! shows progress, stops on Ctrl-C and prints the summary and the frames that differ from
//! `--reference`; the capture itself is [`crate::capture`], the formats [`crate::encode`].

use super::{
    choose_clip, load_models, parse_model_spec, ClipsArg, CrowdArgs, ModelSpec, DEFAULT_MODEL_NAME,
};
use crate::capture::{
    open_sink, AnnotationsOut, Capture, CaptureJob, CaptureModel, FrameSink, OutputOptions,
    Progress, Viewpoint,
};
use crate::encode::{check_references, Format, ReferenceCheck};
use crate::gpu::{Context, ContextOptions};
use crate::output::check_writable;
use crate::render::{sample_counts, sample_list, Framing};
use anyhow::{bail, Result};
use clap::Args;
use glam::Vec3;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct CaptureArgs {
    /// glTF 2.0 (.gltf, .glb), COLLADA (.dae) or FBX (.fbx) models, side by side unless placed with MODEL@X,Y,Z[,YAW[,SCALE]]; without
    /// any, the bundled Fox.glb
    #[arg(value_name = "MODEL", value_parser = parse_model_spec)]
    models: Vec<ModelSpec>,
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
    /// .mp4, .webm), else a folder for frame_0000.png, frame_0001.png, … (created if missing)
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

/// Each model's clip for `--clip`: the named one where a model has it, else its first; an error
/// when no model has it.
fn clips_for(
    models: &[(crate::model::Model, Option<glam::Mat4>)],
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
    if args.fov.is_some_and(|f| !(f > 0.0 && f < 180.0)) {
        bail!("--fov must be between 0 and 180 degrees");
    }
    if args.look_at.is_some() && args.look_at == args.from {
        bail!("--from must differ from --look-at: the camera needs a direction to look in");
    }
    if args.annotations.is_some() && args.crowd.instances > 1 {
        bail!("--annotations records single models: leave out --instances");
    }
    if let Some(path) = &args.annotations {
        check_writable(path)?;
    }
    if args.frames == Some(0) {
        bail!("--frames must be at least 1");
    }
    let models = load_models(&args.models, None, &args.clips)?;
    let clips = clips_for(&models, args.clip.as_deref())?;
    let model_camera = match &args.camera {
        Some(wanted) => Some(model_camera(&models[0].0, wanted)?),
        None => None,
    };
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
    let times: Vec<f32> = match args.time {
        Some(t) => vec![t],
        None => {
            let frames = args
                .frames
                .unwrap_or_else(|| ((longest * args.fps).ceil() as u32).max(1));
            (0..frames)
                .map(|i| args.start + i as f32 / args.fps)
                .collect()
        }
    };
    let format = Format::of(&args.out, args.format)?;
    if args.threshold.is_some() && args.reference.is_none() {
        bail!("--threshold needs --reference DIR");
    }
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
    let options = OutputOptions {
        format: Some(format),
        fps: args.fps,
        frames: times.len(),
        size: args.size,
        transparent: args.transparent,
    };
    let frames = times.len();
    // Ctrl-C stops the capture between frames; the frames already drawn are still written
    // whole, and nothing half-written is left. Caught from before the output is opened, so
    // that an unfinished file is always removed.
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let interrupted = interrupted.clone();
        let _ = ctrlc::set_handler(move || interrupted.store(true, Ordering::Relaxed));
    }
    let ctx = Context::new(&ContextOptions::from_env(args.device))?;
    if let Some(n) = args.msaa.filter(|n| !sample_counts(&ctx).contains(n)) {
        bail!(
            "--msaa {n}: {} offers {} samples per pixel",
            ctx.info.name,
            sample_list(&ctx)
        );
    }
    let sink = open_sink(&args.out, &options)?;
    let mut sink = match &args.reference {
        Some(dir) => Sink::Checked(ReferenceCheck::new(
            sink, dir, threshold, frames, args.size, &args.out, format,
        )?),
        None => Sink::Plain(sink),
    };
    let framing = Framing::default();
    let fov_y = args.fov.unwrap_or(framing.fov_y);
    let camera = match (model_camera, args.look_at.zip(args.from)) {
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
    };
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
    let job = CaptureJob {
        models,
        instances: args.crowd.instances,
        mixed_clips: args.crowd.mixed_clips,
        skinning: args.crowd.skinning(),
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
        annotations,
    };
    let capture = Capture::new(&ctx, job, super::warn)?;
    let show_progress = frames > 1 && std::io::stderr().is_terminal();
    let started = Instant::now();
    let written = capture.run(sink.as_sink(), &interrupted, |progress| {
        if show_progress {
            match progress {
                Progress::Drawn(n) => eprint!("\rframe {n}/{frames}"),
                Progress::Delivered => eprint!("\r\x1b[K"),
            }
        }
    })?;
    if written < frames {
        if format.is_sequence() {
            bail!(
                "interrupted: {written} of {frames} frames written whole to {}",
                args.out.display()
            );
        }
        bail!(
            "interrupted after {written} of {frames} frames: {} not written",
            args.out.display()
        );
    }
    let seconds = started.elapsed().as_secs_f64();
    let (width, height) = args.size;
    println!(
        "{frames} frames, {width}x{height}, {seconds:.2} s, {:.1} frames/s, in {}",
        frames as f64 / seconds.max(1e-9),
        args.out.display()
    );
    if let (Sink::Checked(check), Some(dir)) = (&sink, &args.reference) {
        report_differences(check, dir, threshold, frames)?;
    }
    Ok(())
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
