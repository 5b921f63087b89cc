"""Replay every input that ever failed a fuzzer: each must now end in a Recording or a FormatError.

The inputs live gzip-compressed in ``tests/corpus/regressions/<format>/`` with a
JSON note (what failed, the seed file, the mutations, the fix). They are read out
of process (``fuzz/runner.py``), since some of them used to crash ezc3d with a
segfault; an AMC is read with the ASF stored beside it.
"""

from __future__ import annotations

import gzip
import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CORPUS = REPO / "tests" / "corpus" / "regressions"
sys.path.insert(0, str(REPO / "fuzz"))

import runner  # noqa: E402

CASES = sorted(CORPUS.glob("*/*.gz"))


def test_corpus_is_documented():
    assert CASES, "the regression corpus is empty"
    for gz in CASES:
        note = gz.with_name(gz.name[:-3] + ".json")
        assert note.exists(), f"{gz.name} has no JSON note"
        info = json.loads(note.read_text())
        assert info["outcome"] not in runner.GOOD and info.get("source") and info.get("fixed_by"), gz.name
        if gz.parent.name == "amc":
            assert (gz.parent / info["asf"]).exists(), f"{gz.name}: its ASF {info['asf']} is missing"


def test_replay_regressions(tmp_path):
    items = []
    for k, gz in enumerate(CASES):
        fmt = gz.parent.name
        name = gz.name[:-3]
        if fmt == "amc":
            info = json.loads(gz.with_name(name + ".json").read_text())
            folder = tmp_path / f"amc{k}"
            folder.mkdir()
            asf = gz.parent / info["asf"]
            (folder / asf.name).write_bytes(asf.read_bytes())
            p = folder / f"{asf.stem}_{k}.amc"  # found beside it as <subject>.asf
        else:
            p = tmp_path / name
        p.write_bytes(gzip.decompress(gz.read_bytes()))
        items.append((fmt, p))
    results = runner.read_many(items)
    bad = [(gz.parent.name + "/" + gz.name, r) for gz, r in zip(CASES, results) if r["outcome"] not in runner.GOOD]
    assert not bad, "regressions fail again:\n" + "\n".join(f"{n}: {json.dumps(r)[:600]}" for n, r in bad)
    for r in results:
        assert r["seconds"] < 5.0, r
        assert not r.get("unlocated"), r  # a FormatError names a line or a byte offset


@pytest.mark.parametrize("fmt", sorted({p.parent.name for p in CASES}))
def test_every_format_folder_has_inputs(fmt):
    assert list((CORPUS / fmt).glob("*.gz"))
