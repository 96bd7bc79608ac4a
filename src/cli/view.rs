//! `marrow view`: a native window (winit) showing one or more animated models side by side,
//! with an orbit camera and playback keys.

use super::capture::{parse_color, parse_size, write_png};
use super::{choose_clip, load_models, parse_model_spec, ModelSpec};
use crate::anim::{LoopMode, Playback};
use crate::gpu::{
    transition, Acquired, Check, Context, ContextOptions, FrameCommands, GpuError, Image,
    PresentMode, Swapchain,
};
use crate::model::Model;
use crate::render::{
    begin_pass, end_pass, Camera, ColorTarget, Offscreen, Overlays, Stage, TextOverlay,
    DEPTH_FORMAT, OFFSCREEN_FORMAT,
};
use anyhow::{anyhow, Result};
use ash::vk;
use clap::Args;
use glam::{Mat4, Vec2, Vec3};
use raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, ModifiersState, NamedKey};
use winit::window::{Window, WindowId};

#[derive(Args, Debug)]
pub struct ViewArgs {
    /// glTF 2.0 (.gltf, .glb) or COLLADA (.dae) models, side by side unless placed with MODEL@X,Y,Z[,YAW[,SCALE]]; without
    /// any, the bundled Fox.glb
    #[arg(value_name = "MODEL", value_parser = parse_model_spec)]
    models: Vec<ModelSpec>,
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
    /// Start paused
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
    /// Close after this many frames (for scripts and tests)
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

/// Playback of one actor on the stage (same index): its clip, clock and any fade in progress.
struct ActorClock {
    clip: Option<usize>,
    clock: Playback,
    /// The clip being faded out after a switch, with its own clock, and the seconds since.
    fade: Option<(Option<usize>, Playback, f32)>,
}

impl ActorClock {
    fn clip_name(&self, model: &Model) -> String {
        match self.clip {
            Some(c) => model.clips[c]
                .name()
                .map_or(format!("clip {c}"), str::to_string),
            None => "rest pose".into(),
        }
    }

    fn set_clip(&mut self, model: &Model, clip: Option<usize>) {
        self.fade = Some((self.clip, self.clock, 0.0));
        self.clip = clip;
        let mode = self.clock.mode;
        let speed = self.clock.speed;
        self.clock = Playback::new(clip.map_or(0.0, |c| model.clips[c].duration()), mode);
        self.clock.speed = speed;
    }
}

/// How long switching clips cross-fades, in seconds.
const FADE: f32 = 0.3;

/// The GPU side of the window: swapchain, depth buffer, frames in flight.
struct Screen {
    ctx: Arc<Context>,
    swapchain: Option<Swapchain>,
    depth: Option<Image>,
    commands: FrameCommands,
    acquired: Vec<vk::Semaphore>,
    frame: usize,
    mode: PresentMode,
    color_format: vk::Format,
}

const IN_FLIGHT: usize = 2;

impl Screen {
    fn new(ctx: &Arc<Context>, window: &Window, mode: PresentMode) -> Result<Self> {
        let mut screen = Self {
            ctx: ctx.clone(),
            swapchain: None,
            depth: None,
            commands: FrameCommands::new(ctx, IN_FLIGHT as u32)?,
            acquired: Vec::new(),
            frame: 0,
            mode,
            color_format: vk::Format::B8G8R8A8_SRGB,
        };
        for _ in 0..IN_FLIGHT {
            let s = unsafe {
                ctx.device
                    .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
            }
            .check("creating a semaphore")?;
            screen.acquired.push(s);
        }
        screen.recreate(window.inner_size())?;
        if let Some(s) = &screen.swapchain {
            screen.color_format = s.format;
        }
        Ok(screen)
    }

    /// (Re)creates the swapchain for the window's size; none while minimised.
    fn recreate(&mut self, size: PhysicalSize<u32>) -> Result<()> {
        let extent = vk::Extent2D {
            width: size.width,
            height: size.height,
        };
        // The depth buffer and the old swapchain's images may still be in use by the GPU.
        unsafe { self.ctx.device.device_wait_idle() }
            .check("waiting before recreating the swapchain")?;
        self.depth = None;
        self.swapchain = Swapchain::new(&self.ctx, extent, self.mode, self.swapchain.take())?;
        if let Some(s) = &self.swapchain {
            self.depth = Some(Image::new_2d(
                &self.ctx,
                "window depth",
                s.extent,
                DEPTH_FORMAT,
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
                vk::ImageAspectFlags::DEPTH,
            )?);
        }
        Ok(())
    }
}

impl Drop for Screen {
    fn drop(&mut self) {
        unsafe {
            let _ = self.ctx.device.device_wait_idle();
            for &s in &self.acquired {
                self.ctx.device.destroy_semaphore(s, None);
            }
        }
    }
}

#[derive(Default)]
struct Pointer {
    position: Vec2,
    orbiting: bool,
    panning: bool,
    modifiers: ModifiersState,
}

struct Viewer {
    args: ViewArgsCopy,
    window: Arc<Window>,
    // Field order is drop order: GPU objects before the context they belong to.
    clocks: Vec<ActorClock>,
    stage: Stage,
    screen: Screen,
    ctx: Arc<Context>,
    camera: Camera,
    home: Camera,
    playing: bool,
    pointer: Pointer,
    last: Instant,
    frames: u64,
    fps: f32,
    title_at: Instant,
    screenshots: u32,
    /// The window was destroyed from outside: stop as if it had been closed.
    window_gone: bool,
    /// The window's size as last reported (a destroyed window can no longer be asked).
    size: PhysicalSize<u32>,
    started: Instant,
    /// K: joints and bones drawn over the meshes.
    show_skeleton: bool,
    /// W: the selected joint's weights as a heat map.
    weights: bool,
    /// Tab / Shift-Tab: a joint of the first model's first skin, by index in that skin.
    selected: Option<usize>,
    /// H: the key list over the frame.
    show_keys: bool,
    /// T: materials without their textures.
    plain: bool,
    keys: TextOverlay,
}

/// The parts of the arguments the running viewer needs.
struct ViewArgsCopy {
    background: [f32; 4],
    exit_after_frames: Option<u64>,
}

impl Viewer {
    fn new(
        args: &ViewArgs,
        window: Arc<Window>,
        models: Vec<(Model, Option<Mat4>)>,
    ) -> Result<Self> {
        let display = window
            .display_handle()
            .map_err(|e| anyhow!("the window has no display handle: {e}"))?
            .as_raw();
        let handle = window
            .window_handle()
            .map_err(|e| anyhow!("the window has no handle: {e}"))?
            .as_raw();
        let ctx = Context::with_window(&ContextOptions::from_env(args.device), display, handle)?;
        let screen = Screen::new(&ctx, &window, args.present_mode.into())?;
        let size = window.inner_size();
        let stage = Stage::new(&ctx, screen.color_format, IN_FLIGHT, args.crowd.skinning());
        let keys = TextOverlay::new(&ctx, screen.color_format, IN_FLIGHT)?;
        let mut viewer = Self {
            args: ViewArgsCopy {
                background: args.background,
                exit_after_frames: args.exit_after_frames,
            },
            window,
            clocks: Vec::new(),
            stage,
            screen,
            ctx,
            camera: Camera::framing(Vec3::splat(-1.0), Vec3::splat(1.0), 1.0, 30.0, 15.0),
            home: Camera::framing(Vec3::splat(-1.0), Vec3::splat(1.0), 1.0, 30.0, 15.0),
            playing: !args.paused,
            pointer: Pointer::default(),
            last: Instant::now(),
            frames: 0,
            fps: 0.0,
            title_at: Instant::now(),
            screenshots: 0,
            window_gone: false,
            size,
            started: Instant::now(),
            show_skeleton: false,
            weights: false,
            selected: None,
            show_keys: args.keys,
            plain: args.plain,
            keys,
        };
        for (model, placement) in models {
            if let Err(e) = viewer.add(
                model,
                placement,
                args.clip.as_deref(),
                args.time,
                &args.crowd,
            ) {
                eprintln!("marrow: {e}");
            }
        }
        if viewer.clocks.is_empty() {
            return Err(anyhow!("no model could be shown"));
        }
        viewer.frame_all();
        viewer.home = viewer.camera;
        viewer.show_skeleton = args.skeleton;
        if let Some(joint) = &args.weights {
            let first = &viewer.stage.actors[0].model;
            let skin = first
                .skins
                .first()
                .ok_or_else(|| anyhow!("{}: --weights needs a skinned model", first.name))?;
            let by_name = skin
                .joints
                .iter()
                .position(|&n| first.nodes[n as usize].name.as_deref() == Some(joint.as_str()));
            let by_index = joint
                .parse::<usize>()
                .ok()
                .filter(|&i| i < skin.joints.len());
            viewer.selected = Some(
                by_name
                    .or(by_index)
                    .ok_or_else(|| anyhow!("{}: no joint '{joint}' in skins[0]", first.name))?,
            );
            viewer.weights = true;
        }
        Ok(viewer)
    }

    /// Adds `model` (as a crowd when `crowd.instances` > 1) playing `clip` from `time`.
    fn add(
        &mut self,
        model: Model,
        placement: Option<Mat4>,
        clip: Option<&str>,
        time: f32,
        crowd: &super::CrowdArgs,
    ) -> Result<()> {
        let chosen = match clip {
            Some(_) => choose_clip(&model, clip).or_else(|_| choose_clip(&model, None))?,
            None => choose_clip(&model, None)?,
        };
        let mut clock = Playback::new(
            chosen.map_or(0.0, |c| model.clips[c].duration()),
            LoopMode::Loop,
        );
        clock.seek(time);
        let warnings =
            self.stage
                .add(model, placement, chosen, crowd.instances, crowd.mixed_clips)?;
        super::warn(&warnings);
        self.clocks.push(ActorClock {
            clip: chosen,
            clock,
            fade: None,
        });
        Ok(())
    }

    fn aspect(&self) -> f32 {
        let size = self.size;
        size.width.max(1) as f32 / size.height.max(1) as f32
    }

    /// Frames every model from the current angles.
    fn frame_all(&mut self) {
        let (lo, hi) = self
            .stage
            .world_bounds()
            .unwrap_or((Vec3::splat(-1.0), Vec3::ONE));
        self.camera = Camera::framing(lo, hi, self.aspect(), self.camera.yaw, self.camera.pitch);
    }

    fn overlays(&self) -> Overlays {
        Overlays {
            skeleton: self.show_skeleton,
            plain: self.plain,
            weights: match (self.weights, self.selected) {
                (true, Some(j)) => Some((0, j as u32)),
                (true, None) => Some((usize::MAX, 0)),
                _ => None,
            },
        }
    }

    fn advance(&mut self) {
        let now = Instant::now();
        let dt = (now - self.last).as_secs_f32().min(0.25);
        self.last = now;
        self.fps = if self.fps == 0.0 {
            1.0 / dt.max(1e-4)
        } else {
            self.fps * 0.9 + 0.1 / dt.max(1e-4)
        };
        for (i, a) in self.clocks.iter_mut().zip(&mut self.stage.actors) {
            if self.playing {
                i.clock.advance(dt);
            }
            match &mut i.fade {
                Some((clip, clock, elapsed)) => {
                    // Fades run in wall time, even while paused.
                    *elapsed += dt;
                    if self.playing {
                        clock.advance(dt);
                    }
                    let s = (*elapsed / FADE).clamp(0.0, 1.0);
                    let weight = s * s * (3.0 - 2.0 * s);
                    let from = (*clip, clock.clip_time());
                    let to = (i.clip, i.clock.clip_time());
                    a.animate(to, Some((from, weight)));
                    if *elapsed >= FADE {
                        i.fade = None;
                    }
                }
                None => {
                    a.animate((i.clip, i.clock.clip_time()), None);
                }
            }
        }
    }

    /// Draws and presents one frame; minimised windows draw nothing.
    fn draw(&mut self) -> Result<()> {
        self.advance();
        if self.screen.swapchain.is_none() {
            self.recreate()?;
            if self.screen.swapchain.is_none() {
                return Ok(());
            }
        }
        let f = self.screen.frame % IN_FLIGHT;
        self.screen.commands.wait(f)?;
        let swapchain = self.screen.swapchain.as_ref().expect("checked above");
        let (index, suboptimal) = match swapchain.acquire(self.screen.acquired[f])? {
            Acquired::Image { index, suboptimal } => (index, suboptimal),
            Acquired::OutOfDate => return self.recreate(),
            Acquired::SurfaceLost => {
                self.window_gone = true;
                return Ok(());
            }
        };
        let extent = swapchain.extent;
        let image = swapchain.images[index as usize];
        let image_view = swapchain.views[index as usize];
        let finished = swapchain.render_finished[index as usize];
        let depth = self.screen.depth.as_ref().expect("made with the swapchain");
        let overlays = self.overlays();
        self.stage.prepare(f, overlays)?;
        if self.show_keys {
            self.keys.update(
                f,
                &KEYS.lines().collect::<Vec<_>>(),
                extent,
                key_scale(extent),
            )?;
        }
        let cmd = self.screen.commands.begin(f)?;
        self.stage.record_before_pass(cmd, f, overlays);
        use vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};
        // The image was last read by the presentation engine, which the acquire semaphore
        // orders before colour output.
        let color = ColorTarget {
            image,
            view: image_view,
            last_use: (S::COLOR_ATTACHMENT_OUTPUT, A::NONE),
        };
        begin_pass(&self.ctx, cmd, &color, depth, extent, self.args.background);
        self.stage.draw(cmd, extent, f, &self.camera, overlays);
        if self.show_keys {
            self.keys.draw(cmd, f);
        }
        end_pass(&self.ctx, cmd);
        let to_present = [transition(
            image,
            vk::ImageAspectFlags::COLOR,
            (
                L::COLOR_ATTACHMENT_OPTIMAL,
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_WRITE,
            ),
            (L::PRESENT_SRC_KHR, S::NONE, A::NONE),
        )];
        unsafe {
            self.ctx.device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&to_present),
            )
        };
        self.screen
            .commands
            .submit_waiting(f, &[self.screen.acquired[f]], &[finished])?;
        let stale = swapchain.present(index)?;
        self.screen.frame += 1;
        self.frames += 1;
        if stale || suboptimal {
            self.recreate()?;
        }
        if self.title_at.elapsed().as_secs_f32() > 0.5 {
            self.title_at = Instant::now();
            self.window.set_title(&self.title());
        }
        Ok(())
    }

    /// Recreates the swapchain at the window's size; a lost surface means the window is gone.
    fn recreate(&mut self) -> Result<()> {
        match self.screen.recreate(self.size) {
            Err(e)
                if matches!(
                    e.downcast_ref::<GpuError>(),
                    Some(GpuError::Vulkan {
                        result: vk::Result::ERROR_SURFACE_LOST_KHR,
                        ..
                    })
                ) =>
            {
                self.window_gone = true;
                Ok(())
            }
            other => other,
        }
    }

    /// The node of the selected joint, if any.
    fn selected_node(&self) -> Option<u32> {
        let skin = self.stage.actors.first()?.model.skins.first()?;
        self.selected.and_then(|j| skin.joints.get(j).copied())
    }

    fn select(&mut self, forward: bool) {
        let Some(count) = self
            .stage
            .actors
            .first()
            .and_then(|a| a.model.skins.first())
            .map(|s| s.joints.len())
        else {
            return;
        };
        self.selected = Some(match self.selected {
            None if forward => 0,
            None => count - 1,
            Some(j) if forward => (j + 1) % count,
            Some(j) => (j + count - 1) % count,
        });
    }

    fn title(&self) -> String {
        let first = &self.clocks[0];
        let mode = match first.clock.mode {
            LoopMode::Loop => "loop",
            LoopMode::Once => "once",
            LoopMode::PingPong => "ping-pong",
        };
        let model = &self.stage.actors[0].model;
        let names: Vec<&str> = self
            .stage
            .actors
            .iter()
            .map(|a| a.model.name.as_str())
            .collect();
        let joint = self.selected_node().map_or(String::new(), |n| {
            let name = model.nodes[n as usize]
                .name
                .as_deref()
                .unwrap_or("(unnamed)");
            format!(" — joint {name}")
        });
        format!(
            "marrow — {} — {} {:.2} / {:.2} s ×{:.2} {}{}{joint} — {:.0} fps",
            names.join(", "),
            first.clip_name(model),
            first.clock.clip_time(),
            first.clock.duration(),
            first.clock.speed,
            mode,
            if self.playing { "" } else { " (paused)" },
            self.fps
        )
    }

    /// Renders the current view offscreen at the window's size and writes it to `path`.
    fn screenshot(&mut self, path: &std::path::Path) -> Result<()> {
        let size = self.size;
        let extent = vk::Extent2D {
            width: size.width.max(1),
            height: size.height.max(1),
        };
        // The window's stage draws in the swapchain's format; screenshots need their own.
        let mut stage = self.stage.twin(OFFSCREEN_FORMAT, 1)?;
        let overlays = self.overlays();
        let camera = self.camera;
        stage.prepare(0, overlays)?;
        let mut keys = TextOverlay::new(&self.ctx, OFFSCREEN_FORMAT, 1)?;
        let show_keys = self.show_keys;
        if show_keys {
            keys.update(
                0,
                &KEYS.lines().collect::<Vec<_>>(),
                extent,
                key_scale(extent),
            )?;
        }
        let mut target = Offscreen::new(&self.ctx, extent, 1)?;
        target.draw(
            0,
            self.args.background,
            true,
            |cmd| stage.record_before_pass(cmd, 0, overlays),
            |cmd, extent| {
                stage.draw(cmd, extent, 0, &camera, overlays);
                if show_keys {
                    keys.draw(cmd, 0);
                }
            },
        )?;
        let pixels = target.take_pixels(0)?.expect("just drawn");
        write_png(path, (extent.width, extent.height), &pixels)
    }

    fn key(&mut self, key: &Key) -> Result<()> {
        let step = 1.0 / 30.0;
        match key {
            Key::Named(NamedKey::Space) => self.playing = !self.playing,
            Key::Named(NamedKey::ArrowRight) if !self.playing => self
                .clocks
                .iter_mut()
                .for_each(|i| i.clock.advance(step / i.clock.speed.abs().max(1e-3))),
            Key::Named(NamedKey::ArrowLeft) if !self.playing => self
                .clocks
                .iter_mut()
                .for_each(|i| i.clock.advance(-step / i.clock.speed.abs().max(1e-3))),
            Key::Named(NamedKey::Home) => self.clocks.iter_mut().for_each(|i| i.clock.seek(0.0)),
            Key::Named(NamedKey::Tab) => {
                let forward = !self.pointer.modifiers.shift_key();
                self.select(forward);
            }
            Key::Named(NamedKey::F12) => {
                self.screenshots += 1;
                let path = PathBuf::from(format!("marrow-screenshot-{:03}.png", self.screenshots));
                self.screenshot(&path)?;
                println!("{}", path.display());
            }
            Key::Character(c) => match c.as_str() {
                "f" | "F" => self.frame_all(),
                "k" | "K" => self.show_skeleton = !self.show_skeleton,
                "w" | "W" => {
                    self.weights = !self.weights;
                    if self.weights && self.selected.is_none() {
                        self.select(true);
                    }
                }
                "h" | "H" => self.show_keys = !self.show_keys,
                "t" | "T" => self.plain = !self.plain,
                "r" | "R" => self.camera = self.home,
                "l" | "L" => self.clocks.iter_mut().for_each(|i| {
                    i.clock.mode = i.clock.mode.next();
                    i.clock.seek(i.clock.clip_time());
                }),
                "+" | "=" => self
                    .clocks
                    .iter_mut()
                    .for_each(|i| i.clock.speed = (i.clock.speed * 1.25).min(4.0)),
                "-" | "_" => self
                    .clocks
                    .iter_mut()
                    .for_each(|i| i.clock.speed = (i.clock.speed / 1.25).max(0.1)),
                "[" | "]" => {
                    let forward = c.as_str() == "]";
                    for (i, a) in self.clocks.iter_mut().zip(&mut self.stage.actors) {
                        let n = a.model.clips.len();
                        if n > 1 {
                            let c = i.clip.unwrap_or(0);
                            let next = Some(if forward {
                                (c + 1) % n
                            } else {
                                (c + n - 1) % n
                            });
                            i.set_clip(&a.model, next);
                            a.measure(next);
                        }
                    }
                }
                _ => {}
            },
            _ => {}
        }
        Ok(())
    }

    fn pointer_moved(&mut self, to: Vec2) {
        let delta = to - self.pointer.position;
        self.pointer.position = to;
        let pan =
            self.pointer.panning || (self.pointer.orbiting && self.pointer.modifiers.shift_key());
        if pan {
            let forward = self.camera.forward();
            let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
            let up = right.cross(forward);
            let height = self.size.height.max(1) as f32;
            // One window height of drag moves the target by the visible height at its distance.
            let scale =
                2.0 * self.camera.distance * (self.camera.fov_y * 0.5).to_radians().tan() / height;
            self.camera.target += (-right * delta.x + up * delta.y) * scale;
        } else if self.pointer.orbiting {
            self.camera.yaw -= delta.x * 0.3;
            self.camera.pitch = (self.camera.pitch + delta.y * 0.3).clamp(-89.0, 89.0);
        }
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        // The models' buffers go first; the GPU must be done with them.
        unsafe {
            let _ = self.ctx.device.device_wait_idle();
        }
    }
}

/// The key list H shows over the frame.
const KEYS: &str = "\
left drag     orbit          right/middle drag, shift-drag  pan
wheel         zoom           F  frame all      R  reset view
space         play/pause     left/right  step a frame (paused)
Home          restart        [ ]  previous/next clip
+ -           speed          L  loop, once, ping-pong
K             skeleton       W  bone weights   Tab/Shift-Tab  joint
T             textures       F12  screenshot   H  hide these keys";

/// Glyph pixel size for the key list: 1 on small windows, 2 from 1000 pixels wide.
fn key_scale(extent: vk::Extent2D) -> f32 {
    if extent.width >= 1000 {
        2.0
    } else {
        1.0
    }
}

struct App {
    args: ViewArgs,
    /// Loaded before the window opens, so bad files are reported without a display.
    models: Vec<(Model, Option<Mat4>)>,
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
            Ok(v) => self.viewer = Some(v),
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(viewer) = self.viewer.as_mut() else {
            return;
        };
        let result = match event {
            WindowEvent::CloseRequested => {
                event_loop.exit();
                Ok(())
            }
            WindowEvent::Resized(size) => {
                viewer.size = size;
                viewer.recreate()
            }
            WindowEvent::Destroyed => {
                viewer.window_gone = true;
                event_loop.exit();
                Ok(())
            }
            WindowEvent::RedrawRequested => {
                let r = viewer.draw();
                if viewer.window_gone
                    || viewer
                        .args
                        .exit_after_frames
                        .is_some_and(|n| viewer.frames >= n)
                {
                    event_loop.exit();
                }
                r
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                viewer.key(&event.logical_key)
            }
            WindowEvent::ModifiersChanged(m) => {
                viewer.pointer.modifiers = m.state();
                Ok(())
            }
            WindowEvent::CursorMoved { position, .. } => {
                viewer.pointer_moved(Vec2::new(position.x as f32, position.y as f32));
                Ok(())
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let down = state == ElementState::Pressed;
                match button {
                    MouseButton::Left => viewer.pointer.orbiting = down,
                    MouseButton::Right | MouseButton::Middle => viewer.pointer.panning = down,
                    _ => {}
                }
                Ok(())
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                viewer.camera.distance = (viewer.camera.distance * 0.9f32.powf(lines)).max(1e-4);
                Ok(())
            }
            WindowEvent::DroppedFile(path) => {
                match crate::import::load(&path) {
                    Ok(model) => {
                        if let Err(e) = viewer.add(model, None, None, 0.0, &self.args.crowd) {
                            eprintln!("marrow: {e}");
                        }
                    }
                    Err(e) => eprintln!("marrow: {e}"),
                }
                Ok(())
            }
            _ => Ok(()),
        };
        if let Err(e) = result {
            self.fail(event_loop, e);
        }
    }

    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if let Some(v) = &self.viewer {
            v.window.request_redraw();
        }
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
    let models = load_models(&args.models, true)?;
    let event_loop = event_loop()?;
    let mut app = App {
        args,
        models,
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
        let ctx = viewer.ctx.clone();
        drop(viewer);
        ctx.check_teardown()?;
        println!(
            "{frames} frames in {seconds:.2} s, {:.1} frames/s",
            frames as f64 / seconds.max(1e-9)
        );
    }
    Ok(())
}
