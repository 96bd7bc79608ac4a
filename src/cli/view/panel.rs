//! The viewer's panel: an egui side panel laid out each frame from what the viewer shows, its
//! input from the window's events (through egui-winit), and the [`Request`]s its widgets make,
//! which the viewer applies. Draws nothing itself: its tessellated output goes to
//! [`crate::render::PanelRenderer`].

use super::input::{route, Action, Routing};
use super::viewer::{clip_name, morphing_nodes};
use crate::anim::{CrossFadeClock, LoopMode, WeightOverride, NO_PARENT};
use crate::cli::Placement;
use crate::render::PanelDraw;
use crate::render::Stage;
use egui::epaint::ClippedShape;
use egui::TexturesDelta;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use winit::event::WindowEvent;
use winit::window::Window;

/// What the panel is laid out from: the viewer's state this frame.
pub struct View<'a> {
    pub stage: &'a Stage,
    pub clocks: &'a [CrossFadeClock],
    pub playing: bool,
    /// The Vulkan device's name.
    pub device: &'a str,
    pub history: &'a FrameHistory,
    /// Each model's placement, by actor.
    pub placements: &'a [Placement],
    /// The joint of the first model's first skin that is selected, by index in the skin.
    pub selected: Option<usize>,
    /// What the overlays show: skeleton, bind pose, weights, textures off, key list.
    pub shown: Shown,
    /// The last model that failed to load, as its one-line error.
    pub load_error: Option<&'a str>,
}

/// The views the keys (and the bind-pose box) turn on and off.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Shown {
    pub skeleton: bool,
    pub bind_pose: bool,
    pub weights: bool,
    pub plain: bool,
    pub keys: bool,
}

/// What a widget of the panel asks the viewer to do.
#[derive(Clone, Debug, PartialEq)]
pub enum Request {
    /// What a key does.
    Key(Action),
    /// Model `actor` plays `clip`, cross-fading from the one it played.
    SwitchClip {
        actor: usize,
        clip: usize,
    },
    Speed {
        actor: usize,
        speed: f32,
    },
    Loop {
        actor: usize,
        mode: LoopMode,
    },
    FadeSeconds {
        actor: usize,
        seconds: f32,
    },
    /// Every model to this clip time.
    Seek(f32),
    /// A morph-target weight of the first model set by hand.
    Weight(WeightOverride),
    /// The first model's weights back to what its clip gives.
    ClearWeights,
    /// Select this joint of the first model's first skin and show its weights.
    SelectJoint(usize),
    BindPose(bool),
    /// Load the model at this path and add it.
    Add(PathBuf),
    /// Take model `actor` off the stage.
    Remove(usize),
    Place {
        actor: usize,
        placement: Placement,
    },
}

/// One drawn frame's times, in milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameTimes {
    /// From this frame's start to the next's.
    pub frame: f32,
    /// CPU stages, summed over models (and over threads for sampling, hierarchy and palette).
    pub sample: f32,
    pub hierarchy: f32,
    pub palette: f32,
    pub upload: f32,
    /// Recording the frame's commands.
    pub record: f32,
    /// GPU: compute skinning and the pass (the scene's draws and the panel's), from the
    /// timestamps of the last frame drawn in the same slot; none where the queue cannot time.
    pub gpu: Option<[f32; 2]>,
}

/// The frames of the last [`FrameHistory::SECONDS`] seconds, oldest first.
#[derive(Default)]
pub struct FrameHistory {
    frames: VecDeque<(Instant, FrameTimes)>,
}

impl FrameHistory {
    /// How far back the history goes.
    pub const SECONDS: f32 = 5.0;

    /// Adds a frame that ended `at`, forgetting those too old.
    pub fn push(&mut self, at: Instant, times: FrameTimes) {
        self.frames.push_back((at, times));
        while let Some(&(first, _)) = self.frames.front() {
            if (at - first).as_secs_f32() <= Self::SECONDS {
                break;
            }
            self.frames.pop_front();
        }
    }

    /// Each frame with its age in seconds, counted from the newest.
    fn ages(&self) -> impl Iterator<Item = (f32, &FrameTimes)> {
        let newest = self.frames.back().map(|&(at, _)| at);
        self.frames.iter().map(move |(at, t)| {
            let age = newest.map_or(0.0, |n| (n - *at).as_secs_f32());
            (age, t)
        })
    }

    /// The longest frame, in milliseconds.
    fn peak(&self) -> f32 {
        self.frames.iter().map(|(_, t)| t.frame).fold(0.0, f32::max)
    }

    /// The mean of `value` over the frames of the last `over`, skipping frames without one.
    fn mean(&self, over: Duration, value: impl Fn(&FrameTimes) -> Option<f32>) -> Option<f32> {
        let (sum, n) = self
            .ages()
            .filter(|(age, _)| *age <= over.as_secs_f32())
            .filter_map(|(_, t)| value(t))
            .fold((0.0, 0), |(s, n), v| (s + v, n + 1));
        (n > 0).then(|| sum / n as f32)
    }
}

/// One frame of the panel as laid out, for [`Panel::tessellate`].
pub struct PanelFrame {
    /// egui's shapes, in paint order.
    pub shapes: Vec<ClippedShape>,
    pub textures: TexturesDelta,
    pub pixels_per_point: f32,
    /// How soon egui wants to be laid out again with no new input (an animation, a blinking
    /// cursor, a layout it must redo); none when it waits for input.
    pub repaint_after: Option<Duration>,
    /// The docked panel's rectangle, in points, and its background (linear RGBA), which egui
    /// leaves to the renderer: the panel's frame is laid out without a fill.
    pub dock: egui::Rect,
    pub fill: [f32; 4],
}

/// The panel's egui context, its window input and whether it is shown.
pub struct Panel {
    egui: egui::Context,
    input: egui_winit::State,
    /// F1: the panel is laid out, drawn and given input only while shown.
    pub shown: bool,
    /// Where the panel's widget positions are written, for scripts and tests.
    layout_report: Option<PathBuf>,
    last_report: String,
    /// What is typed in the Models section's path field.
    path: String,
    /// egui's clock starts here.
    started: Instant,
    /// The dock's shapes as last tessellated for its image, to find what changed.
    drawn: Vec<ClippedShape>,
}

impl Panel {
    /// A panel for `window`, shown or not.
    pub fn new(window: &Window, shown: bool, layout_report: Option<PathBuf>) -> Self {
        let egui = egui::Context::default();
        let input = egui_winit::State::new(
            egui.clone(),
            egui::ViewportId::ROOT,
            window,
            Some(window.scale_factor() as f32),
            None,
            None,
        );
        Self {
            egui,
            input,
            shown,
            layout_report,
            last_report: String::new(),
            path: String::new(),
            started: Instant::now(),
            drawn: Vec::new(),
        }
    }

    /// Who hears `event`: the viewer alone while the panel is hidden, else as [`route`] says.
    pub fn route(&self, event: &WindowEvent) -> Routing {
        if !self.shown {
            return Routing {
                panel: false,
                viewer: true,
            };
        }
        route(
            event,
            self.egui.egui_wants_pointer_input(),
            self.egui.text_edit_focused(),
        )
    }

    /// Gives `event` to the panel's widgets.
    pub fn hear(&mut self, window: &Window, event: &WindowEvent) {
        let _ = self.input.on_window_event(window, event);
    }

    /// Lays the panel out from `view` over a window of `size` pixels, adding what its widgets
    /// ask for to `requests`, and returns what to draw.
    pub fn run(
        &mut self,
        window: &Window,
        size: (u32, u32),
        view: &View,
        requests: &mut Vec<Request>,
    ) -> PanelFrame {
        // egui-winit's `take_egui_input` would ask the window its size, which panics once the
        // window is destroyed (before the viewer hears so); the target knows it already.
        let native = window.scale_factor() as f32;
        let points = egui::vec2(size.0 as f32, size.1 as f32) / (native * self.egui.zoom_factor());
        let raw = self.input.egui_input_mut();
        raw.time = Some(self.started.elapsed().as_secs_f64());
        raw.screen_rect = (points.x > 0.0 && points.y > 0.0)
            .then(|| egui::Rect::from_min_size(egui::Pos2::ZERO, points));
        raw.viewports
            .entry(egui::ViewportId::ROOT)
            .or_default()
            .native_pixels_per_point = Some(native);
        let input = raw.take();
        let mut places = Vec::new();
        let (mut fill, mut dock) = (egui::Color32::TRANSPARENT, egui::Rect::NOTHING);
        let output = self.egui.run_ui(input, |ui| {
            fill = ui.style().visuals.panel_fill;
            let frame = egui::Frame::side_top_panel(ui.style()).fill(egui::Color32::TRANSPARENT);
            // Docked at a width that leaves most of a small window to the scene.
            let width = (0.4 * points.x).clamp(120.0, 320.0);
            let panel = egui::Panel::right("marrow panel")
                .frame(frame)
                .resizable(false)
                .exact_size(width)
                .show(ui, |ui| {
                    // Scrolled both ways, so that wide rows (deep joints, long names) never
                    // widen the panel past the window, where the pointer could not find it.
                    egui::ScrollArea::both()
                        .auto_shrink([false, false])
                        .show(ui, |ui| {
                            ui.spacing_mut().slider_width = (width - 170.0).max(50.0);
                            sections(ui, view, &mut self.path, requests, &mut places);
                        });
                });
            dock = panel.response.rect;
            places.push(("panel".to_string(), dock));
        });
        self.input
            .handle_platform_output(window, output.platform_output);
        let pixels_per_point = output.pixels_per_point;
        self.report(&places, pixels_per_point);
        let repaint_after = output
            .viewport_output
            .get(&egui::ViewportId::ROOT)
            .map(|v| v.repaint_delay)
            .filter(|&d| d != Duration::MAX);
        PanelFrame {
            shapes: output.shapes,
            textures: output.textures_delta,
            pixels_per_point,
            repaint_after,
            dock,
            fill: egui::Rgba::from(fill).to_array(),
        }
    }

    /// Tessellates `frame` for the renderer: the shapes of the dock (those that come before any
    /// reaching beyond it) that reach into what changed since the dock was last tessellated,
    /// clipped to that, or all of them where the dock is drawn `whole`; and everything after
    /// them. Without `dockable` (the window cannot take the dock's copy) all of it is drawn
    /// over the frame.
    pub fn tessellate(&mut self, frame: &mut PanelFrame, whole: bool, dockable: bool) -> PanelDraw {
        let ppp = frame.pixels_per_point;
        let mut shapes = std::mem::take(&mut frame.shapes);
        // What a shape may touch, its anti-aliased edge included.
        let reach = |s: &ClippedShape| {
            s.shape
                .visual_bounding_rect()
                .expand(1.0 / ppp)
                .intersect(s.clip_rect)
        };
        let dock = frame.dock;
        let in_dock = match dockable {
            true => shapes
                .iter()
                .take_while(|s| {
                    let r = reach(s);
                    !r.is_positive() || dock.expand(1.0 / ppp).contains_rect(r)
                })
                .count(),
            false => 0,
        };
        let beyond = shapes.split_off(in_dock);
        let mut changed = egui::Rect::NOTHING;
        if whole {
            changed = dock;
        } else {
            for i in 0..shapes.len().max(self.drawn.len()) {
                let (now, before) = (shapes.get(i), self.drawn.get(i));
                if now != before {
                    for s in now.into_iter().chain(before) {
                        changed = changed.union(reach(s));
                    }
                }
            }
        }
        // On whole pixels, so that what is cleared is what is redrawn.
        let changed = changed.intersect(dock);
        let dirty = changed.is_positive().then(|| {
            egui::Rect::from_min_max(
                ((changed.min.to_vec2() * ppp).floor() / ppp).to_pos2(),
                ((changed.max.to_vec2() * ppp).ceil() / ppp).to_pos2(),
            )
        });
        let docked = match dirty {
            Some(d) if dockable => {
                // A quarter pixel in from the first edge and three quarters past the last, so that the
                // renderer's scissor, truncated to whole pixels, is the dirty rectangle.
                let clip = egui::Rect::from_min_max(
                    d.min + egui::Vec2::splat(0.25 / ppp),
                    d.max + egui::Vec2::splat(0.75 / ppp),
                );
                let touched = shapes
                    .iter()
                    .filter(|s| reach(s).intersects(d))
                    .map(|s| ClippedShape {
                        clip_rect: s.clip_rect.intersect(clip),
                        shape: s.shape.clone(),
                    })
                    .collect();
                self.egui.tessellate(touched, ppp)
            }
            _ => Vec::new(),
        };
        self.drawn = shapes;
        PanelDraw {
            dock,
            dirty: dirty.filter(|_| dockable),
            docked,
            beyond: self.egui.tessellate(beyond, ppp),
            pixels_per_point: ppp,
            fill: frame.fill,
        }
    }

    /// Writes `places` (named widget rectangles, in window pixels) to the layout report when
    /// they moved, as JSON: `{"name": [left, top, right, bottom], ...}`.
    fn report(&mut self, places: &[(String, egui::Rect)], pixels_per_point: f32) {
        let Some(path) = &self.layout_report else {
            return;
        };
        let entries: serde_json::Map<String, serde_json::Value> = places
            .iter()
            .map(|(name, r)| {
                let r = [r.min.x, r.min.y, r.max.x, r.max.y].map(|v| v * pixels_per_point);
                (name.clone(), serde_json::json!(r))
            })
            .collect();
        let text = serde_json::Value::Object(entries).to_string();
        if text != self.last_report {
            // Written whole, then renamed, so a reader never sees half of it.
            let partial = path.with_extension("partial");
            if std::fs::write(&partial, &text).is_ok() && std::fs::rename(&partial, path).is_ok() {
                self.last_report = text;
            }
        }
    }
}

/// The panel's sections, top to bottom.
fn sections(
    ui: &mut egui::Ui,
    view: &View,
    path: &mut String,
    requests: &mut Vec<Request>,
    places: &mut Vec<(String, egui::Rect)>,
) {
    egui::CollapsingHeader::new("View")
        .default_open(true)
        .show(ui, |ui| shown(ui, view, requests, places));
    egui::CollapsingHeader::new("Models")
        .default_open(true)
        .show(ui, |ui| models(ui, view, path, requests));
    egui::CollapsingHeader::new("Clips")
        .default_open(true)
        .show(ui, |ui| clips(ui, view, requests, places));
    egui::CollapsingHeader::new("Timeline")
        .default_open(true)
        .show(ui, |ui| timeline(ui, view, requests, places));
    egui::CollapsingHeader::new("Skeleton")
        .default_open(true)
        .show(ui, |ui| skeleton(ui, view, requests, places));
    egui::CollapsingHeader::new("Morph weights")
        .default_open(true)
        .show(ui, |ui| morph_weights(ui, view, requests));
    egui::CollapsingHeader::new("Frame")
        .default_open(true)
        .show(ui, |ui| frame(ui, view));
}

/// Each model's clips (a click switches, cross-fading) and its clock's speed, loop mode and
/// cross-fade time.
fn clips(
    ui: &mut egui::Ui,
    view: &View,
    requests: &mut Vec<Request>,
    places: &mut Vec<(String, egui::Rect)>,
) {
    for (actor, (a, clock)) in view.stage.actors.iter().zip(view.clocks).enumerate() {
        ui.push_id(actor, |ui| {
            ui.strong(&a.model.name);
            if a.model.clips.is_empty() {
                ui.label("no clips: the rest pose");
            }
            for (c, clip) in a.model.clips.iter().enumerate() {
                let channels = clip.channel_count();
                let text = format!(
                    "{}   {:.2} s   {channels} channels",
                    clip_name(&a.model, Some(c)),
                    clip.duration()
                );
                let row = ui.selectable_label(clock.clip() == Some(c), text);
                if row.clicked() {
                    requests.push(Request::SwitchClip { actor, clip: c });
                }
                places.push((format!("clip {actor} {c}"), row.rect));
            }
            let mut speed = clock.clock.speed;
            let slider = egui::Slider::new(&mut speed, 0.1..=4.0)
                .logarithmic(true)
                .text("speed");
            if ui.add(slider).changed() {
                requests.push(Request::Speed { actor, speed });
            }
            let mut mode = clock.clock.mode;
            ui.horizontal(|ui| {
                ui.radio_value(&mut mode, LoopMode::Loop, "loop");
                ui.radio_value(&mut mode, LoopMode::Once, "once");
                ui.radio_value(&mut mode, LoopMode::PingPong, "ping-pong");
            });
            if mode != clock.clock.mode {
                requests.push(Request::Loop { actor, mode });
            }
            let mut seconds = clock.fade_seconds;
            let slider = egui::Slider::new(&mut seconds, 0.0..=2.0).text("cross-fade s");
            if ui.add_enabled(!a.baked(), slider).changed() {
                requests.push(Request::FadeSeconds { actor, seconds });
            }
            if a.baked() {
                ui.label("baked: clips switch without a cross-fade");
            }
        });
        ui.separator();
    }
}

/// The width from the cursor to the visible right edge of the panel, whatever the width of the
/// rows scrolled sideways.
fn visible_width(ui: &egui::Ui) -> f32 {
    (ui.clip_rect().right() - ui.cursor().left() - 4.0).max(40.0)
}

/// The key times of `clip`, every channel's, sorted and without repeats.
fn key_times(clip: &crate::anim::Clip) -> Vec<f32> {
    let mut times: Vec<f32> = clip
        .timelines()
        .iter()
        .flat_map(|t| t.times().iter().copied())
        .collect();
    times.sort_by(f32::total_cmp);
    times.dedup();
    times
}

/// The first model's clip as a scrubber (a tick at every key time; a press or drag seeks every
/// model to the time under the pointer), with play/pause, step and restart.
fn timeline(
    ui: &mut egui::Ui,
    view: &View,
    requests: &mut Vec<Request>,
    places: &mut Vec<(String, egui::Rect)>,
) {
    let (Some(actor), Some(clock)) = (view.stage.actors.first(), view.clocks.first()) else {
        return;
    };
    let duration = clock.clock.duration();
    let now = clock.clock.clip_time();
    ui.label(format!(
        "{}: {:.3} / {:.3} s",
        clip_name(&actor.model, clock.clip()),
        now,
        duration
    ));
    let size = egui::vec2(visible_width(ui), 28.0);
    let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
    places.push(("scrubber".into(), rect));
    let painter = ui.painter_at(rect);
    let visuals = ui.visuals();
    painter.rect_filled(rect, 2.0, visuals.extreme_bg_color);
    let x_of = |t: f32| match duration > 0.0 {
        true => rect.left() + rect.width() * (t / duration),
        false => rect.left(),
    };
    if let Some(clip) = clock.clip().map(|c| &actor.model.clips[c]) {
        let tick = egui::Stroke::new(1.0, visuals.weak_text_color());
        for t in key_times(clip) {
            let x = x_of(t);
            painter.line_segment(
                [
                    egui::pos2(x, rect.bottom() - 8.0),
                    egui::pos2(x, rect.bottom()),
                ],
                tick,
            );
        }
    }
    let x = x_of(now);
    painter.line_segment(
        [egui::pos2(x, rect.top()), egui::pos2(x, rect.bottom())],
        egui::Stroke::new(2.0, visuals.selection.bg_fill),
    );
    if response.is_pointer_button_down_on() && duration > 0.0 {
        if let Some(pointer) = response.interact_pointer_pos() {
            let t = ((pointer.x - rect.left()) / rect.width()).clamp(0.0, 1.0) * duration;
            requests.push(Request::Seek(t));
        }
    }
    ui.horizontal(|ui| {
        if ui.button("restart").clicked() {
            requests.push(Request::Key(Action::Restart));
        }
        if ui
            .add_enabled(!view.playing, egui::Button::new("< step"))
            .clicked()
        {
            requests.push(Request::Key(Action::StepBack));
        }
        let play = ui.button(if view.playing { "pause" } else { "play" });
        if play.clicked() {
            requests.push(Request::Key(Action::PlayPause));
        }
        places.push(("play".into(), play.rect));
        if ui
            .add_enabled(!view.playing, egui::Button::new("step >"))
            .clicked()
        {
            requests.push(Request::Key(Action::StepForward));
        }
    });
}

/// A slider per morph target of the first model's morphing nodes, showing the first
/// instance's weights; moving one overrides that weight on every instance.
fn morph_weights(ui: &mut egui::Ui, view: &View, requests: &mut Vec<Request>) {
    let Some(actor) = view.stage.actors.first() else {
        return;
    };
    let model = &actor.model;
    let pose = actor.pose();
    let mut any = false;
    for (node, name, mesh, weights) in morphing_nodes(model, pose) {
        any = true;
        ui.label(name);
        for (target, &now) in weights.iter().enumerate() {
            let name = mesh
                .target_names
                .get(target)
                .cloned()
                .unwrap_or_else(|| format!("target {target}"));
            let mut weight = now;
            let slider = egui::Slider::new(&mut weight, 0.0..=1.0)
                .clamping(egui::SliderClamping::Never)
                .text(name);
            if ui.add_enabled(!actor.baked(), slider).changed() {
                requests.push(Request::Weight(WeightOverride {
                    node,
                    target,
                    weight,
                }));
            }
        }
    }
    if !any {
        ui.label("the first model has no morph targets");
    } else if actor.baked() {
        ui.label("baked: the clip's weights are in the bake and cannot be set here");
    } else if !actor.weight_overrides.is_empty()
        && ui.button("back to the clip's weights").clicked()
    {
        requests.push(Request::ClearWeights);
    }
}

/// Frame times over the last few seconds, the CPU stages and GPU passes of the last second,
/// the work drawn and the device.
fn frame(ui: &mut egui::Ui, view: &View) {
    let history = view.history;
    let second = Duration::from_secs(1);
    let frame_ms = history.mean(second, |t| Some(t.frame)).unwrap_or(0.0);
    ui.label(format!(
        "{frame_ms:.2} ms a frame ({:.0} frames/s)",
        1e3 / frame_ms.max(1e-3)
    ));
    let size = egui::vec2(visible_width(ui), 60.0);
    let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, ui.visuals().extreme_bg_color);
    let top = history.peak().max(1e3 / 30.0);
    let span = FrameHistory::SECONDS;
    let points: Vec<egui::Pos2> = history
        .ages()
        .map(|(age, t)| {
            egui::pos2(
                rect.right() - rect.width() * (age / span),
                rect.bottom() - rect.height() * (t.frame / top).min(1.0),
            )
        })
        .collect();
    painter.line(
        points,
        egui::Stroke::new(1.0, ui.visuals().selection.bg_fill),
    );
    painter.text(
        rect.left_top() + egui::vec2(2.0, 1.0),
        egui::Align2::LEFT_TOP,
        format!("{top:.0} ms"),
        egui::FontId::monospace(10.0),
        ui.visuals().weak_text_color(),
    );
    let ms = |f: fn(&FrameTimes) -> f32| history.mean(second, |t| Some(f(t))).unwrap_or(0.0);
    egui::Grid::new("stage times").show(ui, |ui| {
        for (name, value) in [
            ("CPU sample", ms(|t| t.sample)),
            ("CPU hierarchy", ms(|t| t.hierarchy)),
            ("CPU palette", ms(|t| t.palette)),
            ("CPU upload", ms(|t| t.upload)),
            ("CPU record", ms(|t| t.record)),
        ] {
            ui.label(name);
            ui.monospace(format!("{value:7.3} ms"));
            ui.end_row();
        }
        for (k, name) in ["GPU compute", "GPU pass"].iter().enumerate() {
            ui.label(*name);
            match history.mean(second, |t| t.gpu.map(|g| g[k])) {
                Some(v) => ui.monospace(format!("{v:7.3} ms")),
                None => ui.label("no timestamps"),
            };
            ui.end_row();
        }
    });
    let (vertices, draws) = view
        .stage
        .actors
        .iter()
        .map(|a| a.workload())
        .fold((0, 0), |(v, d), (a, b)| (v + a, d + b));
    ui.label(format!("{vertices} vertices skinned a frame"));
    ui.label(format!("{draws} draw calls for the meshes"));
    let (drawn, instances) = view.stage.drawn_instances();
    if instances > 1 {
        ui.label(format!(
            "{drawn} of {instances} instances drawn, {} culled (out of view)",
            instances - drawn
        ));
    }
    ui.label(format!("device: {}", view.device));
}

/// What each key turns on and off, and the camera keys, as widgets.
fn shown(
    ui: &mut egui::Ui,
    view: &View,
    requests: &mut Vec<Request>,
    places: &mut Vec<(String, egui::Rect)>,
) {
    let s = view.shown;
    let mut bind = s.bind_pose;
    let mut toggle = |ui: &mut egui::Ui, on: bool, text: &str, action: Action| {
        let mut now = on;
        let box_ = ui.checkbox(&mut now, text);
        if box_.changed() {
            requests.push(Request::Key(action));
        }
        places.push((text.to_string(), box_.rect));
    };
    ui.horizontal(|ui| {
        toggle(ui, s.skeleton, "skeleton (K)", Action::ToggleSkeleton);
        ui.checkbox(&mut bind, "bind pose");
    });
    ui.horizontal(|ui| {
        toggle(ui, s.weights, "weights (W)", Action::ToggleWeights);
        toggle(ui, s.plain, "no textures (T)", Action::ToggleTextures);
    });
    toggle(ui, s.keys, "key list (H)", Action::ToggleKeys);
    ui.horizontal_wrapped(|ui| {
        for (text, action) in [
            ("frame all (F)", Action::FrameAll),
            ("reset view (R)", Action::ResetView),
            ("screenshot (F12)", Action::Screenshot),
        ] {
            let button = ui.button(text);
            if button.clicked() {
                requests.push(Request::Key(action));
            }
            places.push((text.to_string(), button.rect));
        }
    });
    ui.small("F1 hides this panel");
    if bind != s.bind_pose {
        requests.push(Request::BindPose(bind));
    }
}

/// The models on the stage, each with its placement and a remove button, and a field to add
/// one by path (files dropped on the window are added too); a failed load shows its error.
fn models(ui: &mut egui::Ui, view: &View, path: &mut String, requests: &mut Vec<Request>) {
    let count = view.stage.actors.len();
    for (actor, (a, place)) in view.stage.actors.iter().zip(view.placements).enumerate() {
        ui.push_id(("model", actor), |ui| {
            ui.horizontal(|ui| {
                ui.strong(&a.model.name);
                if a.crowd.count > 1 {
                    ui.label(format!("×{}", a.crowd.count));
                }
                if ui
                    .add_enabled(count > 1, egui::Button::new("remove"))
                    .clicked()
                {
                    requests.push(Request::Remove(actor));
                }
            });
            let mut p = *place;
            ui.horizontal(|ui| {
                ui.label("at");
                for v in [&mut p.position.x, &mut p.position.y, &mut p.position.z] {
                    ui.add(egui::DragValue::new(v).speed(0.01).max_decimals(3));
                }
            });
            ui.horizontal(|ui| {
                ui.add(
                    egui::DragValue::new(&mut p.yaw_degrees)
                        .speed(1.0)
                        .suffix("°")
                        .prefix("yaw "),
                );
                ui.add(
                    egui::DragValue::new(&mut p.scale)
                        .speed(0.01)
                        .range(0.001..=1000.0)
                        .prefix("scale "),
                );
            });
            if p != *place {
                requests.push(Request::Place {
                    actor,
                    placement: p,
                });
            }
        });
    }
    ui.horizontal(|ui| {
        let field = ui.add(
            egui::TextEdit::singleline(path)
                .hint_text("model path")
                .desired_width(ui.available_width() - 40.0),
        );
        let entered = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        if (ui.button("add").clicked() || entered) && !path.trim().is_empty() {
            requests.push(Request::Add(PathBuf::from(path.trim())));
        }
    });
    if let Some(error) = view.load_error {
        ui.colored_label(ui.visuals().error_fg_color, error);
    }
}

/// The first model's first skin as a tree: a click selects a joint for the weight view (and
/// highlights it in the skeleton overlay), hovering shows where it is in the world.
fn skeleton(
    ui: &mut egui::Ui,
    view: &View,
    requests: &mut Vec<Request>,
    places: &mut Vec<(String, egui::Rect)>,
) {
    let Some(actor) = view.stage.actors.first() else {
        return;
    };
    let model = &actor.model;
    let Some(skin) = model.skins.first() else {
        ui.label("the first model has no skin");
        return;
    };
    // Each joint's nearest ancestor in the skin: the tree's parent.
    let in_skin = |node: u32| skin.joints.iter().position(|&n| n == node);
    let parent_joint = |j: usize| {
        let mut up = model.skeleton.parents[skin.joints[j] as usize];
        while up != NO_PARENT {
            if let Some(p) = in_skin(up) {
                return Some(p);
            }
            up = model.skeleton.parents[up as usize];
        }
        None
    };
    let parents: Vec<Option<usize>> = (0..skin.joints.len()).map(parent_joint).collect();
    let to_world = actor.model_to_world();
    let tree = Tree {
        model,
        joints: &skin.joints,
        parents: &parents,
        worlds: actor.pose().worlds(),
        to_world,
        selected: view.selected,
    };
    for root in (0..skin.joints.len()).filter(|&j| parents[j].is_none()) {
        tree.show(ui, root, requests, places);
    }
}

/// What the joint tree is drawn from.
struct Tree<'a> {
    model: &'a crate::model::Model,
    joints: &'a [u32],
    parents: &'a [Option<usize>],
    worlds: &'a [glam::Affine3A],
    to_world: glam::Mat4,
    selected: Option<usize>,
}

impl Tree<'_> {
    /// Joint `j`'s row, then its children's, indented.
    fn show(
        &self,
        ui: &mut egui::Ui,
        j: usize,
        requests: &mut Vec<Request>,
        places: &mut Vec<(String, egui::Rect)>,
    ) {
        let node = self.joints[j] as usize;
        let name = self.model.nodes[node]
            .name
            .clone()
            .unwrap_or_else(|| format!("joint {j}"));
        let at = self
            .to_world
            .transform_point3(self.worlds[node].translation.into());
        let row = ui
            .selectable_label(self.selected == Some(j), &name)
            .on_hover_text(format!(
                "{name}: world ({:.3}, {:.3}, {:.3})",
                at.x, at.y, at.z
            ));
        if row.clicked() {
            requests.push(Request::SelectJoint(j));
        }
        places.push((format!("joint {name}"), row.rect));
        let children: Vec<usize> = (0..self.joints.len())
            .filter(|&c| self.parents[c] == Some(j))
            .collect();
        if !children.is_empty() {
            ui.indent(("joint", j), |ui| {
                for c in children {
                    self.show(ui, c, requests, places);
                }
            });
        }
    }
}
