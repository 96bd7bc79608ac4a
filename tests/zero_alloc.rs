//! Per-frame animation allocates nothing once set up: sampling, local to world, palettes and
//! CPU skinning over skinned sample models, counted by a global allocator.

use glam::Vec3;
use marrow::anim::{skin_vertices, LoopMode, Playback, Pose};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn frames_allocate_nothing() {
    for file in [
        "assets/Fox.glb",
        "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb",
        "tests/assets/Tentacle.gltf",
    ] {
        let model = marrow::import::load(std::path::Path::new(file)).unwrap();
        let mut pose = Pose::new(&model.skeleton, &model.skins, &model.clips);
        let node = model.nodes.iter().find(|n| n.skin.is_some()).unwrap();
        let prim = &model.meshes[node.mesh.unwrap() as usize].primitives[0];
        let sets = prim.influence_views();
        let mut positions = vec![Vec3::ZERO; prim.vertex_count()];
        let mut normals = vec![Vec3::ZERO; prim.vertex_count()];
        let mut clocks: Vec<Playback> = model
            .clips
            .iter()
            .map(|c| Playback::new(c.duration(), LoopMode::PingPong))
            .collect();

        let before = ALLOCATIONS.load(Ordering::Relaxed);
        for frame in 0..600 {
            let c = frame / 200 % model.clips.len();
            clocks[c].advance(1.0 / 60.0);
            let time = clocks[c].clip_time();
            if frame % 200 < 20 && model.clips.len() > 1 {
                // The first frames after a clip switch cross-fade from the previous clip.
                let from = (c + model.clips.len() - 1) % model.clips.len();
                let weight = (frame % 200) as f32 / 20.0;
                pose.evaluate_blend(
                    &model.skeleton,
                    &model.skins,
                    &model.clips,
                    (Some(from), time),
                    (Some(c), time),
                    weight,
                );
            } else {
                pose.evaluate(&model.skeleton, &model.skins, &model.clips, Some(c), time);
            }
            skin_vertices(
                pose.palette(node.skin.unwrap() as usize),
                &sets,
                &prim.positions,
                &prim.normals,
                &mut positions,
                &mut normals,
            );
        }
        let after = ALLOCATIONS.load(Ordering::Relaxed);
        assert_eq!(
            after,
            before,
            "{file}: {} allocations in 600 frames",
            after - before
        );
        assert!(positions.iter().all(|p| p.is_finite()));
    }
}
