"""The session analysis as nodes: events -> cycles -> normalise -> session (statistics) -> report.

A *Dataset folder* (or *Gait trials*: a session's C3D and TRC files only) of walks feeds *Trial events*
one recording per item; *Gait cycles* and *Normalise cycles* carry each item's
:class:`~mocapflow_gait.model.GaitTrial` on; the *Gait session* sink gathers every item's trial into
one :class:`~mocapflow_gait.model.GaitSession` (the workbench's cycles view draws it) and the *Gait
report* sink writes its report. The nodes are thin wrappers over :mod:`mocapflow_gait.session`
(imported when they run: it brings pandas), so a graph gives what :func:`mocapflow_gait.analyse` gives
on the same files. :func:`run_trials` runs the per-trial nodes on an executor of mocapflow's
(``analyse(..., executor="processes")`` and ``mocapflow gait report --executor`` use it).
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path
from typing import Annotated, Iterator, Literal

from mocapflow.data.recording import Recording
from mocapflow.errors import ParameterError
from mocapflow.flow import Doc, JobContext, Range, node
from mocapflow.nodes.sources import FileItems
from mocapflow_gait.model import GaitSession, GaitTrial

__all__ = ["trials", "trial_events", "trial_cycles", "normalise_cycles", "Session", "Report", "GaitWarning",
           "run_trials", "NODES", "SEPARATOR"]

SEPARATOR = ";"
"""Separates the folders, globs or files of the *Gait trials* node's ``pattern``."""


class GaitWarning(UserWarning):
    """A session's warning (a missing strike, a trial left out, ...), shown in the run's log."""


_EVENTS = ("auto: the file's stored foot events, detected ones when those hold no cycle; stored or detected: "
           "only those; both: both kept (cycles from the stored ones)")


@node("gait.trials", category="gait", title="Gait trials", register=False)
def trials(pattern: Annotated[str, Doc("a folder (its C3D and TRC files), a glob or a file; several separated "
                                       "by ';'")] = "") -> Iterator[Recording]:
    """The trials of a session, one item per file, in the order :func:`mocapflow_gait.analyse` takes them:
    a folder's C3D and TRC files (not the OpenSim MOT files a TRC reads beside it). A file that cannot
    be read fails its own item."""
    from mocapflow import io
    from mocapflow_gait import session

    found = [p for part in pattern.split(SEPARATOR) if part.strip() for p in session.trial_paths(part.strip())]
    if not found:
        raise ParameterError(f"Gait trials: no trial (C3D or TRC) in {pattern!r}")
    return FileItems(found, io.open)


@node("gait.trial_events", category="gait", title="Trial events", register=False)
def trial_events(recording: Annotated[Recording, Doc("a walking trial: a C3D, or a TRC with its MOT beside it")],
                 ctx: JobContext,
                 events: Annotated[Literal["auto", "stored", "detected", "both"], Doc(_EVENTS)] = "auto") -> GaitTrial:
    """The foot events of one walking trial (a C3D, or a TRC with its OpenSim MOT beside it): stored in
    the file, detected from the markers (or a TRC's force plates), or both. A trial without usable
    strikes goes on marked as left out, so the session lists it and why."""
    from mocapflow_gait import session

    if not recording.metadata.get("path") and ctx.source:
        recording.metadata["path"] = ctx.source
    return session.trial_events(recording, events)


@node("gait.cycles", category="gait", title="Gait cycles", register=False)
def trial_cycles(trial: Annotated[GaitTrial, Doc("a trial with its foot events")]) -> GaitTrial:
    """Gait cycles per side: strike to next strike with a foot off inside; cycles without a foot off or
    more than 30 % off the side's median duration are excluded with the reason, and a strike the
    cadence predicts but the events lack is a warning naming trial, side and time (s)."""
    from mocapflow_gait import session

    return session.trial_cycles(trial)


@node("gait.normalise", category="gait", title="Normalise cycles", register=False)
def normalise_cycles(trial: Annotated[GaitTrial, Doc("a trial with its gait cycles")],
                     body_mass: Annotated[float, Range(0, 500),
                                          Doc("kg for the kinetics; 0: the file's PROCESSING:Bodymass")] = 0.0
                     ) -> GaitTrial:
    """Every curve of each cycle (Plug-in Gait angles, moments, powers; OpenSim coordinates) at 101
    samples, 0-100 % of the cycle (gaps longer than 3 frames stay gaps; kinetics per kg), and the
    cycle's spatiotemporal parameters in SI units."""
    from mocapflow_gait import session

    return session.trial_curves(trial, body_mass or None)


@node("gait.session", category="gait", title="Gait session", register=False)
class Session:
    """Gather every trial of the run into one session: the cycles' curves, the spatiotemporal
    parameters with their mean, SD and count per side, the excluded cycles and trials, the warnings
    (a trial's also in the run's log, on its item).
    With a reference the cycles view draws its band and the report scores against it (GPS, GVS)."""

    def __init__(self, reference: Annotated[str, Doc("a reference JSON (mocapflow gait report --make-reference); "
                                                     "'session': this session's own mean ± SD; empty: none")] = "",
                 body_mass: Annotated[float, Range(0, 500), Doc("kg reported when no trial has its own; 0: none")]
                 = 0.0) -> None:
        self.reference, self.body_mass = reference.strip(), body_mass or None
        self.trials: list[GaitTrial] = []

    def collect(self, trial: Annotated[GaitTrial, Doc("one item's trial (from Normalise cycles)")]) -> None:
        """Keep one item's trial; its warnings go to the run's log, on its item."""
        for line in trial.warnings:  # in the run's log, on the trial's item
            warnings.warn(GaitWarning(line), stacklevel=1)
        self.trials.append(trial)

    def result(self) -> GaitSession:
        """The session of every trial collected, with its reference (:func:`mocapflow_gait.session.assemble`)."""
        from mocapflow_gait.reference import Reference
        from mocapflow_gait.session import assemble

        if not self.trials:
            raise ParameterError("Gait session: no trial reached the session")
        ref = Reference.load(self.reference) if self.reference not in ("", "session") else None
        session = assemble(self.trials, self.body_mass, ref)
        if self.reference == "session":
            session.reference = Reference.from_session(session)
        return session


@node("gait.report", category="gait", title="Gait report", register=False)
class Report:
    """Write the session's report into a folder, each file atomically: report.html (self-contained),
    report.pdf, cycles.csv and spatiotemporal.csv; against the session's reference when it has one.
    The result lists the files written."""

    def __init__(self, folder: Annotated[str, Doc("the folder to write into")] = "gait_report") -> None:
        if not folder.strip():
            raise ParameterError("Gait report: set 'folder'")
        self.folder = Path(folder)
        self.written: list[str] = []

    def collect(self, session: Annotated[GaitSession,
                                         Doc("a session's trials and cycles (Gait session's result)")]) -> None:
        """Write the report of ``session`` (:func:`mocapflow_gait.report.write_report`)."""
        from mocapflow_gait.report import write_report

        paths = write_report(session, self.folder, reference=session.reference)
        self.written = [str(p) for p in paths.values()]

    def result(self) -> list:
        """The paths written (str): report.html, report.pdf, cycles.csv, spatiotemporal.csv."""
        return self.written


def run_trials(paths: list[Path], events: str = "auto", body_mass: float | None = None, executor: str = "processes",
               workers: int | None = None, registry=None) -> list[GaitTrial]:
    """Each trial through *Trial events* -> *Gait cycles* -> *Normalise cycles* on one of mocapflow's executors.

    Parameters
    ----------
    paths : list of Path
        The trial files, in the session's order.
    events : {"auto", "stored", "detected", "both"}
        As :func:`mocapflow_gait.analyse`'s.
    body_mass : float, optional
        kg, for files without ``PROCESSING:Bodymass``.
    executor : {"inline", "threads", "processes", "dask"}
        Where the jobs run (:func:`mocapflow.flow.run`).
    workers : int, optional
        Threads or processes (default: one per CPU).
    registry : mocapflow.registry.Registry, optional
        The registry with this plug-in (the default one when None).

    Returns
    -------
    list of GaitTrial
        One per path, in order; a file that cannot be read is a trial left out with the reason.
    """
    from mocapflow.flow import Graph, run
    from mocapflow_gait.session import analyse_trial, left_out

    if any(SEPARATOR in str(p) for p in paths):
        raise ParameterError(f"a trial's path holds {SEPARATOR!r}: analyse it without an executor")
    # the first trial here: what it imports on first use (scipy's filters, the C3D reader: 2.5 s, 20 times a
    # trial's analysis) is then in every process the executor forks, instead of imported by each
    first = [analyse_trial(paths[0], events, body_mass, registry)] if executor == "processes" and paths else []
    rest = paths[len(first):]
    if not rest:
        return first
    g = Graph(registry=registry)
    g.add("gait.trials", "trials", {"pattern": SEPARATOR.join(map(str, rest))})
    g.add("gait.trial_events", "events", {"events": events})
    g.add("gait.cycles", "cycles")
    g.add("gait.normalise", "normalise", {"body_mass": float(body_mass or 0.0)})
    g.connect("trials", "events.recording")
    g.connect("events", "cycles.trial")
    g.connect("cycles", "normalise.trial")
    with warnings.catch_warnings():  # the readers' quirks: what matters for the session is in its warnings
        warnings.simplefilter("ignore")
        done = run(g, executor, workers=workers, cache=False, keep_events=False)["normalise.out"]
    return first + [t if isinstance(t, GaitTrial) else left_out(GaitTrial(p.stem, str(p)), _message(t.error))
                    for p, t in zip(rest, done)]


def _message(error: str) -> str:
    """A failure's error without its exception's class name (``FormatError: x.c3d, byte 0: ...``)."""
    return re.sub(r"^[A-Za-z_]\w*(Error|Exception): ", "", error)


NODES = (trials, trial_events, trial_cycles, normalise_cycles, Session, Report)
"""The session's nodes, as the plug-in's ``register`` adds them."""
