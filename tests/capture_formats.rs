//! `marrow capture` into every output format, read back by standard decoders (ffprobe and
//! Pillow): frame count, size and rate; transparency (alpha 0 around the model, 255 inside,
//! straight colour where it is partial, through blended materials); the refusals (MP4 with
//! transparency, ffmpeg missing, an unwritable destination) and failures (ffmpeg failing,
//! Ctrl-C) that leave nothing half-written; `--reference` passing and failing.

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const CESIUM_MAN: &str = "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb";

fn capture_with(args: &[&str], env: &[(&str, &str)]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_marrow"))
        .arg("capture")
        .args(args)
        .env("MARROW_VALIDATION", "1")
        .envs(env.iter().copied())
        .output()
        .expect("marrow runs")
}

fn capture(args: &[&str]) -> Output {
    capture_with(args, &[])
}

fn succeeded(out: &Output) {
    assert!(out.status.success(), "{}", stderr(out));
    assert!(!stderr(out).contains("validation"), "{}", stderr(out));
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The names in `dir`, sorted, hidden ones included.
fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    names
}

/// A Python 3 that has Pillow (Debian's python3-pil is the system python's).
fn python() -> &'static str {
    ["python3", "/usr/bin/python3"]
        .into_iter()
        .find(|p| {
            Command::new(p)
                .args(["-c", "import PIL"])
                .output()
                .is_ok_and(|o| o.status.success())
        })
        .expect("python3 with Pillow (Debian: python3-pil)")
}

/// What Pillow reads in an image file: format, frame count, size, each frame's duration in
/// milliseconds; frame `save_frame` is saved as an RGBA PNG at `to`.
fn pillow(file: &Path, save_frame: usize, to: &Path) -> serde_json::Value {
    let script = r#"
import json, sys
from PIL import Image
im = Image.open(sys.argv[1])
durations = []
for i in range(getattr(im, "n_frames", 1)):
    im.seek(i)
    durations.append(im.info.get("duration"))
    if i == int(sys.argv[2]):
        im.convert("RGBA").save(sys.argv[3])
print(json.dumps({"format": im.format, "frames": getattr(im, "n_frames", 1),
                  "size": list(im.size), "durations": durations}))
"#;
    let out = Command::new(python())
        .args(["-c", script, path(file), &save_frame.to_string(), path(to)])
        .output()
        .unwrap();
    assert!(out.status.success(), "Pillow: {}", stderr(&out));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// What ffprobe reads in a video's first stream, frames counted by decoding.
fn ffprobe(file: &Path) -> serde_json::Value {
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args(["-show_entries"])
        .arg("stream=codec_name,width,height,r_frame_rate,nb_read_frames,pix_fmt")
        .args(["-of", "json", path(file)])
        .output()
        .expect("ffprobe (Debian: ffmpeg)");
    assert!(out.status.success(), "ffprobe: {}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v["streams"][0].clone()
}

fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgba, "{}", path.display());
    pixels.truncate(info.buffer_size());
    (info.width, info.height, pixels)
}

#[test]
fn every_format_opens_in_a_standard_decoder_with_its_frames_size_and_rate() {
    let dir = scratch("formats");
    let common = ["--frames", "6", "--fps", "12", "--size", "96x64"];
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec![CESIUM_MAN];
        args.extend(common);
        args.extend(extra);
        args.extend(["--out", path(out)]);
        let o = capture(&args);
        succeeded(&o);
        assert!(
            stdout(&o).starts_with("6 frames, 96x64, ")
                && stdout(&o).trim_end().ends_with(path(out)),
            "{}",
            stdout(&o)
        );
    };

    run(&dir.join("seq"), &[]);
    assert_eq!(
        names(&dir.join("seq")),
        (0..6)
            .map(|i| format!("frame_{i:04}.png"))
            .collect::<Vec<_>>()
    );

    for (file, extra, format) in [
        ("clip.png", &[][..], "PNG"),
        ("clip.apng", &[], "PNG"),
        ("anything", &["--format", "apng"], "PNG"),
        ("clip.gif", &[], "GIF"),
    ] {
        let out = dir.join(file);
        run(&out, extra);
        let read = pillow(&out, 0, &dir.join("frame.png"));
        assert_eq!(read["format"], format, "{file}: {read}");
        assert_eq!(read["frames"], 6, "{file}: {read}");
        assert_eq!(read["size"], serde_json::json!([96, 64]), "{file}: {read}");
        let durations: Vec<f64> = read["durations"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d.as_f64().unwrap())
            .collect();
        let total: f64 = durations.iter().sum();
        // 6 frames at 12 per second: half a second (GIF counts in hundredths).
        assert!((total - 500.0).abs() < 1.0, "{file}: {durations:?}");
        assert!(
            durations.iter().all(|d| (d - 1000.0 / 12.0).abs() < 10.0),
            "{file}: {durations:?}"
        );
    }

    for (file, codec, pix_fmt, size) in [
        ("clip.mp4", "h264", "yuv420p", "96x64"),
        ("clip.webm", "vp9", "yuv420p", "96x64"),
    ] {
        let out = dir.join(file);
        run(&out, &[]);
        let probe = ffprobe(&out);
        assert_eq!(probe["codec_name"], codec, "{file}: {probe}");
        assert_eq!(probe["pix_fmt"], pix_fmt, "{file}: {probe}");
        assert_eq!(
            format!("{}x{}", probe["width"], probe["height"]),
            size,
            "{file}: {probe}"
        );
        assert_eq!(probe["r_frame_rate"], "12/1", "{file}: {probe}");
        assert_eq!(probe["nb_read_frames"], "6", "{file}: {probe}");
    }
    // Nothing but the outputs: no temporary files left beside them.
    assert!(
        names(&dir).iter().all(|n| !n.starts_with('.')),
        "{:?}",
        names(&dir)
    );
}

#[test]
fn an_odd_sized_mp4_gains_a_repeated_column_and_row() {
    let dir = scratch("odd_mp4");
    let out = dir.join("odd.mp4");
    succeeded(&capture(&[
        "--frames",
        "2",
        "--size",
        "95x63",
        "--out",
        path(&out),
    ]));
    let probe = ffprobe(&out);
    assert_eq!(
        (probe["width"].as_u64(), probe["height"].as_u64()),
        (Some(96), Some(64))
    );
    assert_eq!(probe["nb_read_frames"], "2");
    // WebM (VP9) takes odd sizes as they are.
    let out = dir.join("odd.webm");
    succeeded(&capture(&[
        "--frames",
        "2",
        "--size",
        "95x63",
        "--out",
        path(&out),
    ]));
    let probe = ffprobe(&out);
    assert_eq!(
        (probe["width"].as_u64(), probe["height"].as_u64()),
        (Some(95), Some(63))
    );
}

/// Linear colour to an sRGB byte.
fn srgb(linear: f64) -> u8 {
    let c = if linear <= 0.003_130_8 {
        linear * 12.92
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    };
    (c * 255.0).round() as u8
}

/// Unlit quads in linear colours: an opaque one on the left, and on the right two blended ones
/// at alpha 0.5, the green in front of the blue and overlapping it.
const OPAQUE: [f64; 3] = [0.8, 0.2, 0.1];
const BLUE: [f64; 3] = [0.1, 0.3, 0.9];
const GREEN: [f64; 3] = [0.2, 0.9, 0.2];

fn glass_quads() -> Vec<u8> {
    use base64::Engine;
    let positions: [f32; 12] = [
        -0.5, -0.5, 0.0, 0.5, -0.5, 0.0, 0.5, 0.5, 0.0, -0.5, 0.5, 0.0,
    ];
    let normals = [0.0f32, 0.0, 1.0].repeat(4);
    let mut b: Vec<u8> = positions.iter().flat_map(|x| x.to_le_bytes()).collect();
    b.extend(normals.iter().flat_map(|x| x.to_le_bytes()));
    b.extend([0u16, 1, 2, 0, 2, 3].iter().flat_map(|x| x.to_le_bytes()));
    let material = |c: [f64; 3], alpha: f64| {
        let mut m = serde_json::json!({
            "pbrMetallicRoughness": {"baseColorFactor": [c[0], c[1], c[2], alpha]},
            "doubleSided": true,
            "extensions": {"KHR_materials_unlit": {}}
        });
        if alpha < 1.0 {
            m["alphaMode"] = "BLEND".into();
        }
        m
    };
    let mesh = |m: u32| serde_json::json!({"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": m}]});
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"mesh": 0, "translation": [-1.3, 0.0, 0.0]},
            {"mesh": 1, "translation": [0.6, 0.0, 0.0]},
            {"mesh": 2, "translation": [1.0, 0.4, 0.4]}
        ],
        "meshes": [mesh(0), mesh(1), mesh(2)],
        "materials": [material(OPAQUE, 1.0), material(BLUE, 0.5), material(GREEN, 0.5)],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-0.5, -0.5, 0], "max": [0.5, 0.5, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 48},
            {"buffer": 0, "byteOffset": 96, "byteLength": 12}
        ],
        "buffers": [{"byteLength": b.len(), "uri": format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&b))}]
    });
    serde_json::to_vec(&gltf).unwrap()
}

fn close(p: &[u8], rgb: [u8; 3], tolerance: u8) -> bool {
    p.iter().zip(rgb).all(|(a, b)| a.abs_diff(b) <= tolerance)
}

/// Checks a transparent frame of [`glass_quads`]: what is exact for an RGBA PNG.
fn check_glass(name: &str, width: u32, rgba: &[u8]) {
    let w = width as usize;
    let pixel = |x: usize, y: usize| &rgba[(y * w + x) * 4..][..4];
    let h = rgba.len() / 4 / w;
    for (x, y) in [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)] {
        assert_eq!(pixel(x, y), [0, 0, 0, 0], "{name}: corner ({x}, {y})");
    }
    let straight = |c: [f64; 3]| c.map(srgb);
    // The green over the blue, each at 0.5: alpha 0.75 and colour (0.5 G + 0.25 B) / 0.75.
    let overlap = straight([0, 1, 2].map(|i| (0.5 * GREEN[i] + 0.25 * BLUE[i]) / 0.75));
    let (mut opaque, mut blue, mut green, mut both) = (0, 0, 0, 0);
    for p in rgba.chunks_exact(4) {
        match p[3] {
            0 => assert_eq!(p, [0, 0, 0, 0], "{name}: clear pixels are black"),
            255 => {
                assert!(close(p, straight(OPAQUE), 1), "{name}: opaque {p:?}");
                opaque += 1;
            }
            127 | 128 if close(p, straight(BLUE), 2) => blue += 1,
            127 | 128 if close(p, straight(GREEN), 2) => green += 1,
            // Anti-aliased edges of the opaque quad reach these alphas too: the overlap is
            // told apart by its colour, and `both` counts that it is there.
            191 | 192 if close(p, overlap, 2) => both += 1,
            _ => {}
        }
    }
    assert!(
        opaque > 200 && blue > 200 && green > 200 && both > 100,
        "{name}: {opaque} opaque, {blue} blue, {green} green, {both} overlapping pixels \
         (overlap should be {overlap:?})"
    );
    // Partly covered pixels of the opaque quad (anti-aliased edges) keep its colour, straight.
    let left_columns = (0..w)
        .position(|x| (0..h).any(|y| pixel(x, y)[3] > 0))
        .unwrap();
    let gap = (left_columns..w)
        .find(|&x| (0..h).all(|y| pixel(x, y)[3] == 0))
        .expect("a gap between the quads");
    for y in 0..h {
        for x in 0..gap {
            let p = pixel(x, y);
            if p[3] > 0 {
                assert!(
                    close(p, straight(OPAQUE), 3),
                    "{name}: edge ({x}, {y}) is {p:?}"
                );
            }
        }
    }
}

#[test]
fn transparent_frames_keep_alpha_through_blending_with_straight_colour() {
    let dir = scratch("transparent");
    let model = dir.join("glass.gltf");
    std::fs::write(&model, glass_quads()).unwrap();
    let run = |out: &Path, frames: &str| {
        succeeded(&capture(&[
            path(&model),
            "--transparent",
            "--frames",
            frames,
            "--size",
            "200x120",
            "--out",
            path(out),
        ]))
    };
    run(&dir.join("seq"), "1");
    let (w, _, rgba) = decode(&dir.join("seq/frame_0000.png"));
    check_glass("PNG sequence", w, &rgba);

    run(&dir.join("glass.png"), "2");
    let read = pillow(&dir.join("glass.png"), 1, &dir.join("apng_1.png"));
    assert_eq!(read["frames"], 2, "{read}");
    let (w, _, apng) = decode(&dir.join("apng_1.png"));
    check_glass("APNG", w, &apng);
    assert_eq!(apng, rgba, "the APNG holds the frames exactly");

    // GIF: one bit of alpha, cut at half coverage, and a palette.
    run(&dir.join("glass.gif"), "2");
    let read = pillow(&dir.join("glass.gif"), 1, &dir.join("gif_1.png"));
    assert_eq!(read["frames"], 2, "{read}");
    let (_, _, gif) = decode(&dir.join("gif_1.png"));
    for (i, (g, p)) in gif.chunks_exact(4).zip(rgba.chunks_exact(4)).enumerate() {
        if p[3] >= 128 {
            assert_eq!(g[3], 255, "pixel {i}: {p:?} is drawn in the GIF");
            assert!(
                close(g, [p[0], p[1], p[2]], 12),
                "pixel {i}: {g:?} for {p:?}"
            );
        } else {
            assert_eq!(g[3], 0, "pixel {i}: {p:?} is transparent in the GIF");
        }
    }

    // WebM: VP9 with an alpha plane (yuva420p), which libvpx decodes; lossy, so loosely.
    let webm = dir.join("glass.webm");
    run(&webm, "2");
    let decoded = dir.join("webm_0.png");
    let o = Command::new("ffmpeg")
        .args(["-v", "error", "-c:v", "libvpx-vp9", "-i", path(&webm)])
        .args(["-frames:v", "1", "-pix_fmt", "rgba", path(&decoded)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, _, vp9) = decode(&decoded);
    let mut counted = [0; 3];
    for (v, p) in vp9.chunks_exact(4).zip(rgba.chunks_exact(4)) {
        let class = match p[3] {
            0 => 0,
            255 => 1,
            _ => 2,
        };
        counted[class] += 1;
        match class {
            0 => assert!(v[3] <= 8, "{v:?} for a clear pixel"),
            1 => assert!(v[3] >= 247, "{v:?} for an opaque pixel"),
            _ => {}
        }
    }
    assert!(counted.iter().all(|&n| n > 100), "{counted:?}");
}

#[test]
fn mp4_refuses_transparency_before_rendering() {
    let dir = scratch("mp4_alpha");
    let out = dir.join("a.mp4");
    assert_one_line_error(
        &capture(&["--transparent", "--out", path(&out)]),
        1,
        path(&out),
        "cannot carry transparency",
    );
    assert!(names(&dir).is_empty(), "{:?}", names(&dir));
}

#[test]
fn a_missing_ffmpeg_is_one_line_and_nothing_is_written() {
    let dir = scratch("no_ffmpeg");
    let empty = dir.join("bin");
    std::fs::create_dir(&empty).unwrap();
    for file in ["a.mp4", "a.webm"] {
        let out = dir.join(file);
        assert_one_line_error(
            &capture_with(&["--out", path(&out)], &[("PATH", path(&empty))]),
            1,
            path(&out),
            "needs the ffmpeg program",
        );
    }
    assert_eq!(names(&dir), ["bin"]);
}

#[test]
fn a_failing_ffmpeg_is_reported_and_leaves_nothing() {
    let dir = scratch("bad_ffmpeg");
    let bin = dir.join("bin");
    std::fs::create_dir(&bin).unwrap();
    // Writes part of its output file, reads a little, then fails as an encoder would.
    let fake = bin.join("ffmpeg");
    std::fs::write(
        &fake,
        "#!/bin/sh\nfor last; do :; done\necho partial > \"$last\"\nhead -c 1000 >/dev/null\n\
         echo 'Error while encoding: out of cheese' >&2\nexit 1\n",
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = dir.join("clip.mp4");
    let path_var = format!("{}:{}", path(&bin), std::env::var("PATH").unwrap());
    let o = capture_with(
        &["--frames", "20", "--size", "64x64", "--out", path(&out)],
        &[("PATH", &path_var)],
    );
    assert_one_line_error(
        &o,
        1,
        path(&out),
        "ffmpeg failed: Error while encoding: out of cheese",
    );
    assert_eq!(names(&dir), ["bin"], "no output, no temporary file");
}

#[test]
fn an_unwritable_destination_is_one_line_and_nothing_is_written() {
    let dir = scratch("unwritable");
    std::fs::write(dir.join("a_file"), "x").unwrap();
    for file in [
        "no_such_folder/x.gif",
        "a_file/x.mp4",
        "no_such_folder/x.png",
    ] {
        let out = dir.join(file);
        assert_one_line_error(
            &capture(&["--out", path(&out)]),
            1,
            path(&out),
            "does not exist",
        );
    }
    let out = dir.join("x.gif");
    assert_one_line_error(
        &capture(&["--format", "mp4", "--out", path(&out)]),
        1,
        path(&out),
        "the extension says gif, not mp4",
    );
    assert_eq!(names(&dir), ["a_file"]);
}

#[test]
fn an_interrupted_single_file_capture_leaves_nothing() {
    for file in ["long.mp4", "long.gif"] {
        let dir = scratch(&format!("interrupt_{file}"));
        let out = dir.join(file);
        let mut child = Command::new(env!("CARGO_BIN_EXE_marrow"))
            .args(["capture", "--frames", "100000", "--size", "64x64"])
            .args(["--out", path(&out)])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // The temporary file appears once the output is open, after Ctrl-C is caught (for MP4,
        // once ffmpeg has its first frame).
        let temporary = dir.join(format!(".{file}.tmp"));
        let start = std::time::Instant::now();
        while !temporary.exists() {
            assert!(start.elapsed().as_secs() < 30, "{file}: no temporary file");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        std::thread::sleep(std::time::Duration::from_millis(500));
        assert!(Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap()
            .success());
        let status = child.wait().unwrap();
        let mut err = String::new();
        std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
        assert_eq!(status.code(), Some(1), "{file}: {err}");
        assert!(
            err.contains("interrupted after") && err.contains("not written"),
            "{file}: {err}"
        );
        assert!(names(&dir).is_empty(), "{file}: {:?}", names(&dir));
    }
}

fn fox_frames(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["--frames", "3", "--size", "80x60", "--out", path(out)];
    args.extend(extra);
    capture(&args)
}

#[test]
fn reference_passes_against_its_own_output_and_fails_against_a_changed_one() {
    let dir = scratch("reference");
    let reference = dir.join("reference");
    succeeded(&fox_frames(&reference, &[]));

    let again = dir.join("again");
    let o = fox_frames(&again, &["--reference", path(&reference)]);
    succeeded(&o);
    assert_eq!(
        stdout(&o).lines().count(),
        1,
        "only the summary: {}",
        stdout(&o)
    );
    assert_eq!(names(&again).len(), 3, "no difference images");

    // Paint a block of frame 1 white.
    let changed = dir.join("changed");
    std::fs::create_dir(&changed).unwrap();
    for i in 0..3 {
        let name = format!("frame_{i:04}.png");
        std::fs::copy(reference.join(&name), changed.join(&name)).unwrap();
    }
    let (w, h, mut rgba) = decode(&changed.join("frame_0001.png"));
    for y in 10..20 {
        for x in 10..30 {
            rgba[(y * w as usize + x) * 4..][..4].copy_from_slice(&[255; 4]);
        }
    }
    marrow::output::write_png(&changed.join("frame_0001.png"), (w, h), &rgba).unwrap();

    for out in [dir.join("seq"), dir.join("clip.mp4")] {
        let o = fox_frames(&out, &["--reference", path(&changed), "--threshold", "3"]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert_eq!(stderr(&o).trim_end().lines().count(), 1, "{}", stderr(&o));
        assert!(
            stderr(&o).contains("1 of 3 frames differ by more than 3/255"),
            "{}",
            stderr(&o)
        );
        let report = stdout(&o);
        assert!(
            report.contains("frame 1: differs by ") && !report.contains("frame 0:"),
            "{report}"
        );
        let image: PathBuf = if out.is_dir() {
            out.join("frame_0001.diff.png")
        } else {
            dir.join("clip.frame_0001.diff.png")
        };
        assert!(report.contains(path(&image)), "{report}");
        let (dw, dh, diff) = decode(&image);
        assert_eq!((dw, dh), (w, h));
        let red = diff
            .chunks_exact(4)
            .filter(|p| p[0] >= 128 && p[1] == 0 && p[2] == 0)
            .count();
        assert!(red > 100 && red <= 200, "{red} pixels marked");
        assert!(out.exists(), "the outputs are still written");
    }
    // Within a threshold of 255 nothing differs too much.
    succeeded(&fox_frames(
        &dir.join("loose"),
        &["--reference", path(&changed), "--threshold", "255"],
    ));

    // A missing reference image is one line naming it, before anything is written.
    std::fs::remove_file(changed.join("frame_0002.png")).unwrap();
    let out = dir.join("missing");
    let missing = changed.join("frame_0002.png");
    assert_one_line_error(
        &fox_frames(&out, &["--reference", path(&changed)]),
        1,
        path(&missing),
        "no such reference image",
    );
    assert!(!out.exists(), "the output folder is not even made");
    let o = capture(&[
        "--frames",
        "3",
        "--size",
        "40x30",
        "--reference",
        path(&reference),
        "--out",
        path(&dir.join("small")),
    ]);
    assert_one_line_error(
        &o,
        1,
        "frame_0000.png",
        "the reference image is 80x60, the frames 40x30",
    );
}

#[test]
fn mistaken_flags_are_one_line_before_anything_is_written() {
    let dir = scratch("flag_mistakes");
    let out = dir.join("x");
    let o = capture(&["--threshold", "3", "--out", path(&out)]);
    assert_one_line_error(&o, 1, "--threshold", "needs --reference");
    let o = capture(&[
        "--transparent",
        "--background",
        "#000000",
        "--out",
        path(&out),
    ]);
    assert_one_line_error(&o, 2, "--transparent", "cannot be used with");
    let o = capture(&["--format", "avi", "--out", path(&out)]);
    assert_one_line_error(&o, 2, "'avi'", "is not one of png, apng, gif, mp4, webm");
    std::fs::create_dir(&out).unwrap();
    let o = capture(&["--reference", path(&out), "--out", path(&out)]);
    assert_one_line_error(&o, 1, path(&out), "--reference must not be the folder");
    assert_eq!(names(&dir), ["x"]);
    assert!(names(&out).is_empty());
}
