//! Hemisphere continuity and the unit-norm check, applied as samples stream past.

use crate::algebra::*;

/// Running hemisphere continuity, as `mocapflow.quaternion.make_continuous`: a sample
/// is negated where its dot product with the previous *input* sample is negative, and
/// the negations accumulate.
pub struct Continuity {
    prev: Option<Q>,
    sign: f64,
}

impl Continuity {
    pub fn new() -> Self {
        Continuity { prev: None, sign: 1.0 }
    }

    /// `dst[i] = ±src[i]`, continuing the samples passed before. Where no sample of
    /// `src` flips (the usual case), one vectorised loop.
    #[inline(always)]
    pub fn apply(&mut self, src: &[Q], dst: &mut [Q]) {
        let n = src.len();
        if n == 0 {
            return;
        }
        let dst = &mut dst[..n];
        let mut flips = matches!(self.prev, Some(p) if dot(src[0], p) < 0.0);
        for i in 1..n {
            flips |= dot(src[i], src[i - 1]) < 0.0;
        }
        if flips {
            for i in 0..n {
                let prev = if i == 0 { self.prev } else { Some(src[i - 1]) };
                if matches!(prev, Some(p) if dot(src[i], p) < 0.0) {
                    self.sign = -self.sign;
                }
                dst[i] = scale(src[i], self.sign);
            }
        } else {
            let sign = self.sign;
            for i in 0..n {
                dst[i] = scale(src[i], sign);
            }
        }
        self.prev = Some(src[n - 1]);
    }
}

/// Whether every quaternion's norm is within `tol` of 1 (and none is NaN).
#[inline(always)]
pub fn all_unit(src: &[Q], tol: f64) -> bool {
    let mut ok = true;
    for &q in src {
        ok &= !not_unit(q, tol);
    }
    ok
}
