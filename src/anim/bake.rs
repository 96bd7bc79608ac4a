//! Baked playback: a clip sampled once at fixed times, and played by interpolating linearly
//! between the two stored samples around a time instead of sampling its keys. Owns when the
//! samples are taken ([`BakeTimes`]) and how two of them are mixed ([`lerp_rows`]); what a sample
//! holds (palette rows, skinned vertices) is its caller's. The shaders mirror both
//! (`shaders/baked.glsl`).
//!
//! Sample k of a clip of length `d` baked at `fps` samples per second is taken at `k / fps`, and
//! the last at `d` itself, so the interval before the end interpolates towards the clip's end
//! pose rather than wrapping to its first (a clip that loops back holds that pose at both ends
//! anyway). The last interval is shorter than the others where `d × fps` is not whole.

use super::skin_cpu::Influences;
use glam::{Mat4, Vec3, Vec4};

/// How far below a whole number of intervals a clip may end and still take no extra sample:
/// a clip whose `d × fps` is `n + 0.0005` ends its `n`-th interval 0.0005 of an interval
/// late, and rounding, not motion, put it there.
const WHOLE: f32 = 1e-3;

/// The sample times of one clip at one rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeTimes {
    /// The clip's length in seconds (0 for a clip of one key, or the rest pose).
    pub duration: f32,
    /// Samples per second.
    pub fps: f32,
    /// Samples taken: 1 for a clip without length, else at least 2 (its start and its end).
    pub samples: u32,
}

/// Where a time falls between two samples: `a`, `b = a + 1` (or both 0 for a single sample),
/// and `fraction` of the way from `a` to `b`, in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Between {
    /// The sample at or before the time.
    pub a: u32,
    /// The sample after it.
    pub b: u32,
    /// How far the time is from `a` towards `b`.
    pub fraction: f32,
}

impl BakeTimes {
    /// The samples of a clip `duration` seconds long at `fps` per second (above 0).
    pub fn new(duration: f32, fps: f32) -> Self {
        assert!(fps > 0.0, "a bake takes at least some samples per second");
        let duration = duration.max(0.0);
        let samples = if duration > 0.0 {
            (duration * fps - WHOLE).ceil().max(1.0) as u32 + 1
        } else {
            1
        };
        Self {
            duration,
            fps,
            samples,
        }
    }

    /// When sample `k` is taken: `k / fps`, the last at the clip's end.
    pub fn time(&self, k: u32) -> f32 {
        if k + 1 >= self.samples {
            self.duration
        } else {
            k as f32 / self.fps
        }
    }

    /// The samples around clip time `t` (clamped to the clip) and how far between them it is.
    pub fn locate(&self, t: f32) -> Between {
        if self.samples < 2 {
            return Between {
                a: 0,
                b: 0,
                fraction: 0.0,
            };
        }
        let a = ((t * self.fps).floor().max(0.0) as u32).min(self.samples - 2);
        let (from, to) = (self.time(a), self.time(a + 1));
        Between {
            a,
            b: a + 1,
            fraction: ((t - from) / (to - from)).clamp(0.0, 1.0),
        }
    }
}

/// `a + fraction × (b − a)` for every pair: the form the shaders use, which gives `a` exactly
/// where the two are equal (so integers stored as floats, such as a morph-target list's, come
/// through whole at any fraction). Every slice has the same length (a mismatch panics).
pub fn lerp_rows(a: &[Vec4], b: &[Vec4], fraction: f32, out: &mut [Vec4]) {
    assert!(a.len() == b.len() && b.len() == out.len());
    for ((o, &a), &b) in out.iter_mut().zip(a).zip(b) {
        *o = a + fraction * (b - a);
    }
}

/// Directions along the surface (tangents) under each vertex's blended matrix, as
/// [`super::skin_vertices`] blends it for positions, not normalised: what a vertex bake stores
/// beside the positions and normals. `directions` and `out` have one entry per vertex, as every
/// set has (a mismatch panics). Allocates nothing.
pub fn skin_directions(
    palette: &[Mat4],
    sets: &[Influences],
    directions: &[Vec3],
    out: &mut [Vec3],
) {
    assert_eq!(directions.len(), out.len());
    assert!(sets.iter().all(|s| s.joints.len() == out.len()));
    for (v, (o, &d)) in out.iter_mut().zip(directions).enumerate() {
        let mut blended = Mat4::ZERO;
        for set in sets {
            for (&joint, &weight) in set.joints[v].iter().zip(&set.weights[v]) {
                if weight != 0.0 {
                    blended += palette[joint as usize] * weight;
                }
            }
        }
        *o = blended.transform_vector3(d);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_taken_every_interval_and_at_the_end() {
        let whole = BakeTimes::new(1.5, 60.0);
        assert_eq!(whole.samples, 91);
        assert_eq!(whole.time(45), 0.75);
        assert_eq!(whole.time(90), 1.5);
        // 1.51 s is 90.6 intervals: a short last interval to the end itself.
        let part = BakeTimes::new(1.51, 60.0);
        assert_eq!(part.samples, 92);
        assert_eq!(part.time(90), 1.5);
        assert_eq!(part.time(91), 1.51);
        // Rounding a hair past a whole interval takes no extra, nearly empty one.
        let rounded = BakeTimes::new(1.5 + 1e-7, 60.0);
        assert_eq!(rounded.samples, 91);
        assert_eq!(rounded.time(90), 1.5 + 1e-7);
        // Without length, one sample; any length at all has both ends.
        assert_eq!(BakeTimes::new(0.0, 30.0).samples, 1);
        assert_eq!(BakeTimes::new(1e-6, 30.0).samples, 2);
    }

    #[test]
    fn a_time_falls_between_the_samples_around_it() {
        let times = BakeTimes::new(1.51, 60.0);
        let at = |t| times.locate(t);
        assert_eq!(
            at(0.0),
            Between {
                a: 0,
                b: 1,
                fraction: 0.0
            }
        );
        let mid = at(0.5 / 60.0);
        assert_eq!((mid.a, mid.b), (0, 1));
        assert!((mid.fraction - 0.5).abs() < 1e-5);
        // The last, short interval: 1.505 is halfway from 1.5 to 1.51.
        let last = at(1.505);
        assert_eq!((last.a, last.b), (90, 91));
        assert!((last.fraction - 0.5).abs() < 1e-3, "{last:?}");
        assert_eq!(
            at(1.51),
            Between {
                a: 90,
                b: 91,
                fraction: 1.0
            }
        );
        // Outside the clip: its ends.
        assert_eq!(
            at(-1.0),
            Between {
                a: 0,
                b: 1,
                fraction: 0.0
            }
        );
        assert_eq!(
            at(9.0),
            Between {
                a: 90,
                b: 91,
                fraction: 1.0
            }
        );
        // At every sample time, that sample (or the one before, all the way to it).
        for k in 0..times.samples {
            let Between { a, b, fraction } = at(times.time(k));
            assert!(
                (a == k && fraction < 1e-4) || (b == k && fraction > 1.0 - 1e-4),
                "{k}: {a} {b} {fraction}"
            );
        }
        let single = BakeTimes::new(0.0, 60.0);
        assert_eq!(
            single.locate(3.0),
            Between {
                a: 0,
                b: 0,
                fraction: 0.0
            }
        );
    }

    #[test]
    fn lerp_keeps_equal_values_whole() {
        let a = [Vec4::new(3.0, 7.0, 0.1, 2.0)];
        let b = [Vec4::new(3.0, 7.0, 0.3, 4.0)];
        let mut out = [Vec4::ZERO];
        for f in [0.0, 0.1, 0.333, 0.7, 1.0] {
            lerp_rows(&a, &b, f, &mut out);
            assert_eq!((out[0].x, out[0].y), (3.0, 7.0));
            assert!((out[0].w - (2.0 + 2.0 * f)).abs() < 1e-6);
        }
    }
}
