//! The `marrow` command line: argument parsing and the subcommands that wire the library
//! together. Owns what is printed and the exit codes; holds no animation or import logic.

mod bakes;
mod bench;
mod capture;
mod diff;
mod inspect;
mod plot;
mod pose;
mod trace;
mod view;

use crate::anim::SkinningMethod;
use crate::import;
use crate::model::Model;
use crate::render::{Animation, SkinSetup, Skinning};
use anyhow::{bail, Result};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// The model used when none is given: Fox, CC0 mesh with CC-BY 4.0 rigging and animation
/// (see `assets/LICENSES.md`).
pub const DEFAULT_MODEL_NAME: &str = "Fox.glb";
const DEFAULT_MODEL: &[u8] = include_bytes!("../../assets/Fox.glb");

#[derive(Parser, Debug)]
#[command(
    name = "marrow",
    version,
    about = "Look at, capture and measure skinned glTF animation"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Show a model's node tree, skins, meshes, clips and materials
    Inspect(inspect::InspectArgs),
    /// Print the pose (node world matrices and skinned positions) at one clip time
    Pose(pose::PoseArgs),
    /// Open a window on one or more animated models (the bundled Fox without MODEL)
    View(view::ViewArgs),
    /// Render frames of the animation headlessly to PNG files (the bundled Fox without MODEL)
    Capture(capture::CaptureArgs),
    /// Compare the poses of two files of one character (say, before and after an optimiser)
    Diff(diff::DiffArgs),
    /// Measure what GPU skinning costs: crowds drawn by each skinning path, timed per stage (or, with --animation-only, the CPU animation step alone)
    Bench(bench::BenchArgs),
    /// List the Vulkan devices and which one marrow would use
    Devices,
}

/// A model argument: a file, or the bundled default when absent.
#[derive(Args, Debug, Clone)]
pub struct ModelArg {
    /// glTF 2.0 (.gltf, .glb), COLLADA (.dae) or FBX (.fbx) model; without it, the bundled Fox.glb
    #[arg(value_name = "MODEL")]
    pub model: Option<PathBuf>,
}

impl ModelArg {
    pub fn load(&self) -> Result<Model> {
        match &self.model {
            Some(path) => Ok(import::load(path)?),
            None => Ok(import::from_bytes(DEFAULT_MODEL_NAME, DEFAULT_MODEL, None)?),
        }
    }
}

/// `--clips FILE…`, shared by `pose`, `view`, `capture` and `bench`.
#[derive(Args, Debug, Clone, Default)]
pub struct ClipsArg {
    /// Animation files (FBX, glTF or COLLADA) whose clips join each model, their tracks matched to its nodes by name ('mixamorig:' and other namespaces ignored)
    #[arg(long, value_name = "FILE", num_args = 1..)]
    pub clips: Vec<PathBuf>,
}

impl ClipsArg {
    /// Adds the clips of every file to `model`, warning about nodes they animate that it lacks.
    pub fn add_to(&self, model: &mut Model) -> Result<()> {
        for path in &self.clips {
            let source = import::load(path)?;
            let typed = path.display().to_string();
            warn(&import::add_clips(model, &source, &typed)?);
        }
        Ok(())
    }
}

/// Crowds and the skinning path, shared by `view`, `capture` and `bench`.
#[derive(Args, Debug, Clone)]
pub struct CrowdArgs {
    /// Instances of each model, on a grid, each at its own clip time
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub instances: u32,
    /// In a crowd, instance i plays the clip i places after the chosen one
    #[arg(long)]
    pub mixed_clips: bool,
    /// Where vertices are skinned; 'marrow bench' measures each path on the device
    #[arg(long, value_enum, value_name = "PATH", default_value = "vertex")]
    skinning: SkinningArg,
    /// Draw every instance of a crowd, also those whose bounds the camera cannot see
    #[arg(long)]
    no_cull: bool,
    /// How crowds are animated: exact (posed on the CPU every frame), baked[=FPS] (each clip's palettes sampled FPS times a second at load, 60 without FPS, and played on the GPU) or vertex-baked[=FPS] (each clip's skinned vertices sampled so)
    #[arg(long, value_name = "MODE", default_value = "exact", value_parser = parse_animation)]
    pub animation: Animation,
    #[command(flatten)]
    pub method: SkinningMethodFlag,
}

impl CrowdArgs {
    /// The skinning path asked for.
    pub fn skinning(&self) -> Skinning {
        match self.skinning {
            SkinningArg::Vertex => Skinning::Vertex,
            SkinningArg::Compute => Skinning::Compute,
            SkinningArg::None => Skinning::None,
        }
    }

    /// Whether crowds draw only the instances the camera sees.
    pub fn cull(&self) -> bool {
        !self.no_cull
    }

    /// The skinning path, method and animation asked for.
    pub fn setup(&self) -> SkinSetup {
        SkinSetup {
            skinning: self.skinning(),
            method: self.method.method(),
            animation: self.animation,
        }
    }
}

/// The most samples per second a bake takes.
const MAX_BAKE_FPS: u32 = 1000;

/// `--animation`: `exact`, `baked[=FPS]` or `vertex-baked[=FPS]`.
pub fn parse_animation(s: &str) -> std::result::Result<Animation, String> {
    let (mode, fps) = match s.split_once('=') {
        Some((mode, fps)) => (mode, Some(fps)),
        None => (s, None),
    };
    let fps = match fps.map(|f| f.trim().parse::<u32>()) {
        None => Ok(Animation::DEFAULT_FPS),
        Some(Ok(f)) if (1..=MAX_BAKE_FPS).contains(&f) => Ok(f),
        Some(_) => Err(format!(
            "'{s}': FPS is a whole number of samples per second from 1 to {MAX_BAKE_FPS}"
        )),
    };
    match (mode, fps) {
        ("exact", _) if s == "exact" => Ok(Animation::Exact),
        ("baked", fps) => Ok(Animation::Baked { fps: fps? }),
        ("vertex-baked", fps) => Ok(Animation::VertexBaked { fps: fps? }),
        _ => Err(format!(
            "'{s}': give exact, baked[=FPS] or vertex-baked[=FPS]"
        )),
    }
}

/// `--skinning-method`, shared by `pose`, `view` and `capture`: one method for the whole run
/// (`bench` takes a list, each method measured beside the others).
#[derive(Args, Debug, Clone, Copy)]
pub struct SkinningMethodFlag {
    /// How skinned vertices blend their joints: linear blending (glTF's definition) or dual quaternions, which keep the volume where joints twist
    #[arg(long, value_enum, value_name = "METHOD", default_value_t = SkinningMethodArg::Linear)]
    skinning_method: SkinningMethodArg,
}

impl SkinningMethodFlag {
    /// The method asked for.
    pub fn method(&self) -> SkinningMethod {
        self.skinning_method.into()
    }
}

/// `--skinning`: the command line's names for [`Skinning`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum SkinningArg {
    /// The vertex shader skins from the palette storage buffer as it draws.
    Vertex,
    /// A compute pass skins every instance into a vertex buffer first; the draw only places.
    Compute,
    /// No skinning: every instance drawn in bind pose (the baseline skinning is measured
    /// against).
    None,
}

/// `--skinning-method`: the command line's names for [`SkinningMethod`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
enum SkinningMethodArg {
    /// Linear blending of the joint matrices (glTF's definition).
    #[default]
    Linear,
    /// Dual quaternions (Kavan et al. 2008): no volume lost where joints twist.
    DualQuaternion,
}

impl From<SkinningMethodArg> for SkinningMethod {
    fn from(m: SkinningMethodArg) -> Self {
        match m {
            SkinningMethodArg::Linear => SkinningMethod::Linear,
            SkinningMethodArg::DualQuaternion => SkinningMethod::DualQuaternion,
        }
    }
}

/// A model on the command line, optionally placed: `PATH@X,Y,Z[,YAW[,SCALE]]` puts it at
/// (X, Y, Z), turned YAW degrees about +Y and scaled uniformly by SCALE.
#[derive(Clone, Debug)]
pub struct ModelSpec {
    pub path: PathBuf,
    pub placement: Option<glam::Mat4>,
}

/// Where a model stands: `MODEL@X,Y,Z,YAW,SCALE` on the command line, and the viewer's panel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub position: glam::Vec3,
    /// Degrees about +Y.
    pub yaw_degrees: f32,
    /// Uniform, above 0.
    pub scale: f32,
}

impl Placement {
    /// Model space to world: scaled, then turned, then moved.
    pub fn matrix(&self) -> glam::Mat4 {
        glam::Mat4::from_scale_rotation_translation(
            glam::Vec3::splat(self.scale),
            glam::Quat::from_rotation_y(self.yaw_degrees.to_radians()),
            self.position,
        )
    }

    /// The placement `matrix` makes, where it is one (turned about +Y, uniformly scaled).
    pub fn of(matrix: glam::Mat4) -> Self {
        let (scale, rotation, position) = matrix.to_scale_rotation_translation();
        let (axis, angle) = rotation.to_axis_angle();
        Self {
            position,
            yaw_degrees: (angle * axis.y.signum()).to_degrees(),
            scale: scale.x,
        }
    }
}

pub fn parse_model_spec(s: &str) -> std::result::Result<ModelSpec, String> {
    let whole = || ModelSpec {
        path: PathBuf::from(s),
        placement: None,
    };
    let Some((path, place)) = s.rsplit_once('@') else {
        return Ok(whole());
    };
    let numbers: std::result::Result<Vec<f32>, _> =
        place.split(',').map(|n| n.trim().parse::<f32>()).collect();
    match numbers {
        Ok(n) if (3..=5).contains(&n.len()) && n.iter().all(|x| x.is_finite()) => {
            let placement = Placement {
                position: glam::Vec3::new(n[0], n[1], n[2]),
                yaw_degrees: n.get(3).copied().unwrap_or(0.0),
                scale: n.get(4).copied().unwrap_or(1.0),
            };
            if placement.scale <= 0.0 {
                return Err(format!("'{s}': the scale must be above 0"));
            }
            Ok(ModelSpec {
                path: PathBuf::from(path),
                placement: Some(placement.matrix()),
            })
        }
        // A file whose name happens to contain '@'.
        _ if std::path::Path::new(s).exists() => Ok(whole()),
        _ => Err(format!(
            "'{s}': after '@' give X,Y,Z[,YAW_DEGREES[,SCALE]], e.g. fox.glb@2,0,0,90,0.5"
        )),
    }
}

/// Loads `specs` (the bundled Fox when empty) and adds the clips of `clips` to each. With
/// `skipped`, a model that fails is reported on stderr, its one-line error kept there, and
/// skipped (unless none loads); without, the whole load fails.
pub fn load_models(
    specs: &[ModelSpec],
    skipped: Option<&mut Vec<String>>,
    clips: &ClipsArg,
) -> Result<Vec<(Model, Option<glam::Mat4>)>> {
    let mut models = load_specs(specs, skipped)?;
    for (model, _) in &mut models {
        clips.add_to(model)?;
    }
    Ok(models)
}

/// [`load_models`] without `--clips`.
fn load_specs(
    specs: &[ModelSpec],
    mut skipped: Option<&mut Vec<String>>,
) -> Result<Vec<(Model, Option<glam::Mat4>)>> {
    if specs.is_empty() {
        return Ok(vec![(
            import::from_bytes(DEFAULT_MODEL_NAME, DEFAULT_MODEL, None)?,
            None,
        )]);
    }
    let mut models = Vec::new();
    let mut last_error = None;
    for spec in specs {
        match import::load(&spec.path) {
            Ok(m) => models.push((m, spec.placement)),
            Err(e) if skipped.is_some() => {
                if let Some(list) = skipped.as_deref_mut() {
                    list.push(e.to_string());
                }
                // Reported now unless it turns out to be the error the whole load fails with.
                if let Some(previous) = last_error.replace(e) {
                    eprintln!("marrow: {previous}");
                }
            }
            Err(e) => return Err(e.into()),
        }
    }
    match (models.is_empty(), last_error) {
        (true, Some(e)) => Err(e.into()),
        (true, None) => bail!("no model could be loaded"),
        (false, Some(e)) => {
            eprintln!("marrow: {e}");
            Ok(models)
        }
        (false, None) => Ok(models),
    }
}

/// Prints each warning on its own line.
pub(crate) fn warn(warnings: &[String]) {
    for w in warnings {
        eprintln!("marrow: warning: {w}");
    }
}

/// Resolves `--clip NAME|INDEX`: a clip name first, then an index; `None` without clips.
pub fn choose_clip(model: &Model, wanted: Option<&str>) -> Result<Option<usize>> {
    let Some(wanted) = wanted else {
        return Ok((!model.clips.is_empty()).then_some(0));
    };
    if let Some(i) = model.clips.iter().position(|c| c.name() == Some(wanted)) {
        return Ok(Some(i));
    }
    if let Ok(i) = wanted.parse::<usize>() {
        if i < model.clips.len() {
            return Ok(Some(i));
        }
    }
    let names: Vec<String> = model
        .clips
        .iter()
        .enumerate()
        .map(|(i, c)| c.name().map_or(format!("#{i}"), str::to_string))
        .collect();
    if names.is_empty() {
        bail!(
            "{}: no clip '{wanted}': the model has no animations",
            model.name
        );
    }
    bail!(
        "{}: no clip '{wanted}' (clips: {})",
        model.name,
        names.join(", ")
    );
}

/// Runs the command line and returns the process exit code.
pub fn main() -> std::process::ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                    std::process::ExitCode::from(2)
                } else {
                    std::process::ExitCode::SUCCESS
                };
            }
            let rendered = e.render().to_string();
            let mut lines = rendered.lines();
            let first = lines.next().unwrap_or("invalid arguments");
            let first = first.strip_prefix("error: ").unwrap_or(first);
            // clap names missing arguments on the lines after.
            let missing: Vec<&str> = match e.kind() {
                ErrorKind::MissingRequiredArgument => lines
                    .take_while(|l| !l.trim().is_empty())
                    .map(str::trim)
                    .collect(),
                _ => Vec::new(),
            };
            let first = [first, &missing.join(", ")].join(" ");
            eprintln!("marrow: {} (see 'marrow --help')", first.trim_end());
            return std::process::ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Inspect(args) => inspect::run(&args),
        Command::Pose(args) => pose::run(&args),
        Command::Capture(args) => capture::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Diff(args) => diff::run(&args),
        Command::View(args) => view::run(args),
        Command::Devices => devices(),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("marrow: {}", one_line(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

fn devices() -> Result<()> {
    let devices = crate::gpu::list_devices()?;
    let preferred = crate::gpu::Context::new(&crate::gpu::ContextOptions::default())
        .ok()
        .map(|c| c.info.index);
    let mut text = String::new();
    for d in &devices {
        let mark = if Some(d.index) == preferred { "*" } else { " " };
        text.push_str(&format!(
            "{mark} {}: {} ({}, Vulkan {}, {}){}\n",
            d.index,
            d.name,
            d.kind,
            d.api_version,
            d.driver,
            d.unsuitable
                .as_ref()
                .map_or(String::new(), |why| format!(": unusable, {why}"))
        ));
    }
    if devices.is_empty() {
        bail!("{}", crate::gpu::GpuError::NoDevice);
    }
    text.push_str("* = used by default; choose another with --device INDEX\n");
    print_out(&text)
}

/// The error and its causes on one line.
fn one_line(e: &anyhow::Error) -> String {
    let mut line = e.to_string();
    for cause in e.chain().skip(1) {
        line.push_str(": ");
        line.push_str(&cause.to_string());
    }
    line.replace('\n', " ")
}

/// Writes `text` to stdout, treating a closed pipe (`| head`) as success.
pub fn print_out(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
