//! The Chrome trace of `marrow bench --trace`: every measured frame as trace events in the JSON
//! format Perfetto and `chrome://tracing` read, one process per configuration, its CPU stages
//! on a "CPU" thread and its GPU passes on a "GPU" thread.
//!
//! Lays out the samples [`crate::profile`] took; measures nothing itself.

use crate::profile::FrameSamples;
use serde_json::{json, Value};
use std::time::Instant;

const CPU: u32 = 1;
const GPU: u32 = 2;

/// One complete event ("ph": "X") from `start` lasting `dur`, both in microseconds.
fn complete(name: &str, cat: &str, pid: usize, tid: u32, start: f64, dur: f64) -> Value {
    json!({
        "name": name, "cat": cat, "ph": "X",
        "ts": start, "dur": dur.max(0.0), "pid": pid, "tid": tid,
    })
}

fn metadata(name: &str, pid: usize, tid: u32, args: Value) -> Value {
    json!({ "name": name, "ph": "M", "pid": pid, "tid": tid, "args": args })
}

/// The trace of `configs`, each a label and the samples of its measured frames, times counted
/// from the first frame any of them started.
///
/// A frame's CPU stages follow one another from its start as the frame loop runs them: the
/// animation step (its stages inside it), the palette upload, culling, recording, and the wait
/// for the GPU that ends the frame. The stages of the animation step are CPU time summed over
/// the threads that ran them: where they add up to more than the step's wall time they are
/// drawn shrunk in proportion to fit inside it, and each event's `args.cpu_ms` keeps its time.
/// The device's clock is not tied to the CPU's, so a frame's GPU passes are placed from the
/// moment its commands were submitted, or from the end of the frame before on the GPU, if
/// later (the queue runs one frame after another).
pub fn chrome_trace(configs: &[(String, &FrameSamples)]) -> Value {
    let epoch = configs
        .iter()
        .filter_map(|(_, s)| s.start.first())
        .min()
        .copied();
    let us = |t: Instant| epoch.map_or(0.0, |e| (t - e).as_secs_f64() * 1e6);
    let mut events = Vec::new();
    for (pid, (label, s)) in configs.iter().enumerate() {
        let pid = pid + 1;
        events.push(metadata("process_name", pid, 0, json!({ "name": label })));
        events.push(metadata(
            "process_sort_index",
            pid,
            0,
            json!({ "sort_index": pid }),
        ));
        events.push(metadata("thread_name", pid, CPU, json!({ "name": "CPU" })));
        events.push(metadata("thread_name", pid, GPU, json!({ "name": "GPU" })));
        let timed_gpu = s.gpu_total.len() == s.start.len();
        let mut gpu_free = 0.0_f64;
        for (k, &start) in s.start.iter().enumerate() {
            let t0 = us(start);
            let ms = |series: &[f64]| series.get(k).copied().unwrap_or(0.0) * 1e3;
            let frame = ms(&s.frame);
            events.push(complete("frame", "cpu", pid, CPU, t0, frame));
            let wall = ms(&s.animate_wall);
            events.push(complete("animation", "cpu", pid, CPU, t0, wall));
            let stages = [
                ("sample", ms(&s.sample)),
                ("hierarchy", ms(&s.hierarchy)),
                ("palette", ms(&s.palette)),
                ("bounds", ms(&s.bounds)),
            ];
            let summed: f64 = stages.iter().map(|&(_, t)| t).sum();
            let fit = if summed > wall && summed > 0.0 {
                wall / summed
            } else {
                1.0
            };
            let mut t = t0;
            for (name, cpu) in stages {
                let mut event = complete(name, "animation", pid, CPU, t, cpu * fit);
                event["args"] = json!({ "cpu_ms": cpu * 1e-3 });
                events.push(event);
                t += cpu * fit;
            }
            let mut t = t0 + wall;
            for (name, dur) in [
                ("upload", ms(&s.upload)),
                ("cull", ms(&s.cull)),
                ("record", ms(&s.record)),
            ] {
                events.push(complete(name, "cpu", pid, CPU, t, dur));
                t += dur;
            }
            let wait = ms(&s.wait);
            events.push(complete("wait", "cpu", pid, CPU, t0 + frame - wait, wait));
            if timed_gpu {
                let gpu_start = t.max(gpu_free);
                let (total, pass) = (ms(&s.gpu_total), ms(&s.gpu_pass));
                let compute = ms(&s.gpu_compute);
                if compute > 0.0 {
                    events.push(complete(
                        "compute pass",
                        "gpu",
                        pid,
                        GPU,
                        gpu_start,
                        compute,
                    ));
                }
                events.push(complete(
                    "mesh pass",
                    "gpu",
                    pid,
                    GPU,
                    gpu_start + total - pass,
                    pass,
                ));
                gpu_free = gpu_start + total;
            }
        }
    }
    json!({ "traceEvents": events, "displayTimeUnit": "ms" })
}
