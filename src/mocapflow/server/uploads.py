"""Uploads: a researcher's own files sent from the browser into the workspace's ``data/uploads/``.

``PUT /api/uploads/<relative path>`` carries one file as its raw body (one file per request, so the
per-request limit is the per-file limit, :data:`MAX_UPLOAD` bytes). The body is streamed into a
hidden temporary file beside the target and renamed onto it once complete and flushed
(:func:`mocapflow.atomic.atomic_write`): a refused, cancelled or truncated upload leaves nothing, and
two uploads of one name at once end as one of them, whole. Each part of the path is a file name:
characters that no file system takes (``<>:"|?*``, control characters) become ``_``; ``..``,
absolute paths, backslashes, hidden names (``.x``) and names longer than 255 bytes are refused, as
is a target whose real path (symlinks followed) leaves ``data/uploads/``.
"""

from __future__ import annotations

import contextlib
import re
import unicodedata
from pathlib import Path, PurePosixPath

from fastapi import APIRouter, Request
from starlette.concurrency import run_in_threadpool
from starlette.requests import ClientDisconnect

from mocapflow.atomic import atomic_write
from mocapflow.server.errors import ApiError
from mocapflow.server.security import confine

__all__ = ["router", "UPLOADS", "MAX_UPLOAD", "PREFIX", "upload_target", "clean_part"]

UPLOADS = "data/uploads"
"""The workspace folder uploads go to."""

MAX_UPLOAD = 512 * 2 ** 20
"""The largest file (and request body) an upload may have, in bytes; beyond it, 413."""

PREFIX = "/api/uploads/"
"""The path of the upload route, whose bodies the :class:`~mocapflow.server.security.Guard` streams."""

_BATCH = 2 ** 20
"""Bytes received before they are written, in one call in a worker thread (a call per 64 KiB chunk the
server receives wrote 80-100 MiB/s in process, batches of 1 MiB 110-170 MiB/s, on a loaded 2-core machine)."""

_UNSAFE = re.compile(r'[\x00-\x1f\x7f<>:"|?*]')

router = APIRouter()


def clean_part(part: str) -> str:
    """One path part as a file name: NFC, unsafe characters as ``_``; 403 for ``.``/``..``/hidden/too long.

    Parameters
    ----------
    part : str
        One part of an upload's relative path.

    Returns
    -------
    str

    Raises
    ------
    ApiError
        403: empty, ``.``, ``..``, hidden (leading ``.``) or longer than 255 bytes in UTF-8.
    """
    name = _UNSAFE.sub("_", unicodedata.normalize("NFC", part)).strip()
    if name in ("", ".", ".."):
        raise ApiError(403, f"bad file name {part!r}")
    if name.startswith("."):
        raise ApiError(403, f"hidden file name {part!r} refused")
    if len(name.encode("utf-8")) > 255:
        raise ApiError(403, f"file name {part[:40]!r}... longer than 255 bytes")
    return name


def upload_target(root: Path, rel: str) -> tuple[Path, str]:
    """The real path and workspace-relative name an upload named ``rel`` goes to, under ``data/uploads/``.

    403 for traversal (``..``, absolute, backslash, NUL, a symlink leading out of the folder) and bad names.

    Parameters
    ----------
    root : pathlib.Path
        The workspace folder.
    rel : str
        The upload's path inside ``data/uploads/``, ``/`` between folders.

    Returns
    -------
    target : pathlib.Path
        The file to write (resolved).
    name : str
        Its workspace-relative POSIX path, ``data/uploads/...``.

    Raises
    ------
    ApiError
        403 for a path that is not relative, leaves the folder or has a bad part.
    """
    if not rel or "\\" in rel or "\x00" in rel or rel.startswith("/"):
        raise ApiError(403, f"upload path {rel!r} must be relative, with '/' between folders")
    pure = PurePosixPath(rel)
    if ".." in pure.parts:
        raise ApiError(403, f"upload path {rel!r} must not contain '..'")
    name = "/".join(clean_part(p) for p in pure.parts)
    base = confine(root, UPLOADS)
    target = confine(root, f"{UPLOADS}/{name}")
    if not target.is_relative_to(base) or target == base:
        raise ApiError(403, f"upload path {rel!r} leaves {UPLOADS}/")
    return target, f"{UPLOADS}/{name}"


async def _receive_into(request: Request, target: Path, limit: int) -> int:
    """Stream the body into a temporary file renamed onto ``target`` when complete; the bytes written."""
    declared = request.headers.get("content-length")
    writer = atomic_write(target, "wb")
    try:
        fh = await run_in_threadpool(writer.__enter__)
    except OSError as exc:
        raise ApiError(409, f"cannot write {target.name!r}: {exc.strerror or exc}") from None
    size, pending = 0, bytearray()
    try:
        async for chunk in request.stream():
            size += len(chunk)
            if size > limit:
                raise ApiError(413, f"upload above {limit} bytes")
            pending += chunk
            if len(pending) >= _BATCH:
                await run_in_threadpool(fh.write, bytes(pending))
                pending.clear()
        await run_in_threadpool(fh.write, bytes(pending))
        if declared is not None and size != int(declared):
            raise ApiError(400, f"upload truncated: {size} of {declared} bytes")
    except BaseException as exc:  # the temporary file goes, on the spot (a cancelled task cannot await)
        with contextlib.suppress(OSError):  # closing it may fail again (a full disk): it is removed all the same
            writer.__exit__(type(exc), exc, exc.__traceback__)
        if isinstance(exc, ClientDisconnect):
            raise ApiError(400, f"upload truncated: the client left after {size} bytes") from None
        if isinstance(exc, OSError):  # a full disk
            raise ApiError(409, f"cannot write {target.name!r}: {exc.strerror or exc}") from None
        raise
    try:
        await run_in_threadpool(writer.__exit__, None, None, None)  # flush, fsync, rename
    except OSError as exc:
        raise ApiError(409, f"cannot write {target.name!r}: {exc.strerror or exc}") from None
    return size


@router.put(PREFIX + "{path:path}")
async def put_upload(request: Request, path: str) -> dict:
    """Store the body as ``data/uploads/<path>`` (replacing a file of that name); its name and size."""
    root: Path = request.app.state.workspace
    target, name = upload_target(root, path)
    if target.is_dir():
        raise ApiError(409, f"{name!r} is a folder")
    replaced = target.exists()
    size = await _receive_into(request, target, request.app.state.max_upload)
    return {"path": name, "size": size, "replaced": replaced}
