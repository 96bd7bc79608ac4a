//! The animation step against a straightforward evaluation of glTF's rules in f64: a linear key
//! search per track, lerp, trigonometric short-path slerp and Hermite splines one track at a
//! time, T·R·S matrices and a parent-first product, with none of the sampler's shortcuts (key
//! cursors, shared timelines, four-lane groups, the slerp polynomial, SIMD dispatch). Every
//! clip of every sample model, played forward at 60 Hz past its end and then at scattered
//! times (at keys, between them, outside them): every node's world matrix and every joint's
//! palette matrix within 1e-6 of the model's size where every channel is at a key or outside
//! its keys, and 4e-6 between keys (where f32 interpolation, the slerp polynomial and rounding
//! down a chain of nodes add up); `world_scale` and `palette_scale` say what each column is
//! measured against.

mod common;
use glam::{DAffine3, DMat3, DQuat, DVec3, DVec4};
use marrow::anim::{Interpolation, Pose, Track};
use marrow::model::Model;

/// The track's value at `t`, by glTF 2.0 Appendix C, with `mix` for LINEAR and `finish` applied
/// to interpolated values (normalising rotations).
fn evaluate<T: Copy, V: Copy>(
    track: &Track<T>,
    times: &[f32],
    t: f32,
    widen: impl Fn(T) -> V,
    mix: impl Fn(V, V, f64) -> V,
    hermite: impl Fn([V; 4], [f64; 4]) -> V,
) -> V {
    let v = |i: usize| widen(track.values()[i]);
    let per = track.interpolation().values_per_key();
    let at = |k: usize| v(per * k + per / 2);
    let last = times.len() - 1;
    if t.is_nan() || t <= times[0] {
        return at(0);
    }
    if t >= times[last] {
        return at(last);
    }
    let k = times.iter().rposition(|&x| x <= t).unwrap();
    if times[k] == t {
        return at(k);
    }
    let dt = times[k + 1] as f64 - times[k] as f64;
    let u = (t as f64 - times[k] as f64) / dt;
    match track.interpolation() {
        Interpolation::Step => at(k),
        Interpolation::Linear => mix(at(k), at(k + 1), u),
        Interpolation::CubicSpline => {
            let (u2, u3) = (u * u, u * u * u);
            let h = [
                2.0 * u3 - 3.0 * u2 + 1.0,
                (u3 - 2.0 * u2 + u) * dt,
                -2.0 * u3 + 3.0 * u2,
                (u3 - u2) * dt,
            ];
            hermite([v(3 * k + 1), v(3 * k + 2), v(3 * k + 3), v(3 * k + 4)], h)
        }
    }
}

fn slerp(a: DVec4, b: DVec4, u: f64) -> DVec4 {
    let (mut b, mut d) = (b, a.dot(b));
    if d < 0.0 {
        (b, d) = (-b, -d);
    }
    let theta = d.min(1.0).acos();
    let (wa, wb) = if theta < 1e-9 {
        (1.0 - u, u)
    } else {
        (
            ((1.0 - u) * theta).sin() / theta.sin(),
            (u * theta).sin() / theta.sin(),
        )
    };
    (a * wa + b * wb).normalize()
}

/// Every node's world matrix at `t` of `clip`, in f64.
fn reference_worlds(model: &Model, clip: usize, t: f32) -> Vec<DAffine3> {
    let c = &model.clips[clip];
    let mut trs: Vec<(DVec3, DVec4, DVec3)> = model
        .skeleton
        .rest
        .iter()
        .map(|r| {
            let q = r.rotation;
            (
                r.translation.as_dvec3(),
                DVec4::new(q.x as f64, q.y as f64, q.z as f64, q.w as f64),
                r.scale.as_dvec3(),
            )
        })
        .collect();
    let times = |track: usize| c.timelines()[track].times();
    let vec3 = |track: &Track<glam::Vec3>| {
        evaluate(
            track,
            times(track.timeline()),
            t,
            |v| v.as_dvec3(),
            |a, b, u| a + (b - a) * u,
            |p, h| p[0] * h[0] + p[1] * h[1] + p[3] * h[2] + p[2] * h[3],
        )
    };
    for track in c.translations() {
        trs[track.node() as usize].0 = vec3(track);
    }
    for track in c.scales() {
        trs[track.node() as usize].2 = vec3(track);
    }
    for track in c.rotations() {
        let q = evaluate(
            track,
            times(track.timeline()),
            t,
            |q| DVec4::new(q.x as f64, q.y as f64, q.z as f64, q.w as f64),
            slerp,
            |p, h| {
                let q = p[0] * h[0] + p[1] * h[1] + p[3] * h[2] + p[2] * h[3];
                q.try_normalize().unwrap_or_else(|| slerp(p[0], p[3], 0.5))
            },
        );
        trs[track.node() as usize].1 = q;
    }
    let mut worlds: Vec<DAffine3> = Vec::with_capacity(trs.len());
    for (i, (t, q, s)) in trs.into_iter().enumerate() {
        let rotation = DMat3::from_quat(DQuat::from_xyzw(q.x, q.y, q.z, q.w));
        let local = DAffine3 {
            matrix3: rotation * DMat3::from_diagonal(s),
            translation: t,
        };
        let parent = model.skeleton.parents[i];
        worlds.push(if parent == marrow::anim::NO_PARENT {
            local
        } else {
            worlds[parent as usize] * local
        });
    }
    worlds
}

/// The largest difference of `got` from `want`, column by column, each divided by its
/// `scale`.
fn difference(got: glam::Mat4, want: DAffine3, scale: [f64; 4]) -> f64 {
    let got = got.as_dmat4();
    let want = [
        want.matrix3.x_axis,
        want.matrix3.y_axis,
        want.matrix3.z_axis,
        want.translation,
    ];
    (0..4)
        .map(|i| (got.col(i).truncate() - want[i]).abs().max_element() / scale[i])
        .fold(0.0, f64::max)
}

/// What a world matrix's columns are measured against: each axis its own length where that is
/// above 1 (it carries the node's scale, which a model converted between units makes large),
/// else 1; the translation the model's size.
fn world_scale(want: &DAffine3, size: f64) -> [f64; 4] {
    let own = |axis: DVec3| axis.length().max(1.0);
    [
        own(want.matrix3.x_axis),
        own(want.matrix3.y_axis),
        own(want.matrix3.z_axis),
        size,
    ]
}

/// What a palette matrix (world × inverse bind) is measured against: the magnitude of the terms
/// of the product, column by column, and at least 1 for an axis and the model's size for the
/// translation. Where an inverse bind matrix holds large values that the world matrix cancels
/// (a model converted between units), f32 rounding of the terms is what an f32 evaluation
/// can reach.
fn palette_scale(world: &DAffine3, inverse_bind: &DAffine3, size: f64) -> [f64; 4] {
    let m = glam::DMat3::from_cols(
        world.matrix3.x_axis.abs(),
        world.matrix3.y_axis.abs(),
        world.matrix3.z_axis.abs(),
    );
    let terms = |v: DVec3| (m * v.abs()).length();
    [
        terms(inverse_bind.matrix3.x_axis).max(1.0),
        terms(inverse_bind.matrix3.y_axis).max(1.0),
        terms(inverse_bind.matrix3.z_axis).max(1.0),
        (terms(inverse_bind.translation) + world.translation.length()).max(size),
    ]
}

/// True when `t` is a key time, or outside the keys, of every timeline of the clip.
fn at_keys(model: &Model, clip: usize, t: f32) -> bool {
    model.clips[clip].timelines().iter().all(|timeline| {
        let times = timeline.times();
        t.is_nan() || t <= times[0] || t >= timeline.end() || times.contains(&t)
    })
}

fn times_to_check(model: &Model, clip: usize) -> Vec<f32> {
    let c = &model.clips[clip];
    let duration = c.duration();
    // Forward at 60 Hz, then keys, midpoints and outside times in a scattered order.
    let mut times: Vec<f32> = (0..=(duration * 60.0 * 1.1) as usize + 2)
        .map(|i| i as f32 / 60.0)
        .collect();
    let mut scattered = vec![-1.0, duration + 1.0, f32::NAN];
    for timeline in c.timelines() {
        for pair in timeline.times().windows(2) {
            scattered.extend([
                pair[0],
                (pair[0] + pair[1]) * 0.5,
                pair[0] * 0.3 + pair[1] * 0.7,
            ]);
        }
    }
    let mut state = 12345u32;
    for i in (1..scattered.len()).rev() {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        scattered.swap(i, state as usize % (i + 1));
    }
    times.extend(scattered);
    times
}

#[test]
fn the_animation_step_matches_a_plain_f64_evaluation() {
    let mut checked = 0;
    for path in common::sample_models() {
        let model = marrow::import::load(&path).unwrap_or_else(|e| panic!("{e}"));
        for clip in 0..model.clips.len() {
            let times = times_to_check(&model, clip);
            let mut reference = Vec::with_capacity(times.len());
            let (mut lo, mut hi) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
            for &t in &times {
                let worlds = reference_worlds(&model, clip, t);
                for w in &worlds {
                    lo = lo.min(w.translation);
                    hi = hi.max(w.translation);
                }
                reference.push(worlds);
            }
            let size = (hi - lo).length().max(1e-3);
            let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
            let mut worst = (0.0, 0.0);
            for (&t, want) in times.iter().zip(&reference) {
                pose.evaluate(&model.skeleton, &model.skins, &model.clips, Some(clip), t);
                let tolerance = if at_keys(&model, clip, t) { 1e-6 } else { 4e-6 };
                for (i, (&got, want)) in pose.worlds().iter().zip(want).enumerate() {
                    let d = difference(glam::Mat4::from(got), *want, world_scale(want, size));
                    assert!(
                        d < tolerance,
                        "{}: clip {clip} at {t}: node {i} is {d} of the size off",
                        path.display()
                    );
                    worst.0 = f64::max(worst.0, d);
                }
                for (s, skin) in model.skins.iter().enumerate() {
                    for (j, (&joint, ibm)) in skin.joints.iter().zip(&skin.inverse_bind).enumerate()
                    {
                        let ibm = DAffine3 {
                            matrix3: glam::Mat3::from(ibm.matrix3).as_dmat3(),
                            translation: glam::Vec3::from(ibm.translation).as_dvec3(),
                        };
                        let world = want[joint as usize];
                        let scale = palette_scale(&world, &ibm, size);
                        let d = difference(pose.palette(s)[j], world * ibm, scale);
                        assert!(
                            d < tolerance,
                            "{}: clip {clip} at {t}: joint {j} of skin {s} is {d} of the size off",
                            path.display()
                        );
                        worst.1 = f64::max(worst.1, d);
                    }
                }
            }
            eprintln!(
                "{}: clip {clip}: {} times, worst world {:.2e}, palette {:.2e} of the size",
                path.display(),
                times.len(),
                worst.0,
                worst.1
            );
            checked += 1;
        }
    }
    assert!(checked >= 10, "only {checked} clips checked");
}

/// One pose driven through clip changes, runs of one clip, the rest pose and cross-fades,
/// against a fresh pose evaluated once at each step: a pose recomputes only what the playing
/// clip moves while it keeps playing, so whatever a step before left in its worlds and palettes
/// must not show. Equal bit for bit, since both run the same kernels on the same locals.
#[test]
fn what_a_clip_does_not_move_is_never_stale() {
    let mut runs = 0;
    for path in common::sample_models() {
        let model = marrow::import::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let (skeleton, skins, clips) = (&model.skeleton, &model.skins, &model.clips);
        let longest = clips.iter().map(|c| c.duration()).fold(0.0, f32::max);
        let mut pose = Pose::new(skeleton, skins, clips);
        let mut state = 2024u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            state >> 8
        };
        // clips.len() stands for the rest pose, clips.len() + 1 for a cross-fade.
        let mut what = 0;
        for step in 0..240 {
            if next() % 3 == 0 {
                what = next() as usize % (clips.len() + 2);
            }
            let t = (next() % 1000) as f32 / 1000.0 * 1.1 * longest;
            let mut fresh = Pose::new(skeleton, skins, clips);
            for p in [&mut pose, &mut fresh] {
                match what {
                    c if c < clips.len() => p.evaluate(skeleton, skins, clips, Some(c), t),
                    c if c == clips.len() => p.evaluate(skeleton, skins, clips, None, t),
                    _ => {
                        let last = clips.len().checked_sub(1);
                        let from = (clips.first().map(|_| 0), t);
                        p.evaluate_blend(skeleton, skins, clips, from, (last, 0.5 * t), 0.3)
                    }
                }
            }
            let at = || format!("{}: step {step} ({what}, {t} s)", path.display());
            assert_eq!(pose.locals(), fresh.locals(), "{}", at());
            assert_eq!(pose.worlds(), fresh.worlds(), "{}", at());
            for s in 0..skins.len() {
                assert_eq!(pose.palette(s), fresh.palette(s), "{}: skin {s}", at());
            }
            runs += usize::from(what < clips.len());
        }
    }
    assert!(runs > 1000, "only {runs} steps played a clip");
}
