//! `marrow view` in a real X11 window under Xvfb, with validation on: frames, resizes, unmap
//! and map, close; its screenshot equals `capture` of the same model, time and camera; X11 is
//! used even when `WAYLAND_DISPLAY` names no compositor; a model that fails to load leaves the
//! others running.

mod common;
use common::*;
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The X display to use: `DISPLAY` when it is live (CI starts Xvfb), else one private Xvfb
/// shared by this file's tests, which ends when the test process does.
struct Display {
    name: String,
}

/// One window test at a time: they share a display, and input goes to whichever window has it.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|p| p.into_inner())
}

static PRIVATE: std::sync::OnceLock<(String, std::sync::Mutex<Child>)> = std::sync::OnceLock::new();

impl Display {
    fn get() -> Display {
        if let Ok(name) = std::env::var("DISPLAY") {
            let number = name
                .trim_start_matches(':')
                .split('.')
                .next()
                .unwrap_or("")
                .to_string();
            if PathBuf::from(format!("/tmp/.X11-unix/X{number}")).exists() {
                return Display { name };
            }
        }
        let (name, _) = PRIVATE.get_or_init(|| {
            // -displayfd: the server picks a free display and writes its number to fd 3 (our
            // stdout). -noreset: without it the server resets whenever its last client leaves,
            // and a viewer connecting during the reset fails. The shell kills it once our end
            // of its stdin closes, so it does not outlive the tests.
            let mut server = Command::new("sh")
                .args(["-c", "Xvfb -displayfd 3 -screen 0 1600x1000x24 -nolisten tcp -noreset 3>&1 >/dev/null 2>&1 & pid=$!; cat >/dev/null; kill $pid"])
                .stdin(Stdio::piped())
                .stdout(Stdio::piped())
                .stderr(Stdio::null())
                .spawn()
                .expect("sh and Xvfb (apt-get install xvfb)");
            let mut line = String::new();
            let stdout = server.stdout.take().expect("piped");
            std::io::BufRead::read_line(&mut std::io::BufReader::new(stdout), &mut line).unwrap();
            let number: u32 = line.trim().parse().expect("Xvfb printed its display number");
            (format!(":{number}"), std::sync::Mutex::new(server))
        });
        Display { name: name.clone() }
    }
}

fn view(display: &Display, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_marrow"));
    c.arg("view")
        .args(args)
        .env("DISPLAY", &display.name)
        .env("WAYLAND_DISPLAY", "wayland-nobody-here")
        .env("MARROW_VALIDATION", "1");
    c
}

fn xdotool(display: &Display, args: &[&str]) -> Output {
    Command::new("xdotool")
        .args(args)
        .env("DISPLAY", &display.name)
        .output()
        .expect("xdotool (apt-get install xdotool)")
}

/// The X window of the viewer `child`, once it appears.
fn window_of(display: &Display, child: &mut Child) -> String {
    let start = Instant::now();
    loop {
        // By process: other windows may be open on a shared display.
        let found = xdotool(display, &["search", "--pid", &child.id().to_string()]);
        if let Some(id) = String::from_utf8_lossy(&found.stdout)
            .lines()
            .next()
            .filter(|l| !l.is_empty())
        {
            return id.to_string();
        }
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
            panic!("the viewer exited before its window was found ({status}): {err}");
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "no marrow window appeared"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Runs the viewer with the concatenation of `parts` and checks it ends cleanly.
fn view_cleanly(display: &Display, parts: &[&[&str]]) {
    clean(&view(display, &parts.concat()).output().unwrap());
}

fn clean(out: &Output) {
    assert!(out.status.success(), "{}", stderr(out));
    assert!(!stderr(out).contains("validation"), "{}", stderr(out));
}

fn pixels(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn screenshot_matches_capture_of_the_same_moment() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_shot");
    let shot = dir.join("shot.png");
    let out = view(
        &display,
        &[
            "--clip",
            "Walk",
            "--time",
            "0.25",
            "--paused",
            "--size",
            "320x240",
            "--exit-after-frames",
            "20",
            "--screenshot-at-exit",
            shot.to_str().unwrap(),
        ],
    )
    .output()
    .unwrap();
    clean(&out);
    let frames = dir.join("capture");
    let cap = Command::new(env!("CARGO_BIN_EXE_marrow"))
        .args([
            "capture",
            "--clip",
            "Walk",
            "--time",
            "0.25",
            "--size",
            "320x240",
            "--msaa",
            "1",
            "--out",
            frames.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(cap.status.success(), "{}", stderr(&cap));
    let (a, b) = (pixels(&shot), pixels(&frames.join("frame_0000.png")));
    assert_eq!((a.0, a.1), (b.0, b.1));
    let share = differing(&a.2, &b.2, 8);
    assert!(share < 0.005, "{:.2}% of pixels differ", share * 100.0);
}

#[test]
fn survives_resizes_unmapping_and_closing() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let mut child = view(
        &display,
        &["--size", "400x300", "--exit-after-frames", "100000"],
    )
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let xdotool = |args: &[&str]| xdotool(&display, args);
    let id = window_of(&display, &mut child);
    for size in [
        ["640", "480"],
        ["200", "500"],
        ["1", "1"],
        ["1024", "200"],
        ["333", "277"],
    ] {
        assert!(xdotool(&["windowsize", &id, size[0], size[1]])
            .status
            .success());
        std::thread::sleep(Duration::from_millis(150));
    }
    assert!(xdotool(&["windowunmap", &id]).status.success());
    std::thread::sleep(Duration::from_millis(200));
    assert!(xdotool(&["windowmap", &id]).status.success());
    std::thread::sleep(Duration::from_millis(200));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the viewer stopped early"
    );
    // Closing the window ends the viewer cleanly.
    assert!(
        xdotool(&["windowclose", &id]).status.success()
            || xdotool(&["windowkill", &id]).status.success()
    );
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("the viewer did not close");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(
        !err.contains("validation") && !err.contains("panicked"),
        "{err}"
    );
    assert!(
        status.success() || status.code() == Some(1) && err.contains("window"),
        "{status}: {err}"
    );
}

#[test]
fn a_model_that_fails_to_load_leaves_the_others() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let fox = PathBuf::from(FOX);
    let man = asset("CesiumMan/glTF-Binary/CesiumMan.glb");
    let out = view(
        &display,
        &[
            fox.to_str().unwrap(),
            "missing.glb",
            man.to_str().unwrap(),
            "--size",
            "320x200",
            "--exit-after-frames",
            "10",
        ],
    )
    .output()
    .unwrap();
    clean(&out);
    let err = stderr(&out);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("missing.glb: no such file"), "{err}");
    let none = view(&display, &["missing.glb", "--exit-after-frames", "10"])
        .output()
        .unwrap();
    assert_eq!(none.status.code(), Some(1));
}

#[test]
fn no_display_is_one_clear_line() {
    let out = Command::new(env!("CARGO_BIN_EXE_marrow"))
        .args(["view", "--exit-after-frames", "1"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("display"), "{err}");
}

#[test]
fn skeleton_and_weight_views_show_in_the_screenshot() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_overlays");
    let plain = dir.join("plain.png");
    let shown = dir.join("shown.png");
    // Textures off: the Fox's own orange would pass for heat.
    let common = [
        "--plain",
        "--clip",
        "Walk",
        "--time",
        "0.2",
        "--paused",
        "--size",
        "320x240",
        "--exit-after-frames",
        "5",
    ];
    view_cleanly(
        &display,
        &[
            &common[..],
            &["--screenshot-at-exit", plain.to_str().unwrap()],
        ],
    );
    view_cleanly(
        &display,
        &[
            &common[..],
            &[
                "--skeleton",
                "--weights",
                "b_Neck_04",
                "--screenshot-at-exit",
                shown.to_str().unwrap(),
            ],
        ],
    );
    let count = |path: &std::path::Path, test: &dyn Fn(&[u8]) -> bool| {
        pixels(path).2.chunks(4).filter(|p| test(p)).count()
    };
    // Bones are cyan lines; the neck's weights glow red to yellow; neither is in the plain view.
    let cyan = |p: &[u8]| p[2] > 220 && p[1] > 190 && p[0] < 170;
    let hot = |p: &[u8]| p[0] > 150 && p[2] < 60 && p[0] > p[1] + 40;
    assert_eq!(count(&plain, &cyan), 0);
    assert_eq!(count(&plain, &hot), 0);
    assert!(count(&shown, &cyan) > 30, "no bones drawn");
    assert!(count(&shown, &hot) > 30, "no heat map drawn");
    // The compute path carries the weights through its skinned vertices: the same picture.
    let by_compute = shown.with_file_name("shown_compute.png");
    view_cleanly(
        &display,
        &[
            &common[..],
            &[
                "--skeleton",
                "--weights",
                "b_Neck_04",
                "--skinning",
                "compute",
            ],
            &["--screenshot-at-exit", by_compute.to_str().unwrap()],
        ],
    );
    let share = differing(&pixels(&shown).2, &pixels(&by_compute).2, 8);
    assert!(share < 0.005, "{:.2}% of pixels differ", share * 100.0);
    let bad = view(
        &display,
        &[&common[..], &["--weights", "b_Tentacle"]].concat(),
    )
    .output()
    .unwrap();
    assert_eq!(bad.status.code(), Some(1));
    assert!(
        stderr(&bad).contains("no joint 'b_Tentacle'"),
        "{}",
        stderr(&bad)
    );
}

#[test]
fn several_placed_models_look_the_same_in_view_and_capture() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_many");
    let fox = PathBuf::from(FOX);
    let man = format!(
        "{}@0,0,60,180,30",
        asset("CesiumMan/glTF-Binary/CesiumMan.glb").display()
    );
    let shot = dir.join("shot.png");
    let models = [fox.to_str().unwrap(), man.as_str()];
    let timing = ["--clip", "0", "--time", "0.4", "--size", "320x240"];
    view_cleanly(
        &display,
        &[
            &models[..],
            &timing,
            &[
                "--paused",
                "--exit-after-frames",
                "5",
                "--screenshot-at-exit",
                shot.to_str().unwrap(),
            ],
        ],
    );
    let frames = dir.join("capture");
    let cap = Command::new(env!("CARGO_BIN_EXE_marrow"))
        .arg("capture")
        .args(
            [
                &models[..],
                &timing,
                &["--msaa", "1", "--out", frames.to_str().unwrap()],
            ]
            .concat(),
        )
        .output()
        .unwrap();
    assert!(cap.status.success(), "{}", stderr(&cap));
    let (a, b) = (pixels(&shot), pixels(&frames.join("frame_0000.png")));
    let share = differing(&a.2, &b.2, 8);
    assert!(share < 0.005, "{:.2}% of pixels differ", share * 100.0);
    // Two models are more than one: the capture of the fox alone draws fewer pixels.
    let alone = dir.join("alone");
    let one = Command::new(env!("CARGO_BIN_EXE_marrow"))
        .arg("capture")
        .args([&models[..1], &timing, &["--out", alone.to_str().unwrap()]].concat())
        .output()
        .unwrap();
    assert!(one.status.success());
    let drawn = |p: &(u32, u32, Vec<u8>)| p.2.chunks(4).filter(|c| c != &&p.2[..4]).count();
    assert_ne!(drawn(&pixels(&alone.join("frame_0000.png"))), drawn(&b));
    let bad = Command::new(env!("CARGO_BIN_EXE_marrow"))
        .args(["capture", "fox.glb@1,2"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("X,Y,Z"), "{}", stderr(&bad));
}

/// The candy wrapper twisted by dual quaternions looks in the window as a capture by the same
/// method does (`tests/capture.rs` checks that picture), not as linear blending's.
#[test]
fn the_viewer_skins_by_the_method_asked_for() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_method");
    let shot = dir.join("shot.png");
    let moment = [
        "tests/assets/CandyWrapper.gltf",
        "--clip",
        "Twist",
        "--time",
        "1",
        "--size",
        "320x240",
    ];
    view_cleanly(
        &display,
        &[
            &moment[..],
            &["--skinning-method", "dual-quaternion"],
            &["--paused", "--exit-after-frames", "4"],
            &["--screenshot-at-exit", shot.to_str().unwrap()],
        ],
    );
    let capture = |method: &str| {
        let frames = dir.join(method);
        let cap = Command::new(env!("CARGO_BIN_EXE_marrow"))
            .arg("capture")
            .args(moment)
            .args(["--skinning-method", method, "--msaa", "1"])
            .args(["--out", frames.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(cap.status.success(), "{}", stderr(&cap));
        pixels(&frames.join("frame_0000.png")).2
    };
    let shot = pixels(&shot).2;
    // The twisted middle's folds are fine detail, so a few of their edge pixels may differ;
    // linear blending's collapsed middle differs far more.
    let same = differing(&shot, &capture("dual-quaternion"), 8);
    let other = differing(&shot, &capture("linear"), 8);
    assert!(
        same < 0.01 && other > 4.0 * same,
        "{:.2}% of pixels differ from the capture by the same method, {:.2}% from linear \
         blending's",
        same * 100.0,
        other * 100.0
    );
}

/// The crowd of the capture golden, in the window, by both skinning paths.
#[test]
fn a_crowd_in_the_window_matches_the_capture_golden() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_crowd");
    let fox = PathBuf::from(FOX);
    let (_, _, want) = pixels(std::path::Path::new("tests/golden/fox_crowd_9.png"));
    for skinning in ["vertex", "compute"] {
        let shot = dir.join(format!("{skinning}.png"));
        view_cleanly(
            &display,
            &[
                &[fox.to_str().unwrap()][..],
                &["--instances", "9", "--mixed-clips", "--skinning", skinning],
                &["--time", "0.4", "--size", "320x240", "--paused"],
                &["--exit-after-frames", "4"],
                &["--screenshot-at-exit", shot.to_str().unwrap()],
            ],
        );
        let (_, _, got) = pixels(&shot);
        let share = differing(&want, &got, 8);
        assert!(share < 0.005, "{skinning}: {:.2}% differ", share * 100.0);
    }
}

/// The same crowd played from bakes in the window, the panel open on its greyed-out controls:
/// at 120 samples a second (a multiple of the Fox's key rate) it draws the golden picture too.
#[test]
fn a_baked_crowd_in_the_window_matches_the_capture_golden() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_baked_crowd");
    let fox = PathBuf::from(FOX);
    let (_, _, want) = pixels(std::path::Path::new("tests/golden/fox_crowd_9.png"));
    for (skinning, animation) in [
        ("vertex", "baked=120"),
        ("compute", "baked=120"),
        ("vertex", "vertex-baked=120"),
    ] {
        let shot = dir.join(format!("{skinning}-{animation}.png"));
        view_cleanly(
            &display,
            &[
                &[fox.to_str().unwrap()][..],
                &["--instances", "9", "--mixed-clips", "--skinning", skinning],
                &["--animation", animation],
                &["--time", "0.4", "--size", "320x240", "--paused"],
                &["--exit-after-frames", "4"],
                &["--screenshot-at-exit", shot.to_str().unwrap()],
            ],
        );
        let (_, _, got) = pixels(&shot);
        let share = differing(&want, &got, 8);
        assert!(
            share < 0.005,
            "{skinning} {animation}: {:.2}% differ",
            share * 100.0
        );
    }
    // With the panel open on its controls, the viewer runs a baked crowd cleanly.
    view_cleanly(
        &display,
        &[
            &[fox.to_str().unwrap()][..],
            &["--instances", "4", "--animation", "baked", "--skeleton"],
            &["--size", "640x360", "--exit-after-frames", "5"],
        ],
    );
}

#[test]
fn the_key_list_is_drawn_on_screen() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_keys");
    let with = dir.join("with.png");
    let without = dir.join("without.png");
    let common = ["--size", "640x360", "--exit-after-frames", "3", "--paused"];
    view_cleanly(
        &display,
        &[
            &common[..],
            &["--keys", "--screenshot-at-exit", with.to_str().unwrap()],
        ],
    );
    view_cleanly(
        &display,
        &[
            &common[..],
            &["--screenshot-at-exit", without.to_str().unwrap()],
        ],
    );
    // The top-left corner: a near-black panel with light glyphs, instead of the background.
    let corner = |path: &std::path::Path| {
        let (w, _, p) = pixels(path);
        let at = |x: u32, y: u32| &p[((y * w + x) * 4) as usize..][..3];
        let dark = (0..60)
            .flat_map(|y| (0..300).map(move |x| (x, y)))
            .filter(|&(x, y)| at(x, y).iter().all(|&c| c < 20))
            .count();
        let light = (0..60)
            .flat_map(|y| (0..300).map(move |x| (x, y)))
            .filter(|&(x, y)| at(x, y).iter().all(|&c| c > 200))
            .count();
        (dark, light)
    };
    let (dark, light) = corner(&with);
    assert!(
        dark > 5000 && light > 500,
        "panel {dark}, glyph pixels {light}"
    );
    assert_eq!(corner(&without), (0, 0));
}

#[test]
fn every_sample_model_opens() {
    let _one_at_a_time = serial();
    let display = Display::get();
    for model in sample_models() {
        let out = view(
            &display,
            &[
                model.to_str().unwrap(),
                "--size",
                "200x150",
                "--exit-after-frames",
                "3",
            ],
        )
        .output()
        .unwrap();
        assert!(
            out.status.success(),
            "{}: {}",
            model.display(),
            stderr(&out)
        );
        assert!(
            !stderr(&out).contains("validation"),
            "{}: {}",
            model.display(),
            stderr(&out)
        );
    }
}

#[test]
fn dragging_orbits_and_keys_reach_the_viewer() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_input");
    let still = dir.join("still.png");
    let moved = dir.join("moved.png");
    let common = [
        "--clip", "Walk", "--time", "0.2", "--paused", "--size", "320x240",
    ];
    view_cleanly(
        &display,
        &[
            &common[..],
            &[
                "--exit-after-frames",
                "3",
                "--screenshot-at-exit",
                still.to_str().unwrap(),
            ],
        ],
    );
    let mut child = view(
        &display,
        &[
            &common[..],
            &[
                "--exit-after-frames",
                "100000",
                "--screenshot-at-exit",
                moved.to_str().unwrap(),
            ],
        ]
        .concat(),
    )
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let xdotool = |args: &[&str]| xdotool(&display, args);
    let id = window_of(&display, &mut child);
    std::thread::sleep(Duration::from_millis(300));
    xdotool(&["windowfocus", &id]);
    // Orbit a quarter of the window to the right, then show the skeleton with K.
    for step in [
        &["mousemove", "--window", &id, "100", "120"][..],
        &["mousedown", "1"],
        &["mousemove", "--window", &id, "160", "120"],
        &["mousemove", "--window", &id, "220", "130"],
        &["mouseup", "1"],
        &["key", "k"],
    ] {
        xdotool(step);
        std::thread::sleep(Duration::from_millis(100));
    }
    xdotool(&["windowclose", &id]);
    let status = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(status.success(), "{err}");
    assert!(!err.contains("validation"), "{err}");
    let (a, b) = (pixels(&still), pixels(&moved));
    let differing =
        a.2.chunks(4)
            .zip(b.2.chunks(4))
            .filter(|(p, q)| p != q)
            .count();
    assert!(
        differing > 2000,
        "the view did not change ({differing} pixels)"
    );
    let cyan =
        b.2.chunks(4)
            .filter(|p| p[2] > 220 && p[1] > 190 && p[0] < 170)
            .count();
    assert!(cyan > 30, "K did not show the skeleton");
}

/// A device lost while the window is open (rehearsed with MARROW_LOSE_DEVICE_AT): one line,
/// exit 1, the window closed, no panic and no validation error.
#[test]
fn a_lost_device_closes_the_viewer_with_one_line() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let started = std::time::Instant::now();
    let out = view(
        &display,
        &["--size", "320x240", "--exit-after-frames", "1000"],
    )
    .env("MARROW_LOSE_DEVICE_AT", "10")
    .output()
    .unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("the GPU device was lost"), "{err}");
    assert!(
        !err.contains("panicked") && !err.contains("validation"),
        "{err}"
    );
    assert!(started.elapsed().as_secs() < 20);
}

/// What the window `id` shows on screen, the panel included (screenshots never have it), read
/// with xwd: width, height and one RGB triple per pixel.
fn on_screen(display: &Display, id: &str) -> (u32, u32, Vec<[u8; 3]>) {
    let out = Command::new("xwd")
        .args(["-id", id, "-silent"])
        .env("DISPLAY", &display.name)
        .output()
        .expect("xwd (apt-get install x11-apps)");
    assert!(out.status.success(), "{}", stderr(&out));
    let d = out.stdout;
    let word = |i: usize| u32::from_be_bytes(d[i * 4..i * 4 + 4].try_into().unwrap());
    let (header, width, height) = (word(0) as usize, word(4), word(5));
    let (lsb_first, bits, row) = (word(7) == 0, word(11), word(12) as usize);
    assert_eq!(bits, 32, "a 24-bit display stores 32 bits a pixel");
    let pixels = &d[header + word(19) as usize * 12..];
    let rgb = (0..height as usize)
        .flat_map(|y| (0..width as usize).map(move |x| (y, x)))
        .map(|(y, x)| {
            let p = &pixels[y * row + x * 4..][..4];
            match lsb_first {
                true => [p[2], p[1], p[0]],
                false => [p[1], p[2], p[3]],
            }
        })
        .collect();
    (width, height, rgb)
}

/// The panel's widget rectangles in window pixels, once the viewer has written them to
/// `path` with `--panel-layout`.
fn layout(path: &std::path::Path, child: &mut Child) -> serde_json::Value {
    let start = Instant::now();
    loop {
        if let Some(v) = std::fs::read_to_string(path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
        {
            return v;
        }
        assert!(child.try_wait().unwrap().is_none(), "the viewer stopped");
        assert!(start.elapsed() < Duration::from_secs(30), "no panel layout");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The rectangle named `name` in a panel layout, as (left, top, right, bottom) pixels.
fn place(layout: &serde_json::Value, name: &str) -> (f64, f64, f64, f64) {
    let r = layout[name]
        .as_array()
        .unwrap_or_else(|| panic!("no '{name}' in {layout}"));
    let v = |i: usize| r[i].as_f64().unwrap();
    (v(0), v(1), v(2), v(3))
}

/// Share of the pixels inside `rect` of a window's `screen` that have the panel's colour
/// (egui's dark grey) rather than the scene's.
fn panel_share(screen: &(u32, u32, Vec<[u8; 3]>), rect: (f64, f64, f64, f64)) -> f64 {
    let (w, _, p) = screen;
    let (mut inside, mut grey) = (0, 0);
    for y in rect.1 as u32 + 2..rect.3 as u32 - 2 {
        for x in rect.0 as u32 + 2..rect.2 as u32 - 2 {
            inside += 1;
            let c = p[(y * w + x) as usize];
            // #303038, the default background, is bluer than egui's neutral greys.
            if c[0] == c[1] && c[1] == c[2] && c[0] < 40 {
                grey += 1;
            }
        }
    }
    grey as f64 / inside.max(1) as f64
}

/// Waits for the viewer `child` to close after its window `id` is closed, and checks it ended
/// cleanly.
fn close(display: &Display, id: &str, child: &mut Child) {
    xdotool(display, &["windowclose", id]);
    let status = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(status.success(), "{err}");
    assert!(
        !err.contains("validation") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn the_panel_toggles_with_f1_and_keeps_its_drags_from_the_scene() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_panel_toggle");
    let (still, dragged) = (dir.join("still.png"), dir.join("dragged.png"));
    let report = dir.join("layout.json");
    let common = [
        "--clip", "Walk", "--time", "0.2", "--paused", "--size", "640x360",
    ];
    view_cleanly(
        &display,
        &[
            &common[..],
            &["--exit-after-frames", "3"],
            &["--screenshot-at-exit", still.to_str().unwrap()],
        ],
    );
    let mut child = view(
        &display,
        &[
            &common[..],
            &["--panel-layout", report.to_str().unwrap()],
            &["--screenshot-at-exit", dragged.to_str().unwrap()],
        ]
        .concat(),
    )
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let id = window_of(&display, &mut child);
    let panel = place(&layout(&report, &mut child), "panel");
    assert!(panel.0 > 200.0 && panel.2 >= 639.0, "{panel:?}");
    std::thread::sleep(Duration::from_millis(300));
    xdotool(&display, &["windowfocus", &id]);
    let shown = panel_share(&on_screen(&display, &id), panel);
    assert!(shown > 0.5, "the panel is not on screen ({shown:.2})");
    // A drag that starts on the panel does not orbit.
    let y = ((panel.1 + panel.3) / 2.0).to_string();
    let x = |dx: f64| (panel.0 + dx).to_string();
    for step in [
        &["mousemove", "--window", &id, &x(20.0), &y][..],
        &["mousedown", "1"],
        &["mousemove", "--window", &id, &x(60.0), &y],
        &["mousemove", "--window", &id, &x(100.0), &y],
        &["mouseup", "1"],
    ] {
        xdotool(&display, step);
        std::thread::sleep(Duration::from_millis(100));
    }
    // F1 hides the panel and shows it again.
    xdotool(&display, &["key", "F1"]);
    std::thread::sleep(Duration::from_millis(400));
    let hidden = panel_share(&on_screen(&display, &id), panel);
    assert!(hidden < 0.05, "F1 left the panel on screen ({hidden:.2})");
    xdotool(&display, &["key", "F1"]);
    std::thread::sleep(Duration::from_millis(400));
    let again = panel_share(&on_screen(&display, &id), panel);
    assert!(again > 0.5, "F1 did not show the panel again ({again:.2})");
    // The panel follows a resize.
    xdotool(&display, &["windowsize", &id, "900", "500"]);
    let moved = layout_when(&report, &mut child, |l| {
        place(l, "panel").2 >= 899.0 && place(l, "panel").3 >= 499.0
    });
    std::thread::sleep(Duration::from_millis(300));
    let resized = panel_share(&on_screen(&display, &id), place(&moved, "panel"));
    assert!(resized > 0.5, "no panel after a resize ({resized:.2})");
    xdotool(&display, &["windowsize", &id, "640", "360"]);
    layout_when(&report, &mut child, |l| place(l, "panel").2 < 641.0);
    close(&display, &id, &mut child);
    // The screenshot has no panel, and the drag left the camera where it was.
    let share = differing(&pixels(&still).2, &pixels(&dragged).2, 0);
    assert_eq!(share, 0.0, "{:.2}% of pixels differ", share * 100.0);
    // --no-panel starts without it.
    let mut child = view(&display, &[&common[..], &["--no-panel"]].concat())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let id = window_of(&display, &mut child);
    std::thread::sleep(Duration::from_millis(1500));
    let none = panel_share(&on_screen(&display, &id), panel);
    assert!(none < 0.05, "--no-panel showed the panel ({none:.2})");
    close(&display, &id, &mut child);
}

/// A paused viewer that nothing changes draws nothing: over two seconds of waiting it presents
/// no more frames than its start and the input below need (a viewer drawing all the time
/// presents hundreds here even on a loaded machine), yet a key still reaches it and is drawn.
/// Without the panel: after start egui's scroll area asks for frames of its own while its bars
/// settle (some tens of frames, then none), so a count with it open would measure egui.
#[test]
fn an_idle_viewer_draws_only_when_something_changes() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let mut child = view(
        &display,
        &[
            "--clip",
            "Walk",
            "--time",
            "0.2",
            "--paused",
            "--size",
            "320x240",
            "--no-panel",
        ],
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let id = window_of(&display, &mut child);
    xdotool(&display, &["windowfocus", &id]);
    std::thread::sleep(Duration::from_millis(800));
    let still = on_screen(&display, &id);
    std::thread::sleep(Duration::from_millis(2000));
    xdotool(&display, &["key", "k"]);
    std::thread::sleep(Duration::from_millis(500));
    let skeleton = on_screen(&display, &id);
    close(&display, &id, &mut child);
    let mut out = String::new();
    std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut out).unwrap();
    let frames: u64 = out
        .split_whitespace()
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no frame count in {out:?}"));
    assert!(frames <= 12, "an idle viewer drew {frames} frames");
    let cyan = skeleton
        .2
        .iter()
        .zip(&still.2)
        .filter(|(p, q)| p != q && p[2] > 220 && p[1] > 190 && p[0] < 170)
        .count();
    assert!(cyan > 30, "K was not drawn ({cyan} new skeleton pixels)");
}

/// The panel layout written to `path` once `ready` holds for it.
fn layout_when(
    path: &std::path::Path,
    child: &mut Child,
    ready: impl Fn(&serde_json::Value) -> bool,
) -> serde_json::Value {
    let start = Instant::now();
    loop {
        let l = layout(path, child);
        if ready(&l) {
            return l;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "layout {l}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `marrow capture` of the Fox with `args`, its one frame's pixels.
fn capture_frame(dir: &std::path::Path, args: &[&str]) -> (u32, u32, Vec<u8>) {
    let out_dir = dir.join("capture");
    let _ = std::fs::remove_dir_all(&out_dir);
    let cap = Command::new(env!("CARGO_BIN_EXE_marrow"))
        .arg("capture")
        .args(args)
        // One sample per pixel, as the viewer draws.
        .args(["--msaa", "1", "--out", out_dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(cap.status.success(), "{}", stderr(&cap));
    pixels(&out_dir.join("frame_0000.png"))
}

/// A viewer process, killed if a test fails before closing it.
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A viewer started with `args` and `--panel-layout` into `dir`, with its window and layout; with
/// no frame count, it draws only when something changes, as a user's viewer does.
fn panel_viewer(
    display: &Display,
    dir: &std::path::Path,
    args: &[&str],
) -> (Running, String, std::path::PathBuf) {
    let report = dir.join("layout.json");
    let _ = std::fs::remove_file(&report);
    let mut child = view(
        display,
        &[args, &["--panel-layout", report.to_str().unwrap()]].concat(),
    )
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let id = window_of(display, &mut child);
    let mut child = Running(child);
    layout(&report, &mut child.0);
    std::thread::sleep(Duration::from_millis(300));
    xdotool(display, &["windowfocus", &id]);
    (child, id, report)
}

/// Clicks the middle of `rect` in window `id`.
fn click(display: &Display, id: &str, rect: (f64, f64, f64, f64)) {
    let (x, y) = ((rect.0 + rect.2) / 2.0, (rect.1 + rect.3) / 2.0);
    xdotool(
        display,
        &[
            "mousemove",
            "--window",
            id,
            &(x as i32).to_string(),
            &(y as i32).to_string(),
        ],
    );
    std::thread::sleep(Duration::from_millis(150));
    xdotool(display, &["click", "1"]);
    std::thread::sleep(Duration::from_millis(150));
}

#[test]
fn clicking_a_clip_in_the_panel_plays_it() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_panel_clip");
    let shot = dir.join("shot.png");
    let (mut child, id, report) = panel_viewer(
        &display,
        &dir,
        &[
            "--clip",
            "Survey",
            "--paused",
            "--size",
            "640x480",
            "--screenshot-at-exit",
            shot.to_str().unwrap(),
        ],
    );
    let l = layout(&report, &mut child.0);
    // Walk is clip 1 of the first (only) model; framing all afterwards frames it as capture
    // does.
    click(&display, &id, place(&l, "clip 0 1"));
    click(&display, &id, place(&l, "frame all (F)"));
    // Past the cross-fade, which runs while paused.
    std::thread::sleep(Duration::from_millis(800));
    close(&display, &id, &mut child.0);
    let want = capture_frame(
        &dir,
        &["--clip", "Walk", "--time", "0", "--size", "640x480"],
    );
    let share = differing(&pixels(&shot).2, &want.2, 8);
    assert!(share < 0.005, "{:.2}% of pixels differ", share * 100.0);
}

/// The panel is drawn into an image of its own, redrawn where it changes and copied onto every
/// frame: while the clip plays, the timeline on screen follows it (its playhead moves), and the
/// rest of the panel stays drawn.
#[test]
fn the_panel_on_screen_follows_the_playing_clip() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_panel_playing");
    let (mut child, id, report) =
        panel_viewer(&display, &dir, &["--clip", "Walk", "--size", "640x720"]);
    let l = layout(&report, &mut child.0);
    let (bar, panel) = (place(&l, "scrubber"), place(&l, "panel"));
    assert!(bar.3 < 720.0, "the timeline is off the window: {bar:?}");
    let changed_in = |a: &(u32, u32, Vec<[u8; 3]>), b: &(u32, u32, Vec<[u8; 3]>), r| {
        let (x0, y0, x1, y1): (f64, f64, f64, f64) = r;
        (y0 as u32..y1 as u32)
            .flat_map(|y| (x0 as u32..x1 as u32).map(move |x| (y * a.0 + x) as usize))
            .filter(|&i| a.2[i] != b.2[i])
            .count()
    };
    let before = on_screen(&display, &id);
    std::thread::sleep(Duration::from_millis(250));
    let after = on_screen(&display, &id);
    close(&display, &id, &mut child.0);
    assert!(
        changed_in(&before, &after, bar) > 10,
        "the timeline did not move on screen"
    );
    let shown = panel_share(&after, panel);
    assert!(shown > 0.5, "the panel is not on screen ({shown:.2})");
}

#[test]
fn dragging_the_scrubber_seeks_to_the_time_under_the_pointer() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_panel_scrub");
    let shot = dir.join("shot.png");
    let (mut child, id, report) = panel_viewer(
        &display,
        &dir,
        &[
            "--clip",
            "Walk",
            "--paused",
            "--size",
            "640x480",
            "--screenshot-at-exit",
            shot.to_str().unwrap(),
        ],
    );
    let bar = place(&layout(&report, &mut child.0), "scrubber");
    let y = (((bar.1 + bar.3) / 2.0) as i32).to_string();
    let left = bar.0.ceil() as i32 + 3;
    let stop = (bar.0 + 0.37 * (bar.2 - bar.0)) as i32;
    for step in [
        &["mousemove", "--window", &id, &left.to_string(), &y][..],
        &["mousedown", "1"],
        &["mousemove", "--window", &id, &(stop + 30).to_string(), &y],
        &["mousemove", "--window", &id, &stop.to_string(), &y],
        &["mouseup", "1"],
    ] {
        xdotool(&display, step);
        std::thread::sleep(Duration::from_millis(150));
    }
    std::thread::sleep(Duration::from_millis(300));
    close(&display, &id, &mut child.0);
    // Walk is 0.7083333 s long (marrow inspect).
    let time = (stop as f64 - bar.0) / (bar.2 - bar.0) * 0.708_333_3;
    let want = capture_frame(
        &dir,
        &[
            "--clip",
            "Walk",
            "--time",
            &format!("{time:.6}"),
            "--size",
            "640x480",
        ],
    );
    let share = differing(&pixels(&shot).2, &want.2, 8);
    assert!(
        share < 0.005,
        "at {time:.4} s: {:.2}% of pixels differ",
        share * 100.0
    );
    // Not the time it started at: the drag moved the clock.
    let start = capture_frame(
        &dir,
        &["--clip", "Walk", "--time", "0", "--size", "640x480"],
    );
    assert!(differing(&pixels(&shot).2, &start.2, 8) > 0.005);
}

#[test]
fn clicking_a_joint_in_the_tree_shows_its_weights() {
    let _one_at_a_time = serial();
    let display = Display::get();
    let dir = scratch("view_panel_joint");
    let (clicked, by_flag) = (dir.join("clicked.png"), dir.join("flag.png"));
    let common = [
        "--plain", "--clip", "Walk", "--time", "0.2", "--paused", "--size", "640x800",
    ];
    let (mut child, id, report) = panel_viewer(
        &display,
        &dir,
        &[
            &common[..],
            &["--screenshot-at-exit", clicked.to_str().unwrap()],
        ]
        .concat(),
    );
    let row = place(&layout(&report, &mut child.0), "joint b_Neck_04");
    assert!(row.3 < 800.0, "the joint's row is off the window: {row:?}");
    click(&display, &id, row);
    std::thread::sleep(Duration::from_millis(300));
    close(&display, &id, &mut child.0);
    view_cleanly(
        &display,
        &[
            &common[..],
            &[
                "--no-panel",
                "--weights",
                "b_Neck_04",
                "--exit-after-frames",
                "3",
            ],
            &["--screenshot-at-exit", by_flag.to_str().unwrap()],
        ],
    );
    let share = differing(&pixels(&clicked).2, &pixels(&by_flag).2, 0);
    assert_eq!(share, 0.0, "{:.2}% of pixels differ", share * 100.0);
}
