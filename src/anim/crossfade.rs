//! A cross-fading playback clock: the clip a model plays on its [`Playback`] clock, and the clip
//! it just left, still playing on its own clock while it fades out, so that switching clips
//! [`blend`](super::blend())s from one pose to the other instead of jumping.

use super::playback::Playback;

/// The clip a model plays (none: the rest pose) with its clock, and the clip fading out after a
/// switch. Copy-sized: advancing it allocates nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrossFadeClock {
    clip: Option<usize>,
    /// The playing clip's clock; a switch carries its speed and loop mode over to the next.
    pub clock: Playback,
    /// How long a switch cross-fades, in wall seconds ([`CrossFadeClock::FADE_SECONDS`] unless
    /// changed); 0 switches at once.
    pub fade_seconds: f32,
    fade: Option<Fade>,
}

/// The clip being faded out, on its own clock, and the wall seconds since the switch.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Fade {
    clip: Option<usize>,
    clock: Playback,
    elapsed: f32,
}

/// What to pose for one frame: the playing clip at its time, blended from the clip fading out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FadeSample {
    /// The playing clip (none: the rest pose) and the time to sample it at.
    pub to: (Option<usize>, f32),
    /// The clip fading out and its time, with the weight of `to` over it (0: that clip alone,
    /// 1: `to` alone); none when no fade is running.
    pub from: Option<((Option<usize>, f32), f32)>,
}

impl CrossFadeClock {
    /// How long a switch cross-fades by default, in seconds.
    pub const FADE_SECONDS: f32 = 0.3;

    /// Plays `clip` on `clock`, with nothing fading.
    pub fn new(clip: Option<usize>, clock: Playback) -> Self {
        Self {
            clip,
            clock,
            fade_seconds: Self::FADE_SECONDS,
            fade: None,
        }
    }

    /// The playing clip (none: the rest pose).
    pub fn clip(&self) -> Option<usize> {
        self.clip
    }

    /// Switches to `clip`, `duration` seconds long, from its start at the current speed and loop
    /// mode; the clip playing until now fades out from where it is. A fade still running is
    /// dropped: the new fade starts from the clip that was fading in.
    pub fn switch(&mut self, clip: Option<usize>, duration: f32) {
        self.fade = Some(Fade {
            clip: self.clip,
            clock: self.clock,
            elapsed: 0.0,
        });
        self.clip = clip;
        let mut clock = Playback::new(duration, self.clock.mode);
        clock.speed = self.clock.speed;
        self.clock = clock;
    }

    /// Moves on by `dt` wall seconds and says what to pose. Both clocks move only while
    /// `playing`; the fade runs in wall time even while paused, its weight easing in and out
    /// (smoothstep) over `fade_seconds`, and ends on the frame its weight reaches 1.
    pub fn advance(&mut self, dt: f32, playing: bool) -> FadeSample {
        if playing {
            self.clock.advance(dt);
        }
        let to = (self.clip, self.clock.clip_time());
        let Some(fade) = &mut self.fade else {
            return FadeSample { to, from: None };
        };
        fade.elapsed += dt;
        if playing {
            fade.clock.advance(dt);
        }
        let s = match self.fade_seconds > 0.0 {
            true => (fade.elapsed / self.fade_seconds).clamp(0.0, 1.0),
            false => 1.0,
        };
        let weight = s * s * (3.0 - 2.0 * s);
        let from = (fade.clip, fade.clock.clip_time());
        if fade.elapsed >= self.fade_seconds {
            self.fade = None;
        }
        FadeSample {
            to,
            from: Some((from, weight)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::LoopMode;

    fn clock(duration: f32, mode: LoopMode) -> Playback {
        Playback::new(duration, mode)
    }

    #[test]
    fn without_a_switch_nothing_fades() {
        let mut c = CrossFadeClock::new(Some(0), clock(2.0, LoopMode::Loop));
        let s = c.advance(0.5, true);
        assert_eq!(s.to, (Some(0), 0.5));
        assert_eq!(s.from, None);
    }

    #[test]
    fn the_weight_eases_from_the_old_clip_to_the_new_over_the_fade() {
        let mut c = CrossFadeClock::new(Some(0), clock(2.0, LoopMode::Loop));
        c.advance(0.5, true);
        c.switch(Some(1), 4.0);
        assert_eq!(c.clip(), Some(1));
        let mut last = 0.0;
        for step in 1..=5 {
            let s = c.advance(0.05, true);
            let ((from_clip, from_time), weight) = s.from.expect("fading");
            assert_eq!(from_clip, Some(0));
            // The old clip plays on from where it was left.
            assert!((from_time - (0.5 + 0.05 * step as f32)).abs() < 1e-5);
            assert!((s.to.1 - 0.05 * step as f32).abs() < 1e-5);
            assert!(weight > last && weight < 1.0, "{weight} after {last}");
            last = weight;
        }
        // Half way (0.15 s in), smoothstep is at one half.
        let mut half = CrossFadeClock::new(Some(0), clock(2.0, LoopMode::Loop));
        half.switch(Some(1), 4.0);
        let (_, weight) = half.advance(0.15, true).from.unwrap();
        assert!((weight - 0.5).abs() < 1e-5, "{weight}");
        // The frame that reaches the end still blends, at weight 1; the next one does not.
        let (_, weight) = c.advance(0.1, true).from.expect("last fading frame");
        assert_eq!(weight, 1.0);
        assert_eq!(c.advance(0.05, true).from, None);
    }

    #[test]
    fn a_switch_mid_fade_fades_out_the_clip_that_was_fading_in() {
        let mut c = CrossFadeClock::new(Some(0), clock(2.0, LoopMode::Loop));
        c.switch(Some(1), 3.0);
        c.advance(0.2, true);
        c.switch(Some(2), 1.0);
        let s = c.advance(0.05, true);
        assert_eq!(s.to.0, Some(2));
        assert!((s.to.1 - 0.05).abs() < 1e-5);
        let ((from_clip, from_time), weight) = s.from.unwrap();
        assert_eq!(from_clip, Some(1));
        assert!((from_time - 0.25).abs() < 1e-5);
        // The fade started over: a sixth of the way in.
        let expected = {
            let s = 0.05 / CrossFadeClock::FADE_SECONDS;
            s * s * (3.0 - 2.0 * s)
        };
        assert!((weight - expected).abs() < 1e-5, "{weight}");
    }

    #[test]
    fn the_fade_takes_as_long_as_asked() {
        let mut c = CrossFadeClock::new(Some(0), clock(2.0, LoopMode::Loop));
        c.fade_seconds = 1.0;
        c.switch(Some(1), 4.0);
        let (_, weight) = c.advance(0.5, true).from.unwrap();
        assert!((weight - 0.5).abs() < 1e-5, "{weight}");
        assert_eq!(c.advance(0.5, true).from.unwrap().1, 1.0);
        assert_eq!(c.advance(0.1, true).from, None);
        // No fade: the new clip alone from the first frame.
        c.fade_seconds = 0.0;
        c.switch(Some(0), 2.0);
        assert_eq!(c.advance(0.01, true).from.unwrap().1, 1.0);
        assert_eq!(c.advance(0.01, true).from, None);
    }

    #[test]
    fn paused_the_clocks_hold_but_the_fade_runs() {
        let mut c = CrossFadeClock::new(Some(0), clock(2.0, LoopMode::Loop));
        c.advance(1.0, true);
        c.switch(None, 0.0);
        let s = c.advance(0.2, false);
        assert_eq!(s.to, (None, 0.0));
        let ((from_clip, from_time), weight) = s.from.unwrap();
        assert_eq!((from_clip, from_time), (Some(0), 1.0));
        assert!(weight > 0.5 && weight < 1.0);
        assert_eq!(c.advance(0.2, false).from.unwrap().1, 1.0);
        assert_eq!(c.advance(0.2, false).from, None);
    }

    #[test]
    fn loop_mode_and_speed_carry_over_and_each_clock_keeps_its_own_time() {
        let mut c = CrossFadeClock::new(Some(0), clock(1.0, LoopMode::PingPong));
        c.clock.speed = 2.0;
        c.advance(0.25, true);
        c.switch(Some(1), 0.25);
        assert_eq!(c.clock.mode, LoopMode::PingPong);
        assert_eq!(c.clock.speed, 2.0);
        assert_eq!(c.clock.duration(), 0.25);
        // 0.2 s at double speed: the new clip reflects off its end at 0.25 s and comes back to
        // 0.1 s; the old one goes from 0.5 s on to 0.9 s.
        let s = c.advance(0.2, true);
        assert!((s.to.1 - 0.1).abs() < 1e-5, "{}", s.to.1);
        assert!((s.from.unwrap().0 .1 - 0.9).abs() < 1e-5);

        // A clip that plays once holds its last pose while it fades out.
        let mut c = CrossFadeClock::new(Some(0), clock(1.0, LoopMode::Once));
        c.advance(0.9, true);
        c.switch(Some(1), 2.0);
        assert_eq!(c.clock.mode, LoopMode::Once);
        let s = c.advance(0.2, true);
        assert_eq!(s.from.unwrap().0, (Some(0), 1.0));
        assert!((s.to.1 - 0.2).abs() < 1e-5);
    }
}
