//! `marrow bench`: the GPU-skinning profiler. Measures crowds of a model by each skinning path
//! with [`crate::profile`] and reports the statistics of every frame's samples, with each
//! configuration's largest error against the exact CPU reference (read back after its timed
//! frames), as a table, JSON, CSV, an SVG plot and a Chrome trace of every measured frame.

use super::capture::parse_size;
use super::{choose_clip, ClipsArg, ModelArg, SkinningMethodArg};
use crate::anim::SkinningMethod;
use crate::gpu::{Context, ContextOptions, GpuError};
use crate::output;
use crate::profile::{self, Profile, ProfileJob, Profiler};
use crate::render::{reference_distances, Animation, SkinSetup, Skinning};
use anyhow::Result;
use clap::Args;
use serde::Serialize;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(flatten)]
    model: ModelArg,
    #[command(flatten)]
    clips: ClipsArg,
    /// One crowd size (default: the sweep 1,10,100; with --animation-only, 1)
    #[arg(long, value_name = "N", conflicts_with = "sweep",
          value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    instances: Option<u32>,
    /// Crowd sizes to measure one after another
    #[arg(long, value_name = "N,N,...", value_delimiter = ',',
          value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    sweep: Vec<u32>,
    /// Frames measured per configuration [default: 60; with --animation-only, 100000 for one
    /// character, else the larger of 2000 and 2,000,000 / N]
    #[arg(long, value_name = "F",
          value_parser = clap::value_parser!(u32).range(1..=100_000_000))]
    frames: Option<u32>,
    /// Frames each configuration draws in one turn: the configurations take turns, a batch
    /// each, so that the machine's drift falls on all of them alike
    #[arg(long, value_name = "F", default_value_t = 10,
          value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    batch: u32,
    /// Frames drawn before measuring (shader compilation, caches) [default: 10; with
    /// --animation-only, a tenth of the frames and at least 30]
    #[arg(long, value_name = "W",
          value_parser = clap::value_parser!(u32).range(0..=100_000_000))]
    warmup: Option<u32>,
    /// Time the animation step alone (sample, local to world, palette) on the CPU: no device,
    /// no drawing; per character and per skin joint
    #[arg(long, conflicts_with_all = ["sweep", "size", "skinning", "skinning_method", "animation", "mixed_clips", "plain", "csv", "plot", "trace", "device"])]
    animation_only: bool,
    /// With --animation-only: threads the characters are split over (pins nothing: run it
    /// under `taskset -c CPU` to hold it to one core)
    #[arg(long, value_name = "T", requires = "animation_only",
          value_parser = clap::value_parser!(u32).range(1..=1024))]
    threads: Option<u32>,
    /// Image size
    #[arg(long, value_name = "WxH", default_value = "1280x720", value_parser = parse_size)]
    size: (u32, u32),
    /// Skinning paths to measure
    #[arg(long, value_enum, value_name = "PATH", default_value = "all")]
    skinning: PathChoice,
    /// How the crowds are animated, each measured on every skinning path that can play it: exact (posed on the CPU every frame), baked[=FPS] (palettes sampled at load, played on the GPU), vertex-baked[=FPS] (skinned vertices sampled at load, vertex path only); ratios are against the first
    #[arg(long, value_name = "MODE,...", value_delimiter = ',', default_value = "exact",
          value_parser = super::parse_animation)]
    animation: Vec<Animation>,
    /// How skinned vertices blend their joints, each method measured on every path and
    /// animation that can play it: linear (glTF's definition), dual-quaternion (keeps the
    /// volume where joints twist; played exactly or from baked palettes); ratios are against
    /// the first
    #[arg(
        long,
        value_enum,
        value_name = "METHOD,...",
        value_delimiter = ',',
        default_value = "linear"
    )]
    skinning_method: Vec<SkinningMethodArg>,
    /// Clip name or index (default: the first)
    #[arg(long, value_name = "NAME|INDEX")]
    clip: Option<String>,
    /// Instance i plays the clip i places after the chosen one
    #[arg(long)]
    mixed_clips: bool,
    /// Textures off: materials drawn with their factors alone
    #[arg(long)]
    plain: bool,
    /// Crowd culling: draw only the instances whose bounds the camera sees (on), every
    /// instance (off), or measure both side by side
    #[arg(long, value_enum, value_name = "WHEN", default_value = "on")]
    cull: CullChoice,
    /// Move the camera to the right of the crowd it frames by this share of the image's width
    /// (0.5: about half the crowd off screen, for measuring culling)
    #[arg(long, value_name = "SHARE", default_value_t = 0.0)]
    pan: f32,
    /// Write every figure as JSON
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// Write one row per configuration as CSV
    #[arg(long, value_name = "PATH")]
    csv: Option<PathBuf>,
    /// Plot median frame time against instance count, one line per path, as SVG
    #[arg(long, value_name = "PATH.svg")]
    plot: Option<PathBuf>,
    /// Write every measured frame as Chrome trace events (for Perfetto or chrome://tracing):
    /// its CPU stages and GPU passes, one process per configuration
    #[arg(long, value_name = "PATH.json")]
    trace: Option<PathBuf>,
    /// Vulkan device (an index from 'marrow devices')
    #[arg(long, value_name = "INDEX")]
    device: Option<usize>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum CullChoice {
    On,
    Off,
    Both,
}

impl CullChoice {
    fn settings(self) -> Vec<bool> {
        match self {
            CullChoice::On => vec![true],
            CullChoice::Off => vec![false],
            CullChoice::Both => vec![true, false],
        }
    }
}

impl BenchArgs {
    /// The methods asked for, each once, in the order given.
    fn methods(&self) -> Vec<SkinningMethod> {
        let mut methods: Vec<SkinningMethod> = Vec::new();
        for &m in &self.skinning_method {
            if !methods.contains(&m.into()) {
                methods.push(m.into());
            }
        }
        methods
    }

    fn gpu_frames(&self) -> u32 {
        self.frames.unwrap_or(60)
    }

    fn gpu_warmup(&self) -> u32 {
        self.warmup.unwrap_or(10)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum PathChoice {
    Vertex,
    Compute,
    None,
    All,
}

impl PathChoice {
    fn paths(self) -> Vec<Skinning> {
        match self {
            PathChoice::Vertex => vec![Skinning::Vertex],
            PathChoice::Compute => vec![Skinning::Compute],
            PathChoice::None => vec![Skinning::None],
            PathChoice::All => vec![Skinning::Vertex, Skinning::Compute, Skinning::None],
        }
    }
}

/// One configuration measured: a crowd size, how it is skinned and animated, and whether it is
/// culled.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Config {
    instances: u32,
    setup: SkinSetup,
    cull: bool,
}

/// The instances of each crowd, its first, whose skinned positions are compared with the CPU
/// reference: many clip phases, and a readback whose cost stays that of 100 instances however
/// large the crowd.
const ERROR_INSTANCES: u32 = 100;
/// The clip times each configuration is read back at, spread evenly over the clip (every
/// instance plays them at its own phase).
const ERROR_CLOCKS: u32 = 4;

/// How far a configuration's skinned vertices are from the exact CPU reference: each instance's
/// clip time sampled exactly and skinned on the CPU by the configuration's method.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LargestError {
    /// The largest distance of a vertex from where the reference puts it, in model units.
    pub model_units: f32,
    /// That distance over the model's size ([`BenchReport::model_size`]).
    pub of_size: f32,
    /// How many instances were compared: the crowd's first, at most [`ERROR_INSTANCES`].
    pub instances: u32,
    /// The clip times they were compared at.
    pub clocks: Vec<f32>,
}

/// Median, 95th percentile, minimum and maximum of one measure, in milliseconds.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Stats {
    pub median: f64,
    pub p95: f64,
    pub min: f64,
    pub max: f64,
}

impl Stats {
    fn of(values: &mut [f64]) -> Self {
        if values.is_empty() {
            return Self::default();
        }
        values.sort_by(f64::total_cmp);
        // Nearest rank.
        let rank =
            |q: f64| values[((q * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1];
        Self {
            median: rank(0.5),
            p95: rank(0.95),
            min: values[0],
            max: values[values.len() - 1],
        }
    }
}

/// Every measure of one configuration (crowd size, path, method and animation), in
/// milliseconds per frame.
#[derive(Debug, Serialize)]
pub struct ConfigReport {
    pub instances: u32,
    pub skinning: &'static str,
    /// `linear` or `dual-quaternion` (the unskinned draw blends nothing: the run's first).
    pub skinning_method: &'static str,
    /// `exact`, `baked=FPS` or `vertex-baked=FPS`.
    pub animation: String,
    /// Bytes of the bake on the device (0 for exact animation).
    pub bake_bytes: u64,
    /// Bytes resident on the device for animation: every frame in flight's palettes, the bake,
    /// and on the compute path every frame in flight's skinned vertices.
    pub animation_bytes: u64,
    /// Whether only the instances in view were drawn.
    pub cull: bool,
    /// Instances drawn per frame, the others culled (median).
    pub instances_drawn: f64,
    pub instances_culled: f64,
    pub skinned_vertices: u64,
    /// Uploading the model's images (decoded at import), once, before the first frame.
    pub texture_upload_ms: f64,
    /// Start of one frame to the start of the next, frames in flight overlapping.
    pub frame_ms: Stats,
    pub frames_per_second: f64,
    /// CPU time of each animation stage, summed over the threads that ran it.
    pub sample_ms: Stats,
    pub hierarchy_ms: Stats,
    pub palette_ms: Stats,
    /// CPU time of every instance's bounds from its joints (summed over threads).
    pub bounds_ms: Stats,
    /// The same per instance, in nanoseconds (median).
    pub bounds_ns_per_instance: f64,
    /// Wall time of the whole animation step (all stages, all threads).
    pub animate_wall_ms: Stats,
    /// Choosing the instances in view (the frustum test of every instance's bounds).
    pub cull_ms: Stats,
    /// Copying the palettes into the frame's GPU buffer.
    pub upload_ms: Stats,
    /// Recording and submitting the frame's commands.
    pub record_ms: Stats,
    /// GPU time of the work before the pass (a palette bake's mix, compute skinning; else 0)
    /// and of the render pass.
    pub gpu_compute_ms: Stats,
    pub gpu_pass_ms: Stats,
    pub gpu_total_ms: Stats,
    /// Against the exact CPU reference; `None` for the unskinned draw, which has none, and
    /// where the device cannot read the path back.
    pub largest_error: Option<LargestError>,
}

/// A culled configuration against the same configuration drawing every instance.
#[derive(Debug, Serialize)]
pub struct CullingRatio {
    pub instances: u32,
    pub skinning: &'static str,
    /// Median frame time culled over unculled.
    pub culled_over_unculled: f64,
    /// That ratio turn by turn.
    pub spread: Spread,
}

/// A configuration's median frame time over that of the same crowd, path and animation skinned
/// by the run's first `--skinning-method`.
#[derive(Debug, Serialize)]
pub struct MethodRatio {
    pub instances: u32,
    pub skinning: &'static str,
    pub animation: String,
    pub skinning_method: &'static str,
    /// The method it is compared with.
    pub over: &'static str,
    pub ratio: f64,
    pub spread: Spread,
}

/// A configuration's median frame time over that of the same crowd and path animated as the
/// run's first `--animation` says.
#[derive(Debug, Serialize)]
pub struct AnimationRatio {
    pub instances: u32,
    pub skinning: &'static str,
    pub animation: String,
    /// The animation it is compared with.
    pub over: String,
    pub ratio: f64,
    pub spread: Spread,
}

#[derive(Debug, Serialize)]
pub struct Ratios {
    pub instances: u32,
    /// Median frame time of the vertex path over the unskinned draw.
    pub vertex_over_none: Option<f64>,
    /// The same ratio turn by turn (each path's median over one batch): its lowest and highest.
    pub vertex_over_none_spread: Option<Spread>,
    pub compute_over_none: Option<f64>,
    pub compute_over_none_spread: Option<Spread>,
}

/// The lowest and highest a ratio of two configurations took over the turns they were
/// measured in: a difference whose spread holds 1 is within the machine's drift.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Spread {
    pub low: f64,
    pub high: f64,
}

impl Spread {
    /// The spread of `a[k] / b[k]` over turns k; `None` without a turn.
    fn of_ratios(a: &[f64], b: &[f64]) -> Option<Self> {
        a.iter().zip(b).map(|(a, b)| a / b).fold(None, |spread, r| {
            Some(match spread {
                None => Spread { low: r, high: r },
                Some(Spread { low, high }) => Spread {
                    low: low.min(r),
                    high: high.max(r),
                },
            })
        })
    }

    fn contains(self, value: f64) -> bool {
        self.low <= value && value <= self.high
    }
}

/// The second-fastest skinning path at the largest crowd, against the fastest.
#[derive(Debug, Serialize)]
pub struct RunnerUp {
    pub path: &'static str,
    /// Its median frame time over the fastest's.
    pub ratio: f64,
    /// That ratio turn by turn.
    pub spread: Spread,
    /// Whether the spread holds 1: then neither path is measurably faster.
    pub within_spread: bool,
}

#[derive(Debug, Serialize)]
pub struct DeviceReport {
    pub name: String,
    pub kind: &'static str,
    pub driver: String,
    pub api_version: String,
    pub cpu_threads: usize,
}

#[derive(Debug, Serialize)]
pub struct BenchReport {
    pub marrow_version: &'static str,
    pub device: DeviceReport,
    pub model: String,
    pub vertices_per_instance: u64,
    pub joints_per_instance: usize,
    /// The diagonal of the model's animated bounds (rest pose and every clip), in model units:
    /// what [`LargestError::of_size`] divides by.
    pub model_size: f32,
    pub clip: Option<String>,
    pub mixed_clips: bool,
    /// The first `--skinning-method`: paths and animations are compared under it.
    pub skinning_method: &'static str,
    /// Textures off (`--plain`).
    pub plain: bool,
    pub width: u32,
    pub height: u32,
    pub frames: u32,
    pub warmup: u32,
    pub gpu_timestamps: bool,
    pub configs: Vec<ConfigReport>,
    pub ratios: Vec<Ratios>,
    /// Each configuration of a later `--animation` against the first's.
    pub animation_ratios: Vec<AnimationRatio>,
    /// Each configuration of a later `--skinning-method` against the first's.
    pub method_ratios: Vec<MethodRatio>,
    /// With `--cull both`: each culled configuration's frame time against the same one drawing
    /// every instance.
    pub culling: Vec<CullingRatio>,
    /// vertex / none for the largest crowd measured by both.
    pub skinning_overhead_ratio: Option<f64>,
    /// Which path had the lowest median frame time at the largest crowd.
    pub fastest: Option<&'static str>,
    pub runner_up: Option<RunnerUp>,
    /// How many turns each configuration took, and the frames of each.
    pub turns: usize,
    pub batch: u32,
}

pub fn run(args: &BenchArgs) -> Result<()> {
    if args.animation_only {
        return run_animation_only(args);
    }
    let (frames, warmup) = (args.gpu_frames(), args.gpu_warmup());
    let sizes: Vec<u32> = match (args.instances, args.sweep.is_empty()) {
        (Some(n), _) => vec![n],
        (None, true) => vec![1, 10, 100],
        (None, false) => args.sweep.clone(),
    };
    let mut model = args.model.load()?;
    args.clips.add_to(&mut model)?;
    let clip = choose_clip(&model, args.clip.as_deref())?;
    let ctx = Context::new(&ContextOptions::from_env(args.device))?;
    // Output files are checked before minutes of measuring, not after.
    for path in [&args.json, &args.csv, &args.plot, &args.trace]
        .into_iter()
        .flatten()
    {
        output::check_writable(path)?;
    }
    let paths = args.skinning.paths();
    let methods = args.methods();
    let (first, first_method) = (args.animation[0], methods[0]);
    let culls = args.cull.settings();
    let mut configs: Vec<Config> = Vec::new();
    for &instances in &sizes {
        for &skinning in &paths {
            for &method in &methods {
                for (k, &animation) in args.animation.iter().enumerate() {
                    // The unskinned draw animates and blends nothing, so it is measured once.
                    let setup = match skinning {
                        Skinning::None if k > 0 || method != first_method => continue,
                        Skinning::None => SkinSetup {
                            skinning,
                            method,
                            animation: Animation::Exact,
                        },
                        _ => SkinSetup {
                            skinning,
                            method,
                            animation,
                        },
                    };
                    // Left out: what no renderer draws.
                    if setup.unsupported().is_none() {
                        configs.extend(culls.iter().map(|&cull| Config {
                            instances,
                            setup,
                            cull,
                        }));
                    }
                }
            }
        }
    }
    let skinned = |c: &Config| c.setup.skinning != Skinning::None;
    if !configs.iter().any(skinned) && paths.iter().any(|&p| p != Skinning::None) {
        if methods.contains(&SkinningMethod::Linear) {
            anyhow::bail!(
                "--animation {first} plays baked vertices on the vertex path alone; add --skinning vertex"
            );
        }
        anyhow::bail!(
            "--animation {first} bakes vertices skinned by linear blending; add linear to \
             --skinning-method, or exact or baked to --animation"
        );
    }
    let total_frames = configs.len() as u64 * (warmup + frames) as u64;
    let mut progress = Progress::new(total_frames);
    let (profiles, errors) = measure_in_turns(&ctx, args, &model, clip, &configs, &mut progress)?;
    progress.finish();
    ctx.check_teardown()?;
    if let Some(path) = &args.trace {
        let traced: Vec<(String, &profile::FrameSamples)> = configs
            .iter()
            .zip(&profiles)
            .map(|(c, p)| (label(c), &p.samples))
            .collect();
        let text = serde_json::to_string(&super::trace::chrome_trace(&traced))? + "\n";
        output::write_whole(path, text.as_bytes())?;
    }
    let turns: Vec<Vec<f64>> = profiles.iter().map(turn_medians).collect();
    let configs: Vec<ConfigReport> = configs
        .iter()
        .zip(profiles)
        .zip(errors)
        .map(|((&config, profile), error)| report(&model, config, profile, error))
        .collect();
    let vertices_per_instance = crate::render::drawn_vertices(&model);
    let first_name = first.to_string();
    let first_method = first_method.name();
    // Paths and animations are compared under the first culling setting measured.
    let cull = culls[0];
    // The configuration of crowd `n` on the path named `path` skinned by `method`, animated as
    // `animation` says, culled or not (the unskinned draw is measured once, whatever those are).
    let find_by = |n: u32, path: &str, method: &str, animation: &str, culled: bool| {
        configs.iter().position(|c| {
            c.instances == n
                && c.skinning == path
                && (path == Skinning::None.name()
                    || (c.animation == animation && c.skinning_method == method))
                && c.cull == culled
        })
    };
    let find_as = |n: u32, path: &str, animation: &str, culled: bool| {
        find_by(n, path, first_method, animation, culled)
    };
    // The same skinned and animated as the first `--skinning-method` and `--animation` say.
    let find = |n: u32, path: &str| find_as(n, path, &first_name, cull);
    // Configuration `a`'s median frame time over `b`'s, and that ratio's spread over the turns.
    let over = |a: usize, b: usize| {
        Some((
            configs[a].frame_ms.median / configs[b].frame_ms.median,
            Spread::of_ratios(&turns[a], &turns[b])?,
        ))
    };
    let culling: Vec<CullingRatio> = configs
        .iter()
        .enumerate()
        .filter(|(_, c)| c.cull)
        .filter_map(|(a, c)| {
            let b = find_by(
                c.instances,
                c.skinning,
                c.skinning_method,
                &c.animation,
                false,
            )?;
            let (culled_over_unculled, spread) = over(a, b)?;
            Some(CullingRatio {
                instances: c.instances,
                skinning: c.skinning,
                culled_over_unculled,
                spread,
            })
        })
        .collect();
    let animation_ratios: Vec<AnimationRatio> = (0..configs.len())
        .filter(|&i| {
            configs[i].animation != first_name
                && configs[i].skinning != "none"
                && configs[i].skinning_method == first_method
                && configs[i].cull == cull
        })
        .filter_map(|i| {
            let c = &configs[i];
            let (ratio, spread) = over(i, find(c.instances, c.skinning)?)?;
            Some(AnimationRatio {
                instances: c.instances,
                skinning: c.skinning,
                animation: c.animation.clone(),
                over: first_name.clone(),
                ratio,
                spread,
            })
        })
        .collect();
    let method_ratios: Vec<MethodRatio> = (0..configs.len())
        .filter(|&i| {
            configs[i].skinning_method != first_method
                && configs[i].skinning != "none"
                && configs[i].cull == cull
        })
        .filter_map(|i| {
            let c = &configs[i];
            let (ratio, spread) = over(i, find_as(c.instances, c.skinning, &c.animation, cull)?)?;
            Some(MethodRatio {
                instances: c.instances,
                skinning: c.skinning,
                animation: c.animation.clone(),
                skinning_method: c.skinning_method,
                over: first_method,
                ratio,
                spread,
            })
        })
        .collect();
    let ratios: Vec<Ratios> = sizes
        .iter()
        .map(|&n| {
            let over_none =
                |path: Skinning| over(find(n, path.name())?, find(n, Skinning::None.name())?);
            let (vertex, compute) = (over_none(Skinning::Vertex), over_none(Skinning::Compute));
            Ratios {
                instances: n,
                vertex_over_none: vertex.map(|r| r.0),
                vertex_over_none_spread: vertex.map(|r| r.1),
                compute_over_none: compute.map(|r| r.0),
                compute_over_none_spread: compute.map(|r| r.1),
            }
        })
        .collect();
    let largest = sizes.iter().copied().max().unwrap_or(1);
    let mut skinned: Vec<usize> = (0..configs.len())
        .filter(|&i| {
            configs[i].instances == largest
                && configs[i].skinning != Skinning::None.name()
                && configs[i].animation == first_name
                && configs[i].skinning_method == first_method
                && configs[i].cull == cull
        })
        .collect();
    skinned.sort_by(|&a, &b| {
        configs[a]
            .frame_ms
            .median
            .total_cmp(&configs[b].frame_ms.median)
    });
    let fastest = skinned.first().map(|&i| configs[i].skinning);
    let runner_up = match skinned[..] {
        [first, second, ..] => {
            Spread::of_ratios(&turns[second], &turns[first]).map(|spread| RunnerUp {
                path: configs[second].skinning,
                ratio: configs[second].frame_ms.median / configs[first].frame_ms.median,
                within_spread: spread.contains(1.0),
                spread,
            })
        }
        _ => None,
    };
    let report = BenchReport {
        marrow_version: env!("CARGO_PKG_VERSION"),
        device: DeviceReport {
            name: ctx.info.name.clone(),
            kind: ctx.info.kind,
            driver: ctx.info.driver.clone(),
            api_version: ctx.info.api_version.clone(),
            cpu_threads: rayon::current_num_threads(),
        },
        model: model.name.clone(),
        vertices_per_instance,
        joints_per_instance: model.skins.iter().map(|s| s.joints.len()).sum(),
        model_size: model_size(&model),
        clip: clip.map(|c| {
            model.clips[c]
                .name()
                .map_or_else(|| c.to_string(), str::to_string)
        }),
        mixed_clips: args.mixed_clips,
        skinning_method: first_method,
        plain: args.plain,
        width: args.size.0,
        height: args.size.1,
        frames,
        warmup,
        gpu_timestamps: configs.iter().any(|c| c.gpu_total_ms.max > 0.0),
        skinning_overhead_ratio: ratios.iter().rev().find_map(|r| r.vertex_over_none),
        ratios,
        animation_ratios,
        method_ratios,
        culling,
        configs,
        fastest,
        runner_up,
        turns: turns.first().map_or(0, Vec::len),
        batch: args.batch,
    };
    print_table(&report);
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)? + "\n";
        output::write_whole(path, text.as_bytes())?;
    }
    if let Some(path) = &args.csv {
        output::write_whole(path, csv(&report).as_bytes())?;
    }
    if let Some(path) = &args.plot {
        output::write_whole(path, super::plot::svg(&report).as_bytes())?;
    }
    Ok(())
}

/// Median, 95th percentile and minimum of one per-frame figure, in nanoseconds.
#[derive(Debug, Serialize)]
pub struct NsStats {
    pub median: f64,
    pub p95: f64,
    pub min: f64,
}

impl NsStats {
    fn of(stats: Stats, per: f64) -> Self {
        Self {
            median: stats.median / per,
            p95: stats.p95 / per,
            min: stats.min / per,
        }
    }
}

/// `--animation-only`: what one frame of the animation step costs per character.
#[derive(Debug, Serialize)]
pub struct AnimationOnlyReport {
    pub marrow_version: &'static str,
    pub model: String,
    /// The clip's name, or its index where it has none.
    pub clip: String,
    pub clip_index: usize,
    pub instances: u32,
    pub threads: u32,
    /// The instruction set of the matrix kernels on this CPU (`avx2+fma` or `baseline`).
    pub kernels: &'static str,
    pub frames: u32,
    pub warmup: u32,
    /// Skin joints (summed over the model's skins): what `ns_per_joint` divides by.
    pub joints: usize,
    /// Nodes posed each frame (local to world runs over every node, joints or not).
    pub nodes: usize,
    /// Channels the clip samples into node transforms (translation, rotation and scale tracks).
    pub channels: usize,
    /// Distinct key-time sets of the clip: each is searched once per frame.
    pub timelines: usize,
    pub ns_per_character: NsStats,
    pub ns_per_joint: NsStats,
}

fn run_animation_only(args: &BenchArgs) -> Result<()> {
    let mut model = args.model.load()?;
    args.clips.add_to(&mut model)?;
    let Some(clip) = choose_clip(&model, args.clip.as_deref())? else {
        anyhow::bail!(
            "{}: no clip to play: the model has no animations",
            model.name
        );
    };
    if let Some(path) = &args.json {
        output::check_writable(path)?;
    }
    let instances = args.instances.unwrap_or(1);
    let threads = args.threads.unwrap_or(1);
    // As many frames as the ozz-animation harness in the peer comparison measures.
    let frames = args.frames.unwrap_or(if instances <= 1 {
        100_000
    } else {
        (2_000_000 / instances).max(2000)
    });
    let warmup = args.warmup.unwrap_or((frames / 10).max(30));
    let mut frame_ns = profile::animation_step(&profile::AnimationJob {
        model: &model,
        clip,
        characters: instances,
        threads: threads as usize,
        warmup,
        frames,
    })?;
    let per_frame = Stats::of(&mut frame_ns);
    let joints: usize = model.skins.iter().map(|s| s.joints.len()).sum();
    let c = &model.clips[clip];
    let report = AnimationOnlyReport {
        marrow_version: env!("CARGO_PKG_VERSION"),
        model: model.name.clone(),
        clip: c.name().map_or_else(|| clip.to_string(), str::to_string),
        clip_index: clip,
        instances,
        threads,
        kernels: crate::anim::kernel_isa(),
        frames,
        warmup,
        joints,
        nodes: model.skeleton.len(),
        channels: c.translations().len() + c.rotations().len() + c.scales().len(),
        timelines: c.timelines().len(),
        ns_per_character: NsStats::of(per_frame, instances as f64),
        ns_per_joint: NsStats::of(per_frame, instances as f64 * joints.max(1) as f64),
    };
    let r = &report;
    let s = |n: u32| if n == 1 { "" } else { "s" };
    let name = c.name().map_or_else(String::new, |n| format!(" ({n})"));
    println!(
        "{}, clip {}{name}: animation step alone, {} character{} on {} thread{}, {} frames after {} warm-up",
        r.model, r.clip_index, r.instances, s(r.instances), r.threads, s(r.threads), r.frames, r.warmup
    );
    println!(
        "{} skin joints, {} nodes, {} channels on {} timeline{}; {} kernels",
        r.joints,
        r.nodes,
        r.channels,
        r.timelines,
        s(r.timelines as u32),
        r.kernels
    );
    println!("{:>15} {:>10} {:>10} {:>10}", "", "median", "p95", "min");
    for (what, v) in [
        ("ns / character", &r.ns_per_character),
        ("ns / joint", &r.ns_per_joint),
    ] {
        println!(
            "{what:>15} {:>10.2} {:>10.2} {:>10.2}",
            v.median, v.p95, v.min
        );
    }
    if let Some(path) = &args.json {
        let json = serde_json::json!({ "animation_only": report });
        let text = serde_json::to_string_pretty(&json)? + "\n";
        output::write_whole(path, text.as_bytes())?;
    }
    Ok(())
}

/// Sets every configuration up (its warm-up drawn), then lets them take turns, a batch of
/// frames each, in an order that reverses every turn, until each has drawn its frames; then,
/// every timed frame done, reads each configuration's skinned positions back for its largest
/// error.
fn measure_in_turns(
    ctx: &std::sync::Arc<Context>,
    args: &BenchArgs,
    model: &crate::model::Model,
    clip: Option<usize>,
    configs: &[Config],
    progress: &mut Progress,
) -> Result<(Vec<Profile>, Vec<Option<LargestError>>)> {
    let labels: Vec<String> = configs.iter().map(label).collect();
    let mut profilers = Vec::with_capacity(configs.len());
    for (
        i,
        &Config {
            instances,
            setup,
            cull,
        },
    ) in configs.iter().enumerate()
    {
        let job = ProfileJob {
            model,
            clip,
            instances,
            mixed_clips: args.mixed_clips,
            setup,
            cull,
            pan: args.pan,
            size: args.size,
            warmup: args.gpu_warmup(),
            frames: args.gpu_frames(),
            plain: args.plain,
        };
        let warn = |warnings: &[String]| {
            // Said once, for the first configuration.
            if i == 0 {
                super::warn(warnings);
            }
        };
        profilers.push(Profiler::new(ctx, job, warn, || progress.step(&labels[i]))?);
    }
    for (turn, frames) in turns(args.gpu_frames(), args.batch).enumerate() {
        let mut order: Vec<usize> = (0..profilers.len()).collect();
        if turn % 2 == 1 {
            order.reverse();
        }
        for i in order {
            profilers[i].measure(frames, || progress.step(&labels[i]))?;
        }
    }
    let mut errors = Vec::with_capacity(profilers.len());
    for ((profiler, config), label) in profilers.iter_mut().zip(configs).zip(&labels) {
        errors.push(match largest_error(profiler, model, clip, config) {
            Err(GpuError::Unsupported(why)) => {
                super::warn(&[format!("{label}: largest error not measured: {why}")]);
                None
            }
            measured => measured?,
        });
    }
    let mut profiles = Vec::with_capacity(profilers.len());
    for profiler in profilers {
        profiles.push(profiler.finish()?);
    }
    Ok((profiles, errors))
}

/// The diagonal of `model`'s animated bounds ([`crate::model::ModelBounds::animated`]); 0 for
/// a model without vertices.
fn model_size(model: &crate::model::Model) -> f32 {
    let bounds = model.bounds.animated();
    if bounds.is_empty() {
        0.0
    } else {
        bounds.size().length()
    }
}

/// `config`'s largest error against the exact CPU reference, from its first
/// [`ERROR_INSTANCES`] instances read back at [`ERROR_CLOCKS`] clip times; `None` unskinned.
fn largest_error(
    profiler: &mut Profiler,
    model: &crate::model::Model,
    clip: Option<usize>,
    config: &Config,
) -> Result<Option<LargestError>, GpuError> {
    if config.setup.skinning == Skinning::None {
        return Ok(None);
    }
    let duration = clip.map_or(0.0, |c| model.clips[c].duration());
    let clocks: Vec<f32> = if duration > 0.0 {
        (0..ERROR_CLOCKS)
            .map(|k| duration * (k as f32 + 0.5) / ERROR_CLOCKS as f32)
            .collect()
    } else {
        vec![0.0]
    };
    let instances = config.instances.min(ERROR_INSTANCES);
    let mut largest: Option<f32> = None;
    for &time in &clocks {
        let (positions, crowd) = profiler.read_back(time, instances)?;
        let distances =
            reference_distances(model, &crowd, (clip, time), config.setup.method, &positions);
        for d in distances.into_iter().flatten() {
            largest = Some(largest.map_or(d, |l| l.max(d)));
        }
    }
    let size = model_size(model);
    Ok(largest.map(|model_units| LargestError {
        model_units,
        of_size: model_units / size.max(f32::MIN_POSITIVE),
        instances,
        clocks,
    }))
}

/// A configuration's name in the progress bar and the trace: path, method (unless linear),
/// animation (unless exact), crowd, culling.
fn label(config: &Config) -> String {
    let SkinSetup {
        skinning,
        method,
        animation,
    } = config.setup;
    let mut label = skinning.name().to_string();
    if method != SkinningMethod::Linear && skinning != Skinning::None {
        label += &format!(" {}", method.name());
    }
    if animation != Animation::Exact {
        label += &format!(" {animation}");
    }
    label += &format!(" ×{}", config.instances);
    if config.cull {
        label += ", culled";
    }
    label
}

/// How many frames each turn draws: `batch` at a time until `frames` are drawn.
fn turns(frames: u32, batch: u32) -> impl Iterator<Item = u32> {
    (0..frames.div_ceil(batch)).map(move |t| batch.min(frames - t * batch))
}

/// The median frame time of each turn a configuration took.
fn turn_medians(profile: &Profile) -> Vec<f64> {
    let mut start = 0;
    profile
        .batches
        .iter()
        .map(|&n| {
            let mut batch = profile.samples.frame[start..start + n].to_vec();
            start += n;
            Stats::of(&mut batch).median
        })
        .collect()
}

fn report(
    model: &crate::model::Model,
    config: Config,
    profile: Profile,
    largest_error: Option<LargestError>,
) -> ConfigReport {
    let Config {
        instances,
        setup,
        cull,
    } = config;
    let SkinSetup {
        skinning,
        method,
        animation,
    } = setup;
    let Profile {
        texture_upload,
        animation_bytes,
        samples: mut s,
        ..
    } = profile;
    let frame = Stats::of(&mut s.frame);
    let drawn = Stats::of(&mut s.drawn).median;
    let bounds = Stats::of(&mut s.bounds);
    ConfigReport {
        instances,
        skinning: skinning.name(),
        skinning_method: method.name(),
        animation: animation.to_string(),
        bake_bytes: crate::render::bake_bytes(
            model,
            animation,
            crate::render::JointForm::of(method, model),
        ),
        animation_bytes,
        cull,
        instances_drawn: drawn,
        instances_culled: instances as f64 - drawn,
        bounds_ns_per_instance: bounds.median * 1e6 / instances.max(1) as f64,
        bounds_ms: bounds,
        cull_ms: Stats::of(&mut s.cull),
        skinned_vertices: crate::render::drawn_vertices(model) * instances as u64,
        texture_upload_ms: texture_upload.as_secs_f64() * 1e3,
        frames_per_second: if frame.median > 0.0 {
            1e3 / frame.median
        } else {
            0.0
        },
        frame_ms: frame,
        sample_ms: Stats::of(&mut s.sample),
        hierarchy_ms: Stats::of(&mut s.hierarchy),
        palette_ms: Stats::of(&mut s.palette),
        animate_wall_ms: Stats::of(&mut s.animate_wall),
        upload_ms: Stats::of(&mut s.upload),
        record_ms: Stats::of(&mut s.record),
        gpu_compute_ms: Stats::of(&mut s.gpu_compute),
        gpu_pass_ms: Stats::of(&mut s.gpu_pass),
        gpu_total_ms: Stats::of(&mut s.gpu_total),
        largest_error,
    }
}

fn print_table(r: &BenchReport) {
    let mut methods: Vec<&str> = Vec::new();
    for c in &r.configs {
        if c.skinning != "none" && !methods.contains(&c.skinning_method) {
            methods.push(c.skinning_method);
        }
    }
    if methods.is_empty() {
        methods.push(r.skinning_method);
    }
    println!(
        "{} on {} ({}), {}x{}, {} frames after {} warm-up, {} vertices per instance, {} skinning",
        r.model,
        r.device.name,
        r.device.driver,
        r.width,
        r.height,
        r.frames,
        r.warmup,
        r.vertices_per_instance,
        methods.join(" and ")
    );
    println!(
        "{:>9} {:>8} {:>15} {:>15} {:>7} {:>8} {:>10} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>9} {:>17}",
        "instances",
        "path",
        "method",
        "animation",
        "drawn",
        "res. MiB",
        "frame ms",
        "p95 ms",
        "fps",
        "sample",
        "hier.",
        "palette",
        "bounds",
        "anim",
        "upload",
        "gpu",
        "error",
        "ratio"
    );
    for c in &r.configs {
        let ratio = r
            .ratios
            .iter()
            .find(|x| x.instances == c.instances)
            .filter(|_| {
                (c.skinning == "none"
                    || (c.animation == r.configs[0].animation
                        && c.skinning_method == r.skinning_method))
                    && c.cull == r.configs[0].cull
            })
            .and_then(|x| match c.skinning {
                "vertex" => x.vertex_over_none.zip(x.vertex_over_none_spread),
                "compute" => x.compute_over_none.zip(x.compute_over_none_spread),
                _ => None,
            })
            .map_or_else(
                || "-".to_string(),
                |(v, s)| format!("{v:.2} ({:.2}-{:.2})", s.low, s.high),
            );
        println!(
            "{:>9} {:>8} {:>15} {:>15} {:>7} {:>8.3} {:>10.3} {:>9.3} {:>8.1} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>9} {:>17}",
            c.instances,
            c.skinning,
            if c.skinning == "none" {
                "-"
            } else {
                c.skinning_method
            },
            c.animation,
            if c.cull {
                format!("{}", c.instances_drawn)
            } else {
                "all".to_string()
            },
            c.animation_bytes as f64 / (1 << 20) as f64,
            c.frame_ms.median,
            c.frame_ms.p95,
            c.frames_per_second,
            c.sample_ms.median,
            c.hierarchy_ms.median,
            c.palette_ms.median,
            c.bounds_ms.median,
            c.animate_wall_ms.median,
            c.upload_ms.median,
            c.gpu_total_ms.median,
            c.largest_error
                .as_ref()
                .map_or_else(|| "-".to_string(), |e| match e.of_size {
                    0.0 => "0".to_string(),
                    of_size => format!("{of_size:.1e}"),
                }),
            ratio
        );
    }
    println!(
        "(medians over {} turns of up to {} frames each, the configurations taking turns; ratio: \
         frame time over the unskinned draw of the same crowd, with its lowest and highest turn)",
        r.turns, r.batch
    );
    println!(
        "(drawn: instances drawn per frame, the rest culled as out of view, or all unculled; \
         res.: resident for animation on the device, palettes per frame in flight, bake and \
         compute output; bounds: every instance's bounds from its joints)"
    );
    if let Some(e) = r.configs.iter().find_map(|c| c.largest_error.as_ref()) {
        println!(
            "(error: the largest distance of a skinned vertex from the exact CPU reference \
             skinned by the same method, over the model's size {:.4}, read back after the timed \
             frames from each crowd's first instances, at most {ERROR_INSTANCES}, at {} clip \
             times; -: no reference, for the unskinned draw)",
            r.model_size,
            e.clocks.len()
        );
    }
    for c in &r.culling {
        println!(
            "culled / unculled, {} ×{}: {:.3} ({:.2}-{:.2} over the turns)",
            c.skinning, c.instances, c.culled_over_unculled, c.spread.low, c.spread.high
        );
    }
    for a in &r.animation_ratios {
        let bake = r
            .configs
            .iter()
            .find(|c| c.animation == a.animation)
            .map_or(0, |c| c.bake_bytes);
        println!(
            "{} ×{}: {} / {} frame time {:.2} ({:.2}-{:.2} over the turns); bake {:.2} MiB",
            a.skinning,
            a.instances,
            a.animation,
            a.over,
            a.ratio,
            a.spread.low,
            a.spread.high,
            bake as f64 / (1 << 20) as f64
        );
    }
    for m in &r.method_ratios {
        println!(
            "{} {} ×{}: {} / {} frame time {:.2} ({:.2}-{:.2} over the turns)",
            m.skinning,
            m.animation,
            m.instances,
            m.skinning_method,
            m.over,
            m.ratio,
            m.spread.low,
            m.spread.high
        );
    }
    if let Some(ratio) = r.skinning_overhead_ratio {
        println!("skinning overhead (vertex / none, largest crowd): {ratio:.3}");
    }
    match (r.fastest, &r.runner_up) {
        (Some(fastest), Some(other)) if other.within_spread => println!(
            "fastest skinning path at the largest crowd: none measurably; {} / {fastest} is \
             {:.2}, within its spread {:.2}-{:.2} over the turns",
            other.path, other.ratio, other.spread.low, other.spread.high
        ),
        (Some(fastest), Some(other)) => println!(
            "fastest skinning path at the largest crowd: {fastest}; {} / {fastest} is {:.2} \
             ({:.2}-{:.2} over the turns)",
            other.path, other.ratio, other.spread.low, other.spread.high
        ),
        (Some(fastest), None) => println!("fastest skinning path at the largest crowd: {fastest}"),
        (None, _) => {}
    }
}

const CSV_COLUMNS: [&str; 10] = [
    "frame_ms",
    "sample_ms",
    "hierarchy_ms",
    "palette_ms",
    "animate_wall_ms",
    "upload_ms",
    "record_ms",
    "gpu_compute_ms",
    "gpu_pass_ms",
    "gpu_total_ms",
];

fn csv(r: &BenchReport) -> String {
    let mut out =
        String::from("instances,skinning,skinning_method,animation,bake_bytes,animation_bytes,skinned_vertices,frames_per_second,largest_error,largest_error_of_size");
    for name in CSV_COLUMNS {
        for stat in ["median", "p95", "min", "max"] {
            out += &format!(",{name}_{stat}");
        }
    }
    out.push('\n');
    for c in &r.configs {
        out += &format!(
            "{},{},{},{},{},{},{},{:.3}",
            c.instances,
            c.skinning,
            c.skinning_method,
            c.animation,
            c.bake_bytes,
            c.animation_bytes,
            c.skinned_vertices,
            c.frames_per_second
        );
        // Empty where there is no reference.
        match &c.largest_error {
            Some(e) => out += &format!(",{:e},{:e}", e.model_units, e.of_size),
            None => out += ",,",
        }
        for s in [
            c.frame_ms,
            c.sample_ms,
            c.hierarchy_ms,
            c.palette_ms,
            c.animate_wall_ms,
            c.upload_ms,
            c.record_ms,
            c.gpu_compute_ms,
            c.gpu_pass_ms,
            c.gpu_total_ms,
        ] {
            out += &format!(",{:.6},{:.6},{:.6},{:.6}", s.median, s.p95, s.min, s.max);
        }
        out.push('\n');
    }
    out
}

/// A progress bar on stderr, when stderr is a terminal.
struct Progress {
    total: u64,
    done: u64,
    shown: bool,
    last: Instant,
}

impl Progress {
    fn new(total: u64) -> Self {
        Self {
            total: total.max(1),
            done: 0,
            shown: std::io::stderr().is_terminal(),
            last: Instant::now(),
        }
    }

    fn step(&mut self, what: &str) {
        self.done += 1;
        if !self.shown || (self.last.elapsed().as_millis() < 100 && self.done < self.total) {
            return;
        }
        self.last = Instant::now();
        const WIDTH: u64 = 30;
        let filled = (WIDTH * self.done / self.total) as usize;
        eprint!(
            "\r[{}{}] {:>3}% {what:<16}",
            "#".repeat(filled),
            " ".repeat(WIDTH as usize - filled),
            100 * self.done / self.total
        );
    }

    fn finish(&self) {
        if self.shown {
            eprint!("\r\x1b[K");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spread_holds_every_turn_and_says_when_it_crosses_one() {
        let spread = Spread::of_ratios(&[2.0, 3.0, 1.8], &[2.0, 2.0, 2.0]).unwrap();
        assert_eq!(
            spread,
            Spread {
                low: 0.9,
                high: 1.5
            }
        );
        assert!(spread.contains(1.0));
        let spread = Spread::of_ratios(&[3.0, 4.0], &[2.0, 2.0]).unwrap();
        assert!(!spread.contains(1.0));
        assert_eq!(Spread::of_ratios(&[], &[]), None);
    }

    #[test]
    fn turns_share_out_the_frames() {
        assert_eq!(turns(5, 2).collect::<Vec<_>>(), [2, 2, 1]);
        assert_eq!(turns(6, 3).collect::<Vec<_>>(), [3, 3]);
        assert_eq!(turns(3, 10).collect::<Vec<_>>(), [3]);
    }

    #[test]
    fn statistics_use_nearest_rank() {
        let mut v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        let s = Stats::of(&mut v);
        assert_eq!((s.median, s.p95, s.min, s.max), (50.0, 95.0, 1.0, 100.0));
        let s = Stats::of(&mut [3.0]);
        assert_eq!((s.median, s.p95, s.min, s.max), (3.0, 3.0, 3.0, 3.0));
    }
}
