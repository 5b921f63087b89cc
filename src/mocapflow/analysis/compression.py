"""Lossy compression by discarding lifting details, and an honest byte count.

:func:`compress` zeroes (sets to the identity) the details of whole levels, as in
the paper (``drop_levels=[8]`` removes the 256 finest details of a 512-sample
signal), and/or keeps only the ``keep`` largest details by rotation angle per
signal. :func:`decompress` reconstructs.

:func:`encode` turns what is kept into bytes, so that a rate–distortion curve can
be drawn in bytes rather than in a count of coefficients. The bit stream holds:
a JSON header; the coarse samples and the surviving details as rotation vectors
(``2 log q``, ``w ≥ 0``) whose components are quantised to multiples of
``precision_deg`` degrees (int16 when they fit, else int32); one bit per detail
saying whether it survives (``numpy.packbits``); all of it compressed with a
standard codec (``zlib`` level 9 or ``lzma``). :func:`decode` reads it back, and
``decompress(decode(encode(c)))`` is what a receiver would reconstruct.
"""

from __future__ import annotations

import json
import lzma
import struct
import zlib
from dataclasses import dataclass
from typing import Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mocapflow.errors import FormatError, ParameterError
from mocapflow.lifting import Decomposition, check_signal, forward, inverse
from mocapflow.quaternion import _exp, _log, _positive_w, identity

__all__ = ["Compressed", "compress", "decompress", "encode", "decode", "CODECS"]

#: The byte-stream compressors :func:`encode` takes (``codec=``).
CODECS = ("zlib", "lzma")
_MAGIC = b"MFQW"
_VERSION = 1


@dataclass(frozen=True, eq=False)
class Compressed:
    """A decomposition with some details discarded.

    Attributes
    ----------
    decomposition : Decomposition
        Discarded details are the identity ``[1, 0, 0, 0]``.
    kept : dict[int, ndarray of bool]
        Per level, shape ``(..., k)``: which details survive.
    """

    decomposition: Decomposition
    kept: dict[int, NDArray[np.bool_]]

    @property
    def n_details(self) -> int:
        """Detail quaternions per signal before discarding."""
        return self.decomposition.n_details

    @property
    def n_kept(self) -> NDArray[np.int64] | int:
        """Surviving details per signal, shape ``(...)``."""
        if not self.kept:
            return 0
        return sum(np.sum(m, axis=-1) for m in self.kept.values())

    @property
    def n_coefficients(self) -> int:
        """Quaternions per signal before discarding: coarse samples plus details (= ``N``)."""
        return self.decomposition.coarse.shape[-2] + self.n_details

    @property
    def kept_share(self) -> NDArray[np.float64] | float:
        """Share of the ``N`` coefficients kept (coarse ones always are), shape ``(...)``."""
        return (self.decomposition.coarse.shape[-2] + self.n_kept) / self.n_coefficients


def _details_by_angle(dec: Decomposition, levels: list[int]) -> NDArray:
    """Rotation angle of every detail of ``levels``, concatenated along the last axis."""
    return np.concatenate([2.0 * np.arctan2(np.linalg.norm(dec.details[lv][..., 1:], axis=-1),
                                            np.abs(dec.details[lv][..., 0])) for lv in levels], axis=-1)


def compress(q: ArrayLike, drop_levels: Iterable[int] | None = (8,), keep: int | None = None,
             levels: int | None = None, update: str = "paper") -> Compressed:
    """Transform ``q`` ``(..., N, 4)`` and discard details.

    Parameters
    ----------
    q : array_like, shape (..., N, 4)
    drop_levels : iterable of int, optional
        Levels whose details are all discarded (paper: {8}, {7, 8}, {6, 7, 8} for N = 512).
    keep : int, optional
        Keep at most this many of the remaining details per signal, the largest by
        rotation angle (ties broken by position).
    levels : int, optional
        Depth of the transform (default: as deep as the length allows).
    update : {"paper", "symmetric"}
    """
    dec = forward(check_signal(q), levels=levels, update=update)
    drop = sorted(set(int(lv) for lv in (drop_levels or ())))
    unknown = sorted(set(drop) - set(dec.details))
    if unknown:
        raise ParameterError(f"cannot drop levels {unknown}: the decomposition has levels {dec.levels}")
    kept = {lv: np.ones(d.shape[:-1], dtype=bool) for lv, d in dec.details.items()}
    for lv in drop:
        kept[lv][...] = False
    if keep is not None:
        if isinstance(keep, bool) or not isinstance(keep, (int, np.integer)) or keep < 0:
            raise ParameterError(f"keep must be an integer ≥ 0, got {keep!r}")
        order = dec.levels
        if order:
            angles = np.where(np.concatenate([kept[lv] for lv in order], axis=-1),
                              _details_by_angle(dec, order), -1.0)
            rank = np.argsort(np.argsort(-angles, axis=-1, kind="stable"), axis=-1, kind="stable")
            survive = (rank < keep) & (angles >= 0)
            bounds = np.cumsum([0] + [dec.details[lv].shape[-2] for lv in order])
            for lv, a, b in zip(order, bounds[:-1], bounds[1:]):
                kept[lv] = survive[..., a:b]
    zeroed = {lv: np.where(kept[lv][..., None], d, identity()) for lv, d in dec.details.items()}
    return Compressed(dec.with_details(zeroed), kept)


def decompress(compressed: Compressed | bytes) -> NDArray[np.float64]:
    """Reconstruct the signal ``(..., N, 4)`` from :func:`compress`'s result or :func:`encode`'s bytes.

    Parameters
    ----------
    compressed : Compressed or bytes
        What :func:`compress` returned, or :func:`encode`'s bytes.

    Returns
    -------
    numpy.ndarray, shape (..., N, 4)
    """
    if isinstance(compressed, (bytes, bytearray, memoryview)):
        compressed = decode(bytes(compressed))
    if not isinstance(compressed, Compressed):
        raise ParameterError(f"expected Compressed or bytes, got {type(compressed).__name__}")
    return inverse(compressed.decomposition)


def _quantise(q: NDArray, step: float) -> NDArray:
    values = np.rint(2.0 * _log(_positive_w(q)) / step)
    dtype = np.int16 if values.size == 0 or np.max(np.abs(values)) < 2 ** 15 else np.int32
    return values.astype(dtype)


def _dequantise(values: NDArray, step: float) -> NDArray:
    return _exp(values.astype(np.float64) * step / 2.0)


def encode(compressed: Compressed, precision_deg: float = 0.01, codec: str = "zlib") -> bytes:
    """Serialise what :func:`compress` kept into a compact byte string (see module docstring).

    The reconstruction error added by quantisation is at most ``√3 · precision_deg / 2``
    degrees of rotation per coefficient.

    Parameters
    ----------
    compressed : Compressed
        What :func:`compress` returned.
    precision_deg : float
        Quantisation step of the kept coefficients, degrees.
    codec : {"zlib", "lzma"}
        The entropy coder (:data:`CODECS`).

    Returns
    -------
    bytes

    Raises
    ------
    ParameterError
        If ``codec`` is not one of :data:`CODECS`.
    """
    if not np.isfinite(precision_deg) or not 0 < precision_deg <= 10:
        raise ParameterError(f"precision_deg must be in (0, 10] degrees, got {precision_deg!r}")
    if codec not in CODECS:
        raise ParameterError(f"codec must be one of {CODECS}, got {codec!r}")
    dec = compressed.decomposition
    step = float(np.deg2rad(precision_deg))
    levels = dec.levels
    coarse = _quantise(dec.coarse, step)
    kept_values = [_quantise(dec.details[lv][compressed.kept[lv]], step) for lv in levels]
    dtype = np.int32 if any(a.dtype == np.int32 for a in [coarse, *kept_values]) else np.int16
    masks = np.packbits(np.concatenate([compressed.kept[lv].reshape(-1) for lv in levels])
                        if levels else np.zeros(0, bool))
    payload = b"".join([masks.tobytes(), coarse.astype(dtype).tobytes(),
                        *(a.astype(dtype).tobytes() for a in kept_values)])
    header = json.dumps({"length": dec.length, "update": dec.update, "levels": levels,
                         "batch": list(dec.batch_shape), "coarse": dec.coarse.shape[-2],
                         "sizes": [dec.details[lv].shape[-2] for lv in levels],
                         "precision_deg": precision_deg, "dtype": np.dtype(dtype).name,
                         "codec": codec}, separators=(",", ":")).encode()
    body = zlib.compress(payload, 9) if codec == "zlib" else lzma.compress(payload, preset=9)
    return _MAGIC + struct.pack("<BI", _VERSION, len(header)) + header + body


def decode(data: bytes) -> Compressed:
    """Read bytes written by :func:`encode` back into a :class:`Compressed` (quantised values).

    Parameters
    ----------
    data : bytes
        What :func:`encode` wrote.

    Returns
    -------
    Compressed
    """
    if not isinstance(data, (bytes, bytearray)) or data[:4] != _MAGIC or len(data) < 9:
        raise FormatError("not a mocapflow compressed quaternion stream (bad magic)", offset=0)
    version, hlen = struct.unpack("<BI", data[4:9])
    if version != _VERSION:
        raise FormatError(f"unsupported stream version {version}", offset=4)
    try:
        h = json.loads(data[9:9 + hlen])
        body = data[9 + hlen:]
        payload = zlib.decompress(body) if h["codec"] == "zlib" else lzma.decompress(body)
        dtype = np.dtype(h["dtype"])
        batch = tuple(h["batch"])
        nb = int(np.prod(batch, dtype=np.int64))
        levels, sizes = h["levels"], h["sizes"]
        n_mask = nb * sum(sizes)
        mask_bytes = (n_mask + 7) // 8
        bits = np.unpackbits(np.frombuffer(payload[:mask_bytes], np.uint8), count=n_mask).astype(bool)
        values = np.frombuffer(payload[mask_bytes:], dtype=dtype)
        step = float(np.deg2rad(h["precision_deg"]))
        n_coarse = nb * h["coarse"] * 3
        coarse = _dequantise(values[:n_coarse].reshape(batch + (h["coarse"], 3)), step)
        pos, bit = n_coarse, 0
        details, kept = {}, {}
        for lv, k in zip(levels, sizes):
            mask = bits[bit:bit + nb * k].reshape(batch + (k,))
            bit += nb * k
            count = int(mask.sum())
            d = identity(batch + (k,))
            d[mask] = _dequantise(values[pos:pos + 3 * count].reshape(count, 3), step)
            pos += 3 * count
            details[int(lv)], kept[int(lv)] = d, mask
        if pos != values.size:
            raise ValueError(f"{values.size - pos} values left over")
    except FormatError:
        raise
    except (ValueError, KeyError, TypeError, zlib.error, lzma.LZMAError, json.JSONDecodeError) as exc:
        raise FormatError(f"corrupt compressed quaternion stream: {exc}", offset=9) from None
    dec = Decomposition(coarse=coarse, details=details, length=int(h["length"]), update=h["update"])
    return Compressed(dec, kept)
