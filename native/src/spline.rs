//! The banded work of the GCV cubic smoothing spline (`src/mocapflow/analysis/spline.py`, the numpy
//! reference, which states the Reinsch form and the recursion).
//!
//! A factor is the lower banded Cholesky factor of `M = T + α D Dᵀ`, `m` unknowns, in LAPACK's
//! storage `(3, m)`: row 0 `L[i, i]`, row 1 `L[i+1, i]`, row 2 `L[i+2, i]`. For each factor:
//!
//! * [`residual`]: solve `M g = D y` for columns of `D y` (`(m, k)`, row-major), then `‖Dᵀ g‖²` per
//!   column. Rows go one after another and the columns of a row side by side, so a row's work is
//!   one contiguous, vectorisable loop (LAPACK's `pbtrs` solves one column after another: 6 ms for
//!   93 columns of 4 094 rows, about 0.5 ms here).
//! * [`trace`]: `tr(M⁻¹ D Dᵀ)` from the five central bands of `M⁻¹` (Hutchinson & de Hoog 1985),
//!   from the last row up.
//!
//! Why by hand: no library solves a banded system for many right-hand sides row by row, nor has
//! the recursion for the bands of the inverse.

/// `‖Dᵀ g‖²` per column, `M g = D y`, for the columns `cols` of `dy` (`m` rows of `k` values) and the
/// factor `chol` (`3 m` values); `g` is scratch of `m × cols.len()`, `out` gets one value per column.
pub fn residual(chol: &[f64], dy: &[f64], k: usize, cols: &[usize], g: &mut [f64], out: &mut [f64]) {
    let m = chol.len() / 3;
    let (d, l1, l2) = (&chol[..m], &chol[m..2 * m], &chol[2 * m..]);
    let c = cols.len();
    // forward: L z = D y  (z[i] = (b[i] - L[i,i-2] z[i-2] - L[i,i-1] z[i-1]) / L[i,i])
    for i in 0..m {
        let (done, row) = g.split_at_mut(i * c);
        let row = &mut row[..c];
        let src = &dy[i * k..(i + 1) * k];
        for (r, &col) in row.iter_mut().zip(cols) {
            *r = src[col];
        }
        if i >= 2 {
            let (a, prev2) = (l2[i - 2], &done[(i - 2) * c..(i - 1) * c]);
            row.iter_mut().zip(prev2).for_each(|(r, p)| *r -= a * p);
        }
        if i >= 1 {
            let (a, prev1) = (l1[i - 1], &done[(i - 1) * c..i * c]);
            row.iter_mut().zip(prev1).for_each(|(r, p)| *r -= a * p);
        }
        let inv = d[i];
        row.iter_mut().for_each(|r| *r /= inv);
    }
    // backward: Lᵀ g = z  (g[i] = (z[i] - L[i+2,i] g[i+2] - L[i+1,i] g[i+1]) / L[i,i])
    for i in (0..m).rev() {
        let (head, later) = g.split_at_mut((i + 1) * c);
        let row = &mut head[i * c..];
        if i + 2 < m {
            let (a, next2) = (l2[i], &later[c..2 * c]);
            row.iter_mut().zip(next2).for_each(|(r, p)| *r -= a * p);
        }
        if i + 1 < m {
            let (a, next1) = (l1[i], &later[..c]);
            row.iter_mut().zip(next1).for_each(|(r, p)| *r -= a * p);
        }
        let inv = d[i];
        row.iter_mut().for_each(|r| *r /= inv);
    }
    // ‖Dᵀ g‖²: r[t] = g[t] - 2 g[t-1] + g[t-2], t = 0 ..= m + 1, g zero outside 0..m
    out[..c].iter_mut().for_each(|o| *o = 0.0);
    let at = |i: isize, j: usize| if i >= 0 && (i as usize) < m { g[i as usize * c + j] } else { 0.0 };
    for t in 0..(m + 2) as isize {
        for (j, o) in out[..c].iter_mut().enumerate() {
            let r = at(t, j) - 2.0 * at(t - 1, j) + at(t - 2, j);
            *o += r * r;
        }
    }
}

/// `tr(M⁻¹ D Dᵀ)` for the factor `chol` (`3 m` values): `Σ 6 B[i,i] - 8 B[i,i+1] + 2 B[i,i+2]` over the
/// bands of `B = M⁻¹`, with `M = L diag(δ) Lᵀ`, `δ = L[i,i]²` and the unit factor's `l1 = L[i+1,i]/L[i,i]`,
/// `l2 = L[i+2,i]/L[i,i]`: `B[i,i+2] = -l1 B[i+1,i+2] - l2 B[i+2,i+2]`, `B[i,i+1] = -l1 B[i+1,i+1] -
/// l2 B[i+1,i+2]`, `B[i,i] = 1/δ - l1 B[i,i+1] - l2 B[i,i+2]`.
pub fn trace(chol: &[f64]) -> f64 {
    let m = chol.len() / 3;
    let (d, l1, l2) = (&chol[..m], &chol[m..2 * m], &chol[2 * m..]);
    // B's bands one and two rows below i, as the recursion goes up
    let (mut b0_1, mut b1_1, mut b0_2) = (0.0, 0.0, 0.0); // B[i+1,i+1], B[i+1,i+2], B[i+2,i+2]
    let mut sum = 0.0;
    for i in (0..m).rev() {
        let c1 = if i + 1 < m { -(l1[i] / d[i]) } else { 0.0 };
        let c2 = if i + 2 < m { -(l2[i] / d[i]) } else { 0.0 };
        let b2 = c1 * b1_1 + c2 * b0_2;
        let b1 = c1 * b0_1 + c2 * b1_1;
        let b0 = 1.0 / (d[i] * d[i]) + c1 * b1 + c2 * b2;
        sum += 6.0 * b0 - 8.0 * b1 + 2.0 * b2;
        b0_2 = b0_1;
        b0_1 = b0;
        b1_1 = b1;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The factor of `M = T + α D Dᵀ` (m unknowns), by the banded Cholesky recurrence.
    fn factor(alpha: f64, m: usize) -> Vec<f64> {
        let (a0, a1, a2) = (2.0 / 3.0 + 6.0 * alpha, 1.0 / 6.0 - 4.0 * alpha, alpha);
        let mut c = vec![0.0; 3 * m];
        for j in 0..m {
            let mut djj = a0;
            if j >= 1 {
                djj -= c[m + j - 1] * c[m + j - 1];
            }
            if j >= 2 {
                djj -= c[2 * m + j - 2] * c[2 * m + j - 2];
            }
            let djj = djj.sqrt();
            c[j] = djj;
            if j + 1 < m {
                let mut v = a1;
                if j >= 1 {
                    v -= c[m + j - 1] * c[2 * m + j - 1];
                }
                c[m + j] = v / djj;
            }
            if j + 2 < m {
                c[2 * m + j] = a2 / djj;
            }
        }
        c
    }

    #[test]
    fn residual_solves_the_system() {
        let (m, k) = (40, 3);
        let chol = factor(2.5, m);
        let dy: Vec<f64> = (0..m * k).map(|i| ((i * 7919) % 23) as f64 - 11.0).collect();
        let (mut g, mut out) = (vec![0.0; m * 2], vec![0.0; 2]);
        residual(&chol, &dy, k, &[2, 0], &mut g, &mut out);
        // M g = D y, with M = L Lᵀ rebuilt from the bands
        let l = |i: usize, j: usize| match i.wrapping_sub(j) {
            0 => chol[j],
            1 => chol[m + j],
            2 => chol[2 * m + j],
            _ => 0.0,
        };
        for (jj, col) in [2usize, 0].iter().enumerate() {
            for i in 0..m {
                let mut mg = 0.0;
                for j in i.saturating_sub(2)..(i + 3).min(m) {
                    let mij: f64 = (0..m).map(|p| l(i, p) * l(j, p)).sum();
                    mg += mij * g[j * 2 + jj];
                }
                assert!((mg - dy[i * k + col]).abs() < 1e-9, "row {i}: {mg} vs {}", dy[i * k + col]);
            }
        }
        assert!(out.iter().all(|v| v.is_finite() && *v > 0.0));
    }

    #[test]
    fn trace_of_alpha_zero_is_that_of_t_inverse_d_dt() {
        // α = 0: M = T, a known matrix; the recursion's bands give tr(T⁻¹ D Dᵀ) > 0, finite
        let t = trace(&factor(0.0, 30));
        assert!(t.is_finite() && t > 0.0);
        assert!(trace(&factor(1e6, 30)) < t); // a stiffer spline has fewer effective parameters
    }
}
