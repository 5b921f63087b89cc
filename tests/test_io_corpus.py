"""Every real recording in ../shared/data and every small file of tests/corpus, read as its lab's tools read it.

A file that a reference tool reads (``tests/corpus/README.md`` names the tool for
each small file; for the real recordings it is the tool of their format below)
must read without a :class:`FormatError`, give samples, and say which way is up.
Only the files in :data:`REFUSED` (broken for every tool) may be refused, and
they must be, with a message naming the file. ``tests/corpus/regressions`` holds
fuzzer findings (broken on purpose) and is replayed by ``test_fuzz_regressions.py``.

Every public C3D file (``../shared/data`` and ``tests/corpus/c3d_public``, the test
files of BTK and ezc3d) that ezc3d 1.7 reads must give ezc3d's values: frames,
points (markers and model outputs), analog samples and header events; except the
files of :data:`EZC3D_MISREADS`, where ezc3d reads every frame shifted or
nothing, and mocapflow must then give smoother markers than ezc3d (a 99th
percentile of the frame-to-frame marker steps under a fifth of ezc3d's).
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import pytest

import mocapflow.io as mio
from mocapflow.data.axes import UP_AXES, UP_AXIS_SOURCES
from mocapflow.errors import FormatError

CORPUS = Path(__file__).resolve().parent / "corpus"
SHARED = Path(os.environ.get("MOCAPFLOW_SHARED_DATA", Path(__file__).resolve().parents[1].parent / "shared" / "data"))

#: The reference tool of each format: what must read every file of it that is not broken.
REFERENCE = {".bvh": "Blender's BVH importer", ".c3d": "ezc3d or BTK/Mokka", ".trc": "OpenSim", ".mot": "OpenSim",
             ".sto": "OpenSim", ".csv": "Vicon Nexus (its export)", ".asf": "Blender's Acclaim importer",
             ".amc": "Blender's Acclaim importer"}

#: Files no tool reads, relative to their root, with what the refusal must say.
REFUSED = {
    "edge/c3d/Empty.c3d": "empty",
    "edge/trc/Empty.trc": "empty",
    "edge/trc/Truncated.trc": "truncated",
    "edge/c3d/sample18_bad_parameter_section.c3d": "corrupt parameter section",  # BTK refuses it too
}

#: Files holding only what mocapflow does not read, relative to their root, with what the warning must say.
ONLY_UNREAD = {"c3d_public/ezc3d_C3DRotationExample.c3d": "21 rotations (ROTATION group)"}


def _files(root: Path, skip: tuple[str, ...] = ()) -> list[tuple[str, Path]]:
    if not root.is_dir():
        return []
    return [(f"{root.name}/{p.relative_to(root)}", p) for p in sorted(root.rglob("*"))
            if p.is_file() and p.suffix.lower() in REFERENCE and not p.relative_to(root).parts[0] in skip]


FILES = _files(SHARED) + _files(CORPUS, skip=("regressions",))


def _key(name: str) -> str:
    return name.split("/", 1)[1]


@pytest.mark.parametrize("name,path", FILES, ids=[n for n, _ in FILES])
def test_reads_as_its_reference_tool_does(name, path):
    if _key(name) in REFUSED and name.startswith("data/"):
        with pytest.raises(FormatError, match=REFUSED[_key(name)]) as err:
            mio.read(path)
        assert path.name in str(err.value)
        return
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", mio.FormatWarning)  # quirks are reported, not refused
        try:
            rec = mio.read(path)
        except FormatError as exc:
            pytest.fail(f"{REFERENCE[path.suffix.lower()]} reads {name}, mocapflow refuses it: {exc}")
    parts = [rec.motion, rec.markers, rec.analogs]
    if _key(name) in ONLY_UNREAD:  # nothing mocapflow reads, and a warning says what is left
        assert any(ONLY_UNREAD[_key(name)] in str(w.message) for w in caught), name
    else:
        assert any(p is not None for p in parts) or rec.channels or len(rec.events) or rec.n_frames == 0, \
            f"{name}: nothing read"
    assert rec.up_axis in UP_AXES, f"{name}: no up axis"
    assert rec.metadata.get("up_axis_source") in UP_AXIS_SOURCES, name
    for part in (rec.motion, rec.markers):
        if part is not None:
            assert part.up_axis == rec.up_axis, name


def test_the_corpus_is_there(shared_data):
    assert len([n for n, _ in FILES if n.startswith("data/")]) >= 50
    assert len([n for n, _ in FILES if n.startswith("corpus/")]) >= 10
    readme = (CORPUS / "README.md").read_text()
    for name, path in FILES:
        if name.startswith("corpus/"):
            assert path.name in readme, f"tests/corpus/README.md does not say which tool reads {name}"


#: Public C3D files that ezc3d 1.7 reads otherwise than BTK, with why mocapflow differs.
EZC3D_MISREADS = {
    "edge/c3d/sample28_bts_dynamic_missing_params.c3d": "no ANALOG:RATE: ezc3d reads frames without the header's "
                                                        "6 analog values, every frame shifted",
    "c3d_public/c3dorg_sample28_type1.C3D": "the same BTS quirk (6 analog values a frame)",
    "c3d_public/btk_561xxa01_anonym.C3D": "the same quirk with 18 analog values a frame",
    "c3d_public/c3dorg_sample11_evart.c3d": "the header's 17 analog samples a channel a frame, which the file's length "
                                            "holds; ezc3d counts 16 from ANALOG:RATE",
    "c3d_public/c3dorg_sample27_kyowadengyo.c3d": "the header's 11 points, which the file's length holds; ezc3d "
                                                  "takes POINT:USED's 12 and stops at 145 of 152 frames",
    "edge/c3d/sample20_phasespace_no_parameters.c3d": "no POINT parameters: ezc3d reads 0 points, BTK the header's 40",
}

#: Public C3D files ezc3d 1.7 refuses only after a long search (19 s for this one's 583 kB): not asked again.
EZC3D_SLOW_REFUSALS = {"c3d_public/c3dorg_sample22_BKINtechnologies.c3d"}

PUBLIC_C3D = [(n, p) for n, p in FILES if p.suffix.lower() == ".c3d" and
              (n.startswith("data/") or n.startswith("corpus/c3d_public/")) and _key(n) not in REFUSED]


def _ezc3d_read(path: Path):
    """ezc3d's core read of ``path``: (points (N, M, 3) NaN where missing, analogs (S, C), labels, header events),
    or None when ezc3d refuses the file."""
    import ezc3d

    try:
        core = ezc3d.ezc3d.c3d(str(path))
    except (RuntimeError, OSError, ValueError):
        return None
    params = ezc3d.c3d.Parameters(core.parameters())
    xyz = np.transpose(np.asarray(core.get_points())[:3], (2, 1, 0)).astype(float)
    res = np.asarray(core.get_point_residuals())[0].T
    xyz[(res < 0) | (np.abs(xyz) >= 9999999).any(axis=2)] = np.nan
    labels, k = [], 1
    while "LABELS" + (str(k) if k > 1 else "") in params["POINT"]:
        labels += [str(v).strip() for v in params["POINT"]["LABELS" + (str(k) if k > 1 else "")]["value"]]
        k += 1
    header = core.header()
    events = [(header.eventsTime(i), header.eventsLabel(i).strip()) for i in range(header.nbEvents())]
    return xyz, np.asarray(core.get_analogs())[0].T, labels[:xyz.shape[1]], events


def _all_points(rec, labels: list[str]) -> np.ndarray:
    """mocapflow's markers and model outputs put back in the file's point order, ``(N, M, 3)``."""
    first = {}
    for i, label in enumerate(labels):
        first.setdefault(label, i)
    outputs = {first[name]: name for names in rec.metadata.get("model_outputs", {}).values() for name in names}
    out = np.full((rec.metadata["n_frames"], len(labels), 3), np.nan)
    for i, name in outputs.items():
        out[:, i] = rec.channels[name].values
    keep = [i for i in range(len(labels)) if i not in outputs]
    if keep:
        out[:, keep] = rec.markers.positions
    return out


def _large_step(xyz: np.ndarray) -> float:
    """The 99th percentile of the frame-to-frame marker steps (a shifted read jumps by metres)."""
    steps = np.linalg.norm(np.diff(xyz, axis=0), axis=2)
    return float(np.percentile(steps[np.isfinite(steps)], 99))


@pytest.mark.parametrize("name,path", PUBLIC_C3D, ids=[n for n, _ in PUBLIC_C3D])
def test_public_c3d_gives_ezc3d_values(name, path):
    ez = None if _key(name) in EZC3D_SLOW_REFUSALS else _ezc3d_read(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mio.FormatWarning)
        rec = mio.read(path)
    if ez is None:  # (SGI/MIPS files, and the quirks ezc3d refuses: tests/test_io_c3d_peers.py has BTK's figures)
        return
    xyz, analogs, labels, events = ez
    if _key(name) in EZC3D_MISREADS:
        mine = rec.markers.positions
        assert mine.shape != xyz.shape or not np.array_equal(mine, xyz, equal_nan=True), \
            f"{name} is listed as misread by ezc3d, but reads the same"
        if xyz.shape[1] and xyz.shape[0] > 1:
            assert _large_step(mine) < 0.2 * _large_step(xyz), name
        return
    mine = _all_points(rec, labels) if labels else np.zeros((rec.metadata["n_frames"], 0, 3))
    np.testing.assert_array_equal(mine, xyz, err_msg=name)
    if rec.analogs is None:
        assert analogs.size == 0, name
    else:
        np.testing.assert_array_equal(rec.analogs.values, analogs, err_msg=name)
    if "header_events" in rec.metadata:
        assert [(e["time"], e["label"]) for e in rec.metadata["header_events"]] == events, name


def test_the_public_c3d_corpus_is_there(shared_data):
    names = [n for n, _ in PUBLIC_C3D]
    assert len(names) >= 43
    assert len([n for n in names if n.startswith("corpus/c3d_public/")]) >= 24
    for name in EZC3D_MISREADS:
        assert any(_key(n) == name for n in names), name
