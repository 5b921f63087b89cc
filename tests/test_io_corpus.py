"""Every real recording in ../shared/data and every small file of tests/corpus, read as its lab's tools read it.

A file that a reference tool reads (``tests/corpus/README.md`` names the tool for
each small file; for the real recordings it is the tool of their format below)
must read without a :class:`FormatError`, give samples, and say which way is up.
Only the files in :data:`REFUSED` (broken for every tool) may be refused, and
they must be, with a message naming the file. ``tests/corpus/regressions`` holds
fuzzer findings (broken on purpose) and is replayed by ``test_fuzz_regressions.py``.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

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
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mio.FormatWarning)  # quirks are reported, not refused
        try:
            rec = mio.read(path)
        except FormatError as exc:
            pytest.fail(f"{REFERENCE[path.suffix.lower()]} reads {name}, mocapflow refuses it: {exc}")
    parts = [rec.motion, rec.markers, rec.analogs]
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
