"""Automatic denoising: lifting details shrunk with thresholds chosen from the noisy signal alone.

:func:`auto_denoise` is given nothing but unit quaternions (no noise level, no
clean signal, no sample rate) and chooses every parameter of the lifting-scheme
denoiser itself. The method is wavelet shrinkage (Donoho & Johnstone 1995) moved
to the SQUAD lifting scheme, whose details are rotations: their rotation vectors
are the natural magnitudes.

Method
------
For a signal ``q`` ``(..., N, 4)`` (every leading signal handled on its own):

1. **Decomposition.** ``q`` is lifted with the symmetric update (CDF 5/3-like,
   ``update="symmetric"``) to the depth ``L`` at which the coarsest level still
   holds at least ``min_details`` details (a level with fewer gives Stein's
   estimate too little to average). Each detail ``d = [cos θ, sin θ n]``
   (``w ≥ 0``) is the block ``x = log d = θ n``: half the detail's rotation
   vector, radians, ``|x| = θ``.
2. **Noise scale.** The noise per tangent component, ``σ₁``, is estimated from
   the finest level by the median absolute deviation adapted to 3-vectors:
   ``σ₁ = median |x| / 1.5382`` (the median of the χ distribution with 3 degrees
   of freedom). The lifting scheme is not orthogonal, so white noise does not
   keep its size from level to level: ``σ_j = σ₁ g_j / g₁``, with gains ``g_j``
   (the RMS tangent component of level ``j``'s details per unit RMS input)
   measured once by sending white rotation noise through this very transform
   (:func:`noise_gains`; fixed seed, cached).
3. **Block shrinkage.** Each detail vector is shrunk towards the identity as a
   block (Cai 1999), by the non-negative garrote ``x' = x (1 − λ_j²/|x|²)₊``
   (default; Gao 1998) or by soft thresholding ``x' = x (1 − λ_j/|x|)₊``; in
   quaternions ``d' = [cos θ', sin θ' n]`` with ``θ' = θ − λ²/θ`` (or ``θ − λ``)
   where ``θ > λ``, the identity elsewhere. Within a level, ``λ_j`` minimises
   Stein's unbiased risk estimate (Stein 1981; SureShrink, Donoho & Johnstone
   1995) for ``n`` blocks of dimension ``k = 3`` with noise ``σ_j`` per
   component; for soft thresholding

   ``SURE(λ) = −n k σ² + Σ min(|x|, λ)² + 2σ² Σ_{|x|>λ} (k − (k−1) λ/|x|)``,

   for the garrote ``−n k σ² + Σ_{|x|≤λ} |x|² + Σ_{|x|>λ} (λ⁴/|x|² + 2σ² (k − (k−2) λ²/|x|²))``
   (:func:`sure_block_threshold`), searched exactly over ``λ ∈ {0} ∪ {|x_i|}``.
   ``λ_j = 0`` (the level kept as it is) is a possible outcome, so how deep the
   shrinkage goes is decided by the same estimate: levels that hold motion get
   little or none. The estimate pools the details of as many shifts (step 4)
   as it takes to see about 1024 of them (all shifts for coarse levels).
4. **Translation invariance.** Cycle spinning (Coifman & Donoho 1995) for a
   signal that is not periodic: the signal without its first ``s`` samples,
   ``s = 0 … S − 1`` (``S = shifts``), is decomposed, shrunk and
   reconstructed; each window ends at the last sample and starts at another
   position of the dyadic grid. Each sample's estimates (``S`` of them from
   sample ``S − 1`` on) are averaged (chordal mean: their sum, each on its
   noisy sample's hemisphere, normalised). Every output is a unit quaternion.
   (Measured worse on walking joints, and so not used: windows of equal
   length in one batch; a signal extended by reflection at both ends; a choice
   by Stein's estimate between block and per-component shrinkage; blocks
   whitened by per-component noise scales; SureShrink's hybrid rule, the
   universal threshold on sparse levels, which helps the median and hurts the
   worst case.)
5. **With the spline's accuracy.** The result is the geodesic midpoint
   (``spline_share = 0.5``) of that estimate and Woltring's GCV cubic smoothing
   spline of the noisy signal on the rotation vector around its mean rotation
   (:func:`mocapflow.analysis.gcv_spline`; in samples, as GCV's choice does not
   depend on the time unit, so still no sample rate). The two err differently: the
   spline is the more accurate on smooth joints and goes wrong where its one
   penalty cannot fit both slow and fast parts of a joint; the shrinkage adapts
   per level. Measured with the report's protocol at one seed: on the 3 bundled walks (216 cases) the median ratio to the
   oracle Butterworth went from 0.977 to 0.909 and the worst from 1.167 to
   1.035; on 5 walks of ``shared/data`` not used to choose the step (339 cases),
   from 0.975 to 0.913 and 1.225 to 1.077, where the spline alone has 0.919 and
   1.302. The share is the plain average, not tuned (0.65 was 0.6 % better on
   the bundled walks and was not taken). Tried and not taken: the spline's
   penalty scaled by 0.5–4 (1, GCV's own, was best), Whittaker smoothers with
   second to fourth differences and their GCV (no better than the cubic
   spline), and the spline run on the lifting estimate (0.962).

No parameter depends on a recording: ``shifts``, ``min_details``, the
shrinkage and the update rule are rules of the method, the same for every
signal. Measured on walking joints (``mocapflow experiment paper``, section
"Automatic denoising"): the symmetric update does far better than the paper's
one-sided update, the garrote a little better than soft thresholding, and
going deeper (``min_details`` 8 rather than 16) matters for joints that move
slowly. Over 624 joint × σ cases (8 walking recordings, σ = 0.5 / 2 / 5°, 4
seeds; ``mocapflow experiment paper --full``), Σd_q relative to the oracle
Butterworth (cut-off chosen with the clean signal) is 0.917 median, 0.983 at the
90th percentile and 1.033 at worst, no worse than Winter's Butterworth in every
case (Winter's: 1.134 median) and than the GCV spline alone in 49% (the spline:
0.927 median, 1.267 worst). Without step 5 it was 0.99, 1.06 and 1.16, and no worse
than Winter's in 87% of the cases.

Why not simpler: a fixed rule (always the four finest levels, one threshold per
level from the level's own details) shrinks the signal where a level holds
motion and fails badly on joints that move little; Euler-angle filters
(:mod:`mocapflow.analysis.auto_baselines`) need a sample rate and break near
gimbal lock. Butterworth filtering with the cut-off from Winter's residual
analysis (Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed.
2009, §3.4) and Savitzky–Golay filtering on SO(3) (Jongeneel & Saccon, IROS
2022) are the automatic baselines; a rotation-correct tangent-space filter after
Lee & Shin (2002) is in :mod:`mocapflow.analysis.baselines`.

References
----------
- D. L. Donoho, I. M. Johnstone, "Adapting to unknown smoothness via wavelet
  shrinkage", *J. Amer. Statist. Assoc.* 90 (1995) 1200–1224 (SureShrink).
- H.-Y. Gao, "Wavelet shrinkage denoising using the non-negative garrote",
  *J. Comput. Graph. Statist.* 7 (1998) 469–488.
- T. T. Cai, "Adaptive wavelet estimation: a block thresholding and oracle
  inequality approach", *Ann. Statist.* 27 (1999) 898–924.
- R. R. Coifman, D. L. Donoho, "Translation-invariant de-noising", in
  *Wavelets and Statistics*, Springer (1995) 125–150.
- C. M. Stein, "Estimation of the mean of a multivariate normal distribution",
  *Ann. Statist.* 9 (1981) 1135–1151.
- J. Lee, S. Y. Shin, "General construction of time-domain filters for
  orientation data", *IEEE TVCG* 8 (2002) 119–128.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mocapflow.errors import ParameterError
from mocapflow.lifting import UPDATES, check_signal, forward, inverse, top_level
from mocapflow.quaternion import _conj, _exp, _log, _mul, _normalize, _positive_w, make_continuous

__all__ = ["SHRINKAGES", "SPLINE_SHARE", "AutoChoice", "auto_denoise", "noise_gains", "sure_block_threshold"]

SPLINE_SHARE = 0.5
"""Step 5's share of the GCV spline: the geodesic midpoint, an equal-weight average of two estimates
(chosen as such, not tuned; see the module docstring)."""

_CHI3_MEDIAN = 1.5381722544550522  # median of the chi distribution, 3 degrees of freedom
_GAIN_LENGTH = 4096
_POOL = 1024  # details per level that Stein's estimate pools (over shifts)
_GAIN_SIGMA = 1e-3  # radians per tangent component: small enough for the transform to act linearly


class AutoChoice(NamedTuple):
    """What :func:`auto_denoise` chose.

    Attributes
    ----------
    levels : list of int
        Level numbers decomposed (finest first, numbered as in :mod:`mocapflow.lifting`).
    thresholds_deg : ndarray, shape (..., len(levels))
        Threshold per signal and level, as a rotation angle in degrees (``2 λ_j``);
        0 where the level is kept as it is.
    noise_deg : ndarray, shape (...)
        Estimated noise per rotation-vector component at the finest level, degrees (``2 σ₁``).
    garrote : ndarray of bool, shape (..., len(levels))
        Where the level was shrunk by the garrote rule (else soft thresholding).
    update : str
        The lifting update rule.
    shifts : int
        Number of shifts averaged (cycle spinning).
    """

    levels: list[int]
    thresholds_deg: NDArray[np.float64]
    noise_deg: NDArray[np.float64]
    garrote: NDArray[np.bool_]
    update: str
    shifts: int


@lru_cache(maxsize=8)
def _gains(update: str, depth: int) -> tuple[float, ...]:
    rng = np.random.default_rng(20260101)
    v = rng.normal(0.0, _GAIN_SIGMA, size=(8, _GAIN_LENGTH, 3))
    dec = forward(_exp(v), levels=depth, update=update)
    top = top_level(_GAIN_LENGTH)
    out = []
    for k in range(1, depth + 1):
        x = _log(dec.details[top - k])
        # leave out the boundary details, which the geodesic extension makes larger
        x = x[:, 2:-2] if x.shape[1] > 8 else x
        out.append(float(np.sqrt(np.mean(x ** 2))) / _GAIN_SIGMA)
    return tuple(out)


def noise_gains(update: str = "symmetric", depth: int = 10) -> NDArray[np.float64]:
    """Per-level noise gains of the lifting transform, finest level first.

    White rotation noise (``exp`` of Gaussian tangent vectors of ``σ`` per
    component, around the identity) is sent through the transform; entry ``k - 1``
    is the RMS tangent component of the details ``k`` steps down, divided by ``σ``.
    Deterministic (fixed seed) and cached.

    Parameters
    ----------
    update : {"paper", "symmetric"}
        The lifting update rule.
    depth : int
        Number of levels, 1 to 11.

    Returns
    -------
    ndarray, shape (depth,)

    Examples
    --------
    >>> g = noise_gains("symmetric", 3)
    >>> g.shape, bool(1.0 < g[0] < 1.4), bool(np.all(np.diff(g) < 0))
    ((3,), True, True)
    """
    if update not in UPDATES:
        raise ParameterError(f"update must be one of {UPDATES}, got {update!r}")
    if isinstance(depth, bool) or not isinstance(depth, (int, np.integer)) or not 1 <= depth <= 11:
        raise ParameterError(f"depth must be an integer from 1 to 11, got {depth!r}")
    return np.array(_gains(update, int(depth)))


SHRINKAGES = ("soft", "garrote")
"""Block shrinkage rules: ``x (1 − λ/|x|)₊`` (soft) and ``x (1 − λ²/|x|²)₊`` (non-negative garrote)."""


def _sure_curve(srt: NDArray, var: NDArray, dim: int, rule: str) -> NDArray:
    """Stein's risk (plus ``n k σ²``) for ``λ = srt[..., i]``, each ``i``; ``srt`` sorted ascending."""
    n = srt.shape[-1]
    below = np.cumsum(srt ** 2, axis=-1)                       # Σ_{|x|≤λ} |x|²
    above = n - 1 - np.arange(n)                               # #{|x| > λ}
    with np.errstate(divide="ignore"):
        pw = 1 if rule == "soft" else 2
        inv = np.where(srt > 0, 1.0 / np.where(srt > 0, srt, 1.0) ** pw, 0.0)
    inv_above = np.cumsum(inv[..., ::-1], axis=-1)[..., ::-1] - inv  # Σ_{|x|>λ} |x|^-pw
    if rule == "soft":   # |f(x) − x| = λ, div f = k − (k−1) λ/|x|
        return below + above * srt ** 2 + 2 * var * (above * dim - (dim - 1) * srt * inv_above)
    # garrote: |f(x) − x| = λ²/|x|, div f = k − (k−2) λ²/|x|²
    return below + srt ** 4 * inv_above + 2 * var * (above * dim - (dim - 2) * srt ** 2 * inv_above)


def sure_block_threshold(norms: ArrayLike, sigma: ArrayLike, *, dim: int = 3, rule: str = "soft",
                         return_risk: bool = False) -> NDArray[np.float64] | tuple[NDArray, NDArray]:
    """The threshold minimising Stein's unbiased risk estimate of block shrinkage.

    For ``n`` blocks of dimension ``k = dim`` with norms ``|x_i|`` and noise ``σ`` per
    component, block soft thresholding ``x (1 − λ/|x|)₊`` has

    ``SURE(λ) = −n k σ² + Σ min(|x|, λ)² + 2σ² Σ_{|x|>λ} (k − (k−1) λ/|x|)``

    and the block non-negative garrote ``x (1 − λ²/|x|²)₊`` has

    ``SURE(λ) = −n k σ² + Σ_{|x|≤λ} |x|² + Σ_{|x|>λ} (λ⁴/|x|² + 2σ² (k − (k−2) λ²/|x|²))``.

    Either is minimised exactly over ``λ ∈ {0} ∪ {|x_i|}``.

    Parameters
    ----------
    norms : array_like, shape (..., n)
        Block norms ``|x_i|`` (any unit), on the last axis.
    sigma : array_like, shape (...)
        Noise per component, same unit, ``≥ 0``.
    dim : int, keyword-only
        Block dimension ``k ≥ 1``.
    rule : {"soft", "garrote"}, keyword-only
        The shrinkage rule.
    return_risk : bool, keyword-only
        Also return the minimal risk estimate (same unit squared).

    Returns
    -------
    ndarray, shape (...)
        The threshold ``λ``, in the unit of ``norms``.
    ndarray, shape (...)
        Only with ``return_risk``: ``SURE(λ)``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> noise = np.linalg.norm(rng.normal(size=(2000, 3)), axis=-1)   # pure noise, σ = 1
    >>> bool(sure_block_threshold(noise, 1.0) > 2.0)                  # shrinks (nearly) all of it
    True
    >>> float(sure_block_threshold(np.full(100, 50.0), 1.0))          # strong signal: kept
    0.0
    """
    r = np.asarray(norms, dtype=np.float64)
    s = np.asarray(sigma, dtype=np.float64)
    if r.ndim < 1 or r.shape[-1] < 1:
        raise ParameterError(f"norms must have at least one block on the last axis, got shape {r.shape}")
    if not np.all(np.isfinite(r)) or np.any(r < 0):
        raise ParameterError("norms must be finite and ≥ 0")
    if not np.all(np.isfinite(s)) or np.any(s < 0):
        raise ParameterError(f"sigma must be finite and ≥ 0, got {sigma!r}")
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
        raise ParameterError(f"dim must be an integer ≥ 1, got {dim!r}")
    if rule not in SHRINKAGES:
        raise ParameterError(f"rule must be one of {SHRINKAGES}, got {rule!r}")
    n = r.shape[-1]
    var = np.broadcast_to(s, r.shape[:-1])[..., None] ** 2
    srt = np.sort(r, axis=-1)
    risk = _sure_curve(srt, var, dim, rule)
    risk0 = 2 * var[..., 0] * n * dim                          # λ = 0: nothing shrunk
    best = np.argmin(risk, axis=-1)
    low = np.take_along_axis(risk, best[..., None], axis=-1)[..., 0]
    lam = np.where(low < risk0, np.take_along_axis(srt, best[..., None], axis=-1)[..., 0], 0.0)
    if return_risk:
        return lam, np.minimum(low, risk0) - n * dim * var[..., 0]
    return lam


def _half_angles(d: NDArray) -> tuple[NDArray, NDArray]:
    """``(θ, sin θ)`` of details ``d = [cos θ, sin θ n]`` with ``w ≥ 0``: ``θ = |log d|``."""
    sin_theta = np.sqrt(np.einsum("...i,...i->...", d[..., 1:], d[..., 1:]))
    return np.arctan2(sin_theta, d[..., 0]), sin_theta


def _check_int(value, name: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ParameterError(f"{name} must be an integer ≥ {low}, got {value!r}")
    return int(value)


def _depth(n: int, min_details: int) -> int:
    """Steps until the next level would hold fewer than ``min_details`` details."""
    depth = 0
    while n // 2 >= min_details and depth < 11:
        n = (n + 1) // 2
        depth += 1
    return depth


def _blend_spline(lifted: NDArray, noisy: NDArray, share: float) -> NDArray:
    """Step 5: ``lifted`` moved ``share`` of the way (geodesically) to the GCV spline of ``noisy``."""
    if share == 0.0:
        return lifted
    from mocapflow.analysis.auto_baselines import gcv_spline

    spline = gcv_spline(noisy, rate_hz=1.0)   # the GCV choice does not depend on the time unit
    return _mul(lifted, _exp(share * _log(_positive_w(_mul(_conj(lifted), spline)))))


def auto_denoise(q: ArrayLike, *, shifts: int = 16, update: str = "symmetric", min_details: int = 8,
                 shrinkage: str = "garrote", spline_share: float = SPLINE_SHARE,
                 return_choice: bool = False) -> NDArray[np.float64] | tuple[NDArray[np.float64], AutoChoice]:
    """Denoise orientation signals with levels and thresholds chosen from the data alone.

    The method (block shrinkage of the lifting details with per-level thresholds by
    Stein's unbiased risk estimate, noise from the finest level carried to the others
    by the transform's own gains, cycle spinning)
    is written down in the module docstring.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
        Unit quaternions ``[w, x, y, z]``, time on axis -2; leading axes (joints)
        are denoised independently. Signals shorter than ``2 min_details``
        samples are returned unchanged.
    shifts : int, keyword-only
        Shifts averaged for translation invariance, ``≥ 1`` (capped so that every
        shifted signal keeps at least ``2 min_details`` samples).
    update : {"symmetric", "paper"}, keyword-only
        The lifting update rule.
    min_details : int, keyword-only
        The coarsest level decomposed holds at least this many details, ``≥ 4``.
    shrinkage : {"soft", "garrote", "auto"}, keyword-only
        Block shrinkage rule (:data:`SHRINKAGES`); ``"auto"`` takes, per level and
        signal, the rule whose Stein estimate is lower.
    spline_share : float, keyword-only
        Step 5: the share, ``0 … 1``, of Woltring's GCV spline in the result (``0``: the
        lifting estimate alone; ``1``: the spline alone).
    return_choice : bool, keyword-only
        Also return the :class:`AutoChoice` made.

    Returns
    -------
    ndarray, shape (..., N, 4)
        The denoised unit quaternions, each on the hemisphere of its sample of ``q``.
    AutoChoice
        Only with ``return_choice=True``.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapflow import quaternion as Q, analysis as A
    >>> t = np.linspace(0, 4, 480)
    >>> clean = Q.from_euler(np.c_[0.6 * np.sin(2 * np.pi * t), 0.2 * np.cos(np.pi * t), 0 * t], "ZXY")
    >>> noisy = A.add_euler_noise(clean, 2.0, "ZXY", seed=1)
    >>> out, choice = A.auto_denoise(noisy, return_choice=True)
    >>> bool(A.sum_distance(clean, out) < 0.4 * A.sum_distance(clean, noisy))
    True
    >>> choice.levels[:3], round(float(choice.noise_deg), 0)
    ([8, 7, 6], 3.0)
    """
    given = check_signal(q)
    arr = make_continuous(given)
    shifts = _check_int(shifts, "shifts", 1)
    min_details = _check_int(min_details, "min_details", 4)
    if update not in UPDATES:
        raise ParameterError(f"update must be one of {UPDATES}, got {update!r}")
    if shrinkage not in (*SHRINKAGES, "auto"):
        raise ParameterError(f"shrinkage must be one of {(*SHRINKAGES, 'auto')}, got {shrinkage!r}")
    if not isinstance(return_choice, (bool, np.bool_)):
        raise ParameterError(f"return_choice must be True or False, got {return_choice!r}")
    if isinstance(spline_share, bool) or not isinstance(spline_share, (int, float, np.integer, np.floating)) \
            or not 0.0 <= spline_share <= 1.0:
        raise ParameterError(f"spline_share must be a number from 0 to 1, got {spline_share!r}")
    n, batch = arr.shape[-2], arr.shape[:-2]
    top = top_level(n)
    if n < 2 * min_details:
        choice = AutoChoice([], np.zeros(batch + (0,)), np.zeros(batch), np.zeros(batch + (0,), bool), update, 1)
        return (given.copy(), choice) if return_choice else given.copy()
    shifts = max(1, min(shifts, n - 2 * min_details + 1))
    depth = _depth(n - shifts + 1, min_details)
    gains = noise_gains(update, depth)
    # the signal without its first s samples, s = 0 … shifts-1: every window ends at the
    # last sample, each starts at another position of the dyadic grid
    decs = [forward(arr[..., s:, :], levels=depth, update=update) for s in range(shifts)]
    # details k steps down (k = 1 the finest), views into each kernel's array, and their (θ, sin θ)
    details = [[dec.details[top_level(n - s) - k] for k in range(1, depth + 1)] for s, dec in enumerate(decs)]
    halves = [[_half_angles(d) for d in per] for per in details]
    sigma1 = np.median(halves[0][0][0], axis=-1) / _CHI3_MEDIAN
    lams, garrote = [], []
    rules = SHRINKAGES if shrinkage == "auto" else (shrinkage,)
    for k in range(depth):
        # Stein's estimate pooled over enough shifts to see about _POOL details per level
        pool = max(1, min(shifts, -(-_POOL // halves[0][k][0].shape[-1])))
        pooled = np.concatenate([h[k][0] for h in halves[:pool]], axis=-1)
        fits = [sure_block_threshold(pooled, sigma1 * gains[k] / gains[0], rule=r, return_risk=True)
                for r in rules]
        use_garrote = (fits[-1][1] < fits[0][1]) if len(fits) == 2 else np.full(sigma1.shape, rules[0] == "garrote")
        lams.append(np.where(use_garrote, fits[-1][0], fits[0][0]))
        garrote.append(use_garrote)
    lam = np.stack(lams, axis=-1)  # (..., depth)
    total = np.zeros_like(arr)
    for s, dec in enumerate(decs):
        for k in range(depth):
            if not np.any(lams[k]):
                continue  # the level is kept as it is
            theta, sin_theta = halves[s][k]
            with np.errstate(divide="ignore", invalid="ignore"):
                # θ' = θ (1 − (λ/θ)^p)₊ (p = 2: garrote, 1: soft); sin θ' / sin θ rescales the vector part
                lk = lams[k][..., None]
                ratio = lk / theta
                ratio = np.where(garrote[k][..., None], ratio * ratio, ratio)
                shrunk = np.where(theta > lk, theta - theta * ratio, 0.0)
                factor = np.where(shrunk > 0, np.sin(shrunk) / sin_theta, 0.0)
            d = details[s][k]
            d[..., 1:] *= factor[..., None]   # in place: the decomposition keeps the kernel's layout
            d[..., 0] = np.cos(shrunk)
        part = inverse(dec)
        # each estimate on the hemisphere of its noisy sample, so that the chordal mean never cancels
        flip = np.einsum("...i,...i->...", part, arr[..., s:, :]) < 0
        if np.any(flip):
            part[flip] *= -1.0
        total[..., s:, :] += part
    out = _blend_spline(_normalize(total), arr, float(spline_share))
    out = np.where((np.einsum("...i,...i->...", out, given) < 0)[..., None], -out, out)
    if not return_choice:
        return out
    choice = AutoChoice([top - k for k in range(1, depth + 1)], np.rad2deg(2.0 * lam),
                        np.rad2deg(2.0 * sigma1), np.stack(garrote, axis=-1), update, shifts)
    return out, choice
