//! Sampling a clip at a time into local node transforms, exactly as glTF 2.0 Appendix C says.
//!
//! Before the first key and after the last the end values hold (no implicit looping); at an exact
//! key time the key value is returned untouched; STEP holds the earlier key; LINEAR rotations
//! slerp along the short path; CUBICSPLINE tangents are scaled by the key interval. Interpolated
//! rotations are normalised.

use super::clip::{Clip, Interpolation, Lanes, Timeline, Track};
use super::slerp::{slerp, slerp4_rows};
use super::transform::Transform;
use glam::{Mat4, Quat, Vec3, Vec4};

/// Where a time falls on one timeline: between keys `k0` and `k0 + 1` at fraction `u`.
/// At an exact key, or outside the keyed range, `u` is 0 and `k0` is the key that holds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Span {
    k0: u32,
    u: f32,
    /// The key interval in seconds (0 when `u` is 0).
    dt: f32,
}

/// Per-instance sampling state of one clip: the current key of each timeline, so that forward
/// playback finds its keys in O(1) while any jump, backwards or far ahead, stays correct. It
/// only speeds the search up: the result of [`sample`] does not depend on it.
#[derive(Clone, Debug)]
pub struct ClipCursor {
    spans: Vec<Span>,
}

impl ClipCursor {
    /// A cursor for `clip`, at its first keys; allocates one entry per timeline. Use it only
    /// with that clip.
    pub fn new(clip: &Clip) -> Self {
        Self {
            spans: vec![Span::default(); clip.timelines().len()],
        }
    }
}

/// How many keys forward a cursor walks before it falls back to a binary search.
const FORWARD_STEPS: usize = 4;

fn locate(times: &[f32], t: f32, previous: u32) -> Span {
    let last = times.len() - 1;
    // NaN goes to the first key too.
    if t.is_nan() || t <= times[0] {
        return Span::default();
    }
    if t >= times[last] {
        return Span {
            k0: last as u32,
            u: 0.0,
            dt: 0.0,
        };
    }
    // Here times[0] < t < times[last], so 0 <= k < last.
    let mut k = (previous as usize).min(last - 1);
    if times[k] <= t {
        let mut steps = 0;
        while times[k + 1] <= t && steps < FORWARD_STEPS {
            k += 1;
            steps += 1;
        }
        if times[k + 1] <= t {
            k += times[k + 1..].partition_point(|&x| x <= t);
        }
    } else {
        k = times[..k].partition_point(|&x| x <= t) - 1;
    }
    let t0 = times[k];
    let dt = times[k + 1] - t0;
    Span {
        k0: k as u32,
        u: (t - t0) / dt,
        dt,
    }
}

/// Values that can be keyed: interpolated componentwise (vectors) or on the sphere (rotations).
trait Keyed: Copy {
    fn linear(a: Self, b: Self, u: f32) -> Self;
    fn hermite(v0: Self, out0: Self, in1: Self, v1: Self, u: f32, dt: f32) -> Self;
}

#[inline(always)]
fn hermite_weights(u: f32) -> [f32; 4] {
    let u2 = u * u;
    let u3 = u2 * u;
    [
        2.0 * u3 - 3.0 * u2 + 1.0,
        u3 - 2.0 * u2 + u,
        -2.0 * u3 + 3.0 * u2,
        u3 - u2,
    ]
}

impl Keyed for Vec3 {
    #[inline(always)]
    fn linear(a: Self, b: Self, u: f32) -> Self {
        a + (b - a) * u
    }

    #[inline(always)]
    fn hermite(v0: Self, out0: Self, in1: Self, v1: Self, u: f32, dt: f32) -> Self {
        let [h00, h10, h01, h11] = hermite_weights(u);
        v0 * h00 + out0 * (h10 * dt) + v1 * h01 + in1 * (h11 * dt)
    }
}

impl Keyed for Quat {
    #[inline(always)]
    fn linear(a: Self, b: Self, u: f32) -> Self {
        slerp(a, b, u)
    }

    /// Normalised; where the curve passes through zero (keys q and -q with flat tangents) it
    /// has no direction, and the short-path slerp between the keys stands in.
    #[inline(always)]
    fn hermite(v0: Self, out0: Self, in1: Self, v1: Self, u: f32, dt: f32) -> Self {
        let [h00, h10, h01, h11] = hermite_weights(u);
        let p = v0 * h00 + out0 * (h10 * dt) + v1 * h01 + in1 * (h11 * dt);
        Vec4::from(p)
            .try_normalize()
            .map_or_else(|| slerp(v0, v1, u), Quat::from_vec4)
    }
}

#[inline(always)]
fn sample_track<T: Keyed>(track: &Track<T>, span: Span) -> T {
    let v = track.values();
    let k = span.k0 as usize;
    match track.interpolation() {
        Interpolation::Step => v[k],
        Interpolation::Linear if span.u == 0.0 => v[k],
        Interpolation::Linear => T::linear(v[k], v[k + 1], span.u),
        Interpolation::CubicSpline if span.u == 0.0 => v[3 * k + 1],
        Interpolation::CubicSpline => T::hermite(
            v[3 * k + 1],
            v[3 * k + 2],
            v[3 * k + 3],
            v[3 * k + 4],
            span.u,
            span.dt,
        ),
    }
}

/// Key block `span.k0` of `lanes` and, where `span.u` is not 0, the block after it, without
/// the bounds checks (kept in debug builds).
///
/// # Safety
/// `span` must come from [`locate`] on the group's own timeline, which has one key per block:
/// then `k0` is a key, and `k0 + 1` one too wherever `u` is not 0.
#[inline(always)]
unsafe fn blocks<const N: usize>(lanes: &Lanes<N>, span: Span) -> (&[Vec4; N], &[Vec4; N]) {
    let k = span.k0 as usize;
    let next = if span.u == 0.0 { k } else { k + 1 };
    debug_assert!(next < lanes.keys.len());
    // SAFETY: the caller's.
    unsafe { (lanes.keys.get_unchecked(k), lanes.keys.get_unchecked(next)) }
}

/// Key block `k` of `lanes` at fraction `u` towards block `k + 1`, row by row: componentwise
/// `a + (b - a) u`, as [`Keyed::linear`] for vectors.
///
/// # Safety
/// As for [`blocks`].
#[inline(always)]
unsafe fn lerp_rows<const N: usize>(lanes: &Lanes<N>, span: Span) -> [Vec4; N] {
    // SAFETY: the caller's.
    let (a, b) = unsafe { blocks(lanes, span) };
    if span.u == 0.0 {
        return *a;
    }
    let u = Vec4::splat(span.u);
    std::array::from_fn(|r| a[r] + (b[r] - a[r]) * u)
}

/// The four lanes of three rows as vectors.
#[inline(always)]
fn columns3(rows: &[Vec4; 3]) -> [Vec3; 4] {
    let m = Mat4::from_cols(rows[0], rows[1], rows[2], Vec4::ZERO).transpose();
    [m.x_axis, m.y_axis, m.z_axis, m.w_axis].map(Vec4::truncate)
}

/// The four lanes of four rows as quaternions.
#[inline(always)]
fn columns4(rows: &[Vec4; 4]) -> [Quat; 4] {
    let m = Mat4::from_cols(rows[0], rows[1], rows[2], rows[3]).transpose();
    [m.x_axis, m.y_axis, m.z_axis, m.w_axis].map(Quat::from_vec4)
}

/// Four LINEAR rotation tracks at `span`: the stored keys at an exact key, else [`slerp4`](super::slerp4)'s
/// lanes, or [`slerp`] lane by lane where a key pair is too wide for it.
///
/// # Safety
/// As for [`blocks`].
#[inline(always)]
unsafe fn slerp_lanes(lanes: &Lanes<4>, span: Span) -> [Quat; 4] {
    // SAFETY: the caller's.
    let (a, b) = unsafe { blocks(lanes, span) };
    if span.u == 0.0 {
        return columns4(a);
    }
    match slerp4_rows(a, b, Vec4::splat(span.u)) {
        Some(r) => columns4(&r),
        None => {
            let (a, b) = (columns4(a), columns4(b));
            std::array::from_fn(|i| slerp(a[i], b[i], span.u))
        }
    }
}

/// `locals[node]` without the bounds check (kept in debug builds).
///
/// # Safety
/// `node` must be below `locals.len()`.
#[inline(always)]
unsafe fn at(locals: &mut [Transform], node: u32) -> &mut Transform {
    debug_assert!((node as usize) < locals.len());
    // SAFETY: the caller's.
    unsafe { locals.get_unchecked_mut(node as usize) }
}

/// Samples `clip` at `time` seconds into `locals` (indexed by node, marrow's order): every node
/// a translation, rotation or scale track drives gets that property overwritten; everything
/// else in `locals` is left as it was, so it should hold the rest pose (as [`Pose`](super::Pose)
/// arranges). Weight tracks are not sampled. A clip without tracks changes nothing.
///
/// Before the first key (and for a NaN time) each track holds its first value, after the last
/// its last value: no looping, that is [`Playback`](super::Playback)'s choice. At an exact key
/// time the stored value is returned as is; interpolated rotations are normalised.
///
/// `locals` must cover every node the clip drives (`clip.max_node()`), or this panics; `cursor`
/// must come from [`ClipCursor::new`] for this clip (one with another number of timelines
/// panics). Allocates nothing.
pub fn sample(clip: &Clip, time: f32, cursor: &mut ClipCursor, locals: &mut [Transform]) {
    assert_eq!(
        cursor.spans.len(),
        clip.timelines().len(),
        "a cursor of another clip"
    );
    for (span, timeline) in cursor.spans.iter_mut().zip(clip.timelines()) {
        *span = locate(Timeline::times(timeline), time, span.k0);
    }
    let spans = &cursor.spans;
    // SAFETY (for `span_of` and the key reads through it): every span was just located on its
    // own timeline (one per timeline, checked above), and a group's timeline is one of the
    // clip's, with one key block per key time (`Clip::new` builds them so).
    let span_of = |timeline: u32| unsafe { *spans.get_unchecked(timeline as usize) };
    let lanes = clip.lanes();
    assert!(
        lanes.nodes <= locals.len(),
        "the clip drives node {}, beyond {} locals",
        lanes.nodes - 1,
        locals.len()
    );
    // All four lanes of a group are written: a spare lane repeats the group's last track, so
    // it writes that track's node the same value again.
    // SAFETY (each `at` below): a group's nodes are nodes its tracks drive, below
    // `lanes.nodes`, so within `locals` (checked above).
    for group in &lanes.translations {
        let values = columns3(&unsafe { lerp_rows(group, span_of(group.timeline)) });
        for (&node, value) in group.nodes.iter().zip(values) {
            unsafe { at(locals, node) }.translation = value;
        }
    }
    for group in &lanes.rotations {
        let values = unsafe { slerp_lanes(group, span_of(group.timeline)) };
        for (&node, value) in group.nodes.iter().zip(values) {
            unsafe { at(locals, node) }.rotation = value;
        }
    }
    for group in &lanes.scales {
        let values = columns3(&unsafe { lerp_rows(group, span_of(group.timeline)) });
        for (&node, value) in group.nodes.iter().zip(values) {
            unsafe { at(locals, node) }.scale = value;
        }
    }
    let [translations, rotations, scales] = &lanes.single;
    for &i in translations {
        let track = &clip.translations()[i];
        locals[track.node() as usize].translation = sample_track(track, spans[track.timeline()]);
    }
    for &i in rotations {
        let track = &clip.rotations()[i];
        locals[track.node() as usize].rotation = sample_track(track, spans[track.timeline()]);
    }
    for &i in scales {
        let track = &clip.scales()[i];
        locals[track.node() as usize].scale = sample_track(track, spans[track.timeline()]);
    }
}

/// Samples `clip`'s morph-target weight tracks at `time` seconds into `weights` (one list per
/// node, marrow's order): each driven node's list is overwritten whole, by the same rules as
/// [`sample`] (end values hold, exact keys untouched, CUBICSPLINE per weight with its tangents
/// scaled by the key interval); other lists are left as they were. A clip without weight
/// tracks changes nothing and costs nothing.
///
/// Each driven node's list must hold exactly the track's [`Track::width`] weights, and
/// `weights` must cover every node the clip drives, or this panics; `cursor` is the one
/// [`sample`] takes for this clip (it only speeds the search up). Allocates nothing.
pub fn sample_weights(clip: &Clip, time: f32, cursor: &mut ClipCursor, weights: &mut [Vec<f32>]) {
    for track in clip.weights() {
        let t = track.timeline();
        let span = locate(clip.timelines()[t].times(), time, cursor.spans[t].k0);
        cursor.spans[t] = span;
        let out = &mut weights[track.node() as usize];
        let n = track.width();
        assert_eq!(out.len(), n, "weights of node {}", track.node());
        let v = track.values();
        let k = span.k0 as usize;
        match track.interpolation() {
            Interpolation::Step => out.copy_from_slice(&v[k * n..(k + 1) * n]),
            Interpolation::Linear if span.u == 0.0 => out.copy_from_slice(&v[k * n..(k + 1) * n]),
            Interpolation::Linear => {
                let (a, b) = (&v[k * n..(k + 1) * n], &v[(k + 1) * n..(k + 2) * n]);
                for ((o, &a), &b) in out.iter_mut().zip(a).zip(b) {
                    *o = a + (b - a) * span.u;
                }
            }
            Interpolation::CubicSpline if span.u == 0.0 => {
                out.copy_from_slice(&v[3 * k * n + n..3 * k * n + 2 * n])
            }
            Interpolation::CubicSpline => {
                // Per key: n in-tangents, n values, n out-tangents.
                let [h00, h10, h01, h11] = hermite_weights(span.u);
                let (this, next) = (3 * k * n, 3 * (k + 1) * n);
                for (i, o) in out.iter_mut().enumerate() {
                    let (v0, out0) = (v[this + n + i], v[this + 2 * n + i]);
                    let (in1, v1) = (v[next + i], v[next + n + i]);
                    *o = v0 * h00 + out0 * (h10 * span.dt) + v1 * h01 + in1 * (h11 * span.dt);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timeline(times: &[f32]) -> Timeline {
        Timeline::new(times.to_vec()).unwrap()
    }

    fn translation_clip(interpolation: Interpolation, times: &[f32], values: Vec<Vec3>) -> Clip {
        let tl = timeline(times);
        let track = Track::new(0, 0, &tl, interpolation, 1, values).unwrap();
        Clip::new(None, vec![tl], vec![track], vec![], vec![], vec![]).unwrap()
    }

    fn at(clip: &Clip, t: f32) -> Transform {
        let mut cursor = ClipCursor::new(clip);
        let mut locals = [Transform::IDENTITY];
        sample(clip, t, &mut cursor, &mut locals);
        locals[0]
    }

    #[test]
    fn locate_clamps_and_hits_exact_keys() {
        let times = [0.5, 1.0, 2.0, 4.0];
        assert_eq!(locate(&times, -1.0, 0), Span::default());
        assert_eq!(locate(&times, 0.5, 2), Span::default());
        assert_eq!(locate(&times, f32::NAN, 2), Span::default());
        assert_eq!(locate(&times, 9.0, 0).k0, 3);
        assert_eq!(locate(&times, 9.0, 0).u, 0.0);
        let exact = locate(&times, 2.0, 0);
        assert_eq!((exact.k0, exact.u), (2, 0.0));
        let mid = locate(&times, 3.0, 0);
        assert_eq!((mid.k0, mid.u, mid.dt), (2, 0.5, 2.0));
    }

    #[test]
    fn locate_is_the_same_from_any_cursor() {
        let times: Vec<f32> = (0..100).map(|i| i as f32 * 0.1).collect();
        for q in 0..250 {
            let t = q as f32 * 0.043 - 0.5;
            let fresh = locate(&times, t, 0);
            for previous in [0, 3, 50, 98, 99, 1000] {
                assert_eq!(locate(&times, t, previous), fresh, "t {t} from {previous}");
            }
        }
    }

    #[test]
    #[should_panic(expected = "a cursor of another clip")]
    fn a_cursor_of_another_clip_is_refused() {
        let one = translation_clip(Interpolation::Linear, &[0.0, 1.0], vec![Vec3::ZERO; 2]);
        let (short, long) = (timeline(&[0.0, 1.0]), timeline(&[0.0, 1.0, 2.0]));
        let track = Track::new(0, 1, &long, Interpolation::Linear, 1, vec![Vec3::X; 3]).unwrap();
        let two = Clip::new(None, vec![short, long], vec![track], vec![], vec![], vec![]).unwrap();
        // The second clip's cursor spans two timelines, the first clip has one.
        let mut cursor = ClipCursor::new(&two);
        sample(&one, 0.5, &mut cursor, &mut [Transform::IDENTITY]);
    }

    #[test]
    fn step_holds_the_earlier_key() {
        let clip = translation_clip(
            Interpolation::Step,
            &[0.0, 1.0, 2.0],
            vec![Vec3::X, Vec3::Y, Vec3::Z],
        );
        assert_eq!(at(&clip, 0.0).translation, Vec3::X);
        assert_eq!(at(&clip, 0.999).translation, Vec3::X);
        assert_eq!(at(&clip, 1.0).translation, Vec3::Y);
        assert_eq!(at(&clip, 1.5).translation, Vec3::Y);
        assert_eq!(at(&clip, 7.0).translation, Vec3::Z);
    }

    #[test]
    fn linear_interpolates_and_clamps() {
        let clip = translation_clip(
            Interpolation::Linear,
            &[1.0, 3.0],
            vec![Vec3::new(0.0, 2.0, 4.0), Vec3::new(4.0, 2.0, 0.0)],
        );
        assert_eq!(at(&clip, 0.0).translation, Vec3::new(0.0, 2.0, 4.0));
        assert_eq!(at(&clip, 1.5).translation, Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(at(&clip, 2.0).translation, Vec3::new(2.0, 2.0, 2.0));
        assert_eq!(at(&clip, 3.0).translation, Vec3::new(4.0, 2.0, 0.0));
        assert_eq!(at(&clip, 30.0).translation, Vec3::new(4.0, 2.0, 0.0));
    }

    #[test]
    fn cubic_tangents_are_scaled_by_the_key_interval() {
        // One component, keys (t=0, v=0, out=1) and (t=2, in=3, v=10), interval 2:
        // p(s) = h00·0 + h10·2·1 + h01·10 + h11·2·3, s = 0.5:
        // h10 = 0.125, h01 = 0.5, h11 = -0.125 → 0.25 + 5 - 0.75 = 4.5.
        let v = |x: f32| Vec3::new(x, 0.0, 0.0);
        let clip = translation_clip(
            Interpolation::CubicSpline,
            &[0.0, 2.0],
            vec![v(7.0), v(0.0), v(1.0), v(3.0), v(10.0), v(-5.0)],
        );
        assert!((at(&clip, 1.0).translation.x - 4.5).abs() < 1e-6);
        assert_eq!(at(&clip, 0.0).translation.x, 0.0);
        assert_eq!(at(&clip, 2.0).translation.x, 10.0);
        assert_eq!(at(&clip, -1.0).translation.x, 0.0);
        assert_eq!(at(&clip, 5.0).translation.x, 10.0);
    }

    #[test]
    fn cubic_rotations_are_normalised() {
        let tl = timeline(&[0.0, 1.0]);
        let a = Quat::IDENTITY;
        let b = Quat::from_rotation_z(1.0);
        let tangent = Quat::from_xyzw(0.0, 0.0, 0.3, 0.0);
        let track = Track::new(
            0,
            0,
            &tl,
            Interpolation::CubicSpline,
            1,
            vec![tangent, a, tangent, tangent, b, tangent],
        )
        .unwrap();
        let clip = Clip::new(None, vec![tl], vec![], vec![track], vec![], vec![]).unwrap();
        for i in 1..10 {
            let r = at(&clip, i as f32 / 10.0).rotation;
            assert!((r.length() - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn cubic_rotation_through_zero_stays_finite() {
        let tl = timeline(&[0.0, 1.0]);
        let zero = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
        let values = vec![zero, Quat::IDENTITY, zero, zero, -Quat::IDENTITY, zero];
        let track = Track::new(0, 0, &tl, Interpolation::CubicSpline, 1, values).unwrap();
        let clip = Clip::new(None, vec![tl], vec![], vec![track], vec![], vec![]).unwrap();
        let r = at(&clip, 0.5).rotation;
        assert!(r.is_finite() && (r.length() - 1.0).abs() < 1e-6, "{r}");
    }

    fn weights_at(clip: &Clip, t: f32) -> Vec<f32> {
        let mut cursor = ClipCursor::new(clip);
        let mut weights = vec![vec![9.0; 2]];
        sample_weights(clip, t, &mut cursor, &mut weights);
        weights.pop().unwrap()
    }

    fn weight_clip(interpolation: Interpolation, times: &[f32], values: Vec<f32>) -> Clip {
        let tl = timeline(times);
        let track = Track::new(0, 0, &tl, interpolation, 2, values).unwrap();
        Clip::new(None, vec![tl], vec![], vec![], vec![], vec![track]).unwrap()
    }

    #[test]
    fn weights_step_linear_and_clamp_per_target() {
        let values = vec![0.0, 1.0, 0.5, 0.0, 1.0, 1.0];
        let step = weight_clip(Interpolation::Step, &[1.0, 2.0, 3.0], values.clone());
        assert_eq!(weights_at(&step, 0.0), [0.0, 1.0]);
        assert_eq!(weights_at(&step, 2.9), [0.5, 0.0]);
        assert_eq!(weights_at(&step, 9.0), [1.0, 1.0]);
        let linear = weight_clip(Interpolation::Linear, &[1.0, 2.0, 3.0], values);
        assert_eq!(weights_at(&linear, 1.5), [0.25, 0.5]);
        assert_eq!(weights_at(&linear, 2.0), [0.5, 0.0]);
        assert_eq!(weights_at(&linear, 2.25), [0.625, 0.25]);
    }

    #[test]
    fn cubic_weights_read_whole_tangent_vectors() {
        // Two targets, keys at 0 and 2 s. Per key: in-tangents, values, out-tangents.
        // Target 0 runs from 0 (out-tangent 1) to 10 (in-tangent 3): 4.5 at 1 s, as for
        // translations; target 1 holds 1 with flat tangents.
        let values = vec![
            7.0, 7.0, 0.0, 1.0, 1.0, 0.0, 3.0, 0.0, 10.0, 1.0, -5.0, -5.0,
        ];
        let clip = weight_clip(Interpolation::CubicSpline, &[0.0, 2.0], values);
        let w = weights_at(&clip, 1.0);
        assert!(
            (w[0] - 4.5).abs() < 1e-6 && (w[1] - 1.0).abs() < 1e-6,
            "{w:?}"
        );
        assert_eq!(weights_at(&clip, 2.0), [10.0, 1.0]);
        assert_eq!(weights_at(&clip, -1.0), [0.0, 1.0]);
    }

    #[test]
    fn channels_of_different_lengths_share_one_time() {
        let short = timeline(&[0.0, 1.0]);
        let long = timeline(&[0.0, 1.0, 2.0, 3.0]);
        let t = Track::new(
            0,
            1,
            &long,
            Interpolation::Linear,
            1,
            vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
        )
        .unwrap();
        let s = Track::new(
            0,
            0,
            &short,
            Interpolation::Linear,
            1,
            vec![Vec3::ONE, Vec3::splat(2.0)],
        )
        .unwrap();
        let clip = Clip::new(None, vec![short, long], vec![t], vec![], vec![s], vec![]).unwrap();
        assert_eq!(clip.duration(), 3.0);
        let pose = at(&clip, 2.5);
        assert_eq!(pose.scale, Vec3::splat(2.0));
        assert_eq!(pose.translation, Vec3::new(0.0, 0.5, 0.5));
    }
}
