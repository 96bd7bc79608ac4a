//! The repository stands on its own: a user's clone has no folder beside it, so nothing the
//! build, the tests, the benchmarks, the fuzzing or CI run may name one, and every file under
//! `tests/assets/` has its source and licence in `tests/assets/LICENSES.md`.

use std::path::{Path, PathBuf};

fn files_under(path: &Path, out: &mut Vec<PathBuf>) {
    if path.is_dir() {
        let mut entries: Vec<_> = std::fs::read_dir(path)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        for entry in entries {
            files_under(&entry, out);
        }
    } else if path.is_file() {
        out.push(path.to_path_buf());
    }
}

#[test]
fn nothing_reads_outside_the_repository() {
    // Spelled in two pieces so this file does not match itself.
    let outside = format!("../{}", "shared");
    let mut files = Vec::new();
    for root in [
        "src",
        "tests",
        "benches",
        "fuzz",
        "tools",
        "examples",
        "shaders",
        "build.rs",
        "Cargo.toml",
        ".ci",
    ] {
        files_under(Path::new(root), &mut files);
    }
    assert!(files.len() > 50, "found only {} files", files.len());
    let offenders: Vec<_> = files
        .iter()
        .filter(|f| {
            std::fs::read(f)
                .map(|bytes| {
                    bytes
                        .windows(outside.len())
                        .any(|w| w == outside.as_bytes())
                })
                .unwrap_or(false)
        })
        .collect();
    assert!(
        offenders.is_empty(),
        "these files name {outside}, which a user's clone does not have: {offenders:?}"
    );
}

#[test]
fn every_test_asset_has_its_licence_note() {
    let notes = std::fs::read_to_string("tests/assets/LICENSES.md").unwrap();
    let mut files = Vec::new();
    files_under(Path::new("tests/assets"), &mut files);
    let unnamed: Vec<_> = files
        .iter()
        .filter(|f| f.file_name().unwrap() != "LICENSES.md")
        .filter(|f| !notes.contains(&*f.file_name().unwrap().to_string_lossy()))
        .collect();
    assert!(
        unnamed.is_empty(),
        "tests/assets/LICENSES.md does not name {unnamed:?}"
    );
}
