"""Kill a real process while it saves: the target is always a complete old or new version.

A child process saves the same target over and over (version k, k+1, ...) and
prints each version once its save returned; the test SIGKILLs it at a random
moment (every other round: just after the temporary file appears, so inside the
write itself), then checks that the target is complete and equal to the last printed
version or the next one (the rename happened, the print did not), never a
partial file. Three writers: raw bytes through ``mocapflow.atomic.atomic_write``
(16 MB, written in 256 kB chunks), a large graph through ``mocapflow.flow.save``
(~4 MB of JSON), and a BVH through ``mocapflow.io.write`` (a 31-joint motion of
3000 frames, ~6 MB).

Leftovers: a SIGKILL gives the writer no chance to clean up, so a temporary file
``.<name>.<random>.<ext>.tmp.<ext>`` may remain beside the target (it is never
renamed onto it); these are the only other files allowed in the folder.
"""

from __future__ import annotations

import fnmatch
import json
import os
import random
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
KILLS = int(os.environ.get("KILL_ROUNDS", 8))

CHILD = r'''
import sys, os
mode, target, k = sys.argv[1], sys.argv[2], int(sys.argv[3])
if mode == "bytes":
    from mocapflow.atomic import atomic_write
    def payload(v):
        block = (b"%08d" % v) * 32768  # 256 kB
        return b"version %d\n" % v, block
    while True:
        head, block = payload(k)
        with atomic_write(target, "wb") as fh:
            fh.write(head)
            for _ in range(64):
                fh.write(block)
            fh.write(b"end %d\n" % k)
        print(k, flush=True)
        k += 1
elif mode == "graph":
    import mocapflow.flow as flow
    g = flow.load(sys.argv[4])
    while True:
        g.annotations = [{"text": f"version {k} note {i} " + "x" * 2000} for i in range(2000)]
        g.name = f"version {k}"
        flow.save(g, target)
        print(k, flush=True)
        k += 1
else:
    import numpy as np
    import mocapflow.io as mio
    from mocapflow.data import Motion
    src = mio.read(sys.argv[4]).motion
    reps = 3000 // src.n_frames + 1
    rot = np.concatenate([src.rotations] * reps, axis=1)[:, :3000]
    tr = {i: np.concatenate([t] * reps, axis=0)[:3000] for i, t in src.translations.items()}
    while True:
        t = {i: v.copy() for i, v in tr.items()}
        t[0][0, 0] = float(k)  # the version, in the first root x position
        mio.write(Motion(src.skeleton, rot, src.rate, translations=t), target)
        print(k, flush=True)
        k += 1
'''


def _version_of(mode: str, target: Path) -> int:
    """The version stored in ``target``, after checking that it is complete."""
    if mode == "bytes":
        data = target.read_bytes()
        head, _, rest = data.partition(b"\n")
        v = int(head.split()[1])
        expect = b"version %d\n" % v + (b"%08d" % v) * 32768 * 64 + b"end %d\n" % v
        assert data == expect, f"partial or mixed file: {len(data)} bytes, {len(expect)} expected"
        return v
    if mode == "graph":
        import mocapflow.flow as flow

        text = target.read_text(encoding="utf-8")
        doc = json.loads(text)  # a partial JSON file does not parse
        g = flow.loads(text)
        v = int(g.name.split()[1])
        assert len(doc["annotations"]) == 2000 and all(a["text"].startswith(f"version {v} ")
                                                       for a in doc["annotations"])
        return v
    import mocapflow.io as mio

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a frame-count mismatch (a cut file) would warn
        rec = mio.read(target)
    m = rec.motion
    assert m.n_frames == 3000 and m.n_joints == 31
    return int(round(m.translations[0][0, 0]))


def _leftovers(folder: Path, target: Path) -> list[str]:
    others = sorted(p.name for p in folder.iterdir() if p != target)
    stray = [n for n in others if not fnmatch.fnmatch(n, f".{target.name}.*.tmp*")]
    assert not stray, f"unexpected files beside the target: {stray}"
    return others


@pytest.mark.parametrize("mode,name", [("bytes", "data.bin"), ("graph", "big.mocapflow.json"),
                                       ("bvh", "take.bvh")])
def test_sigkill_during_save_leaves_old_or_new_version(tmp_path, mode, name):
    folder = tmp_path / "out"
    folder.mkdir()
    target = folder / name
    extra = {"graph": str(REPO / "examples" / "graphs" / "all_joints.json"),
             "bvh": str(REPO / "src" / "mocapflow" / "samples" / "bvh" / "cmu_12_01_walk.bvh")}.get(mode, "")
    rng = random.Random(f"kill-{mode}")
    version, with_tmp, periods = 0, 0, []
    for rnd in range(KILLS):
        proc = subprocess.Popen([sys.executable, "-c", CHILD, mode, str(target), str(version + 1), extra],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=dict(os.environ, OPENBLAS_NUM_THREADS="1"))
        try:
            first = proc.stdout.readline()  # wait for one complete save of this round
            assert first.strip(), proc.stderr.read()[-3000:]
            t_first = time.monotonic()
            if not periods:
                second = proc.stdout.readline()
                periods.append(time.monotonic() - t_first)
                first = second
            if rnd % 2 == 0:
                time.sleep(rng.uniform(0, 1.5 * periods[0]))  # a random moment in the next save(s)
            else:  # aim at the write itself: as soon as a temporary file appears, plus 0-5 ms
                deadline = time.monotonic() + 10
                while time.monotonic() < deadline and not any(
                        fnmatch.fnmatch(n, f".{name}.*.tmp*") for n in os.listdir(folder)):
                    time.sleep(0.0005)
                time.sleep(rng.uniform(0, 0.005))
        finally:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
        printed = [int(x) for x in [first] + proc.stdout.read().split() if str(x).strip()]
        proc.stdout.close()
        proc.stderr.close()
        assert proc.returncode == -signal.SIGKILL
        last = max(printed)
        v = _version_of(mode, target)
        assert v in (last, last + 1), f"round {rnd}: the file holds version {v}, the writer had finished {last}"
        left = _leftovers(folder, target)
        with_tmp += len(left) > 0
        for n in left:  # clean the stray temp files of this round (documented as possible after SIGKILL)
            (folder / n).unlink()
        version = v
    print(f"\n{mode}: {KILLS} SIGKILLs, each left a complete version; a temporary file remained after "
          f"{with_tmp} of them (killed mid-write); one save takes ~{periods[0]:.2f} s")
    assert with_tmp >= KILLS // 3  # enough of the kills landed inside a write
    assert version > KILLS  # the writer made progress between kills
