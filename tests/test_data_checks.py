"""Bad input to the notebook-facing constructors is a one-line ParameterError naming the argument (issue 31, item 7)."""

from __future__ import annotations

import numpy as np
import pytest

from mocapflow.data import Analogs, Markers, Motion, QuaternionChannel, ScalarChannel, Skeleton, VectorChannel
from mocapflow.errors import ParameterError

POS = np.zeros((10, 2, 3))
TEXT = np.full((10, 2, 3), "a")


@pytest.mark.parametrize("make, message", [
    (lambda: Markers.from_array(POS, rate=None), "rate must be a positive number of Hz; got None"),
    (lambda: Markers.from_array(POS, rate="100"), "rate must be a positive number of Hz; got '100'"),
    (lambda: Markers.from_array(POS, rate=True), "rate must be a positive number of Hz; got True"),
    (lambda: Markers.from_array(POS, rate=-1), "rate must be a positive number of Hz; got -1"),
    (lambda: Markers.from_array(TEXT, rate=100), "positions must be numbers; got an array of <U1 (text)"),
    (lambda: Markers.from_array(POS, rate=100, labels=["LHEE", "LHEE"]),
     "marker labels must be unique; repeated: ['LHEE']"),
    (lambda: Markers.from_array(np.zeros((2, 10, 3)), rate=100, labels=[f"M{i}" for i in range(2)]),
     "labels must name the 10 markers; got 2 labels"),
    (lambda: Motion.from_arrays(np.zeros((10, 2, 3)), rate=None, sequence="ZXY"),
     "rate must be a positive number of Hz; got None"),
    (lambda: Motion.from_arrays(np.zeros((10, 2, 3)), rate=100, sequence="ZXY", degrees="yes"),
     "degrees must be True or False; got 'yes'"),
    (lambda: Motion.from_arrays(np.tile([1.0, 0, 0, 0], (10, 2, 1)), rate=100, scalar_first=1),
     "scalar_first must be True or False; got 1"),
    (lambda: Motion.from_arrays(TEXT, rate=100, sequence="ZXY"), "rotations must be numbers; got an array of <U1"),
    (lambda: Motion.from_arrays(np.zeros((10, 2, 3)), rate=100, sequence="ZXY", parents=[1, 0]),
     "joint 'J0': parent index 1 must be -1: the first joint is a root; parents precede their children"),
    (lambda: Skeleton(["a", "b", "c"], [-1, 2, 0], np.zeros((3, 3))),
     "joint 'b': parent index 2 must be -1 or an earlier joint (0..0); parents precede their children"),
    (lambda: ScalarChannel(np.array(["a", "b"]), rate=10), "channel values must be numbers; got an array of <U1"),
    (lambda: VectorChannel(np.zeros((4, 3)), rate="fast"), "rate must be a positive number of Hz; got 'fast'"),
    (lambda: ScalarChannel(np.zeros(3), times=["0", "x", "2"]), "times must be numbers"),
    (lambda: ScalarChannel([[1.0], [2.0, 3.0]], rate=10), "channel values must be a regular array of numbers"),
    (lambda: QuaternionChannel.from_euler(np.zeros((4, 3)), "ZXY", degrees="no", rate=10),
     "degrees must be True or False; got 'no'"),
    (lambda: Analogs(["Fz1"], np.zeros((10, 1)), rate=None), "rate must be a positive number of Hz; got None"),
    (lambda: Analogs(["Fz1"], np.full((10, 1), "x"), rate=1000), "analog values must be numbers"),
])
def test_bad_input_is_one_line_parameter_error(make, message):
    with pytest.raises(ParameterError) as info:
        make()
    text = str(info.value)
    assert message in text
    assert "\n" not in text


def test_good_input_still_accepted_as_numbers():
    m = Markers.from_array(POS, rate=np.float32(100.0), labels=["a", "b"])
    assert m.rate == 100.0 and m.positions.dtype == np.float64
    assert ScalarChannel(np.arange(3), rate=np.array(50)).rate == 50.0
    motion = Motion.from_arrays(np.zeros((5, 1, 3)), rate=120, sequence="ZXY", degrees=np.bool_(True))
    assert motion.euler(0, degrees=True).shape == (5, 3)
    # Files keep their labels as written: a C3D may repeat one (the constructor allows it, from_array does not).
    assert Markers(["a", "a"], POS, rate=100).labels == ["a", "a"]
