"""``mocapflow demo``: the SQUAD lifting scheme on a synthetic knee-like signal, printed.

It decomposes a smooth 512-sample orientation signal, checks the round trip,
denoises a noisy copy and compresses the clean one, and prints every figure with
the settings that produced it. It needs no data files.
"""

from __future__ import annotations

import argparse

import numpy as np

from mocapflow.errors import ParameterError


def synthetic_knee(n: int = 512, rate_hz: float = 100.0) -> np.ndarray:
    """The *Synthetic knee* source node's signal, ``(n, 4)``.

    Parameters
    ----------
    n : int
        Number of frames.
    rate_hz : float
        Frame rate (Hz).

    Returns
    -------
    numpy.ndarray, shape (n, 4)
        Unit quaternions ``(w, x, y, z)`` of the knee.
    """
    from mocapflow.nodes.sources import synthetic_knee as node

    return node(frames=n, rate_hz=rate_hz).rotations[0]


def run(args: argparse.Namespace) -> int:
    """Run ``mocapflow demo``: transform, denoise and compress a synthetic knee signal and print the figures.

    Parameters
    ----------
    args : argparse.Namespace
        ``length`` (samples, at least 16), ``threshold`` (degrees) and ``seed``.

    Returns
    -------
    int
        0.
    """
    from mocapflow import analysis as A
    from mocapflow import lifting as L

    if args.length < 16:
        raise ParameterError(f"--length must be at least 16 samples (three detail levels), got {args.length}")
    q = synthetic_knee(args.length)
    dec = L.forward(q)
    rec = L.inverse(dec)
    print(f"Signal: synthetic knee, {args.length} samples at 100 Hz, Euler ZXY.")
    print(f"Forward transform: levels {dec.levels[0]}…{dec.levels[-1]}, "
          f"details per level {[dec.details[lv].shape[-2] for lv in dec.levels]}, coarse {dec.coarse.shape[-2]}.")
    print(f"Round trip: max error {np.max(A.distance(q, rec)):.2e} rad.")
    top = dec.top_level
    levels = [lv for lv in (top - 3, top - 2, top - 1) if lv >= 0]
    print(f"\nDenoising (hard threshold {args.threshold}° on levels {levels}), seed {args.seed}:")
    print(f"{'sigma [deg]':>12} {'noisy sum_dq':>13} {'denoised sum_dq':>16} {'D_eq10 noisy':>13} {'D_eq10 den.':>12}")
    for sigma in (0.5, 2.0, 5.0):
        noisy = A.add_euler_noise(q, sigma, "ZXY", seed=args.seed)
        den = A.denoise(noisy, args.threshold, levels)
        print(f"{sigma:12.1f} {A.sum_distance(q, noisy):13.3f} {A.sum_distance(q, den):16.3f} "
              f"{A.signal_distance(q, noisy):13.2e} {A.signal_distance(q, den):12.2e}")
    print("\nCompression (details of whole levels dropped; bytes at 0.01° precision, zlib):")
    print(f"{'dropped':>10} {'kept share':>11} {'bytes':>6} {'sum_dq':>9} {'D_eq10':>9}")
    for k in range(1, 4):
        drop = levels[-k:]
        c = A.compress(q, drop)
        out = A.decompress(c)
        print(f"{','.join(map(str, drop)):>10} {float(c.kept_share):11.3f} {len(A.encode(c)):6d} "
              f"{A.sum_distance(q, out):9.4f} {A.signal_distance(q, out):9.2e}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``demo`` sub-parser to ``sub`` (the ``mocapflow`` command's sub-parsers).

    Parameters
    ----------
    sub : argparse._SubParsersAction
        What :func:`mocapflow.cli.build_parser` adds the commands to.
    """
    p = sub.add_parser("demo", help="run the lifting scheme on a synthetic signal and print what it did",
                       description=__doc__)
    p.add_argument("--length", type=int, default=512, help="number of samples (default 512)")
    p.add_argument("--threshold", type=float, default=2.0, help="denoising threshold angle, degrees")
    p.add_argument("--seed", type=int, default=0, help="noise seed")
    p.set_defaults(func=run)
