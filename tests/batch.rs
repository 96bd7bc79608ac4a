//! `marrow capture --each` on lavapipe with validation on: one job per model (× clip), each
//! job's frames where the `--out` template puts them, a model that fails reported while the
//! others go on, the manifest, `--skip-existing`, sanitised template fields, refused
//! duplicates and shards that split a batch exactly.

mod common;
use common::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const CESIUM_MAN: &str = "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb";

fn capture(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_marrow"))
        .arg("capture")
        .args(args)
        .env("MARROW_VALIDATION", "1")
        .output()
        .expect("marrow runs")
}

fn no_validation_errors(out: &Output) {
    assert!(!stderr(out).contains("validation"), "{}", stderr(out));
    assert!(!stderr(out).contains("panicked"), "{}", stderr(out));
}

fn manifest(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}")))
        .collect()
}

/// Every file under `dir`, relative to it, sorted.
fn files_under(dir: &Path) -> Vec<String> {
    fn walk(dir: &Path, base: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, base, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().display().to_string());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

fn png_size(path: &Path) -> (u32, u32) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let info = decoder.read_info().unwrap().info().clone();
    (info.width, info.height)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn each_model_and_every_clip_writes_its_frames_and_a_manifest_line() {
    let dir = scratch("batch_all_clips");
    let template = dir.join("r/{model}/{clip}");
    let listed = dir.join("m.jsonl");
    let out = capture(&[
        "--each",
        FOX,
        CESIUM_MAN,
        "--all-clips",
        "--frames",
        "2",
        "--size",
        "64x48",
        "--out",
        s(&template),
        "--manifest",
        s(&listed),
    ]);
    no_validation_errors(&out);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 5, "a line per job and the summary: {text}");
    for (line, job) in lines.iter().zip([
        "job 0: assets/Fox.glb Survey: 2 frames",
        "job 1: assets/Fox.glb Walk: 2 frames",
        "job 2: assets/Fox.glb Run: 2 frames",
        &format!("job 3: {CESIUM_MAN} #0: 2 frames"),
    ]) {
        assert!(line.starts_with(job), "{line}");
    }
    assert!(
        lines[4].starts_with("batch: 4 jobs: 4 written, 0 skipped, 0 failed, "),
        "{}",
        lines[4]
    );
    let mut expected = Vec::new();
    for folder in ["Fox/Survey", "Fox/Walk", "Fox/Run", "CesiumMan/0"] {
        for frame in ["frame_0000.png", "frame_0001.png"] {
            expected.push(format!("r/{folder}/{frame}"));
        }
    }
    expected.push("m.jsonl".into());
    expected.sort();
    assert_eq!(files_under(&dir), expected);
    for f in expected.iter().filter(|f| f.ends_with(".png")) {
        assert_eq!(png_size(&dir.join(f)), (64, 48), "{f}");
    }
    let jobs = manifest(&listed);
    assert_eq!(jobs.len(), 4);
    for (job, (model, clip, index, folder)) in jobs.iter().zip([
        (FOX, Value::from("Survey"), 0, "Fox/Survey"),
        (FOX, Value::from("Walk"), 1, "Fox/Walk"),
        (FOX, Value::from("Run"), 2, "Fox/Run"),
        (CESIUM_MAN, Value::Null, 0, "CesiumMan/0"),
    ]) {
        assert_eq!(job["model"], model, "{job}");
        assert_eq!(job["clip"], clip, "{job}");
        assert_eq!(job["clip_index"], index, "{job}");
        assert_eq!(job["ok"], true, "{job}");
        assert!(job.get("error").is_none() && job.get("skipped").is_none());
        let outputs: Vec<PathBuf> = job["outputs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|o| PathBuf::from(o.as_str().unwrap()))
            .collect();
        assert_eq!(
            outputs,
            [
                dir.join(format!("r/{folder}/frame_0000.png")),
                dir.join(format!("r/{folder}/frame_0001.png"))
            ]
        );
    }
}

#[test]
fn a_model_that_fails_is_one_line_and_the_others_go_on() {
    let dir = scratch("batch_broken");
    let broken = dir.join("broken.glb");
    std::fs::write(&broken, "not a model").unwrap();
    let missing = dir.join("missing.glb");
    let listed = dir.join("m.jsonl");
    let out = capture(&[
        "--each",
        FOX,
        s(&broken),
        s(&missing),
        CESIUM_MAN,
        "--time",
        "0.5",
        "--size",
        "48x32",
        "--out",
        s(&dir.join("r/{model}")),
        "--manifest",
        s(&listed),
    ]);
    no_validation_errors(&out);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 3, "{err}");
    assert!(
        lines[0].starts_with(&format!("marrow: job 1: {}: ", broken.display())),
        "{err}"
    );
    assert!(
        lines[1].starts_with(&format!("marrow: job 2: {}: ", missing.display())),
        "{err}"
    );
    assert!(
        lines[2].starts_with("marrow: batch: 4 jobs: 2 written, 0 skipped, 2 failed, "),
        "{err}"
    );
    assert!(dir.join("r/Fox/frame_0000.png").is_file());
    assert!(dir.join("r/CesiumMan/frame_0000.png").is_file());
    assert!(!dir.join("r/broken").exists() && !dir.join("r/missing").exists());
    let jobs = manifest(&listed);
    let ok: Vec<&Value> = jobs.iter().map(|j| &j["ok"]).collect();
    assert_eq!(ok, [true, false, false, true]);
    assert_eq!(jobs[1]["model"], s(&broken));
    assert_eq!(jobs[1]["outputs"], serde_json::json!([]));
    assert!(
        jobs[1]["error"]
            .as_str()
            .unwrap()
            .starts_with(&broken.display().to_string()),
        "{}",
        jobs[1]
    );
    // An output that cannot be written fails that job alone.
    std::fs::create_dir_all(dir.join("w")).unwrap();
    std::fs::write(dir.join("w/Fox"), "a file where the folder would go").unwrap();
    let out = capture(&[
        "--each",
        FOX,
        CESIUM_MAN,
        "--time",
        "0",
        "--size",
        "48x32",
        "--out",
        s(&dir.join("w/{model}")),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(
        err.starts_with(&format!(
            "marrow: job 0: {FOX} Survey: {}: cannot create the output folder",
            dir.join("w/Fox").display()
        )),
        "{err}"
    );
    assert_eq!(err.lines().count(), 2, "{err}");
    assert!(dir.join("w/CesiumMan/frame_0000.png").is_file());
    // A clip that one model lacks fails that model's job alone.
    let out = capture(&[
        "--each",
        FOX,
        CESIUM_MAN,
        "--clip",
        "Walk",
        "--time",
        "0",
        "--size",
        "48x32",
        "--out",
        s(&dir.join("c/{model}")),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(
        err.starts_with(&format!(
            "marrow: job 1: {CESIUM_MAN}: no clip 'Walk' (clips: #0)\n"
        )),
        "{err}"
    );
    assert!(dir.join("c/Fox/frame_0000.png").is_file());
}

#[test]
fn skip_existing_leaves_finished_jobs_alone_and_redoes_incomplete_ones() {
    let dir = scratch("batch_skip");
    let template = dir.join("r/{model}/{clip}");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "--each",
            FOX,
            "--all-clips",
            "--frames",
            "3",
            "--size",
            "48x32",
            "--out",
            s(&template),
        ];
        args.extend_from_slice(extra);
        capture(&args)
    };
    let first = run(&[]);
    assert!(first.status.success(), "{}", stderr(&first));
    // A finished job's file stands in for a frame, to show it is not written again; the Walk
    // job loses a frame, so it is not finished.
    std::fs::write(dir.join("r/Fox/Survey/frame_0001.png"), "kept").unwrap();
    std::fs::remove_file(dir.join("r/Fox/Walk/frame_0002.png")).unwrap();
    let listed = dir.join("m.jsonl");
    let again = run(&["--skip-existing", "--manifest", s(&listed)]);
    no_validation_errors(&again);
    assert!(again.status.success(), "{}", stderr(&again));
    let text = stdout(&again);
    assert!(
        text.contains(&format!(
            "job 0: assets/Fox.glb Survey: skipped: its 3 frames are in {}",
            dir.join("r/Fox/Survey").display()
        )),
        "{text}"
    );
    assert!(
        text.contains("job 1: assets/Fox.glb Walk: 3 frames"),
        "{text}"
    );
    assert!(
        text.contains("batch: 3 jobs: 1 written, 2 skipped, 0 failed"),
        "{text}"
    );
    assert_eq!(
        std::fs::read(dir.join("r/Fox/Survey/frame_0001.png")).unwrap(),
        b"kept"
    );
    assert!(dir.join("r/Fox/Walk/frame_0002.png").is_file());
    let skipped: Vec<bool> = manifest(&listed)
        .iter()
        .map(|j| {
            assert_eq!(j["ok"], true);
            j.get("skipped") == Some(&Value::Bool(true))
        })
        .collect();
    assert_eq!(skipped, [true, false, true]);
}

#[test]
fn clip_names_cannot_place_files_outside_the_templates_folder() {
    let dir = scratch("batch_names");
    let renamed = dir.join("Renamed.glb");
    let names = ["../../x", "/etc/x", ".."];
    std::fs::write(
        &renamed,
        edited_glb(
            FOX,
            |json| {
                for (clip, name) in json["animations"]
                    .as_array_mut()
                    .unwrap()
                    .iter_mut()
                    .zip(names)
                {
                    clip["name"] = name.into();
                }
            },
            |_| {},
        ),
    )
    .unwrap();
    let out = capture(&[
        "--each",
        s(&renamed),
        "--all-clips",
        "--time",
        "0",
        "--size",
        "32x32",
        "--out",
        s(&dir.join("a/b/{clip}")),
    ]);
    no_validation_errors(&out);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        files_under(&dir),
        [
            "Renamed.glb",
            "a/b/.._.._x/frame_0000.png",
            "a/b/__/frame_0000.png",
            "a/b/_etc_x/frame_0000.png",
        ]
    );
}

#[test]
fn two_jobs_with_one_output_are_refused_before_anything_renders() {
    let dir = scratch("batch_same");
    let other = dir.join("Fox.glb");
    std::fs::copy(FOX, &other).unwrap();
    let out = capture(&["--each", FOX, s(&other), "--out", s(&dir.join("r/{model}"))]);
    assert_one_line_error(
        &out,
        1,
        &dir.join("r/Fox").display().to_string(),
        "jobs 0 (assets/Fox.glb Survey) and 1",
    );
    assert!(!dir.join("r").exists());
}

#[test]
fn bad_templates_shards_and_flags_are_one_line() {
    let dir = scratch("batch_bad");
    let r = dir.join("r");
    for (args, names, says) in [
        (
            vec!["--each", FOX, "--out", "r/{modl}"],
            "--out 'r/{modl}'",
            "no field {modl}",
        ),
        (
            vec!["--each", FOX, "--shard", "2/2", "--out", s(&r)],
            "--shard '2/2'",
            "0 <= I < N",
        ),
        (
            vec!["--each", FOX, "--shard", "x", "--out", s(&r)],
            "--shard 'x'",
            "0 <= I < N",
        ),
        (
            vec![FOX, "--shard", "0/2", "--out", s(&r)],
            "--shard",
            "give the models with --each",
        ),
        (
            vec!["--manifest", "m.jsonl", "--out", s(&r)],
            "--manifest",
            "give the models with --each",
        ),
        (
            vec!["--each", FOX, "--all-clips", "--clip", "Walk"],
            "--all-clips",
            "cannot be used with",
        ),
    ] {
        let out = capture(&args);
        let code = if names == "--all-clips" { 2 } else { 1 };
        assert_one_line_error(&out, code, names, says);
        assert!(!r.exists());
    }
    let manifest_in_missing_folder = dir.join("nowhere/m.jsonl");
    let out = capture(&[
        "--each",
        FOX,
        "--out",
        s(&r),
        "--manifest",
        s(&manifest_in_missing_folder),
    ]);
    assert_one_line_error(&out, 1, "nowhere/m.jsonl", "does not exist");
    assert!(!r.exists());
}

#[test]
fn the_shards_of_a_batch_cover_every_job_exactly_once() {
    let dir = scratch("batch_shards");
    let models = [
        FOX,
        CESIUM_MAN,
        "tests/assets/SimpleSkin/glTF-Embedded/SimpleSkin.gltf",
    ];
    // The whole batch, in one run: five jobs.
    let run = |shard: Option<String>, name: &str| -> Vec<Value> {
        let listed = dir.join(format!("{name}.jsonl"));
        let mut args = vec!["--each"];
        args.extend(models);
        let out_template = dir.join(format!("{name}/{{index}}-{{model}}-{{clip}}"));
        args.extend([
            "--all-clips",
            "--time",
            "0",
            "--size",
            "16x16",
            "--out",
            s(&out_template),
            "--manifest",
            s(&listed),
        ]);
        let shard_arg;
        if let Some(shard) = shard {
            shard_arg = shard;
            args.extend(["--shard", &shard_arg]);
        }
        let out = capture(&args);
        no_validation_errors(&out);
        assert!(out.status.success(), "{}", stderr(&out));
        manifest(&listed)
    };
    let key = |j: &Value| (j["model"].to_string(), j["clip_index"].to_string());
    let whole: Vec<(String, String)> = run(None, "whole").iter().map(key).collect();
    assert_eq!(whole.len(), 5);
    for count in [1, 2, 3, 5, 7] {
        let mut seen: BTreeMap<(String, String), usize> = BTreeMap::new();
        for index in 0..count {
            let name = format!("shard{index}of{count}");
            for job in run(Some(format!("{index}/{count}")), &name) {
                assert_eq!(job["ok"], true);
                *seen.entry(key(&job)).or_default() += 1;
                for output in job["outputs"].as_array().unwrap() {
                    assert!(Path::new(output.as_str().unwrap()).is_file(), "{job}");
                }
            }
        }
        let mut expected: Vec<(String, String)> = whole.clone();
        expected.sort();
        assert_eq!(
            seen.keys().cloned().collect::<Vec<_>>(),
            expected,
            "{count} shards"
        );
        assert!(seen.values().all(|&n| n == 1), "{count} shards: {seen:?}");
    }
}

#[test]
fn a_template_naming_files_writes_one_animation_per_job_in_folders_it_makes() {
    let dir = scratch("batch_files");
    let template = dir.join("anim/{model}/{clip}.gif");
    let listed = dir.join("m.jsonl");
    let args = [
        "--each",
        FOX,
        "--all-clips",
        "--frames",
        "3",
        "--size",
        "48x32",
        "--out",
        s(&template),
        "--manifest",
        s(&listed),
    ];
    let first = capture(&args);
    no_validation_errors(&first);
    assert!(first.status.success(), "{}", stderr(&first));
    assert_eq!(
        files_under(&dir.join("anim")),
        ["Fox/Run.gif", "Fox/Survey.gif", "Fox/Walk.gif"]
    );
    for job in manifest(&listed) {
        let outputs = job["outputs"].as_array().unwrap();
        assert_eq!(outputs.len(), 1, "{job}");
        let gif = std::fs::read(outputs[0].as_str().unwrap()).unwrap();
        assert!(gif.starts_with(b"GIF89a"), "{job}");
    }
    let again = capture(&[&args[..], &["--skip-existing"]].concat());
    assert!(again.status.success(), "{}", stderr(&again));
    assert!(
        stdout(&again).contains(&format!(
            "skipped: {} exists",
            dir.join("anim/Fox/Walk.gif").display()
        )),
        "{}",
        stdout(&again)
    );
}
