//! `marrow capture` on lavapipe with validation on: frames written whole, in order, beside other
//! files; the bad-input paths; golden images of Fox, CesiumMan, materials, morph targets and
//! texture transforms; unlit materials drawn as their base colour; texture transforms and
//! TEXCOORD_1 putting known texels at known places.
//!
//! Golden images live in `tests/golden/`; `MARROW_BLESS=1 cargo test --test capture golden`
//! rewrites them (look at them before committing).

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn capture(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_marrow"))
        .arg("capture")
        .args(args)
        .env("MARROW_VALIDATION", "1")
        .output()
        .expect("marrow runs")
}

fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgba);
    pixels.truncate(info.buffer_size());
    (info.width, info.height, pixels)
}

fn succeeded(out: &Output) {
    assert!(out.status.success(), "{}", stderr(out));
    assert!(!stderr(out).contains("validation"), "{}", stderr(out));
}

#[test]
fn writes_numbered_frames_beside_other_files() {
    let dir = scratch("frames");
    std::fs::write(dir.join("notes.txt"), "keep me").unwrap();
    std::fs::write(dir.join("frame_0009.png"), "not touched either").unwrap();
    let out = capture(&[
        "--frames",
        "5",
        "--size",
        "320x200",
        "--out",
        dir.to_str().unwrap(),
    ]);
    succeeded(&out);
    let summary = stdout(&out);
    assert!(summary.starts_with("5 frames, 320x200, "), "{summary}");
    assert!(
        summary.trim_end().ends_with(dir.to_str().unwrap()),
        "{summary}"
    );
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "frame_0000.png",
            "frame_0001.png",
            "frame_0002.png",
            "frame_0003.png",
            "frame_0004.png",
            "frame_0009.png",
            "notes.txt"
        ]
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("notes.txt")).unwrap(),
        "keep me"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("frame_0009.png")).unwrap(),
        "not touched either"
    );
    let frames: Vec<Vec<u8>> = (0..5)
        .map(|i| decode(&dir.join(format!("frame_{i:04}.png"))))
        .map(|(w, h, p)| {
            assert_eq!((w, h), (320, 200));
            p
        })
        .collect();
    // The fox moves between frames.
    assert_ne!(frames[0], frames[4]);
}

#[test]
fn a_frame_of_a_sequence_equals_the_same_time_alone() {
    let dir = scratch("same");
    let seq = dir.join("seq");
    let one = dir.join("one");
    succeeded(&capture(&[
        "--clip",
        "Walk",
        "--fps",
        "10",
        "--frames",
        "4",
        "--size",
        "200x150",
        "--out",
        seq.to_str().unwrap(),
    ]));
    succeeded(&capture(&[
        "--clip",
        "Walk",
        "--time",
        "0.3",
        "--size",
        "200x150",
        "--out",
        one.to_str().unwrap(),
    ]));
    assert_eq!(
        decode(&seq.join("frame_0003.png")),
        decode(&one.join("frame_0000.png"))
    );
}

#[test]
fn every_sample_model_captures_cleanly() {
    let dir = scratch("samples");
    for (i, model) in sample_models().iter().enumerate() {
        let out_dir = dir.join(i.to_string());
        let out = capture(&[
            model.to_str().unwrap(),
            "--time",
            "0.5",
            "--size",
            "160x120",
            "--out",
            out_dir.to_str().unwrap(),
        ]);
        succeeded(&out);
        let (_, _, pixels) = decode(&out_dir.join("frame_0000.png"));
        // An animation file without a mesh (RiggedSimple_anim.fbx) captures, but draws nothing.
        if marrow::import::load(model).unwrap().meshes.is_empty() {
            continue;
        }
        // Something is drawn: not every pixel is the background.
        let background = &pixels[..4];
        let drawn = pixels.chunks(4).filter(|p| p != &background).count();
        assert!(
            drawn > 100,
            "{}: only {drawn} pixels drawn",
            model.display()
        );
    }
}

#[test]
fn bad_inputs_are_refused_before_rendering() {
    let dir = scratch("bad");
    let o = |name: &str| dir.join(name).to_str().unwrap().to_string();
    for size in ["0x10", "10", "axb", "20000x10"] {
        let out = capture(&["--size", size, "--out", &o("s")]);
        assert_eq!(out.status.code(), Some(2), "{size}: {}", stderr(&out));
        assert_eq!(
            stderr(&out).trim_end().lines().count(),
            1,
            "{}",
            stderr(&out)
        );
    }
    std::fs::write(dir.join("a_file"), "x").unwrap();
    assert_one_line_error(
        &capture(&["--out", &o("a_file/inside")]),
        1,
        "a_file/inside",
        "cannot create the output folder",
    );
    assert_one_line_error(
        &capture(&["nope.glb", "--out", &o("m")]),
        1,
        "nope.glb",
        "no such file",
    );
    assert_one_line_error(
        &capture(&["--fps", "0", "--out", &o("f")]),
        1,
        "--fps",
        "must be above 0",
    );
    assert_one_line_error(
        &capture(&["--clip", "Swim", "--out", &o("c")]),
        1,
        "Fox.glb",
        "no clip 'Swim'",
    );
    assert!(
        !dir.join("m").exists() && !dir.join("f").exists(),
        "nothing is created for a refused capture"
    );
}

#[test]
fn golden_images() {
    let dir = scratch("golden");
    for (name, model, clip, time) in [
        ("fox_walk_0.25", FOX, "Walk", "0.25"),
        (
            "cesium_man_1.0",
            "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb",
            "0",
            "1.0",
        ),
        (
            "animated_cube_1.0",
            "tests/assets/AnimatedCube/glTF/AnimatedCube.gltf",
            "0",
            "1.0",
        ),
        // MASK, BLEND (sorted far to near), emissive strength, NEAREST + REPEAT, an image file.
        ("materials", "tests/assets/Materials.gltf", "", "0"),
        // Twelve morph targets under a skin, and sparse, cubic and overridden weights unskinned.
        ("morph_skin_0.6", "tests/assets/MorphSkin.gltf", "0", "0.6"),
        (
            "morph_sparse_0.875",
            "tests/assets/MorphSparse.gltf",
            "0",
            "0.875",
        ),
        // KHR_texture_transform on all four texture uses, TEXCOORD_1, a set marrow leaves out.
        (
            "texture_transform",
            "tests/assets/TextureTransform.gltf",
            "",
            "0",
        ),
    ] {
        let out = dir.join(name);
        let path = PathBuf::from(model);
        let clip = if clip.is_empty() {
            vec![]
        } else {
            vec!["--clip", clip]
        };
        succeeded(&capture(
            &[
                &[path.to_str().unwrap()][..],
                &clip,
                // One sample, as the viewer's screenshots draw: the window tests compare
                // them with captures and these goldens.
                &["--time", time, "--size", "320x240", "--msaa", "1"],
                &["--out", out.to_str().unwrap()],
            ]
            .concat(),
        ));
        let rendered = out.join("frame_0000.png");
        let golden = Path::new("tests/golden").join(format!("{name}.png"));
        if std::env::var_os("MARROW_BLESS").is_some() {
            std::fs::copy(&rendered, &golden).unwrap();
            continue;
        }
        let (w, h, want) = decode(&golden);
        let (w2, h2, got) = decode(&rendered);
        assert_eq!((w, h), (w2, h2));
        // Rasterisers may differ by a level or two at edges; a wrong pose moves whole limbs.
        let share = differing(&want, &got, 8);
        assert!(
            share < 0.005,
            "{name}: {:.2}% of pixels differ from {}",
            share * 100.0,
            golden.display()
        );
    }
}

/// One quad drawn by two skinned nodes with different skins: one joint at x = -2, one at +2.
fn one_mesh_two_skins() -> Vec<u8> {
    use base64::Engine;
    let positions: [f32; 12] = [
        -0.5, -0.5, 0.0, 0.5, -0.5, 0.0, 0.5, 0.5, 0.0, -0.5, 0.5, 0.0,
    ];
    let mut b: Vec<u8> = positions.iter().flat_map(|x| x.to_le_bytes()).collect();
    b.extend([0u8; 16]); // JOINTS_0: joint 0 for all four vertices
    b.extend(
        [1.0f32, 0.0, 0.0, 0.0]
            .repeat(4)
            .iter()
            .flat_map(|x| x.to_le_bytes()),
    );
    b.extend([0u16, 1, 2, 0, 2, 3].iter().flat_map(|x| x.to_le_bytes()));
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0, 1, 2, 3]}],
        "nodes": [
            {"mesh": 0, "skin": 0}, {"mesh": 0, "skin": 1},
            {"name": "left", "translation": [-2.0, 0.0, 0.0]}, {"name": "right", "translation": [2.0, 0.0, 0.0]}
        ],
        "skins": [{"joints": [2]}, {"joints": [3]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "JOINTS_0": 1, "WEIGHTS_0": 2}, "indices": 3}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-0.5, -0.5, 0], "max": [0.5, 0.5, 0]},
            {"bufferView": 1, "componentType": 5121, "count": 4, "type": "VEC4"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC4"},
            {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 16},
            {"buffer": 0, "byteOffset": 64, "byteLength": 64}, {"buffer": 0, "byteOffset": 128, "byteLength": 12}
        ],
        "buffers": [{"byteLength": b.len(), "uri": format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&b))}]
    });
    serde_json::to_vec(&gltf).unwrap()
}

#[test]
fn one_mesh_drawn_by_two_skins_appears_twice() {
    let dir = scratch("two_skins");
    let model = dir.join("TwoSkins.gltf");
    std::fs::write(&model, one_mesh_two_skins()).unwrap();
    let out = dir.join("out");
    succeeded(&capture(&[
        model.to_str().unwrap(),
        "--yaw",
        "0",
        "--pitch",
        "0",
        "--size",
        "300x100",
        "--out",
        out.to_str().unwrap(),
    ]));
    let (w, h, pixels) = decode(&out.join("frame_0000.png"));
    let background = pixels[..4].to_vec();
    let drawn_in = |x0: u32, x1: u32| {
        (0..h)
            .flat_map(|y| (x0..x1).map(move |x| ((y * w + x) * 4) as usize))
            .filter(|&i| pixels[i..i + 4] != background[..])
            .count()
    };
    // Quads at x = -2 and +2, seen from the front: the outer thirds hold them, the middle not.
    assert!(drawn_in(0, w / 3) > 500, "left quad missing");
    assert!(drawn_in(2 * w / 3, w) > 500, "right quad missing");
    assert_eq!(
        drawn_in(w * 4 / 9, w * 5 / 9),
        0,
        "something drawn between the quads"
    );
}

#[test]
fn back_faces_are_culled_unless_the_material_is_double_sided() {
    let dir = scratch("culling");
    let drawn = |gltf: &[u8], name: &str| {
        let model = dir.join(name);
        std::fs::write(&model, gltf).unwrap();
        let out = dir.join(format!("{name}.out"));
        // From behind: yaw 180 looks at the quads' back faces.
        succeeded(&capture(&[
            model.to_str().unwrap(),
            "--yaw",
            "180",
            "--pitch",
            "0",
            "--size",
            "300x100",
            "--out",
            out.to_str().unwrap(),
        ]));
        let (_, _, p) = decode(&out.join("frame_0000.png"));
        p.chunks(4).filter(|c| c != &&p[..4]).count()
    };
    let single = one_mesh_two_skins();
    assert_eq!(
        drawn(&single, "single.gltf"),
        0,
        "back faces of a single-sided material are drawn"
    );
    let mut double: serde_json::Value = serde_json::from_slice(&single).unwrap();
    double["materials"] = serde_json::json!([{"doubleSided": true}]);
    double["meshes"][0]["primitives"][0]["material"] = serde_json::json!(0);
    assert!(drawn(&serde_json::to_vec(&double).unwrap(), "double.gltf") > 1000);
}

#[test]
fn an_interrupted_capture_leaves_only_whole_frames() {
    let dir = scratch("interrupt");
    let mut child = Command::new(env!("CARGO_BIN_EXE_marrow"))
        .args([
            "capture",
            "--frames",
            "100000",
            "--size",
            "320x240",
            "--out",
            dir.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !dir.join("frame_0003.png").exists() {
        assert!(start.elapsed().as_secs() < 30, "no frames appeared");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let status = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(
        err.contains("interrupted:") && err.contains("frames written whole"),
        "{err}"
    );
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| n.starts_with("frame_") && n.ends_with(".png")),
        "{names:?}"
    );
    for n in &names {
        let (w, h, _) = decode(&dir.join(n));
        assert_eq!((w, h), (320, 240), "{n}");
    }
    // The frames are numbered without gaps.
    let written = names.len();
    assert!(
        (0..written).all(|i| dir.join(format!("frame_{i:04}.png")).exists()),
        "{names:?}"
    );
}

/// A crowd of nine Foxes, each at its own time of its own clip: the vertex and compute paths
/// draw the golden picture, and the unskinned draw (bind pose) visibly does not.
#[test]
fn a_crowd_looks_the_same_by_every_skinning_path() {
    let dir = scratch("crowd");
    let fox = PathBuf::from(FOX);
    let render = |skinning: &str| {
        let out = dir.join(skinning);
        succeeded(&capture(&[
            fox.to_str().unwrap(),
            "--instances",
            "9",
            "--mixed-clips",
            "--skinning",
            skinning,
            "--time",
            "0.4",
            "--size",
            "320x240",
            "--msaa",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]));
        out.join("frame_0000.png")
    };
    let golden = Path::new("tests/golden/fox_crowd_9.png");
    let vertex = render("vertex");
    if std::env::var_os("MARROW_BLESS").is_some() {
        std::fs::copy(&vertex, golden).unwrap();
    }
    let (_, _, want) = decode(golden);
    for skinning in ["vertex", "compute"] {
        let (_, _, got) = decode(&render(skinning));
        let share = differing(&want, &got, 8);
        assert!(share < 0.005, "{skinning}: {:.2}% differ", share * 100.0);
    }
    let (_, _, unskinned) = decode(&render("none"));
    let share = differing(&want, &unskinned, 8);
    assert!(
        share > 0.01,
        "bind pose differs by only {:.2}%",
        share * 100.0
    );
}

/// The candy wrapper twisted 170°, standing up the picture: dual quaternions keep its middle as
/// wide as its ends on the vertex and the compute path alike, and linear blending's middle
/// collapses.
#[test]
fn dual_quaternions_keep_the_twisted_middle_wide_on_both_paths() {
    let dir = scratch("skinning_method");
    let render = |skinning: &str, method: &str| {
        let out = dir.join(format!("{skinning}_{method}"));
        succeeded(&capture(&[
            "tests/assets/CandyWrapper.gltf",
            "--clip",
            "Twist",
            "--time",
            "1",
            "--skinning",
            skinning,
            "--skinning-method",
            method,
            "--transparent",
            "--size",
            "160x160",
            "--msaa",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]));
        decode(&out.join("frame_0000.png"))
    };
    // Covered pixels per row, and the middle covered row's count over the widest row's.
    let middle_over_widest = |(width, _, pixels): &(u32, u32, Vec<u8>)| {
        let rows: Vec<usize> = pixels
            .chunks_exact(4 * *width as usize)
            .map(|row| row.chunks_exact(4).filter(|p| p[3] > 0).count())
            .collect();
        let first = rows.iter().position(|&n| n > 0).unwrap();
        let last = rows.iter().rposition(|&n| n > 0).unwrap();
        rows[(first + last) / 2] as f32 / *rows.iter().max().unwrap() as f32
    };
    let vertex = render("vertex", "dual-quaternion");
    let compute = render("compute", "dual-quaternion");
    for (path, image) in [("vertex", &vertex), ("compute", &compute)] {
        let ratio = middle_over_widest(image);
        assert!(
            ratio > 0.8,
            "{path}: the middle is {ratio} of the widest row"
        );
    }
    let share = differing(&vertex.2, &compute.2, 8);
    assert!(share < 0.005, "the paths differ at {:.2}%", share * 100.0);
    let linear = middle_over_widest(&render("vertex", "linear"));
    assert!(
        linear < 0.5,
        "linear blending keeps {linear} of the widest row"
    );
}

/// A missing image file and a corrupt embedded image: one warning line each, naming the model
/// and the image, and the model still renders, its materials with their factors alone.
#[test]
fn broken_images_are_warnings_and_the_model_still_renders() {
    let dir = scratch("broken_images");
    let gltf = std::fs::read_to_string("tests/assets/Materials.gltf").unwrap();
    let ring = gltf
        .split("data:image/png;base64,")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .unwrap()
        .to_string();
    // A PNG signature, then garbage; and no Materials_checker.png beside the copy.
    let corrupt = gltf.replace(&ring, "iVBORw0KGgoAAAAAAAAAAAAAAAAAAAAAAAAA");
    std::fs::write(dir.join("Broken.gltf"), corrupt).unwrap();
    let out = dir.join("frames");
    let o = capture(&[
        dir.join("Broken.gltf").to_str().unwrap(),
        "--size",
        "320x240",
        "--out",
        out.to_str().unwrap(),
    ]);
    succeeded(&o);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let warnings: Vec<&str> = err.lines().filter(|l| l.contains("warning")).collect();
    assert_eq!(warnings.len(), 2, "{err}");
    assert!(
        warnings[0].contains("Broken.gltf: images[0]")
            && warnings[0].contains("Materials_checker.png"),
        "{err}"
    );
    assert!(
        warnings[1].contains("Broken.gltf: images[1]") && warnings[1].contains("bad PNG"),
        "{err}"
    );
    assert!(
        warnings.iter().all(|w| w.contains("use their factors")),
        "{err}"
    );
    assert!(
        !err.contains("panicked") && !err.contains("validation"),
        "{err}"
    );
    // The floor is drawn in its white factor: the checker's blue squares are gone (what blue
    // is left is the blue glass), the ring is a plain square.
    let blue = |rgba: &[u8]| {
        rgba.chunks(4)
            .filter(|p| p[2] > 100 && p[0] < 70 && p[1] < 90)
            .count()
    };
    let (_, _, broken) = decode(&out.join("frame_0000.png"));
    let (_, _, intact) = decode(Path::new("tests/golden/materials.png"));
    assert!(
        blue(&broken) * 4 < blue(&intact),
        "{} vs {}",
        blue(&broken),
        blue(&intact)
    );
    let white = broken
        .chunks(4)
        .filter(|p| p.iter().take(3).all(|&c| c > 200))
        .count();
    assert!(white > 5000, "the floor is drawn white: {white} pixels");
}

/// The sRGB encoding of a linear value, as a byte.
fn srgb(linear: f32) -> f32 {
    let c = if linear <= 0.003_130_8 {
        12.92 * linear
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    };
    (c * 255.0).round()
}

/// The linear value of an sRGB byte.
fn linear(byte: u8) -> f32 {
    let c = byte as f32 / 255.0;
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// KHR_materials_unlit (`tests/assets/Unlit.gltf`): an unlit surface's pixels are its base
/// colour (factor × texture), sRGB-encoded, whatever its angle to the light and from wherever
/// the camera (and with it the light) looks; the same surfaces lit are not, and change with the
/// light.
#[test]
fn unlit_surfaces_are_their_base_colour_whatever_the_light() {
    use glam::{Mat4, Vec3, Vec4};
    use marrow::render::{animated_points, Framing};
    let path = asset("Unlit.gltf");
    let model = marrow::import::load(&path).unwrap();
    let worlds: Vec<Mat4> = marrow::evaluate::cpu_pose(&model, None, 0.0)
        .nodes
        .iter()
        .map(|n| Mat4::from_cols_array(&n.world))
        .collect();
    const ORANGE: [f32; 3] = [0.8, 0.3, 0.1];
    const TINT: [f32; 3] = [1.0, 0.8, 0.6];
    // Texels from the top left, row by row, and the quadrant (local x, y) each covers.
    const TEXELS: [([u8; 3], [f32; 2]); 4] = [
        ([200, 40, 40], [-0.4, 0.4]),
        ([40, 200, 40], [0.4, 0.4]),
        ([40, 40, 200], [-0.4, -0.4]),
        ([180, 180, 180], [0.4, -0.4]),
    ];
    // (node, point on its quad, expected colour): nodes 0 to 3 unlit, 4 to 7 the same lit.
    let mut points = Vec::new();
    for column in 0..4 {
        if column == 3 {
            for (texel, [x, y]) in TEXELS {
                let expected = [0, 1, 2].map(|c| srgb(TINT[c] * linear(texel[c])));
                points.push((column, Vec3::new(x, y, 0.0), expected));
            }
        } else {
            for (x, y) in (0..9).map(|i| ((i % 3) as f32 * 0.5 - 0.5, (i / 3) as f32 * 0.5 - 0.5)) {
                points.push((column, Vec3::new(x, y, 0.0), ORANGE.map(srgb)));
            }
        }
    }
    let (w, h) = (480u32, 240u32);
    let aspect = w as f32 / h as f32;
    let dir = scratch("unlit");
    let (mut unlit_worst, mut lit_least) = (0f32, f32::MAX);
    let mut lit_by_view = Vec::new();
    for (view, (yaw, pitch)) in [(0.0f32, 0.0f32), (35.0, 10.0)].into_iter().enumerate() {
        let out = dir.join(format!("view{view}"));
        succeeded(&capture(&[
            path.to_str().unwrap(),
            "--yaw",
            &yaw.to_string(),
            "--pitch",
            &pitch.to_string(),
            "--size",
            &format!("{w}x{h}"),
            "--out",
            out.to_str().unwrap(),
        ]));
        let (_, _, pixels) = decode(&out.join("frame_0000.png"));
        // The camera capture frames on the model's vertices.
        let view_proj = Framing {
            yaw,
            pitch,
            ..Framing::default()
        }
        .camera(&animated_points(&model, None, 32), aspect)
        .view_projection(aspect);
        let pixel = |node: usize, local: Vec3| {
            let clip = view_proj * worlds[node] * local.extend(1.0);
            let ndc = clip / clip.w;
            let (x, y) = (
                (ndc.x + 1.0) * 0.5 * w as f32,
                (ndc.y + 1.0) * 0.5 * h as f32,
            );
            let at = ((y as u32 * w + x as u32) * 4) as usize;
            [0, 1, 2].map(|c| pixels[at + c] as f32)
        };
        let mut lit = Vec::new();
        for &(column, local, expected) in &points {
            let got = pixel(column, local);
            let off = (0..3)
                .map(|c| (got[c] - expected[c]).abs())
                .fold(0.0, f32::max);
            assert!(
                off <= 1.0,
                "view {view}: unlit nodes[{column}] at {local} is {got:?}, not {expected:?}"
            );
            unlit_worst = unlit_worst.max(off);
            let got = pixel(column + 4, local);
            let off = (0..3)
                .map(|c| (got[c] - expected[c]).abs())
                .fold(0.0, f32::max);
            lit_least = lit_least.min(off);
            lit.push(Vec4::new(got[0], got[1], got[2], 0.0));
        }
        lit_by_view.push(lit);
    }
    println!("unlit: at most {unlit_worst} levels off; lit: at least {lit_least} levels off");
    assert!(lit_least >= 4.0, "a lit surface looks unlit");
    let moved = lit_by_view[0]
        .iter()
        .zip(&lit_by_view[1])
        .filter(|(a, b)| (**a - **b).abs().max_element() >= 4.0)
        .count();
    assert!(
        moved * 2 > points.len(),
        "the lit surfaces hardly change with the light: {moved} of {} points",
        points.len()
    );
}

/// A float accessor of a glTF file whose one buffer is a data URI, as `N`-vectors.
fn float_accessor<const N: usize>(gltf: &serde_json::Value, index: u64) -> Vec<[f32; N]> {
    use base64::Engine;
    let uri = gltf["buffers"][0]["uri"].as_str().unwrap();
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(uri.split_once(",").unwrap().1)
        .unwrap();
    let accessor = &gltf["accessors"][index as usize];
    assert_eq!(accessor["componentType"], 5126, "floats");
    let view = &gltf["bufferViews"][accessor["bufferView"].as_u64().unwrap() as usize];
    let start =
        view["byteOffset"].as_u64().unwrap_or(0) + accessor["byteOffset"].as_u64().unwrap_or(0);
    let float = |i: usize| {
        let at = start as usize + 4 * i;
        f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap())
    };
    (0..accessor["count"].as_u64().unwrap() as usize)
        .map(|e| std::array::from_fn(|c| float(e * N + c)))
        .collect()
}

/// How a texture-transform prediction is made: as glTF says, or with one of the mistakes the
/// test must be able to tell apart from it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Reading {
    Spec,
    RotationReversed,
    RotationBeforeScale,
    OtherSet,
}

/// Where a texture with `KHR_texture_transform` `extension` (JSON, may be null) reads at `uv`:
/// `T(offset) · R(rotation) · S(scale)`, R turning the u axis towards negative v (the
/// extension's example and the Khronos sample viewer; its README's GLSL has the transpose,
/// glTF issue #1563).
fn transform_uv(extension: &serde_json::Value, uv: [f32; 2], reading: Reading) -> [f32; 2] {
    let pair = |name: &str, default: f32| {
        let v = &extension[name];
        [0, 1].map(|i| v[i].as_f64().map_or(default, |x| x as f32))
    };
    let (offset, scale) = (pair("offset", 0.0), pair("scale", 1.0));
    let r = extension["rotation"].as_f64().unwrap_or(0.0) as f32;
    let (s, c) = if reading == Reading::RotationReversed {
        (-r).sin_cos()
    } else {
        r.sin_cos()
    };
    let rotate = |[u, v]: [f32; 2]| [c * u + s * v, -s * u + c * v];
    let scaled = |[u, v]: [f32; 2]| [scale[0] * u, scale[1] * v];
    let [u, v] = if reading == Reading::RotationBeforeScale {
        scaled(rotate(uv))
    } else {
        rotate(scaled(uv))
    };
    [u + offset[0], v + offset[1]]
}

/// KHR_texture_transform and TEXCOORD_1 (`tests/assets/TextureTransform.gltf`), by every
/// skinning path: at 81 points of each quad the pixel shows the texel that the file's JSON
/// alone puts there (accessors decoded here, the transform applied to the set the extension or
/// the reference names, NEAREST and REPEAT), through each texture use marrow draws: unlit base
/// colour (exact), emissive over black, metallic-roughness and normal checkers (told apart by
/// brightness). The same prediction with the rotation reversed, with scale and rotation in the
/// other order, or from the other set differs at many of these points, so each of those
/// mistakes fails. A texture on set 2, and one on set 1 of a primitive without it, draws the
/// grey factor alone.
#[test]
fn texture_transforms_put_known_texels_at_known_places() {
    use glam::{Mat4, Vec3};
    use marrow::render::{animated_points, Framing};
    use serde_json::Value;
    let path = asset("TextureTransform.gltf");
    let gltf: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let model = marrow::import::load(&path).unwrap();
    const GREY: f32 = 0.5;
    // Points across a quad, in its own space.
    let grid = (0..81).map(|i| {
        Vec3::new(
            (i % 9) as f32 * 0.175 - 0.7,
            (i / 9) as f32 * 0.175 - 0.7,
            0.0,
        )
    });
    // What a quad's texture is, and what its texels look like drawn.
    #[derive(Clone, Copy, PartialEq)]
    enum Use {
        BaseColor,
        Emissive,
        MetallicRoughness,
        Normal,
    }
    struct Point {
        quad: usize,
        local: Vec3,
        // Per reading, the texel, or None on a texel edge (where a rasteriser may go either way).
        texels: Vec<(Reading, Option<[u8; 4]>)>,
        kind: Use,
    }
    let readings = [
        Reading::Spec,
        Reading::RotationReversed,
        Reading::RotationBeforeScale,
        Reading::OtherSet,
    ];
    let mut points = Vec::new();
    let mut factor_alone = Vec::new();
    for (quad, node) in gltf["nodes"].as_array().unwrap().iter().enumerate() {
        let mesh = &gltf["meshes"][node["mesh"].as_u64().unwrap() as usize];
        let primitive = &mesh["primitives"][0];
        let material = &gltf["materials"][primitive["material"].as_u64().unwrap() as usize];
        let pbr = &material["pbrMetallicRoughness"];
        let (kind, info) = [
            (Use::BaseColor, &pbr["baseColorTexture"]),
            (Use::Emissive, &material["emissiveTexture"]),
            (Use::MetallicRoughness, &pbr["metallicRoughnessTexture"]),
            (Use::Normal, &material["normalTexture"]),
        ]
        .into_iter()
        .find(|(_, info)| !info.is_null())
        .unwrap();
        let extension = &info["extensions"]["KHR_texture_transform"];
        let set = extension["texCoord"]
            .as_u64()
            .or(info["texCoord"].as_u64())
            .unwrap_or(0);
        if set >= 2 {
            factor_alone.push(quad);
            continue;
        }
        let attribute = |set: u64| {
            let a = &primitive["attributes"][format!("TEXCOORD_{set}")];
            a.as_u64().map(|a| float_accessor::<2>(&gltf, a))
        };
        let corners =
            float_accessor::<3>(&gltf, primitive["attributes"]["POSITION"].as_u64().unwrap());
        // The set read, and the other where the quad has it.
        let sets = [attribute(set), attribute(1 - set)];
        // Corners 0, 1, 3 span the quad, and its coordinates are affine in position.
        for uv in sets.iter().flatten() {
            let [a, b, c, d] = [0, 1, 2, 3].map(|k| glam::Vec2::from(uv[k]));
            assert!((c - (b + d - a)).length() < 1e-6, "quad {quad}: {uv:?}");
        }
        let image = gltf["textures"][info["index"].as_u64().unwrap() as usize]["source"]
            .as_u64()
            .unwrap();
        let pixels = model.images[image as usize].pixels.clone().unwrap();
        for local in grid.clone() {
            let s = (local.x - corners[0][0]) / (corners[1][0] - corners[0][0]);
            let t = (local.y - corners[0][1]) / (corners[3][1] - corners[0][1]);
            let at = |uv: &Vec<[f32; 2]>| {
                [0, 1].map(|c| uv[0][c] + s * (uv[1][c] - uv[0][c]) + t * (uv[3][c] - uv[0][c]))
            };
            let texels = readings
                .iter()
                .map(|&reading| {
                    let Some(uv) = &sets[(reading == Reading::OtherSet) as usize] else {
                        return (reading, None);
                    };
                    let [u, v] = transform_uv(extension, at(uv), reading);
                    let (x, y) = (
                        u.rem_euclid(1.0) * pixels.width as f32,
                        v.rem_euclid(1.0) * pixels.height as f32,
                    );
                    let edge = |p: f32| (p - p.round()).abs() < 0.1;
                    let texel = (!edge(x) && !edge(y)).then(|| {
                        let k = 4 * (y as usize * pixels.width as usize + x as usize);
                        pixels.rgba[k..k + 4].try_into().unwrap()
                    });
                    (reading, texel)
                })
                .collect();
            points.push(Point {
                quad,
                local,
                texels,
                kind,
            });
        }
        // Each mistake this quad's texture could show is told apart from the right reading.
        let rotated = extension["rotation"].as_f64().unwrap_or(0.0) != 0.0;
        let scale = &extension["scale"];
        let stretched = !scale.is_null() && scale[0] != scale[1];
        for (reading, matters) in [
            (Reading::RotationReversed, rotated),
            (Reading::RotationBeforeScale, rotated && stretched),
            (Reading::OtherSet, set == 1),
        ] {
            if !matters {
                continue;
            }
            let of_quad: Vec<&Point> = points.iter().filter(|p| p.quad == quad).collect();
            let apart = of_quad
                .iter()
                .filter(|p| {
                    let texel = |r| p.texels.iter().find(|(x, _)| *x == r).unwrap().1;
                    texel(Reading::Spec).is_some()
                        && texel(reading).is_some()
                        && texel(Reading::Spec) != texel(reading)
                })
                .count();
            assert!(
                apart >= 8,
                "quad {quad}: {reading:?} differs from the spec at only {apart} of {} points",
                of_quad.len()
            );
        }
    }
    assert_eq!(factor_alone, [7], "the set-2 quad");

    let (w, h) = (640u32, 480u32);
    let dir = scratch("texture_transform");
    // Captures `model` by `skinning`: then, for a node and a point on it, the pixel there.
    let render = |model: &Path, name: &str, skinning: &str| {
        let out = dir.join(name);
        succeeded(&capture(&[
            model.to_str().unwrap(),
            "--skinning",
            skinning,
            "--yaw",
            "0",
            "--pitch",
            "0",
            "--size",
            &format!("{w}x{h}"),
            "--out",
            out.to_str().unwrap(),
        ]));
        let (_, _, pixels) = decode(&out.join("frame_0000.png"));
        let model = marrow::import::load(model).unwrap();
        let worlds: Vec<Mat4> = marrow::evaluate::cpu_pose(&model, None, 0.0)
            .nodes
            .iter()
            .map(|n| Mat4::from_cols_array(&n.world))
            .collect();
        let aspect = w as f32 / h as f32;
        // The camera capture frames on the model's vertices.
        let view_proj = Framing {
            yaw: 0.0,
            pitch: 0.0,
            ..Framing::default()
        }
        .camera(&animated_points(&model, None, 32), aspect)
        .view_projection(aspect);
        move |node: usize, local: Vec3| {
            let clip = view_proj * worlds[node] * local.extend(1.0);
            let ndc = clip / clip.w;
            let (x, y) = (
                (ndc.x + 1.0) * 0.5 * w as f32,
                (ndc.y + 1.0) * 0.5 * h as f32,
            );
            let at = ((y as u32 * w + x as u32) * 4) as usize;
            [0, 1, 2].map(|c| pixels[at + c] as f32)
        }
    };
    let grey = srgb(GREY);
    let off = |got: [f32; 3], want: [f32; 3]| {
        (0..3).map(|c| (got[c] - want[c]).abs()).fold(0.0, f32::max)
    };
    let inwards = srgb(0.3); // the ambient share alone, on white
                             // Whether the pixel at each predicted point of `quads` shows its texel; how many were away
                             // from texel edges.
    let check = |pixel: &dyn Fn(usize, Vec3) -> [f32; 3], quads: &[usize], what: &str| {
        let mut checked = 0;
        for p in points.iter().filter(|p| quads.contains(&p.quad)) {
            let Some(texel) = p.texels[0].1 else {
                continue;
            };
            let got = pixel(p.quad, p.local);
            let mean = got.iter().sum::<f32>() / 3.0;
            let (good, want) = match p.kind {
                Use::BaseColor => {
                    let want = [0, 1, 2].map(|c| srgb(GREY * linear(texel[c])));
                    (off(got, want) <= 1.0, format!("{want:?}"))
                }
                // The only light on a black base is a little specular.
                Use::Emissive => {
                    let want = [0, 1, 2].map(|c| texel[c] as f32);
                    (off(got, want) <= 12.0, format!("about {want:?}"))
                }
                // Rough dielectric (green only) or rough metal (blue too).
                Use::MetallicRoughness if texel[2] == 0 => (mean > 215.0, "bright".into()),
                Use::MetallicRoughness => ((160.0..200.0).contains(&mean), "grey".into()),
                // Flat, or facing inwards: then only the ambient light is left.
                Use::Normal if texel[2] == 255 => (mean > 215.0, "bright".into()),
                Use::Normal => (off(got, [inwards; 3]) <= 2.0, format!("{inwards}")),
            };
            assert!(
                good,
                "{what}: quad {} at {}: {got:?}, expected {want} (texel {texel:?})",
                p.quad, p.local
            );
            checked += 1;
        }
        checked
    };
    let textured: Vec<usize> = (0..12).filter(|q| !factor_alone.contains(q)).collect();
    for skinning in ["vertex", "compute"] {
        let pixel = render(&path, skinning, skinning);
        let checked = check(&pixel, &textured, skinning);
        assert!(
            checked * 2 > points.len(),
            "{skinning}: only {checked} of {} points away from texel edges",
            points.len()
        );
        for local in grid.clone() {
            let got = pixel(7, local);
            assert!(
                off(got, [grey; 3]) <= 1.0,
                "{skinning}: set 2 at {local}: {got:?}"
            );
        }
    }
    // The unskinned path draws every mesh where its node's transform would leave it, at the
    // origin: one quad at a time, from each use of set 1 and the three transforms at once.
    for quad in [4, 5, 6, 8, 10, 11] {
        let mut alone = gltf.clone();
        alone["scenes"][0]["nodes"] = serde_json::json!([quad]);
        alone["nodes"][quad]
            .as_object_mut()
            .unwrap()
            .remove("translation");
        let alone_path = dir.join(format!("alone_{quad}.gltf"));
        std::fs::write(&alone_path, serde_json::to_vec(&alone).unwrap()).unwrap();
        let pixel = render(&alone_path, &format!("none_{quad}"), "none");
        assert!(check(&pixel, &[quad], "none") > 30, "quad {quad}");
    }

    // The same file with quad 5's TEXCOORD_1 taken away: its texture on set 1 is left out.
    let mut without: Value = gltf.clone();
    let attributes = without["meshes"][5]["primitives"][0]["attributes"]
        .as_object_mut()
        .unwrap();
    assert!(attributes.remove("TEXCOORD_1").is_some());
    let without_path = dir.join("without.gltf");
    std::fs::write(&without_path, serde_json::to_vec(&without).unwrap()).unwrap();
    for skinning in ["vertex", "compute"] {
        let pixel = render(&without_path, &format!("without_{skinning}"), skinning);
        for local in grid.clone() {
            let got = pixel(5, local);
            assert!(
                off(got, [grey; 3]) <= 1.0,
                "{skinning}: quad 5 without TEXCOORD_1 at {local}: {got:?}"
            );
        }
    }
}
