//! The native fluid's threads: the rayon pool of the run's thread count (none for one
//! thread, so the sequential path has no overhead), and the building blocks every threaded
//! loop of the solver is made of, all chosen so that the result is the same to the last
//! bit for any thread count:
//!
//! - element-wise loops split into pieces (of cells, faces or planes): exact whatever the
//!   split;
//! - sums (the CG's dot products) over fixed pieces of [`PIECE`] elements, each summed in
//!   index order, the partial sums added in piece order: the pieces do not depend on the
//!   thread count, and the one-thread path takes the same pieces (rayon's own float
//!   `sum`/`reduce` combine in an order that depends on the scheduling: not used);
//! - Gauss-Seidel sweeps (the multigrid smoother, the momentum predictor) in slabs of
//!   [`SLAB`] planes coloured alternately ([`slab_phases`]): the slabs of one colour do not
//!   touch each other, so they are swept at once, each in index order; the ordering depends
//!   on the grid only, and grids below [`SLABS_FROM`] unknowns keep the plain
//!   lexicographic sweep.
//!
//! rayon (already the DEM's) runs the pieces, on the process's pool of the run's thread count
//! ([`crate::machine::shared_pool`]: the DEM's and the coupling's too, so that idle workers
//! of one do not compete with the others for the cores); the sides still never know each
//! other.

use rayon::prelude::*;
use std::marker::PhantomData;
use std::ops::Range;
use std::sync::Arc;

/// Elements per piece of a sum (and of element-wise loops over flat arrays).
pub(crate) const PIECE: usize = 4096;

/// Planes per slab of a slab-ordered Gauss-Seidel sweep.
pub(crate) const SLAB: usize = 4;

/// From this many unknowns (and at least four slabs) a Gauss-Seidel sweep is slab-ordered;
/// below, lexicographic and sequential (threads would not pay there).
pub(crate) const SLABS_FROM: usize = 4096;

/// The fluid's threads: the shared pool when there are more than one.
#[derive(Debug, Clone, Default)]
pub(crate) struct Threads {
    pool: Option<Arc<rayon::ThreadPool>>,
}

impl Threads {
    /// `threads` threads (0 or 1: none, the caller's).
    pub fn new(threads: usize) -> Result<Threads, rayon::ThreadPoolBuildError> {
        Ok(Threads {
            pool: crate::machine::shared_pool(threads)?,
        })
    }

    /// How the loops run: in parallel when there is a pool.
    pub fn par(&self) -> Par {
        Par(self.pool.is_some())
    }

    /// Runs `f` on the pool (the parallel loops inside it use the pool's threads).
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.pool {
            Some(p) => p.install(f),
            None => f(),
        }
    }
}

/// Whether a loop runs its pieces on the current pool's threads or one after the other;
/// the pieces and their results are the same either way.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Par(bool);

impl Par {
    /// One piece after the other.
    pub const SEQUENTIAL: Par = Par(false);

    /// `f(i)` for every `i` in `0..n`.
    pub fn for_each(self, n: usize, f: impl Fn(usize) + Sync + Send) {
        if self.0 && n > 1 {
            (0..n).into_par_iter().for_each(f);
        } else {
            (0..n).for_each(f);
        }
    }

    /// `f(i)` for every `i` in `0..n`, in order.
    pub fn map<T: Send>(self, n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
        if self.0 && n > 1 {
            (0..n).into_par_iter().map(f).collect()
        } else {
            (0..n).map(f).collect()
        }
    }

    /// `f(i, item)` for every item of `items`, in order of the results: the three velocity
    /// components at once (each with its own pieces inside).
    pub fn map_mut<T: Send, R: Send>(
        self,
        items: &mut [T],
        f: impl Fn(usize, &mut T) -> R + Sync + Send,
    ) -> Vec<R> {
        if self.0 && items.len() > 1 {
            items
                .par_iter_mut()
                .enumerate()
                .map(|(i, t)| f(i, t))
                .collect()
        } else {
            items.iter_mut().enumerate().map(|(i, t)| f(i, t)).collect()
        }
    }

    /// The sum of `f(piece)` over the pieces of [`PIECE`] elements of `0..len`, added in
    /// piece order (one piece: exactly `f(0..len)`).
    pub fn sum(self, len: usize, f: impl Fn(Range<usize>) -> f64 + Sync + Send) -> f64 {
        let parts = self.map(len.div_ceil(PIECE), |p| f(piece(p, len)));
        parts.into_iter().sum()
    }

    /// `f(piece, values)` on the pieces of [`PIECE`] elements of `values`.
    pub fn for_pieces<T: Send>(
        self,
        values: &mut [T],
        f: impl Fn(Range<usize>, &mut [T]) + Sync + Send,
    ) {
        let len = values.len();
        if self.0 && len > PIECE {
            values
                .par_chunks_mut(PIECE)
                .enumerate()
                .for_each(|(p, v)| f(piece(p, len), v));
        } else {
            for (p, v) in values.chunks_mut(PIECE).enumerate() {
                f(piece(p, len), v);
            }
        }
    }
}

/// `planes` planes of `plane` elements in pieces of whole planes (about [`PIECE`]
/// elements): (pieces, planes per piece).
pub(crate) fn plane_pieces(planes: usize, plane: usize) -> (usize, usize) {
    let per = (PIECE / plane.max(1)).max(1);
    (planes.div_ceil(per), per)
}

/// Piece `p` of `0..len`.
pub(crate) fn piece(p: usize, len: usize) -> Range<usize> {
    p * PIECE..((p + 1) * PIECE).min(len)
}

/// The slabs of a slab-ordered sweep over `planes` planes (`periodic`: the last wraps to the
/// first), as plane ranges by phase: the first phase the even slabs, the second the odd
/// ones, the third the last slab alone when an odd count of them wraps (it touches both the
/// first and the one before it). Slabs of one phase never touch.
pub(crate) fn slab_phases(planes: usize, periodic: bool) -> [Vec<Range<usize>>; 3] {
    let count = planes.div_ceil(SLAB);
    let slab = |s: usize| s * SLAB..((s + 1) * SLAB).min(planes);
    let wraps_odd = periodic && count % 2 == 1 && count > 1;
    let paired = if wraps_odd { count - 1 } else { count };
    [
        (0..paired).step_by(2).map(slab).collect(),
        (1..paired).step_by(2).map(slab).collect(),
        if wraps_odd {
            vec![slab(count - 1)]
        } else {
            Vec::new()
        },
    ]
}

/// Whether a sweep over `unknowns` unknowns in `planes` planes is slab-ordered.
pub(crate) fn slab_ordered(unknowns: usize, planes: usize) -> bool {
    unknowns >= SLABS_FROM && planes >= 4 * SLAB
}

/// A slice written by several threads at once, each at elements no other thread reads or
/// writes meanwhile (the slabs of one phase, disjoint pieces).
pub(crate) struct SharedMut<'a, T = f64> {
    ptr: *mut T,
    len: usize,
    _slice: PhantomData<&'a mut [T]>,
}

impl<T> Clone for SharedMut<'_, T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for SharedMut<'_, T> {}

// SAFETY: the users uphold the rule above (no element is written by one thread while
// another thread accesses it), so sharing the pointer is as sound as disjoint borrows.
unsafe impl<T: Send> Send for SharedMut<'_, T> {}
unsafe impl<T: Send> Sync for SharedMut<'_, T> {}

impl<'a, T: Copy> SharedMut<'a, T> {
    pub fn new(v: &'a mut [T]) -> SharedMut<'a, T> {
        SharedMut {
            ptr: v.as_mut_ptr(),
            len: v.len(),
            _slice: PhantomData,
        }
    }

    /// # Safety
    /// No other thread writes element `i` meanwhile.
    #[inline(always)]
    pub unsafe fn get(&self, i: usize) -> T {
        debug_assert!(i < self.len);
        *self.ptr.add(i)
    }

    /// # Safety
    /// No other thread reads or writes element `i` meanwhile.
    #[inline(always)]
    pub unsafe fn set(&self, i: usize, v: T) {
        debug_assert!(i < self.len);
        *self.ptr.add(i) = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slabs_of_one_phase_never_touch_and_cover_every_plane_once() {
        for planes in [1, 3, 4, 5, 8, 12, 13, 16, 17, 20, 24, 30, 120] {
            for periodic in [false, true] {
                let phases = slab_phases(planes, periodic);
                let mut seen = vec![0; planes];
                for phase in &phases {
                    for r in phase {
                        r.clone().for_each(|p| seen[p] += 1);
                    }
                    // Planes adjacent to a slab (wrapping when periodic) are in no other
                    // slab of the phase.
                    for (a, ra) in phase.iter().enumerate() {
                        for rb in &phase[a + 1..] {
                            let touch = |x: usize, y: usize| {
                                x.abs_diff(y) <= 1
                                    || (periodic && planes > 1 && x.abs_diff(y) == planes - 1)
                            };
                            for x in ra.clone() {
                                for y in rb.clone() {
                                    assert!(!touch(x, y), "{planes} {periodic}: {x} {y}");
                                }
                            }
                        }
                    }
                }
                assert!(seen.iter().all(|s| *s == 1), "{planes} {periodic}");
            }
        }
    }

    #[test]
    fn sums_take_the_same_pieces_on_any_pool() {
        let v: Vec<f64> = (0..3 * PIECE + 17)
            .map(|i| (i as f64 * 0.37).sin() * 1e3)
            .collect();
        let f = |r: Range<usize>| v[r].iter().sum::<f64>();
        let one = Par::SEQUENTIAL.sum(v.len(), f);
        for t in [2, 3] {
            let threads = Threads::new(t).unwrap();
            let many = threads.install(|| threads.par().sum(v.len(), f));
            assert_eq!(one.to_bits(), many.to_bits());
        }
        let small = &v[..100];
        assert_eq!(
            Par::SEQUENTIAL
                .sum(small.len(), |r| small[r].iter().sum::<f64>())
                .to_bits(),
            small.iter().sum::<f64>().to_bits()
        );
    }
}
