//! Quaternion algebra at `t = ½` and the two series the kernel needs.
//!
//! Unit quaternions `[w, x, y, z]`, scalar first, as in `mocapflow.quaternion`. Every
//! function here is `#[inline(always)]`: they are the bodies of the block loops of
//! [`crate::block`], which the compiler vectorises across samples.
//!
//! `exp` of a control point's tangent `v` (`|v| ≤ π/4` by construction) is
//! `[cos|v|, sinc|v| v]`, both even functions evaluated as Taylor polynomials in `|v|²`
//! (no square root, no libm). `log` of a relative rotation `r` (`w ≥ 0`) is
//! `atan2(|v|, w)/|v| · v`: for small rotations `atan(t)/t` as a polynomial in `t²`
//! (`t = |v|/w`), beyond that a range-reduced rational approximation (Cephes' `atan`),
//! both without branches so that they vectorise too.

pub type Q = [f64; 4];
pub type V = [f64; 3];

pub const IDENTITY: Q = [1.0, 0.0, 0.0, 0.0];

#[inline(always)]
pub fn mul(a: Q, b: Q) -> Q {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

#[inline(always)]
pub fn conj(q: Q) -> Q {
    [q[0], -q[1], -q[2], -q[3]]
}

#[inline(always)]
pub fn dot(a: Q, b: Q) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

#[inline(always)]
pub fn neg(q: Q) -> Q {
    [-q[0], -q[1], -q[2], -q[3]]
}

#[inline(always)]
pub fn positive_w(q: Q) -> Q {
    if q[0] < 0.0 {
        neg(q)
    } else {
        q
    }
}

#[inline(always)]
pub fn scale(q: Q, s: f64) -> Q {
    [q[0] * s, q[1] * s, q[2] * s, q[3] * s]
}

#[inline(always)]
pub fn normalize(q: Q) -> Q {
    scale(q, 1.0 / dot(q, q).sqrt())
}

/// Whether `|q|` is off 1 by more than `tol` (or NaN): the test of
/// `mocapflow.quaternion.check_unit`.
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN fails `<=`, and must count as not unit
pub fn not_unit(q: Q, tol: f64) -> bool {
    !((dot(q, q).sqrt() - 1.0).abs() <= tol)
}

/// `a + b`, or `a - b` where `a·b < 0`: the unnormalised `slerp(a, b, ½)`.
#[inline(always)]
pub fn signed_sum(a: Q, b: Q) -> Q {
    if dot(a, b) < 0.0 {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]]
    } else {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
    }
}

/// `d^{½} = (1 + d)/|1 + d|` for `w ≥ 0`.
#[inline(always)]
pub fn sqrt_positive(d: Q) -> Q {
    normalize([d[0] + 1.0, d[1], d[2], d[3]])
}

/// `d^{¼}` for `w ≥ 0`.
#[inline(always)]
pub fn quarter_positive(d: Q) -> Q {
    sqrt_positive(sqrt_positive(d))
}

/// `d^{½} e = (1 + d) e / |1 + d|` for `w ≥ 0`.
#[inline(always)]
pub fn apply_sqrt(d: Q, e: Q) -> Q {
    let h = [d[0] + 1.0, d[1], d[2], d[3]];
    scale(mul(h, e), 1.0 / dot(h, h).sqrt())
}

/// `d^{-½} e = (1 + d)* e / |1 + d|` for `w ≥ 0`.
#[inline(always)]
pub fn apply_inv_sqrt(d: Q, e: Q) -> Q {
    let h = [d[0] + 1.0, d[1], d[2], d[3]];
    scale(mul(conj(h), e), 1.0 / dot(h, h).sqrt())
}

/// `edge inner⁻¹ edge`, made `w ≥ 0`: the geodesic extension beyond an end.
#[inline(always)]
pub fn geodesic_extrapolate(edge: Q, inner: Q) -> Q {
    positive_w(mul(mul(edge, conj(inner)), edge))
}

/// The extended evens after the last one, `(e_m, e_{m+1})`, from `e_{m-2}, e_{m-1}`
/// (`e_{-1}` before the first is `geodesic_extrapolate(e_0, e_1)`).
#[inline(always)]
pub fn extensions_after(prev: Q, last: Q) -> (Q, Q) {
    let after1 = geodesic_extrapolate(last, prev);
    (after1, geodesic_extrapolate(after1, last))
}

#[inline(always)]
pub fn horner<const K: usize>(c: &[f64; K], x: f64) -> f64 {
    let mut acc = c[K - 1];
    let mut i = K - 1;
    while i > 0 {
        i -= 1;
        acc = acc * x + c[i];
    }
    acc
}

/// `atan(t)/t = Σ (-1)^k t^{2k}/(2k+1)` for `t² < LOG_SERIES_MAX` (truncation error
/// below `0.0625^14/29 ≈ 5e-19`).
pub const LOG_SERIES_MAX: f64 = 0.0625;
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

/// Cephes' `atan` (S. Moshier, `atan.c`): `atan(x) = x + x z P(z)/Q(z)`, `z = x²`, on
/// `|x| ≤ 0.66` after range reduction; peak relative error 2.6e-18 (before rounding).
#[allow(clippy::excessive_precision)] // the published digits
const ATAN_P: [f64; 5] = [
    -6.485021904942025371773e1,
    -1.228866684490136173410e2,
    -7.500855792314704667340e1,
    -1.615753718733365076637e1,
    -8.750608600031904122785e-1,
];
#[allow(clippy::excessive_precision)]
const ATAN_Q: [f64; 6] = [
    1.945506571482613964425e2,
    4.853903996359136964868e2,
    4.328810604912902668951e2,
    1.650270098316988542046e2,
    2.485846490142306297962e1,
    1.0,
];
#[allow(clippy::excessive_precision)]
const T3P8: f64 = 2.414_213_562_373_095_048_80; // tan(3π/8)
#[allow(clippy::excessive_precision)]
const MOREBITS: f64 = 6.123_233_995_736_765_886_130e-17; // π/2 - (double)π/2

/// `atan(t)/t / w = atan2(s, w)/s` by the small-angle series, for `t² = s2/w² < LOG_SERIES_MAX`
/// (`s = |v|`, `w > 0`; `1/w` where `s = 0`, which the caller multiplies by `v = 0`).
#[inline(always)]
pub fn atan_ratio_small(s2: f64, w: f64) -> f64 {
    let inv_w = 1.0 / w;
    horner(&ATAN_OVER_T, s2 * inv_w * inv_w) * inv_w
}

/// Whether [`atan_ratio_small`] does not apply (also for `w = 0` and NaN).
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN and w = 0 fail `<`: the wide form takes them
pub fn needs_wide(s2: f64, w: f64) -> bool {
    !(s2 < LOG_SERIES_MAX * (w * w))
}

/// `atan2(s, w)/s` for any `s > 0`, `w ≥ 0` (`s2 = s²`), by Cephes' reduction:
/// `t = s/w > tan(3π/8)`: `π/2 - atan(w/s)`; `t > 0.66`: `π/4 + atan((s - w)/(s + w))`;
/// else `atan(s/w)`. No libm and no branches beyond selects, so a block's loop vectorises.
#[inline(always)]
pub fn atan_ratio_wide(s2: f64, w: f64) -> f64 {
    let s = s2.sqrt();
    let (x, y, extra) = if s > T3P8 * w {
        (-w / s, std::f64::consts::FRAC_PI_2, MOREBITS)
    } else if s > 0.66 * w {
        ((s - w) / (s + w), std::f64::consts::FRAC_PI_4, 0.5 * MOREBITS)
    } else {
        (s / w, 0.0, 0.0)
    };
    let z = x * x;
    (y + ((x + x * (z * horner(&ATAN_P, z) / horner(&ATAN_Q, z))) + extra)) / s
}

/// `cos x` and `sin x / x` as polynomials in `x²` (Taylor), for `x² ≤ EXP_SERIES_MAX`.
pub const EXP_SERIES_MAX: f64 = 0.62; // (π/4)² = 0.617: the tangents of control points stay below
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
pub fn exp3(v: V) -> Q {
    let (c, s) = cos_sinc(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    [c, s * v[0], s * v[1], s * v[2]]
}

/// `(cos x, sin x / x)` from `x² ≤ EXP_SERIES_MAX`.
#[inline(always)]
pub fn cos_sinc(x2: f64) -> (f64, f64) {
    (horner(&COS, x2), horner(&SINC, x2))
}

/// Control point `s = cur exp(-(log(cur⁻¹ nxt) + log(cur⁻¹ prev))/4)` from the pair
/// logs `next = log(pos(cur⁻¹ nxt))` and `prev = log(pos(prev⁻¹ cur)) = -log(pos(cur⁻¹ prev))`.
#[inline(always)]
pub fn control(cur: Q, prev: V, next: V) -> Q {
    mul(cur, exp3([-0.25 * (next[0] - prev[0]), -0.25 * (next[1] - prev[1]), -0.25 * (next[2] - prev[2])]))
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn atan_ratio_matches_atan2() {
        // rotations of every size, w from 1 down to exactly 0
        for i in 0..=20000 {
            let half = std::f64::consts::FRAC_PI_2 * i as f64 / 20000.0;
            let (s, w) = (half.sin(), half.cos().max(0.0));
            if s == 0.0 {
                assert_eq!(atan_ratio_small(0.0, w), 1.0 / w);
                continue;
            }
            let want = s.atan2(w) / s;
            let got = if needs_wide(s * s, w) { atan_ratio_wide(s * s, w) } else { atan_ratio_small(s * s, w) };
            assert!((got - want).abs() <= 5e-16 * want, "half angle {half}: {got} vs {want}");
        }
        assert!(needs_wide(1.0, 0.0) && needs_wide(f64::NAN, 1.0));
        assert_eq!(atan_ratio_wide(1.0, 0.0), std::f64::consts::FRAC_PI_2);
    }
}
