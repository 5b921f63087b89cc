"""Which markers stand for the sacrum, heels and toes: alias tables per marker set.

Labs name the same landmarks differently. :data:`MARKER_SETS` lists, per marker
set, the labels that can play each *role* the gait detector needs (``sacrum``,
``left_heel``, ``left_toe``, ``right_heel``, ``right_toe``). A label ``"A+B"``
stands for the midpoint of markers A and B (``"A+B+C+D"`` for the centroid of
four), which is how a sacrum is made when the file has no sacral marker: the
midpoint of the two posterior iliac spines, else the centroid of the four pelvis
markers (or of the three the file has), else the midpoint of the anterior spines.
Any point fixed to the pelvis serves Zeni's method: it shifts the heel's and toe's
positions by a nearly constant amount, not their extrema in time.

Labels match whatever the case, a ``Subject:`` prefix and the separators ``.``,
``_``, ``-`` and spaces (``"Helen:L.Heel"`` matches ``"L.HEEL"`` and ``"l heel"``).
A marker that is absent, or present but without a finite sample (Vicon writes
such labels for markers it never saw; a sample of exactly ``(0, 0, 0)`` counts as
missing too), does not count. For each role the first candidate that covers at
least :data:`COVERAGE_SHARE` of the frames that the best-covered candidate
covers wins, so a sacral marker seen in few frames gives way to the pelvis
markers rather than cutting the trial short.

The roles are kept per marker set for reading; resolution tries the sets in
order and stops at the first candidate that fits, so files that mix sets work.
Where a set has no heel marker (BTS's Davis protocol, c3d.org's sample01) a
marker near the heel stands in (the lateral malleolus, the proximal lateral
foot): Zeni's method only needs a point of the rear foot.
"""

from __future__ import annotations

import re

import numpy as np

from mocapflow.data.markers import Markers
from mocapflow.errors import ParameterError

__all__ = ["ROLES", "MARKER_SETS", "COVERAGE_SHARE", "normalise_label", "candidates", "resolve_roles",
           "role_positions"]

#: The roles the marker detector fills, in the order of the detector's arguments.
ROLES = ("sacrum", "left_heel", "left_toe", "right_heel", "right_toe")

#: A later candidate wins only if it covers more than this share's inverse more frames.
COVERAGE_SHARE = 0.9



def _pelvis(lasi: str, rasi: str, lpsi: str, rpsi: str) -> list[str]:
    """The spines' midpoint, then the centroid of all four pelvis markers, then of any three."""
    four = [lasi, rasi, lpsi, rpsi]
    return [f"{lpsi}+{rpsi}", "+".join(four)] + ["+".join(four[:k] + four[k + 1:]) for k in range(4)] + \
        [f"{lasi}+{rasi}"]


#: Candidate labels per marker set and role, best first. ``{s}`` is the side letter
#: (``L``/``R``), ``{side}`` the side word (``Left``/``Right``).
MARKER_SETS: dict[str, dict[str, list[str]]] = {
    "Vicon Plug-in Gait": {
        "sacrum": ["SACR"] + _pelvis("LASI", "RASI", "LPSI", "RPSI"),
        "heel": ["{s}HEE"],
        "toe": ["{s}TOE"],
    },
    "Helen Hayes (Motion Analysis)": {
        "sacrum": ["VSAC", "V.Sacral"],
        "heel": ["{s}HEE", "{s}HEEL"],
        "toe": ["{s}TOE", "{s}.TO"],  # Cortex's Helen Hayes template: R.TO
    },
    "OpenSim gait2354 / CODA": {
        "sacrum": ["V.Sacral"] + _pelvis("L.ASIS", "R.ASIS", "L.PSIS", "R.PSIS") + ["L.Sac.Wand+R.Sac.Wand"],
        "heel": ["{s}.Heel"],
        "toe": ["{s}.Toe", "{s}.Toe.Tip", "{s}.Toe.Med+{s}.Toe.Lat", "{s}.MT2", "{s}.MT5"],
    },
    "Qualisys (CAST, Visual3D names)": {
        "sacrum": ["SACRUM"] + _pelvis("L_IAS", "R_IAS", "L_IPS", "R_IPS"),
        "heel": ["{s}_FCC", "{s}_HEEL"],
        "toe": ["{s}_FM2", "{s}_FM1+{s}_FM5", "{s}_TOE", "{s}_FM1"],
    },
    "BTS (Davis protocol)": {
        "sacrum": ["sacrum"] + _pelvis("l asis", "r asis", "l psis", "r psis"),
        "heel": ["{s} heel"],
        "toe": ["{s} met", "{s} toe"],
    },
    "Full words": {
        "sacrum": ["Sacrum"] + _pelvis("LeftASIS", "RightASIS", "LeftPSIS", "RightPSIS"),
        "heel": ["{side}Heel"],
        "toe": ["{side}Toe"],
    },
    "Ankle as heel (a stand-in when the file has no heel marker)": {
        "heel": ["{s}ANK", "{s} mall", "{s}_FAL", "{s}.Ankle", "{side}Ankle"],
        "toe": [],
    },
    "c3d.org sample01 (Eb015: RFT1 distal lateral foot, RFT3 proximal lateral foot)": {
        "sacrum": ["PV1+PV2+PV3+PV4", "RPV1+RPV2+RPV3"],  # sample02: a cluster of three on the right pelvis
        "heel": ["{s}FT3"],
        "toe": ["{s}FT1"],
    },
}


def normalise_label(label: str) -> str:
    """The matching key of a label: no ``Subject:`` prefix, lower case, no ``. _ -`` or spaces.

    Parameters
    ----------
    label : str
        A marker label.

    Returns
    -------
    str

    Examples
    --------
    >>> normalise_label("Helen:L.Heel"), normalise_label("l heel"), normalise_label("LHEE")
    ('lheel', 'lheel', 'lhee')
    """
    return re.sub(r"[\s._\-]", "", str(label).rsplit(":", 1)[-1]).lower()


def candidates(role: str) -> list[str]:
    """The candidate labels for ``role`` over all marker sets, best first, each key once.

    Parameters
    ----------
    role : str
        One of :data:`ROLES`.

    Returns
    -------
    list of str

    Raises
    ------
    ParameterError
        If ``role`` is not one of :data:`ROLES`.
    """
    if role not in ROLES:
        raise ParameterError(f"role must be one of {list(ROLES)}; got {role!r}")
    if role == "sacrum":
        kind, fill = "sacrum", {}
    else:
        side, kind = role.split("_")
        fill = {"s": side[0].upper(), "side": side.capitalize()}
    out: list[str] = []
    seen: set[str] = set()
    for table in MARKER_SETS.values():
        for c in table.get(kind, []):
            c = c.format(**fill)
            key = "+".join(normalise_label(p) for p in c.split("+"))
            if key not in seen:
                seen.add(key)
                out.append(c)
    return sorted(out, key=_sacrum_rank) if role == "sacrum" else out


def _sacrum_rank(expr: str) -> int:
    """Sacral markers first, then the posterior iliac spines, the pelvis markers (four, then
    three), the rest (the anterior spines, wands)."""
    parts = [normalise_label(p) for p in expr.split("+")]
    if len(parts) == 1:
        return 0
    if len(parts) == 2 and all(re.search(r"ps[il]|ips", p) for p in parts):
        return 1
    return 6 - len(parts) if len(parts) >= 3 else 4


def _index(markers: Markers) -> dict[str, list[int]]:
    keys: dict[str, list[int]] = {}
    for i, label in enumerate(markers.labels):
        keys.setdefault(normalise_label(label), []).append(i)
    return keys


def _present(markers: Markers) -> np.ndarray:
    """(N, M) bool: finite and not exactly at the origin."""
    p = markers.positions
    return np.isfinite(p).all(axis=2) & (p != 0).any(axis=2)


def _columns(markers: Markers, expr: str, keys: dict, present: np.ndarray) -> list[int] | None:
    """The marker column of each part of ``expr`` (the best-covered of duplicates), or None."""
    cols = []
    for part in expr.split("+"):
        part = part.strip()
        exact = [i for i, lab in enumerate(markers.labels) if lab == part]
        found = exact or keys.get(normalise_label(part), [])
        if not found:
            return None
        cols.append(max(found, key=lambda i: int(present[:, i].sum())))
    return cols


def role_positions(markers: Markers, expr: str) -> np.ndarray:
    """Positions of a label expression (``"A"`` or ``"A+B"``...), shape (N, 3), NaN where a part is missing.

    Parameters
    ----------
    markers : Markers
        The file's markers.
    expr : str
        Labels joined by ``+`` (their mean).

    Returns
    -------
    numpy.ndarray, shape (N, 3)

    Raises
    ------
    ParameterError
        When a part names no marker of the file.
    """
    keys, present = _index(markers), _present(markers)
    cols = _columns(markers, expr, keys, present)
    if cols is None:
        missing = [p.strip() for p in expr.split("+") if _columns(markers, p, keys, present) is None]
        raise ParameterError(f"gait events: no marker {', '.join(map(repr, missing))} in the file; "
                             f"its markers: {', '.join(markers.labels)}")
    parts = np.where(present[:, cols, None], markers.positions[:, cols], np.nan)  # (N, k, 3)
    return parts.mean(axis=1)


def resolve_roles(markers: Markers, **given: str | None) -> dict[str, str]:
    """The label expression for each role: the one given, else the first candidate the file has.

    Parameters
    ----------
    markers : Markers
    **given : str or None
        ``sacrum=``, ``left_heel=``... A label expression, or None / ``""`` / ``"auto"``
        to choose from :data:`MARKER_SETS`.

    Returns
    -------
    dict
        Role -> label expression in the file's own labels (``"L.PSIS+R.PSIS"``),
        for every role of :data:`ROLES`.

    Raises
    ------
    ParameterError
        Naming every role that could not be filled, the labels tried for it, and
        the file's labels.
    """
    unknown = set(given) - set(ROLES)
    if unknown:
        raise ParameterError(f"unknown roles {sorted(unknown)}; roles: {list(ROLES)}")
    keys, present = _index(markers), _present(markers)
    out: dict[str, str] = {}
    problems = []
    for role in ROLES:
        choice = given.get(role)
        if choice not in (None, "", "auto"):
            cols = _columns(markers, choice, keys, present)
            if cols is None or not present[:, cols].all(axis=1).any():
                problems.append(f"{role.replace('_', ' ')}: {choice!r} "
                                f"{'is not in the file' if cols is None else 'has no sample'}")
            else:
                out[role] = choice
            continue
        tried = candidates(role)
        cover, empty = [], []
        for c in tried:
            cols = _columns(markers, c, keys, present)
            cover.append(0 if cols is None else int(present[:, cols].all(axis=1).sum()))
            if cols is not None and not cover[-1]:
                empty.append("+".join(markers.labels[i] for i in cols))
        best = max(cover, default=0)
        if best == 0:
            why = (f"; {', '.join(empty)} {'is' if len(empty) == 1 else 'are'} in the file but "
                   f"{'has' if len(empty) == 1 else 'have'} no sample (NaN or (0, 0, 0) throughout)"
                   if empty else "")
            shown = [c for c in tried if c.count("+") != 2]
            three = ", or any three of each set's four pelvis markers" if len(shown) < len(tried) else ""
            problems.append(f"{role.replace('_', ' ')} (tried {', '.join(shown)}{three}{why})")
            continue
        chosen = next(c for c, n in zip(tried, cover) if n >= COVERAGE_SHARE * best)
        out[role] = "+".join(markers.labels[i] for i in _columns(markers, chosen, keys, present))
    if problems:
        raise ParameterError("gait events: the file has no marker for " + "; ".join(problems)
                             + f". Its markers: {', '.join(markers.labels) or '(none)'}. Name them with "
                             "sacrum=, left_heel=, left_toe=, right_heel=, right_toe= (\"A+B\" is the "
                             "midpoint of two markers; labels match whatever the case, prefix and separators)")
    return out
