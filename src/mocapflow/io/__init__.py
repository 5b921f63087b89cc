"""Readers and writers of motion files behind one registry.

``read(path_or_url)`` picks the format by the file's extension and confirms it
by content (the first bytes); a file whose extension is unknown is identified by
content alone. ``write(recording, path)`` picks the writer by extension. Formats
live in a :class:`~mocapflow.registry.Registry` (the process's default unless one is
passed); :func:`register_builtins` adds the built-in ones, plug-ins add theirs.

A lazy read (``read(path, lazy=True)`` or :func:`open`) parses only the header
and returns a :class:`~mocapflow.data.Recording` whose samples are parsed on
first access. A :func:`reference` reads nothing at all until then: it names the
file, and the process that first touches it (a worker) reads it. Remote URLs
(any fsspec protocol) are first copied to a local cache (:mod:`mocapflow.io.sources`).

Every recording read says which way is up (``Recording.up_axis``, and where that
came from in ``metadata["up_axis_source"]``); ``read(path, up_axis="z")`` overrides
it for a file written in another lab frame than its format's convention.

A whole motion compresses to a ``.mfc`` stream within a world-space tolerance
(:func:`encode_motion`, :mod:`mocapflow.io.codec` with its byte layout in :mod:`mocapflow.io.codec_format`)
and reads back as any other format (:mod:`mocapflow.io.mfc`).

Readers never modify the file they read; writers write to a temporary file
beside the target and rename it (:mod:`mocapflow.atomic`).
"""

from __future__ import annotations

import functools
import importlib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from mocapflow.data.axes import check_up_axis, contradicted
from mocapflow.data.recording import Recording
from mocapflow.errors import FormatError, ParameterError
from mocapflow.io._common import FormatWarning
from mocapflow.registry import Registry, default_registry

__all__ = ["Format", "register_format", "register_builtins", "formats", "find_format", "read", "open",
           "open_header", "reference", "write", "FormatWarning", "Dataset", "encode_motion", "decode_motion"]


def __getattr__(name):
    if name == "Dataset":
        from mocapflow.io.dataset import Dataset

        return Dataset
    if name in ("encode_motion", "decode_motion"):  # the .mfc codec (mocapflow.io.codec), imported on first use
        from mocapflow.io import codec

        return getattr(codec, name)
    raise AttributeError(name)


@dataclass(frozen=True)
class Format:
    """A file format.

    Parameters
    ----------
    name : str
        Short id (``"bvh"``, ``"c3d"``).
    extensions : tuple of str
        Lower-case extensions with the dot (``(".bvh",)``).
    reader : callable ``(path, **opts) -> Recording``, optional
    writer : callable ``(recording, path, **opts) -> None``, optional
    header : callable ``(path) -> dict``, optional
        Reads the metadata without the samples (for lazy reads and :class:`Dataset`).
    sniff : callable ``(head: bytes) -> bool``, optional
        Confirms the format from the file's first 4096 bytes.
    description : str
    """

    name: str
    extensions: tuple[str, ...]
    reader: Callable | None = None
    writer: Callable | None = None
    header: Callable | None = None
    sniff: Callable[[bytes], bool] | None = None
    description: str = ""
    origin: str = field(default="mocapflow", compare=False)


def register_format(fmt: Format, *, replace: bool = False, registry: Registry | None = None) -> Format:
    """Register ``fmt`` (into the default registry unless ``registry`` is given).

    A name taken by another origin, or by other code of the same origin unless ``replace``,
    raises :class:`~mocapflow.registry.RegistryConflict`. For an extension claimed by several
    formats, the first registered whose ``sniff`` accepts the file's content is used.

    Parameters
    ----------
    fmt : Format
        The reader and writer, with its name, extensions and ``sniff``.
    replace : bool, keyword-only
        Whether to replace the same origin's entry of other code.
    registry : Registry, optional, keyword-only
        Where to register it (default: the process's default registry).

    Returns
    -------
    Format
        ``fmt``.
    """
    if not isinstance(fmt, Format):
        raise ParameterError(f"register_format expects a Format; got {type(fmt).__name__}")
    reg = registry if registry is not None else default_registry()
    return reg.register("format", fmt.name, fmt, origin=fmt.origin, replace=replace)


def formats(registry: Registry | None = None) -> list[Format]:
    """The formats of ``registry`` (default: the process's default registry), in registration order.

    Parameters
    ----------
    registry : Registry, optional
        Whose formats.

    Returns
    -------
    list of Format
    """
    return list((registry if registry is not None else default_registry()).objects("format"))


def _head(path: Path, size: int = 4096) -> bytes:
    try:
        with path.open("rb") as fh:
            return fh.read(size)
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", str(path)) from None


def find_format(path, format: str | None = None, *, for_writing: bool = False,
                registry: Registry | None = None) -> Format:
    """The format of ``path``: by name, else by extension confirmed by content, else by content.

    Parameters
    ----------
    path : str or os.PathLike
        The file (for reading, its first bytes are read to confirm or find the format).
    format : str, optional
        A format's name, which wins.
    for_writing : bool, keyword-only
        Pick a format that writes, by name or extension only.
    registry : Registry, optional
        Where to look formats up (default: the process's default registry, with every plug-in).

    Returns
    -------
    Format

    Raises
    ------
    ParameterError
        An unknown format name, or no writer for the extension.
    FormatError
        An empty file, or content that is no known format (or not the one its extension says).
    """
    path = Path(path)
    known = formats(registry)
    if format is not None:
        found = next((f for f in known if f.name == format.lower()), None)
        if found is None:
            raise ParameterError(f"unknown format {format!r}; known: {sorted(f.name for f in known)}")
        return found
    ext = path.suffix.lower()
    by_ext = [f for f in known if ext in f.extensions]
    if for_writing:
        by_ext = [f for f in by_ext if f.writer is not None]
        if not by_ext:
            raise ParameterError(f"no writer for extension {ext!r}; writable: "
                                 f"{sorted(e for f in known if f.writer for e in f.extensions)}")
        return by_ext[0]
    head = _head(path)
    if not head:
        raise FormatError("file is empty (0 bytes)", str(path), offset=0)
    for f in by_ext:
        if f.sniff is None or f.sniff(head):
            return f
    for f in known:
        if f.sniff is not None and f.sniff(head):
            return f
    if by_ext:
        raise FormatError(f"has the extension {ext!r} but its content is not {by_ext[0].name.upper()} "
                          f"(starts with {head[:16]!r})", str(path), offset=0)
    raise FormatError(f"unknown format (extension {ext!r}, starts with {head[:16]!r})", str(path), offset=0)


def _load_parts(fmt: Format, path: str, opts: dict, up_axis: str | None = None) -> dict:
    """The parts of a lazy recording, read by ``fmt`` itself (not looked up by name: a Dask
    worker or a fresh process that unpickles the recording has no format table filled)."""
    rec = _settle_up_axis(fmt.reader(path, **opts), up_axis)
    return {"motion": rec.motion, "markers": rec.markers, "analogs": rec.analogs,
            "events": rec.events, "channels": rec.channels, "metadata": rec.metadata}


def _settle_up_axis(rec: Recording, up_axis: str | None) -> Recording:
    """The user's ``up_axis`` on the recording and its parts (source ``"user"``); without one, a
    :class:`FormatWarning` when the markers stand along another axis than the format's convention
    says (a TRC written in a Z-up lab: OpenSim would draw it lying too)."""
    markers = rec.markers
    if up_axis is not None:
        rec.metadata.update(up_axis=up_axis, up_axis_source="user")
        for part in (rec.motion, markers):
            if part is not None:
                part.up_axis = up_axis
    elif rec.metadata.get("up_axis_source") == "convention" and markers is not None and markers.n_frames:
        said = rec.metadata.get("up_axis")
        seen = contradicted(markers.positions, said, markers.labels) if said else None
        if seen is not None:
            warnings.warn(FormatWarning(
                f"{rec.path}: {rec.format.upper()} files are {said.upper()}-up by convention, but these markers "
                f"stand along {seen.upper()} like a person's; if the file was written in a {seen.upper()}-up lab, "
                f"read it with up_axis={seen!r}"), stacklevel=3)
    return rec


def read(path_or_url, format: str | None = None, *, lazy: bool = False, cache_dir=None,
         up_axis: str | None = None, registry: Registry | None = None, **opts) -> Recording:
    """Read a motion file (local path or fsspec URL) into a :class:`Recording`.

    Parameters
    ----------
    path_or_url : str or path-like
    format : str, optional
        Force a format by name instead of detecting it.
    lazy : bool
        Read only the header now; parse the samples on first access.
    cache_dir : path, optional
        Cache folder for remote URLs (see :func:`mocapflow.io.sources.fetch`).
    up_axis : {"x", "y", "z"}, optional
        The lab frame's vertical axis when you know better than the file (source ``"user"``):
        it replaces what the reader took from the file, the format's convention or the data.
        Nothing is rotated (for that, :meth:`Recording.reoriented`).
    registry : Registry, optional
        Where to look formats up (default: the process's default registry, with every plug-in).
    **opts
        Passed to the format's reader.

    Returns
    -------
    Recording
        ``markers``, ``analogs``, ``motion``, ``channels`` and ``events`` as the file holds them (the
        others ``None`` or empty), in the file's units; ``metadata`` holds the header (``rate`` in Hz,
        ``path``, ``format``...).

    Raises
    ------
    FormatError
        A file that cannot be read, with the line or byte offset.
    ParameterError
        An unknown format or ``up_axis``.
    """
    from mocapflow.io.sources import fetch

    up_axis = None if up_axis is None else check_up_axis(up_axis)
    local = fetch(path_or_url, cache_dir=cache_dir)
    fmt = find_format(local, format, registry=registry)
    if fmt.reader is None:
        raise ParameterError(f"format {fmt.name!r} has no reader")
    if lazy and fmt.header is not None:
        meta = dict(fmt.header(str(local)))
        meta.setdefault("format", fmt.name)
        meta["path"] = str(local)
        if str(path_or_url) != str(local):
            meta["url"] = str(path_or_url)
        if up_axis is not None:
            meta.update(up_axis=up_axis, up_axis_source="user")
        return Recording(metadata=meta, loader=functools.partial(_load_parts, fmt, str(local), opts, up_axis))
    rec = _settle_up_axis(fmt.reader(str(local), **opts), up_axis)
    if str(path_or_url) != str(local):
        rec.metadata["url"] = str(path_or_url)
    return rec


def open(path_or_url, format: str | None = None, **opts) -> Recording:  # noqa: A001
    """Lazy :func:`read`: the header now, the samples on first access.

    Parameters
    ----------
    path_or_url : str or os.PathLike
        A local path or an fsspec URL.
    format : str, optional
        Force a format by name instead of detecting it.
    **opts
        As for :func:`read`.

    Returns
    -------
    Recording
    """
    return read(path_or_url, format, lazy=True, **opts)


def reference(path_or_url, format: str | None = None, *, up_axis: str | None = None) -> Recording:
    """A recording that only names its file: nothing is opened here; the header and samples are read
    (a URL fetched) by the process that first touches them, as :func:`read` would.

    What a dataset source emits, so that the reading happens on the worker that runs the first job
    of the item. ``metadata`` has ``path`` or ``url``, ``name`` and, when the extension says it, ``format``.

    Parameters
    ----------
    path_or_url : str or os.PathLike
        A local path or an fsspec URL.
    format : str, optional
        Force a format by name instead of detecting it.
    up_axis : {"x", "y", "z"}, optional, keyword-only
        As for :func:`read`.

    Returns
    -------
    Recording
        Not loaded (``loaded`` is false).

    Examples
    --------
    >>> rec = reference("s3://lab/walks/trial01.c3d")
    >>> rec.loaded, rec.metadata["format"], rec.metadata["name"]
    (False, 'c3d', 'trial01')
    """
    from mocapflow.io.sources import is_url

    text = str(path_or_url)
    up_axis = None if up_axis is None else check_up_axis(up_axis)
    suffix = Path(text.split("?", 1)[0]).suffix.lower()
    meta = {"url" if is_url(text) else "path": text, "name": Path(text.split("?", 1)[0]).stem}
    named = format or next((f.name for f in formats() if suffix in f.extensions), None)
    if named is not None:
        meta["format"] = named
    if up_axis is not None:
        meta.update(up_axis=up_axis, up_axis_source="user")
    return Recording(metadata=meta, loader=functools.partial(_read_parts, text, format, up_axis))


def _read_parts(path_or_url: str, format: str | None, up_axis: str | None) -> dict:
    """The parts of a :func:`reference`, read where it is first touched (formats looked up by name there)."""
    rec = read(path_or_url, format, up_axis=up_axis)
    return {"motion": rec.motion, "markers": rec.markers, "analogs": rec.analogs, "events": rec.events,
            "channels": rec.channels, "metadata": rec.metadata}


def open_header(path_or_url, format: str | None = None, *, registry: Registry | None = None) -> dict:
    """The metadata of a file without its samples.

    Parameters
    ----------
    path_or_url : str or os.PathLike
        A local path or an fsspec URL.
    format : str, optional
        Force a format by name instead of detecting it.
    registry : Registry, optional
        Where to look formats up (default: the process's default registry, with every plug-in).

    Returns
    -------
    dict
        The recording's ``metadata``.
    """
    return read(path_or_url, format, lazy=True, registry=registry).metadata


def write(recording, path, format: str | None = None, *, registry: Registry | None = None, **opts) -> None:
    """Write ``recording`` to ``path`` (format from the extension or ``format``), atomically.

    Parameters
    ----------
    recording : Recording
        What to write.
    path : str or os.PathLike
        The file; its extension chooses the format (``.c3d``, ``.trc``, ``.mot``, ``.csv``, ``.bvh``...).
    format : str, optional
        A format name, instead of the extension's.
    registry : Registry, optional
        Where formats are looked up (default: the process's).
    **opts
        Passed to the format's writer.

    Raises
    ------
    ParameterError
        An unknown format, or one that has no writer.
    """
    fmt = find_format(path, format, for_writing=True, registry=registry)
    if fmt.writer is None:
        raise ParameterError(f"format {fmt.name!r} has no writer")
    fmt.writer(recording, str(path), **opts)


BUILTIN_MODULES = ("bvh", "c3d", "opensim", "amc", "csv", "mfc")
"""The modules of :mod:`mocapflow.io` whose ``FORMATS`` are the built-in formats, in lookup order."""


def register_builtins(registry: Registry) -> None:
    """Register the built-in formats into ``registry`` (their modules imported on the way).

    Parameters
    ----------
    registry : Registry
        Where to register them.
    """
    for modname in BUILTIN_MODULES:
        for fmt in importlib.import_module(f"mocapflow.io.{modname}").FORMATS:
            registry.register("format", fmt.name, fmt, origin="mocapflow")
