"""Every recording in ../shared/data outside edge/ against the figures of its MANIFEST.md row.

The MANIFEST is parsed here, so a file added to it is checked without editing this test.
"""

from __future__ import annotations

import os
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import mocapflow.io as mio

SHARED = Path(os.environ.get("MOCAPFLOW_SHARED_DATA", Path(__file__).resolve().parents[1].parent / "shared" / "data"))


def manifest_rows(root: Path) -> list[tuple[str, str, str]]:
    """(file, format, parsed-figures) for each table row of MANIFEST.md."""
    path = root / "MANIFEST.md"
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        if not line.startswith("| `"):
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        name = re.match(r"`([^`]+)`", cells[0]).group(1)
        rows.append((name, cells[1], cells[3]))
    return rows


ROWS = [r for r in manifest_rows(SHARED) if not r[0].startswith("edge/")]


def num(pattern: str, text: str) -> float:
    m = re.search(pattern, text)
    assert m, f"MANIFEST figures do not match {pattern!r}: {text[:120]}"
    return float(m.group(1))


def test_manifest_has_rows(shared_data):
    assert len(manifest_rows(shared_data)) >= 50 and len(ROWS) >= 25


@pytest.mark.parametrize("name,fmt,parsed", ROWS, ids=[r[0] for r in ROWS])
def test_file_matches_manifest(shared_data, name, fmt, parsed):
    path = shared_data / name
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the clean recordings read without any warning
        rec = mio.read(path)
    assert rec.format == fmt.lower()
    if fmt == "BVH":
        m = rec.motion
        assert m.n_joints == num(r"(\d+) joints", parsed)
        assert len(m.skeleton.end_sites) == num(r"\(\+(\d+) end sites", parsed)
        assert m.n_frames == num(r"/ (\d+) read", parsed)
        assert m.rate == pytest.approx(1.0 / num(r"Frame Time ([\d.]+)", parsed), rel=1e-12)
        assert sum(len(c) for c in m.skeleton.channels) == num(r"(\d+) ch;", parsed)
        knee = re.search(r"knee joint \['([^']+)'\]", parsed)
        if knee:
            assert knee.group(1) in m.skeleton.names
    elif fmt == "C3D":
        mk, an = rec.markers, rec.analogs
        outputs = [c.values[:, None] for c in rec.channels.values()]  # model outputs stored as points
        assert mk.n_markers + len(outputs) == rec.metadata["n_points"] == num(r"(\d+) points", parsed)
        assert mk.n_frames == num(r"(\d+) frames @", parsed)
        assert mk.rate == num(r"frames @ ([\d.]+) Hz", parsed)
        assert an.n_channels == num(r"(\d+) analog ch", parsed)
        assert an.rate == num(r"analog ch @ ([\d.]+) Hz", parsed)
        if "NaN point samples" in parsed:
            points = np.concatenate([mk.positions] + outputs, axis=1)
            assert 100 * np.isnan(points).any(axis=2).mean() == pytest.approx(num(r"([\d.]+)% NaN", parsed), abs=0.06)
    elif fmt == "ASF":
        assert rec.metadata["n_bones"] == num(r"(\d+) bones", parsed)
        assert rec.metadata["length_scale"] == num(r"'length': '([\d.]+)'", parsed)
    elif fmt == "AMC":
        assert rec.motion.n_frames == num(r"(\d+) frames", parsed)
        assert rec.motion.n_joints - 1 - 1 == num(r"(\d+) bone lines/frame", parsed)  # root + 28 bones (the hip joints have no dofs)
    elif fmt == "TRC":
        mk = rec.markers
        assert mk.n_markers == num(r"NumMarkers (\d+)", parsed)
        assert mk.n_frames == num(r"NumFrames (\d+)", parsed)
        assert mk.rate == num(r"DataRate ([\d.]+) Hz", parsed)
        assert mk.unit == re.search(r"Units (\w+)", parsed).group(1)
    elif fmt == "MOT":
        assert len(rec.channels) + 1 == num(r"(\d+) columns", parsed)
        assert rec.metadata["n_frames"] == num(r"(\d+) rows", parsed)
        ch = next(iter(rec.channels.values()))
        assert ch.rate == pytest.approx(num(r"~([\d.]+) Hz", parsed))
        assert ch.start == pytest.approx(num(r"t ([\d.]+)-", parsed))
        for knee in re.findall(r"'(knee_angle_\w)'", parsed):
            assert knee in rec.channels
    elif fmt == "CSV":
        mk = rec.markers
        assert mk.n_frames == num(r"(\d+) numeric rows", parsed)
        assert 2 + 3 * mk.n_markers == num(r"(\d+) fields per line", parsed)
    else:  # pragma: no cover - a new format in the MANIFEST
        pytest.fail(f"no check for format {fmt}")
    assert np.isfinite(rec.metadata.get("rate") or 1.0)
