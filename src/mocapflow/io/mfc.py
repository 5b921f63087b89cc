"""Compressed motions (``.mfc``, :mod:`mocapflow.io.codec`) as a read-only format.

Reading decodes the stream into a :class:`~mocapflow.data.Recording` holding the motion
(within the stream's tolerance of the original); the header alone (skeleton, rate,
frames, tolerance, measured error) is read without decoding the samples, for lazy
reads, :class:`~mocapflow.io.Dataset` and ``mocapflow info``. Writing goes through
``mocapflow compress`` or :func:`mocapflow.io.encode_motion`, which need a
tolerance that a format table's writer cannot ask for.
"""

from __future__ import annotations

from pathlib import Path

from mocapflow.io import codec_format
from mocapflow.data.recording import Recording
from mocapflow.errors import FormatError, ParameterError

__all__ = ["read_mfc", "read_mfc_header", "sniff_mfc", "header_lines"]


def sniff_mfc(head: bytes) -> bool:
    """True when the first bytes are a compressed motion's magic number.

    Parameters
    ----------
    head : bytes
        The file's first bytes (4 or more to match).

    Returns
    -------
    bool
    """
    return codec_format.sniff(head)


def _bytes(path) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", str(path)) from None


def _meta(h: dict, path: str, size: int) -> dict:
    sk = h["skeleton"]
    n, rate = int(h["n_frames"]), float(h["rate"])
    meta = {"format": "mfc", "path": path, "n_frames": n, "rate": rate, "n_joints": len(sk["names"]),
            "joints": list(sk["names"]), "duration": (n - 1) / rate if n else 0.0, "start": float(h["start"]),
            "codec": h["codec"], "codec_version": h["version"], "tolerance": float(h["tolerance"]),
            "max_error": float(h["max_error"]), "skeleton_height": float(h["height"]), "nbytes": size,
            "name": h.get("name", "")}
    if sk.get("unit"):
        meta["unit"] = sk["unit"]
    if h.get("up_axis"):
        meta.update(up_axis=h["up_axis"], up_axis_source="file")
    return meta


def read_mfc_header(path) -> dict:
    """The metadata of a compressed motion file (checksum and header fields verified, samples not decoded).

    Parameters
    ----------
    path : str or pathlib.Path
        A ``.mfc`` file.

    Returns
    -------
    dict
        ``format`` (``"mfc"``), ``path``, ``n_frames``, ``rate`` (Hz), ``n_joints``, ``joints``, ``duration``
        and ``start`` (s), ``codec``, ``codec_version``, ``tolerance``, ``max_error`` and ``skeleton_height``
        (length unit), ``nbytes`` (the file's size), ``name``; ``unit`` and ``up_axis`` when the stream has them.

    Raises
    ------
    FormatError
        For a file that cannot be read or is not an intact stream, naming ``path`` and the byte offset.
    """
    from mocapflow.io.codec import read_header

    data = _bytes(path)
    try:
        return _meta(read_header(data), str(path), len(data))
    except FormatError as exc:  # every field _meta uses was checked (codec_format.check_header)
        raise FormatError(exc.message, str(path), offset=exc.offset) from None


def read_mfc(path, **opts) -> Recording:
    """Decode a compressed motion file into a :class:`Recording` with its motion.

    Parameters
    ----------
    path : str or pathlib.Path
        A ``.mfc`` file.
    **opts
        None are taken (:func:`mocapflow.io.read` passes its options through).

    Returns
    -------
    Recording
        The decoded motion, and the metadata of :func:`read_mfc_header`.

    Raises
    ------
    ParameterError
        For any option.
    FormatError
        For a file that cannot be read or is not an intact stream, naming ``path`` and the byte offset.
    """
    from mocapflow.io.codec import decode_motion

    if opts:
        raise ParameterError(f"read_mfc takes no options; got {sorted(opts)}")
    meta = read_mfc_header(path)
    try:
        motion = decode_motion(_bytes(path))
    except FormatError as exc:
        raise FormatError(exc.message, str(path), offset=exc.offset) from None
    return Recording(motion=motion, metadata=meta)


def header_lines(meta: dict) -> list[str]:
    """The compressed-stream lines ``mocapflow info`` prints for a ``.mfc`` file's metadata.

    Parameters
    ----------
    meta : dict
        The metadata of :func:`read_mfc_header`.

    Returns
    -------
    list of str
        Two lines: the codec, its version and the bytes per joint per second; the tolerance and the
        measured error (and their share of the skeleton height when it has one).
    """
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    per = meta["nbytes"] / max(meta["n_joints"], 1) / max(meta["n_frames"] / meta["rate"], 1e-12)
    tol = (f"Tolerance: {meta['tolerance']:.6g}{unit} (world space, joints and end sites); "
           f"measured max error {meta['max_error']:.6g}{unit}")
    if meta["skeleton_height"]:
        tol += (f"; {100 * meta['tolerance'] / meta['skeleton_height']:.4g}% of the skeleton height "
                f"{meta['skeleton_height']:.6g}{unit}")
    return [f"Codec:     {meta['codec']} stream version {meta['codec_version']}, {meta['nbytes']} bytes "
            f"({per:.1f} bytes per joint per second)", tol]


def _formats():
    from mocapflow.io import Format

    return [Format("mfc", (".mfc",), read_mfc, None, read_mfc_header, sniff_mfc,
                   "mocapflow compressed motion (error-bounded codec, read-only)")]


def __getattr__(name):
    if name == "FORMATS":
        return _formats()
    raise AttributeError(name)
