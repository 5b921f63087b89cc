"""Structured fuzzing of every reader: generated texts and mutated real files.

Generated (hypothesis, in process): BVH, TRC, MOT, CSV (plain and Vicon Nexus) and
ASF+AMC texts from small grammars with random channel counts and orders, names
with spaces and colons, numbers with exponents, glued numbers, LF/CRLF/CR, a BOM,
huge declared counts (``Frames: 999999999``), and, when ``damage`` is drawn,
one deliberate fault (a missing brace, a wrong channel count, a short row, a
bad token...). A clean text must parse to the generated shape; a damaged one
must give a Recording or a FormatError naming the file and a line. Every parse
is time-boxed (5 s) and the test's peak RSS must stay under 1 GiB above start.

Mutated (out of process, ``fuzz/runner.py``): every real file in
``../shared/data`` and the bundled samples, C3D included, truncated, byte-flipped,
with lines duplicated/removed/swapped and header counts edited
(``fuzz/mutations.py``); read in worker subprocesses with a 1 GiB address-space
limit and a 5 s time box, so a segfault of ezc3d, a hang or an over-allocation
is a reported failure, not a dead pytest. ``FUZZ_SEED`` changes the mutations
(default: fixed, for reproducible CI); ``FUZZ_MUTATIONS`` their number.

Inputs that fail go to ``tests/corpus/regressions/`` (see test_fuzz_regressions.py).
"""

from __future__ import annotations

import contextlib
import os
import random
import resource
import signal
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import mocapflow.io as mio
from mocapflow.data.recording import Recording
from mocapflow.errors import FormatError

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "fuzz"))

import campaign  # noqa: E402
import mutations  # noqa: E402
import runner  # noqa: E402

SETTINGS = settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", 150)), deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                           HealthCheck.data_too_large])
TIME_BOX = 5.0
RSS0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # kB
COUNTS: dict[str, int] = {}


class ParseTimeout(Exception):
    pass


@contextlib.contextmanager
def time_box(seconds: float):
    """Raise ParseTimeout after ``seconds`` (SIGALRM); restores pytest-timeout's alarm afterwards."""
    def on_alarm(signum, frame):
        raise ParseTimeout(f"parse took more than {seconds} s")

    old_handler = signal.signal(signal.SIGALRM, on_alarm)
    old_delay, _ = signal.setitimer(signal.ITIMER_REAL, seconds)
    t0 = time.monotonic()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old_handler)
        if old_delay:
            signal.setitimer(signal.ITIMER_REAL, max(old_delay - (time.monotonic() - t0), 0.001))


def read_text(tmp: Path, name: str, text: str | bytes, newline: str = "\n", **opts):
    """Write ``text`` as ``tmp/name`` and read it; returns the Recording or the FormatError."""
    fmt = name.rsplit(".", 1)[-1]
    COUNTS[fmt] = COUNTS.get(fmt, 0) + 1
    data = text if isinstance(text, bytes) else text.replace("\n", newline).encode("utf-8")
    p = tmp / name
    p.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            with time_box(TIME_BOX):
                out = mio.read(p, **opts)
        except FormatError as exc:
            assert exc.path is not None and (exc.path == str(p) or exc.path.endswith(".asf")), exc
            assert exc.line is not None or exc.offset is not None, f"FormatError without a line: {exc}"
            out = exc
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    assert peak - RSS0 < 1024 * 1024, f"peak RSS grew by {(peak - RSS0) / 1024:.0f} MiB"
    assert isinstance(out, (Recording, FormatError))
    return out


# ------------------------------------------------------------------ building blocks
NAME_CHARS = st.characters(codec="utf-8", categories=["L", "N"], include_characters=" :_-.")
names = st.text(NAME_CHARS, min_size=1, max_size=12).map(str.strip).filter(bool)
finite = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)


@st.composite
def number(draw, value=finite):
    """A number as text: plain, exponent, leading '+' or '.', trailing '.', integer."""
    x = draw(value)
    style = draw(st.sampled_from(["repr", "e", "E+", "int", "lead", "trail", "g"]))
    if style == "e":
        return f"{x:e}"
    if style == "E+":
        return f"{x:+E}"
    if style == "int":
        return str(int(x))
    if style == "lead" and abs(x) < 1:
        return (f"{x:.5f}".replace("0.", ".", 1))
    if style == "trail":
        return f"{int(x)}."
    if style == "g":
        return f"{x:.3g}"
    return repr(x)


def row_text(draw, values: list[str], sep_choices=(" ", "\t", "  ")) -> str:
    sep = draw(st.sampled_from(sep_choices))
    return sep.join(values)


newlines = st.sampled_from(["\n", "\r\n", "\r"])
HUGE_COUNTS = ["999999999", "0", "1", "18446744073709551617", "2147483648", "1e9", "-0"]


# ------------------------------------------------------------------ BVH
CHANNELS = ["Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"]


@st.composite
def bvh_text(draw):
    damage = draw(st.sampled_from([None] * 4 + ["brace", "count", "row", "token", "frames", "channel",
                                                "glued", "truncate", "name"]))
    n_joints = draw(st.integers(1, 7))
    jnames = draw(st.lists(names, min_size=n_joints, max_size=n_joints, unique=True))
    parents = [-1] + [draw(st.integers(0, i - 1)) for i in range(1, n_joints)]
    chans = []
    for i in range(n_joints):
        k = draw(st.integers(0 if i else 1, 6))
        order = draw(st.permutations(CHANNELS))[:k]
        chans.append([c.lower() if draw(st.booleans()) and i % 3 == 2 else c for c in order])
    children = {i: [j for j in range(n_joints) if parents[j] == i] for i in range(n_joints)}
    out = ["HIERARCHY"]
    brace_same_line = draw(st.booleans())
    sites = 0

    def emit(i, depth):
        nonlocal sites
        ind = draw(st.sampled_from(["\t", "  ", ""])) * depth
        kw = "ROOT" if parents[i] < 0 else "JOINT"
        out.append(f"{ind}{kw} {jnames[i]}" + (" {" if brace_same_line else ""))
        if not brace_same_line:
            out.append(f"{ind}{{")
        out.append(f"{ind}  OFFSET " + " ".join(draw(number()) for _ in range(3)))
        out.append(f"{ind}  CHANNELS {len(chans[i])} " + " ".join(chans[i]))
        for c in children[i]:
            emit(c, depth + 1)
        if not children[i] or draw(st.booleans()):
            sites += 1
            end = draw(st.sampled_from(["End Site", "End site", "EndSite", "end Site"]))
            out.append(f"{ind}  {end}")
            out.append(f"{ind}  {{")
            out.append(f"{ind}    OFFSET " + " ".join(draw(number()) for _ in range(3)))
            out.append(f"{ind}  }}")
        out.append(f"{ind}}}")

    emit(0, 0)
    nch = sum(len(c) for c in chans)
    rows = draw(st.integers(0, 12))
    frames_decl = str(rows) if damage != "frames" else draw(st.sampled_from(HUGE_COUNTS))
    out += ["MOTION", f"Frames:{draw(st.sampled_from([' ', chr(9), '']))}{frames_decl}",
            f"Frame Time: {draw(st.sampled_from(['0.0083333', '.033333', '8.3333e-3', '1', '0.01']))}"]
    for r in range(rows):
        vals = [draw(number(st.floats(-360, 360))) for _ in range(nch)]
        if damage == "glued" and vals:  # "0.0-7.5": still numbers, the regex tokenizer splits them
            vals = [v if v.startswith(("-", "+")) or k == 0 else "-" + v.lstrip("+-") for k, v in enumerate(vals)]
            out.append(" ".join(vals).replace(" -", "-"))
        else:
            out.append(row_text(draw, vals))
    lines = out
    if damage in ("row", "token") and not rows:
        damage = None  # nothing to damage
    if damage == "brace":
        k = draw(st.sampled_from([i for i, ln in enumerate(lines) if ln.strip() in ("{", "}")] or [0]))
        del lines[k]
    elif damage == "count":
        k = draw(st.sampled_from([i for i, ln in enumerate(lines) if "CHANNELS" in ln]))
        lines[k] = lines[k].replace("CHANNELS ", f"CHANNELS {draw(st.sampled_from(['7', '1', '999999999', '-1']))}"
                                    "#", 1).replace("#", " ", 1)
    elif damage == "row" and rows:
        k = len(lines) - draw(st.integers(1, rows))
        lines[k] = lines[k] + " 0.5" if draw(st.booleans()) else " ".join(lines[k].split()[:-1])
    elif damage == "token" and rows:
        k = len(lines) - draw(st.integers(1, rows))
        lines[k] = lines[k] + " 1.2.3" if draw(st.booleans()) else lines[k] + " abc"
    elif damage == "channel":
        k = draw(st.sampled_from([i for i, ln in enumerate(lines) if "CHANNELS" in ln]))
        lines[k] = lines[k] + " Wrotation"
    elif damage == "name":
        k = draw(st.sampled_from([i for i, ln in enumerate(lines) if "JOINT" in ln or "ROOT" in ln]))
        lines[k] = lines[k].split()[0]
    text = "\n".join(lines) + "\n"
    if damage == "truncate":
        text = text[:draw(st.integers(0, len(text)))]
    if draw(st.booleans()):
        text = "\ufeff" + text
    return text, damage, {"joints": n_joints, "frames": rows, "channels": nch, "sites": sites}


@SETTINGS
@given(case=bvh_text(), nl=newlines)
def test_generated_bvh(tmp_path, case, nl):
    text, damage, shape = case
    out = read_text(tmp_path, "gen.bvh", text, nl)
    if damage in (None, "glued", "frames"):
        assert isinstance(out, Recording), f"a clean BVH failed: {out}\n{text[:2000]}"
        m = out.motion
        assert (m.n_joints, m.n_frames, len(m.skeleton.end_sites)) == (shape["joints"], shape["frames"],
                                                                        shape["sites"])
        assert out.metadata["n_channels"] == shape["channels"]
        if m.n_frames:
            assert np.isfinite(m.rotations).all()
    elif damage in ("count", "channel", "token", "name"):
        assert isinstance(out, FormatError), f"damage {damage!r} was not noticed"


# ------------------------------------------------------------------ TRC
@st.composite
def trc_text(draw):
    damage = draw(st.sampled_from([None] * 4 + ["frames", "markers", "ragged", "token", "rate", "header",
                                                "wide", "truncate"]))
    delim = draw(st.sampled_from(["\t", ",", " "]))
    m = draw(st.integers(1, 6))
    mnames = draw(st.lists(names.filter(lambda s: "," not in s and " " not in s), min_size=m, max_size=m))
    if delim == " ":
        mnames = [n.replace(" ", "_") for n in mnames]
    n = draw(st.integers(1, 10))
    rate = draw(st.sampled_from(["60", "100.00", "1.2e2", "250"]))
    nframes = str(n) if damage != "frames" else draw(st.sampled_from(HUGE_COUNTS))
    nmark = str(m) if damage != "markers" else draw(st.sampled_from(HUGE_COUNTS))
    d = delim
    lines = [f"PathFileType{d}4{d}(X/Y/Z){d}gen.trc",
             d.join(["DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate",
                     "OrigDataStartFrame", "OrigNumFrames"]),
             d.join([rate if damage != "rate" else draw(st.sampled_from(["0", "-1", "nan", "inf", "1e-320", "x"])),
                     rate, nframes, nmark, draw(st.sampled_from(["mm", "m"])), rate, "1", nframes]),
             d.join(["Frame#", "Time"] + [x for nm in mnames for x in (nm, "", "")]).rstrip(d),
             d.join(["", ""] + [f"{a}{i + 1}" for i in range(m) for a in "XYZ"]),
             ""]
    for k in range(n):
        vals = [str(k + 1), repr(k / 60.0)] + [draw(number()) if draw(st.integers(0, 9)) else "" for _ in range(3 * m)]
        if delim == " ":
            vals = [v or "nan" for v in vals]
        lines.append(d.join(vals))
    if damage == "ragged":
        k = draw(st.integers(6, len(lines) - 1))
        lines[k] = d.join(lines[k].split(d)[:draw(st.integers(1, 2 + 3 * m))])
    elif damage == "token":
        k = draw(st.integers(6, len(lines) - 1))
        f = lines[k].split(d)
        f[draw(st.integers(0, len(f) - 1))] = draw(st.sampled_from(["1.2.3", "abc", "--1", "1e", "0x10"]))
        lines[k] = d.join(f)
    elif damage == "header":
        del lines[draw(st.integers(0, 4))]
    elif damage == "wide":
        k = draw(st.integers(6, len(lines) - 1))
        lines[k] += d + d.join(["1.5"] * draw(st.integers(1, 7)))
    text = "\n".join(lines) + "\n"
    if damage == "truncate":
        text = text[:draw(st.integers(0, len(text)))]
    return text, damage, {"markers": m, "frames": n}


@SETTINGS
@given(case=trc_text(), nl=newlines)
def test_generated_trc(tmp_path, case, nl):
    text, damage, shape = case
    out = read_text(tmp_path, "gen.trc", text, nl)
    if damage in (None, "frames", "markers"):
        assert isinstance(out, Recording), f"a clean TRC failed: {out}\n{text[:2000]}"
        assert (out.markers.n_markers, out.markers.n_frames) == (shape["markers"], shape["frames"])
    elif damage == "token":
        assert isinstance(out, FormatError)


# ------------------------------------------------------------------ MOT / STO
@st.composite
def mot_text(draw):
    damage = draw(st.sampled_from([None] * 4 + ["rows", "short", "token", "time", "noend", "nolabels",
                                                "truncate", "timeinf"]))
    delim = draw(st.sampled_from(["\t", ",", " "]))
    c = draw(st.integers(1, 8))
    labels = draw(st.lists(names.map(lambda s: s.replace(" ", "_").replace(",", "_")), min_size=c, max_size=c))
    n = draw(st.integers(1, 12))
    step = draw(st.sampled_from([0.01, 1 / 60, 0.5, 1e-3]))
    nrows = str(n) if damage != "rows" else draw(st.sampled_from(HUGE_COUNTS))
    lines = [draw(st.sampled_from(["Coordinates", "gen_grf.mot", "Forces"])), "version=1", f"nRows={nrows}",
             f"nColumns={c + 1}", f"inDegrees={draw(st.sampled_from(['yes', 'no']))}"]
    if damage != "noend":
        lines.append(draw(st.sampled_from(["endheader", "endheader,", "EndHeader"])))
    if damage != "nolabels":
        lines.append(delim.join(["time"] + labels))
    for k in range(n):
        lines.append(delim.join([repr(k * step)] + [draw(number()) for _ in range(c)]))
    body0 = len(lines) - n
    if damage == "short":
        k = draw(st.integers(body0, len(lines) - 1))
        lines[k] = delim.join(lines[k].split(delim)[:-1])
    elif damage == "token":
        k = draw(st.integers(body0, len(lines) - 1))
        lines[k] = lines[k] + "x"
    elif damage == "time" and n > 1:
        lines[body0], lines[body0 + 1] = lines[body0 + 1], lines[body0]
    elif damage == "timeinf":
        k = draw(st.integers(body0, len(lines) - 1))
        f = lines[k].split(delim)
        f[0] = draw(st.sampled_from(["inf", "-inf", "1e308", "1e-320", "nan"]))
        lines[k] = delim.join(f)
    text = "\n".join(lines) + "\n"
    if damage == "truncate":
        text = text[:draw(st.integers(0, len(text)))]
    return text, damage, {"columns": c, "frames": n}


@SETTINGS
@given(case=mot_text(), nl=newlines, ext=st.sampled_from(["mot", "sto"]))
def test_generated_mot(tmp_path, case, nl, ext):
    text, damage, shape = case
    out = read_text(tmp_path, f"gen.{ext}", text, nl)
    if damage in (None, "rows"):
        assert isinstance(out, Recording), f"a clean MOT failed: {out}\n{text[:2000]}"
        assert (len(out.channels), out.metadata["n_frames"]) == (shape["columns"], shape["frames"])
    elif damage in ("short", "token", "noend", "nolabels") or (damage == "time" and shape["frames"] > 1):
        assert isinstance(out, FormatError)


# ------------------------------------------------------------------ CSV (plain and Vicon Nexus)
@st.composite
def csv_text(draw):
    damage = draw(st.sampled_from([None] * 4 + ["short", "token", "time", "truncate", "timeinf", "rate"]))
    nexus = draw(st.booleans())
    n = draw(st.integers(1, 12))
    if nexus:
        m = draw(st.integers(1, 5))
        mnames = draw(st.lists(names.map(lambda s: s.replace(",", "_")), min_size=m, max_size=m))
        rate = "100" if damage != "rate" else draw(st.sampled_from(["0", "-5", "nan", "inf", "x", "1e-320"]))
        lines = ["Trajectories", rate, ",," + ",,,".join(f"Subject:{x}" for x in mnames),
                 "Frame,Sub Frame," + ",".join("X,Y,Z" for _ in range(m)),
                 ",," + ",".join("mm,mm,mm" for _ in range(m))]
        for k in range(n):
            lines.append(",".join([str(k + 1), "0"] + [draw(number()) if draw(st.integers(0, 9)) else ""
                                                     for _ in range(3 * m)]))
        body0, delim, cols = 5, ",", m
    else:
        delim = draw(st.sampled_from([",", ";", "\t"]))
        c = draw(st.integers(1, 6))
        labels = draw(st.lists(names.map(lambda s: s.replace(",", "_").replace(";", "_")), min_size=c, max_size=c))
        tname = draw(st.sampled_from(["time", "Time", "t", "time (s)"]))
        lines = [delim.join([tname] + labels)]
        for k in range(n):
            lines.append(delim.join([repr(k * 0.01)] + [draw(number()) for _ in range(c)]))
        body0, cols = 1, c
    if damage == "short" and not nexus:
        k = draw(st.integers(body0, len(lines) - 1))
        lines[k] = delim.join(lines[k].split(delim)[:-1])
    elif damage == "token":
        k = draw(st.integers(body0, len(lines) - 1))
        lines[k] = lines[k] + "x"
    elif damage == "time" and not nexus and n > 1:
        lines[body0], lines[body0 + 1] = lines[body0 + 1], lines[body0]
    elif damage == "timeinf":
        k = draw(st.integers(body0, len(lines) - 1))
        f = lines[k].split(delim)
        f[0] = draw(st.sampled_from(["inf", "-inf", "1e308", "nan", "1e-320"]))
        lines[k] = delim.join(f)
    text = "\n".join(lines) + "\n"
    if damage == "truncate":
        text = text[:draw(st.integers(0, len(text)))]
    return text, damage, {"nexus": nexus, "columns": cols, "frames": n}


@SETTINGS
@given(case=csv_text(), nl=newlines)
def test_generated_csv(tmp_path, case, nl):
    text, damage, shape = case
    out = read_text(tmp_path, "gen.csv", text, nl)
    if damage is None:
        assert isinstance(out, Recording), f"a clean CSV failed: {out}\n{text[:2000]}"
        if shape["nexus"]:
            assert (out.markers.n_markers, out.markers.n_frames) == (shape["columns"], shape["frames"])
        else:
            assert len(out.channels) == shape["columns"] and out.metadata["n_frames"] == shape["frames"]
    elif damage == "token":
        assert isinstance(out, FormatError)


# ------------------------------------------------------------------ ASF + AMC
@st.composite
def asf_amc_text(draw):
    damage = draw(st.sampled_from([None] * 4 + ["dof", "values", "bone", "frame", "hier", "inf", "truncate",
                                                "asf_number", "order"]))
    nb = draw(st.integers(1, 6))
    bones = draw(st.lists(st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True).filter(lambda s: s != "root"),
                          min_size=nb, max_size=nb, unique=True))
    par = {b: ("root" if i == 0 else draw(st.sampled_from(["root"] + bones[:i]))) for i, b in enumerate(bones)}
    dofs = {b: draw(st.lists(st.sampled_from(["rx", "ry", "rz"]), max_size=3, unique=True)) for b in bones}
    asf = [":version 1.10", ":name gen", ":units", "  mass 1.0",
           f"  length {draw(st.sampled_from(['0.45', '1', '2.5e-1']))}", "  angle deg", ":documentation", "  gen",
           ":root", "   order TX TY TZ RX RY RZ", "   axis XYZ", "   position 0 0 0", "   orientation 0 0 0",
           ":bonedata"]
    for i, b in enumerate(bones):
        asf += ["  begin", f"     id {i + 1}", f"     name {b}",
                "     direction " + " ".join(draw(number(st.floats(-1, 1))) for _ in range(3)),
                f"     length {draw(number(st.floats(0, 10)))}",
                "     axis " + " ".join(draw(number(st.floats(-180, 180))) for _ in range(3))
                + f" {draw(st.sampled_from(['XYZ', 'ZYX', 'xzy']))}"]
        if dofs[b]:
            asf.append("    dof " + " ".join(dofs[b]))
        asf.append("  end")
    asf += [":hierarchy", "  begin"]
    for p in ["root"] + bones:
        kids = [b for b in bones if par[b] == p]
        if kids:
            asf.append(f"    {p} " + " ".join(kids))
    asf.append("  end")
    n = draw(st.integers(1, 8))
    first = draw(st.integers(0, 3))
    amc = ["#!OML:ASF gen.asf", ":FULLY-SPECIFIED", ":DEGREES"]
    for k in range(n):
        amc.append(str(first + k))
        amc.append("root " + " ".join(draw(number(st.floats(-100, 100))) for _ in range(6)))
        for b in bones:
            if dofs[b] or draw(st.booleans()):
                amc.append(f"{b} " + " ".join(draw(number(st.floats(-180, 180))) for _ in dofs[b]))
    if damage == "dof":
        k = draw(st.sampled_from([i for i, ln in enumerate(asf) if "dof" in ln] or [0]))
        asf[k] = asf[k] + " rw" if asf[k].strip().startswith("dof") else asf[k]
    elif damage == "values":
        k = draw(st.integers(4, len(amc) - 1))
        amc[k] = amc[k] + " 1.0" if not amc[k].isdigit() else amc[k]
    elif damage == "bone":
        amc.insert(4, "nosuchbone 1 2 3")
    elif damage == "frame" and n > 1:
        k = next(i for i, ln in enumerate(amc) if ln == str(first + 1))
        amc[k] = str(first + 5)
    elif damage == "hier":
        asf[asf.index("  end", asf.index(":hierarchy"))] = "    root nosuchbone"
    elif damage == "inf":
        k = draw(st.integers(4, len(amc) - 1))
        if not amc[k].isdigit() and len(amc[k].split()) > 1:
            amc[k] = amc[k].rsplit(" ", 1)[0] + " " + draw(st.sampled_from(["inf", "-inf", "1e400"]))
    elif damage == "asf_number":
        k = draw(st.sampled_from([i for i, ln in enumerate(asf) if ln.strip().split()[0] in
                                  ("direction", "length", "axis", "position", "orientation")]))
        asf[k] = asf[k].rsplit(" ", 1)[0] + " " + draw(st.sampled_from(["inf", "nan", "x", "1e400"]))
    elif damage == "order":
        asf[asf.index("   axis XYZ")] = "   axis XXY"
    asf_t, amc_t = "\n".join(asf) + "\n", "\n".join(amc) + "\n"
    if damage == "truncate":
        if draw(st.booleans()):
            asf_t = asf_t[:draw(st.integers(0, len(asf_t)))]
        else:
            amc_t = amc_t[:draw(st.integers(0, len(amc_t)))]
    return asf_t, amc_t, damage, {"joints": nb + 1, "frames": n}


@SETTINGS
@given(case=asf_amc_text(), nl=newlines)
def test_generated_asf_amc(tmp_path, case, nl):
    asf_t, amc_t, damage, shape = case
    (tmp_path / "gen.asf").write_bytes(asf_t.replace("\n", nl).encode())
    out = read_text(tmp_path, "gen_01.amc", amc_t, nl)
    if damage is None:
        assert isinstance(out, Recording), f"a clean ASF/AMC failed: {out}\n{asf_t}\n{amc_t[:1500]}"
        assert (out.motion.n_joints, out.motion.n_frames) == (shape["joints"], shape["frames"])
    elif damage in ("bone", "hier", "order", "asf_number"):
        assert isinstance(out, FormatError)
    if asf_t.strip():
        read_text(tmp_path, "gen.asf", asf_t, nl)


# ------------------------------------------------------------------ mutations of real files
N_MUTATIONS = int(os.environ.get("FUZZ_MUTATIONS", 500))
FUZZ_SEED = int(os.environ.get("FUZZ_SEED", 20261213))
MUTATED_FORMATS = ["bvh", "trc", "mot", "csv", "amc", "asf", "c3d"]


@pytest.mark.parametrize("fmt", MUTATED_FORMATS)
def test_mutated_real_files(tmp_path, fmt):
    """N mutations of the real files of ``fmt``, read out of process: a Recording or a FormatError.

    Seeds: ``../shared/data`` when present, and the bundled samples (no CSV among them: without the
    shared data, the bundled TRC written as CSV).
    """
    seeds = campaign.seeds().get(fmt, [])
    if not seeds and fmt == "csv":
        seeds = [tmp_path / "markers.csv"]
        mio.write(mio.read(REPO / "src" / "mocapflow" / "samples" / "opensim" / "pyomeca_markers.trc"), seeds[0])
    assert seeds, f"no {fmt} file to mutate"
    rng = random.Random(f"{FUZZ_SEED}-{fmt}")
    n = N_MUTATIONS * (2 if fmt == "c3d" else 1)
    cache = {p: campaign.seed_bytes(p) for p in seeds}
    items, made = [], []
    for k in range(n):
        src = seeds[k % len(seeds)]
        data, ops = mutations.mutate(cache[src], rng, binary=(fmt == "c3d"))
        p = campaign.case_path(tmp_path, fmt, src.name, k, src)
        p.write_bytes(data)
        items.append((fmt, p))
        made.append((src, ops, data))
    t0 = time.monotonic()
    results = runner.read_many(items)
    COUNTS[f"{fmt} (mutated)"] = COUNTS.get(f"{fmt} (mutated)", 0) + n
    bad = []
    for (src, ops, data), r in zip(made, results):
        if r["outcome"] not in runner.GOOD:
            saved = campaign.save_finding(REPO / "fuzz" / "findings", fmt, src, data,
                                          {k: r.get(k) for k in ("outcome", "type", "msg", "signal")}
                                          | {"source": campaign._rel(src), "mutations": ops, "seed": FUZZ_SEED})
            bad.append(f"{r['outcome']} {r.get('type') or r.get('signal') or ''} {r.get('msg', '')[:200]} "
                       f"[{src.name} {ops}] -> {saved}")
    assert not bad, f"{len(bad)} of {n} mutated {fmt} files failed:\n" + "\n".join(bad[:20])
    outcomes = {o: sum(r["outcome"] == o for r in results) for o in runner.GOOD}
    assert outcomes["format_error"] > 0 and outcomes["ok"] > 0, outcomes  # the mutations do something
    slow = [r for r in results if r["seconds"] > TIME_BOX]
    assert not slow, slow[:3]
    assert max(r["maxrss_mb"] for r in results) < 1024
    print(f"\n{fmt}: {n} mutated inputs in {time.monotonic() - t0:.1f} s: {outcomes}")


def test_c3d_mutations_bundled_sample_without_shared_data(tmp_path):
    """The bundled C3D sample alone (when ../shared/data is absent), header and parameter edits."""
    src = REPO / "src" / "mocapflow" / "samples" / "c3d" / "c3dorg_Eb015pi.c3d"
    data0 = src.read_bytes()
    rng = random.Random(f"{FUZZ_SEED}-sample")
    items = []
    for k in range(120):
        m = [mutations.c3d_header_word, mutations.c3d_param_bytes, mutations.c3d_param_entry][k % 3]
        p = tmp_path / f"{k}.c3d"
        p.write_bytes(m(data0, rng))
        items.append(("c3d", p))
    bad = runner.failures(runner.read_many(items))
    assert not bad, bad[:5]
