"""The graphs of the paper's experiments (section 2.5), built in code and saved as JSON.

Every experiment is an ordinary graph of built-in nodes, so it runs the same from
``mocapflow run``, the Python API and the editor. The data each uses:

- *knee*: one joint of one recording, a fixed number of frames, optionally resampled
  first (``resample_hz``), as :func:`knee_chain` states;
- *dataset*: every joint of every recording matching a glob.

``python -m mocapflow.experiments.graphs DIR`` writes the example graphs (on the
bundled CMU walk) to ``DIR``; the test suite checks that ``examples/graphs`` matches.

Each measuring node writes its ``label`` setting in the ``method`` column of its
rows; the label is for display only. Code that picks rows out of a result (the
report in :mod:`mocapflow.experiments.paper`) joins on the id of the node that
measured them: :func:`measuring_nodes` maps a graph's labels to those ids, and
:data:`NOISY`, :func:`distance_id`, :func:`quality_id` and
:func:`compression_measures` name the ids, so renaming a label changes the text
of a report and nothing else.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from mocapflow.errors import ParameterError
from mocapflow.flow import Graph, save

__all__ = ["KneeData", "PAPER_KNEE", "knee_chain", "denoising_graph", "compression_graph",
           "rate_distortion_graph", "threshold_sweep_graph", "all_joints_graph", "EXAMPLES",
           "MEASURES", "NOISY", "distance_id", "quality_id", "compression_measures", "measuring_nodes"]


@dataclass(frozen=True)
class KneeData:
    """Which samples an experiment uses: ``frames`` frames of ``joint`` of ``path`` from frame
    ``first`` (0-based), after resampling the joint to ``resample_hz`` (0: the file's rate)."""

    path: str
    joint: str
    first: int
    frames: int = 512
    resample_hz: float = 0.0
    label: str = ""

    def describe(self) -> str:
        """One Markdown line for the report: the file, the joint, the resampling and the samples used."""
        rate = f"resampled to {self.resample_hz:g} Hz (squad), " if self.resample_hz else ""
        return (f"`{Path(self.path).name}`, joint `{self.joint}`, {rate}samples {self.first}–"
                f"{self.first + self.frames - 1} ({self.frames} samples)")


PAPER_KNEE = KneeData("sample:bvh/cmu_12_01_walk.bvh", "LeftLeg", first=1, label="CMU 12_01 walk, 120 Hz")
"""The paper's test data, as close as public data allow: the left knee of a walk, 512 samples.
Frame 0 of the CMU conversions is a T-pose, hence frames 1–512."""

# ---------------------------------------------------------------- the measuring nodes' ids
MEASURES = ("mocapflow.measure.distance", "mocapflow.measure.compression")
"""The node types that measure: each writes its ``label`` setting in its rows' ``method`` column."""


def distance_id(node: str) -> str:
    """The id of the Distance node that measures the output of node ``node`` against the clean signal.

    Parameters
    ----------
    node : str
        The id of a node whose output is measured.

    Returns
    -------
    str
    """
    return f"d_{node}"


def quality_id(compression: str) -> str:
    """The id of the Compression quality node that measures the compression ``compression``.

    Parameters
    ----------
    compression : str
        The id of a compression node.

    Returns
    -------
    str
    """
    return f"q_{compression}"


NOISY = distance_id("noisy")
"""The id of the Distance node that measures the noisy signal (denoising graphs)."""


def _compression_nodes(k: int) -> tuple[str, str, str]:
    """The ids of the ``k``-th (from 1) set of dropped levels' nodes in :func:`compression_graph`:
    lifting compression, DWT on Euler with the same levels dropped, DWT with as many coefficients."""
    return f"compress{k}", f"dwt_levels{k}", f"dwt_budget{k}"


def compression_measures(drop: str, drops: tuple[str, ...] | None = None) -> tuple[str, str, str]:
    """The ids of the nodes that measure, in a :func:`compression_graph` over ``drops`` (default
    :data:`DROPS`), the lifting compression that drops levels ``drop``, DWT on Euler with the same
    levels dropped and DWT on Euler with as many coefficients kept.

    Parameters
    ----------
    drop : str
        One of ``drops``.
    drops : tuple of str, optional
        The graph's sets of dropped levels.

    Returns
    -------
    tuple of str
        The three nodes' ids, in that order.
    """
    drops = DROPS if drops is None else drops
    c, dl, db = _compression_nodes(drops.index(drop) + 1)
    return quality_id(c), distance_id(dl), distance_id(db)


def measuring_nodes(*graphs: Graph) -> dict[str, str]:
    """Which node wrote each ``method`` label of the rows of ``graphs``: label -> node id.

    The graphs are built alike (e.g. one per noise level), so that their rows can be pooled: a
    label that two different nodes write would make rows ambiguous and is refused.
    """
    nodes: dict[str, str] = {}
    for g in graphs:
        for nid, node in g.nodes.items():
            if node.type in MEASURES:
                label = node.settings.get("label", "")
                if nodes.setdefault(label, nid) != nid:
                    raise ParameterError(f"graph {g.name!r}: nodes {nodes[label]!r} and {nid!r} both write "
                                         f"the method label {label!r}; their rows could not be told apart")
    return nodes


def _connect(g: Graph, *pairs: tuple[str, str]) -> None:
    for src, dst in pairs:
        g.connect(src, dst)


def knee_chain(g: Graph, data: KneeData) -> str:
    """Add read → motion → joint → (resample) → frames; return the id of the clean motion node.

    Parameters
    ----------
    g : Graph
        The graph to add to.
    data : KneeData
        The recording, joint and samples.

    Returns
    -------
    str
    """
    g.add("mocapflow.io.read", "read", {"path": data.path})
    g.add("mocapflow.select.motion", "motion")
    g.add("mocapflow.select.joints", "joint", {"joints": data.joint})
    _connect(g, ("read.out", "motion.recording"), ("motion.out", "joint.motion"))
    last = "joint"
    if data.resample_hz:
        g.add("mocapflow.convert.resample", "resample", {"rate_hz": data.resample_hz, "interpolation": "squad"})
        g.connect("joint.out", "resample.motion")
        last = "resample"
    g.add("mocapflow.select.frames", "clean", {"first": data.first, "count": data.frames})
    g.connect(f"{last}.out", "clean.motion")
    return "clean"


def _merge(g: Graph, tables: list[str], sink: str) -> None:
    """Merge the ``tables`` (node.pin outputs) into ``sink``'s ``rows`` through chained Merge nodes."""
    pins = "abcdefgh"
    level, k = list(tables), 0
    while len(level) > 1:
        nxt = []
        for start in range(0, len(level), len(pins)):
            k += 1
            mid = f"merge{k}"
            g.add("mocapflow.measure.merge", mid)
            for pin, src in zip(pins, level[start:start + len(pins)]):
                g.connect(src, f"{mid}.{pin}")
            nxt.append(f"{mid}.out")
        level = nxt
    g.connect(level[0], f"{sink}.rows")


# (id, node type, settings, label); the id is what settings overrides name
DENOISERS = [
    ("hard", "mocapflow.denoise.lifting", {"mode": "hard"}, "lifting hard (eq. 8, paper)"),
    ("soft", "mocapflow.denoise.lifting", {"mode": "soft"}, "lifting soft"),
    ("universal", "mocapflow.denoise.lifting", {"mode": "soft", "threshold": "universal"},
     "lifting soft, universal threshold"),
    ("levelwise", "mocapflow.denoise.lifting", {"mode": "soft", "threshold": "level"},
     "lifting soft, per-level threshold"),
    ("spin", "mocapflow.denoise.lifting", {"mode": "hard", "shifts": 8}, "lifting hard, cycle spinning x8"),
    ("symmetric", "mocapflow.denoise.lifting", {"mode": "hard", "update": "symmetric"},
     "lifting hard, symmetric update"),
    ("dwt", "mocapflow.denoise.dwt_euler", {"mode": "hard", "wavelet": "db4"}, "DWT db4 on Euler, hard"),
    ("butter6", "mocapflow.denoise.butterworth", {"cutoff_hz": 6.0}, "Butterworth 6 Hz on Euler"),
    ("tangent6", "mocapflow.denoise.tangent", {"cutoff_hz": 6.0}, "tangent-space low-pass 6 Hz"),
]
"""The denoisers compared: the paper's method, our variants and the classical baselines."""

THRESHOLDED = {"hard", "soft", "spin", "symmetric", "dwt"}
"""Denoisers that take the experiment's threshold angle."""
LEVELLED = THRESHOLDED | {"universal", "levelwise"}
"""Denoisers that take the experiment's list of levels."""


def denoising_graph(data: KneeData, sweep: str = "sigma_deg=2; seed=0:20", threshold_deg: float = 2.0,
                    levels: str = "6,7,8", results: str = "table1.csv", oracle: bool = True,
                    figure: str = "") -> Graph:
    """Table 1: noise (σ and seed from the sweep) → every denoiser → distance to the clean signal.

    Rows: one per item of the sweep, method and joint. ``oracle`` adds the Butterworth whose
    cut-off (4–12 Hz) is best on the clean signal; ``figure`` (a .png path) draws the first
    item: clean vs. noisy vs. the paper's method.

    Parameters
    ----------
    data : KneeData
        The recording, joint and samples.
    sweep : str
        The noise's parameter sweep (:func:`mocapflow.data.params.parse_sweep`).
    threshold_deg : float
        The lifting's threshold angle, degrees.
    levels : str
        The thresholded levels, comma-separated.
    results : str
        The CSV file the results table writes (relative to the run's folder).
    oracle : bool
        Whether to add the oracle Butterworth.
    figure : str
        A ``.png`` path for the figure; ``""`` for none.

    Returns
    -------
    Graph
    """
    g = Graph("paper-table1-denoising")
    clean = knee_chain(g, data)
    g.add("mocapflow.sweep", "sweep", {"values": sweep})
    g.add("mocapflow.noise.euler", "noise")
    _connect(g, (f"{clean}.out", "noise.motion"), ("sweep.out", "noise.params"))
    tables = []

    def measure(estimate: str, label: str, mid: str) -> None:
        g.add("mocapflow.measure.distance", mid, {"label": label})
        _connect(g, (f"{clean}.out", f"{mid}.reference"), (estimate, f"{mid}.estimate"),
                 ("sweep.out", f"{mid}.params"))
        tables.append(f"{mid}.out")

    measure("noise.out", "noisy (no denoising)", NOISY)
    for nid, ntype, settings, label in DENOISERS:
        s = dict(settings)
        if nid in THRESHOLDED:
            s["threshold_deg"] = threshold_deg
        if nid in LEVELLED:
            s["levels"] = levels
        g.add(ntype, nid, s)
        _connect(g, ("noise.out", f"{nid}.motion"), ("sweep.out", f"{nid}.params"))
        measure(f"{nid}.out", label, distance_id(nid))
    if oracle:
        g.add("mocapflow.denoise.butterworth_best", "butter_best", {"lo_hz": 4.0, "hi_hz": 12.0})
        _connect(g, ("noise.out", "butter_best.motion"), (f"{clean}.out", "butter_best.reference"))
        measure("butter_best.motion", "Butterworth best 4-12 Hz on Euler (oracle)", distance_id("butter_best"))
    g.add("mocapflow.sink.table", "table", {"path": results})
    _merge(g, tables, "table")
    if figure:
        g.add("mocapflow.sink.figure", "figure", {"path": figure, "labels": "original,noisy,lifting hard",
                                                  "title": ""})
        _connect(g, (f"{clean}.out", "figure.a"), ("noise.out", "figure.b"), ("hard.out", "figure.c"))
    return g


DROPS = ("8", "7,8", "6,7,8")
"""Table 2: the levels whose details are removed."""


def compression_graph(data: KneeData, drops: tuple[str, ...] = DROPS, precision_deg: float = 0.01,
                      results: str = "table2.csv", figure: str = "") -> Graph:
    """Table 2: for each set of dropped levels, the lifting compression (distance, bytes, share
    kept) beside DWT on Euler angles with the same levels dropped and with the same number of
    coefficients kept (the largest).

    Parameters
    ----------
    data : KneeData
        The recording, joint and samples.
    drops : tuple of str
        The sets of dropped levels, each comma-separated.
    precision_deg : float
        Quantisation step of the encoded coefficients, degrees.
    results : str
        The CSV file the results table writes (relative to the run's folder).
    figure : str
        A ``.png`` path for the figure; ``""`` for none.

    Returns
    -------
    Graph
    """
    g = Graph("paper-table2-compression")
    clean = knee_chain(g, data)
    tables = []
    for k, drop in enumerate(drops, 1):
        c, dl, db = _compression_nodes(k)
        q = quality_id(c)
        g.add("mocapflow.lifting.compress", c, {"drop_levels": drop, "precision_deg": precision_deg})
        g.add("mocapflow.measure.compression", q, {"label": f"lifting, drop {drop}"})
        _connect(g, (f"{clean}.out", f"{c}.motion"), (f"{clean}.out", f"{q}.reference"),
                 (f"{c}.compressed", f"{q}.compressed"))
        g.add("mocapflow.compress.dwt_euler", dl, {"drop_levels": drop})
        g.add("mocapflow.compress.dwt_euler", db, {"drop_levels": ""})
        g.connect(f"{clean}.out", f"{dl}.motion")
        _connect(g, (f"{clean}.out", f"{db}.motion"), (f"{c}.budget", f"{db}.budget"))
        for node, label in ((dl, f"DWT db4 on Euler, drop {drop}"),
                            (db, f"DWT db4 on Euler, as many coefficients as drop {drop}")):
            d = distance_id(node)
            g.add("mocapflow.measure.distance", d, {"label": label})
            _connect(g, (f"{clean}.out", f"{d}.reference"), (f"{node}.motion", f"{d}.estimate"),
                     (f"{node}.kept", f"{d}.kept"))
        tables += [f"{q}.out", f"{distance_id(dl)}.out", f"{distance_id(db)}.out"]
        if figure and k == len(drops):
            g.add("mocapflow.lifting.decompress", "decompressed")
            g.connect(f"{c}.compressed", "decompressed.compressed")
            g.add("mocapflow.sink.figure", "figure", {"path": figure, "labels": f"original,drop {drop}",
                                                      "title": ""})
            _connect(g, (f"{clean}.out", "figure.a"), ("decompressed.out", "figure.b"))
    g.add("mocapflow.sink.table", "table", {"path": results})
    _merge(g, tables, "table")
    return g


KEEPS = "keep=4,8,16,24,32,48,64,96,128,192,256,320,384,448,511"


def rate_distortion_graph(data: KneeData, keeps: str = KEEPS, precision_deg: float = 0.01,
                          results: str = "rate_distortion.csv") -> Graph:
    """Rate–distortion: keep the k largest details (k from the sweep), both update rules, bytes of
    the encoded stream against distance; DWT on Euler with as many coefficients beside it.

    Parameters
    ----------
    data : KneeData
        The recording, joint and samples.
    keeps : str
        The sweep of ``keep``, the details kept.
    precision_deg : float
        Quantisation step of the encoded coefficients, degrees.
    results : str
        The CSV file the results table writes (relative to the run's folder).

    Returns
    -------
    Graph
    """
    g = Graph("rate-distortion")
    clean = knee_chain(g, data)
    g.add("mocapflow.sweep", "sweep", {"values": keeps})
    tables = []
    for update in ("paper", "symmetric"):
        c, q = f"compress_{update}", quality_id(update)
        g.add("mocapflow.lifting.compress", c, {"drop_levels": "", "precision_deg": precision_deg,
                                                "update": update})
        g.add("mocapflow.measure.compression", q, {"label": f"lifting ({update} update), k largest"})
        _connect(g, (f"{clean}.out", f"{c}.motion"), ("sweep.out", f"{c}.params"),
                 (f"{clean}.out", f"{q}.reference"), (f"{c}.compressed", f"{q}.compressed"),
                 ("sweep.out", f"{q}.params"))
        tables.append(f"{q}.out")
    d = distance_id("dwt")
    g.add("mocapflow.compress.dwt_euler", "dwt", {"drop_levels": ""})
    g.add("mocapflow.measure.distance", d, {"label": "DWT db4 on Euler, as many coefficients"})
    _connect(g, (f"{clean}.out", "dwt.motion"), ("compress_paper.budget", "dwt.budget"),
             (f"{clean}.out", f"{d}.reference"), ("dwt.motion", f"{d}.estimate"), ("dwt.kept", f"{d}.kept"),
             ("sweep.out", f"{d}.params"))
    tables.append(f"{d}.out")
    g.add("mocapflow.sink.table", "table", {"path": results})
    _merge(g, tables, "table")
    return g


THRESHOLDS = "sigma_deg=0.5,2,5; threshold_deg=0.25,0.5,1,1.5,2,3,4,5,6,8,10; seed=0:10"


def threshold_sweep_graph(data: KneeData, sweep: str = THRESHOLDS, levels: str = "6,7,8",
                          results: str = "threshold_sweep.csv") -> Graph:
    """The best threshold angle per noise level: hard and soft lifting, and DWT on Euler.

    Parameters
    ----------
    data : KneeData
        The recording, joint and samples.
    sweep : str
        The sweep of noise, threshold and seed.
    levels : str
        The thresholded levels, comma-separated.
    results : str
        The CSV file the results table writes (relative to the run's folder).

    Returns
    -------
    Graph
    """
    g = Graph("threshold-sweep")
    clean = knee_chain(g, data)
    g.add("mocapflow.sweep", "sweep", {"values": sweep})
    g.add("mocapflow.noise.euler", "noise")
    _connect(g, (f"{clean}.out", "noise.motion"), ("sweep.out", "noise.params"))
    tables = []
    for nid, ntype, settings, label in [("hard", "mocapflow.denoise.lifting", {"mode": "hard"}, "lifting hard"),
                                        ("soft", "mocapflow.denoise.lifting", {"mode": "soft"}, "lifting soft"),
                                        ("dwt", "mocapflow.denoise.dwt_euler", {"mode": "hard"}, "DWT Euler hard"),
                                        ("dwt_soft", "mocapflow.denoise.dwt_euler", {"mode": "soft"},
                                         "DWT Euler soft")]:
        d = distance_id(nid)
        g.add(ntype, nid, {**settings, "levels": levels})
        g.add("mocapflow.measure.distance", d, {"label": label})
        _connect(g, ("noise.out", f"{nid}.motion"), ("sweep.out", f"{nid}.params"),
                 (f"{clean}.out", f"{d}.reference"), (f"{nid}.out", f"{d}.estimate"),
                 ("sweep.out", f"{d}.params"))
        tables.append(f"{d}.out")
    g.add("mocapflow.sink.table", "table", {"path": results})
    _merge(g, tables, "table")
    return g


def all_joints_graph(pattern: str, sigma_deg: float = 2.0, seed: int = 0, threshold_deg: float = 2.0,
                     first: int = 1, frames: int = 512, results: str = "all_joints.csv") -> Graph:
    """The Table 1 protocol on every joint of every recording matching ``pattern`` (up to
    ``frames`` frames from ``first``), one noise level and seed per run; the three finest
    levels are thresholded whatever the length (levels 6, 7, 8 of 512 samples).

    Parameters
    ----------
    pattern : str
        A glob of BVH files.
    sigma_deg : float
        The Euler noise's standard deviation, degrees.
    seed : int
        The noise's seed.
    threshold_deg : float
        The lifting's threshold angle, degrees.
    first : int
        The first frame used (0-based).
    frames : int
        How many frames are used.
    results : str
        The CSV file the results table writes (relative to the run's folder).

    Returns
    -------
    Graph
    """
    g = Graph("all-joints-denoising")
    g.add("mocapflow.io.folder", "dataset", {"pattern": pattern})
    g.add("mocapflow.select.motion", "motion")
    g.add("mocapflow.select.frames", "clean", {"first": first, "count": frames, "shorter": True})
    g.add("mocapflow.noise.euler", "noise", {"sigma_deg": sigma_deg, "seed": seed})
    _connect(g, ("dataset.out", "motion.recording"), ("motion.out", "clean.motion"), ("clean.out", "noise.motion"))
    tables = []
    g.add("mocapflow.measure.distance", NOISY, {"label": "noisy (no denoising)"})
    _connect(g, ("clean.out", f"{NOISY}.reference"), ("noise.out", f"{NOISY}.estimate"))
    tables.append(f"{NOISY}.out")
    for nid, ntype, settings, label in DENOISERS:
        if nid == "levelwise":
            continue
        s = dict(settings)
        if nid in THRESHOLDED:
            s["threshold_deg"] = threshold_deg
        if nid in LEVELLED:
            s["levels"] = "-3,-2,-1"
        d = distance_id(nid)
        g.add(ntype, nid, s)
        g.add("mocapflow.measure.distance", d, {"label": label})
        _connect(g, ("noise.out", f"{nid}.motion"), ("clean.out", f"{d}.reference"), (f"{nid}.out", f"{d}.estimate"))
        tables.append(f"{d}.out")
    g.add("mocapflow.sink.table", "table", {"path": results})
    _merge(g, tables, "table")
    return g


def EXAMPLES() -> dict[str, Graph]:
    """The example graphs on the bundled samples, by file name."""
    return {
        "table1_denoising.json": denoising_graph(PAPER_KNEE, results="table1.csv", figure="figure5a.png"),
        "table2_compression.json": compression_graph(PAPER_KNEE, results="table2.csv", figure="figure5b.png"),
        "rate_distortion.json": rate_distortion_graph(PAPER_KNEE),
        "threshold_sweep.json": threshold_sweep_graph(PAPER_KNEE),
        "all_joints.json": all_joints_graph("sample:bvh/*.bvh"),
    }


def main(argv: list[str] | None = None) -> int:
    out = Path((argv or sys.argv[1:] or ["examples/graphs"])[0])
    for name, graph in EXAMPLES().items():
        save(graph, out / name)
        print(out / name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
