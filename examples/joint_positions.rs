//! Loads a model, samples one of its clips at a few times and prints where each joint of its
//! first skin is in the world.
//!
//!   cargo run --release --example joint_positions [-- MODEL [CLIP_INDEX]]
//!
//! Without arguments it reads the bundled `assets/Fox.glb`.

use marrow::anim::Pose;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/Fox.glb"),
        PathBuf::from,
    );
    let clip_index: usize = args.next().map_or(Ok(0), |a| a.parse())?;
    let model = marrow::import::load(&path)?;
    let clip = model.clips.get(clip_index).ok_or_else(|| {
        format!(
            "{}: no clip {clip_index} ({} clips)",
            path.display(),
            model.clips.len()
        )
    })?;
    let skin = model
        .skins
        .first()
        .ok_or_else(|| format!("{}: has no skin", path.display()))?;

    // One pose, reused for every time: evaluate allocates nothing.
    let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
    let duration = clip.duration();
    println!(
        "{}: clip {} ({duration:.3} s), {} joints",
        model.name,
        clip.name().unwrap_or("(unnamed)"),
        skin.joints.len()
    );
    for step in 0..=4 {
        let time = duration * step as f32 / 4.0;
        pose.evaluate(
            &model.skeleton,
            &model.skins,
            &model.clips,
            Some(clip_index),
            time,
        );
        println!("t = {time:.3} s");
        for &joint in &skin.joints {
            let node = &model.nodes[joint as usize];
            let p = pose.worlds()[joint as usize].translation;
            println!(
                "  {:<28} ({:9.4}, {:9.4}, {:9.4})",
                node.name.as_deref().unwrap_or("(unnamed)"),
                p.x,
                p.y,
                p.z
            );
        }
    }
    Ok(())
}
