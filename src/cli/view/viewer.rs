//! The running viewer: the models on a stage drawn into the window's target, their cross-fading
//! clocks, the camera, the overlays and the panel, changed by [`Action`]s and the panel's
//! [`Request`]s.

use super::input::{Action, Input, KEYS};
use super::panel::{FrameHistory, FrameTimes, Panel, PanelFrame, Request, Shown, View};
use super::ViewArgs;
use crate::anim::{CrossFadeClock, LoopMode, Playback, Pose};
use crate::cli::{choose_clip, warn, CrowdArgs, Placement};
use crate::gpu::GpuTimer;
use crate::gpu::{Context, ContextOptions, GpuError};
use crate::model::{Mesh, Model};
use crate::output::write_png;
use crate::render::{
    Acquire, Camera, Framing, Offscreen, Overlays, PanelRenderer, Stage, StageTimes, Surface,
    TextOverlay, WindowTarget, OFFSCREEN_FORMAT,
};
use anyhow::{anyhow, Result};
use ash::vk;
use glam::Mat4;
use std::cell::{Cell, RefCell};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::dpi::PhysicalSize;
use winit::window::Window;

/// The viewer's state between window events.
pub struct Viewer {
    /// The window drawn into; kept to ask for redraws and set the title.
    pub window: Arc<Window>,
    /// Turns window events into actions.
    pub input: Input,
    background: [f32; 4],
    exit_after_frames: Option<u64>,
    /// One per actor on the stage (same index).
    clocks: Vec<CrossFadeClock>,
    /// Where each actor stands (same index), as the panel edits it.
    placements: Vec<Placement>,
    /// The last model that failed to load, as its one-line error, for the panel.
    pub load_error: Option<String>,
    /// The command line's crowd flags, for models added later.
    crowd: CrowdArgs,
    stage: Stage,
    target: WindowTarget,
    camera: Camera,
    home: Camera,
    playing: bool,
    last: Instant,
    /// Frames presented.
    pub frames: u64,
    fps: f32,
    title_at: Instant,
    screenshots: u32,
    /// The window was destroyed from outside: stop as if it had been closed.
    pub window_gone: bool,
    /// When the viewer opened, for the frame rate printed at exit.
    pub started: Instant,
    /// K: joints and bones drawn over the meshes.
    show_skeleton: bool,
    /// The panel's bind-pose overlay, beside the skeleton.
    bind_pose: bool,
    /// W: the selected joint's weights as a heat map.
    weights: bool,
    /// Tab / Shift-Tab: a joint of the first model's first skin, by index in that skin.
    selected: Option<usize>,
    /// H: the key list over the frame.
    show_keys: bool,
    /// T: materials without their textures.
    plain: bool,
    keys: TextOverlay,
    /// F1: the side panel, and what draws it.
    pub panel: Panel,
    panel_renderer: PanelRenderer,
    /// Texture changes the panel made that no drawn frame has applied yet (a skipped frame
    /// keeps them for the next).
    panel_textures: egui::TexturesDelta,
    /// The frames of the last seconds, kept while the panel is shown.
    history: FrameHistory,
    /// Timestamps of each frame: start, after the scene's work before the pass, after the pass
    /// and the panel's redraw and copy; the panel's Frame section reads them. Taken with the
    /// panel closed too: on lavapipe a timestamp hands the commands before it to the rasteriser
    /// at once, and taking them made frames 1.3× faster (docs/PERFORMANCE.md). None
    /// between the scene's and the panel's draws: mid-pass, that flush costs a second pass over
    /// the image.
    timer: Option<GpuTimer>,
    /// What the frame shows may have changed since the last frame was drawn (an input, a
    /// resize, a panel request): an idle viewer draws only then.
    changed: bool,
    /// The last frame found a clock playing or a cross-fade running: the next frame differs.
    moving: bool,
    /// When the panel asked to be laid out again without new input.
    panel_due: Option<Instant>,
}

impl Viewer {
    /// Opens the device on `window` and puts `models` on the stage as `args` says.
    pub fn new(
        args: &ViewArgs,
        window: Arc<Window>,
        models: Vec<(Model, Option<Mat4>)>,
    ) -> Result<Self> {
        let size = extent(window.inner_size());
        let target = WindowTarget::new(
            &ContextOptions::from_env(args.device),
            window.clone(),
            size,
            args.present_mode.into(),
        )?;
        let ctx = target.context();
        let stage = Stage::new(
            ctx,
            target.color_format(),
            vk::SampleCountFlags::TYPE_1,
            target.in_flight(),
            args.crowd.setup(),
        );
        let keys = TextOverlay::new(ctx, target.color_format(), target.in_flight())?;
        let panel_renderer = PanelRenderer::new(ctx, target.color_format(), target.in_flight())?;
        let panel = Panel::new(&window, !args.no_panel, args.panel_layout.clone());
        let timer = GpuTimer::new(ctx, target.in_flight(), 3)?;
        let mut viewer = Self {
            window,
            input: Input::default(),
            background: args.background,
            exit_after_frames: args.exit_after_frames,
            clocks: Vec::new(),
            placements: Vec::new(),
            load_error: None,
            crowd: args.crowd.clone(),
            stage,
            target,
            camera: Framing::default().camera(&[], 1.0),
            home: Framing::default().camera(&[], 1.0),
            playing: !args.paused,
            last: Instant::now(),
            frames: 0,
            fps: 0.0,
            title_at: Instant::now(),
            screenshots: 0,
            window_gone: false,
            started: Instant::now(),
            show_skeleton: false,
            bind_pose: false,
            weights: false,
            selected: None,
            show_keys: args.keys,
            plain: args.plain,
            keys,
            panel,
            panel_renderer,
            panel_textures: egui::TexturesDelta::default(),
            history: FrameHistory::default(),
            timer,
            changed: true,
            moving: false,
            panel_due: None,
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
    pub fn add(
        &mut self,
        model: Model,
        placement: Option<Mat4>,
        clip: Option<&str>,
        time: f32,
        crowd: &CrowdArgs,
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
        warn(&warnings);
        self.clocks.push(CrossFadeClock::new(chosen, clock));
        let placed = self.stage.actors.last().expect("just added").placement;
        self.placements.push(Placement::of(placed));
        Ok(())
    }

    /// Loads the model at `path` and adds it beside the others, with the command line's crowd
    /// flags; a failure is reported on stderr and kept for the panel.
    pub fn load(&mut self, path: &Path) {
        let crowd = self.crowd.clone();
        let added = crate::import::load(path)
            .map_err(anyhow::Error::from)
            .and_then(|model| self.add(model, None, None, 0.0, &crowd));
        match added {
            Ok(()) => self.load_error = None,
            Err(e) => {
                eprintln!("marrow: {e}");
                self.load_error = Some(e.to_string());
            }
        }
    }

    /// The device everything here draws with.
    pub fn context(&self) -> &Arc<Context> {
        self.target.context()
    }

    /// Notes that what the frame shows may have changed: an input, a resize, a dropped file.
    pub fn touch(&mut self) {
        self.changed = true;
    }

    /// When the next frame is due: at once while a clock plays or a cross-fade runs, after a
    /// change, and always under `--exit-after-frames` (which counts frames, and a paused viewer
    /// would never reach its count); at the time the panel asked for; otherwise not until an
    /// event (none), so an idle viewer draws nothing and waits.
    pub fn next_frame(&self) -> Option<Instant> {
        if self.moving || self.changed || self.exit_after_frames.is_some() {
            return Some(Instant::now());
        }
        self.panel_due.filter(|_| self.panel.shown)
    }

    /// True once the window is gone or `--exit-after-frames` frames have been shown.
    pub fn done(&self) -> bool {
        self.window_gone || self.exit_after_frames.is_some_and(|n| self.frames >= n)
    }

    fn aspect(&self) -> f32 {
        let size = self.target.size();
        size.width.max(1) as f32 / size.height.max(1) as f32
    }

    /// Frames every model from the current angles.
    fn frame_all(&mut self) {
        let framing = Framing {
            yaw: self.camera.yaw,
            pitch: self.camera.pitch,
            distance: None,
            fov_y: self.camera.fov_y,
        };
        self.camera = framing.camera(&self.stage.world_points(), self.aspect());
    }

    fn overlays(&self) -> Overlays {
        Overlays {
            skeleton: self.show_skeleton,
            bind_pose: self.bind_pose,
            selected: self.selected.map(|j| (0, j as u32)),
            plain: self.plain,
            weights: self.weights.then(|| self.selected.map(|j| (0, j as u32))),
        }
    }

    /// Moves every clock on by the wall time since the last frame and poses the models; returns
    /// that time and what the animation stages took. After a frame that left nothing moving the
    /// clocks stood still while the viewer waited, so they move by nothing.
    fn advance(&mut self) -> (Duration, StageTimes) {
        let now = Instant::now();
        let wall = (now - self.last).as_secs_f32().min(0.25);
        self.last = now;
        self.fps = if self.fps == 0.0 {
            1.0 / wall.max(1e-4)
        } else {
            self.fps * 0.9 + 0.1 / wall.max(1e-4)
        };
        let dt = if self.moving { wall } else { 0.0 };
        let mut moving = self.playing;
        let mut times = StageTimes::default();
        for (clock, actor) in self.clocks.iter_mut().zip(&mut self.stage.actors) {
            let sample = clock.advance(dt, self.playing);
            moving |= sample.from.is_some_and(|(_, weight)| weight < 1.0);
            let t = actor.animate(sample.to, sample.from);
            times.sample += t.sample;
            times.hierarchy += t.hierarchy;
            times.palette += t.palette;
        }
        self.moving = moving;
        (Duration::from_secs_f32(wall), times)
    }

    /// Draws and presents one frame; minimised windows draw nothing.
    pub fn draw(&mut self) -> Result<()> {
        self.changed = false;
        let panel = match self.panel.shown {
            true => Some(self.lay_out_panel()?),
            false => None,
        };
        self.panel_due = panel
            .as_ref()
            .and_then(|p| p.repaint_after)
            .and_then(|after| Instant::now().checked_add(after));
        let (dt, stages) = self.advance();
        let frame = match self.target.acquire()? {
            Acquire::Frame(frame) => frame,
            Acquire::Skip => {
                // A recreated swapchain is drawn next; a minimised window waits for its resize.
                let size = self.target.size();
                self.changed |= size.width > 0 && size.height > 0;
                return Ok(());
            }
            Acquire::Lost => {
                self.window_gone = true;
                return Ok(());
            }
        };
        let f = frame.slot;
        let shows_panel = panel.is_some();
        // The slot's last frame is done (acquire waited for it), so its timestamps are there.
        let timer = self.timer.as_ref();
        let gpu = match timer.filter(|_| shows_panel) {
            Some(t) => t
                .read(f)?
                .map(|m| [m[1], m[2] - m[1]].map(|ns| (ns * 1e-6) as f32)),
            None => None,
        };
        let overlays = self.overlays();
        let upload = self.stage.prepare(f, overlays)?;
        if self.show_keys {
            let lines = self.key_lines();
            self.keys.update(
                f,
                &lines.iter().map(String::as_str).collect::<Vec<_>>(),
                frame.extent,
                key_scale(frame.extent),
            )?;
        }
        let mut panel_draw = None;
        if let Some(mut p) = panel {
            let textures = std::mem::take(&mut self.panel_textures);
            self.panel_renderer.prepare(f, &textures)?;
            let whole = self
                .panel_renderer
                .needs_whole(p.dock, p.pixels_per_point, frame.extent);
            let dockable = self.target.takes_copies();
            panel_draw = Some(self.panel.tessellate(&mut p, whole, dockable));
        }
        let (stage, keys, camera, show_keys) =
            (&self.stage, &self.keys, &self.camera, self.show_keys);
        let (extent, panel_renderer) = (frame.extent, RefCell::new(&mut self.panel_renderer));
        let panel_drawn = Cell::new(Ok(()));
        let panel_failed = |r: Result<(), GpuError>| {
            if r.is_err() {
                panel_drawn.set(r);
            }
        };
        let recording = Cell::new(Duration::ZERO);
        let mark = |cmd, k| {
            if let Some(t) = timer {
                t.mark(cmd, f, k);
            }
        };
        let surface = self.target.present(
            frame,
            self.background,
            |cmd| {
                let started = Instant::now();
                if let Some(t) = timer {
                    t.reset(cmd, f);
                }
                mark(cmd, 0);
                stage.record_before_pass(cmd, f, overlays);
                mark(cmd, 1);
                if let Some(p) = panel_draw {
                    panel_failed(panel_renderer.borrow_mut().update(cmd, extent, p));
                }
                recording.set(recording.get() + started.elapsed());
            },
            |cmd, extent| {
                let started = Instant::now();
                stage.draw(cmd, extent, f, &camera.shot(), overlays);
                if show_keys {
                    keys.draw(cmd, f);
                }
                recording.set(recording.get() + started.elapsed());
            },
            |cmd, drawn| {
                let started = Instant::now();
                if shows_panel {
                    panel_failed(panel_renderer.borrow_mut().composite(cmd, drawn));
                }
                mark(cmd, 2);
                recording.set(recording.get() + started.elapsed());
            },
        )?;
        panel_drawn.into_inner()?;
        if shows_panel {
            let ms = |d: Duration| d.as_secs_f32() * 1e3;
            self.history.push(
                Instant::now(),
                FrameTimes {
                    frame: ms(dt),
                    sample: ms(stages.sample),
                    hierarchy: ms(stages.hierarchy),
                    palette: ms(stages.palette),
                    upload: ms(upload),
                    record: ms(recording.get()),
                    gpu,
                },
            );
        }
        self.frames += 1;
        if surface == Surface::Lost {
            self.window_gone = true;
        }
        if self.title_at.elapsed().as_secs_f32() > 0.5 {
            self.title_at = Instant::now();
            self.window.set_title(&self.title());
        }
        Ok(())
    }

    /// Lays the panel out and does what its widgets ask; keeps its texture changes for the
    /// next frame drawn.
    fn lay_out_panel(&mut self) -> Result<PanelFrame> {
        let mut requests = Vec::new();
        let view = View {
            stage: &self.stage,
            clocks: &self.clocks,
            playing: self.playing,
            device: &self.target.context().info.name,
            history: &self.history,
            placements: &self.placements,
            selected: self.selected,
            shown: Shown {
                skeleton: self.show_skeleton,
                bind_pose: self.bind_pose,
                weights: self.weights,
                plain: self.plain,
                keys: self.show_keys,
            },
            load_error: self.load_error.as_deref(),
        };
        let size = self.target.size();
        let mut frame = self.panel.run(
            &self.window,
            (size.width, size.height),
            &view,
            &mut requests,
        );
        self.panel_textures
            .append(std::mem::take(&mut frame.textures));
        // The panel was laid out from the state before its requests: it shows them next frame.
        self.changed |= !requests.is_empty();
        for request in requests {
            self.request(request)?;
        }
        Ok(frame)
    }

    /// Does what a widget of the panel asks.
    fn request(&mut self, request: Request) -> Result<()> {
        match request {
            Request::Key(action) => return self.apply(action),
            Request::SwitchClip { actor, clip } => self.switch_clip(actor, clip),
            Request::Speed { actor, speed } => self.clocks[actor].clock.speed = speed,
            Request::Loop { actor, mode } => set_loop(&mut self.clocks[actor], mode),
            Request::FadeSeconds { actor, seconds } => {
                self.clocks[actor].fade_seconds = seconds.max(0.0)
            }
            // As `--time` does: every model to the same clip time.
            Request::Seek(time) => self.clocks.iter_mut().for_each(|c| c.clock.seek(time)),
            Request::Weight(weight) => {
                let overrides = &mut self.stage.actors[0].weight_overrides;
                overrides.retain(|o| (o.node, o.target) != (weight.node, weight.target));
                overrides.push(weight);
            }
            Request::ClearWeights => self.stage.actors[0].weight_overrides.clear(),
            Request::SelectJoint(joint) => {
                self.selected = Some(joint);
                self.weights = true;
            }
            Request::BindPose(on) => {
                self.bind_pose = on;
                self.show_skeleton |= on;
            }
            Request::Add(path) => self.load(&path),
            Request::Remove(actor) if self.clocks.len() > 1 => {
                self.stage.remove(actor);
                self.clocks.remove(actor);
                self.placements.remove(actor);
                // The selected joint and the morph sliders are the first model's.
                if actor == 0 {
                    self.selected = None;
                    self.weights = false;
                }
            }
            Request::Remove(_) => {}
            Request::Place { actor, placement } => {
                self.placements[actor] = placement;
                self.stage.actors[actor].placement = placement.matrix();
            }
        }
        Ok(())
    }

    /// Switches model `actor` to `clip`, cross-fading from the clip it played.
    fn switch_clip(&mut self, actor: usize, clip: usize) {
        let a = &mut self.stage.actors[actor];
        self.clocks[actor].switch(Some(clip), a.model.clips[clip].duration());
        a.measure(Some(clip));
    }

    /// Follows the window to `size`; a lost surface means the window is gone.
    pub fn resize(&mut self, size: PhysicalSize<u32>) -> Result<()> {
        if self.target.resize(extent(size))? == Surface::Lost {
            self.window_gone = true;
        }
        Ok(())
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

    /// The key list, then a line per morphing node of each model with its first instance's
    /// active weights.
    fn key_lines(&self) -> Vec<String> {
        let mut lines: Vec<String> = KEYS.lines().map(str::to_string).collect();
        for actor in &self.stage.actors {
            for (node, weights) in morph_weights(&actor.model, actor.pose()) {
                lines.push(format!(
                    "{} {}: {}",
                    actor.model.name,
                    node,
                    weights.join("  ")
                ));
            }
        }
        lines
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
        let weights = morph_weights(model, self.stage.actors[0].pose())
            .into_iter()
            .next()
            .map_or(String::new(), |(_, w)| {
                format!(" — weights {}", w.join(" "))
            });
        format!(
            "marrow — {} — {} {:.2} / {:.2} s ×{:.2} {}{}{joint}{weights} — {:.0} fps",
            names.join(", "),
            clip_name(model, first.clip()),
            first.clock.clip_time(),
            first.clock.duration(),
            first.clock.speed,
            mode,
            if self.playing { "" } else { " (paused)" },
            self.fps
        )
    }

    /// Renders the current view offscreen at the window's size and writes it to `path`.
    pub fn screenshot(&mut self, path: &Path) -> Result<()> {
        let size = self.target.size();
        let extent = vk::Extent2D {
            width: size.width.max(1),
            height: size.height.max(1),
        };
        // The window's stage draws in the swapchain's format; screenshots need their own.
        let mut stage = self.stage.twin(OFFSCREEN_FORMAT, 1)?;
        let overlays = self.overlays();
        let camera = self.camera;
        stage.prepare(0, overlays)?;
        let mut keys = TextOverlay::new(self.context(), OFFSCREEN_FORMAT, 1)?;
        let show_keys = self.show_keys;
        if show_keys {
            let lines = self.key_lines();
            keys.update(
                0,
                &lines.iter().map(String::as_str).collect::<Vec<_>>(),
                extent,
                key_scale(extent),
            )?;
        }
        let mut target = Offscreen::new(self.context(), extent, 1, 1)?;
        target.draw(
            0,
            self.background,
            true,
            |cmd| stage.record_before_pass(cmd, 0, overlays),
            |cmd, extent| {
                stage.draw(cmd, extent, 0, &camera.shot(), overlays);
                if show_keys {
                    keys.draw(cmd, 0);
                }
            },
        )?;
        let pixels = target.take_pixels(0)?.expect("just drawn");
        Ok(write_png(path, (extent.width, extent.height), &pixels)?)
    }

    /// Does what `action` asks.
    pub fn apply(&mut self, action: Action) -> Result<()> {
        let step = 1.0 / 30.0;
        match action {
            Action::Orbit(pixels) => self.camera.orbit(pixels),
            Action::Pan(pixels) => self.camera.pan(pixels, self.target.size().height),
            Action::Zoom(lines) => self.camera.zoom(lines),
            Action::FrameAll => self.frame_all(),
            Action::ResetView => self.camera = self.home,
            Action::PlayPause => self.playing = !self.playing,
            Action::StepForward | Action::StepBack if !self.playing => {
                let step = if action == Action::StepForward {
                    step
                } else {
                    -step
                };
                for c in &mut self.clocks {
                    c.clock.advance(step / c.clock.speed.abs().max(1e-3));
                }
            }
            Action::StepForward | Action::StepBack => {}
            Action::Restart => self.clocks.iter_mut().for_each(|c| c.clock.seek(0.0)),
            Action::NextClip | Action::PreviousClip => {
                let forward = action == Action::NextClip;
                for actor in 0..self.clocks.len() {
                    let n = self.stage.actors[actor].model.clips.len();
                    if n > 1 {
                        let clip = self.clocks[actor].clip().unwrap_or(0);
                        let next = if forward {
                            (clip + 1) % n
                        } else {
                            (clip + n - 1) % n
                        };
                        self.switch_clip(actor, next);
                    }
                }
            }
            Action::SpeedUp => self
                .clocks
                .iter_mut()
                .for_each(|c| c.clock.speed = (c.clock.speed * 1.25).min(4.0)),
            Action::SlowDown => self
                .clocks
                .iter_mut()
                .for_each(|c| c.clock.speed = (c.clock.speed / 1.25).max(0.1)),
            Action::CycleLoop => self
                .clocks
                .iter_mut()
                .for_each(|c| set_loop(c, c.clock.mode.next())),
            Action::ToggleSkeleton => self.show_skeleton = !self.show_skeleton,
            Action::ToggleWeights => {
                self.weights = !self.weights;
                if self.weights && self.selected.is_none() {
                    self.select(true);
                }
            }
            Action::NextJoint => self.select(true),
            Action::PreviousJoint => self.select(false),
            Action::ToggleTextures => self.plain = !self.plain,
            Action::Screenshot => {
                self.screenshots += 1;
                let path = PathBuf::from(format!("marrow-screenshot-{:03}.png", self.screenshots));
                self.screenshot(&path)?;
                println!("{}", path.display());
            }
            Action::ToggleKeys => self.show_keys = !self.show_keys,
            Action::TogglePanel => self.panel.shown = !self.panel.shown,
        }
        Ok(())
    }
}

impl Drop for Viewer {
    /// The GPU must be done with every frame before the models' buffers go. The order of the
    /// rest does not matter: each GPU object holds the context, which so goes last.
    fn drop(&mut self) {
        let _ = self
            .context()
            .wait_idle("waiting before closing the viewer");
    }
}

/// Plays `clock` in `mode` from where it is: the clip time is read under the old mode, so the
/// pose does not jump.
fn set_loop(clock: &mut CrossFadeClock, mode: LoopMode) {
    let at = clock.clock.clip_time();
    clock.clock.mode = mode;
    clock.clock.seek(at);
}

/// `model`'s name for `clip`: its own, or its index; none is the rest pose.
pub(super) fn clip_name(model: &Model, clip: Option<usize>) -> String {
    match clip {
        Some(c) => model.clips[c]
            .name()
            .map_or(format!("clip {c}"), str::to_string),
        None => "rest pose".into(),
    }
}

fn extent(size: PhysicalSize<u32>) -> vk::Extent2D {
    vk::Extent2D {
        width: size.width,
        height: size.height,
    }
}

/// Glyph pixel size for the key list: 1 on small windows, 2 from 1000 pixels wide.
fn key_scale(extent: vk::Extent2D) -> f32 {
    if extent.width >= 1000 {
        2.0
    } else {
        1.0
    }
}

/// Each node of `model` whose mesh has morph targets, in marrow's node order: its index, its
/// name (`nodes[i]`, the file's index, where it has none), its mesh and its weights in `pose`.
pub(super) fn morphing_nodes<'a>(
    model: &'a Model,
    pose: &'a Pose,
) -> impl Iterator<Item = (usize, String, &'a Mesh, &'a [f32])> + 'a {
    model.nodes.iter().enumerate().filter_map(|(i, node)| {
        let mesh = &model.meshes[node.mesh? as usize];
        let weights = pose.weights(i);
        let name = || {
            node.name
                .clone()
                .unwrap_or_else(|| format!("nodes[{}]", node.source))
        };
        (!weights.is_empty()).then(|| (i, name(), mesh, weights))
    })
}

/// Each node with morph targets, by name, with its current weights as `name=0.42` (or the
/// target's index where the file names none), in marrow's node order.
fn morph_weights(model: &Model, pose: &Pose) -> Vec<(String, Vec<String>)> {
    morphing_nodes(model, pose)
        .map(|(_, node, mesh, weights)| {
            let named = weights
                .iter()
                .enumerate()
                .map(|(t, w)| match mesh.target_names.get(t) {
                    Some(name) => format!("{name}={w:.2}"),
                    None => format!("{t}={w:.2}"),
                })
                .collect();
            (node, named)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morph_weights_name_nodes_and_targets() {
        let model = crate::import::load(Path::new("tests/assets/MorphSparse.gltf")).unwrap();
        let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
        pose.evaluate(&model.skeleton, &model.skins, &model.clips, Some(0), 0.875);
        let listed = morph_weights(&model, &pose);
        let (node, weights) = &listed[2];
        assert_eq!(node, "petal_cubic");
        assert_eq!(weights, &["lift=0.61", "twist=0.16", "bulge=0.05"]);
        assert_eq!(listed[1].1, ["lift=1.00", "twist=0.50", "bulge=0.00"]);
        assert_eq!(listed.len(), 4);
    }
}
