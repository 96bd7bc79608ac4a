//! Crowd culling: a crowd the camera sees only part of draws fewer instances and the same
//! picture as when it draws them all, by every skinning path; and a character whose clip
//! carries it far outside its rest-pose box is drawn where its rest box would have been culled.

use glam::Vec3;
use marrow::gpu::{Context, ContextOptions};
use marrow::render::{
    outside_view, Animation, Camera, Framing, Offscreen, Overlays, Shot, SkinSetup, Skinning,
    Stage, OFFSCREEN_FORMAT,
};
use std::path::Path;
use std::sync::Arc;

const SIZE: (u32, u32) = (320, 240);
const BACKGROUND: [f32; 4] = [0.1, 0.1, 0.12, 1.0];

fn context() -> Arc<Context> {
    let mut options = ContextOptions::from_env(None);
    options.validation = true;
    Context::new(&options).unwrap()
}

/// One frame of `stage` seen by `camera`, culled or not: its pixels and how many instances it
/// drew.
fn draw(ctx: &Arc<Context>, stage: &mut Stage, camera: &Shot, cull: bool) -> (Vec<u8>, u32) {
    let aspect = SIZE.0 as f32 / SIZE.1 as f32;
    let overlays = Overlays::default();
    let cull = cull.then(|| camera.view_projection(aspect));
    stage.prepare(0, overlays, cull).unwrap();
    let extent = ash::vk::Extent2D {
        width: SIZE.0,
        height: SIZE.1,
    };
    let mut target = Offscreen::new(ctx, extent, 1, 1).unwrap();
    let stage_ref = &*stage;
    target
        .draw(
            0,
            BACKGROUND,
            true,
            |cmd| stage_ref.record_before_pass(cmd, 0, overlays),
            |cmd, extent| stage_ref.draw(cmd, extent, 0, camera, overlays),
        )
        .unwrap();
    let pixels = target.take_pixels(0).unwrap().unwrap();
    (pixels, stage.drawn_instances().0)
}

/// Pixels that differ between two images.
fn differing(a: &[u8], b: &[u8]) -> usize {
    a.chunks(4).zip(b.chunks(4)).filter(|(p, q)| p != q).count()
}

/// Pixels that are not the background.
fn covered(a: &[u8]) -> usize {
    let background = a[..4].to_vec();
    a.chunks(4).filter(|p| *p != background.as_slice()).count()
}

#[test]
fn a_crowd_seen_in_part_draws_fewer_instances_and_the_same_picture() {
    let ctx = context();
    let model = marrow::import::load(Path::new("assets/Fox.glb")).unwrap();
    // Baked crowds have no pose on the CPU: each instance is culled by its clip's box.
    let baked = Animation::Baked { fps: 30 };
    let setups = [
        (Skinning::Vertex, Animation::Exact),
        (Skinning::Compute, Animation::Exact),
        (Skinning::None, Animation::Exact),
        (Skinning::Vertex, baked),
        (Skinning::Compute, baked),
        (Skinning::Vertex, Animation::VertexBaked { fps: 30 }),
    ];
    for (skinning, animation) in setups {
        let setup = SkinSetup {
            animation,
            ..SkinSetup::new(skinning)
        };
        let mut stage = Stage::new(
            &ctx,
            OFFSCREEN_FORMAT,
            ash::vk::SampleCountFlags::TYPE_1,
            1,
            setup,
        );
        stage.add(model.clone(), None, Some(0), 25, true).unwrap();
        stage.actors[0].animate((Some(0), 1.3), None);
        // Framed on the whole crowd, then moved in to half the distance: its edges are cut off.
        let whole: Camera = Framing::default().camera(&stage.world_points(), 4.0 / 3.0);
        let camera = Camera {
            distance: whole.distance * 0.45,
            ..whole
        }
        .shot();
        let (culled, drawn) = draw(&ctx, &mut stage, &camera, true);
        let (all, every) = draw(&ctx, &mut stage, &camera, false);
        assert_eq!(every, 25, "{setup:?}");
        assert!(0 < drawn && drawn < 25, "{setup:?}: drew {drawn}");
        assert!(covered(&all) > (SIZE.0 * SIZE.1 / 10) as usize, "{setup:?}");
        assert_eq!(
            differing(&culled, &all),
            0,
            "{setup:?}: culled picture differs"
        );
        // The whole crowd in view: nothing culled.
        let (_, everyone) = draw(&ctx, &mut stage, &whole.shot(), true);
        assert_eq!(everyone, 25, "{setup:?}");
    }
    assert_eq!(ctx.validation_errors(), 0);
}

/// millipede_64's Crawl carries it forward out of its rest box: near the end of the clip its
/// head is well ahead of where the rest box ends. A camera looking only at the ground ahead of
/// the rest box sees it; culled by its rest-pose box it would vanish, by its joints it is drawn.
#[test]
fn a_character_that_leaves_its_rest_box_is_drawn_where_it_went() {
    let ctx = context();
    let model = marrow::import::load(Path::new("tests/assets/millipede_64.glb")).unwrap();
    let rest = model.bounds.rest;
    let crawl = model.bounds.clips[0];
    assert!(
        crawl.max.z > rest.max.z + 0.5 * rest.size().z,
        "the clip leaves the rest box: {crawl:?} {rest:?}"
    );
    let mut stage = Stage::new(
        &ctx,
        OFFSCREEN_FORMAT,
        ash::vk::SampleCountFlags::TYPE_1,
        1,
        SkinSetup::new(Skinning::Vertex),
    );
    stage.add(model.clone(), None, Some(0), 1, false).unwrap();
    let t = model.clips[0].duration();
    stage.actors[0].animate((Some(0), t), None);
    let now = stage.actors[0].instance_bounds[0];
    assert!(now.max.z > rest.max.z + 0.3 * rest.size().z, "{now:?}");
    // From above, looking down at the stretch between the rest box's front and the head.
    let to_world = stage.actors[0].model_to_world();
    let ahead = to_world.transform_point3(Vec3::new(
        0.0,
        0.0,
        0.5 * (rest.max.z + now.max.z) + 0.25 * (now.max.z - rest.max.z),
    ));
    let camera = Shot::look_at(ahead + Vec3::Y * 1.5, ahead, Vec3::Z, 30.0);
    let clip_from_model = camera.view_projection(SIZE.0 as f32 / SIZE.1 as f32) * to_world;
    assert!(
        outside_view(&clip_from_model, &rest),
        "the camera must not see the rest box"
    );
    assert!(!outside_view(&clip_from_model, &now));
    let (culled, drawn) = draw(&ctx, &mut stage, &camera, true);
    let (all, _) = draw(&ctx, &mut stage, &camera, false);
    assert_eq!(drawn, 1);
    assert!(covered(&culled) > 100, "the head is in the picture");
    assert_eq!(differing(&culled, &all), 0);
    assert_eq!(ctx.validation_errors(), 0);
}
