"""Damaged text files: every reader answers with a result or a FormatError, nothing else.

(C3D damage is tested in test_io_c3d.py; ezc3d runs native code, so its fuzzing was done
out of process while developing, and the crashes found became structural checks.)
"""

from __future__ import annotations

import warnings

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import mocapflow.io as mio
from mocapflow import samples
from mocapflow.errors import FormatError

TEXT_SAMPLES = ["bvh/cmu_12_01_walk.bvh", "opensim/pyomeca_markers.trc", "opensim/pyomeca_inverse_kin.mot",
                "amc/cmu_02_01.amc", "amc/cmu_02.asf"]
_CACHE: dict[str, bytes] = {}


def _src(name: str) -> bytes:
    if name not in _CACHE:
        data = samples.path(name).read_bytes()
        _CACHE[name] = data[:60000]  # the head is where the structure is; keeps the test fast
    return _CACHE[name]


def _read(tmp, name, data):
    p = tmp / name.split("/")[-1]
    p.write_bytes(data)
    if name.endswith(".amc"):
        (tmp / "cmu_02.asf").write_bytes(samples.path("amc/cmu_02.asf").read_bytes())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            mio.read(p, format=name.rsplit(".", 1)[-1])
        except FormatError as exc:
            assert exc.path == str(p) or str(p) in str(exc) or exc.path.endswith(".asf")
            assert exc.line is not None or exc.offset is not None or "no " in exc.message


@pytest.mark.parametrize("name", TEXT_SAMPLES)
@given(data=st.data())
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_truncated_or_corrupted_text_files(tmp_path, name, data):
    src = bytearray(_src(name))
    kind = data.draw(st.sampled_from(["cut", "flip", "delete"]))
    if kind == "cut":
        src = src[:data.draw(st.integers(0, len(src)))]
    elif kind == "flip":
        for _ in range(data.draw(st.integers(1, 4))):
            i = data.draw(st.integers(0, len(src) - 1))
            src[i] = data.draw(st.sampled_from(list(b"{}-.e:x \t\n\r,0#")))
    else:
        i = data.draw(st.integers(0, len(src) - 1))
        del src[i:i + data.draw(st.integers(1, 200))]
    _read(tmp_path, name, bytes(src))
