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
//! `log` of a small relative rotation is `atan(t)/t` as a polynomial in `t²`.

use numpy::{PyArray3, PyArrayMethods, PyReadonlyArray3, PyUntypedArrayMethods};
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

/// `atan(t)/t = Σ (-1)^k t^{2k}/(2k+1)` for `t² < LOG_SERIES_MAX` (error < 1e-19).
const LOG_SERIES_MAX: f64 = 0.01;
const ATAN_OVER_T: [f64; 10] = [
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

/// `log(q) = θ n` for `q = [cos θ, sin θ n]` with `w ≥ 0` (so `θ ∈ [0, π/2]`).
/// `θ/|v| = atan(|v|/w)/|v| = atan(t)/t / w` with `t = |v|/w`.
#[inline(always)]
fn log_positive(q: Q) -> V {
    let s2 = q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    let w = q[0];
    let f = if s2 < LOG_SERIES_MAX * (w * w) {
        let inv_w = 1.0 / w;
        horner(&ATAN_OVER_T, s2 * inv_w * inv_w) * inv_w
    } else {
        let s = s2.sqrt();
        if s > 0.0 {
            s.atan2(w) / s
        } else {
            0.0
        }
    };
    [f * q[1], f * q[2], f * q[3]]
}

/// `cos x` and `sin x / x` as polynomials in `x²` (Taylor), for `x² ≤ EXP_SERIES_MAX`.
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

/// `exp(v) = [cos |v|, sin |v| v/|v|]`.
#[inline(always)]
fn exp3(v: V) -> Q {
    let t2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let (c, s) = if t2 <= EXP_SERIES_MAX {
        (horner(&COS, t2), horner(&SINC, t2))
    } else {
        let t = t2.sqrt();
        let (sn, cs) = t.sin_cos();
        (cs, sn / t)
    };
    [c, s * v[0], s * v[1], s * v[2]]
}

/// The log of the relative rotation between neighbours: `log(pos(a⁻¹ b))`.
#[inline(always)]
fn pair_log(a: Q, b: Q) -> V {
    log_positive(positive_w(mul_conj_left(a, b)))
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
const BLOCK: usize = 64;

/// `squad(e0, e1, s0, s1, ½) = slerp(slerp(e0, e1, ½), slerp(s0, s1, ½), ½)`.
/// The two inner normalisations are independent, and the outer normalised sum only
/// needs their ratio: `a/|a| ± b/|b| ∝ a|b| ± b|a|`.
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

/// Pair logs `pl[i] = P(i0 + i)` and control points `sc[i] = s_{i0+1+i}` of the
/// extended evens `ev[0..len]` (`ev[i] = E(i0 + i)`).
#[inline(always)]
fn logs_and_controls(ev: &[Q], pl: &mut [V], sc: &mut [Q], len: usize) {
    for i in 0..len - 1 {
        pl[i] = pair_log(ev[i], ev[i + 1]);
    }
    for i in 0..len - 2 {
        sc[i] = control(ev[i + 1], pl[i], pl[i + 1]);
    }
}

/// One forward step on `x[0..n]` (hemisphere-continuous), `n ≥ 2`: leaves the coarse
/// signal in `x[0..m]` and the details in `x[m..n]`. `scratch` holds `⌊n/2⌋` quaternions.
fn forward_step(x: &mut [Q], n: usize, symmetric: bool, scratch: &mut [Q]) {
    let m = n.div_ceil(2);
    let k = n / 2;
    let (before, after1, after2) = extensions(x, m, 2);
    let mut ev = [IDENTITY; 2 * BLOCK + 3];
    let mut pl = [[0.0; 3]; 2 * BLOCK + 2];
    let mut sc = [IDENTITY; 2 * BLOCK + 1];
    let mut q_prev = IDENTITY; // d_{j-1}^{¼} (symmetric)
    let mut j0 = 0;
    while j0 < m {
        let j1 = (j0 + BLOCK).min(m); // evens j0..j1 are updated here
        // ev[i] = E(j0 - 1 + i) for i in 0..j1-j0+3 (read before x[j0..j1] is overwritten)
        let len = j1 - j0 + 3;
        for (i, slot) in ev[..len].iter_mut().enumerate() {
            let j = j0 + i; // E index + 1
            *slot = if j == 0 {
                before
            } else if j <= m {
                x[2 * (j - 1)]
            } else if j == m + 1 {
                after1
            } else {
                after2
            };
        }
        logs_and_controls(&ev, &mut pl, &mut sc, len); // sc[i] = s_{j0+i}
        let jo = j1.min(k);
        for j in j0..jo {
            let i = j - j0;
            let e = ev[i + 1];
            let p = predict_fast(e, ev[i + 2], sc[i], sc[i + 1]);
            let d = positive_w(mul(x[2 * j + 1], conj(p)));
            scratch[j] = d;
            x[j] = if symmetric {
                let q = sqrt_positive(sqrt_positive(d));
                let f = if j == 0 { q } else { mul(q, q_prev) };
                q_prev = q;
                mul(f, e)
            } else {
                apply_sqrt(d, e)
            };
        }
        if jo < j1 {
            // the last even of an odd-length signal has no detail
            let e = ev[jo - j0 + 1];
            x[jo] = if symmetric { mul(q_prev, e) } else { e };
        }
        j0 = j1;
    }
    x[m..n].copy_from_slice(&scratch[..k]);
}

/// Undo one step in place: `x[0..m]` holds the coarse signal; `d` the `k` details
/// (`k = m` or `m - 1`). Leaves the `m + k` samples in `x[0..m+k]`.
fn inverse_step(x: &mut [Q], m: usize, d: &[Q], symmetric: bool) {
    let k = d.len();
    // 1. undo the update: e_j = f_j* c_j
    if symmetric {
        let mut q_prev = IDENTITY;
        for j in 0..m {
            let f = if j < k {
                let q = sqrt_positive(sqrt_positive(positive_w(d[j])));
                let f = if j == 0 { q } else { mul(q, q_prev) };
                q_prev = q;
                f
            } else {
                q_prev
            };
            x[j] = mul(conj(f), x[j]);
        }
    } else {
        for j in 0..k {
            x[j] = apply_inv_sqrt(positive_w(d[j]), x[j]);
        }
    }
    // 2. predict from the evens and merge, block by block from the end backwards
    //    (x[2j], x[2j+1] of a block are written after x[j0-1] … x[j1] have been read)
    let (before, after1, after2) = extensions(x, m, 1);
    let mut ev = [IDENTITY; 2 * BLOCK + 3];
    let mut pl = [[0.0; 3]; 2 * BLOCK + 2];
    let mut sc = [IDENTITY; 2 * BLOCK + 1];
    let mut j1 = m;
    while j1 > 0 {
        // the first block (j0 = 0) takes the remainder: a block starting at j0 = 1
        // would overwrite x[2] before the next one reads it
        let j0 = if j1 < 2 * BLOCK { 0 } else { j1 - BLOCK };
        let len = j1 - j0 + 3;
        for (i, slot) in ev[..len].iter_mut().enumerate() {
            let j = j0 + i; // E index + 1
            *slot = if j == 0 {
                before
            } else if j <= m {
                x[j - 1]
            } else if j == m + 1 {
                after1
            } else {
                after2
            };
        }
        logs_and_controls(&ev, &mut pl, &mut sc, len);
        for j in (j0..j1).rev() {
            let i = j - j0;
            let e = ev[i + 1];
            if j < k {
                let p = predict_fast(e, ev[i + 2], sc[i], sc[i + 1]);
                x[2 * j + 1] = mul(positive_w(d[j]), p);
            }
            x[2 * j] = e;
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

/// Lengths `n_0 = N, n_1 … n_L` of the coarse signal after each step.
fn lengths(n: usize, levels: usize) -> Vec<usize> {
    let mut out = vec![n];
    for _ in 0..levels {
        out.push(out.last().unwrap().div_ceil(2));
    }
    out
}

fn forward_signal(input: &[Q], out: &mut [Q], levels: usize, symmetric: bool, scratch: &mut [Q]) {
    out.copy_from_slice(input);
    make_continuous(out);
    let mut n = out.len();
    for _ in 0..levels {
        forward_step(out, n, symmetric, scratch);
        n = n.div_ceil(2);
    }
}

fn inverse_signal(packed: &[Q], out: &mut [Q], lens: &[usize], symmetric: bool) {
    let levels = lens.len() - 1;
    let coarse = lens[levels];
    out[..coarse].copy_from_slice(&packed[..coarse]);
    for i in (0..levels).rev() {
        inverse_step(out, lens[i + 1], &packed[lens[i + 1]..lens[i]], symmetric);
    }
    make_continuous(out);
}

// ---------------------------------------------------------------- batch driver
fn as_quats(s: &[f64]) -> &[Q] {
    // SAFETY: [f64; 4] has the alignment of f64 and no padding; len is a multiple of 4.
    unsafe { std::slice::from_raw_parts(s.as_ptr() as *const Q, s.len() / 4) }
}

fn as_quats_mut(s: &mut [f64]) -> &mut [Q] {
    // SAFETY: as above.
    unsafe { std::slice::from_raw_parts_mut(s.as_mut_ptr() as *mut Q, s.len() / 4) }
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
        let mut scratch = vec![IDENTITY; scratch_len];
        for (i, o) in input.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
            f(i, o, &mut scratch);
        }
        return Ok(());
    }
    let mut job = move || {
        input
            .par_chunks_exact(n)
            .zip(out.par_chunks_exact_mut(n))
            .for_each_init(|| vec![IDENTITY; scratch_len], |scratch, (i, o)| f(i, o, scratch));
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
    // SAFETY: every element is written below before the array is returned.
    let out = unsafe { PyArray3::<f64>::new(py, [b, n, 4], false) };
    {
        let mut rw = out.readwrite();
        let out_s = rw.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;
        let res = py.detach(|| {
            run_batch(as_quats(input), as_quats_mut(out_s), n, n / 2, threads, |i, o, s| {
                forward_signal(i, o, levels, symmetric, s)
            })
        });
        res.map_err(PyValueError::new_err)?;
    }
    Ok(out)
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
    // SAFETY: every element is written below before the array is returned.
    let out = unsafe { PyArray3::<f64>::new(py, [b, n, 4], false) };
    {
        let mut rw = out.readwrite();
        let out_s = rw.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;
        let res = py.detach(|| {
            run_batch(as_quats(input), as_quats_mut(out_s), n, 0, threads, |i, o, _| {
                inverse_signal(i, o, &lens, symmetric)
            })
        });
        res.map_err(PyValueError::new_err)?;
    }
    Ok(out)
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
            for n in 1..300usize {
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
