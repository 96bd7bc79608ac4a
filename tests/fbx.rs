//! FBX import: the characters `tools/make_fbx.py` exported from the repo's glTF files pose like
//! their sources; the baked clips stay close to ufbx's own evaluation between their samples;
//! the ASCII file made from a binary one reads the same; every command takes a `.fbx`.

mod common;
use common::*;
use glam::{Mat3, Mat4, Vec3};
use marrow::evaluate::{cpu_pose, PoseReport};
use marrow::model::Model;
use serde_json::Value;

fn load(relative: &str) -> Model {
    let path = if relative.starts_with("assets/") {
        relative.into()
    } else {
        asset(relative)
    };
    marrow::import::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Each exported file beside its glTF source.
const TWINS: [(&str, &str); 6] = [
    ("Fox/FBX/Fox.fbx", "assets/Fox.glb"),
    (
        "CesiumMan/FBX/CesiumMan.fbx",
        "CesiumMan/glTF-Binary/CesiumMan.glb",
    ),
    (
        "RiggedSimple/FBX/RiggedSimple.fbx",
        "RiggedSimple/glTF-Binary/RiggedSimple.glb",
    ),
    (
        "RiggedFigure/FBX/RiggedFigure.fbx",
        "RiggedFigure/glTF-Binary/RiggedFigure.glb",
    ),
    (
        "SimpleMorph/FBX/SimpleMorph.fbx",
        "SimpleMorph/glTF/SimpleMorph.gltf",
    ),
    ("MorphSkin.fbx", "MorphSkin.gltf"),
];

fn positions(report: &PoseReport) -> Vec<Vec3> {
    report
        .meshes
        .iter()
        .flat_map(|m| m.positions.iter().map(|p| Vec3::from(*p)))
        .collect()
}

/// The diagonal of the rest pose's bounds.
fn size(model: &Model) -> f32 {
    let rest = positions(&cpu_pose(model, None, 0.0));
    let (lo, hi) = rest
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), &p| (a.min(p), b.max(p)));
    (hi - lo).length()
}

/// The FBX clip made from glTF clip `c`: the same name, or Blender's `Anim_<c>` for an
/// unnamed one.
fn twin_clip(fbx: &Model, gltf: &Model, c: usize) -> usize {
    let name = gltf.clips[c]
        .name()
        .map_or(format!("Anim_{c}"), str::to_string);
    fbx.clips
        .iter()
        .position(|k| k.name() == Some(&name))
        .unwrap_or_else(|| panic!("{}: no clip {name}", fbx.name))
}

/// For each FBX vertex, the glTF vertex nearest to it in the rest pose.
fn vertex_map(fbx: &[Vec3], gltf: &[Vec3]) -> Vec<usize> {
    fbx.iter()
        .map(|p| {
            (0..gltf.len())
                .min_by(|&a, &b| p.distance(gltf[a]).total_cmp(&p.distance(gltf[b])))
                .unwrap()
        })
        .collect()
}

#[test]
fn exported_characters_pose_like_their_gltf_sources() {
    for (fbx_path, gltf_path) in TWINS {
        let (fbx, gltf) = (load(fbx_path), load(gltf_path));
        let size = size(&gltf);
        // Blender writes the pose of the frame it exports at as the FBX rest, so vertices are
        // matched in the first clip's first pose.
        let first = |m: &Model| {
            m.clips.first().map_or(0.0, |c| {
                c.timelines()
                    .iter()
                    .map(|t| t.times()[0])
                    .fold(f32::MAX, f32::min)
            })
        };
        let t0 = first(&gltf);
        let clip0 = (!gltf.clips.is_empty()).then_some(0);
        let rest_f = positions(&cpu_pose(
            &fbx,
            clip0.map(|_| twin_clip(&fbx, &gltf, 0)),
            t0,
        ));
        let rest_g = positions(&cpu_pose(&gltf, clip0, t0));
        let map = vertex_map(&rest_f, &rest_g);
        // The meshes are the same surface: every FBX vertex is a glTF vertex.
        for (f, &g) in rest_f.iter().zip(&map) {
            let err = f.distance(rest_g[g]) / size;
            assert!(
                err < 1e-4,
                "{fbx_path}: vertex {f} is {err} of the size from the glTF's"
            );
        }
        let joints: Vec<String> = gltf
            .skins
            .iter()
            .flat_map(|s| s.joints.iter())
            .filter_map(|&j| gltf.nodes[j as usize].name.clone())
            .collect();
        let mut worst = (0.0f32, 0.0f32);
        let mut between_frames = 0.0f32;
        for c in 0..gltf.clips.len() {
            let fc = twin_clip(&fbx, &gltf, c);
            let clip = &gltf.clips[c];
            let mut times: Vec<f32> = clip
                .timelines()
                .iter()
                .flat_map(|t| t.times().iter().copied())
                .collect();
            times.sort_by(f32::total_cmp);
            times.dedup();
            // Between its keys a channel is interpolated, by Blender as it imported the curve
            // (quaternions component by component, cubic splines as Béziers), not as glTF does:
            // each quantity is compared where its own channels have keys.
            let keyed = |t: f32, tracks: &[usize]| {
                tracks.iter().all(|&k| {
                    clip.timelines()[k]
                        .times()
                        .iter()
                        .any(|&x| (x - t).abs() < 1e-6)
                })
            };
            let joint_timelines: Vec<usize> = clip
                .translations()
                .iter()
                .map(|k| k.timeline())
                .chain(clip.rotations().iter().map(|k| k.timeline()))
                .chain(clip.scales().iter().map(|k| k.timeline()))
                .collect();
            let weight_timelines: Vec<usize> =
                clip.weights().iter().map(|k| k.timeline()).collect();
            for t in times {
                // Blender bakes whole frames at 24 per second: a key between two frames is
                // only approximated (Fox's Run keys frames 20.8 to 27.8).
                let on_grid = (t * 24.0 - (t * 24.0).round()).abs() < 1e-3;
                let (a, b) = (cpu_pose(&fbx, Some(fc), t), cpu_pose(&gltf, Some(c), t));
                let joints_keyed = keyed(t, &joint_timelines);
                let weights_keyed = keyed(t, &weight_timelines);
                if weights_keyed {
                    for (na, nb) in a
                        .nodes
                        .iter()
                        .filter(|n| !n.weights.is_empty())
                        .zip(b.nodes.iter().filter(|n| !n.weights.is_empty()))
                    {
                        for (x, y) in na.weights.iter().zip(&nb.weights) {
                            assert!(
                                (x - y).abs() < 1e-4,
                                "{fbx_path} clip {c} t {t}: weight {x}, not {y}"
                            );
                        }
                    }
                }
                for joint in joints.iter().filter(|_| joints_keyed) {
                    let at = |r: &PoseReport| {
                        let n = r
                            .nodes
                            .iter()
                            .find(|n| n.name.as_deref() == Some(joint))
                            .unwrap_or_else(|| panic!("{fbx_path}: no joint {joint}"));
                        Vec3::new(n.world[12], n.world[13], n.world[14])
                    };
                    let err = at(&a).distance(at(&b)) / size;
                    if on_grid {
                        worst.0 = worst.0.max(err);
                        assert!(
                            err < 1e-4,
                            "{fbx_path} clip {c} t {t}: {joint} is {err} off"
                        );
                    } else {
                        between_frames = between_frames.max(err);
                    }
                }
                if !(joints_keyed && weights_keyed) {
                    continue;
                }
                let (pa, pb) = (positions(&a), positions(&b));
                for (i, &g) in map.iter().enumerate() {
                    let err = pa[i].distance(pb[g]) / size;
                    if on_grid {
                        worst.1 = worst.1.max(err);
                        assert!(
                            err < 1e-4,
                            "{fbx_path} clip {c} t {t}: vertex {i} is {err} off"
                        );
                    } else {
                        between_frames = between_frames.max(err);
                    }
                }
            }
        }
        println!(
            "{fbx_path}: at the source's keys, joints within {:.2e} and vertices within {:.2e} \
             of the size; keys between exported frames within {between_frames:.2e}",
            worst.0, worst.1
        );
    }
}

/// The options `src/import/fbx` loads with, so ufbx's own evaluation sees the same scene.
fn ufbx_scene(relative: &str) -> ufbx::SceneRoot {
    let bytes = std::fs::read(asset(relative)).unwrap();
    let opts = ufbx::LoadOpts {
        target_axes: ufbx::CoordinateAxes::right_handed_y_up(),
        target_unit_meters: 1.0,
        space_conversion: ufbx::SpaceConversion::ModifyGeometry,
        geometry_transform_handling: ufbx::GeometryTransformHandling::ModifyGeometry,
        inherit_mode_handling: ufbx::InheritModeHandling::Compensate,
        file_format: ufbx::FileFormat::Fbx,
        ..Default::default()
    };
    ufbx::load_memory(&bytes, opts).unwrap()
}

fn mat(m: &ufbx::Matrix) -> Mat4 {
    Mat4::from_cols_array(&[
        m.m00 as f32,
        m.m10 as f32,
        m.m20 as f32,
        0.0,
        m.m01 as f32,
        m.m11 as f32,
        m.m21 as f32,
        0.0,
        m.m02 as f32,
        m.m12 as f32,
        m.m22 as f32,
        0.0,
        m.m03 as f32,
        m.m13 as f32,
        m.m23 as f32,
        1.0,
    ])
}

#[test]
fn baked_clips_stay_within_1e_4_of_ufbx_between_their_samples() {
    for (fbx_path, _) in TWINS {
        let model = load(fbx_path);
        let scene = ufbx_scene(fbx_path);
        let size = size(&model);
        let mut worst = 0.0f32;
        for (c, stack) in scene.anim_stacks.iter().enumerate() {
            let clip = &model.clips[c];
            assert_eq!(clip.name(), Some(&*stack.element.name));
            // Times that fall between 60 Hz samples and between 24 Hz keys.
            let steps = (clip.duration() / 0.0137).ceil() as usize;
            for k in 0..=steps {
                let t = (k as f32 * 0.0137).min(clip.duration());
                let ours = cpu_pose(&model, Some(c), t);
                let theirs = ufbx::evaluate_scene(
                    &scene,
                    &stack.anim,
                    stack.anim.time_begin + t as f64,
                    Default::default(),
                )
                .unwrap();
                for (i, node) in theirs.nodes.iter().enumerate() {
                    let m = mat(&node.node_to_world);
                    let w = Mat4::from_cols_array(&ours.nodes[i].world);
                    // A node's error is how far it moves a point of the model: its origin's
                    // offset plus its basis's error on a point one model size away.
                    let basis =
                        (Mat3::from_mat4(w) - Mat3::from_mat4(m)) * Mat3::from_mat4(m).inverse();
                    let turn = [basis.x_axis, basis.y_axis, basis.z_axis]
                        .iter()
                        .map(|v| v.length())
                        .fold(0.0, f32::max);
                    let err = (m.w_axis - w.w_axis).truncate().length() / size + turn;
                    worst = worst.max(err);
                    assert!(
                        err < 1e-4,
                        "{fbx_path} {} t {t}: node {i} is {err} off",
                        clip.name().unwrap()
                    );
                }
                for node in theirs.nodes.iter() {
                    let Some(mesh) = node.mesh.as_ref() else {
                        continue;
                    };
                    let targets: Vec<f32> = mesh
                        .blend_deformers
                        .iter()
                        .flat_map(|d| d.channels.iter().map(|ch| ch.weight as f32))
                        .collect();
                    let ours = &ours.nodes[node.element.typed_id as usize].weights;
                    for (a, b) in ours.iter().zip(&targets) {
                        assert!(
                            (a - b).abs() < 1e-4,
                            "{fbx_path} t {t}: weight {a}, ufbx {b}"
                        );
                    }
                }
            }
        }
        println!("{fbx_path}: within {worst:.2e} of ufbx's evaluation between samples");
    }
}

#[test]
fn the_ascii_file_reads_like_its_binary_source() {
    let binary = load("RiggedSimple/FBX/RiggedSimple.fbx");
    let ascii = load("RiggedSimple/FBX/RiggedSimple_ascii.fbx");
    assert!(binary.nodes == ascii.nodes && binary.skeleton.parents == ascii.skeleton.parents);
    assert!(binary.materials == ascii.materials);
    assert_eq!(binary.clips.len(), ascii.clips.len());
    let (a, b) = (
        &binary.meshes[0].primitives[0],
        &ascii.meshes[0].primitives[0],
    );
    assert!(a.indices == b.indices && a.influences == b.influences);
    // ASCII numbers are decimal: the same values within their last digits.
    let size = size(&binary);
    for t in [0.0, 0.3, 1.01, 2.0] {
        let (p, q) = (cpu_pose(&binary, Some(0), t), cpu_pose(&ascii, Some(0), t));
        for (x, y) in positions(&p).iter().zip(&positions(&q)) {
            assert!(x.distance(*y) / size < 1e-6, "t {t}: {x} and {y}");
        }
    }
}

#[test]
fn inspect_lists_the_same_joints_and_clips_as_for_the_gltf() {
    for (fbx_path, gltf_path) in TWINS {
        let json = |p: &str| -> Value {
            let path = if p.starts_with("assets/") {
                p.into()
            } else {
                asset(p)
            };
            let out = marrow(&["inspect", path.to_str().unwrap(), "--json"]);
            assert!(out.status.success(), "{p}: {}", stderr(&out));
            serde_json::from_str(&stdout(&out)).unwrap()
        };
        let (f, g) = (json(fbx_path), json(gltf_path));
        let joints = |v: &Value| {
            let mut names: Vec<String> = v["nodes"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|n| n["joint"] == true)
                .map(|n| n["name"].as_str().unwrap().to_string())
                .collect();
            names.sort();
            names
        };
        assert_eq!(joints(&f), joints(&g), "{fbx_path}");
        let clips = |v: &Value| -> Vec<String> {
            v["clips"]
                .as_array()
                .unwrap()
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    c["name"]
                        .as_str()
                        .map_or(format!("Anim_{i}"), str::to_string)
                })
                .collect()
        };
        assert_eq!(clips(&f), clips(&g), "{fbx_path}");
    }
}

#[test]
fn materials_targets_and_textures_come_through() {
    let fox = load("Fox/FBX/Fox.fbx");
    let glb = load("assets/Fox.glb");
    let texture = fox.materials[0]
        .base_color_texture
        .expect("the fox's texture");
    let image = &fox.images[fox.textures[texture.texture as usize].image as usize];
    assert!(matches!(
        image.source,
        marrow::model::ImageSource::Embedded(_)
    ));
    let (ours, theirs) = (
        image.pixels.as_ref().unwrap(),
        glb.images[0].pixels.as_ref().unwrap(),
    );
    assert_eq!((ours.width, ours.height), (theirs.width, theirs.height));
    assert_eq!(ours.rgba, theirs.rgba);

    let simple = load("RiggedSimple/FBX/RiggedSimple.fbx");
    let source = load("RiggedSimple/glTF-Binary/RiggedSimple.glb");
    assert!(simple.materials[0]
        .base_color
        .abs_diff_eq(source.materials[0].base_color, 1e-6));

    let morph = load("MorphSkin.fbx");
    let source = load("MorphSkin.gltf");
    assert_eq!(morph.meshes[0].target_names, source.meshes[0].target_names);
    assert!(morph.meshes[0].primitives[0].morph_targets[0]
        .normals
        .is_some());
}

#[test]
fn the_content_decides_and_a_name_only_breaks_ties() {
    let dir = scratch("fbx-names");
    // A GLB named .fbx is still glTF; an FBX named .glb is still FBX.
    let glb = dir.join("fox.fbx");
    std::fs::copy(FOX, &glb).unwrap();
    assert_eq!(marrow::import::load(&glb).unwrap().nodes.len(), 26);
    let fbx = dir.join("simple.glb");
    std::fs::copy(asset("RiggedSimple/FBX/RiggedSimple.fbx"), &fbx).unwrap();
    assert_eq!(marrow::import::load(&fbx).unwrap().skins.len(), 1);
    // ASCII FBX without its opening comment is known by its name alone.
    let ascii = std::fs::read_to_string(asset("RiggedSimple/FBX/RiggedSimple_ascii.fbx")).unwrap();
    let body = &ascii[ascii.find("FBXHeaderExtension").unwrap()..];
    let bare = format!("\n\nCreator: \"marrow\"\n{body}");
    let named = dir.join("bare.fbx");
    std::fs::write(&named, &bare).unwrap();
    assert_eq!(marrow::import::load(&named).unwrap().skins.len(), 1);
}

#[test]
fn every_command_takes_an_fbx() {
    let fbx = asset("Fox/FBX/Fox.fbx");
    let path = fbx.to_str().unwrap();
    let out = marrow(&["pose", path, "--clip", "Walk", "--time", "0.3"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let dir = scratch("fbx-capture");
    let out = marrow(&[
        "capture",
        path,
        "--clip",
        "Run",
        "--time",
        "0.5",
        "--size",
        "64x48",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(dir.join("frame_0000.png").exists());
}

/// Import time of each FBX file against its glTF source, alternating the two, medians of 21
/// loads each (docs/PERFORMANCE.md): `cargo test --release --test fbx -- --ignored --nocapture`.
#[test]
#[ignore = "a measurement, not a check"]
fn import_time_against_the_gltf_twins() {
    let path = |p: &str| -> std::path::PathBuf {
        if p.starts_with("assets/") {
            p.into()
        } else {
            asset(p)
        }
    };
    for (fbx, gltf) in TWINS {
        let (f, g) = (path(fbx), path(gltf));
        let (mut tf, mut tg) = (Vec::new(), Vec::new());
        for _ in 0..21 {
            let t = std::time::Instant::now();
            marrow::import::load(&f).unwrap();
            tf.push(t.elapsed().as_secs_f64() * 1e3);
            let t = std::time::Instant::now();
            marrow::import::load(&g).unwrap();
            tg.push(t.elapsed().as_secs_f64() * 1e3);
        }
        tf.sort_by(f64::total_cmp);
        tg.sort_by(f64::total_cmp);
        println!(
            "| {fbx} | {:.1} ms | {gltf} | {:.1} ms | {:.1}× |",
            tf[10],
            tg[10],
            tf[10] / tg[10]
        );
    }
}

#[test]
fn clips_from_an_animation_file_join_the_character_by_name() {
    // RiggedSimple_anim.fbx is the armature alone, its bones renamed mixamorig:Bone, … as
    // Mixamo names them.
    let anim = load("RiggedSimple/FBX/RiggedSimple_anim.fbx");
    assert!(anim.meshes.is_empty());
    let mut character = load("RiggedSimple/FBX/RiggedSimple.fbx");
    let warnings = marrow::import::add_clips(&mut character, &anim, "anim.fbx").unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(character.clips.len(), 2);
    for t in [0.0, 0.5, 1.3, 2.0] {
        let (a, b) = (
            cpu_pose(&character, Some(1), t),
            cpu_pose(&character, Some(0), t),
        );
        assert_eq!(positions(&a), positions(&b), "t {t}");
    }

    // Nodes the clip animates that the character lacks are left out, named in one warning…
    let mut renamed = load("RiggedSimple/FBX/RiggedSimple.fbx");
    let bone = |m: &Model, name: &str| {
        m.nodes
            .iter()
            .position(|n| n.name.as_deref() == Some(name))
            .unwrap()
    };
    let i = bone(&renamed, "Bone.001");
    renamed.nodes[i].name = Some("Tip".into());
    let warnings = marrow::import::add_clips(&mut renamed, &anim, "anim.fbx").unwrap();
    assert_eq!(warnings.len(), 1);
    assert!(
        warnings[0].starts_with("anim.fbx: clip 'Anim_0': 1 animated nodes match nothing")
            && warnings[0].ends_with(": mixamorig:Bone.001"),
        "{}",
        warnings[0]
    );
    assert_eq!(renamed.clips[1].channels().len(), 9);
    // …and a clip most of whose nodes match nothing is refused, the model unchanged.
    for name in ["Bone", "Armature"] {
        let i = bone(&renamed, name);
        renamed.nodes[i].name = Some(format!("Other{name}"));
    }
    let before = renamed.clips.len();
    let e = marrow::import::add_clips(&mut renamed, &anim, "anim.fbx").unwrap_err();
    assert_eq!(
        e.to_string(),
        "anim.fbx: clip 'Anim_0': only 1 of its 4 animated nodes match RiggedSimple.fbx's nodes \
         by name; its skeleton does not fit"
    );
    assert_eq!(renamed.clips.len(), before);
}

#[test]
fn clips_joins_pose_capture_and_bench() {
    let character = asset("RiggedSimple/FBX/RiggedSimple.fbx");
    let anim = asset("RiggedSimple/FBX/RiggedSimple_anim.fbx");
    let (c, a) = (character.to_str().unwrap(), anim.to_str().unwrap());
    let out = marrow(&["pose", c, "--clips", a, "--clip", "1", "--time", "0.5"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains("clip Anim_0"));
    let dir = scratch("clips-capture");
    let out = marrow(&[
        "capture",
        c,
        "--clips",
        a,
        "--clip",
        "1",
        "--time",
        "0.5",
        "--size",
        "32x24",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    // A clip whose skeleton does not fit is refused in one line naming the file as typed.
    let fox = asset("Fox/FBX/Fox.fbx");
    let out = marrow(&["pose", fox.to_str().unwrap(), "--clips", a, "--time", "0"]);
    assert_one_line_error(&out, 1, a, "its skeleton does not fit");
    let help = stdout(&marrow(&["bench", "--help"]));
    assert!(help.contains("--clips <FILE>"));
}
