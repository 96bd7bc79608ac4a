//! Joint influences as every importer hands them on: at most [`MAX_INFLUENCES`] per vertex,
//! the strongest kept and renormalised where a file gives more, packed in sets of four (the
//! two sets the GPU vertex layout carries).

use crate::model::InfluenceSet;

/// Influences kept per vertex: two sets of four, what the GPU vertex streams carry.
pub(super) const MAX_INFLUENCES: usize = 8;

/// One vertex's (joint, weight) list.
pub(super) type Weights = Vec<(u16, f32)>;

/// What trimming took away: vertices that had more than [`MAX_INFLUENCES`] influences, and
/// the largest (renormalised) weight one of them lost.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Trimmed {
    pub vertices: usize,
    pub largest_dropped: f32,
}

impl Trimmed {
    /// The note `inspect` shows for `place`, or `None` when nothing was trimmed.
    pub(super) fn note(&self, place: &str) -> Option<String> {
        (self.vertices > 0).then(|| {
            format!(
                "{place}: {} vertices had more than {MAX_INFLUENCES} influences; the \
                 {MAX_INFLUENCES} largest were kept and renormalised (largest weight dropped: {:.4})",
                self.vertices, self.largest_dropped
            )
        })
    }
}

/// Keeps each list's [`MAX_INFLUENCES`] largest weights (the earlier of equal ones) and scales
/// every list to sum to one. Weights are non-negative.
pub(super) fn keep_strongest(lists: &mut [Weights]) -> Trimmed {
    let mut trimmed = Trimmed::default();
    for list in lists.iter_mut() {
        let sum: f32 = list.iter().map(|x| x.1).sum();
        if list.len() > MAX_INFLUENCES {
            list.sort_by(|a, b| b.1.total_cmp(&a.1));
            let dropped = list[MAX_INFLUENCES].1 / sum.max(f32::MIN_POSITIVE);
            trimmed.largest_dropped = trimmed.largest_dropped.max(dropped);
            list.truncate(MAX_INFLUENCES);
            trimmed.vertices += 1;
        }
        let kept: f32 = list.iter().map(|x| x.1).sum();
        for x in list.iter_mut() {
            x.1 /= kept.max(f32::MIN_POSITIVE);
        }
    }
    trimmed
}

/// The influence sets of a primitive's vertices (`weights`, one list each): as many sets of
/// four as the longest list needs, at least one. A vertex with no influence follows the first
/// joint.
pub(super) fn influence_sets(weights: &[Weights]) -> Vec<InfluenceSet> {
    let n = weights.len();
    let sets = weights
        .iter()
        .map(Vec::len)
        .max()
        .unwrap_or(0)
        .div_ceil(4)
        .max(1);
    let mut influence_sets: Vec<InfluenceSet> = (0..sets)
        .map(|_| InfluenceSet {
            joints: vec![[0; 4]; n],
            weights: vec![[0.0; 4]; n],
        })
        .collect();
    for (v, list) in weights.iter().enumerate() {
        for (k, &(j, w)) in list.iter().enumerate() {
            influence_sets[k / 4].joints[v][k % 4] = j;
            influence_sets[k / 4].weights[v][k % 4] = w;
        }
        if list.is_empty() {
            influence_sets[0].weights[v][0] = 1.0;
        }
    }
    influence_sets
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_strongest_eight_are_kept_and_renormalised() {
        // Ten influences: eight of 0.12 and two small ones, 0.02 and 0.02 (sum 1).
        let mut list: Weights = (0..8).map(|j| (j, 0.12)).collect();
        list.insert(3, (8, 0.02));
        list.push((9, 0.02));
        let mut lists = vec![list, vec![(4, 0.5), (5, 0.5)]];
        let trimmed = keep_strongest(&mut lists);
        assert_eq!(trimmed.vertices, 1);
        assert!((trimmed.largest_dropped - 0.02).abs() < 1e-6);
        assert_eq!(lists[0].len(), 8);
        assert!(lists[0]
            .iter()
            .all(|&(j, w)| j < 8 && (w - 0.125).abs() < 1e-6));
        assert_eq!(lists[1], vec![(4, 0.5), (5, 0.5)]);
        let sets = influence_sets(&lists);
        assert_eq!(sets.len(), 2);
        assert_eq!(sets[1].weights[1], [0.0; 4]);
        assert!(trimmed
            .note("p")
            .unwrap()
            .contains("largest weight dropped: 0.0200"));
        assert_eq!(keep_strongest(&mut lists[1..]).note("p"), None);
    }
}
