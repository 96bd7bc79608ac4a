//! The viewer's panel: an egui side panel laid out each frame from what the viewer shows, its
//! input from the window's events (through egui-winit), and the [`Request`]s its widgets make,
//! which the viewer applies. Draws nothing itself: its tessellated output goes to
//! [`crate::render::PanelRenderer`].

use super::input::{route, Action, Routing};
use crate::anim::CrossFadeClock;
use crate::render::Stage;
use egui::{ClippedPrimitive, TexturesDelta};
use std::path::PathBuf;
use winit::event::WindowEvent;
use winit::window::Window;

/// What the panel is laid out from: the viewer's state this frame.
pub struct View<'a> {
    pub stage: &'a Stage,
    pub clocks: &'a [CrossFadeClock],
    pub playing: bool,
    /// The Vulkan device's name.
    pub device: &'a str,
}

/// What a widget of the panel asks the viewer to do.
#[derive(Clone, Debug, PartialEq)]
pub enum Request {
    /// What a key does.
    Key(Action),
}

/// One frame of the panel, to be drawn over the scene.
pub struct PanelFrame {
    pub primitives: Vec<ClippedPrimitive>,
    pub textures: TexturesDelta,
    pub pixels_per_point: f32,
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
    /// egui's clock starts here.
    started: std::time::Instant,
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
            started: std::time::Instant::now(),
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
        let output = self.egui.run_ui(input, |ui| {
            let panel = egui::Panel::right("marrow panel")
                .resizable(false)
                .default_size(300.0)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| {
                        sections(ui, view, requests, &mut places);
                    });
                });
            places.push(("panel".to_string(), panel.response.rect));
        });
        self.input
            .handle_platform_output(window, output.platform_output);
        let pixels_per_point = output.pixels_per_point;
        self.report(&places, pixels_per_point);
        PanelFrame {
            primitives: self.egui.tessellate(output.shapes, pixels_per_point),
            textures: output.textures_delta,
            pixels_per_point,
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
    requests: &mut Vec<Request>,
    places: &mut Vec<(String, egui::Rect)>,
) {
    ui.heading("marrow");
    ui.label(view.device);
    let play = if view.playing { "Pause" } else { "Play" };
    let button = ui.button(play);
    if button.clicked() {
        requests.push(Request::Key(Action::PlayPause));
    }
    places.push(("play".into(), button.rect));
    let _ = (view.stage, view.clocks);
}
