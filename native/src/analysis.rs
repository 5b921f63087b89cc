//! The forward transform of one signal, all levels at once.
//!
//! Step `i` turns its input `c_i` (`n_i` samples) into the coarse signal `c_{i+1}`
//! (`m = ⌈n_i/2⌉`) and the details `d_i` (`k = ⌊n_i/2⌋`). Done one whole step after the
//! other, every step is a pass over memory, and a long signal no longer fits in cache:
//! the cost per sample grew with the length. Here the input is fed a chunk at a time
//! into step 0's [`Window`]; each step lifts whatever evens its window allows and
//! appends their coarse samples to the next step's window, so every step runs right
//! behind the one before it, in cache. A step's details go straight to their place in
//! the packed output; the last step's coarse samples too.

use crate::algebra::*;
use crate::block::{Work, BLOCK};
use crate::continuity::{all_unit, Continuity};
use crate::prefetch::{prefetch, prefetch_write};
use crate::window::Window;
use crate::{Scratch, FEED};

/// One step's progress: evens `0 .. done` have been lifted.
struct Step {
    n: usize,
    m: usize,
    k: usize,
    done: usize,
    before: Q,     // E(-1)
    after: (Q, Q), // E(m), E(m+1), once the input is complete
    q_prev: Q,     // d_{done-1}^{¼} (symmetric update)
}

impl Step {
    fn new(n: usize) -> Self {
        Step { n, m: n.div_ceil(2), k: n / 2, done: 0, before: IDENTITY, after: (IDENTITY, IDENTITY), q_prev: IDENTITY }
    }

    /// Lift the evens that `win` allows, at most `room` of them (one coarse sample each,
    /// handed to `emit` in order, a block at a time); waits for a whole block unless the input is complete.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn run(
        &mut self,
        win: &mut Window,
        details: &mut [Q],
        room: usize,
        symmetric: bool,
        w: &mut Work,
        mut emit: impl FnMut(&[Q]),
    ) {
        let (m, k) = (self.m, self.k);
        let avail = win.avail();
        let complete = avail == self.n;
        // even j needs the input up to E(j+1) = c[2j+2]
        let reach = if complete { m } else { avail.saturating_sub(3) / 2 };
        let j1max = reach.min(self.done.saturating_add(room));
        if j1max <= self.done || (j1max < m && j1max - self.done < BLOCK) {
            return;
        }
        if self.done == 0 {
            self.before = if m == 1 { win.at(0) } else { geodesic_extrapolate(win.at(0), win.at(2)) };
        }
        if complete {
            self.after =
                if m == 1 { (win.at(0), win.at(0)) } else { extensions_after(win.at(2 * m - 4), win.at(2 * m - 2)) };
        }
        let mut j0 = self.done;
        while j0 < j1max {
            let j1 = (j0 + BLOCK).min(j1max);
            let len = j1 - j0 + 3;
            self.load_evens(w, win, j0, len);
            let jo = j1.min(k);
            let no = jo.saturating_sub(j0);
            prefetch_write(&mut details[jo..(jo + BLOCK).min(k)]); // the next block's
            let odds = win.from(2 * j0 + 1);
            for i in 0..no {
                w.a.set(i, odds[2 * i]);
            }
            w.predict_block(len, no);
            for i in 0..no {
                w.d.set(i, positive_w(mul(w.a.get(i), conj(w.b.get(i)))));
            }
            // (one loop per update rule: a branch inside would keep them from vectorising)
            if symmetric {
                w.q.set(0, self.q_prev);
                for i in 0..no {
                    w.q.set(i + 1, quarter_positive(w.d.get(i)));
                }
                for i in 0..no {
                    w.b.set(i, mul(mul(w.q.get(i + 1), w.q.get(i)), w.ev.get(i + 1)));
                }
                self.q_prev = w.q.get(no);
            } else {
                for i in 0..no {
                    w.b.set(i, apply_sqrt(w.d.get(i), w.ev.get(i + 1)));
                }
            }
            for (i, dst) in details[j0..jo].iter_mut().enumerate() {
                *dst = w.d.get(i);
            }
            for i in 0..no {
                w.out[i] = w.b.get(i);
            }
            if jo < j1 {
                // the last even of an odd-length input has no detail
                let e = w.ev.get(no + 1);
                w.out[no] = if symmetric { mul(self.q_prev, e) } else { e };
            }
            emit(&w.out[..j1 - j0]);
            j0 = j1;
        }
        self.done = j1max;
        win.keep_from((2 * j1max).saturating_sub(2)); // E(done-1) starts the next block
    }

    /// `w.ev[i] = E(j0 - 1 + i)` for `i < len`: the evens `c[2j]` and their extensions.
    #[inline(always)]
    fn load_evens(&self, w: &mut Work, win: &Window, j0: usize, len: usize) {
        if j0 >= 1 && j0 + len - 1 <= self.m {
            let x = win.from(2 * (j0 - 1));
            for i in 0..len {
                w.ev.set(i, x[2 * i]);
            }
            return;
        }
        for i in 0..len {
            let j = j0 + i; // E(j - 1)
            let e = if j == 0 {
                self.before
            } else if j - 1 < self.m {
                win.at(2 * (j - 1))
            } else if j - 1 == self.m {
                self.after.0
            } else {
                self.after.1
            };
            w.ev.set(i, e);
        }
    }
}

/// Forward transform of `input` (`N` unit quaternions) into the packed decomposition
/// `out` (`N`): `[coarse | details of step L-1 | … | details of step 0]`, `levels ≥ 1`.
/// Returns whether every input sample was unit (to `tol`).
#[inline(always)] // into each instruction set's build of the kernel (lib.rs)
pub fn forward_signal(input: &[Q], out: &mut [Q], lens: &[usize], symmetric: bool, tol: f64, s: &mut Scratch) -> bool {
    let levels = lens.len() - 1;
    let n = input.len();
    let (coarse, mut rest) = out.split_at_mut(lens[levels]);
    let mut details: Vec<&mut [Q]> = Vec::with_capacity(levels);
    for i in (0..levels).rev() {
        let (d, r) = std::mem::take(&mut rest).split_at_mut(lens[i] - lens[i + 1]);
        details.push(d);
        rest = r;
    }
    details.reverse(); // details[i]: step i
    let mut steps: Vec<Step> = lens[..levels].iter().map(|&n| Step::new(n)).collect();
    let (work, windows) = s.prepare(levels);
    let (mut fed, mut unit, mut continuity) = (0, true, Continuity::new());
    while steps[levels - 1].done < steps[levels - 1].m {
        let take = (n - fed).min(windows[0].room()).min(FEED);
        let src = &input[fed..fed + take];
        unit &= all_unit(src, tol);
        continuity.apply(src, windows[0].grow(take));
        fed += take;
        prefetch(&input[fed..(fed + FEED).min(n)]);
        for i in 0..levels {
            let (here, next) = windows[i..].split_first_mut().unwrap();
            if i + 1 < levels {
                let next = &mut next[0];
                let room = next.room();
                steps[i].run(here, details[i], room, symmetric, work, |block| next.extend(block));
            } else {
                let mut pos = steps[i].done;
                steps[i].run(here, details[i], usize::MAX, symmetric, work, |block| {
                    coarse[pos..pos + block.len()].copy_from_slice(block);
                    pos += block.len();
                });
            }
        }
    }
    unit
}
