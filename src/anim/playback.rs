//! A playback clock above sampling: maps elapsed time, speed and loop mode to a clip time.

/// What a [`Playback`] clock does at the ends of its clip.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LoopMode {
    /// Play to the end and hold the last pose.
    Once,
    /// Jump back to the start at the end (the default).
    #[default]
    Loop,
    /// Play forwards, then backwards, and again.
    PingPong,
}

impl LoopMode {
    /// The next mode in the cycle `Loop` → `Once` → `PingPong` → `Loop`.
    pub fn next(self) -> Self {
        match self {
            LoopMode::Loop => LoopMode::Once,
            LoopMode::Once => LoopMode::PingPong,
            LoopMode::PingPong => LoopMode::Loop,
        }
    }
}

/// Playback state of one instance, in seconds. `position` stays inside one period of the loop
/// mode, so precision does not decay over long sessions. Every method is O(1) and allocates
/// nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Playback {
    duration: f32,
    position: f32,
    /// Clip seconds per wall second: 1 plays in real time (the default), 0 pauses, a negative
    /// speed plays backwards.
    pub speed: f32,
    /// What happens at the ends. Set directly, it applies from the next [`Playback::seek`] or
    /// [`Playback::advance`]; until then a `PingPong` position past the end makes
    /// [`Playback::clip_time`] exceed the duration. To switch without a jump, read
    /// `clip_time()` under the old mode, then set the mode and seek to that time.
    pub mode: LoopMode,
}

impl Playback {
    /// A clock at time 0, speed 1, for a clip of `duration` seconds (normally
    /// [`Clip::duration`](super::Clip::duration)); a negative or NaN duration counts as 0, and
    /// then the clip time stays 0.
    pub fn new(duration: f32, mode: LoopMode) -> Self {
        Self {
            duration: duration.max(0.0),
            position: 0.0,
            speed: 1.0,
            mode,
        }
    }

    /// The clip's length in seconds, as given to [`Playback::new`] (0 at least).
    pub fn duration(&self) -> f32 {
        self.duration
    }

    fn period(&self) -> f32 {
        match self.mode {
            LoopMode::Once | LoopMode::Loop => self.duration,
            LoopMode::PingPong => 2.0 * self.duration,
        }
    }

    /// Sets the elapsed playback time in seconds, clamped to `[0, duration]` (`Once`) or wrapped
    /// into one period (`Loop`: the duration, `PingPong`: twice it, back and forth). A
    /// non-finite time counts as 0.
    pub fn seek(&mut self, seconds: f32) {
        let seconds = if seconds.is_finite() { seconds } else { 0.0 };
        self.position = match self.mode {
            _ if self.duration == 0.0 => 0.0,
            LoopMode::Once => seconds.clamp(0.0, self.duration),
            // Within the period already (every frame but the one that wraps), the remainder
            // is the time itself: no division.
            LoopMode::Loop | LoopMode::PingPong if (0.0..self.period()).contains(&seconds) => {
                seconds
            }
            LoopMode::Loop | LoopMode::PingPong => seconds.rem_euclid(self.period()),
        };
    }

    /// Moves the clock by `dt` wall seconds at the current speed (negative plays backwards),
    /// then wraps or clamps as [`Playback::seek`] does.
    pub fn advance(&mut self, dt: f32) {
        self.seek(self.position + dt * self.speed);
    }

    /// The time in seconds to sample the clip at, in `[0, duration]` (see [`Playback::mode`] for
    /// the one exception): `PingPong` reflects the second half of its period.
    pub fn clip_time(&self) -> f32 {
        match self.mode {
            LoopMode::PingPong if self.position > self.duration => {
                2.0 * self.duration - self.position
            }
            _ => self.position,
        }
    }

    /// True once a `Once` clock has reached the end (at once for an empty clip); never for the
    /// other modes.
    pub fn finished(&self) -> bool {
        self.mode == LoopMode::Once && self.position >= self.duration
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loop_wraps() {
        let mut p = Playback::new(2.0, LoopMode::Loop);
        p.advance(2.5);
        assert_eq!(p.clip_time(), 0.5);
        p.advance(-1.0);
        assert_eq!(p.clip_time(), 1.5);
    }

    #[test]
    fn once_holds_the_end() {
        let mut p = Playback::new(2.0, LoopMode::Once);
        p.advance(5.0);
        assert_eq!(p.clip_time(), 2.0);
        assert!(p.finished());
        p.advance(-9.0);
        assert_eq!(p.clip_time(), 0.0);
    }

    #[test]
    fn ping_pong_reflects() {
        let mut p = Playback::new(2.0, LoopMode::PingPong);
        p.speed = 2.0;
        p.advance(1.25);
        assert_eq!(p.clip_time(), 1.5);
        p.advance(1.0);
        assert_eq!(p.clip_time(), 0.5);
    }

    #[test]
    fn empty_clip_stays_at_zero() {
        let mut p = Playback::new(0.0, LoopMode::Loop);
        p.advance(3.0);
        assert_eq!(p.clip_time(), 0.0);
    }
}
