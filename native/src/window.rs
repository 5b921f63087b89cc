//! The part of a level's input that is still needed, as it streams through the level.
//!
//! The kernel runs all levels of a transform together, a few thousand samples at a
//! time (see `analysis.rs` and `synthesis.rs`): each level reads its input from a
//! `Window` that the level before it fills and that it empties from the front as it
//! goes. A window holds at most a few thousand quaternions, so the whole transform
//! works in cache however long the signal is.

use crate::algebra::Q;

pub struct Window {
    buf: Vec<Q>,
    base: usize,
    cap: usize,
}

impl Window {
    pub fn new(cap: usize) -> Self {
        Window { buf: Vec::with_capacity(cap), base: 0, cap }
    }

    pub fn clear(&mut self) {
        self.buf.clear();
        self.base = 0;
    }

    /// Samples `0 .. avail()` of the level's input have arrived.
    #[inline(always)]
    pub fn avail(&self) -> usize {
        self.base + self.buf.len()
    }

    /// How many more samples fit.
    #[inline(always)]
    pub fn room(&self) -> usize {
        self.cap - self.buf.len()
    }

    /// Sample `i` of the level's input (`i ≥` the first one kept).
    #[inline(always)]
    pub fn at(&self, i: usize) -> Q {
        self.buf[i - self.base]
    }

    /// The samples from `i` on.
    #[inline(always)]
    pub fn from(&self, i: usize) -> &[Q] {
        &self.buf[i - self.base..]
    }

    /// Append `src`.
    #[inline(always)]
    pub fn extend(&mut self, src: &[Q]) {
        debug_assert!(src.len() <= self.room());
        self.buf.extend_from_slice(src);
    }

    /// Append `len` samples, to be written into the slice returned.
    #[inline(always)]
    pub fn grow(&mut self, len: usize) -> &mut [Q] {
        debug_assert!(len <= self.room());
        let start = self.buf.len();
        self.buf.resize(start + len, [0.0; 4]);
        &mut self.buf[start..]
    }

    /// Forget the samples before `i`.
    pub fn keep_from(&mut self, i: usize) {
        if i > self.base {
            self.buf.drain(..i - self.base);
            self.base = i;
        }
    }
}
