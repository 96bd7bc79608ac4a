//! Values kept once per frame in flight.

use std::ops::{Index, IndexMut};

/// One `T` per frame in flight, indexed by frame slot (`0..in_flight`).
///
/// The CPU prepares frame N+1 while the GPU may still be executing frame N, so whatever the CPU
/// rewrites every frame, or a frame's commands write, exists once per frame in flight: frame
/// `f` reads and writes only its own copy, and the CPU touches that copy again only after
/// waiting for frame `f`'s fence ([`super::FrameCommands::wait`]). One copy shared by all frames
/// would be overwritten while an earlier frame still reads it.
pub struct PerFrame<T>(Vec<T>);

impl<T> PerFrame<T> {
    /// `make(f)` for every frame `f` in `0..in_flight`, or the first error (the frames made
    /// before it are dropped).
    pub fn new<E>(in_flight: usize, make: impl FnMut(usize) -> Result<T, E>) -> Result<Self, E> {
        (0..in_flight).map(make).collect::<Result<_, _>>().map(Self)
    }

    /// How many frames are in flight.
    pub fn in_flight(&self) -> usize {
        self.0.len()
    }
}

impl<T> Index<usize> for PerFrame<T> {
    type Output = T;

    fn index(&self, f: usize) -> &T {
        &self.0[f]
    }
}

impl<T> IndexMut<usize> for PerFrame<T> {
    fn index_mut(&mut self, f: usize) -> &mut T {
        &mut self.0[f]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_value_per_frame_made_by_its_index() {
        let mut frames = PerFrame::new(3, |f| Ok::<_, ()>(f * 10)).unwrap();
        assert_eq!(frames.in_flight(), 3);
        frames[1] += 1;
        assert_eq!([frames[0], frames[1], frames[2]], [0, 11, 20]);
        let failed = PerFrame::new(3, |f| if f < 2 { Ok(f) } else { Err(f) });
        assert_eq!(failed.err(), Some(2));
    }
}
