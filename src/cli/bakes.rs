//! `marrow inspect --bake FPS,...`: what baking a model's clips costs, per rate: the memory of
//! a palette bake and of a vertex bake, and each one's largest position error against exact
//! sampling ([`crate::bake_error`]), in model units and as a share of the model's size.

use super::print_out;
use crate::bake_error::{bake_error, BakeError};
use crate::model::Model;
use crate::render::{bake_bytes, Animation, JointForm};
use anyhow::Result;
use serde_json::json;

/// One bake's cost at one rate.
struct Cost {
    /// `palettes` or `vertices`.
    kind: &'static str,
    bytes: u64,
    error: BakeError,
}

/// Both bakes of `model` at `fps` samples per second.
fn costs(model: &Model, fps: u32) -> [Cost; 2] {
    [
        ("palettes", Animation::Baked { fps }),
        ("vertices", Animation::VertexBaked { fps }),
    ]
    .map(|(kind, animation)| Cost {
        kind,
        bytes: bake_bytes(model, animation, JointForm::Matrix),
        error: bake_error(model, animation),
    })
}

/// Prints the table (or JSON) for every rate of `rates`.
pub fn run(model: &Model, rates: &[u32], as_json: bool) -> Result<()> {
    let rows: Vec<(u32, [Cost; 2])> = rates.iter().map(|&fps| (fps, costs(model, fps))).collect();
    let clip_name = |c: usize| {
        model.clips[c]
            .name()
            .map_or_else(|| format!("#{c}"), str::to_string)
    };
    if as_json {
        let rates: Vec<_> = rows
            .iter()
            .map(|(fps, bakes)| {
                let mut entry = json!({ "fps": fps });
                for Cost {
                    kind,
                    bytes,
                    error: e,
                } in bakes
                {
                    entry[*kind] = json!({
                        "bytes": bytes,
                        "largest_error": e.largest,
                        "relative_error": e.relative(),
                        "at": e.at.map(|(c, t)| json!({ "clip": clip_name(c), "time": t })),
                        "size": e.size,
                    });
                }
                entry
            })
            .collect();
        let text = serde_json::to_string_pretty(&json!({
            "model": model.name,
            "clips": model.clips.len(),
            "bakes": rates,
        }))? + "\n";
        return print_out(&text);
    }
    let size = rows
        .first()
        .and_then(|r| r.1.first())
        .map_or(0.0, |b| b.error.size);
    let mut text = format!(
        "{}: {} clips baked, model size {size:.4} (diagonal of its animated bounds); largest \
         position error of a skinned vertex against exact sampling, between samples\n",
        model.name,
        model.clips.len()
    );
    text += &format!(
        "{:>5} {:>12} {:>12} {:>12} {:>12} {:>12} {:>12}\n",
        "fps", "palette KiB", "error", "of size", "vertex KiB", "error", "of size"
    );
    for (fps, bakes) in &rows {
        text += &format!("{fps:>5}");
        for Cost { bytes, error, .. } in bakes {
            text += &format!(
                " {:>12.1} {:>12.3e} {:>12.3e}",
                *bytes as f64 / 1024.0,
                error.largest,
                error.relative()
            );
        }
        text.push('\n');
    }
    print_out(&text)
}
