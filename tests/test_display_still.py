"""What a saved notebook keeps of a ``mocapflow.show`` widget (src/mocapflow/display/widget.py, loader.js)
and the still image beside its widget view (src/mocapflow/display/still.py).

The synced state (what nbclient and JupyterLab store in a notebook's metadata) is small: the loader as
``_esm``, not the 1.5 MB bundle, and no samples; the bundle and the data come by anywidget commands (the
commands answer what the built files and the payloads hold). Each output's mime bundle carries a PNG
drawn from the payloads: decoded, its size and its pixels are checked (the curves' colours are there,
a run's failed node is drawn in the failed colour).
"""

from __future__ import annotations

import base64
import hashlib
import io
import json

import numpy as np
import pytest

import mocapflow
from mocapflow import io as mio
from mocapflow import samples
from mocapflow.data import Analogs, Markers, ScalarChannel
from mocapflow.display import still
from mocapflow.display import widget as W

pytest.importorskip("anywidget")
pytestmark = pytest.mark.skipif(not (W.STATIC / "widget.js").is_file(), reason="the widget is not built: make widget")

BVH = "bvh/cmu_12_01_walk.bvh"
C3D = "c3d/c3dorg_Eb015pi.c3d"


def _decode(png: bytes) -> np.ndarray:
    from matplotlib.image import imread

    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    return imread(io.BytesIO(png), format="png")


def _share_of(image: np.ndarray, rgb: str, within: float = 40) -> float:
    """The share of pixels of ``image`` (H, W, 3|4) within ``within``/255 per channel of the colour
    ``#rrggbb`` (antialiased thin lines are blends of their colour and the background)."""
    want = np.array([int(rgb[i:i + 2], 16) / 255 for i in (1, 3, 5)])
    return float(np.mean(np.all(np.abs(image[..., :3] - want) < within / 255, axis=-1)))


@pytest.fixture(scope="module")
def motion():
    return mio.read(samples.path(BVH)).motion


def test_the_saved_state_holds_the_loader_not_the_bundle_nor_the_samples(motion):
    w = mocapflow.show(motion)
    w._repr_mimebundle_()                                            # displayed, as in a notebook
    state = w.get_state()
    assert state["_esm"] == W.LOADER.read_text(encoding="utf-8") and len(state["_esm"]) < 4000
    assert "previews" not in state and "graph" not in state
    assert len(json.dumps(state)) < 6000                            # the whole synced state, samples excluded
    assert state["labels"] == ["cmu_12_01_walk"] and state["views"] == ["player", "plot"]
    g = mocapflow.show(_graph())
    assert "graph" not in g.get_state() and len(json.dumps(g.get_state())) < 6000


def test_the_code_command_answers_the_built_bundle_keyed_by_its_hash(motion):
    w = mocapflow.show(motion)
    js, css = (W.STATIC / "widget.js").read_bytes(), (W.STATIC / "widget.css").read_bytes()
    answer, buffers = w._code({}, [])
    assert buffers == [js, css] and len(js) > 100_000
    assert answer["version"] == w._bundle == hashlib.sha256(js + b"\0" + css).hexdigest()[:16]


def test_the_payload_command_answers_the_data_and_a_change_is_announced(motion):
    w = mocapflow.show(motion, max_points=200)
    answer, buffers = w._payload({}, [])
    assert buffers == [] and answer["previews"] == w.previews and len(answer["previews"][0]["t"]) == 200
    before = w._revision
    w.previews = W.timed_payload(motion, max_points=100)["previews"]
    assert w._revision == before + 1
    assert len(w._payload({}, [])[0]["previews"][0]["t"]) == 100


def test_an_output_carries_the_widget_view_and_its_still_image(motion):
    data, _ = mocapflow.show(motion)._repr_mimebundle_()
    assert set(data) == {"text/plain", "application/vnd.jupyter.widget-view+json", "image/png"}
    image = _decode(base64.b64decode(data["image/png"]))
    assert image.shape[:2] == (240, 720)                             # 9 × 3 in at 80 dpi
    side, plot = image[:, 50:240], image[:, 302:576]                 # the two axes (still.timed_png)
    assert _share_of(side, "#2f6fd0", 16) > 0.002                    # the bones of the side view
    assert _share_of(side, "#ff7f0e") == 0                           # no curve there
    assert _share_of(plot, "#1f77b4", 16) > 0.0008 and _share_of(plot, "#ff7f0e") > 0.002   # curves C0, C1


def test_the_still_of_markers_and_of_signals():
    rec = mio.read(samples.path(C3D))
    markers = _decode(still.timed_png(**_traits(rec.markers)))
    assert markers.shape[:2] == (240, 720) and _share_of(markers[:, 50:240], "#d0452f") > 0.002     # the marker dots
    t = np.arange(500) / 100
    signal = ScalarChannel(np.sin(2 * np.pi * t), rate=100, name="s", unit="N")
    alone = _decode(still.timed_png(**_traits(signal)))
    assert alone.shape[:2] == (240, 528) and _share_of(alone, "#1f77b4") > 0.002       # the plot alone
    analogs = Analogs([f"A{i}" for i in range(9)], np.outer(t, np.arange(9)), rate=100, units=["V"] * 9)
    names, values, unit = still._curves(W.timed_payload(analogs)["previews"][0])
    assert len(names) == still.MAX_CURVES + 1 and values.shape == (500, still.MAX_CURVES + 1)


def test_a_gap_and_a_marker_never_seen_draw_without_error():
    pos = np.random.default_rng(1).normal(size=(120, 3, 3))
    pos[:, 2] = np.nan                                               # never seen
    pos[10:40, 0] = np.nan                                           # a gap
    png = still.timed_png(**_traits(Markers(["A", "B", "C"], pos, rate=100.0)))
    assert _decode(png).shape[:2] == (240, 720)


def _graph():
    from mocapflow.flow import Graph

    g = Graph(name="still test")
    g.add("mocapflow.synthetic.knee", "src", {"frames": 128})
    g.add("mocapflow.select.joints", "pick", {"joints": "NoSuchJoint"})
    g.connect("src.out", "pick.motion")
    return g


def test_the_still_of_a_graph_colours_a_run_s_states():
    from mocapflow.flow import run

    g = _graph()
    plain = _decode(still.graph_png(W.graph_payload(g)))
    assert _share_of(plain, "#f8d7d7", 3) == 0 and _share_of(plain, "#d9f2dc", 3) == 0   # white before a run
    result = run(g, executor="inline", cache=False)
    image = _decode(still.graph_png(W.graph_payload(g, result=result)))
    w = image.shape[1]
    assert _share_of(image[:, :w // 2], "#d9f2dc", 3) > 0.3          # the finished source, first column
    assert _share_of(image[:, w // 2:], "#f8d7d7", 3) > 0.3          # the failed node, second column
    data, _ = mocapflow.show(g, result=result)._repr_mimebundle_()
    assert np.array_equal(_decode(base64.b64decode(data["image/png"])), image)


def _traits(obj) -> dict:
    p = W.timed_payload(obj)
    return {"previews": p["previews"], "labels": p["labels"]}
