"""The force plates' threshold and the other foot's delay (mocapflow_gait.detect, steps 7 and 8 of
docs/gait-events.md), on synthetic plates and a synthetic walk whose numbers are known."""

from __future__ import annotations

import numpy as np
import pytest
from gait_synthetic import synthetic_walk

from mocapflow.data.analogs import Analogs
from mocapflow.data.events import Event, Events
from mocapflow_gait import detect
from mocapflow_gait.detect import FOOT_OFF, FOOT_STRIKE, detect_from_markers, snap_to_plates

RATE = 1000.0


def _plate(peak: float, unit: str, on: float = 1.0, rise_s: float = 0.1) -> Analogs:
    """One plate loaded from ``on`` s: the force ramps linearly to ``peak`` over ``rise_s``, holds,
    and falls the same way 0.5 s later."""
    t = np.arange(int(3 * RATE)) / RATE
    up = np.clip((t - on) / rise_s, 0, 1)
    down = np.clip((on + 0.5 + rise_s - t) / rise_s, 0, 1)
    return Analogs(["Fz1"], (peak * np.minimum(up, down))[:, None], RATE, units=[unit])


@pytest.mark.parametrize("peak", [300.0, 900.0])
def test_a_plate_in_newtons_is_loaded_at_a_fixed_force_whoever_walks(peak):
    # a child (300 N) and an adult (900 N): the plate counts as loaded from PLATE_THRESHOLD_N on
    strike = Events([Event(1.02, FOOT_STRIKE, "Left", 1), Event(1.58, FOOT_OFF, "Left", 2)])
    timed = snap_to_plates(strike, _plate(peak, "N"))
    rise = 0.1 * detect.PLATE_THRESHOLD_N / peak
    assert [e.time for e in timed] == pytest.approx([1.0 + rise, 1.6 - rise], abs=0.5 / RATE)


@pytest.mark.parametrize("unit", ["V", ""])
def test_a_plate_in_other_units_is_loaded_at_a_share_of_its_largest_load(unit):
    strike = Events([Event(1.02, FOOT_STRIKE, "Left", 1)])
    timed = snap_to_plates(strike, _plate(5.0, unit))
    assert timed[0].time == pytest.approx(1.0 + 0.1 * detect.PLATE_THRESHOLD_SHARE, abs=0.5 / RATE)


def test_without_a_threshold_in_newtons_every_plate_takes_the_share(monkeypatch):
    monkeypatch.setattr(detect, "PLATE_THRESHOLD_N", None)
    timed = snap_to_plates(Events([Event(1.02, FOOT_STRIKE, "Left", 1)]), _plate(900.0, "N"))
    assert timed[0].time == pytest.approx(1.0 + 0.1 * detect.PLATE_THRESHOLD_SHARE, abs=0.5 / RATE)


def _walk_with_one_plate():
    """The synthetic walk, and a plate that the left foot loads 20 ms after its second marker strike."""
    markers, _ = synthetic_walk()
    alone = detect_from_markers(markers)
    left = alone.select(FOOT_STRIKE, "Left").times
    t = np.arange(int(markers.times[-1] * RATE)) / RATE
    on = float(left[1]) + 0.02
    force = np.where((t >= on) & (t < on + 0.6), 700.0, 0.0)
    return markers, alone, Analogs(["Fz1"], force[:, None], RATE, units=["N"]), on


def test_a_foot_without_plate_events_takes_the_other_foots_delay():
    markers, alone, analogs, on = _walk_with_one_plate()
    timed = detect_from_markers(markers, analogs=analogs)
    delay = on - alone.select(FOOT_STRIKE, "Left").times[1]
    right = timed.select(FOOT_STRIKE, "Right").times
    assert len(right) >= 2
    assert right == pytest.approx(alone.select(FOOT_STRIKE, "Right").times + delay, abs=1e-3)
    # the left foot's own other strikes are timed by its pattern; its foot offs and the right's, with no
    # plate off on either foot, keep their marker times
    assert timed.select(FOOT_OFF, "Left").times == pytest.approx(alone.select(FOOT_OFF, "Left").times)
    assert timed.select(FOOT_OFF, "Right").times == pytest.approx(alone.select(FOOT_OFF, "Right").times)


def test_the_other_foots_delay_can_be_left_out(monkeypatch):
    monkeypatch.setattr(detect, "OTHER_FOOT_DELAY", False)
    markers, alone, analogs, _ = _walk_with_one_plate()
    timed = detect_from_markers(markers, analogs=analogs)
    assert timed.select(FOOT_STRIKE, "Right").times == pytest.approx(alone.select(FOOT_STRIKE, "Right").times)
