//! The viewer's input: keys, pointer drags and the wheel as [`Action`]s, with the pointer state a
//! drag needs, and which events go to the panel instead ([`route`]). Decides nothing about what
//! an action does; the viewer applies it.

use glam::Vec2;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::keyboard::{Key, ModifiersState, NamedKey};

/// What a key or pointer event asks the viewer to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// Turn the camera around its target for a drag of this many pixels.
    Orbit(Vec2),
    /// Move the camera's target for a drag of this many pixels.
    Pan(Vec2),
    /// Move closer by this many wheel lines (negative: away).
    Zoom(f32),
    /// Frame every model from the current angles.
    FrameAll,
    /// Go back to the view the viewer opened with.
    ResetView,
    PlayPause,
    /// Step a frame forwards, while paused.
    StepForward,
    /// Step a frame backwards, while paused.
    StepBack,
    /// Every clock back to the clip's start.
    Restart,
    NextClip,
    PreviousClip,
    SpeedUp,
    SlowDown,
    /// Loop, once, ping-pong, and round again.
    CycleLoop,
    ToggleSkeleton,
    ToggleWeights,
    NextJoint,
    PreviousJoint,
    ToggleTextures,
    Screenshot,
    /// Show or hide the key list.
    ToggleKeys,
    /// Show or hide the panel.
    TogglePanel,
}

/// The key list [`Action::ToggleKeys`] shows over the frame.
pub const KEYS: &str = "\
left drag     orbit          right/middle drag, shift-drag  pan
wheel         zoom           F  frame all      R  reset view
space         play/pause     left/right  step a frame (paused)
Home          restart        [ ]  previous/next clip
+ -           speed          L  loop, once, ping-pong
K             skeleton       W  bone weights   Tab/Shift-Tab  joint
T             textures       F12  screenshot   H  hide these keys
F1            panel";

/// The action a pressed `key` asks for, with `modifiers` held; letters in either case.
pub fn key_action(key: &Key, modifiers: ModifiersState) -> Option<Action> {
    Some(match key {
        Key::Named(NamedKey::Space) => Action::PlayPause,
        Key::Named(NamedKey::ArrowRight) => Action::StepForward,
        Key::Named(NamedKey::ArrowLeft) => Action::StepBack,
        Key::Named(NamedKey::Home) => Action::Restart,
        Key::Named(NamedKey::Tab) if modifiers.shift_key() => Action::PreviousJoint,
        Key::Named(NamedKey::Tab) => Action::NextJoint,
        Key::Named(NamedKey::F12) => Action::Screenshot,
        Key::Named(NamedKey::F1) => Action::TogglePanel,
        Key::Character(c) => match c.as_str() {
            "f" | "F" => Action::FrameAll,
            "k" | "K" => Action::ToggleSkeleton,
            "w" | "W" => Action::ToggleWeights,
            "h" | "H" => Action::ToggleKeys,
            "t" | "T" => Action::ToggleTextures,
            "r" | "R" => Action::ResetView,
            "l" | "L" => Action::CycleLoop,
            "+" | "=" => Action::SpeedUp,
            "-" | "_" => Action::SlowDown,
            "[" => Action::PreviousClip,
            "]" => Action::NextClip,
            _ => return None,
        },
        _ => return None,
    })
}

/// Wheel lines for a scroll: pixel deltas count 40 pixels a line.
pub fn wheel_action(delta: MouseScrollDelta) -> Action {
    Action::Zoom(match delta {
        MouseScrollDelta::LineDelta(_, y) => y,
        MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
    })
}

/// Who hears a window event while the panel is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Routing {
    pub panel: bool,
    pub viewer: bool,
}

/// Where `event` goes while the panel is shown, given whether the panel wants the pointer
/// (it is over the panel, or dragging one of its widgets) and whether one of its text fields
/// has the keyboard. Keys go to the viewer unless the panel is being typed into; a press or
/// the wheel goes to the viewer only away from the panel, so a drag that starts on the panel
/// never orbits; moves and releases go to both, so a drag begun over the scene ends wherever
/// the pointer is let go.
pub fn route(event: &WindowEvent, panel_wants_pointer: bool, typing: bool) -> Routing {
    let (panel, viewer) = match event {
        WindowEvent::KeyboardInput { .. } | WindowEvent::Ime(_) => (typing, !typing),
        WindowEvent::MouseInput {
            state: ElementState::Pressed,
            ..
        } => (true, !panel_wants_pointer),
        WindowEvent::MouseWheel { .. } => (panel_wants_pointer, !panel_wants_pointer),
        _ => (true, true),
    };
    Routing { panel, viewer }
}

/// The pointer and modifier state that turns window events into actions.
#[derive(Default)]
pub struct Input {
    position: Vec2,
    orbiting: bool,
    panning: bool,
    modifiers: ModifiersState,
}

impl Input {
    /// The action `event` asks for, if any; pointer and modifier events update the state.
    pub fn event(&mut self, event: &WindowEvent) -> Option<Action> {
        match event {
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                key_action(&event.logical_key, self.modifiers)
            }
            WindowEvent::ModifiersChanged(m) => {
                self.modifiers = m.state();
                None
            }
            WindowEvent::CursorMoved { position, .. } => {
                self.moved(Vec2::new(position.x as f32, position.y as f32))
            }
            WindowEvent::MouseInput { state, button, .. } => {
                self.button(*button, *state == ElementState::Pressed);
                None
            }
            WindowEvent::MouseWheel { delta, .. } => Some(wheel_action(*delta)),
            _ => None,
        }
    }

    /// A button went down or up: the left one orbits, the right and middle ones pan.
    fn button(&mut self, button: MouseButton, down: bool) {
        match button {
            MouseButton::Left => self.orbiting = down,
            MouseButton::Right | MouseButton::Middle => self.panning = down,
            _ => {}
        }
    }

    /// The pointer moved to `to`: a drag orbits, or pans with the pan buttons or with shift.
    fn moved(&mut self, to: Vec2) -> Option<Action> {
        let delta = to - self.position;
        self.position = to;
        if self.panning || (self.orbiting && self.modifiers.shift_key()) {
            Some(Action::Pan(delta))
        } else if self.orbiting {
            Some(Action::Orbit(delta))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use winit::dpi::PhysicalPosition;

    fn key(name: &str) -> Option<Action> {
        key_action(&Key::Character(name.into()), ModifiersState::empty())
    }

    fn named(key: NamedKey, modifiers: ModifiersState) -> Option<Action> {
        key_action(&Key::Named(key), modifiers)
    }

    /// Every key of the README's "Viewer keys" paragraph, in its order.
    #[test]
    fn the_readme_keys() {
        let none = ModifiersState::empty();
        for (letter, action) in [
            ("f", Action::FrameAll),
            ("r", Action::ResetView),
            ("l", Action::CycleLoop),
            ("k", Action::ToggleSkeleton),
            ("w", Action::ToggleWeights),
            ("t", Action::ToggleTextures),
            ("h", Action::ToggleKeys),
        ] {
            assert_eq!(key(letter), Some(action), "{letter}");
            assert_eq!(key(&letter.to_uppercase()), Some(action), "{letter}");
        }
        assert_eq!(named(NamedKey::Space, none), Some(Action::PlayPause));
        assert_eq!(named(NamedKey::ArrowLeft, none), Some(Action::StepBack));
        assert_eq!(named(NamedKey::ArrowRight, none), Some(Action::StepForward));
        assert_eq!(named(NamedKey::Home, none), Some(Action::Restart));
        assert_eq!(key("["), Some(Action::PreviousClip));
        assert_eq!(key("]"), Some(Action::NextClip));
        // With or without shift on a US layout.
        assert_eq!(key("+"), Some(Action::SpeedUp));
        assert_eq!(key("="), Some(Action::SpeedUp));
        assert_eq!(key("-"), Some(Action::SlowDown));
        assert_eq!(key("_"), Some(Action::SlowDown));
        assert_eq!(named(NamedKey::Tab, none), Some(Action::NextJoint));
        assert_eq!(
            named(NamedKey::Tab, ModifiersState::SHIFT),
            Some(Action::PreviousJoint)
        );
        assert_eq!(named(NamedKey::F12, none), Some(Action::Screenshot));
        assert_eq!(named(NamedKey::F1, none), Some(Action::TogglePanel));
    }

    #[test]
    fn other_keys_do_nothing() {
        assert_eq!(key("x"), None);
        assert_eq!(key("1"), None);
        assert_eq!(named(NamedKey::Escape, ModifiersState::empty()), None);
        assert_eq!(named(NamedKey::F11, ModifiersState::empty()), None);
        // Shift changes only Tab.
        assert_eq!(
            named(NamedKey::Space, ModifiersState::SHIFT),
            Some(Action::PlayPause)
        );
        assert_eq!(
            key_action(&Key::Character("f".into()), ModifiersState::SHIFT),
            Some(Action::FrameAll)
        );
    }

    #[test]
    fn drags_orbit_and_pan() {
        let mut input = Input::default();
        assert_eq!(input.moved(Vec2::new(10.0, 10.0)), None);
        // Left drag orbits.
        input.button(MouseButton::Left, true);
        assert_eq!(
            input.moved(Vec2::new(13.0, 8.0)),
            Some(Action::Orbit(Vec2::new(3.0, -2.0)))
        );
        // Shift-drag pans.
        input.modifiers = ModifiersState::SHIFT;
        assert_eq!(
            input.moved(Vec2::new(14.0, 8.0)),
            Some(Action::Pan(Vec2::new(1.0, 0.0)))
        );
        input.modifiers = ModifiersState::empty();
        input.button(MouseButton::Left, false);
        assert_eq!(input.moved(Vec2::new(20.0, 20.0)), None);
        // Right and middle drags pan.
        for button in [MouseButton::Right, MouseButton::Middle] {
            input.button(button, true);
            assert_eq!(
                input.moved(Vec2::new(22.0, 25.0)),
                Some(Action::Pan(Vec2::new(2.0, 5.0)))
            );
            input.button(button, false);
            assert_eq!(input.moved(Vec2::new(20.0, 20.0)), None);
        }
        // Other buttons do not drag.
        input.button(MouseButton::Back, true);
        assert_eq!(input.moved(Vec2::new(21.0, 20.0)), None);
    }

    #[test]
    fn the_panel_takes_what_is_aimed_at_it() {
        use winit::event::DeviceId;
        let device = DeviceId::dummy();
        let press = WindowEvent::MouseInput {
            device_id: device,
            state: ElementState::Pressed,
            button: MouseButton::Left,
        };
        let release = WindowEvent::MouseInput {
            device_id: device,
            state: ElementState::Released,
            button: MouseButton::Left,
        };
        let wheel = WindowEvent::MouseWheel {
            device_id: device,
            delta: MouseScrollDelta::LineDelta(0.0, 1.0),
            phase: winit::event::TouchPhase::Moved,
        };
        let moved = WindowEvent::CursorMoved {
            device_id: device,
            position: PhysicalPosition::new(1.0, 2.0),
        };
        let both = Routing {
            panel: true,
            viewer: true,
        };
        let panel = Routing {
            panel: true,
            viewer: false,
        };
        let viewer = Routing {
            panel: false,
            viewer: true,
        };
        // Over the panel: presses and the wheel are its alone.
        assert_eq!(route(&press, true, false), panel);
        assert_eq!(route(&wheel, true, false), panel);
        // Over the scene: the viewer orbits and zooms; the panel still hears the press (it
        // drops its focus).
        assert_eq!(route(&press, false, false), both);
        assert_eq!(route(&wheel, false, false), viewer);
        // Moves and releases reach both, wherever the pointer is.
        for wants in [true, false] {
            assert_eq!(route(&release, wants, false), both);
            assert_eq!(route(&moved, wants, false), both);
        }
        assert_eq!(
            route(
                &WindowEvent::ModifiersChanged(Default::default()),
                true,
                true
            ),
            both
        );
        let ime = WindowEvent::Ime(winit::event::Ime::Enabled);
        assert_eq!(route(&ime, false, true), panel);
        assert_eq!(route(&ime, true, false), viewer);
    }

    #[test]
    fn the_wheel_zooms() {
        assert_eq!(
            wheel_action(MouseScrollDelta::LineDelta(0.0, 2.0)),
            Action::Zoom(2.0)
        );
        assert_eq!(
            wheel_action(MouseScrollDelta::PixelDelta(PhysicalPosition::new(
                0.0, -80.0
            ))),
            Action::Zoom(-2.0)
        );
    }
}
