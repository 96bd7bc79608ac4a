//! Animation core throughput: sample + local to world + palette per character, forward
//! playback, each character at its own time. Fox (24 joints) and the 1024-joint millipede from
//! `tools/make_millipede.py`, for 1, 100 and 1000 characters; throughput is counted in
//! joints, so criterion's time per element is the time per joint.
//!
//!   cargo bench --bench animation

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use marrow::anim::{sample, LoopMode, Playback, Pose, Transform};
use marrow::model::Model;
use std::hint::black_box;
use std::path::{Path, PathBuf};

fn millipede(joints: usize) -> PathBuf {
    let out = std::env::temp_dir().join(format!("marrow-bench-millipede-{joints}.glb"));
    if !out.exists() {
        let status = std::process::Command::new("python3")
            .args([
                "tools/make_millipede.py",
                "--joints",
                &joints.to_string(),
                "-o",
            ])
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .status()
            .expect("python3 runs tools/make_millipede.py");
        assert!(status.success(), "make_millipede.py failed");
    }
    out
}

struct Crowd {
    poses: Vec<Pose>,
    clocks: Vec<Playback>,
}

impl Crowd {
    fn new(model: &Model, clip: usize, n: usize) -> Self {
        let duration = model.clips[clip].duration();
        Crowd {
            poses: (0..n)
                .map(|_| Pose::new(&model.skeleton, &model.skins, &model.clips))
                .collect(),
            clocks: (0..n)
                .map(|i| {
                    let mut p = Playback::new(duration, LoopMode::Loop);
                    p.seek(i as f32 * 0.618_034 * duration);
                    p
                })
                .collect(),
        }
    }

    fn frame(&mut self, model: &Model, clip: usize) {
        for (pose, clock) in self.poses.iter_mut().zip(&mut self.clocks) {
            clock.advance(1.0 / 60.0);
            pose.evaluate(
                &model.skeleton,
                &model.skins,
                &model.clips,
                Some(clip),
                clock.clip_time(),
            );
        }
    }
}

fn models() -> Vec<(&'static str, Model, usize)> {
    let fox = marrow::import::load(Path::new("assets/Fox.glb")).unwrap();
    let walk = fox
        .clips
        .iter()
        .position(|c| c.name() == Some("Walk"))
        .unwrap();
    let milli = marrow::import::load(&millipede(1024)).unwrap();
    vec![("fox", fox, walk), ("millipede1024", milli, 0)]
}

fn pipeline(c: &mut Criterion) {
    for (name, model, clip) in models() {
        let joints = model.skins[0].joints.len();
        let mut group = c.benchmark_group(format!("pose/{name}"));
        for n in [1usize, 100, 1000] {
            let mut crowd = Crowd::new(&model, clip, n);
            group.throughput(Throughput::Elements((n * joints) as u64));
            group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
                b.iter(|| crowd.frame(&model, clip));
            });
            black_box(crowd.poses[0].palette(0));
        }
        group.finish();
    }
}

fn sampling(c: &mut Criterion) {
    for (name, model, clip) in models() {
        let joints = model.skins[0].joints.len();
        let mut group = c.benchmark_group(format!("sample/{name}"));
        group.throughput(Throughput::Elements(joints as u64));
        let mut cursor = marrow::anim::ClipCursor::new(&model.clips[clip]);
        let mut locals: Vec<Transform> = model.skeleton.rest.clone();
        let mut clock = Playback::new(model.clips[clip].duration(), LoopMode::Loop);
        group.bench_function("forward", |b| {
            b.iter(|| {
                clock.advance(1.0 / 60.0);
                sample(
                    &model.clips[clip],
                    clock.clip_time(),
                    &mut cursor,
                    &mut locals,
                );
            })
        });
        black_box(&locals);
        group.finish();
    }
}

criterion_group!(benches, pipeline, sampling);

fn stages(c: &mut Criterion) {
    for (name, model, _) in models() {
        let joints = model.skins[0].joints.len();
        let mut group = c.benchmark_group(format!("stages/{name}"));
        group.throughput(Throughput::Elements(joints as u64));
        let locals = model.skeleton.rest.clone();
        let mut worlds = vec![glam::Affine3A::IDENTITY; model.skeleton.len()];
        let mut out = vec![glam::Mat4::IDENTITY; joints];
        group.bench_function("local_to_world", |b| {
            b.iter(|| {
                marrow::anim::local_to_world(
                    &model.skeleton.parents,
                    black_box(&locals),
                    &mut worlds,
                )
            })
        });
        let skin = &model.skins[0];
        group.bench_function("palette", |b| {
            b.iter(|| {
                marrow::anim::palette(
                    &skin.joints,
                    &skin.inverse_bind,
                    black_box(&worlds),
                    &mut out,
                )
            })
        });
        group.finish();
    }
}

criterion_group!(stage_benches, stages);
criterion_main!(benches, stage_benches);
