//! Baked animation on the GPU: a crowd played from a palette bake (vertex and compute paths)
//! or a vertex bake, read back from the renderer's own shaders, equals exact sampling at the
//! bake's sample times and the CPU model of baked playback (`marrow::bake_error`) at every
//! time, within 1e-5 of the model's size, and stays within the reported error bound between
//! samples; with the validation layer on and no validation error. Bad `--animation` requests
//! are refused in one line.

mod common;
use common::*;
use marrow::bake_error::{bake_error, baked_positions};
use marrow::model::Model;
use marrow::render::{
    first_vertices, Animation, Overlays, SkinSetup, Skinning, Stage, OFFSCREEN_FORMAT,
};

/// Vertices in the renderer's shared vertex buffer: every primitive's.
fn vertex_total(model: &Model) -> usize {
    model
        .meshes
        .iter()
        .flat_map(|m| &m.primitives)
        .map(|p| p.vertex_count())
        .sum()
}

/// Where each mesh entry of a pose report (file node order, then primitives) starts in the
/// renderer's shared vertex buffer.
fn report_origins(model: &Model) -> Vec<usize> {
    let first = first_vertices(model);
    model
        .by_source()
        .iter()
        .filter_map(|&i| model.nodes[i as usize].mesh)
        .flat_map(|m| first[m as usize].iter().map(|&v| v as usize))
        .collect()
}

#[test]
fn baked_crowds_play_what_the_bake_holds() {
    let ctx = validated_context();
    let setups = [
        (Skinning::Vertex, Animation::Baked { fps: 30 }),
        (Skinning::Compute, Animation::Baked { fps: 30 }),
        (Skinning::Vertex, Animation::VertexBaked { fps: 30 }),
    ];
    // Skinned, skinned with morph targets, rigid nodes animated, morph targets alone.
    for path in [
        FOX,
        "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb",
        "tests/assets/MorphSkin.gltf",
        "tests/assets/BoxAnimated/glTF-Embedded/BoxAnimated.gltf",
        "tests/assets/SimpleMorph/glTF/SimpleMorph.gltf",
    ] {
        let model = marrow::import::load(std::path::Path::new(path)).unwrap();
        let origins = report_origins(&model);
        let total = vertex_total(&model);
        let clip = Some(0);
        let duration = model.clips[0].duration();
        let instances = 5;
        for (skinning, animation) in setups {
            let bound = bake_error(&model, animation);
            let size = bound.size.max(1e-6);
            let fps = animation.fps().unwrap() as f32;
            let mut stage = Stage::new(
                &ctx,
                OFFSCREEN_FORMAT,
                ash::vk::SampleCountFlags::TYPE_1,
                1,
                SkinSetup {
                    animation,
                    ..SkinSetup::new(skinning)
                },
            );
            stage
                .add(model.clone(), None, clip, instances, true)
                .unwrap();
            let samples = marrow::anim::BakeTimes::new(duration, fps);
            let last = samples.samples - 1;
            // Sample times (the end among them), then times between samples.
            let on = [0, last / 2, last].map(|k| (samples.time(k), true));
            let off = [0.37, 0.81].map(|f| (f * duration, false));
            for (t, at_sample) in on.into_iter().chain(off) {
                let actor = &mut stage.actors[0];
                actor.animate((clip, t), None);
                let crowd = actor.crowd;
                stage.prepare(0, Overlays::default(), None).unwrap();
                let gpu = stage.actors[0].read_back_positions(0, instances).unwrap();
                assert_eq!(gpu.len(), instances as usize * total);
                let mut compared = 0;
                for i in 0..instances {
                    let (c, time) = crowd.clip_time(&model, i as usize, (clip, t));
                    let baked = baked_positions(&model, animation, c, time);
                    let exact = baked_positions(&model, Animation::Exact, c, time);
                    for (m, (baked, exact)) in baked.iter().zip(&exact).enumerate() {
                        for (v, (b, e)) in baked.iter().zip(exact).enumerate() {
                            let g = gpu[i as usize * total + origins[m] + v];
                            if g.is_nan() {
                                continue; // a vertex no triangle uses is never shaded
                            }
                            let g = g - crowd.offset(i);
                            let what = format!(
                                "{path} {skinning:?} {animation} t {t} instance {i} vertex {v}"
                            );
                            assert!(g.distance(*b) <= 1e-5 * size, "{what}: gpu {g} bake {b}");
                            if i == 0 && at_sample {
                                assert!(g.distance(*e) <= 1e-5 * size, "{what}: exact {e}");
                            }
                            assert!(
                                g.distance(*e) <= bound.largest + 1e-5 * size,
                                "{what}: {} from exact, bound {}",
                                g.distance(*e),
                                bound.largest
                            );
                            compared += 1;
                        }
                    }
                }
                assert!(compared > 0, "{path}: nothing drawn");
            }
        }
    }
    assert_eq!(ctx.validation_errors(), 0);
}

/// A palette bake of dual quaternions plays, on the vertex and compute paths, the exact
/// dual-quaternion pose at each sample time, whatever sign each joint was stored with.
#[test]
fn dual_quaternion_bakes_play_exact_poses_at_their_samples() {
    use marrow::anim::SkinningMethod;
    let ctx = validated_context();
    let model = marrow::import::load(std::path::Path::new(FOX)).unwrap();
    let origins = report_origins(&model);
    let total = vertex_total(&model);
    let size = bake_error(&model, Animation::Baked { fps: 15 }).size;
    let clip = Some(0);
    let samples = marrow::anim::BakeTimes::new(model.clips[0].duration(), 15.0);
    for skinning in [Skinning::Vertex, Skinning::Compute] {
        let mut stage = Stage::new(
            &ctx,
            OFFSCREEN_FORMAT,
            ash::vk::SampleCountFlags::TYPE_1,
            1,
            SkinSetup {
                skinning,
                method: SkinningMethod::DualQuaternion,
                animation: Animation::Baked { fps: 15 },
            },
        );
        stage.add(model.clone(), None, clip, 1, false).unwrap();
        for k in 0..samples.samples {
            let t = samples.time(k);
            stage.actors[0].animate((clip, t), None);
            stage.prepare(0, Overlays::default(), None).unwrap();
            let gpu = stage.actors[0].read_back_positions(0, 1).unwrap();
            let exact =
                marrow::evaluate::cpu_pose_by(&model, clip, t, SkinningMethod::DualQuaternion);
            let mut compared = 0;
            for (m, mesh) in exact.meshes.iter().enumerate() {
                for (v, e) in mesh.positions.iter().enumerate() {
                    let g = gpu[origins[m] + v];
                    if g.is_nan() {
                        continue; // a vertex no triangle uses is never shaded
                    }
                    let e = glam::Vec3::from(*e);
                    assert!(
                        g.distance(e) <= 1e-5 * size,
                        "{skinning:?} sample {k} vertex {v}: gpu {g} exact {e}"
                    );
                    compared += 1;
                }
            }
            assert_eq!(compared, total, "{skinning:?} sample {k}");
        }
    }
    assert_eq!(ctx.validation_errors(), 0);
}

/// A palette bake's pass gives every instance the frame draws the palette of its own clip time
/// (the bake's two samples around it mixed as `lerp_rows` mixes them), where exact animation's
/// upload puts that instance's palette, and mixes only those: on a frame that culls part of a
/// mixed-clip crowd, drawn instances hold the new clock's palettes and the others the last
/// frame's, on the vertex and compute paths.
#[test]
fn the_mix_pass_writes_each_drawn_instance_its_own_palette() {
    use glam::Vec4;
    use marrow::anim::{lerp_rows, BakeTimes, Pose};
    use marrow::render::{outside_view, Camera, Framing, JointForm};
    let ctx = validated_context();
    let model = marrow::import::load(std::path::Path::new(FOX)).unwrap();
    let fps = 30;
    let clip = Some(0);
    let instances = 25;
    // Fox: one skin and nothing else in its palette, one entry of three rows per joint.
    let joints = model.skins[0].joints.len();
    // The palette of every instance at `t` as the CPU mixes the bake's samples.
    let expected = |crowd: &marrow::render::Crowd, t: f32| -> Vec<Vec<Vec4>> {
        let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
        let mut sample = |c: Option<usize>, time: f32| -> Vec<Vec4> {
            pose.evaluate(&model.skeleton, &model.skins, &model.clips, c, time);
            let mut entries = vec![[Vec4::ZERO; 3]; joints];
            for (m, entry) in pose.palette(0).iter().zip(&mut entries) {
                JointForm::Matrix.write(m, std::slice::from_mut(entry));
            }
            entries.into_iter().flatten().collect()
        };
        (0..instances as usize)
            .map(|i| {
                let (c, time) = crowd.clip_time(&model, i, (clip, t));
                let times = BakeTimes::new(model.clips[c.unwrap()].duration(), fps as f32);
                let at = times.locate(time);
                let (a, b) = (sample(c, times.time(at.a)), sample(c, times.time(at.b)));
                let mut mixed = vec![Vec4::ZERO; a.len()];
                lerp_rows(&a, &b, at.fraction, &mut mixed);
                mixed
            })
            .collect()
    };
    let close = |gpu: &[Vec4], cpu: &[Vec4]| {
        gpu.iter()
            .zip(cpu)
            .all(|(g, c)| g.abs_diff_eq(*c, 1e-5 * (1.0 + c.abs().max_element())))
    };
    for skinning in [Skinning::Vertex, Skinning::Compute] {
        let mut stage = Stage::new(
            &ctx,
            OFFSCREEN_FORMAT,
            ash::vk::SampleCountFlags::TYPE_1,
            1,
            SkinSetup {
                animation: Animation::Baked { fps },
                ..SkinSetup::new(skinning)
            },
        );
        stage
            .add(model.clone(), None, clip, instances, true)
            .unwrap();
        assert_eq!(stage.actors[0].palette_entries(), joints);
        let crowd = stage.actors[0].crowd;
        let duration = model.clips[0].duration();
        // Every instance drawn, then a later time with the crowd's edges out of view.
        let (t1, t2) = (0.37 * duration, 0.81 * duration);
        stage.actors[0].animate((clip, t1), None);
        stage.prepare(0, Overlays::default(), None).unwrap();
        let first = stage.actors[0].read_back_palettes(0).unwrap();
        let first: Vec<Vec4> = first.into_iter().flatten().collect();
        let at_t1 = expected(&crowd, t1);
        let rows = 3 * joints;
        for (i, cpu) in at_t1.iter().enumerate() {
            let gpu = &first[i * rows..(i + 1) * rows];
            assert!(close(gpu, cpu), "{skinning:?} instance {i} at {t1}");
        }
        let whole: Camera = Framing::default().camera(&stage.world_points(), 4.0 / 3.0);
        let camera = Camera {
            distance: whole.distance * 0.45,
            ..whole
        }
        .shot();
        let view_proj = camera.view_projection(4.0 / 3.0);
        stage.actors[0].animate((clip, t2), None);
        stage
            .prepare(0, Overlays::default(), Some(view_proj))
            .unwrap();
        let actor = &stage.actors[0];
        let clip_from_model = view_proj * actor.model_to_world();
        let drawn: Vec<usize> = (0..instances)
            .filter(|&i| {
                let placed = actor.instance_bounds[i as usize].offset(crowd.offset(i));
                !outside_view(&clip_from_model, &placed)
            })
            .map(|i| i as usize)
            .collect();
        assert_eq!(drawn.len() as u32, actor.drawn);
        assert!(
            !drawn.is_empty() && drawn != (0..drawn.len()).collect::<Vec<_>>(),
            "{skinning:?}: the drawn instances are not the first ones: {drawn:?}"
        );
        let second = actor.read_back_palettes(0).unwrap();
        let second: Vec<Vec4> = second.into_iter().flatten().collect();
        let at_t2 = expected(&crowd, t2);
        for i in 0..instances as usize {
            let gpu = &second[i * rows..(i + 1) * rows];
            let (cpu, when) = match drawn.contains(&i) {
                true => (&at_t2[i], t2),
                false => (&at_t1[i], t1),
            };
            assert!(
                close(gpu, cpu),
                "{skinning:?} instance {i}: not its palette at {when}"
            );
            assert!(!close(&at_t1[i], &at_t2[i]), "instance {i} moves");
        }
    }
    assert_eq!(ctx.validation_errors(), 0);
}

/// The CPU's animation step is skipped: a baked crowd's poses are not touched by animating it.
#[test]
fn baked_crowds_pose_nothing_on_the_cpu() {
    let ctx = validated_context();
    let model = marrow::import::load(std::path::Path::new(FOX)).unwrap();
    let mut stage = Stage::new(
        &ctx,
        OFFSCREEN_FORMAT,
        ash::vk::SampleCountFlags::TYPE_1,
        1,
        SkinSetup {
            animation: Animation::Baked { fps: 60 },
            ..SkinSetup::new(Skinning::Vertex)
        },
    );
    stage.add(model.clone(), None, Some(1), 100, false).unwrap();
    let actor = &mut stage.actors[0];
    let times = actor.animate((Some(1), 0.3), None);
    assert_eq!(
        times.sample + times.hierarchy + times.palette,
        Default::default()
    );
    let rest = actor.pose().worlds().to_vec();
    assert!(actor
        .pose()
        .worlds()
        .iter()
        .all(|w| *w == glam::Affine3A::IDENTITY));
    // Posed on request, for what reads the first instance's pose.
    actor.pose_first();
    assert_ne!(actor.pose().worlds(), &rest[..]);
    let exact = marrow::evaluate::cpu_pose(&model, Some(1), 0.3);
    let node = model.nodes.iter().position(|n| n.source == 5).unwrap();
    let world = glam::Mat4::from(actor.pose().worlds()[node]).to_cols_array();
    for (a, b) in world.iter().zip(&exact.nodes[5].world) {
        assert!((a - b).abs() < 1e-5);
    }
    assert_eq!(ctx.validation_errors(), 0);
}

fn assert_one_line(o: &std::process::Output, code: i32, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for n in needles {
        assert!(err.contains(n), "{n}: {err}");
    }
}

#[test]
fn bad_animation_requests_are_one_line() {
    let out = std::env::temp_dir().join(format!("marrow-baked-{}", std::process::id()));
    let out = out.to_str().unwrap();
    for (value, needle) in [
        ("bakd", "give exact, baked[=FPS] or vertex-baked[=FPS]"),
        ("baked=0", "from 1 to 1000"),
        ("vertex-baked=fast", "from 1 to 1000"),
        ("exact=30", "give exact"),
    ] {
        for command in ["capture", "bench", "view"] {
            let o = marrow(&[command, "--animation", value]);
            assert_one_line(&o, 2, &[value, needle]);
        }
    }
    let capture = |args: &[&str]| {
        marrow(
            &[
                &["capture", "--frames", "1", "--size", "32x32", "--out", out][..],
                args,
            ]
            .concat(),
        )
    };
    let o = marrow(&[
        "bench",
        "--animation",
        "vertex-baked",
        "--skinning",
        "compute",
    ]);
    assert_one_line(&o, 1, &["vertex-baked=60", "--skinning vertex"]);
    let o = capture(&["--animation", "vertex-baked", "--skinning", "compute"]);
    assert_one_line(&o, 1, &["vertex-baked=60", "--skinning vertex"]);
    let o = capture(&["--animation", "baked", "--skinning", "none"]);
    assert_one_line(&o, 1, &["baked=60", "bind pose"]);
    // Fox's three clips at 1000 vertex samples a second: about 300 MiB.
    let o = capture(&["--animation", "vertex-baked=1000"]);
    assert_one_line(&o, 1, &["Fox.glb", "MiB", "cap of 256 MiB"]);
    // Each vertex has one place in a vertex bake; InterpolationTest draws one cube nine times.
    let model = "tests/assets/InterpolationTest/glTF-Binary/InterpolationTest.glb";
    let o = capture(&[model, "--animation", "vertex-baked"]);
    assert_one_line(
        &o,
        1,
        &[
            "InterpolationTest.glb",
            "more than one node",
            "--animation baked",
        ],
    );
    let _ = std::fs::remove_dir_all(out);
}

/// `inspect --bake` reports both bakes' memory and errors per rate, the errors shrinking as the
/// rate grows and matching the library's search.
#[test]
fn inspect_reports_the_bakes_cost() {
    let o = marrow(&["inspect", FOX, "--bake", "15,60", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let bakes = r["bakes"].as_array().unwrap();
    assert_eq!(bakes.len(), 2);
    let model = marrow::import::load(std::path::Path::new(FOX)).unwrap();
    for (b, fps) in bakes.iter().zip([15, 60]) {
        assert_eq!(b["fps"], fps);
        let palette = Animation::Baked { fps };
        let bytes = b["palettes"]["bytes"].as_u64().unwrap();
        assert_eq!(
            bytes,
            marrow::render::bake_bytes(&model, palette, marrow::render::JointForm::Matrix)
        );
        let vertex_bytes = b["vertices"]["bytes"].as_u64().unwrap();
        assert!(vertex_bytes > 10 * bytes, "{vertex_bytes} {bytes}");
        let error = b["palettes"]["largest_error"].as_f64().unwrap() as f32;
        assert_eq!(error, bake_error(&model, palette).largest);
    }
    let e = |i: usize| bakes[i]["palettes"]["relative_error"].as_f64().unwrap();
    assert!(e(1) < e(0) && e(0) < 0.1, "{} {}", e(0), e(1));
    let o = marrow(&["inspect", FOX, "--bake", "30"]);
    let text = stdout(&o);
    assert!(
        text.contains("palette KiB") && text.lines().count() == 3,
        "{text}"
    );
}
