//! The loops of one block of a lifting step: pair logs, control points, predictions.
//!
//! A step runs over blocks of at most [`BLOCK`] odds. A block's evens, pair logs,
//! control points and predictions are computed in short loops over
//! structure-of-arrays buffers ([`Soa`], one array per component) that stay in L1 and
//! that the compiler vectorises across samples; one pair log and one control point per
//! block boundary are computed twice (identically), so any split into blocks gives the
//! same bits.

use crate::algebra::*;

/// Odds handled per block.
pub const BLOCK: usize = 128;

/// Capacity of the block buffers: a block reads at most `BLOCK + 3` evens (its own, one
/// before and two after), and the symmetric update's quarter roots one more.
pub const CAP: usize = BLOCK + 4;

/// Quaternions of a block, one array per component.
#[derive(Clone, Copy)]
pub struct Soa {
    pub c: [[f64; CAP]; 4],
}

impl Soa {
    pub const fn new() -> Self {
        Soa { c: [[0.0; CAP]; 4] }
    }
    #[inline(always)]
    pub fn get(&self, i: usize) -> Q {
        [self.c[0][i], self.c[1][i], self.c[2][i], self.c[3][i]]
    }
    #[inline(always)]
    pub fn set(&mut self, i: usize, q: Q) {
        self.c[0][i] = q[0];
        self.c[1][i] = q[1];
        self.c[2][i] = q[2];
        self.c[3][i] = q[3];
    }
}

/// Work space of the block loops (about 22 kB), reused by every block of every level.
pub struct Work {
    pub ev: Soa,             // extended evens E(j0-1 … j1+1)
    pub pl: [[f64; CAP]; 3], // pair logs P(j0-1 … j1)
    pub sc: Soa,             // control points s_{j0} … s_{j1}
    pub a: Soa,              // odds (forward) / details (inverse)
    pub b: Soa,              // predictions, then coarse (forward) / odds (inverse)
    pub d: Soa,              // details (forward)
    pub q: Soa,              // quarter roots of details (symmetric update)
    pub t: Soa,              // the control points' halves of the predictions
    pub na: [f64; CAP],
    pub nb: [f64; CAP],
    pub out: [Q; 2 * CAP], // the block's output samples, in order
}

impl Work {
    pub fn new() -> Box<Self> {
        Box::new(Work {
            ev: Soa::new(),
            pl: [[0.0; CAP]; 3],
            sc: Soa::new(),
            a: Soa::new(),
            b: Soa::new(),
            d: Soa::new(),
            q: Soa::new(),
            t: Soa::new(),
            na: [0.0; CAP],
            nb: [0.0; CAP],
            out: [[0.0; 4]; 2 * CAP],
        })
    }

    /// Control points `sc[i] = s(ev[i+1])` for `i < len - 2`, from the `len` samples in `ev`.
    #[inline(always)]
    pub fn control_block(&mut self, len: usize) {
        pair_logs(&self.ev, &mut self.pl, len - 1);
        controls(&self.ev, &self.pl, &mut self.sc, len - 2);
    }

    /// Pair logs, control points and predictions of a block whose `len = no_evens + 3`
    /// extended evens are in `ev`: leaves `p_{j0+i}` in `b` for `i < no` (odds).
    #[inline(always)]
    pub fn predict_block(&mut self, len: usize, no: usize) {
        self.control_block(len);
        predictions(&self.ev, &self.sc, &mut self.b, &mut self.t, &mut self.na, &mut self.nb, no);
    }
}

/// Pair logs `pl[i] = log(pos(ev[i]⁻¹ ev[i+1]))` for `i < n`: `log(r) = atan2(|v|, w)/|v| · v`.
/// The first loop uses the small-angle series; where some pair is outside its range, a
/// second loop computes the wide form for the whole block and keeps it for those pairs.
#[inline(always)]
fn pair_logs(ev: &Soa, pl: &mut [[f64; CAP]; 3], n: usize) {
    assert!(n < CAP);
    let mut wide = false;
    for i in 0..n {
        let r = positive_w(mul(conj(ev.get(i)), ev.get(i + 1)));
        let s2 = r[1] * r[1] + r[2] * r[2] + r[3] * r[3];
        let f = atan_ratio_small(s2, r[0]);
        wide |= needs_wide(s2, r[0]);
        pl[0][i] = f * r[1];
        pl[1][i] = f * r[2];
        pl[2][i] = f * r[3];
    }
    if wide {
        for i in 0..n {
            let r = positive_w(mul(conj(ev.get(i)), ev.get(i + 1)));
            let s2 = r[1] * r[1] + r[2] * r[2] + r[3] * r[3];
            let keep = !needs_wide(s2, r[0]);
            let f = atan_ratio_wide(s2, r[0]);
            for c in 0..3 {
                pl[c][i] = if keep { pl[c][i] } else { f * r[c + 1] };
            }
        }
    }
}

/// Control points `sc[i] = s(ev[i+1])` from the pair logs on either side, `i < n`.
#[inline(always)]
fn controls(ev: &Soa, pl: &[[f64; CAP]; 3], sc: &mut Soa, n: usize) {
    assert!(n + 1 < CAP);
    for i in 0..n {
        let prev = [pl[0][i], pl[1][i], pl[2][i]];
        let next = [pl[0][i + 1], pl[1][i + 1], pl[2][i + 1]];
        sc.set(i, control(ev.get(i + 1), prev, next));
    }
}

/// Predictions `p[i] = squad(ev[i+1], ev[i+2], sc[i], sc[i+1], ½)` for `i < n`, as
/// [`predict_fast`] computes them, in two short loops (which vectorise better).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn predictions(ev: &Soa, sc: &Soa, p: &mut Soa, t: &mut Soa, na: &mut [f64; CAP], nb: &mut [f64; CAP], n: usize) {
    assert!(n + 2 < CAP);
    for i in 0..n {
        let a = signed_sum(ev.get(i + 1), ev.get(i + 2));
        let b = signed_sum(sc.get(i), sc.get(i + 1));
        na[i] = dot(a, a).sqrt();
        nb[i] = dot(b, b).sqrt();
        p.set(i, a);
        t.set(i, b);
    }
    for i in 0..n {
        let (a, b) = (p.get(i), t.get(i));
        let sb = if dot(a, b) < 0.0 { -na[i] } else { na[i] };
        let nbi = nb[i];
        p.set(
            i,
            normalize([a[0] * nbi + b[0] * sb, a[1] * nbi + b[1] * sb, a[2] * nbi + b[2] * sb, a[3] * nbi + b[3] * sb]),
        );
    }
}

/// `squad(e0, e1, s0, s1, ½) = slerp(slerp(e0, e1, ½), slerp(s0, s1, ½), ½)`.
/// The two inner normalisations are independent, and the outer normalised sum only
/// needs their ratio: `a/|a| ± b/|b| ∝ a|b| ± b|a|`. (The kernel runs the same
/// arithmetic over a block in [`predictions`]; the tests compare this with [`predict`].)
#[cfg(test)]
fn predict_fast(e0: Q, e1: Q, s0: Q, s1: Q) -> Q {
    let (a, b) = (signed_sum(e0, e1), signed_sum(s0, s1));
    let (na, nb) = (dot(a, a).sqrt(), dot(b, b).sqrt());
    let sb = if dot(a, b) < 0.0 { -na } else { na };
    normalize([a[0] * nb + b[0] * sb, a[1] * nb + b[1] * sb, a[2] * nb + b[2] * sb, a[3] * nb + b[3] * sb])
}

/// `squad(e0, e1, s0, s1, ½)` written plainly.
#[cfg(test)]
fn predict(e0: Q, e1: Q, s0: Q, s1: Q) -> Q {
    let half = |a, b| normalize(signed_sum(a, b));
    half(half(e0, e1), half(s0, s1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::rand_unit;

    #[test]
    fn fast_predict_matches_plain() {
        let mut seed = 3u64;
        for _ in 0..10000 {
            let (a, b, c, d) = (rand_unit(&mut seed), rand_unit(&mut seed), rand_unit(&mut seed), rand_unit(&mut seed));
            let (p, f) = (predict(a, b, c, d), predict_fast(a, b, c, d));
            for i in 0..4 {
                assert!((p[i] - f[i]).abs() < 1e-13);
            }
        }
    }
}
