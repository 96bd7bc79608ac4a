//! Helpers shared by the integration tests: running the `marrow` binary, finding models and
//! opening the device with the validation layer on.
#![allow(dead_code)]

use marrow::gpu::{Context, ContextOptions};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The preferred Vulkan device (lavapipe without a GPU) with the Khronos validation layer on,
/// counting its errors.
pub fn validated_context() -> std::sync::Arc<Context> {
    Context::new(&ContextOptions {
        validation: true,
        ..Default::default()
    })
    .expect("a Vulkan device (lavapipe)")
}

pub fn marrow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_marrow"))
        .args(args)
        .output()
        .expect("marrow runs")
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The bundled default model.
pub const FOX: &str = "assets/Fox.glb";

/// Every third-party sample model (glTF, COLLADA, and FBX exported from the glTF ones): the
/// bundled Fox and each `tests/assets/<Name>/<variant>/<file>`, gltfpack's quantized and
/// compressed copies included. The models made by `tools/` scripts sit directly in
/// `tests/assets/` and are not among them.
pub fn sample_models() -> Vec<PathBuf> {
    let mut out = vec![PathBuf::from(FOX)];
    for model in std::fs::read_dir("tests/assets").expect("tests/assets") {
        let model = model.unwrap().path();
        if !model.is_dir() {
            continue;
        }
        for variant in std::fs::read_dir(&model).unwrap() {
            let variant = variant.unwrap().path();
            if !variant.is_dir() {
                continue;
            }
            for file in std::fs::read_dir(&variant).unwrap() {
                let file = file.unwrap().path();
                if matches!(
                    file.extension().and_then(|e| e.to_str()),
                    Some("gltf" | "glb" | "dae" | "fbx")
                ) {
                    out.push(file);
                }
            }
        }
    }
    out.sort();
    assert!(
        out.len() >= 10,
        "expected the sample models in tests/assets"
    );
    out
}

/// A file under `tests/assets/`.
pub fn asset(relative: &str) -> PathBuf {
    Path::new("tests/assets").join(relative)
}

/// A fresh, empty folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("marrow-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Asserts a failed run printed exactly one line, naming `file` and containing `problem`.
pub fn assert_one_line_error(o: &Output, code: i32, file: &str, problem: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "exit status; stderr: {err}");
    assert!(!err.contains("panicked"), "panicked: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line, got: {err}");
    assert!(err.contains(file), "names {file}: {err}");
    assert!(err.contains(problem), "says '{problem}': {err}");
}

/// Share of pixels whose largest channel difference exceeds `threshold`.
pub fn differing(a: &[u8], b: &[u8], threshold: u8) -> f64 {
    let n = a
        .chunks(4)
        .zip(b.chunks(4))
        .filter(|(p, q)| {
            p.iter()
                .zip(q.iter())
                .any(|(x, y)| x.abs_diff(*y) > threshold)
        })
        .count();
    n as f64 / (a.len() / 4) as f64
}

/// A copy of a GLB with its JSON changed by `edit` and its binary chunk by `bin`.
pub fn edited_glb(
    path: &str,
    edit: impl FnOnce(&mut serde_json::Value),
    bin: impl FnOnce(&mut Vec<u8>),
) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let mut json: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let rest = &bytes[20 + json_len..];
    let bin_len = u32::from_le_bytes(rest[0..4].try_into().unwrap()) as usize;
    let mut data = rest[8..8 + bin_len].to_vec();
    edit(&mut json);
    bin(&mut data);
    let mut text = serde_json::to_vec(&json).unwrap();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    while !data.len().is_multiple_of(4) {
        data.push(0);
    }
    let mut out = Vec::new();
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + text.len() + 8 + data.len()) as u32).to_le_bytes());
    out.extend((text.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(text);
    out.extend((data.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(data);
    out
}
