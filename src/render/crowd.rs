//! Crowds: instances of one model on a square grid, each playing its own clip time (and, when
//! mixed, its own clip), animated on all cores into one palette array that instanced draws
//! read. Owns the grid layout (mirrored by `grid_offset` in `mesh.vert`), each instance's
//! clip and time (mirrored by `baked.glsl`, where a bake plays the crowd on the GPU), each
//! instance's bounds this frame (from its joints), and the CPU time of each animation stage.
//! Records no GPU commands.

use super::palette::{JointRows, PaletteLayout};
use crate::anim::{posed_bounds, Aabb, Pose, WeightOverride};
use crate::model::Model;
use glam::{Mat4, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Instances animated together by one worker before it reports its stage times.
const CHUNK: usize = 32;

/// Where each instance stands and what it plays.
#[derive(Clone, Copy, Debug)]
pub struct Crowd {
    pub count: u32,
    /// Instances per grid row.
    pub columns: u32,
    /// Distance between neighbours, in model units.
    pub spacing: f32,
    /// Instance i plays clip (chosen + i) mod the clip count instead of the chosen one.
    pub mixed: bool,
}

/// CPU time of each animation stage over every instance (summed over worker threads), and the
/// wall time of the whole animation step.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimes {
    pub sample: Duration,
    pub hierarchy: Duration,
    pub palette: Duration,
    /// Placing the model's node boxes by each instance's pose (its bounds, for culling).
    pub bounds: Duration,
    pub wall: Duration,
}

/// A clip and the time in it.
pub type ClipTime = (Option<usize>, f32);

impl Crowd {
    /// `count` instances of a model whose animated bounds are `bounds`, with room between them.
    pub fn new(count: u32, bounds: (Vec3, Vec3), mixed: bool) -> Self {
        let size = bounds.1 - bounds.0;
        let count = Self::instance_count(count);
        Self {
            count,
            columns: (count as f64).sqrt().ceil() as u32,
            spacing: 1.25 * size.x.max(size.z).max(1e-6),
            mixed,
        }
    }

    /// How many instances a crowd asked for `count` holds: at least one.
    pub fn instance_count(count: u32) -> u32 {
        count.max(1)
    }

    fn rows(&self) -> u32 {
        self.count.div_ceil(self.columns)
    }

    /// The instances at the corners of the grid (its last row may be short). Every instance
    /// plays over the same points, shifted by its offset, so every point of the crowd lies in
    /// the convex hull of the points these instances reach: what framing needs to look at.
    pub fn corners(&self) -> Vec<u32> {
        let (columns, last_row) = (self.columns.min(self.count), self.rows() - 1);
        let mut corners = vec![
            0,
            columns - 1,
            last_row * self.columns,
            self.count - 1,
            (last_row * self.columns).max(1) - 1,
        ];
        corners.sort_unstable();
        corners.dedup();
        corners
    }

    /// Instance `i`'s offset from instance 0, in model space (as `mesh.vert` computes it).
    pub fn offset(&self, i: u32) -> Vec3 {
        let (column, row) = (i % self.columns, i / self.columns);
        Vec3::new(column as f32, 0.0, row as f32) * self.spacing
    }

    /// Moves the grid so that it is centred where a single instance would stand.
    pub fn centring(&self) -> Mat4 {
        let span = Vec3::new((self.columns - 1) as f32, 0.0, (self.rows() - 1) as f32);
        Mat4::from_translation(-0.5 * span * self.spacing)
    }

    /// The box around every instance, from one instance's `bounds`, in model space after
    /// [`Crowd::centring`].
    pub fn bounds(&self, (lo, hi): (Vec3, Vec3)) -> (Vec3, Vec3) {
        let last = self.offset(self.columns - 1) + self.offset((self.rows() - 1) * self.columns);
        let centre = self.centring();
        (
            centre.transform_point3(lo),
            centre.transform_point3(hi + last),
        )
    }

    /// What instance `i` plays when the crowd is told to play `chosen`. Instance 0 plays
    /// exactly `chosen`; the others are spread over the clip so the crowd does not march in step.
    pub fn clip_time(&self, model: &Model, i: usize, (clip, time): ClipTime) -> ClipTime {
        if i == 0 {
            return (clip, time);
        }
        let clips = model.clips.len();
        let clip = match clip {
            Some(c) if self.mixed => Some((c + i) % clips),
            c => c,
        };
        let duration = clip.map_or(0.0, |c| model.clips[c].duration());
        if duration <= 0.0 {
            return (clip, time);
        }
        // The golden ratio spreads any number of phases evenly.
        let phase = (i as f32 * 0.618_034).fract() * duration;
        (clip, (time + phase).rem_euclid(duration))
    }
}

/// Poses every instance in `poses` — `to` alone, or cross-faded from `fade`'s clip time by its
/// weight (0: that clip alone, 1: `to` alone), with `overrides` in place of the sampled
/// weights — and writes their palettes, `layout.len` entries each, into `rows`, and each one's
/// bounds in model space (before its grid offset; [`crate::model::ModelBounds::nodes`] placed
/// by its pose) into `bounds`.
#[allow(clippy::too_many_arguments)]
pub fn animate(
    model: &Model,
    crowd: &Crowd,
    layout: &PaletteLayout,
    poses: &mut [Pose],
    rows: &mut [JointRows],
    bounds: &mut [Aabb],
    to: ClipTime,
    fade: Option<(ClipTime, f32)>,
    overrides: &[WeightOverride],
) -> StageTimes {
    let started = Instant::now();
    let per = layout.len.max(1);
    let totals = [const { AtomicU64::new(0) }; 4];
    let work = |first: usize, poses: &mut [Pose], rows: &mut [JointRows], bounds: &mut [Aabb]| {
        let t0 = Instant::now();
        for (j, pose) in poses.iter_mut().enumerate() {
            let to = crowd.clip_time(model, first + j, to);
            match fade {
                Some((from, weight)) => {
                    let from = crowd.clip_time(model, first + j, from);
                    pose.sample_blend(&model.skeleton, &model.clips, from, to, weight)
                }
                None => pose.sample(&model.skeleton, &model.clips, to.0, to.1),
            }
            pose.override_weights(overrides);
        }
        let t1 = Instant::now();
        for pose in poses.iter_mut() {
            pose.update_worlds(&model.skeleton);
        }
        let t2 = Instant::now();
        for (pose, rows) in poses.iter_mut().zip(rows.chunks_mut(per)) {
            pose.update_palettes(&model.skins);
            layout.fill(pose, rows);
        }
        let t3 = Instant::now();
        for (pose, b) in poses.iter().zip(bounds.iter_mut()) {
            *b = posed_bounds(&model.bounds.nodes, pose.worlds());
        }
        let t4 = Instant::now();
        for (total, d) in totals.iter().zip([t1 - t0, t2 - t1, t3 - t2, t4 - t3]) {
            total.fetch_add(d.as_nanos() as u64, Ordering::Relaxed);
        }
    };
    if poses.len() <= CHUNK {
        work(0, poses, rows, bounds);
    } else {
        poses
            .par_chunks_mut(CHUNK)
            .zip(rows.par_chunks_mut(per * CHUNK))
            .zip(bounds.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(k, ((poses, rows), bounds))| work(k * CHUNK, poses, rows, bounds));
    }
    let nanos = |i: usize| Duration::from_nanos(totals[i].load(Ordering::Relaxed));
    StageTimes {
        sample: nanos(0),
        hierarchy: nanos(1),
        palette: nanos(2),
        bounds: nanos(3),
        wall: started.elapsed(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_square_centred_and_inside_its_bounds() {
        let one = (Vec3::new(-1.0, 0.0, -0.5), Vec3::new(1.0, 3.0, 0.5));
        let crowd = Crowd::new(10, one, false);
        assert_eq!((crowd.columns, crowd.rows()), (4, 3));
        assert_eq!(crowd.spacing, 2.5);
        let (lo, hi) = crowd.bounds(one);
        assert!(
            (lo + hi).x.abs() < 1e-5 && (lo + hi).z.abs() < 1e-5,
            "{lo} {hi}"
        );
        let centre = crowd.centring();
        for i in 0..crowd.count {
            let p = centre.transform_point3(crowd.offset(i));
            assert!(
                p.cmpge(lo - one.0).all() && p.cmple(hi - one.1).all(),
                "{i}: {p}"
            );
        }
        assert_eq!(Crowd::new(1, one, false).bounds(one), one);
    }

    #[test]
    fn framing_the_corners_frames_the_whole_crowd() {
        use super::super::camera::Framing;
        let one = (Vec3::new(-1.0, 0.0, -0.5), Vec3::new(1.0, 3.0, 0.5));
        let model: Vec<Vec3> = (0..60)
            .map(|i| {
                let t = i as f32 * 0.618_034;
                one.0 + (one.1 - one.0) * Vec3::new(t.fract(), (t * 3.1).fract(), (t * 7.3).fract())
            })
            .collect();
        let placed = |crowd: &Crowd, instances: &[u32]| -> Vec<Vec3> {
            instances
                .iter()
                .flat_map(|&i| model.iter().map(move |&p| p + crowd.offset(i)))
                .collect()
        };
        for count in (1..=30).chain([99, 1000]) {
            let crowd = Crowd::new(count, one, false);
            let corners = crowd.corners();
            assert!(corners.len() <= 5, "{count}: {corners:?}");
            let every: Vec<u32> = (0..count).collect();
            for (yaw, pitch) in [(30.0, 15.0), (-120.0, 40.0), (90.0, 89.0)] {
                let framing = Framing {
                    yaw,
                    pitch,
                    ..Framing::default()
                };
                let want = framing.camera(&placed(&crowd, &every), 1.5);
                let got = framing.camera(&placed(&crowd, &corners), 1.5);
                assert_eq!(want, got, "{count} instances, yaw {yaw}");
            }
        }
    }
}
