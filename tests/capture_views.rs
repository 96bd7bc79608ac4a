//! How `marrow capture` sees its models, on lavapipe with validation on: multisampled edges,
//! the default framing, turntables, look-at shots, the file's own cameras, and the annotations
//! that record each frame's camera and joints.

mod common;
use common::*;
use std::path::Path;
use std::process::{Command, Output};

fn capture(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_marrow"))
        .arg("capture")
        .args(args)
        .env("MARROW_VALIDATION", "1")
        .output()
        .expect("marrow runs")
}

fn succeeded(out: &Output) {
    assert!(out.status.success(), "{}", stderr(out));
    assert!(!stderr(out).contains("validation"), "{}", stderr(out));
}

/// Width, height and RGBA8 pixels of a PNG.
fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgba);
    pixels.truncate(info.buffer_size());
    (info.width, info.height, pixels)
}

fn linear(byte: u8) -> f32 {
    let c = byte as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Pixels of `rgba` whose colour is, in linear light, a mix of `a` and `b` with between 20%
/// and 80% of each (to within 1.5% in every channel): edge pixels covered in part.
fn mixed(rgba: &[u8], a: [f32; 3], b: [f32; 3]) -> usize {
    rgba.chunks(4)
        .filter(|p| {
            let c = [0, 1, 2].map(|i| linear(p[i]));
            // The share of b that best explains the pixel, along the channel that moves most.
            let axis = (0..3)
                .max_by(|&i, &j| (b[i] - a[i]).abs().total_cmp(&(b[j] - a[j]).abs()))
                .unwrap();
            let share = (c[axis] - a[axis]) / (b[axis] - a[axis]);
            (0.2..=0.8).contains(&share)
                && (0..3).all(|i| (a[i] + share * (b[i] - a[i]) - c[i]).abs() < 0.015)
        })
        .count()
}

/// The unlit quads of Unlit.gltf are one flat orange on a green background: one sample per
/// pixel makes every pixel one or the other, four make partly covered edge pixels a mix.
#[test]
fn multisampling_mixes_edge_pixels_that_one_sample_leaves_hard() {
    let dir = scratch("msaa");
    let model = asset("Unlit.gltf");
    const ORANGE: [f32; 3] = [0.8, 0.3, 0.1];
    const GREEN: [f32; 3] = [0.0, 1.0, 0.0];
    let render = |msaa: &str| {
        let out = dir.join(msaa);
        succeeded(&capture(&[
            model.to_str().unwrap(),
            "--yaw",
            "10",
            "--pitch",
            "5",
            "--background",
            "#00ff00",
            "--size",
            "480x240",
            "--msaa",
            msaa,
            "--out",
            out.to_str().unwrap(),
        ]));
        decode(&out.join("frame_0000.png")).2
    };
    let (hard, soft) = (render("1"), render("4"));
    let (hard_mixed, soft_mixed) = (mixed(&hard, GREEN, ORANGE), mixed(&soft, GREEN, ORANGE));
    println!(
        "edge pixels mixing orange and green: {hard_mixed} with 1 sample, {soft_mixed} with 4"
    );
    assert_eq!(hard_mixed, 0, "one sample per pixel mixed colours");
    assert!(
        soft_mixed >= 100,
        "only {soft_mixed} mixed edge pixels with 4 samples"
    );
    // Inside the quads and in the background, the two agree.
    let same = hard
        .chunks(4)
        .zip(soft.chunks(4))
        .filter(|(a, b)| a == b)
        .count();
    assert!(same * 100 > hard.len() / 4 * 95, "only {same} pixels agree");
    // The default is 4 samples where the device offers them (lavapipe does).
    let out = dir.join("default");
    succeeded(&capture(&[
        model.to_str().unwrap(),
        "--yaw",
        "10",
        "--pitch",
        "5",
        "--background",
        "#00ff00",
        "--size",
        "480x240",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert_eq!(decode(&out.join("frame_0000.png")).2, soft);
}

/// A sample count the device does not offer is one line saying which it does; one that is no
/// sample count at all is refused by the argument parser.
#[test]
fn sample_counts_the_device_lacks_are_one_line() {
    let devices = stdout(&marrow(&["devices"]));
    for n in ["2", "8"] {
        let o = capture(&["--msaa", n, "--frames", "1", "--out", "/nonexistent/never"]);
        if !o.status.success() && devices.contains("llvmpipe") {
            assert_one_line_error(&o, 1, &format!("--msaa {n}"), "samples per pixel");
            assert!(stderr(&o).contains("offers 1, 4"), "{}", stderr(&o));
        }
    }
    let o = capture(&["--msaa", "3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("1, 2, 4 or 8"), "{}", stderr(&o));
}

/// The pixel box `[u0, v0, u1, v1]` (inclusive) of pixels not of the background colour (the
/// top-left pixel's, give or take `tolerance`), and whether any lies on the image's border.
fn drawn_box(w: u32, h: u32, rgba: &[u8], tolerance: u8) -> Option<([u32; 4], bool)> {
    let background = &rgba[..4];
    let mut b: Option<[u32; 4]> = None;
    let mut border = false;
    for y in 0..h {
        for x in 0..w {
            let p = &rgba[((y * w + x) * 4) as usize..][..4];
            if p.iter()
                .zip(background)
                .all(|(a, b)| a.abs_diff(*b) <= tolerance)
            {
                continue;
            }
            border |= x == 0 || y == 0 || x == w - 1 || y == h - 1;
            let r = b.get_or_insert([x, y, x, y]);
            *r = [r[0].min(x), r[1].min(y), r[2].max(x), r[3].max(y)];
        }
    }
    b.map(|b| (b, border))
}

/// The centre of the pure red pixels (CameraShot.gltf's square), and how many there are.
fn red_centre(w: u32, rgba: &[u8]) -> ([f64; 2], usize) {
    let (mut sum, mut n) = ([0.0, 0.0], 0);
    for (i, p) in rgba.chunks(4).enumerate() {
        if p[0] > 200 && p[1] < 40 && p[2] < 40 {
            sum[0] += (i as u32 % w) as f64 + 0.5;
            sum[1] += (i as u32 / w) as f64 + 0.5;
            n += 1;
        }
    }
    assert!(n > 0, "no red pixels");
    ([sum[0] / n as f64, sum[1] / n as f64], n)
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

/// Frame `frame`'s camera of an annotations file: `[fx, fy, cx, cy]` and world to camera.
fn recorded_camera(json: &serde_json::Value, frame: usize) -> ([f64; 4], [f64; 16]) {
    let c = &json["frames"][frame]["camera"];
    let k = ["fx", "fy", "cx", "cy"].map(|n| f(&c[n]));
    let m: Vec<f64> = c["world_to_camera"]
        .as_array()
        .unwrap()
        .iter()
        .map(f)
        .collect();
    (k, m.try_into().unwrap())
}

/// OpenCV's projection: pixel and depth of `world` by `k` and a column-major world to camera.
fn project(k: [f64; 4], m: [f64; 16], world: [f64; 3]) -> ([f64; 2], f64) {
    let c: [f64; 3] = std::array::from_fn(|r| {
        m[r] * world[0] + m[4 + r] * world[1] + m[8 + r] * world[2] + m[12 + r]
    });
    ([k[0] * c[0] / c[2] + k[2], k[1] * c[1] / c[2] + k[3]], c[2])
}

/// The forward direction of a recorded camera in world space: its third row of rotation.
fn recorded_forward(m: [f64; 16]) -> [f64; 3] {
    [m[2], m[6], m[10]]
}

/// The default framing fits the Fox's skinned vertices: on the axis they fill first they reach
/// across nearly the whole frame, and nowhere do they touch its edge.
#[test]
fn framing_fills_the_frame_with_a_small_margin() {
    let dir = scratch("framing");
    for (size, clip) in [
        ("320x240", "Survey"),
        ("200x300", "Walk"),
        ("480x160", "Run"),
    ] {
        let out = dir.join(format!("{size}{clip}"));
        succeeded(&capture(&[
            "--clip",
            clip,
            "--frames",
            "6",
            "--fps",
            "4",
            "--size",
            size,
            "--out",
            out.to_str().unwrap(),
        ]));
        let (mut lo, mut hi, mut w, mut h) = ([u32::MAX; 2], [0u32; 2], 0, 0);
        for i in 0..6 {
            let (width, height, rgba) = decode(&out.join(format!("frame_{i:04}.png")));
            let (b, border) = drawn_box(width, height, &rgba, 2).expect("the Fox is drawn");
            assert!(!border, "{size} {clip}: frame {i} touches the edge: {b:?}");
            (lo, hi, w, h) = (
                [lo[0].min(b[0]), lo[1].min(b[1])],
                [hi[0].max(b[2]), hi[1].max(b[3])],
                width,
                height,
            );
        }
        // Over the clip, the drawn box on the filled axis spans more than 90% of it.
        let share =
            ((hi[0] - lo[0] + 1) as f64 / w as f64).max((hi[1] - lo[1] + 1) as f64 / h as f64);
        println!(
            "{size} {clip}: the Fox spans {:.1}% on its fuller axis",
            share * 100.0
        );
        assert!(share > 0.9, "{size} {clip}: only {:.1}%", share * 100.0);
    }
}

/// A turntable's frames differ, each keeps the Fox in view, the camera turns evenly, and the
/// last frame looks from the stated angle.
#[test]
fn an_orbit_turns_evenly_to_the_stated_angle() {
    let dir = scratch("orbit");
    let (out, notes) = (dir.join("frames"), dir.join("orbit.json"));
    succeeded(&capture(&[
        "--start",
        "0.5",
        "--yaw",
        "20",
        "--orbit",
        "-120",
        "--frames",
        "5",
        "--size",
        "160x120",
        "--annotations",
        notes.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let json = read_json(&notes);
    let mut frames = Vec::new();
    for i in 0..5 {
        let (w, h, rgba) = decode(&out.join(format!("frame_{i:04}.png")));
        let (_, border) = drawn_box(w, h, &rgba, 2).expect("the Fox is drawn");
        assert!(!border, "frame {i} cuts the Fox");
        let forward = recorded_forward(recorded_camera(&json, i).1);
        // Looking from yaw θ means looking along -(sin θ, ·, cos θ).
        let yaw = (-forward[0]).atan2(-forward[2]).to_degrees();
        let want = 20.0 - 30.0 * i as f64;
        assert!(
            (yaw - want).abs() < 0.01,
            "frame {i}: yaw {yaw}, not {want}"
        );
        frames.push(rgba);
    }
    for i in 1..5 {
        assert!(
            differing(&frames[i - 1], &frames[i], 8) > 0.01,
            "frames {} and {i} are alike",
            i - 1
        );
    }
}

/// `--look-at` puts its point in the middle of the image: CameraShot.gltf's square sits on
/// its Tip joint at (0, 1, 0) at time 0.
#[test]
fn look_at_puts_the_target_in_the_middle() {
    let dir = scratch("look_at");
    let (out, notes) = (dir.join("frames"), dir.join("shot.json"));
    let model = asset("CameraShot.gltf");
    succeeded(&capture(&[
        model.to_str().unwrap(),
        "--time",
        "0",
        "--look-at",
        "0,1,0",
        "--from",
        "-2,1.5,3",
        "--fov",
        "30",
        "--size",
        "300x200",
        "--annotations",
        notes.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let (w, _, rgba) = decode(&out.join("frame_0000.png"));
    let (centre, _) = red_centre(w, &rgba);
    assert!(
        (centre[0] - 150.0).abs() < 1.0 && (centre[1] - 100.0).abs() < 1.0,
        "{centre:?}"
    );
    let json = read_json(&notes);
    let tip = &json["frames"][0]["models"][0]["joints"][1];
    assert_eq!(tip["name"], "Tip");
    let pixel = [f(&tip["pixel"][0]), f(&tip["pixel"][1])];
    assert!(
        (pixel[0] - 150.0).abs() < 0.01 && (pixel[1] - 100.0).abs() < 0.01,
        "{pixel:?}"
    );
    // 30° from top to bottom: fy is half the height over tan 15°.
    let (k, _) = recorded_camera(&json, 0);
    assert!(
        (k[1] - 100.0 / 15f64.to_radians().tan()).abs() < 1e-3,
        "{k:?}"
    );
    for (flags, problem) in [
        (&["--look-at", "0,1,0"][..], "--from"),
        (
            &["--look-at", "0,1,0", "--from", "0,2,4", "--yaw", "3"][..],
            "--yaw",
        ),
        (&["--look-at", "0,1", "--from", "0,2,4"][..], "X,Y,Z"),
        (&["--orbit", "90", "--camera", "0"][..], "--camera"),
    ] {
        let o = capture(flags);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {}", stderr(&o));
        assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
        assert!(stderr(&o).contains(problem), "{flags:?}: {}", stderr(&o));
    }
}

/// Through CameraShot.gltf's cameras: the perspective one follows its node's animation, the
/// orthographic one keeps its ymag (and not its parent's scale); the square lands where an
/// independent projection of its Tip joint puts it, and the annotations agree.
#[test]
fn a_camera_of_the_file_sees_what_it_should() {
    let dir = scratch("file_camera");
    let model = asset("CameraShot.gltf");
    let h = 240.0f64;
    // (camera, time, the Tip joint's pixel, the square's width in pixels)
    let fy = 0.5 * h / 0.4f64.tan();
    let cases = [
        ("Perspective", "0", [180.0, 120.0], 0.2 * fy / 4.0),
        // The Tip at x = 0.5 and the eye at x = -1, both 4 m apart in depth.
        ("0", "1", [180.0 + fy * 1.5 / 4.0, 120.0], 0.2 * fy / 4.0),
        // 2 m from the middle to the top: 60 pixels a metre.
        ("Orthographic", "1", [180.0 + 0.5 * 60.0, 120.0], 0.2 * 60.0),
    ];
    for (n, (camera, time, want, width)) in cases.into_iter().enumerate() {
        let (out, notes) = (dir.join(format!("{n}")), dir.join(format!("{n}.json")));
        succeeded(&capture(&[
            model.to_str().unwrap(),
            "--camera",
            camera,
            "--time",
            time,
            "--size",
            "360x240",
            "--annotations",
            notes.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]));
        let (_, _, rgba) = decode(&out.join("frame_0000.png"));
        let (centre, count) = red_centre(360, &rgba);
        assert!(
            (centre[0] - want[0]).abs() < 1.0 && (centre[1] - want[1]).abs() < 1.0,
            "{camera} at {time}: the square is at {centre:?}, not {want:?}"
        );
        let side = (count as f64).sqrt();
        assert!(
            (side - width).abs() < 2.0,
            "{camera}: the square is {side} px wide, not {width}"
        );
        let json = read_json(&notes);
        let tip = &json["frames"][0]["models"][0]["joints"][1];
        let pixel = [f(&tip["pixel"][0]), f(&tip["pixel"][1])];
        assert!(
            (pixel[0] - want[0]).abs() < 0.01 && (pixel[1] - want[1]).abs() < 0.01,
            "{camera}: recorded {pixel:?}, not {want:?}"
        );
        let projection = &json["frames"][0]["camera"]["projection"];
        assert_eq!(
            projection,
            if camera == "Orthographic" {
                "orthographic"
            } else {
                "perspective"
            }
        );
    }
    let o = capture(&[model.to_str().unwrap(), "--camera", "Side"]);
    assert_one_line_error(
        &o,
        1,
        "CameraShot.gltf",
        "no camera 'Side' (cameras: Perspective, Orthographic)",
    );
    let o = capture(&["--camera", "0", "--out", dir.join("fox").to_str().unwrap()]);
    assert_one_line_error(&o, 1, "Fox.glb", "the file has no cameras");
}

/// The check: `marrow pose`'s world joints, projected through each frame's recorded
/// camera, land on the recorded pixels to within 0.01 px; and the recorded camera is the one
/// that drew the frame: the joints inside the Fox land on drawn pixels, and the recorded box of
/// its vertices is the drawn box.
#[test]
fn annotations_agree_with_pose_and_with_the_image() {
    let dir = scratch("annotations");
    let (out, notes) = (dir.join("frames"), dir.join("fox.json"));
    succeeded(&capture(&[
        "--clip",
        "Survey",
        "--start",
        "0.2",
        "--frames",
        "3",
        "--fps",
        "3",
        "--yaw",
        "-50",
        "--size",
        "320x240",
        "--annotations",
        notes.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let json = read_json(&notes);
    assert_eq!(json["image"]["width"], 320);
    assert_eq!(json["image"]["height"], 240);
    let frames = json["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 3);
    for (i, frame) in frames.iter().enumerate() {
        assert_eq!(frame["index"], i);
        let model = &frame["models"][0];
        assert_eq!(model["model"], "Fox.glb");
        assert_eq!(model["clip"], "Survey");
        let time = f(&model["clip_time"]);
        let pose = marrow(&[
            "pose",
            "assets/Fox.glb",
            "--clip",
            "Survey",
            "--time",
            &time.to_string(),
            "--json",
        ]);
        assert!(pose.status.success(), "{}", stderr(&pose));
        let pose: serde_json::Value = serde_json::from_slice(&pose.stdout).unwrap();
        let (k, m) = recorded_camera(&json, i);
        let (w, h, rgba) = decode(&out.join(format!("frame_{i:04}.png")));
        let joints = model["joints"].as_array().unwrap();
        assert_eq!(joints.len(), 24, "the Fox's skin has 24 joints");
        let (mut on_fox, mut in_image) = (0, 0);
        for joint in joints {
            let node = &pose["nodes"][joint["node"].as_u64().unwrap() as usize];
            assert_eq!(node["name"], joint["name"]);
            let world: [f64; 3] = std::array::from_fn(|c| f(&node["world"][12 + c]));
            for c in 0..3 {
                assert!((world[c] - f(&joint["world"][c])).abs() < 1e-4, "{joint}");
            }
            let (pixel, depth) = project(k, m, world);
            let recorded = [f(&joint["pixel"][0]), f(&joint["pixel"][1])];
            for c in 0..2 {
                assert!(
                    (pixel[c] - recorded[c]).abs() < 0.01,
                    "frame {i}, {}: {pixel:?} projected, {recorded:?} recorded",
                    joint["name"]
                );
            }
            assert!((depth - f(&joint["depth"])).abs() < 1e-3 * depth.abs().max(1.0));
            if joint["in_image"] == true {
                in_image += 1;
                // Drawn within two pixels of the joint: joints sit inside the body.
                let (u, v) = (pixel[0] as i64, pixel[1] as i64);
                let background = &rgba[..4];
                let near = (-2..=2)
                    .flat_map(|dy| (-2..=2).map(move |dx| (u + dx, v + dy)))
                    .any(|(x, y)| {
                        (0..w as i64).contains(&x)
                            && (0..h as i64).contains(&y)
                            && rgba[((y * w as i64 + x) * 4) as usize..][..3] != background[..3]
                    });
                on_fox += near as usize;
            }
        }
        assert!(
            in_image >= 20,
            "frame {i}: only {in_image} joints in the image"
        );
        assert!(
            on_fox * 10 >= in_image * 9,
            "frame {i}: {on_fox} of {in_image} joints on the Fox"
        );
        let (drawn, _) = drawn_box(w, h, &rgba, 2).unwrap();
        let bbox: Vec<f64> = model["bbox"].as_array().unwrap().iter().map(f).collect();
        for c in 0..4 {
            // The box of vertices covers the drawn pixels' edges, to within a pixel.
            let edge = drawn[c] as f64 + if c >= 2 { 1.0 } else { 0.0 };
            assert!(
                (bbox[c] - edge).abs() < 1.5,
                "frame {i}: box {bbox:?}, drawn {drawn:?}"
            );
        }
    }
    // A destination that cannot be written is one line, before anything renders.
    let o = capture(&[
        "--annotations",
        "/nonexistent/notes.json",
        "--out",
        dir.join("x").to_str().unwrap(),
    ]);
    assert_one_line_error(&o, 1, "/nonexistent/notes.json", "");
    assert!(!dir.join("x").exists());
}
