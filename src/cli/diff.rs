//! `marrow diff A B`: how far the poses of two files of one character drift apart, clip by clip,
//! as a table (and JSON), failing above a tolerance. The comparison is [`crate::diff`].

use super::print_out;
use crate::diff::{compare, ClipDiff, Pairing, PoseDiff, Worst};
use anyhow::{bail, Result};
use clap::Args;
use serde::Serialize;
use std::fmt::Write;
use std::path::PathBuf;

/// Deviations up to a thousandth of the model's size pass: well above what gltfpack's default
/// quantisation moves a vertex (a 14-bit position step is 6e-5 of the size), well below what a
/// wrong key or a lost joint does.
const DEFAULT_TOLERANCE: f32 = 1e-3;

#[derive(Args, Debug)]
pub struct DiffArgs {
    /// The reference file (glTF, COLLADA or FBX)
    #[arg(value_name = "A")]
    a: PathBuf,
    /// The file compared with it, e.g. an optimiser's output
    #[arg(value_name = "B")]
    b: PathBuf,
    /// Only this clip of A (a name, else an index), against its counterpart in B
    #[arg(long, value_name = "NAME|INDEX")]
    clip: Option<String>,
    /// The largest deviation allowed, relative to A's bounding-box diagonal at rest
    #[arg(long, value_name = "T", default_value_t = DEFAULT_TOLERANCE, allow_negative_numbers = true)]
    tolerance: f32,
    /// Also write the comparison as JSON to PATH ('-': to stdout, instead of the table)
    #[arg(long, value_name = "PATH|-")]
    json: Option<PathBuf>,
}

/// The JSON `--json` writes.
#[derive(Serialize)]
struct Report<'a> {
    a: String,
    b: String,
    tolerance: f32,
    /// The largest deviation of any clip, relative to `size`.
    largest: f32,
    within_tolerance: bool,
    #[serde(flatten)]
    diff: &'a PoseDiff,
}

pub fn run(args: &DiffArgs) -> Result<()> {
    if !(args.tolerance.is_finite() && args.tolerance >= 0.0) {
        bail!(
            "--tolerance must be a number of at least 0, not {}",
            args.tolerance
        );
    }
    if let Some(path) = args
        .json
        .as_deref()
        .filter(|p| *p != std::path::Path::new("-"))
    {
        crate::output::check_writable(path)?;
    }
    let a = crate::import::load(&args.a)?;
    let b = crate::import::load(&args.b)?;
    let (typed_a, typed_b) = (args.a.display(), args.b.display());
    let diff = compare(&a, &b, args.clip.as_deref())
        .map_err(|e| anyhow::anyhow!("{typed_a} and {typed_b}: {e}"))?;
    let (largest, worst_clip) = diff.largest();
    let within = largest <= args.tolerance;
    let report = Report {
        a: typed_a.to_string(),
        b: typed_b.to_string(),
        tolerance: args.tolerance,
        largest,
        within_tolerance: within,
        diff: &diff,
    };
    let json = serde_json::to_string_pretty(&report)? + "\n";
    match args.json.as_deref() {
        Some(p) if p == std::path::Path::new("-") => print_out(&json)?,
        Some(p) => {
            crate::output::write_whole(p, json.as_bytes())?;
            print_out(&table(args, &diff))?;
        }
        None => print_out(&table(args, &diff))?,
    }
    if !within {
        let clip = worst_clip.expect("a deviation above 0 has a clip");
        bail!(
            "{typed_b} differs from {typed_a} by {largest:.3e} of the size, above --tolerance {}: {}",
            args.tolerance,
            where_(clip)
        );
    }
    Ok(())
}

/// Where a clip's largest deviation is, in words.
fn where_(clip: &ClipDiff) -> String {
    let worst = [("joint", &clip.joint), ("vertex", &clip.vertex)]
        .into_iter()
        .filter_map(|(kind, w)| Some((kind, w.as_ref()?)))
        .max_by(|x, y| x.1.deviation.total_cmp(&y.1.deviation));
    match worst {
        Some(("joint", w)) => format!(
            "clip {} at {:.4} s, joint {} (node {})",
            clip.label(),
            w.time,
            w.what,
            w.index
        ),
        Some((_, w)) => format!("clip {} at {:.4} s, {}", clip.label(), w.time, w.what),
        None => format!("clip {}", clip.label()),
    }
}

fn pairing(p: Pairing) -> &'static str {
    match p {
        Pairing::Name => "name",
        Pairing::Index => "index (not every one has a name in both files)",
    }
}

fn table(args: &DiffArgs, diff: &PoseDiff) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "A: {}\nB: {}", args.a.display(), args.b.display());
    let _ = writeln!(
        out,
        "size (A's bounding-box diagonal at rest): {:.4}; deviations below are relative to it",
        diff.size
    );
    let _ = writeln!(out, "clips paired by {}", pairing(diff.clips_paired_by));
    if diff.joints == 0 {
        let _ = writeln!(out, "joints: none (no skin): vertices alone compared");
    } else {
        let _ = writeln!(
            out,
            "joints: {} paired by {}",
            diff.joints,
            pairing(diff.joints_paired_by)
        );
    }
    let _ = writeln!(
        out,
        "vertices: {} in A, {} in B, each of A's paired with B's nearest at rest (farthest pair {:.2e})",
        diff.vertices, diff.other_vertices, diff.farthest_pairing
    );
    if diff.farthest_pairing > args.tolerance {
        let _ = writeln!(
            out,
            "the rest poses differ (a vertex of A lies {:.2e} from its nearest in B): vertex pairs may be wrong",
            diff.farthest_pairing
        );
    }
    let _ = writeln!(
        out,
        "\n{:<20} {:>7}  {:>9} {:>9}  {:<24} {:>9} {:>9}  vertex",
        "clip", "samples", "joint", "at s", "joint", "vertex", "at s"
    );
    let cell = |w: &Option<Worst>| match w {
        Some(w) => (
            format!("{:.3e}", w.deviation),
            format!("{:.4}", w.time),
            w.what.clone(),
        ),
        None => ("-".into(), "-".into(), "-".into()),
    };
    for clip in &diff.clips {
        let (jd, jt, jw) = cell(&clip.joint);
        let (vd, vt, vw) = cell(&clip.vertex);
        let _ = writeln!(
            out,
            "{:<20} {:>7}  {jd:>9} {jt:>9}  {jw:<24} {vd:>9} {vt:>9}  {vw}",
            clip.label(),
            clip.samples
        );
    }
    let (largest, clip) = diff.largest();
    let verdict = if largest <= args.tolerance {
        "within"
    } else {
        "ABOVE"
    };
    let _ = writeln!(
        out,
        "\nlargest: {largest:.3e}{}, {verdict} --tolerance {}",
        clip.map_or(String::new(), |c| format!(" ({})", where_(c))),
        args.tolerance
    );
    out
}
