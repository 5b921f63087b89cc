//! Interpolation between the samples of a quaternion signal: `slerp` and `squad` at any
//! fraction `t`, and the squad control points of a signal.
//!
//! The conventions of `mocapflow.quaternion` (`slerp`, `squad`, `control_points`), which
//! stay the readable reference: `slerp(a, b, t) = a (a* b)^t` on the shorter arc,
//! `squad(q0, q1, s0, s1, t) = slerp(slerp(q0, q1, t), slerp(s0, s1, t), 2t(1-t))`,
//! control points `s_i = q_i exp(-(log(q_i⁻¹ q_{i+1}) + log(q_i⁻¹ q_{i-1}))/4)` with the
//! signal extended geodesically beyond each end. At a general `t` the power needs a sine
//! and a cosine (libm); the control points reuse the lifting's vectorised block loops.

use crate::algebra::*;
use crate::block::{Work, BLOCK};

/// `slerp(a, b, t)` on the shorter arc.
#[inline(always)]
pub fn slerp(a: Q, b: Q, t: f64) -> Q {
    let b = if dot(a, b) < 0.0 { neg(b) } else { b };
    let r = positive_w(mul(conj(a), b));
    let s = (r[1] * r[1] + r[2] * r[2] + r[3] * r[3]).sqrt();
    let (sin, cos) = (t * s.atan2(r[0])).sin_cos();
    let f = if s > 0.0 { sin / s } else { 0.0 };
    mul(a, [cos, f * r[1], f * r[2], f * r[3]])
}

/// `squad(q0, q1, s0, s1, t)`.
#[inline(always)]
pub fn squad(q0: Q, q1: Q, s0: Q, s1: Q, t: f64) -> Q {
    slerp(slerp(q0, q1, t), slerp(s0, s1, t), 2.0 * t * (1.0 - t))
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
