//! `marrow view`: a native window (winit) showing one or more animated models side by side,
//! with an orbit camera, playback keys and a panel. This module parses the flags and runs the
//! window's event loop, which asks for a frame only when the viewer says one is due (an idle
//! viewer sleeps); [`viewer`] draws and applies what [`input`] and [`panel`] make of the
//! events.

mod input;
mod panel;
mod viewer;

use super::capture::{parse_color, parse_size};
use super::{load_models, parse_model_spec, ClipsArg, ModelSpec};
use crate::gpu::PresentMode;
use crate::model::Model;
use anyhow::{anyhow, Result};
use clap::Args;
use glam::Mat4;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;
use viewer::Viewer;
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::window::{Window, WindowId};

#[derive(Args, Debug)]
pub struct ViewArgs {
    /// glTF 2.0 (.gltf, .glb), COLLADA (.dae) or FBX (.fbx) models, side by side unless placed with MODEL@X,Y,Z[,YAW[,SCALE]]; without
    /// any, the bundled Fox.glb
    #[arg(value_name = "MODEL", value_parser = parse_model_spec)]
    models: Vec<ModelSpec>,
    #[command(flatten)]
    clips: ClipsArg,
    /// Clip name or index to start with, in every model that has it
    #[arg(long, value_name = "NAME|INDEX")]
    clip: Option<String>,
    /// Clip time to start at, in seconds
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    time: f32,
    /// Start paused (a paused viewer draws only when something changes)
    #[arg(long)]
    paused: bool,
    /// Window size
    #[arg(long, value_name = "WxH", default_value = "1280x720", value_parser = parse_size)]
    size: (u32, u32),
    /// Presentation: fifo waits for vertical blank (default); mailbox and immediate do not
    #[arg(long, value_enum, default_value_t = PresentModeArg::Fifo)]
    present_mode: PresentModeArg,
    /// Background colour, #RRGGBB (sRGB)
    #[arg(long, value_name = "#RRGGBB", default_value = "#303038", value_parser = parse_color)]
    background: [f32; 4],
    /// Close after this many frames (for scripts and tests); the viewer then draws every frame,
    /// even paused, where it would otherwise wait for something to change
    #[arg(long, value_name = "N")]
    exit_after_frames: Option<u64>,
    /// Write the last frame's view to this PNG when the window closes
    #[arg(long, value_name = "PATH")]
    screenshot_at_exit: Option<PathBuf>,
    #[command(flatten)]
    crowd: super::CrowdArgs,
    /// Vulkan device (an index from 'marrow devices')
    #[arg(long, value_name = "INDEX")]
    device: Option<usize>,
    /// Start with the skeleton overlay on (K toggles it)
    #[arg(long)]
    skeleton: bool,
    /// Start with the key list shown (H toggles it)
    #[arg(long)]
    keys: bool,
    /// Start with textures off, materials drawn with their factors alone (T toggles it)
    #[arg(long)]
    plain: bool,
    /// Start with the bone-weight view of this joint (name or index in the first skin; W toggles)
    #[arg(long, value_name = "JOINT")]
    weights: Option<String>,
    /// Start without the panel (F1 toggles it)
    #[arg(long)]
    no_panel: bool,
    /// Write the panel's widget rectangles (window pixels) to this JSON file whenever they move
    /// (for scripts and tests)
    #[arg(long, value_name = "PATH")]
    panel_layout: Option<PathBuf>,
}

/// `--present-mode`: the command line's names for [`PresentMode`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum PresentModeArg {
    /// Wait for vertical blank (never tears; always available)
    Fifo,
    /// Replace the queued frame at each blank (no tearing, no waiting)
    Mailbox,
    /// Present at once (may tear; for measuring)
    Immediate,
}

impl From<PresentModeArg> for PresentMode {
    fn from(mode: PresentModeArg) -> Self {
        match mode {
            PresentModeArg::Fifo => PresentMode::Fifo,
            PresentModeArg::Mailbox => PresentMode::Mailbox,
            PresentModeArg::Immediate => PresentMode::Immediate,
        }
    }
}

struct App {
    args: ViewArgs,
    /// Loaded before the window opens, so bad files are reported without a display.
    models: Vec<(Model, Option<Mat4>)>,
    /// The last of them that failed, for the panel.
    load_error: Option<String>,
    viewer: Option<Viewer>,
    error: Option<anyhow::Error>,
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: anyhow::Error) {
        self.error.get_or_insert(e);
        event_loop.exit();
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.viewer.is_some() {
            return;
        }
        let models = std::mem::take(&mut self.models);
        let (w, h) = self.args.size;
        let attributes = Window::default_attributes()
            .with_title("marrow")
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h));
        let window = match event_loop.create_window(attributes) {
            Ok(w) => Arc::new(w),
            Err(e) => return self.fail(event_loop, anyhow!("cannot open a window: {e}")),
        };
        match Viewer::new(&self.args, window, models) {
            Ok(mut v) => {
                v.load_error = self.load_error.take();
                self.viewer = Some(v);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(viewer) = self.viewer.as_mut() else {
            return;
        };
        if !matches!(event, WindowEvent::RedrawRequested) {
            viewer.touch();
        }
        let result = match event {
            WindowEvent::CloseRequested => {
                event_loop.exit();
                Ok(())
            }
            WindowEvent::Resized(size) => viewer.resize(size),
            WindowEvent::Destroyed => {
                viewer.window_gone = true;
                event_loop.exit();
                Ok(())
            }
            WindowEvent::RedrawRequested => {
                let r = viewer.draw();
                if viewer.done() {
                    event_loop.exit();
                }
                r
            }
            WindowEvent::DroppedFile(path) => {
                viewer.load(&path);
                Ok(())
            }
            other => {
                let routing = viewer.panel.route(&other);
                if routing.panel {
                    viewer.panel.hear(&viewer.window, &other);
                }
                let action = routing.viewer.then(|| viewer.input.event(&other)).flatten();
                match action {
                    Some(action) => viewer.apply(action),
                    None => Ok(()),
                }
            }
        };
        if let Err(e) = result {
            self.fail(event_loop, e);
        }
    }

    /// Asks for the next frame when it is due; otherwise sleeps until an event or the time the
    /// panel asked for, so that an idle viewer keeps no core busy.
    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let Some(v) = &self.viewer else {
            return;
        };
        let flow = match v.next_frame() {
            Some(at) if at <= Instant::now() => {
                v.window.request_redraw();
                ControlFlow::Wait
            }
            Some(at) => ControlFlow::WaitUntil(at),
            None => ControlFlow::Wait,
        };
        event_loop.set_control_flow(flow);
    }
}

/// Wayland only where a compositor is really there; X11 otherwise (Xvfb sessions often inherit a
/// stale `WAYLAND_DISPLAY`).
fn event_loop() -> Result<EventLoop<()>> {
    let mut builder = EventLoop::builder();
    #[cfg(target_os = "linux")]
    {
        use winit::platform::wayland::EventLoopBuilderExtWayland;
        use winit::platform::x11::EventLoopBuilderExtX11;
        let wayland = std::env::var_os("WAYLAND_DISPLAY").is_some_and(|name| {
            let name = PathBuf::from(name);
            name.is_absolute() && name.exists()
                || std::env::var_os("XDG_RUNTIME_DIR")
                    .is_some_and(|dir| PathBuf::from(dir).join(&name).exists())
        });
        if wayland {
            builder.with_wayland();
        } else {
            builder.with_x11();
        }
    }
    builder.build().map_err(|e| {
        anyhow!("cannot connect to a display (is DISPLAY or WAYLAND_DISPLAY set?): {e}")
    })
}

pub fn run(args: ViewArgs) -> Result<()> {
    let mut skipped = Vec::new();
    let models = load_models(&args.models, Some(&mut skipped), &args.clips)?;
    let event_loop = event_loop()?;
    let mut app = App {
        args,
        models,
        load_error: skipped.pop(),
        viewer: None,
        error: None,
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| anyhow!("the window system failed: {e}"))?;
    if let Some(e) = app.error.take() {
        return Err(e);
    }
    if let Some(mut viewer) = app.viewer.take() {
        if let Some(path) = app.args.screenshot_at_exit.clone() {
            viewer.screenshot(&path)?;
        }
        let seconds = viewer.started.elapsed().as_secs_f64();
        let frames = viewer.frames;
        // Teardown is validated too: check once everything but the context is gone.
        let ctx = viewer.context().clone();
        drop(viewer);
        ctx.check_teardown()?;
        println!(
            "{frames} frames in {seconds:.2} s, {:.1} frames/s",
            frames as f64 / seconds.max(1e-9)
        );
    }
    Ok(())
}
