//! Animations: each `<channel>` a curve (LINEAR, STEP or BEZIER keys) aimed at one transform
//! element of a node, or one value of it; a clip per `animation_clip` (or one for the whole
//! file) in which each animated node's elements are sampled, composed and decomposed into
//! translation, rotation and scale tracks. Sampling adds times where linear interpolation
//! between samples would stray from the curve: across BEZIER segments, across large rotation
//! angles, and at the end of a STEP hold.

use super::scene::{compose, to_transform, SceneNode};
use super::xml::{attribute, child, children, fault, input, Collada, Source};
use crate::anim::{Clip, Interpolation, Timeline, Track};
use crate::import::Result;
use glam::{Quat, Vec2};
use roxmltree::Node as X;

/// Samples per key interval where a curve is not linear (BEZIER).
const SAMPLES_PER_INTERVAL: usize = 4;
/// The most a rotation angle may turn between two samples, in degrees.
const MAX_TURN: f32 = 45.0;
/// A bound on samples per key interval, whatever angles a file claims.
const MAX_PIECES: usize = 64;

/// Every clip of the file: one per `animation_clip` of the animations it instances, else one of
/// every channel when there are any.
pub(super) fn clips<'a, 'i>(
    c: &Collada<'a, 'i>,
    root: X<'a, 'i>,
    nodes: &[SceneNode<'a, 'i>],
) -> Result<Vec<Clip>> {
    let mut channels: Vec<Channel> = Vec::new();
    let mut animation_ids: Vec<Option<&str>> = Vec::new();
    if let Some(library) = child(root, "library_animations") {
        for (a, animation) in children(library, "animation").enumerate() {
            animation_ids.push(animation.attribute("id"));
            for channel in animation
                .descendants()
                .filter(|d| d.has_tag_name("channel"))
            {
                channels.push(build_channel(c, channel, nodes, a)?);
            }
        }
    }
    let mut clips = Vec::new();
    let clip_library = child(root, "library_animation_clips");
    match clip_library {
        Some(library) => {
            for clip in children(library, "animation_clip") {
                let mut chosen = Vec::new();
                for instance in children(clip, "instance_animation") {
                    let url = attribute(instance, "url")?;
                    let id = url.trim_start_matches('#');
                    let a = animation_ids
                        .iter()
                        .position(|x| *x == Some(id))
                        .ok_or_else(|| fault(instance, format!("'{url}' names no animation")))?;
                    chosen.push(a);
                }
                let picked: Vec<&Channel> = channels
                    .iter()
                    .filter(|ch| chosen.contains(&ch.animation))
                    .collect();
                clips.push(build_clip(
                    clip,
                    clip.attribute("name").or(clip.attribute("id")),
                    &picked,
                    nodes,
                )?);
            }
        }
        None if !channels.is_empty() => {
            let all: Vec<&Channel> = channels.iter().collect();
            clips.push(build_clip(root, None, &all, nodes)?);
        }
        None => {}
    }
    Ok(clips)
}

/// A curve of one channel: key times, values (`width` each), per-key interpolation and, for
/// BEZIER keys, tangents as (time, value) control points.
struct Curve {
    times: Vec<f32>,
    values: Vec<f32>,
    width: usize,
    interpolation: Vec<String>,
    in_tangents: Vec<f32>,
    out_tangents: Vec<f32>,
}

impl Curve {
    fn value(&self, t: f32, out: &mut [f32]) {
        let w = self.width;
        let n = self.times.len();
        let at = |k: usize| &self.values[k * w..k * w + w];
        if t <= self.times[0] || n == 1 {
            out.copy_from_slice(at(0));
            return;
        }
        if t >= self.times[n - 1] {
            out.copy_from_slice(at(n - 1));
            return;
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let u = (t - t0) / (t1 - t0);
        match self.interpolation.get(k).map(String::as_str) {
            Some("STEP") => out.copy_from_slice(at(k)),
            Some("BEZIER") if self.out_tangents.len() >= 2 * w * n => {
                // Each component is a 2D Bézier curve (time, value); find its parameter at t.
                for (c, value) in out.iter_mut().enumerate() {
                    let p0 = Vec2::new(t0, at(k)[c]);
                    let p3 = Vec2::new(t1, at(k + 1)[c]);
                    let o = 2 * (k * w + c);
                    let i = 2 * ((k + 1) * w + c);
                    let p1 = Vec2::new(self.out_tangents[o], self.out_tangents[o + 1]);
                    let p2 = Vec2::new(self.in_tangents[i], self.in_tangents[i + 1]);
                    let point = |s: f32| {
                        let r = 1.0 - s;
                        p0 * r * r * r
                            + p1 * 3.0 * r * r * s
                            + p2 * 3.0 * r * s * s
                            + p3 * s * s * s
                    };
                    let (mut lo, mut hi) = (0.0f32, 1.0f32);
                    for _ in 0..32 {
                        let mid = 0.5 * (lo + hi);
                        if point(mid).x < t {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    *value = point(0.5 * (lo + hi)).y;
                }
            }
            _ => {
                for (c, value) in out.iter_mut().enumerate() {
                    *value = at(k)[c] + (at(k + 1)[c] - at(k)[c]) * u;
                }
            }
        }
    }
}

/// A channel aimed at one transform element (or part of it) of a node.
struct Channel {
    node: u32,
    element: usize,
    /// Which of the element's values it drives (`None`: all of them).
    component: Option<usize>,
    curve: Curve,
    /// The `<animation>` (top-level) it belongs to, for clips.
    animation: usize,
}

/// A channel: its sampler's curve and the node element it drives (`node/sid`, `node/sid.ANGLE`,
/// `node/sid.X`, `node/sid(3)`).
fn build_channel(
    c: &Collada,
    channel: X,
    nodes: &[SceneNode],
    animation: usize,
) -> Result<Channel> {
    let target = attribute(channel, "target")?;
    let (node_id, rest) = target
        .split_once('/')
        .ok_or_else(|| fault(channel, format!("target '{target}' has no '/'")))?;
    let node = nodes
        .iter()
        .position(|n| n.xml.attribute("id") == Some(node_id))
        .ok_or_else(|| fault(channel, format!("target '{target}' names no node")))?;
    let (sid, member) = match rest.find(['.', '(']) {
        Some(k) => (&rest[..k], Some(&rest[k..])),
        None => (rest, None),
    };
    let element = nodes[node]
        .elements
        .iter()
        .position(|(s, _, _)| *s == Some(sid))
        .ok_or_else(|| {
            fault(
                channel,
                format!("target '{target}': node '{node_id}' has no transform '{sid}'"),
            )
        })?;
    let kind = nodes[node].elements[element].1;
    let component = match member {
        None => None,
        Some(m) => Some(match (kind, m) {
            ("rotate", ".ANGLE") => 3,
            (_, ".X") => 0,
            (_, ".Y") => 1,
            (_, ".Z") => 2,
            (_, m) if m.starts_with('(') => m
                .trim_matches(['(', ')'])
                .split(")(")
                .map(|p| p.parse::<usize>().ok())
                .collect::<Option<Vec<_>>>()
                .and_then(|ix| match ix[..] {
                    [i] => Some(i),
                    // matrix(row)(column)
                    [r, col] if r < 4 && col < 4 => Some(r * 4 + col),
                    _ => None,
                })
                .ok_or_else(|| fault(channel, format!("target '{target}': bad member")))?,
            _ => {
                return Err(fault(
                    channel,
                    format!("target '{target}': '{m}' is not supported"),
                ))
            }
        }),
    };
    let width_of_element = nodes[node].elements[element].2.len();
    if component.is_some_and(|k| k >= width_of_element) {
        return Err(fault(
            channel,
            format!("target '{target}' is outside its element"),
        ));
    }
    let sampler = c.by_url(channel, attribute(channel, "source")?)?;
    let source_of = |semantic: &str| -> Result<Option<Source>> {
        match input(sampler, semantic) {
            Some(i) => Ok(Some(c.source(i, attribute(i, "source")?)?)),
            None => Ok(None),
        }
    };
    let times = source_of("INPUT")?.ok_or_else(|| fault(sampler, "has no INPUT"))?;
    let values = source_of("OUTPUT")?.ok_or_else(|| fault(sampler, "has no OUTPUT"))?;
    let width = component.map_or(width_of_element, |_| 1);
    let keys = times.count;
    if keys == 0 {
        return Err(fault(times.node, "no keys"));
    }
    if values.count != keys || values.stride != width {
        return Err(fault(
            values.node,
            format!(
                "{} outputs of {} for {keys} keys of {width}",
                values.count, values.stride
            ),
        ));
    }
    if times.stride != 1 {
        return Err(fault(times.node, "key times need one value each"));
    }
    let key_times: Vec<f32> = times.numbers()?.to_vec();
    if let Some(k) = key_times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(fault(
            times.node,
            format!("key times decrease at key {}", k + 1),
        ));
    }
    let interpolation = match source_of("INTERPOLATION")? {
        Some(s) => {
            let names: Vec<String> = s.names.iter().take(keys).cloned().collect();
            if let Some(bad) = names
                .iter()
                .find(|n| !matches!(n.as_str(), "LINEAR" | "STEP" | "BEZIER"))
            {
                return Err(fault(
                    s.node,
                    format!("interpolation {bad} is not supported"),
                ));
            }
            names
        }
        None => vec!["LINEAR".into(); keys],
    };
    let tangents = |semantic: &str| -> Result<Vec<f32>> {
        Ok(source_of(semantic)?.map_or(Vec::new(), |s| s.floats))
    };
    let in_tangents = tangents("IN_TANGENT")?;
    let out_tangents = tangents("OUT_TANGENT")?;
    if interpolation.iter().any(|i| i == "BEZIER")
        && (in_tangents.len() < 2 * width * keys || out_tangents.len() < 2 * width * keys)
    {
        return Err(fault(
            sampler,
            "BEZIER keys need IN_TANGENT and OUT_TANGENT as (time, value) pairs",
        ));
    }
    Ok(Channel {
        node: node as u32 + 1,
        element,
        component,
        curve: Curve {
            times: key_times,
            values: values.numbers()?.to_vec(),
            width,
            interpolation,
            in_tangents,
            out_tangents,
        },
        animation,
    })
}

/// The times an animated node is sampled at, beyond its channels' keys: several per BEZIER
/// segment, enough that no rotation angle turns more than [`MAX_TURN`] degrees between samples
/// (so slerp between them follows the angle), and a sample just before each STEP key's end so
/// the hold survives linear interpolation between samples.
fn resample_times(keys: &[f32], channels: &[&Channel], node: &SceneNode) -> Vec<f32> {
    let angle_at = |ch: &Channel, t: f32| -> Option<f32> {
        let mut v = vec![0.0; ch.curve.width];
        ch.curve.value(t, &mut v);
        match (node.elements[ch.element].1, ch.component) {
            ("rotate", None) => Some(v[3]),
            ("rotate", Some(3)) => Some(v[0]),
            _ => None,
        }
    };
    let mut out = vec![keys[0]];
    for w in keys.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let mut pieces = 1usize;
        let mut hold = false;
        for ch in channels {
            let k = ch
                .curve
                .times
                .partition_point(|&x| x <= t0)
                .saturating_sub(1);
            match ch.curve.interpolation.get(k).map(String::as_str) {
                Some("BEZIER") if t0 >= ch.curve.times[0] => {
                    pieces = pieces.max(SAMPLES_PER_INTERVAL)
                }
                Some("STEP") if t0 >= ch.curve.times[0] => hold = true,
                _ => {}
            }
            if let (Some(a), Some(b)) = (angle_at(ch, t0), angle_at(ch, t1)) {
                let turns = ((b - a).abs() / MAX_TURN).ceil() as usize;
                pieces = pieces.max(turns.min(MAX_PIECES));
            }
        }
        for s in 1..pieces {
            out.push(t0 + (t1 - t0) * s as f32 / pieces as f32);
        }
        if hold {
            let last = *out.last().expect("not empty");
            let before = t1 - (t1 - last) * 1e-3;
            if before > last {
                out.push(before);
            }
        }
        out.push(t1);
    }
    out
}

/// A clip from `channels`: per animated node, its transform elements sampled at the union of
/// its channels' key times (more often across curved segments), composed and decomposed into
/// translation, rotation and scale keys.
fn build_clip(
    at: X,
    name: Option<&str>,
    channels: &[&Channel],
    nodes: &[SceneNode],
) -> Result<Clip> {
    let mut by_node: Vec<(u32, Vec<&Channel>)> = Vec::new();
    for ch in channels {
        match by_node.iter_mut().find(|(n, _)| *n == ch.node) {
            Some((_, list)) => list.push(ch),
            None => by_node.push((ch.node, vec![ch])),
        }
    }
    let mut timelines = Vec::new();
    let (mut translations, mut rotations, mut scales) = (Vec::new(), Vec::new(), Vec::new());
    for (node, list) in by_node {
        let mut times: Vec<f32> = list
            .iter()
            .flat_map(|c| c.curve.times.iter().copied())
            .collect();
        times.sort_by(f32::total_cmp);
        times.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
        let step = list
            .iter()
            .all(|c| c.curve.interpolation.iter().all(|i| i == "STEP"));
        let scene = &nodes[node as usize - 1];
        if !step {
            times = resample_times(&times, &list, scene);
        }
        let mut trs = Vec::with_capacity(times.len());
        for &t in &times {
            let mut elements = scene.elements.clone();
            for ch in &list {
                let e = &mut elements[ch.element].2;
                match ch.component {
                    Some(k) => ch.curve.value(t, &mut e[k..k + 1]),
                    None => ch.curve.value(t, e),
                }
            }
            trs.push(to_transform(scene.xml, &compose(&elements))?);
        }
        // Quaternions on the short path from key to key.
        for k in 1..trs.len() {
            if trs[k].rotation.dot(trs[k - 1].rotation) < 0.0 {
                trs[k].rotation = -trs[k].rotation;
            }
        }
        let timeline = Timeline::new(times.clone()).map_err(|e| fault(at, e))?;
        let ti = timelines.len() as u32;
        let interpolation = if step {
            Interpolation::Step
        } else {
            Interpolation::Linear
        };
        let track = |e: crate::anim::TrackError| fault(at, e);
        translations.push(
            Track::new(
                node,
                ti,
                &timeline,
                interpolation,
                1,
                trs.iter().map(|t| t.translation).collect(),
            )
            .map_err(track)?,
        );
        rotations.push(
            Track::new(
                node,
                ti,
                &timeline,
                interpolation,
                1,
                trs.iter().map(|t| t.rotation).collect::<Vec<Quat>>(),
            )
            .map_err(track)?,
        );
        scales.push(
            Track::new(
                node,
                ti,
                &timeline,
                interpolation,
                1,
                trs.iter().map(|t| t.scale).collect(),
            )
            .map_err(track)?,
        );
        timelines.push(timeline);
    }
    Clip::new(
        name.map(str::to_string),
        timelines,
        translations,
        rotations,
        scales,
        Vec::new(),
    )
    .map_err(|e| fault(at, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::{sample, ClipCursor, Transform};
    use glam::Vec3;

    fn curve(times: &[f32], values: &[f32], width: usize, interpolation: &str) -> Curve {
        Curve {
            times: times.to_vec(),
            values: values.to_vec(),
            width,
            interpolation: vec![interpolation.to_string(); times.len()],
            in_tangents: Vec::new(),
            out_tangents: Vec::new(),
        }
    }

    fn value(curve: &Curve, t: f32) -> Vec<f32> {
        let mut out = vec![0.0; curve.width];
        curve.value(t, &mut out);
        out
    }

    /// Node 1 with one transform element; the document only gives messages a place.
    fn node<'a, 'i>(xml: X<'a, 'i>, kind: &'a str, values: &[f32]) -> SceneNode<'a, 'i> {
        SceneNode {
            xml,
            parent: 0,
            elements: vec![(Some("e"), kind, values.to_vec())],
        }
    }

    fn channel(element: usize, component: Option<usize>, curve: Curve) -> Channel {
        Channel {
            node: 1,
            element,
            component,
            curve,
            animation: 0,
        }
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    #[test]
    fn a_linear_curve_keeps_its_keys_and_interpolates_between_them() {
        let doc = roxmltree::Document::parse("<node id='n'/>").unwrap();
        let scene = [node(doc.root_element(), "translate", &[0.0; 3])];
        let keys = [0.0, 1.0, 3.0];
        let values = [0.0, 0.0, 0.0, 2.0, 4.0, -6.0, 2.0, 0.0, 0.0];
        let ch = channel(0, None, curve(&keys, &values, 3, "LINEAR"));

        assert_eq!(value(&ch.curve, 0.5), [1.0, 2.0, -3.0]);
        assert_eq!(value(&ch.curve, 2.0), [2.0, 2.0, -3.0]);
        assert_eq!(value(&ch.curve, -1.0), [0.0, 0.0, 0.0]);
        assert_eq!(value(&ch.curve, 4.0), [2.0, 0.0, 0.0]);
        // A straight line needs no samples beyond its keys.
        assert_eq!(resample_times(&keys, &[&ch], &scene[0]), keys);

        let clip = build_clip(doc.root_element(), Some("walk"), &[&ch], &scene).unwrap();
        assert_eq!(clip.name(), Some("walk"));
        assert_eq!(clip.timelines()[0].times(), keys);
        let track = &clip.translations()[0];
        assert_eq!(track.node(), 1);
        assert_eq!(track.interpolation(), Interpolation::Linear);
        assert_eq!(
            track.values(),
            [
                Vec3::ZERO,
                Vec3::new(2.0, 4.0, -6.0),
                Vec3::new(2.0, 0.0, 0.0)
            ]
        );
        assert!(clip.rotations()[0]
            .values()
            .iter()
            .all(|q| *q == Quat::IDENTITY));
        assert!(clip.scales()[0].values().iter().all(|s| *s == Vec3::ONE));

        let mut locals = [Transform::IDENTITY; 2];
        let mut cursor = ClipCursor::new(&clip);
        sample(&clip, 2.0, &mut cursor, &mut locals);
        assert!(locals[1]
            .translation
            .abs_diff_eq(Vec3::new(2.0, 2.0, -3.0), 1e-6));
    }

    #[test]
    fn a_bezier_curve_follows_its_control_points() {
        // Control points (0, 0), (0.5, 0), (0.5, 1), (1, 1): at parameter s the time is
        // 1.5 s (1 - s) + s³ and the value 3 s² - 2 s³.
        let mut c = curve(&[0.0, 1.0], &[0.0, 1.0], 1, "BEZIER");
        c.out_tangents = vec![0.5, 0.0, 1.5, 1.0];
        c.in_tangents = vec![-0.5, 0.0, 0.5, 1.0];
        for (t, expected) in [
            (0.296875, 0.15625),
            (0.5, 0.5),
            (0.703125, 0.84375),
            (0.0, 0.0),
            (1.0, 1.0),
        ] {
            let got = value(&c, t)[0];
            assert!(close(got, expected), "at {t}: {got}, not {expected}");
        }

        let doc = roxmltree::Document::parse("<node id='n'/>").unwrap();
        let scene = node(doc.root_element(), "translate", &[0.0; 3]);
        let ch = channel(0, Some(1), c);
        assert_eq!(
            resample_times(&[0.0, 1.0], &[&ch], &scene),
            [0.0, 0.25, 0.5, 0.75, 1.0]
        );
    }

    #[test]
    fn a_step_curve_holds_the_earlier_value() {
        let doc = roxmltree::Document::parse("<node id='n'/>").unwrap();
        let keys = [0.0, 1.0, 2.0];
        let step = curve(&keys, &[1.0, 5.0, 9.0], 1, "STEP");
        assert_eq!(value(&step, 0.5), [1.0]);
        assert_eq!(value(&step, 0.999), [1.0]);
        assert_eq!(value(&step, 1.0), [5.0]);
        assert_eq!(value(&step, 1.5), [5.0]);
        assert_eq!(value(&step, 2.0), [9.0]);

        // Only STEP channels: the keys as they are, held.
        let scene = [node(doc.root_element(), "translate", &[0.0; 3])];
        let ch = channel(0, Some(0), step);
        let clip = build_clip(doc.root_element(), None, &[&ch], &scene).unwrap();
        let track = &clip.translations()[0];
        assert_eq!(clip.timelines()[0].times(), keys);
        assert_eq!(track.interpolation(), Interpolation::Step);
        let xs: Vec<f32> = track.values().iter().map(|v| v.x).collect();
        assert_eq!(xs, [1.0, 5.0, 9.0]);

        // Beside a LINEAR channel the node is sampled linearly, so a sample just before each
        // key's end keeps the hold.
        let scene = [SceneNode {
            xml: doc.root_element(),
            parent: 0,
            elements: vec![
                (Some("t"), "translate", vec![0.0; 3]),
                (Some("s"), "scale", vec![1.0; 3]),
            ],
        }];
        let linear = channel(1, Some(0), curve(&keys, &[1.0, 2.0, 3.0], 1, "LINEAR"));
        let times = resample_times(&keys, &[&ch, &linear], &scene[0]);
        assert_eq!(times.len(), 5);
        for (got, expected) in times.iter().zip([0.0, 0.999, 1.0, 1.999, 2.0]) {
            assert!(close(*got, expected), "{times:?}");
        }
        let clip = build_clip(doc.root_element(), None, &[&ch, &linear], &scene).unwrap();
        assert_eq!(
            clip.translations()[0].interpolation(),
            Interpolation::Linear
        );
        let xs: Vec<f32> = clip.translations()[0]
            .values()
            .iter()
            .map(|v| v.x)
            .collect();
        assert_eq!(xs, [1.0, 1.0, 5.0, 5.0, 9.0]);
        let scale_x = clip.scales()[0].values()[1].x;
        assert!(close(scale_x, 1.999), "{scale_x}");
    }

    #[test]
    fn rotations_are_split_below_the_turn_limit_and_the_pieces_are_bounded() {
        let doc = roxmltree::Document::parse("<node id='n'/>").unwrap();
        let scene = [node(doc.root_element(), "rotate", &[0.0, 0.0, 1.0, 0.0])];

        // 100 degrees in one interval: three pieces of 33⅓ degrees each.
        let angle = channel(0, Some(3), curve(&[0.0, 1.0], &[0.0, 100.0], 1, "LINEAR"));
        let times = resample_times(&[0.0, 1.0], &[&angle], &scene[0]);
        assert_eq!(times.len(), 4);
        for (got, expected) in times.iter().zip([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0]) {
            assert!(close(*got, expected), "{times:?}");
        }
        let clip = build_clip(doc.root_element(), None, &[&angle], &scene).unwrap();
        let rotations = clip.rotations()[0].values();
        for (k, q) in rotations.iter().enumerate() {
            let expected = Quat::from_rotation_z((100.0 * k as f32 / 3.0).to_radians());
            assert!(q.abs_diff_eq(expected, 1e-5), "key {k}: {q}");
        }

        // The whole element animated through 100 000 degrees: no more than MAX_PIECES pieces.
        let whole = channel(
            0,
            None,
            curve(
                &[0.0, 2.0],
                &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 100_000.0],
                4,
                "LINEAR",
            ),
        );
        let times = resample_times(&[0.0, 2.0], &[&whole], &scene[0]);
        assert_eq!(times.len(), MAX_PIECES + 1);
        for (k, t) in times.iter().enumerate() {
            assert!(close(*t, 2.0 * k as f32 / MAX_PIECES as f32), "{times:?}");
        }
    }
}
