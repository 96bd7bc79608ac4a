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
