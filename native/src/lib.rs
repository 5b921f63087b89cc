//! Native kernel of mocapflow: the SQUAD quaternion lifting scheme.
//!
//! Same conventions as `src/mocapflow/lifting.py` (the readable numpy reference)
//! and `../shared/docs/lifting.md`: unit quaternions `[w, x, y, z]`, scalar first;
//! hemisphere continuity of the input first; split into evens and odds; predict
//! each odd by `squad(e_k, e_{k+1}, s_k, s_{k+1}, ½)` over geodesically extended
//! evens; detail `d_k = o_k p_k⁻¹` with `w ≥ 0`; update `e'_k = d_k^{½} e_k`
//! ("paper") or `d_k^{¼} d_{k-1}^{¼} e_k` ("symmetric").
//!
//! Layout. The Python side hands over C-contiguous float64 arrays `(B, N, 4)`.
//! A decomposition of `L` steps is *packed* per signal into `N` quaternions:
//! `[coarse (n_L) | details of step L-1 | … | details of step 0 (the finest)]`
//! with `n_0 = N`, `n_{i+1} = ⌈n_i / 2⌉`: the details of step `i` occupy
//! `[n_{i+1}, n_i)`. This is exactly the layout that an in-place lifting step
//! leaves behind, so the forward transform works inside its output buffer
//! (plus one scratch of `⌊N/2⌋` quaternions per worker) and the inverse inside
//! its output buffer (no scratch at all).
//!
//! Cost (the "note on cost" of lifting.md). At `t = ½` every slerp is a
//! normalised sum, and `d^{½} = (1 + d)/|1 + d|` for `w ≥ 0`: no trigonometry.
//! Only control points need `log`/`exp`; the two relative quaternions of a
//! control point are shared with its neighbours (`e_k⁻¹ e_{k-1}` is the conjugate
//! of `e_{k-1}⁻¹ e_k`, and `log` of a conjugate is the negated `log`), so each
//! pair of neighbours costs one `log` and each control point one `exp`. `exp`
//! of the tangent `v` (|v| ≤ π/4 by construction) is `[cos|v|, sinc|v| v]`, both
//! even functions evaluated as polynomials in `|v|²` (no square root, no libm);
//! `log` of a small relative rotation is `atan(t)/t` as a polynomial in `t²`
//! (`atan2` beyond `t = ¼`). Each step runs over blocks of 128 odds: the block's
//! evens, pair logs, control points and predictions are computed in short loops
//! over structure-of-arrays buffers, which the compiler vectorises; the whole
//! kernel is also built for AVX2 and that build is used when the CPU has it.
//!
//! Threads: `threads = 0` uses rayon's global pool (all cores), `1` the calling
//! thread only, `n` a pool of `n` workers; one signal is one task. The GIL is
//! released while the kernel runs. Inputs are *not* checked for unit norm here:
//! `mocapflow.lifting` checks them before calling the kernel.

use numpy::{PyArray1, PyArray3, PyArrayMethods, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rayon::prelude::*;

type Q = [f64; 4];
type V = [f64; 3];

const IDENTITY: Q = [1.0, 0.0, 0.0, 0.0];

// ---------------------------------------------------------------- quaternion algebra
#[inline(always)]
fn mul(a: Q, b: Q) -> Q {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

#[inline(always)]
fn conj(q: Q) -> Q {
    [q[0], -q[1], -q[2], -q[3]]
}

/// `conj(a) b` without forming the conjugate.
#[inline(always)]
fn mul_conj_left(a: Q, b: Q) -> Q {
    mul(conj(a), b)
}

#[inline(always)]
fn dot(a: Q, b: Q) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

#[inline(always)]
fn neg(q: Q) -> Q {
    [-q[0], -q[1], -q[2], -q[3]]
}

#[inline(always)]
fn positive_w(q: Q) -> Q {
    if q[0] < 0.0 {
        neg(q)
    } else {
        q
    }
}

#[inline(always)]
fn scale(q: Q, s: f64) -> Q {
    [q[0] * s, q[1] * s, q[2] * s, q[3] * s]
}

#[inline(always)]
fn normalize(q: Q) -> Q {
    scale(q, 1.0 / dot(q, q).sqrt())
}

/// `slerp(a, b, ½)` on the shorter arc: `(a ± b)/|a ± b|` (the plain form of
/// what [`predict_fast`] computes; kept for the tests).
#[cfg(test)]
#[inline(always)]
fn half_slerp(a: Q, b: Q) -> Q {
    let s = if dot(a, b) < 0.0 {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]]
    } else {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
    };
    normalize(s)
}

/// `d^{½} = (1 + d)/|1 + d|` for `w ≥ 0`.
#[inline(always)]
fn sqrt_positive(d: Q) -> Q {
    normalize([d[0] + 1.0, d[1], d[2], d[3]])
}

/// `edge inner⁻¹ edge`, made `w ≥ 0`.
#[inline(always)]
fn geodesic_extrapolate(edge: Q, inner: Q) -> Q {
    positive_w(mul(mul(edge, conj(inner)), edge))
}

/// `atan(t)/t = Σ (-1)^k t^{2k}/(2k+1)` for `t² < LOG_SERIES_MAX` (truncation error
/// below `0.0625^14/29 ≈ 5e-19`); beyond, `atan2`.
const LOG_SERIES_MAX: f64 = 0.0625;
const ATAN_OVER_T: [f64; 14] = [
    1.0,
    -1.0 / 3.0,
    1.0 / 5.0,
    -1.0 / 7.0,
    1.0 / 9.0,
    -1.0 / 11.0,
    1.0 / 13.0,
    -1.0 / 15.0,
    1.0 / 17.0,
    -1.0 / 19.0,
    1.0 / 21.0,
    -1.0 / 23.0,
    1.0 / 25.0,
    -1.0 / 27.0,
];

#[inline(always)]
fn horner<const K: usize>(c: &[f64; K], x: f64) -> f64 {
    let mut acc = c[K - 1];
    let mut i = K - 1;
    while i > 0 {
        i -= 1;
        acc = acc * x + c[i];
    }
    acc
}

/// `cos x` and `sin x / x` as polynomials in `x²` (Taylor), for `x² ≤ EXP_SERIES_MAX`.
#[cfg_attr(not(test), allow(dead_code))] // the bound the series are tested to
const EXP_SERIES_MAX: f64 = 0.62; // (π/4)² = 0.617: the tangents of control points stay below
const COS: [f64; 10] = [
    1.0,
    -1.0 / 2.0,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40320.0,
    -1.0 / 3628800.0,
    1.0 / 479001600.0,
    -1.0 / 87178291200.0,
    1.0 / 20922789888000.0,
    -1.0 / 6402373705728000.0,
];
const SINC: [f64; 10] = [
    1.0,
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362880.0,
    -1.0 / 39916800.0,
    1.0 / 6227020800.0,
    -1.0 / 1307674368000.0,
    1.0 / 355687428096000.0,
    -1.0 / 121645100408832000.0,
];

/// `exp(v) = [cos |v|, sin |v| v/|v|]` for `|v|² ≤ EXP_SERIES_MAX`: the control points'
/// tangents are `-(P_k - P_{k-1})/4` with `|P| ≤ π/2`, so `|v| ≤ π/4`.
#[inline(always)]
fn exp3(v: V) -> Q {
    let t2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let (c, s) = (horner(&COS, t2), horner(&SINC, t2));
    [c, s * v[0], s * v[1], s * v[2]]
}

/// Control point `s = cur exp(-(log(cur⁻¹ nxt) + log(cur⁻¹ prev))/4)` from the pair
/// logs `next = log(pos(cur⁻¹ nxt))` and `prev = log(pos(prev⁻¹ cur)) = -log(pos(cur⁻¹ prev))`.
#[inline(always)]
fn control(cur: Q, prev: V, next: V) -> Q {
    mul(
        cur,
        exp3([
            -0.25 * (next[0] - prev[0]),
            -0.25 * (next[1] - prev[1]),
            -0.25 * (next[2] - prev[2]),
        ]),
    )
}

/// `squad(e0, e1, s0, s1, ½)` written plainly (tests compare [`predict_fast`] with it).
#[cfg(test)]
#[inline(always)]
fn predict(e0: Q, e1: Q, s0: Q, s1: Q) -> Q {
    half_slerp(half_slerp(e0, e1), half_slerp(s0, s1))
}

/// The extended evens beyond each end: `(e_{-1}, e_m, e_{m+1})`; `x` holds the
/// evens at `x[2j]` (`stride = 2`) or `x[j]` (`stride = 1`).
#[inline(always)]
fn extensions(x: &[Q], m: usize, stride: usize) -> (Q, Q, Q) {
    if m == 1 {
        return (x[0], x[0], x[0]);
    }
    let before = geodesic_extrapolate(x[0], x[stride]);
    let last = x[(m - 1) * stride];
    let after1 = geodesic_extrapolate(last, x[(m - 2) * stride]);
    let after2 = geodesic_extrapolate(after1, last);
    (before, after1, after2)
}

// ---------------------------------------------------------------- one step, in place
/// Odds handled per block: the pair logs and control points of a block are computed
/// in short independent loops (so the CPU overlaps their latencies) into small
/// stack buffers; one pair log and one control point per block boundary are
/// recomputed (identically).
const BLOCK: usize = 128;

/// `squad(e0, e1, s0, s1, ½) = slerp(slerp(e0, e1, ½), slerp(s0, s1, ½), ½)`.
/// The two inner normalisations are independent, and the outer normalised sum only
/// needs their ratio: `a/|a| ± b/|b| ∝ a|b| ± b|a|`. (The kernel runs the same
/// arithmetic over a block in [`predictions`]; the tests compare this with [`predict`].)
#[cfg(test)]
#[inline(always)]
fn predict_fast(e0: Q, e1: Q, s0: Q, s1: Q) -> Q {
    let a = if dot(e0, e1) < 0.0 {
        [e0[0] - e1[0], e0[1] - e1[1], e0[2] - e1[2], e0[3] - e1[3]]
    } else {
        [e0[0] + e1[0], e0[1] + e1[1], e0[2] + e1[2], e0[3] + e1[3]]
    };
    let b = if dot(s0, s1) < 0.0 {
        [s0[0] - s1[0], s0[1] - s1[1], s0[2] - s1[2], s0[3] - s1[3]]
    } else {
        [s0[0] + s1[0], s0[1] + s1[1], s0[2] + s1[2], s0[3] + s1[3]]
    };
    let na = dot(a, a).sqrt();
    let nb = dot(b, b).sqrt();
    let sb = if dot(a, b) < 0.0 { -na } else { na };
    normalize([
        a[0] * nb + b[0] * sb,
        a[1] * nb + b[1] * sb,
        a[2] * nb + b[2] * sb,
        a[3] * nb + b[3] * sb,
    ])
}

/// `d^{½} e = (1 + d) e / |1 + d|` for `w ≥ 0`.
#[inline(always)]
fn apply_sqrt(d: Q, e: Q) -> Q {
    let h = [d[0] + 1.0, d[1], d[2], d[3]];
    let inv = 1.0 / dot(h, h).sqrt();
    scale(mul(h, e), inv)
}

/// `d^{-½} e = (1 + d)* e / |1 + d|` for `w ≥ 0`.
#[inline(always)]
fn apply_inv_sqrt(d: Q, e: Q) -> Q {
    let h = [d[0] + 1.0, d[1], d[2], d[3]];
    let inv = 1.0 / dot(h, h).sqrt();
    scale(mul(conj(h), e), inv)
}

/// Capacity of the block buffers: a block holds at most `2·BLOCK - 1` evens plus
/// three extended ones.
const CAP: usize = 2 * BLOCK + 3;

/// Quaternions of a block in structure-of-arrays form (one array per component), so
/// that the block loops below vectorise across samples (SSE2, or AVX2 when the CPU
/// has it: see [`forward_signal`]). Without FMA contraction both give the same bits.
#[derive(Clone, Copy)]
struct Soa {
    c: [[f64; CAP]; 4],
}

impl Soa {
    const fn new() -> Self {
        Soa { c: [[0.0; CAP]; 4] }
    }
    #[inline(always)]
    fn get(&self, i: usize) -> Q {
        [self.c[0][i], self.c[1][i], self.c[2][i], self.c[3][i]]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, q: Q) {
        self.c[0][i] = q[0];
        self.c[1][i] = q[1];
        self.c[2][i] = q[2];
        self.c[3][i] = q[3];
    }
}

/// Per-signal work space of the block loops (about 25 kB, reused by every step).
struct Work {
    ev: Soa,           // extended evens E(j0-1 … j1+1)
    pl: [[f64; CAP]; 3], // pair logs P(j0-1 … j1)
    sc: Soa,           // control points s_{j0} … s_{j1}
    a: Soa,            // odds (forward) / details (inverse)
    b: Soa,            // coarse (forward) / odds (inverse)
    d: Soa,            // details (forward)
    q: Soa,            // quarter roots of the details (symmetric update), shifted by one
    t: Soa,            // normalised-sum halves of the predictions
    na: [f64; CAP],
    nb: [f64; CAP],
}

impl Work {
    fn new() -> Box<Self> {
        Box::new(Work { ev: Soa::new(), pl: [[0.0; CAP]; 3], sc: Soa::new(), a: Soa::new(), b: Soa::new(),
                        d: Soa::new(), q: Soa::new(), t: Soa::new(), na: [0.0; CAP], nb: [0.0; CAP] })
    }
}

/// Pair logs `pl[i] = log(pos(ev[i]⁻¹ ev[i+1]))` for `i < n`: `log(q) = θ n` with
/// `θ/|v| = atan(|v|/w)/|v| = (atan(t)/t)/w`, `t = |v|/w`. The vector loop uses the
/// `atan(t)/t` series; pairs outside its range (`t² ≥ LOG_SERIES_MAX`, including
/// `w = 0`) are redone with `atan2(|v|, w)/|v|`, as numpy's `_log` computes it.
#[inline(always)]
fn pair_logs(ev: &Soa, pl: &mut [[f64; CAP]; 3], n: usize) {
    assert!(n < CAP);
    let mut far = false;
    for i in 0..n {
        let r = positive_w(mul_conj_left(ev.get(i), ev.get(i + 1)));
        let s2 = r[1] * r[1] + r[2] * r[2] + r[3] * r[3];
        let inv_w = 1.0 / r[0];
        let f = horner(&ATAN_OVER_T, s2 * inv_w * inv_w) * inv_w;
        far |= !(s2 < LOG_SERIES_MAX * (r[0] * r[0]));
        pl[0][i] = f * r[1];
        pl[1][i] = f * r[2];
        pl[2][i] = f * r[3];
    }
    if far {
        for i in 0..n {
            let r = positive_w(mul_conj_left(ev.get(i), ev.get(i + 1)));
            let s2 = r[1] * r[1] + r[2] * r[2] + r[3] * r[3];
            if !(s2 < LOG_SERIES_MAX * (r[0] * r[0])) {
                let s = s2.sqrt();
                let f = if s > 0.0 { s.atan2(r[0]) / s } else { 0.0 };
                let v = [f * r[1], f * r[2], f * r[3]];
                pl[0][i] = v[0];
                pl[1][i] = v[1];
                pl[2][i] = v[2];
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

#[inline(always)]
fn signed_sum(a: Q, b: Q) -> Q {
    if dot(a, b) < 0.0 {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]]
    } else {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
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
        p.set(i, normalize([
            a[0] * nbi + b[0] * sb,
            a[1] * nbi + b[1] * sb,
            a[2] * nbi + b[2] * sb,
            a[3] * nbi + b[3] * sb,
        ]));
    }
}

/// Fill `ev[i] = E(first + i)` for `i < len`: the evens of `x` (at `x[stride·j]`) and
/// their geodesic extensions `before = E(-1)`, `after = (E(m), E(m+1))`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn load_evens(ev: &mut Soa, x: &[Q], stride: usize, m: usize, first: isize, len: usize, before: Q, after: (Q, Q)) {
    for i in 0..len {
        let j = first + i as isize;
        let e = if j < 0 {
            before
        } else if (j as usize) < m {
            x[stride * j as usize]
        } else if j as usize == m {
            after.0
        } else {
            after.1
        };
        ev.set(i, e);
    }
}

/// One forward step on `x[0..n]` (hemisphere-continuous), `n ≥ 2`: leaves the coarse
/// signal in `x[0..m]` and the details in `x[m..n]`. `scratch` holds `⌊n/2⌋` quaternions.
#[inline(always)]
fn forward_step(x: &mut [Q], n: usize, symmetric: bool, scratch: &mut [Q], w: &mut Work) {
    let m = n.div_ceil(2);
    let k = n / 2;
    let (before, after1, after2) = extensions(x, m, 2);
    let mut q_prev = IDENTITY; // d_{j-1}^{¼} (symmetric)
    let mut j0 = 0;
    while j0 < m {
        let j1 = (j0 + BLOCK).min(m); // evens j0..j1 are updated here
        let len = j1 - j0 + 3; // E(j0-1 … j1+1), read before x[j0..j1] is overwritten
        load_evens(&mut w.ev, x, 2, m, j0 as isize - 1, len, before, (after1, after2));
        pair_logs(&w.ev, &mut w.pl, len - 1);
        controls(&w.ev, &w.pl, &mut w.sc, len - 2); // sc[i] = s_{j0+i}
        let jo = j1.min(k);
        let no = jo - j0;
        for i in 0..no {
            w.a.set(i, x[2 * (j0 + i) + 1]);
        }
        assert!(no + 2 < CAP);
        predictions(&w.ev, &w.sc, &mut w.b, &mut w.t, &mut w.na, &mut w.nb, no);
        for i in 0..no {
            let e = w.ev.get(i + 1);
            let d = positive_w(mul(w.a.get(i), conj(w.b.get(i))));
            w.d.set(i, d);
            if symmetric {
                w.q.set(i + 1, sqrt_positive(sqrt_positive(d)));
            } else {
                w.b.set(i, apply_sqrt(d, e));
            }
        }
        if symmetric {
            w.q.set(0, q_prev);
            for i in 0..no {
                w.b.set(i, mul(mul(w.q.get(i + 1), w.q.get(i)), w.ev.get(i + 1)));
            }
            q_prev = w.q.get(no);
        }
        for i in 0..no {
            x[j0 + i] = w.b.get(i);
            scratch[j0 + i] = w.d.get(i);
        }
        if jo < j1 {
            // the last even of an odd-length signal has no detail
            let e = w.ev.get(no + 1);
            x[jo] = if symmetric { mul(q_prev, e) } else { e };
        }
        j0 = j1;
    }
    x[m..n].copy_from_slice(&scratch[..k]);
}

/// Undo one step in place: `x[0..m]` holds the coarse signal; `d` the `k` details
/// (`k = m` or `m - 1`). Leaves the `m + k` samples in `x[0..m+k]`.
#[inline(always)]
fn inverse_step(x: &mut [Q], m: usize, d: &[Q], symmetric: bool, w: &mut Work) {
    let k = d.len();
    // 1. undo the update: e_j = f_j* c_j
    if symmetric {
        let mut q_prev = IDENTITY;
        for j in 0..m {
            let f = if j < k {
                let q = sqrt_positive(sqrt_positive(positive_w(d[j])));
                let f = mul(q, q_prev);
                q_prev = q;
                f
            } else {
                q_prev
            };
            x[j] = mul(conj(f), x[j]);
        }
    } else {
        for j0 in (0..k).step_by(BLOCK) {
            let n = (k - j0).min(BLOCK);
            for i in 0..n {
                w.a.set(i, positive_w(d[j0 + i]));
                w.b.set(i, x[j0 + i]);
            }
            for i in 0..n {
                w.b.set(i, apply_inv_sqrt(w.a.get(i), w.b.get(i)));
            }
            for i in 0..n {
                x[j0 + i] = w.b.get(i);
            }
        }
    }
    // 2. predict from the evens and merge, block by block from the end backwards
    //    (x[2j], x[2j+1] of a block are written after x[j0-1] … x[j1] have been read)
    let (before, after1, after2) = extensions(x, m, 1);
    let mut j1 = m;
    while j1 > 0 {
        // the first block (j0 = 0) takes the remainder: a block starting at j0 = 1
        // would overwrite x[2] before the next one reads it
        let j0 = if j1 < 2 * BLOCK { 0 } else { j1 - BLOCK };
        let len = j1 - j0 + 3;
        load_evens(&mut w.ev, x, 1, m, j0 as isize - 1, len, before, (after1, after2));
        pair_logs(&w.ev, &mut w.pl, len - 1);
        controls(&w.ev, &w.pl, &mut w.sc, len - 2);
        let no = j1.min(k).saturating_sub(j0);
        for i in 0..no {
            w.a.set(i, positive_w(d[j0 + i]));
        }
        assert!(no + 2 < CAP);
        predictions(&w.ev, &w.sc, &mut w.b, &mut w.t, &mut w.na, &mut w.nb, no);
        for i in 0..no {
            w.b.set(i, mul(w.a.get(i), w.b.get(i)));
        }
        for i in 0..j1 - j0 {
            x[2 * (j0 + i)] = w.ev.get(i + 1);
            if i < no {
                x[2 * (j0 + i) + 1] = w.b.get(i);
            }
        }
        j1 = j0;
    }
}

/// Hemisphere continuity in place: negate each sample whose dot product with the
/// previous (already fixed) one is negative.
fn make_continuous(x: &mut [Q]) {
    for i in 1..x.len() {
        if dot(x[i], x[i - 1]) < 0.0 {
            x[i] = neg(x[i]);
        }
    }
}

/// `out = input` made hemisphere-continuous (as [`make_continuous`] does in place).
#[inline(always)]
fn continuous_copy(input: &[Q], out: &mut [Q]) {
    let mut sign = 1.0;
    for i in 0..input.len() {
        if i > 0 && dot(input[i], input[i - 1]) < 0.0 {
            sign = -sign;
        }
        out[i] = scale(input[i], sign);
    }
}

/// Lengths `n_0 = N, n_1 … n_L` of the coarse signal after each step.
fn lengths(n: usize, levels: usize) -> Vec<usize> {
    let mut out = vec![n];
    for _ in 0..levels {
        out.push(out.last().unwrap().div_ceil(2));
    }
    out
}

#[inline(always)]
fn forward_signal_body(input: &[Q], out: &mut [Q], levels: usize, symmetric: bool, scratch: &mut [Q]) {
    continuous_copy(input, out);
    let mut w = Work::new();
    let mut n = out.len();
    for _ in 0..levels {
        forward_step(out, n, symmetric, scratch, &mut w);
        n = n.div_ceil(2);
    }
}

#[inline(always)]
fn inverse_signal_body(packed: &[Q], out: &mut [Q], lens: &[usize], symmetric: bool) {
    let levels = lens.len() - 1;
    let coarse = lens[levels];
    out[..coarse].copy_from_slice(&packed[..coarse]);
    let mut w = Work::new();
    for i in (0..levels).rev() {
        inverse_step(out, lens[i + 1], &packed[lens[i + 1]..lens[i]], symmetric, &mut w);
    }
    make_continuous(out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn forward_signal_avx2(input: &[Q], out: &mut [Q], levels: usize, symmetric: bool, scratch: &mut [Q]) {
    forward_signal_body(input, out, levels, symmetric, scratch)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn inverse_signal_avx2(packed: &[Q], out: &mut [Q], lens: &[usize], symmetric: bool) {
    inverse_signal_body(packed, out, lens, symmetric)
}

/// Whether to run the AVX2 build of the kernel (`MOCAPFLOW_NO_AVX2` set: never). The
/// two builds give identical results (no FMA contraction either way).
fn use_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        static CHOICE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *CHOICE.get_or_init(|| std::env::var_os("MOCAPFLOW_NO_AVX2").is_none() && is_x86_feature_detected!("avx2"))
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Forward transform of one signal into its packed decomposition.
fn forward_signal(input: &[Q], out: &mut [Q], levels: usize, symmetric: bool, scratch: &mut [Q]) {
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: the CPU has AVX2 (checked at run time).
        return unsafe { forward_signal_avx2(input, out, levels, symmetric, scratch) };
    }
    forward_signal_body(input, out, levels, symmetric, scratch)
}

/// Inverse transform of one packed decomposition (`lens`: coarse lengths per step).
fn inverse_signal(packed: &[Q], out: &mut [Q], lens: &[usize], symmetric: bool) {
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: the CPU has AVX2 (checked at run time).
        return unsafe { inverse_signal_avx2(packed, out, lens, symmetric) };
    }
    inverse_signal_body(packed, out, lens, symmetric)
}

// ---------------------------------------------------------------- batch driver
/// A zeroed buffer of `len` quaternions. Large buffers come straight from the system
/// (`calloc` maps fresh zero pages), and on Linux are marked for transparent huge
/// pages, so that first touching them costs one page fault per 2 MiB instead of one
/// per 4 KiB (which otherwise dominates the cost of long signals).
fn alloc_quats(len: usize) -> Vec<Q> {
    let v = vec![[0.0f64; 4]; len];
    advise_huge_pages(v.as_ptr() as usize, len * std::mem::size_of::<Q>());
    v
}

#[allow(unused_variables)]
fn advise_huge_pages(start: usize, bytes: usize) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let first = (start + HUGE - 1) & !(HUGE - 1);
        let end = (start + bytes) & !(HUGE - 1);
        if end > first {
            // SAFETY: advice only, on whole pages inside an allocation we own.
            unsafe {
                libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
            }
        }
    }
}

fn as_quats(s: &[f64]) -> &[Q] {
    // SAFETY: [f64; 4] has the alignment of f64 and no padding; len is a multiple of 4.
    unsafe { std::slice::from_raw_parts(s.as_ptr() as *const Q, s.len() / 4) }
}

/// Run `f(signal_in, signal_out, scratch)` over the batch: sequentially for
/// `threads == 1`, on rayon's global pool for `threads == 0`, else on a pool of
/// `threads` workers.
fn run_batch<F>(input: &[Q], out: &mut [Q], n: usize, scratch_len: usize, threads: usize, f: F) -> Result<(), String>
where
    F: Fn(&[Q], &mut [Q], &mut [Q]) + Sync + Send,
{
    if n == 0 {
        return Ok(());
    }
    let b = input.len() / n;
    if threads == 1 || b <= 1 {
        let mut scratch = alloc_quats(scratch_len);
        for (i, o) in input.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
            f(i, o, &mut scratch);
        }
        return Ok(());
    }
    let mut job = move || {
        input
            .par_chunks_exact(n)
            .zip(out.par_chunks_exact_mut(n))
            .for_each_init(|| alloc_quats(scratch_len), |scratch, (i, o)| f(i, o, scratch));
    };
    if threads == 0 {
        job();
    } else {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| e.to_string())?;
        pool.install(job);
    }
    Ok(())
}

fn check_shape(shape: &[usize], name: &str) -> PyResult<(usize, usize)> {
    if shape.len() != 3 || shape[2] != 4 {
        return Err(PyValueError::new_err(format!("{name} must have shape (B, N, 4), got {shape:?}")));
    }
    Ok((shape[0], shape[1]))
}

fn max_steps(mut n: usize) -> usize {
    let mut steps = 0;
    while n > 1 {
        n = n.div_ceil(2);
        steps += 1;
    }
    steps
}

/// Forward transform of a C-contiguous `(B, N, 4)` float64 array of unit quaternions
/// (checked by the caller), `levels` steps. Returns the packed decomposition
/// `(B, N, 4)`: `[coarse | details of the deepest step | … | finest details]`.
/// `threads`: 0 = all cores (rayon's pool), 1 = the calling thread only, n = n workers.
#[pyfunction]
#[pyo3(signature = (q, levels, symmetric = false, threads = 0))]
fn forward<'py>(
    py: Python<'py>,
    q: PyReadonlyArray3<'py, f64>,
    levels: usize,
    symmetric: bool,
    threads: usize,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let (b, n) = check_shape(q.shape(), "q")?;
    if levels > max_steps(n) {
        return Err(PyValueError::new_err(format!("levels must be at most {} for {n} samples", max_steps(n))));
    }
    let input = q.as_slice().map_err(|_| PyValueError::new_err("q must be C-contiguous"))?;
    let mut out = alloc_quats(b * n);
    py.detach(|| {
        run_batch(as_quats(input), &mut out, n, n / 2, threads, |i, o, s| forward_signal(i, o, levels, symmetric, s))
    })
    .map_err(PyValueError::new_err)?;
    into_array(py, out, b, n)
}

/// Hand the kernel's output to numpy (no copy) as a `(B, N, 4)` array.
fn into_array(py: Python<'_>, out: Vec<Q>, b: usize, n: usize) -> PyResult<Bound<'_, PyArray3<f64>>> {
    let mut out = std::mem::ManuallyDrop::new(out);
    let (ptr, len, cap) = (out.as_mut_ptr() as *mut f64, out.len(), out.capacity());
    // SAFETY: [f64; 4] is four f64 without padding, with the alignment of f64, and
    // the allocation is handed over whole (same allocator, 4x the length).
    let flat = unsafe { Vec::from_raw_parts(ptr, len * 4, cap * 4) };
    PyArray1::from_vec(py, flat).reshape([b, n, 4])
}

/// Inverse of [`forward`]: from a packed `(B, N, 4)` decomposition of `levels` steps
/// to the hemisphere-continuous signal `(B, N, 4)`. Details are taken with `w ≥ 0`.
#[pyfunction]
#[pyo3(signature = (packed, levels, symmetric = false, threads = 0))]
fn inverse<'py>(
    py: Python<'py>,
    packed: PyReadonlyArray3<'py, f64>,
    levels: usize,
    symmetric: bool,
    threads: usize,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let (b, n) = check_shape(packed.shape(), "packed")?;
    if levels > max_steps(n) {
        return Err(PyValueError::new_err(format!("levels must be at most {} for {n} samples", max_steps(n))));
    }
    let input = packed.as_slice().map_err(|_| PyValueError::new_err("packed must be C-contiguous"))?;
    let lens = lengths(n, levels);
    let mut out = alloc_quats(b * n);
    py.detach(|| run_batch(as_quats(input), &mut out, n, 0, threads, |i, o, _| inverse_signal(i, o, &lens, symmetric)))
        .map_err(PyValueError::new_err)?;
    into_array(py, out, b, n)
}

/// Number of workers in rayon's global pool (what `threads=0` uses).
#[pyfunction]
fn max_threads() -> usize {
    rayon::current_num_threads()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(forward, m)?)?;
    m.add_function(wrap_pyfunction!(inverse, m)?)?;
    m.add_function(wrap_pyfunction!(max_threads, m)?)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rand_unit(seed: &mut u64) -> Q {
        let mut next = || {
            *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((*seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
        };
        normalize([next(), next(), next(), next()])
    }

    fn angle_between(a: Q, b: Q) -> f64 {
        let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]];
        let s = [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]];
        4.0 * dot(d, d).sqrt().atan2(dot(s, s).sqrt()).min(dot(s, s).sqrt().atan2(dot(d, d).sqrt()))
    }

    #[test]
    fn series_match_libm() {
        for i in 0..=1000 {
            let t2 = EXP_SERIES_MAX * i as f64 / 1000.0;
            let t = t2.sqrt();
            assert!((horner(&COS, t2) - t.cos()).abs() < 1e-15);
            let sinc = if t > 0.0 { t.sin() / t } else { 1.0 };
            assert!((horner(&SINC, t2) - sinc).abs() < 1e-15);
            let u2 = LOG_SERIES_MAX * i as f64 / 1000.0;
            let u = u2.sqrt();
            let atan = if u > 0.0 { u.atan() / u } else { 1.0 };
            assert!((horner(&ATAN_OVER_T, u2) - atan).abs() < 1e-15);
        }
    }

    #[test]
    fn fast_predict_matches_plain() {
        let mut seed = 3u64;
        for _ in 0..10000 {
            let (a, b, c, d) = (rand_unit(&mut seed), rand_unit(&mut seed), rand_unit(&mut seed), rand_unit(&mut seed));
            let p = predict(a, b, c, d);
            let f = predict_fast(a, b, c, d);
            for i in 0..4 {
                assert!((p[i] - f[i]).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn round_trip_every_length() {
        let mut seed = 7u64;
        for symmetric in [false, true] {
            for n in (1..300usize).chain([511, 512, 513, 1000, 1023, 1025, 4097]) {
                let x: Vec<Q> = (0..n).map(|_| rand_unit(&mut seed)).collect();
                let mut cont = x.clone();
                make_continuous(&mut cont);
                for levels in [0, 1, max_steps(n)] {
                    if levels > max_steps(n) {
                        continue;
                    }
                    let mut packed = vec![IDENTITY; n];
                    let mut scratch = vec![IDENTITY; n / 2];
                    forward_signal(&x, &mut packed, levels, symmetric, &mut scratch);
                    let mut back = vec![IDENTITY; n];
                    inverse_signal(&packed, &mut back, &lengths(n, levels), symmetric);
                    for i in 0..n {
                        assert!(angle_between(back[i], cont[i]) < 1e-12, "n={n} levels={levels} i={i}");
                    }
                }
            }
        }
    }
}
