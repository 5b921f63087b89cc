//! The inverse transform of one packed decomposition, all levels at once.
//!
//! The mirror of `analysis.rs`: step `i` rebuilds `c_i` (`n_i` samples) from the coarse
//! signal `c_{i+1}` (`m` samples, streaming into its [`Window`]) and the details `d_i`
//! (`k`, read from the packed input), and appends the rebuilt samples, in order, to the
//! window of step `i - 1`; step 0 writes the signal, made hemisphere-continuous on the
//! way. A step lifts only as many evens as the next window has room for (each gives two
//! samples), so the windows stay small and the whole transform works in cache.

use crate::algebra::*;
use crate::block::{Work, BLOCK};
use crate::continuity::{all_unit, Continuity};
use crate::prefetch::{prefetch, prefetch_write};
use crate::window::Window;
use crate::Scratch;

/// One step's progress: evens `0 .. done` have been rebuilt and merged.
struct Step {
    m: usize,
    k: usize,
    done: usize,
    symmetric: bool,
    before: Q,     // E(-1)
    after: (Q, Q), // E(m), E(m+1), once the coarse input is complete
}

impl Step {
    fn new(m: usize, k: usize, symmetric: bool) -> Self {
        Step { m, k, done: 0, symmetric, before: IDENTITY, after: (IDENTITY, IDENTITY) }
    }

    /// `d_j^{¼}` for `0 ≤ j < k`, else the identity (symmetric update).
    #[inline(always)]
    fn quarter(&self, d: &[Q], j: isize) -> Q {
        if j >= 0 && (j as usize) < self.k {
            quarter_positive(positive_w(d[j as usize]))
        } else {
            IDENTITY
        }
    }

    /// The even `e_j` before the update, from the coarse sample `c = c_j`.
    #[inline(always)]
    fn even(&self, d: &[Q], j: usize, c: Q) -> Q {
        if self.symmetric {
            mul(conj(mul(self.quarter(d, j as isize), self.quarter(d, j as isize - 1))), c)
        } else if j < self.k {
            apply_inv_sqrt(positive_w(d[j]), c)
        } else {
            c
        }
    }

    /// Rebuild the evens that `win` allows, at most `room / 2` of them, handing the
    /// samples `c[2j], c[2j+1]` to `emit` in order, a block at a time; waits for a whole block unless the
    /// coarse input is complete. Clears `*unit` if a detail is not unit (to `tol`).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn run(
        &mut self,
        win: &mut Window,
        d: &[Q],
        room: usize,
        tol: f64,
        unit: &mut bool,
        w: &mut Work,
        mut emit: impl FnMut(&[Q]),
    ) {
        let (m, k) = (self.m, self.k);
        let avail = win.avail();
        let complete = avail == m;
        // even j needs the coarse input up to E(j+1) = c[j+1]
        let reach = if complete { m } else { avail.saturating_sub(2) };
        let j1max = reach.min(self.done.saturating_add(room / 2));
        if j1max <= self.done || (j1max < m && j1max - self.done < BLOCK) {
            return;
        }
        if self.done == 0 {
            let e0 = self.even(d, 0, win.at(0));
            self.before = if m == 1 { e0 } else { geodesic_extrapolate(e0, self.even(d, 1, win.at(1))) };
        }
        if complete {
            let last = self.even(d, m - 1, win.at(m - 1));
            self.after = if m == 1 { (last, last) } else { extensions_after(self.even(d, m - 2, win.at(m - 2)), last) };
        }
        let mut ok = true;
        let mut j0 = self.done;
        while j0 < j1max {
            let j1 = (j0 + BLOCK).min(j1max);
            let len = j1 - j0 + 3;
            self.load_evens(w, win, d, j0, len);
            let no = j1.min(k).saturating_sub(j0);
            prefetch(&d[j1.min(k)..(j1 + BLOCK).min(k)]); // the next block's details
            for i in 0..no {
                let x = d[j0 + i];
                ok &= !not_unit(x, tol);
                w.a.set(i, positive_w(x));
            }
            w.predict_block(len, no);
            for i in 0..no {
                w.b.set(i, mul(w.a.get(i), w.b.get(i)));
            }
            for i in 0..j1 - j0 {
                w.out[2 * i] = w.ev.get(i + 1);
            }
            for i in 0..no {
                w.out[2 * i + 1] = w.b.get(i);
            }
            emit(&w.out[..j1 - j0 + no]);
            j0 = j1;
        }
        *unit &= ok;
        self.done = j1max;
        win.keep_from(j1max.saturating_sub(1)); // c[done-1] starts the next block
    }

    /// `w.ev[i] = E(j0 - 1 + i)` for `i < len`: the evens `e_j` recovered from the coarse
    /// samples, and their extensions.
    #[inline(always)]
    fn load_evens(&self, w: &mut Work, win: &Window, d: &[Q], j0: usize, len: usize) {
        if self.symmetric {
            for i in 0..len + 1 {
                w.q.set(i, self.quarter(d, (j0 + i) as isize - 2)); // q[i] = d_{j0-2+i}^{¼}
            }
        }
        if j0 >= 1 && j0 + len - 1 <= self.k {
            let c = win.from(j0 - 1);
            if self.symmetric {
                for i in 0..len {
                    w.ev.set(i, mul(conj(mul(w.q.get(i + 1), w.q.get(i))), c[i]));
                }
            } else {
                let dd = &d[j0 - 1..];
                for i in 0..len {
                    w.ev.set(i, apply_inv_sqrt(positive_w(dd[i]), c[i]));
                }
            }
            return;
        }
        for i in 0..len {
            let j = j0 + i; // E(j - 1)
            let e = if j == 0 {
                self.before
            } else if j - 1 < self.m {
                let c = win.at(j - 1);
                if self.symmetric {
                    mul(conj(mul(w.q.get(i + 1), w.q.get(i))), c)
                } else {
                    self.even(d, j - 1, c)
                }
            } else if j - 1 == self.m {
                self.after.0
            } else {
                self.after.1
            };
            w.ev.set(i, e);
        }
    }
}

/// Inverse of [`crate::analysis::forward_signal`]: from the packed decomposition `packed`
/// (`N`, coarse lengths `lens` per step, `levels ≥ 1`) to the hemisphere-continuous
/// signal `out`. Returns whether every packed quaternion was unit (to `tol`).
#[inline(always)] // into each instruction set's build of the kernel (lib.rs)
pub fn inverse_signal(packed: &[Q], out: &mut [Q], lens: &[usize], symmetric: bool, tol: f64, s: &mut Scratch) -> bool {
    let levels = lens.len() - 1;
    let top = lens[levels];
    let mut steps: Vec<Step> = (0..levels).map(|i| Step::new(lens[i + 1], lens[i] - lens[i + 1], symmetric)).collect();
    let (work, windows) = s.prepare(levels);
    let (mut fed, mut unit, mut continuity, mut pos) = (0, true, Continuity::new(), 0);
    while steps[0].done < steps[0].m {
        let win = &mut windows[levels - 1];
        let take = (top - fed).min(win.room());
        let src = &packed[fed..fed + take];
        unit &= all_unit(src, tol);
        win.extend(src);
        fed += take;
        for i in (0..levels).rev() {
            let d = &packed[lens[i + 1]..lens[i]];
            if i > 0 {
                let (lower, upper) = windows.split_at_mut(i);
                let next = &mut lower[i - 1];
                let room = next.room();
                steps[i].run(&mut upper[0], d, room, tol, &mut unit, work, |block| next.extend(block));
            } else {
                steps[0].run(&mut windows[0], d, usize::MAX, tol, &mut unit, work, |block| {
                    continuity.apply(block, &mut out[pos..]);
                    pos += block.len();
                    let n = out.len();
                    let ahead = (pos + 2 * BLOCK).min(n); // the next block's samples are underway
                    prefetch_write(&mut out[ahead..(ahead + 2 * BLOCK).min(n)]);
                });
            }
        }
    }
    unit
}
