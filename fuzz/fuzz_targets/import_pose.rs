//! Import, then sample and CPU-skin every clip at times before, inside and after its keys:
//! any input must give a model or an error, never a panic, a hang or unbounded memory. The
//! seeds (fuzz/run.sh) are every model in the repository, quantized and meshopt-compressed
//! ones included, so the mutations reach every reader.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(model) = marrow::import::from_bytes("fuzz.glb", data, None) {
        let clips: Vec<Option<usize>> = if model.clips.is_empty() { vec![None] } else { (0..model.clips.len()).map(Some).collect() };
        for clip in clips {
            let d = clip.map_or(0.0, |c| model.clips[c].duration());
            for t in [-1.0, 0.0, d * 0.37, d, d + 1.0] {
                marrow::evaluate::cpu_pose(&model, clip, t);
            }
        }
    }
});
