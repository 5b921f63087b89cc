"""The values the gait nodes pass: a trial on its way (:class:`GaitTrial`), a session's tables (:class:`GaitSession`).

Both are plain dataclasses, picklable (process and Dask workers ship them). This module imports
neither pandas nor the analysis, so the plug-in's ``register`` can name them as data types cheaply;
the DataFrames they hold are made by :mod:`mocapflow_gait.session`.
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from typing import Any

from mocapflow_gait.spatiotemporal import PARAMETERS

__all__ = ["GaitTrial", "GaitSession", "COLUMNS"]

COLUMNS = {
    "events": ["trial", "side", "event", "time_s", "origin"],
    "cycles": ["trial", "side", "cycle", "variable", "percent", "value", "unit"],
    "spatiotemporal": ["trial", "side", "cycle", "parameter", "value", "unit"],
    "summary": ["side", "parameter", "mean", "sd", "n", "unit"],
    "excluded": ["trial", "side", "cycle", "reason"],
}
"""The columns of each of a session's tables (the gait contract)."""


@dataclass
class GaitTrial:
    """One walking trial as the nodes hand it on: events, then cycles, then normalised curves.

    Attributes
    ----------
    name : str
        The trial's name (its file's stem), in every table.
    path : str
        The file it was read from.
    events : list of dict
        Rows ``trial, side, event, time_s, origin`` (s).
    use : str or None
        The origin (``"stored"`` or ``"detected"``) cycles are cut from.
    cycles : dict
        Per side (``"L"``, ``"R"``), the kept cycles as ``(index, Cycle)`` (empty before *Gait cycles*).
    excluded : list of dict
        Rows ``trial, side, cycle, reason``: cycles, or (cycle None) the whole trial, left out.
    curves, spatiotemporal : list
        The normalised curves (DataFrames of the ``cycles`` columns) and the parameter rows
        (after *Normalise cycles*).
    warnings : list of str
        One line each, naming the trial.
    body_mass : float or None
        kg, of the trial's kinetics.
    markers : dict
        Role (``sacrum``, ``left_heel``...) -> the marker label expression the detector took (``"LPSI+RPSI"``),
        when events were detected from the markers; empty otherwise.
    failed : str
        Why the trial cannot go on ("" when it can); it is listed in the session's ``excluded``.
    stage : str
        The last step done: ``"events"``, ``"cycles"`` or ``"curves"``.
    recording, extra : Any
        The recording (and, for a TRC, its OpenSim MOT and GRF) until the curves are made; then None.
    """

    name: str
    path: str
    events: list[dict] = field(default_factory=list)
    use: str | None = None
    cycles: dict = field(default_factory=dict)
    excluded: list[dict] = field(default_factory=list)
    curves: list = field(default_factory=list)
    spatiotemporal: list[dict] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    body_mass: float | None = None
    markers: dict = field(default_factory=dict)
    failed: str = ""
    stage: str = "events"
    recording: Any = None
    extra: dict = field(default_factory=dict)

    def _mocapflow_preview_(self, max_points: int = 2000) -> dict:
        """The workbench's view of one trial: its events (stored and detected, s) for the events timeline, and
        the markers detection took."""
        return {"kind": "gait.trial", "trial": self.name, "stage": self.stage, "failed": self.failed,
                "events": [{k: r[k] for k in COLUMNS["events"]} for r in self.events], "markers": dict(self.markers),
                "cycles": {side: len(kept) for side, kept in self.cycles.items()}, "warnings": list(self.warnings)}

    def __repr__(self) -> str:
        n = sum(len(v) for v in self.cycles.values())
        state = f"left out: {self.failed}" if self.failed else f"{len(self.events)} events, {n} cycles"
        return f"GaitTrial({self.name!r}, {self.stage}: {state})"


@dataclass
class GaitSession:
    """The tables of an analysed session (pandas DataFrames, columns as in :data:`COLUMNS`).

    ``reference`` is the :class:`~mocapflow_gait.reference.Reference` the session is drawn and
    scored against (None: none), as the *Gait session* node's setting gives it.
    """

    trials: list[str]
    events: Any
    cycles: Any
    spatiotemporal: Any
    summary: Any
    excluded: Any
    warnings: list[str] = field(default_factory=list)
    body_mass: float | None = None
    reference: Any = None

    def to_pandas(self) -> dict:
        """The tables by name: events, cycles, spatiotemporal, summary, excluded."""
        return {k: getattr(self, k) for k in COLUMNS}

    def __repr__(self) -> str:
        n = self.spatiotemporal.groupby(["trial", "side", "cycle"]).ngroups if len(self.spatiotemporal) else 0
        return (f"GaitSession({len(self.trials)} trials, {n} cycles, {len(self.excluded)} excluded, "
                f"{len(self.warnings)} warnings)")

    def _repr_html_(self) -> str:
        rows = []
        for (side, par), g in self.summary.groupby(["side", "parameter"], sort=False):
            r = g.iloc[0]
            rows.append((par, side, f"{r['mean']:.3g} ± {r['sd']:.2g}", int(r["n"]), r["unit"]))
        body = "".join(f"<tr><td>{html.escape(p)}</td><td>{s}</td><td>{v}</td><td>{n}</td><td>{html.escape(u)}"
                       "</td></tr>" for p, s, v, n, u in sorted(rows, key=lambda r: (PARAMETERS.index(r[0]), r[1])))
        warn = "".join(f"<li>{html.escape(w)}</li>" for w in self.warnings)
        return (f"<div><b>{html.escape(repr(self))}</b>: {html.escape(', '.join(self.trials))}"
                "<table><tr><th>parameter</th><th>side</th><th>mean ± SD</th><th>n</th><th>unit</th></tr>"
                f"{body}</table>" + (f"<ul>{warn}</ul>" if warn else "") + "</div>")

    def _mocapflow_preview_(self, max_points: int = 2000) -> dict:
        """The workbench's cycles view data (:func:`mocapflow_gait.preview.cycles_preview`)."""
        from mocapflow_gait.preview import cycles_preview

        return cycles_preview(self)
