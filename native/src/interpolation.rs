//! Interpolation between the samples of a quaternion signal: `slerp` and `squad` at any
//! fraction `t`, and the squad control points of a signal.
//!
//! The conventions of `mocapflow.quaternion` (`slerp`, `squad`, `control_points`), which
//! stay the readable reference: `slerp(a, b, t) = a (a* b)^t` on the shorter arc,
//! `squad(q0, q1, s0, s1, t) = slerp(slerp(q0, q1, t), slerp(s0, s1, t), 2t(1-t))`,
//! control points `s_i = q_i exp(-(log(q_i⁻¹ q_{i+1}) + log(q_i⁻¹ q_{i-1}))/4)` with the
//! signal extended geodesically beyond each end.
//!
//! `(a* b)^t = [cos tθ, sin tθ n]` with `θ = atan2(|v|, w)`. Between neighbouring
//! samples `θ` is small: `θ/|v|` comes from the `atan` series and `cos tθ`,
//! `sin tθ / tθ` from the `exp` series, in `θ²` and `(tθ)²`, without square roots or
//! libm, in loops over blocks that vectorise; pairs beyond the series' range are
//! redone with libm. The control points reuse the lifting's block loops.

use crate::algebra::*;
use crate::block::{Soa, Work, BLOCK};

/// `slerp(a, b, t)` on the shorter arc, with libm (any angle, any `t`).
#[inline(always)]
fn slerp_libm(a: Q, b: Q, t: f64) -> Q {
    let r = relative(a, b);
    let s = (r[1] * r[1] + r[2] * r[2] + r[3] * r[3]).sqrt();
    let (sin, cos) = (t * s.atan2(r[0])).sin_cos();
    let f = if s > 0.0 { sin / s } else { 0.0 };
    mul(a, [cos, f * r[1], f * r[2], f * r[3]])
}

/// `pos(a* b')` with `b' = ±b` on `a`'s side.
#[inline(always)]
fn relative(a: Q, b: Q) -> Q {
    let b = if dot(a, b) < 0.0 { neg(b) } else { b };
    positive_w(mul(conj(a), b))
}

/// Whether the series do not apply to a relative rotation `r` (`s2 = |v|²`, `w`) at
/// `phi2 = (tθ)²` (also for NaN).
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN fails `<=`: libm takes it
fn beyond_series(s2: f64, w: f64, phi2: f64) -> bool {
    needs_wide(s2, w) | !(phi2 <= EXP_SERIES_MAX)
}

/// `out[i] = slerp(a[i], b[i], t[i])` for `i < n`.
#[inline(always)]
fn slerp_block(a: &Soa, b: &Soa, t: &[f64], out: &mut Soa, n: usize) {
    let mut wide = false;
    for i in 0..n {
        let (x, r) = (a.get(i), relative(a.get(i), b.get(i)));
        let s2 = r[1] * r[1] + r[2] * r[2] + r[3] * r[3];
        let ratio = atan_ratio_small(s2, r[0]); // θ / |v|
        let phi2 = t[i] * t[i] * (s2 * ratio * ratio); // (tθ)²
        wide |= beyond_series(s2, r[0], phi2);
        let (c, sinc) = cos_sinc(phi2);
        let f = t[i] * ratio * sinc; // sin(tθ) / |v|
        out.set(i, mul(x, [c, f * r[1], f * r[2], f * r[3]]));
    }
    if wide {
        for i in 0..n {
            let r = relative(a.get(i), b.get(i));
            let s2 = r[1] * r[1] + r[2] * r[2] + r[3] * r[3];
            let phi2 = t[i] * t[i] * (s2 * atan_ratio_small(s2, r[0]).powi(2));
            if beyond_series(s2, r[0], phi2) {
                out.set(i, slerp_libm(a.get(i), b.get(i), t[i]));
            }
        }
    }
}

/// Buffers of one block of queries.
pub struct Queries {
    q0: Soa,
    q1: Soa,
    s0: Soa,
    s1: Soa,
    keys: Soa,
    ctrl: Soa,
    out: Soa,
    t: [f64; BLOCK],
    t2: [f64; BLOCK],
}

impl Queries {
    pub fn new() -> Box<Self> {
        Box::new(Queries {
            q0: Soa::new(),
            q1: Soa::new(),
            s0: Soa::new(),
            s1: Soa::new(),
            keys: Soa::new(),
            ctrl: Soa::new(),
            out: Soa::new(),
            t: [0.0; BLOCK],
            t2: [0.0; BLOCK],
        })
    }
}

/// `out[m] = slerp(v[i], v[i+1], t[m])`, or with `controls` the squad, for `i = index[m]`
/// (each in `0 ..= N-2`); whether every quaternion used is unit (to `tol`).
#[inline(always)]
pub fn interpolate(
    v: &[Q],
    controls: Option<&[Q]>,
    index: &[usize],
    t: &[f64],
    out: &mut [Q],
    tol: f64,
    w: &mut Queries,
) -> bool {
    let mut unit = true;
    for ((index, t), out) in index.chunks(BLOCK).zip(t.chunks(BLOCK)).zip(out.chunks_mut(BLOCK)) {
        let n = index.len();
        for (k, &i) in index.iter().enumerate() {
            w.q0.set(k, v[i]);
            w.q1.set(k, v[i + 1]);
            unit &= !not_unit(v[i], tol) & !not_unit(v[i + 1], tol);
        }
        w.t[..n].copy_from_slice(t);
        match controls {
            None => slerp_block(&w.q0, &w.q1, &w.t, &mut w.out, n),
            Some(c) => {
                for (k, &i) in index.iter().enumerate() {
                    w.s0.set(k, c[i]);
                    w.s1.set(k, c[i + 1]);
                    unit &= !not_unit(c[i], tol) & !not_unit(c[i + 1], tol);
                }
                slerp_block(&w.q0, &w.q1, &w.t, &mut w.keys, n);
                slerp_block(&w.s0, &w.s1, &w.t, &mut w.ctrl, n);
                for k in 0..n {
                    w.t2[k] = 2.0 * w.t[k] * (1.0 - w.t[k]);
                }
                slerp_block(&w.keys, &w.ctrl, &w.t2, &mut w.out, n);
            }
        }
        for (k, o) in out.iter_mut().enumerate() {
            *o = w.out.get(k);
        }
    }
    unit
}

/// Control points of the signal `x` (`N ≥ 1`) into `out`.
#[inline(always)]
pub fn control_points(x: &[Q], out: &mut [Q], w: &mut Work) {
    let n = x.len();
    if n < 2 {
        out.copy_from_slice(x);
        return;
    }
    let first = geodesic_extrapolate(x[0], x[1]);
    let last = geodesic_extrapolate(x[n - 1], x[n - 2]);
    let mut j0 = 0;
    while j0 < n {
        let j1 = (j0 + BLOCK).min(n);
        let len = j1 - j0 + 2; // E(j0-1 … j1)
        for i in 0..len {
            let j = j0 + i; // E(j - 1)
            w.ev.set(
                i,
                if j == 0 {
                    first
                } else if j - 1 < n {
                    x[j - 1]
                } else {
                    last
                },
            );
        }
        w.control_block(len);
        for (i, o) in out[j0..j1].iter_mut().enumerate() {
            *o = w.sc.get(i);
        }
        j0 = j1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::rand_unit;

    #[test]
    fn series_slerp_matches_libm() {
        let mut seed = 5u64;
        let mut w = Queries::new();
        for spread in [1e-9, 1e-3, 0.05, 0.2, 0.5, 3.0] {
            let n = BLOCK;
            for k in 0..n {
                let a = rand_unit(&mut seed);
                let d = rand_unit(&mut seed);
                let b = normalize(mul(a, [1.0, spread * d[1], spread * d[2], spread * d[3]]));
                w.q0.set(k, a);
                w.q1.set(k, if k % 3 == 0 { neg(b) } else { b });
                w.t[k] = [0.0, 1.0, 0.5, 0.37, -0.2, 1.3][k % 6];
            }
            slerp_block(&w.q0, &w.q1, &w.t, &mut w.out, n);
            for k in 0..n {
                let want = slerp_libm(w.q0.get(k), w.q1.get(k), w.t[k]);
                let got = w.out.get(k);
                for c in 0..4 {
                    assert!((got[c] - want[c]).abs() < 1e-14, "spread {spread} k {k}: {got:?} vs {want:?}");
                }
            }
        }
    }
}
