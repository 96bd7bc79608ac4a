//! `marrow bench`: a short sweep over every skinning path writes a table, JSON with every
//! figure, CSV and an SVG plot, validation on; bad requests fail before anything is measured.

mod common;
use common::*;
use std::process::Command;

fn bench(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_marrow"))
        .arg("bench")
        .args(args)
        .env("MARROW_VALIDATION", "1")
        .output()
        .expect("marrow runs")
}

const STATS: [&str; 10] = [
    "frame_ms",
    "sample_ms",
    "hierarchy_ms",
    "palette_ms",
    "animate_wall_ms",
    "upload_ms",
    "record_ms",
    "gpu_compute_ms",
    "gpu_pass_ms",
    "gpu_total_ms",
];

#[test]
fn a_short_sweep_reports_every_figure() {
    let dir = scratch("bench_sweep");
    let (json, csv, svg) = (dir.join("b.json"), dir.join("b.csv"), dir.join("b.svg"));
    let o = bench(&[
        "--sweep",
        "1,4",
        "--frames",
        "5",
        "--batch",
        "2",
        "--warmup",
        "2",
        "--size",
        "160x90",
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    for path in ["vertex", "compute", "none"] {
        assert!(table.contains(path), "{table}");
    }
    assert!(table.contains("skinning overhead"), "{table}");

    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert!(!r["device"]["name"].as_str().unwrap().is_empty());
    assert!(!r["device"]["driver"].as_str().unwrap().is_empty());
    assert_eq!(r["model"], "Fox.glb");
    assert_eq!(r["vertices_per_instance"], 1728);
    assert_eq!(r["joints_per_instance"], 24);
    assert_eq!(
        (r["width"].as_u64(), r["height"].as_u64()),
        (Some(160), Some(90))
    );
    assert_eq!(r["gpu_timestamps"], true, "lavapipe has timestamps");
    let configs = r["configs"].as_array().unwrap();
    assert_eq!(configs.len(), 6);
    for c in configs {
        let instances = c["instances"].as_u64().unwrap();
        assert_eq!(c["skinned_vertices"].as_u64(), Some(1728 * instances));
        assert!(c["frames_per_second"].as_f64().unwrap() > 0.0);
        for stat in STATS {
            let s = &c[stat];
            let (min, median, p95, max) = (
                s["min"].as_f64().unwrap(),
                s["median"].as_f64().unwrap(),
                s["p95"].as_f64().unwrap(),
                s["max"].as_f64().unwrap(),
            );
            assert!(
                0.0 <= min && min <= median && median <= p95 && p95 <= max,
                "{stat} of {c}"
            );
        }
        assert!(c["frame_ms"]["min"].as_f64().unwrap() > 0.0, "{c}");
        assert!(c["gpu_pass_ms"]["median"].as_f64().unwrap() > 0.0, "{c}");
        let compute = c["gpu_compute_ms"]["median"].as_f64().unwrap();
        assert_eq!(c["skinning"] == "compute", compute > 0.0, "{c}");
    }
    // Resident for animation: 24 joints' palettes of three rows of four floats in each of the
    // two frames in flight; on the compute path also each frame's skinned copy of every
    // vertex of every instance.
    let resident = |n: u64, path: &str| {
        configs
            .iter()
            .find(|c| c["instances"] == n && c["skinning"] == path)
            .and_then(|c| c["animation_bytes"].as_u64())
            .unwrap()
    };
    for n in [1, 4] {
        assert_eq!(resident(n, "vertex"), 24 * 48 * 2 * n);
        let skinned = resident(n, "compute") - resident(n, "vertex");
        assert!(skinned > 0 && skinned % (1728 * n * 2) == 0, "{skinned}");
    }
    let ratios = r["ratios"].as_array().unwrap();
    assert_eq!(ratios.len(), 2);
    // Five frames in turns of two: three turns, the last of one frame.
    assert_eq!(
        (r["turns"].as_u64(), r["batch"].as_u64()),
        (Some(3), Some(2))
    );
    for x in ratios {
        for path in ["vertex", "compute"] {
            assert!(x[format!("{path}_over_none")].as_f64().unwrap() > 0.0);
            let spread = &x[format!("{path}_over_none_spread")];
            let (low, high) = (
                spread["low"].as_f64().unwrap(),
                spread["high"].as_f64().unwrap(),
            );
            assert!(0.0 < low && low <= high, "{x}");
        }
    }
    let runner_up = &r["runner_up"];
    assert!(["vertex", "compute"].contains(&runner_up["path"].as_str().unwrap()));
    assert_ne!(runner_up["path"], r["fastest"]);
    assert!(runner_up["ratio"].as_f64().unwrap() >= 1.0, "{runner_up}");
    let (low, high) = (
        runner_up["spread"]["low"].as_f64().unwrap(),
        runner_up["spread"]["high"].as_f64().unwrap(),
    );
    assert_eq!(
        runner_up["within_spread"].as_bool(),
        Some(low <= 1.0 && 1.0 <= high)
    );
    assert!(table.contains("3 turns of up to 2 frames"), "{table}");
    let overhead = r["skinning_overhead_ratio"].as_f64().unwrap();
    assert_eq!(Some(overhead), ratios[1]["vertex_over_none"].as_f64());
    assert!(["vertex", "compute"].contains(&r["fastest"].as_str().unwrap()));

    let csv = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 7, "{csv}");
    let columns = lines[0].split(',').count();
    assert_eq!(columns, 10 + 4 * STATS.len());
    assert!(lines.iter().all(|l| l.split(',').count() == columns));

    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert_eq!(svg.matches("<polyline").count(), 3);
    assert_eq!(svg.matches("<circle").count(), 6);
    // Only the three outputs were written: no temporary or probe files left.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 3);
}

#[test]
fn a_run_skins_by_the_method_asked_for_and_says_so() {
    let dir = scratch("bench_method");
    let json = dir.join("b.json");
    let o = bench(&[
        "--instances",
        "2",
        "--frames",
        "2",
        "--warmup",
        "1",
        "--size",
        "160x90",
        "--skinning-method",
        "dual-quaternion",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("dual-quaternion skinning"),
        "{}",
        stdout(&o)
    );
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(r["skinning_method"], "dual-quaternion");
    assert_eq!(r["configs"].as_array().unwrap().len(), 3);
    let o = bench(&["--skinning-method", "quadratic"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn bad_requests_fail_before_measuring() {
    let o = bench(&["--sweep", "1,0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = bench(&["--instances", "3", "--sweep", "1,2"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = bench(&["--frames", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let started = std::time::Instant::now();
    let o = bench(&["--json", "/nonexistent-folder/b.json", "--frames", "100000"]);
    assert_one_line_error(&o, 1, "/nonexistent-folder/b.json", "does not exist");
    assert!(started.elapsed().as_secs() < 20);
    let o = bench(&["tests/assets/missing.glb"]);
    assert_one_line_error(&o, 1, "tests/assets/missing.glb", "no such file");
}

#[test]
fn the_animation_step_alone_needs_no_device() {
    let dir = scratch("bench_animation_only");
    let json = dir.join("a.json");
    // No Vulkan driver can be found: the GPU bench fails, the animation step does not need one.
    let o = Command::new(env!("CARGO_BIN_EXE_marrow"))
        .args(["bench", "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb"])
        .args(["--animation-only", "--instances", "5", "--threads", "2"])
        .args(["--frames", "300", "--warmup", "3", "--json"])
        .arg(&json)
        .env("VK_ICD_FILENAMES", "/nonexistent.json")
        .env("VK_DRIVER_FILES", "/nonexistent.json")
        .output()
        .expect("marrow runs");
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    assert!(
        table.contains("ns / character") && table.contains("ns / joint"),
        "{table}"
    );
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let a = &r["animation_only"];
    assert_eq!(a["model"], "CesiumMan.glb");
    assert_eq!(a["clip"], "0", "CesiumMan's one clip has no name");
    assert_eq!(
        (a["instances"].as_u64(), a["threads"].as_u64()),
        (Some(5), Some(2))
    );
    assert_eq!(
        (a["frames"].as_u64(), a["warmup"].as_u64()),
        (Some(300), Some(3))
    );
    assert_eq!(
        (a["joints"].as_u64(), a["nodes"].as_u64()),
        (Some(19), Some(22))
    );
    assert_eq!(a["channels"].as_u64(), Some(57));
    let c = &a["ns_per_character"];
    let (min, median, p95) = (
        c["min"].as_f64().unwrap(),
        c["median"].as_f64().unwrap(),
        c["p95"].as_f64().unwrap(),
    );
    assert!(0.0 < min && min <= median && median <= p95, "{c}");
    let per_joint = a["ns_per_joint"]["median"].as_f64().unwrap();
    assert!((per_joint * 19.0 - median).abs() < 1e-6 * median, "{a}");

    let fox = bench(&["--animation-only", "--clip", "Walk", "--frames", "50"]);
    assert!(fox.status.success(), "{}", stderr(&fox));
    assert!(stdout(&fox).contains("clip 1 (Walk)"), "{}", stdout(&fox));
}

#[test]
fn animation_only_refuses_what_it_does_not_measure() {
    for args in [
        &["--animation-only", "--skinning", "vertex"][..],
        &["--animation-only", "--skinning-method", "dual-quaternion"],
        &["--animation-only", "--sweep", "1,2"],
        &["--animation-only", "--size", "64x64"],
        &["--threads", "2"],
        &["--animation-only", "--threads", "0"],
    ] {
        let o = bench(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
    let o = bench(&["tests/assets/Materials.gltf", "--animation-only"]);
    assert_one_line_error(&o, 1, "Materials.gltf", "no animations");
    let o = bench(&["--animation-only", "--clip", "Dance"]);
    assert_one_line_error(&o, 1, "Fox.glb", "no clip 'Dance'");
}

/// `--cull both` measures a crowd culled and unculled side by side; with the camera moved off
/// half the crowd, the culled configuration draws fewer instances and reports how many it
/// culled, and what every instance's bounds cost.
#[test]
fn culled_and_unculled_crowds_side_by_side() {
    let dir = scratch("bench_cull");
    let json = dir.join("b.json");
    let o = bench(&[
        "--instances",
        "16",
        "--skinning",
        "vertex",
        "--cull",
        "both",
        "--pan",
        "0.5",
        "--frames",
        "4",
        "--batch",
        "2",
        "--warmup",
        "1",
        "--size",
        "160x90",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    assert!(table.contains("culled / unculled, vertex ×16"), "{table}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let configs = r["configs"].as_array().unwrap();
    assert_eq!(configs.len(), 2);
    let (culled, all) = (&configs[0], &configs[1]);
    assert_eq!(
        (culled["cull"].as_bool(), all["cull"].as_bool()),
        (Some(true), Some(false))
    );
    let drawn = culled["instances_drawn"].as_f64().unwrap();
    assert!(0.0 < drawn && drawn < 16.0, "{culled}");
    assert_eq!(culled["instances_culled"].as_f64(), Some(16.0 - drawn));
    assert_eq!(all["instances_drawn"].as_f64(), Some(16.0));
    assert!(
        culled["bounds_ns_per_instance"].as_f64().unwrap() > 0.0,
        "{culled}"
    );
    let ratio = &r["culling"][0];
    assert!(
        ratio["culled_over_unculled"].as_f64().unwrap() > 0.0,
        "{ratio}"
    );
    // The error is read back with every instance drawn, culled or not.
    assert_eq!(culled["largest_error"], all["largest_error"]);
    assert_eq!(culled["largest_error"]["instances"], 16);
}

/// `--trace` writes every measured frame as Chrome trace events: per configuration a process
/// named by its label, its CPU stages on a "CPU" thread and its GPU passes on a "GPU" thread.
#[test]
fn a_trace_holds_every_measured_frame_of_every_configuration() {
    let dir = scratch("bench_trace");
    let trace = dir.join("t.json");
    let o = bench(&[
        "--instances",
        "3",
        "--frames",
        "4",
        "--batch",
        "2",
        "--warmup",
        "1",
        "--size",
        "160x90",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&trace).unwrap()).unwrap();
    let events = t["traceEvents"].as_array().unwrap();
    let named = |what: &str, pid: &serde_json::Value| -> Vec<String> {
        events
            .iter()
            .filter(|e| e["ph"] == "M" && e["name"] == what && &e["pid"] == pid)
            .map(|e| e["args"]["name"].as_str().unwrap().to_string())
            .collect()
    };
    let processes: Vec<&serde_json::Value> = events
        .iter()
        .filter(|e| e["ph"] == "M" && e["name"] == "process_name")
        .collect();
    let labels: Vec<&str> = processes
        .iter()
        .map(|e| e["args"]["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        labels,
        ["vertex ×3, culled", "compute ×3, culled", "none ×3, culled"]
    );
    for process in processes {
        let pid = &process["pid"];
        let mut threads = named("thread_name", pid);
        threads.sort();
        assert_eq!(threads, ["CPU", "GPU"]);
        let tid_of = |name: &str| {
            events
                .iter()
                .find(|e| e["ph"] == "M" && e["args"]["name"] == name && &e["pid"] == pid)
                .map(|e| e["tid"].clone())
                .unwrap()
        };
        let (cpu, gpu) = (tid_of("CPU"), tid_of("GPU"));
        let complete: Vec<&serde_json::Value> = events
            .iter()
            .filter(|e| e["ph"] == "X" && &e["pid"] == pid)
            .collect();
        for e in &complete {
            assert!(e["ts"].as_f64().unwrap() >= 0.0, "{e}");
            assert!(e["dur"].as_f64().unwrap() >= 0.0, "{e}");
            assert!(!e["cat"].as_str().unwrap().is_empty(), "{e}");
        }
        let count = |name: &str, tid: &serde_json::Value| {
            complete
                .iter()
                .filter(|e| e["name"] == name && &e["tid"] == tid)
                .count()
        };
        for name in [
            "frame",
            "animation",
            "sample",
            "hierarchy",
            "palette",
            "bounds",
            "upload",
            "cull",
            "record",
            "wait",
        ] {
            assert_eq!(count(name, &cpu), 4, "{name} in {process}");
        }
        assert_eq!(count("mesh pass", &gpu), 4, "{process}");
        let compute = count("compute pass", &gpu);
        let label = process["args"]["name"].as_str().unwrap();
        assert_eq!(compute, if label.starts_with("compute") { 4 } else { 0 });
        let frames: Vec<f64> = complete
            .iter()
            .filter(|e| e["name"] == "frame")
            .map(|e| e["dur"].as_f64().unwrap())
            .collect();
        assert!(frames.iter().all(|&d| d > 0.0), "{frames:?}");
    }
    let o = bench(&[
        "--trace",
        "/nonexistent-folder/t.json",
        "--frames",
        "100000",
    ]);
    assert_one_line_error(&o, 1, "/nonexistent-folder/t.json", "does not exist");
}

/// `--skinning-method linear,dual-quaternion` measures both methods side by side on every path
/// and animation that plays them (a bake blends linearly, so dual quaternions are measured
/// exact only), each against linear blending.
#[test]
fn methods_are_an_axis_beside_paths_and_animations() {
    let dir = scratch("bench_methods");
    let (json, csv, svg) = (dir.join("b.json"), dir.join("b.csv"), dir.join("b.svg"));
    let o = bench(&[
        "--instances",
        "2",
        "--frames",
        "4",
        "--batch",
        "2",
        "--warmup",
        "1",
        "--size",
        "160x90",
        "--skinning-method",
        "linear,dual-quaternion",
        "--animation",
        "exact,baked",
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    assert!(
        table.contains("linear and dual-quaternion skinning"),
        "{table}"
    );
    for path in ["vertex", "compute"] {
        assert!(
            table.contains(&format!("{path} exact ×2: dual-quaternion / linear")),
            "{table}"
        );
    }
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(r["skinning_method"], "linear");
    let configs = r["configs"].as_array().unwrap();
    let measured: Vec<(&str, &str, &str)> = configs
        .iter()
        .map(|c| {
            (
                c["skinning"].as_str().unwrap(),
                c["skinning_method"].as_str().unwrap(),
                c["animation"].as_str().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        measured,
        [
            ("vertex", "linear", "exact"),
            ("vertex", "linear", "baked=60"),
            ("vertex", "dual-quaternion", "exact"),
            ("vertex", "dual-quaternion", "baked=60"),
            ("compute", "linear", "exact"),
            ("compute", "linear", "baked=60"),
            ("compute", "dual-quaternion", "exact"),
            ("compute", "dual-quaternion", "baked=60"),
            ("none", "linear", "exact"),
        ]
    );
    // Dual quaternions over linear blending, per path, exact and baked alike.
    let method_ratios = r["method_ratios"].as_array().unwrap();
    assert_eq!(method_ratios.len(), 4, "{method_ratios:?}");
    for m in method_ratios {
        assert_eq!(
            (&m["skinning_method"], &m["over"]),
            (
                &serde_json::json!("dual-quaternion"),
                &serde_json::json!("linear"),
            )
        );
        assert!(
            m["animation"] == "exact" || m["animation"] == "baked=60",
            "{m}"
        );
        let (low, high) = (
            m["spread"]["low"].as_f64().unwrap(),
            m["spread"]["high"].as_f64().unwrap(),
        );
        let ratio = m["ratio"].as_f64().unwrap();
        assert!(0.0 < low && low <= high && ratio > 0.0, "{m}");
    }
    for c in configs {
        let (bake, resident) = (
            c["bake_bytes"].as_u64().unwrap(),
            c["animation_bytes"].as_u64().unwrap(),
        );
        assert!(resident > bake, "{c}");
    }
    // Baked palettes are compared with exact playback of the same method alone.
    let animation_ratios = r["animation_ratios"].as_array().unwrap();
    assert_eq!(animation_ratios.len(), 2, "{animation_ratios:?}");
    assert!(animation_ratios.iter().all(|a| a["over"] == "exact"));

    let csv = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 10, "{csv}");
    assert_eq!(lines[0].split(',').nth(2), Some("skinning_method"));
    assert_eq!(lines[3].split(',').nth(2), Some("dual-quaternion"), "{csv}");

    let svg = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(svg.matches("<polyline").count(), 9);
    assert_eq!(svg.matches(r#"stroke-dasharray="2 3""#).count(), 2);
    assert!(svg.contains("vertex dual-quaternion</text>"), "{svg}");

    // Baked vertices are skinned by linear blending: with dual quaternions alone nothing is
    // left to measure, said in one line.
    let o = bench(&[
        "--skinning",
        "vertex",
        "--skinning-method",
        "dual-quaternion",
        "--animation",
        "vertex-baked",
    ]);
    assert_one_line_error(
        &o,
        1,
        "--animation vertex-baked=60",
        "bakes vertices skinned by linear blending",
    );
}

/// Every configuration carries its largest error against the exact CPU reference in the JSON,
/// the CSV and the table: float rounding alone for exact animation on both paths by both
/// methods; the bake's error for palettes baked at 15 samples a second, larger than that and
/// of the order of what `inspect --bake 15` finds searching every clip (bench looks at fewer
/// times, so no more than it); nothing for the unskinned draw, which has no reference.
#[test]
fn every_configuration_reports_its_largest_error_against_the_cpu() {
    let dir = scratch("bench_error");
    let (json, csv) = (dir.join("b.json"), dir.join("b.csv"));
    let o = bench(&[
        "--instances",
        "6",
        "--mixed-clips",
        "--skinning-method",
        "linear,dual-quaternion",
        "--animation",
        "exact,baked=15",
        "--frames",
        "2",
        "--batch",
        "2",
        "--warmup",
        "1",
        "--size",
        "160x90",
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    assert!(table.contains("error: the largest distance"), "{table}");

    let o = marrow(&["inspect", FOX, "--bake", "15", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let inspect: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let bake_largest = inspect["bakes"][0]["palettes"]["largest_error"]
        .as_f64()
        .unwrap();

    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let size = r["model_size"].as_f64().unwrap();
    assert!(size > 100.0, "the Fox is about 200 units across: {size}");
    let configs = r["configs"].as_array().unwrap();
    assert_eq!(configs.len(), 9);
    let mut exact_largest = 0.0f64;
    let mut baked = Vec::new();
    for c in configs {
        let e = &c["largest_error"];
        if c["skinning"] == "none" {
            assert!(e.is_null(), "{c}");
            continue;
        }
        let (units, of_size) = (
            e["model_units"].as_f64().unwrap(),
            e["of_size"].as_f64().unwrap(),
        );
        assert!((of_size - units / size).abs() <= 1e-6 * of_size, "{e}");
        assert_eq!(e["instances"], 6, "{e}");
        assert_eq!(e["clocks"].as_array().unwrap().len(), 4, "{e}");
        match c["animation"].as_str().unwrap() {
            "exact" => {
                assert!(of_size < 1e-5, "{c}");
                exact_largest = exact_largest.max(units);
            }
            "baked=15" => baked.push((c["skinning_method"].as_str().unwrap(), units)),
            other => panic!("{other}"),
        }
    }
    // Both paths play the bake by both methods. `inspect --bake` bounds linear blending's; a
    // bake of dual quaternions errs by as much (its signs kept to one side), not by the
    // opposite rotations of a sign flipped between two samples.
    assert_eq!(baked.len(), 4);
    for (method, units) in baked {
        assert!(
            units > exact_largest && units / size > 1e-5,
            "{method} {units}"
        );
        assert!(
            units >= 0.5 * bake_largest,
            "{method}: bench {units}, inspect --bake {bake_largest}"
        );
        let bound = match method {
            "linear" => bake_largest + 1e-5 * size,
            _ => 1.5 * bake_largest,
        };
        assert!(
            units <= bound,
            "{method}: bench {units}, inspect --bake {bake_largest}"
        );
    }

    let csv = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header[8..10], ["largest_error", "largest_error_of_size"]);
    for (line, c) in lines[1..].iter().zip(configs) {
        let fields: Vec<&str> = line.split(',').collect();
        let e = &c["largest_error"];
        if e.is_null() {
            assert_eq!(fields[8..10], ["", ""], "{line}");
        } else {
            let parsed = |k: usize| fields[k].parse::<f32>().unwrap();
            assert_eq!(
                parsed(8),
                e["model_units"].as_f64().unwrap() as f32,
                "{line}"
            );
            assert_eq!(parsed(9), e["of_size"].as_f64().unwrap() as f32, "{line}");
        }
    }
}
