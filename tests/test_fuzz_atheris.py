"""The atheris (libFuzzer) harnesses of the BVH and C3D readers, replayed on their corpora.

Each harness (``fuzz/fuzz_bvh.py``, ``fuzz/fuzz_c3d.py``) runs as a subprocess with
``-runs=0``: libFuzzer executes every input of the seed corpus ``tests/corpus/<format>/``
once (for C3D also the public files of ``tests/corpus/c3d_public/``) under the campaign's
limits (1600 MB RSS, 5 s per input) and stops. The outcome is the same on every run: a
crash, an uncaught exception, an out-of-memory or a timeout fails the test with the
input named. The coverage-guided campaigns, whose walk differs from run to run, are
``make fuzz``; what they find is kept in ``tests/corpus/regressions/`` and replayed by
``test_fuzz_regressions.py``.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

atheris = pytest.importorskip("atheris", reason="atheris is not installed (pip install atheris); "
                                                "the libFuzzer harnesses are not replayed")

REPO = Path(__file__).resolve().parents[1]
CORPORA = {"bvh": ["bvh"], "c3d": ["c3d", "c3d_public"]}


@pytest.mark.parametrize("fmt", sorted(CORPORA))
def test_atheris_harness_replays_its_corpus(tmp_path, fmt):
    dirs = [REPO / "tests" / "corpus" / d for d in CORPORA[fmt]]
    inputs = [p for d in dirs for p in d.iterdir()]  # licence texts too: inputs the reader must refuse
    work = tmp_path / "work"  # libFuzzer's output corpus: empty, as -runs=0 adds nothing
    work.mkdir()
    cmd = [sys.executable, str(REPO / "fuzz" / f"fuzz_{fmt}.py"), str(work), *map(str, dirs), "-runs=0",
           "-rss_limit_mb=1600", "-timeout=5", f"-artifact_prefix={tmp_path}/", "-print_final_stats=1"]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    log = proc.stderr + proc.stdout
    found = sorted(p.name for p in tmp_path.iterdir() if p.name != "work")
    assert proc.returncode == 0 and not found, f"the {fmt} harness failed ({found}), exit {proc.returncode}:\n{log[-4000:]}"
    assert f"seed corpus: files: {len(inputs)} " in log, log[-2000:]
    executed = re.search(r"number_of_executed_units: (\d+)", log)
    assert executed and int(executed.group(1)) >= len(inputs), log[-2000:]
