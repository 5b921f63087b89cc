"""Mutation campaign over the real files: mutate, read out of process, keep what fails.

    python fuzz/campaign.py --seconds 600 [--formats bvh,c3d] [--findings DIR] [--seed N]

Every seed file (``../shared/data/**`` and the bundled samples) is mutated with
:mod:`mutations`, the results are read in worker subprocesses (:mod:`runner`:
1 GiB address-space limit, 5 s per file, crashes and hangs detected), and every
input whose outcome is not a Recording or a FormatError is copied to
``DIR/<format>/`` (default ``fuzz/findings/``), gzip-compressed with a JSON note
(move them to ``tests/corpus/regressions/`` once fixed). Prints the count of inputs per format.
"""

from __future__ import annotations

import argparse
import collections
import gzip
import hashlib
import json
import os
import random
import shutil
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

import mutations  # noqa: E402
import runner  # noqa: E402

SHARED = Path(os.environ.get("MOCAPFLOW_SHARED_DATA", REPO.parent / "shared" / "data"))
SAMPLES = REPO / "src" / "mocapflow" / "samples"
FORMAT_OF = {".bvh": "bvh", ".c3d": "c3d", ".trc": "trc", ".mot": "mot", ".sto": "mot", ".csv": "csv",
             ".amc": "amc", ".asf": "asf"}
TEXT_CAP = 120_000  # text seeds are cut (at a line end) to their first 120 kB: the structure is at the top


def seeds(shared: Path = SHARED) -> dict[str, list[Path]]:
    """Real files by format (the shared data when present, and the bundled samples)."""
    out: dict[str, list[Path]] = collections.defaultdict(list)
    roots = [SAMPLES] + ([shared] if shared.is_dir() else [])
    for root in roots:
        for p in sorted(root.rglob("*")):
            fmt = FORMAT_OF.get(p.suffix.lower())
            if fmt and p.is_file() and p.stat().st_size > 0:
                out[fmt].append(p)
    return dict(out)


def seed_bytes(p: Path) -> bytes:
    data = p.read_bytes()
    if p.suffix.lower() != ".c3d" and len(data) > TEXT_CAP:
        cut = data.rfind(b"\n", 0, TEXT_CAP)
        data = data[:cut + 1] if cut > 0 else data[:TEXT_CAP]
    return data


def case_path(folder: Path, fmt: str, name: str, k: int, src: Path) -> Path:
    """Where to write mutation ``k`` of ``src``; an AMC gets its ASF beside it."""
    if fmt == "amc":
        asf = _asf_for(src)
        d = folder / f"amc{k}"
        d.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(asf, d / asf.name)
        return d / (asf.stem + f"_{k}.amc")
    return folder / f"{k}_{name}"


def _asf_for(amc: Path) -> Path:
    cands = sorted(amc.parent.glob("*.asf"))
    for c in cands:
        if amc.stem.startswith(c.stem):
            return c
    return cands[0]


def _rel(p: Path) -> str:
    """``shared:<path>`` or ``samples:<path>`` for a seed file."""
    for tag, root in (("shared", SHARED), ("samples", SAMPLES)):
        try:
            return f"{tag}:{p.resolve().relative_to(root.resolve())}"
        except ValueError:
            pass
    return str(p)


def save_finding(findings: Path, fmt: str, src: Path, data: bytes, info: dict) -> Path:
    """Store a failing input gzip-compressed as ``findings/<fmt>/<stem>-<sha1>.<ext>.gz`` with a JSON note.

    An AMC is stored with the ASF it was read with (``info["asf"]``, copied beside it).
    """
    digest = hashlib.sha1(data).hexdigest()[:12]
    dest = findings / fmt / f"{src.stem}-{digest}{src.suffix.lower()}.gz"
    dest.parent.mkdir(parents=True, exist_ok=True)
    with open(dest, "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", mtime=0) as fh:
        fh.write(data)
    if fmt == "amc":
        asf = _asf_for(src)
        if not (dest.parent / asf.name).exists():
            shutil.copyfile(asf, dest.parent / asf.name)
        info["asf"] = asf.name
    dest.with_name(dest.name[:-3] + ".json").write_text(json.dumps(info, indent=1) + "\n")
    return dest


def run(seconds: float, formats: list[str] | None, findings: Path, seed: int, batch: int = 150,
        verbose: bool = True) -> dict:
    rng = random.Random(seed)
    by_fmt = seeds()
    if formats:
        by_fmt = {f: v for f, v in by_fmt.items() if f in formats}
    cache = {p: seed_bytes(p) for ps in by_fmt.values() for p in ps}
    counts: collections.Counter = collections.Counter()
    outcomes: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    found = []
    t_end = time.monotonic() + seconds
    t0 = time.monotonic()
    while time.monotonic() < t_end:
        with tempfile.TemporaryDirectory(prefix="mocapflow-fuzz-") as tmp:
            folder = Path(tmp)
            items, meta = [], []
            for k in range(batch):
                fmt = rng.choice(sorted(by_fmt))
                src = rng.choice(by_fmt[fmt])
                data, ops = mutations.mutate(cache[src], rng, binary=(fmt == "c3d"))
                p = case_path(folder, fmt, src.name, k, src)
                p.write_bytes(data)
                items.append((fmt, p))
                meta.append((fmt, src, ops, data))
            results = runner.read_many(items)
            for (fmt, src, ops, data), r in zip(meta, results):
                counts[fmt] += 1
                outcomes[fmt][r["outcome"]] += 1
                if r["outcome"] not in runner.GOOD:
                    info = {k: r.get(k) for k in ("outcome", "type", "msg", "signal", "seconds")}
                    info.update(source=_rel(src), mutations=ops, found_by="fuzz/campaign.py", seed=seed)
                    dest = save_finding(findings, fmt, src, data, info)
                    found.append((str(dest), info))
                    if verbose:
                        print("FINDING", dest, json.dumps(info)[:400], flush=True)
    summary = {"seconds": round(time.monotonic() - t0, 1), "inputs": dict(counts),
               "outcomes": {f: dict(c) for f, c in outcomes.items()}, "findings": len(found)}
    if verbose:
        print(json.dumps(summary, indent=1))
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60)
    ap.add_argument("--formats", default="")
    ap.add_argument("--findings", default=str(HERE / "findings"))
    ap.add_argument("--seed", type=int, default=int(time.time()))
    ap.add_argument("--batch", type=int, default=150)
    a = ap.parse_args(argv)
    summary = run(a.seconds, [f for f in a.formats.split(",") if f] or None, Path(a.findings), a.seed, a.batch)
    return 1 if summary["findings"] else 0


if __name__ == "__main__":
    sys.exit(main())
