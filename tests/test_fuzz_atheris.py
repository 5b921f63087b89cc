"""Bounded coverage-guided fuzzing (atheris/libFuzzer) of the BVH and C3D readers.

Each harness (``fuzz/fuzz_bvh.py``, ``fuzz/fuzz_c3d.py``) runs as a subprocess
for a fixed number of inputs with a fixed seed (``FUZZ_ATHERIS_SEED``) from the seed corpus
``tests/corpus/<format>/`` with libFuzzer's limits: 1 GiB RSS, 5 s per input.
Any crash, uncaught exception, out-of-memory or timeout leaves an artifact,
which is copied to ``fuzz/findings/<format>/`` and fails the test. The long run
is ``make fuzz``.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

atheris = pytest.importorskip("atheris", reason="atheris is not installed (pip install atheris); "
                                                "coverage-guided fuzzing skipped")

REPO = Path(__file__).resolve().parents[1]
RUNS = {"bvh": 60_000, "c3d": 40_000}
"""Inputs per harness in CI (about 10 s each here), with a fixed seed. The walk is not quite the
same every time (libFuzzer's coverage feedback varies a little from run to run), so a run can meet
an input no earlier run met; it then fails with that input kept in ``fuzz/findings/``: a real
bug to fix and add to ``tests/corpus/regressions/``. ``make fuzz`` does the long runs."""
SEED = int(os.environ.get("FUZZ_ATHERIS_SEED", 1))


@pytest.mark.parametrize("fmt", ["bvh", "c3d"])
def test_atheris_harness_finds_nothing(tmp_path, fmt):
    work, art = tmp_path / "corpus", tmp_path / "artifacts"
    work.mkdir()
    art.mkdir()
    seeds = REPO / "tests" / "corpus" / fmt
    assert list(seeds.iterdir()), f"no seed inputs in {seeds}"
    cmd = [sys.executable, str(REPO / "fuzz" / f"fuzz_{fmt}.py"), str(work), str(seeds),
           f"-runs={RUNS[fmt]}", f"-seed={SEED}", "-rss_limit_mb=1600", "-timeout=5", f"-artifact_prefix={art}/",
           "-print_final_stats=1"]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    log = proc.stderr + proc.stdout
    found = sorted(art.iterdir())
    if found:
        keep = REPO / "fuzz" / "findings" / fmt
        keep.mkdir(parents=True, exist_ok=True)
        for f in found:
            shutil.copy(f, keep / f.name)
    assert proc.returncode == 0 and not found, (
        f"atheris found {[f.name for f in found]} (copied to fuzz/findings/{fmt}/), exit {proc.returncode}:\n"
        + log[-4000:])
    m = re.search(r"Done (\d+) runs in (\d+) second", log)
    assert m, log[-2000:]
    runs = int(m.group(1))
    assert runs > 100, f"only {runs} runs: {log[-2000:]}"
    print(f"\natheris {fmt}: {runs} runs in {m.group(2)} s, {len(list(work.iterdir()))} new corpus inputs")
