"""Markers, Analogs, Events and Recording."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from mocapflow.data import Analogs, Event, Events, Markers, Recording, VectorChannel
from mocapflow.errors import ParameterError


def walk_markers():
    t = np.arange(20) / 10.0
    pos = np.stack([np.stack([t, 2 * t, 0 * t + k], axis=1) for k in range(3)], axis=1)  # (20, 3, 3)
    pos[5:8, 1] = np.nan
    pos[:2, 2] = np.nan
    return Markers(["Subj:A", "Subj:B", "C"], pos, 10.0, start=0.5, unit="mm")


def test_markers_basics():
    m = walk_markers()
    assert (m.n_markers, m.n_frames) == (3, 20) and m.times[0] == 0.5
    assert isinstance(m["Subj:B"], VectorChannel) and m["Subj:B"].unit == "mm"
    assert np.shares_memory(m["C"].values, m.positions)
    assert m.nan_fraction == pytest.approx(5 / 60)
    with pytest.raises(ParameterError, match="unknown marker"):
        m["B"]
    with pytest.raises(ParameterError, match=r"\(N, 2, 3\)"):
        Markers(["a", "b"], np.zeros((4, 3, 3)), 10)
    assert pickle.loads(pickle.dumps(m)).labels == m.labels


def test_markers_fill_and_resample():
    m = walk_markers()
    f = m.fill_gaps("linear")
    np.testing.assert_allclose(f.positions[5:8, 1], m.positions[5:8, 0] + [0, 0, 1], atol=1e-12)
    assert np.isnan(f.positions[:2, 2]).all()  # leading gap stays
    short = m.fill_gaps("linear", max_gap=0.2)
    assert np.isnan(short.positions[5:8, 1]).all()
    r = m.resample(20.0)
    assert r.rate == 20 and r.n_frames == 39 and r.start == 0.5
    np.testing.assert_allclose(r.positions[1, 0], [0.05, 0.1, 0.0])


def test_analogs_and_events():
    a = Analogs(["Fz", "EMG"], np.ones((8, 2)), 1000.0, start=0.1, units=["N", "V"])
    assert a["Fz"].unit == "N" and a["EMG"].rate == 1000 and a.times[0] == 0.1
    with pytest.raises(ParameterError):
        Analogs(["Fz"], np.ones((8, 2)), 1000.0)
    ev = Events([Event(2.0, "Foot Off", "Left", 2), (1.0, "Foot Strike", "Left", 1)])
    assert ev.times.tolist() == [1.0, 2.0] and len(ev.select(label="Foot Off")) == 1
    rec = Recording(markers=walk_markers(), analogs=a, events=ev, metadata={"format": "x", "path": "p"})
    back = pickle.loads(pickle.dumps(rec))
    assert back.events == ev and back.analogs.labels == ["Fz", "EMG"] and back.loaded


def test_lazy_recording_loads_once():
    calls = []

    def loader():
        calls.append(1)
        return {"markers": walk_markers(), "metadata": {"n_frames": 20}}

    rec = Recording(metadata={"format": "x", "n_frames": None}, loader=loader)
    assert not rec.loaded and calls == [] and "not loaded" in repr(rec)
    assert rec.markers.n_frames == 20 and rec.n_frames == 20 and calls == [1]
    assert rec.motion is None and calls == [1]


def test_recording_channels_keep_their_close_name_error_through_load_and_pickle():
    from mocapflow.data import ScalarChannel
    from mocapflow.errors import UnknownNameError

    knee = ScalarChannel([1.0, 2.0], rate=10, name="LKneeAngles", unit="deg")
    lazy = Recording(metadata={"path": "x.mot"}, loader=lambda: {"channels": {"LKneeAngles": knee}})
    for rec in (lazy, pickle.loads(pickle.dumps(Recording(channels={"LKneeAngles": knee})))):
        assert rec.channels["LKneeAngles"] is not None and rec.channels.get("LKneeAngle") is None
        with pytest.raises(UnknownNameError, match=r"^unknown channel 'LKneeAngle'; did you mean 'LKneeAngles'\? "
                                                   r"\(1 channel\)$"):
            rec.channels["LKneeAngle"]
    with pytest.raises(ParameterError, match=r"unknown marker 'B'; did you mean 'Subj:B'"):
        walk_markers().index("B")
