"""Interop with pandas, pyarrow and xarray: tables, motions and markers to and from other tools' types."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mocapflow import io as mio
from mocapflow import samples
from mocapflow.data import Markers, Motion
from mocapflow.data.table import Table
from mocapflow.errors import ParameterError

pd = pytest.importorskip("pandas")
pa = pytest.importorskip("pyarrow")


@pytest.fixture(scope="module")
def walk() -> Motion:
    return mio.read(samples.path("bvh/cmu_12_01_walk.bvh")).motion


def _unit(rng: np.random.Generator, shape) -> np.ndarray:
    q = rng.normal(size=shape + (4,))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


# ------------------------------------------------------------------ Table
def test_table_to_pandas_and_arrow_keep_columns_order_and_cells():
    t = Table([{"method": "hard", "d": 0.5, "n": 3}, {"method": "soft", "d": None, "ok": True}])
    df = t.to_pandas()
    assert list(df.columns) == ["method", "d", "n", "ok"]
    assert df["method"].tolist() == ["hard", "soft"] and df["d"].iloc[0] == 0.5 and np.isnan(df["d"].iloc[1])
    at = t.to_arrow()
    assert at.column_names == ["method", "d", "n", "ok"]
    assert at.column("d").to_pylist() == [0.5, None] and at.column("n").to_pylist() == [3, None]
    assert str(at.schema.field("n").type) == "int64" and str(at.schema.field("ok").type) == "bool"
    back = Table.from_pandas(df)
    assert back.columns == t.columns and back.rows[0]["n"] == 3 and back.rows[1]["d"] is None


_ROWS = st.lists(st.fixed_dictionaries({"n": st.none() | st.integers(-2**40, 2**40),
                                         "x": st.none() | st.floats(allow_nan=False, allow_infinity=False),
                                         "s": st.text(max_size=5)}), max_size=8)


@given(_ROWS)
def test_table_round_trips_through_pandas_and_arrow(rows):
    t = Table(rows)
    assert t.to_arrow().to_pylist() == t.rows
    back = Table.from_pandas(t.to_pandas())
    assert back.columns == t.columns and len(back) == len(t)
    for got, want in zip(back.rows, t.rows):
        assert got == want                       # ints with missing cells come back as equal floats


_RAGGED = st.lists(st.dictionaries(st.sampled_from(["a", "b", "source", "x"]),
                                   st.none() | st.booleans() | st.integers(-9, 9) | st.text(alphabet=',"\n ab', max_size=4),
                                   min_size=1), max_size=6)


@given(_RAGGED, _RAGGED, st.sampled_from([{}, {"source": "walk.c3d"}, {"source": "s", "p": 3}]))
def test_table_extend_table_is_extend_of_with_columns(first, rows, columns):
    import csv
    import io as stdio

    t = Table(rows)
    fast = Table(first).extend_table(t, **columns)
    plain = Table(first).extend(t.with_columns(**columns).rows if columns else t.rows)
    assert fast.rows == plain.rows and fast.columns == plain.columns
    assert all(a is not b for a, b in zip(fast.rows[len(first):], t.rows))          # copied, not shared
    back = list(csv.reader(stdio.StringIO(fast.to_csv_text())))                       # one line per row, None empty
    assert back[0] == fast.columns and len(back) == len(fast) + 1
    assert back[1:] == [["" if r.get(k) is None else str(r[k]) for k in fast.columns] for r in fast.rows]


def test_table_from_pandas_refuses_bad_input():
    with pytest.raises(ParameterError, match="needs a pandas DataFrame, got list"):
        Table.from_pandas([1, 2])
    with pytest.raises(ParameterError, match="cells must be scalars"):
        Table.from_pandas(pd.DataFrame({"a": [[1, 2]]}))


def test_missing_optional_package_is_a_one_line_parameter_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)             # import xarray -> ImportError
    mk = Markers(["A"], np.zeros((3, 1, 3)), rate=10)
    with pytest.raises(ParameterError) as err:
        mk.to_xarray()
    assert str(err.value) == ('Markers.to_xarray needs xarray, which is not installed: pip install xarray '
                              '(or pip install "mocapflow[interop]")')


# ------------------------------------------------------------------ Motion
def test_motion_wide_quaternion_dataframe(walk):
    df = walk.to_dataframe()
    assert df.shape == (walk.n_frames, 2 + 4 * walk.n_joints + 3)
    assert list(df.columns[:6]) == ["frame", "time", "Hips.w", "Hips.x", "Hips.y", "Hips.z"]
    i = walk.skeleton.index("LeftLeg")
    np.testing.assert_array_equal(df[["LeftLeg.w", "LeftLeg.x", "LeftLeg.y", "LeftLeg.z"]].to_numpy(),
                                  walk.rotations[i])
    np.testing.assert_array_equal(df[["Hips.tx", "Hips.ty", "Hips.tz"]].to_numpy(), walk.root_translation.values)
    np.testing.assert_allclose(df["time"].to_numpy(), walk.times)


def test_motion_euler_dataframes_name_axes_in_each_joints_order(walk):
    wide = walk.to_dataframe(rotations="euler")
    i = walk.skeleton.index("LeftLeg")
    order = walk.skeleton.orders[i]
    cols = [f"LeftLeg.{a}" for a in order]
    np.testing.assert_allclose(wide[cols].to_numpy(), walk.euler(i, degrees=True))
    long = walk.to_dataframe(layout="long", rotations="euler", degrees=False)
    assert list(long.columns) == ["frame", "time", "joint", "order", "X", "Y", "Z", "tx", "ty", "tz"]
    assert len(long) == walk.n_frames * walk.n_joints
    knee = long[long["joint"] == "LeftLeg"]
    np.testing.assert_allclose(knee[list(order)].to_numpy(), walk.euler(i))
    assert knee["tx"].isna().all() and not long[long["joint"] == "Hips"]["tx"].isna().any()


def test_motion_long_quaternion_rows_are_frames_of_each_joint(walk):
    long = walk.to_dataframe(layout="long")
    assert list(long.columns[:7]) == ["frame", "time", "joint", "w", "x", "y", "z"]
    q = long[["w", "x", "y", "z"]].to_numpy().reshape(walk.n_joints, walk.n_frames, 4)
    np.testing.assert_array_equal(q, walk.rotations)
    assert list(long["joint"].cat.categories) == walk.skeleton.names


def test_motion_dataframe_bad_options(walk):
    with pytest.raises(ParameterError, match="layout must be 'wide' or 'long'; got 'tall'"):
        walk.to_dataframe(layout="tall")
    with pytest.raises(ParameterError, match="rotations must be 'quaternion' or 'euler'"):
        walk.to_dataframe(rotations="matrix")


@given(st.integers(1, 30), st.integers(1, 5), st.integers(0, 2**32 - 1), st.booleans())
def test_from_arrays_round_trips_frame_major_quaternions(n, j, seed, scalar_first):
    rng = np.random.default_rng(seed)
    q = _unit(rng, (n, j))
    given_q = q if scalar_first else q[..., [1, 2, 3, 0]]
    m = Motion.from_arrays(given_q, rate=50, scalar_first=scalar_first, joints=[f"j{k}" for k in range(j)])
    assert m.rotations.shape == (j, n, 4) and m.skeleton.names[0] == "j0"
    np.testing.assert_array_equal(m.rotations, q.transpose(1, 0, 2))
    wide = m.to_dataframe()
    np.testing.assert_array_equal(wide[[f"j0.{c}" for c in "wxyz"]].to_numpy(), q[:, 0])


@given(arrays(np.float64, st.tuples(st.integers(1, 20), st.integers(1, 4), st.just(3)),
              elements=st.floats(-170, 170)))
def test_from_arrays_euler_matches_the_motions_own_euler(angles):
    m = Motion.from_arrays(angles, rate=100, sequence="ZXY", degrees=True)
    for k in range(angles.shape[1]):
        got = m.euler(k, degrees=True, unwrap=False)
        back = Motion.from_arrays(got[:, None], rate=100, sequence="ZXY", degrees=True)
        np.testing.assert_allclose(np.abs(np.sum(back.rotations[0] * m.rotations[k], axis=-1)), 1.0, atol=1e-9)


def test_from_arrays_with_a_skeleton_and_translation(walk):
    m = Motion.from_arrays(walk.rotations.transpose(1, 0, 2), rate=walk.rate, skeleton=walk.skeleton,
                           translations={"Hips": walk.root_translation.values}, up_axis="y")
    np.testing.assert_array_equal(m.rotations, walk.rotations)
    np.testing.assert_allclose(m.world_positions(), walk.world_positions())


@pytest.mark.parametrize("kwargs, message", [
    ({"rotations": np.zeros((3, 2))}, r"rotations must be quaternions \(frames, joints, 4\); got shape \(3, 2\)"),
    ({"rotations": np.zeros((3, 2, 4))}, "must be unit quaternions .* frame 0, joint 'J0' has norm 0"),
    ({"rotations": np.zeros((3, 2, 3)), "sequence": "ZXY", "joints": ["a"]}, "joints must name the 2 joints"),
    ({"rotations": np.zeros((3, 2, 4)), "sequence": "ZXY"}, r"Euler angles \(frames, joints, 3\)"),
    ({"rotations": np.full((3, 1, 3), np.inf), "sequence": "ZXY"}, "finite or NaN"),
])
def test_from_arrays_bad_input(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        Motion.from_arrays(rate=10, **kwargs)


def test_from_arrays_keeps_nan_frames_as_gaps():
    q = np.tile([1.0, 0, 0, 0], (4, 1, 1))
    q[2] = np.nan
    m = Motion.from_arrays(q, rate=10)
    assert np.isnan(m.rotations[0, 2]).all() and not np.isnan(m.rotations[0, 3]).any()


# ------------------------------------------------------------------ Markers
def test_markers_array_round_trip_and_xarray():
    xr = pytest.importorskip("xarray")
    rec = mio.read(samples.path("c3d/c3dorg_Eb015pi.c3d"))
    mk = rec.markers
    arr = mk.to_array()
    assert arr.shape == (mk.n_frames, mk.n_markers, 3)
    arr[0, 0, 0] = 1e9                                       # a copy
    assert mk.positions[0, 0, 0] != 1e9
    back = Markers.from_array(mk.positions, rate=mk.rate, labels=mk.labels, unit=mk.unit, up_axis=mk.up_axis)
    np.testing.assert_array_equal(back.positions, mk.positions)
    assert back.labels == mk.labels and back.up_axis == "z"
    da = mk.to_xarray()
    assert isinstance(da, xr.DataArray) and da.dims == ("time", "marker", "axis")
    assert da.attrs == {"rate": 50.0, "unit": "mm", "up_axis": "z"}
    np.testing.assert_array_equal(da.sel(marker="LTH2", axis="z").to_numpy(), mk["LTH2"].values[:, 2])
    np.testing.assert_allclose(da["time"].to_numpy(), mk.times)


def test_markers_from_array_bad_input():
    with pytest.raises(ParameterError, match=r"shape \(frames, markers, 3\); got \(4, 3\)"):
        Markers.from_array(np.zeros((4, 3)), rate=10)
    with pytest.raises(ParameterError, match="labels must name the 2 markers; got 1"):
        Markers.from_array(np.zeros((4, 2, 3)), rate=10, labels=["a"])
    with pytest.raises(ParameterError, match="finite or NaN"):
        Markers.from_array(np.full((4, 2, 3), np.inf), rate=10)
    assert Markers.from_array(np.zeros((4, 2, 3)), rate=10).labels == ["M0", "M1"]


# ------------------------------------------------------------------ channels, analogs, markers, events
def test_markers_to_pandas_and_xarray_carry_time_units_nan_and_fill_flags():
    xr = pytest.importorskip("xarray")
    mk = mio.read(samples.path("c3d/c3dorg_Eb015pi.c3d")).markers
    df = mk.to_pandas()
    assert df.shape == (mk.n_frames, 3 * mk.n_markers) and df.index.name == "time"
    np.testing.assert_allclose(df.index.to_numpy(), mk.start + np.arange(mk.n_frames) / 50.0)
    assert list(df.columns[:3]) == ["RFT1.x", "RFT1.y", "RFT1.z"]
    np.testing.assert_array_equal(df["LFT1.z"].to_numpy(), mk["LFT1"].values[:, 2])
    assert np.isnan(df["LFT1.x"].iloc[0])                    # LFT1 is missing in the first frame
    assert df.attrs["unit"] == "mm" and df.attrs["units"]["LTH2.y"] == "mm" and df.attrs["rate"] == 50.0
    filled = mk.fill_gaps("linear")
    assert filled.filled is not None and filled.filled.sum() > 0
    fdf = filled.to_pandas()
    assert fdf["LFT1.filled"].dtype == bool and fdf.shape[1] == 4 * mk.n_markers
    np.testing.assert_array_equal(fdf[[f"{lab}.filled" for lab in mk.labels]].to_numpy(), filled.filled)
    da = filled.to_xarray()
    np.testing.assert_array_equal(da["filled"].to_numpy(), filled.filled)
    assert da["filled"].dims == ("time", "marker")
    assert "filled" not in mk.to_xarray().coords and isinstance(da, xr.DataArray)


def test_analogs_to_pandas_and_xarray_keep_labels_units_and_times():
    xr = pytest.importorskip("xarray")
    an = mio.read(samples.path("c3d/c3dorg_Eb015pi.c3d")).analogs
    df = an.to_pandas()
    assert list(df.columns) == an.labels and df.shape == (1800, 16)
    assert df.attrs["units"]["FZ1"] == "nt" and df.attrs["units"]["MX1"] == "ntmm" and df.attrs["rate"] == 200.0
    np.testing.assert_allclose(df.index.to_numpy()[:3], an.start + np.array([0, 0.005, 0.01]))
    assert df["FX1"].iloc[0] == pytest.approx(-26.66000044)
    da = an.to_xarray()
    assert isinstance(da, xr.DataArray) and da.dims == ("time", "channel")
    assert da.sel(channel="MZ2")["unit"].item() == "ntmm"
    np.testing.assert_array_equal(da.sel(channel="FZ2").to_numpy(), an["FZ2"].values)


def test_channels_to_pandas_and_xarray_of_each_kind():
    xr = pytest.importorskip("xarray")
    from mocapflow.data import QuaternionChannel, VectorChannel

    rec = mio.read(samples.path("opensim/pyomeca_inverse_kin.mot"))
    c = rec.channels["thorax_tz"]
    df = c.to_pandas()
    assert list(df.columns) == ["thorax_tz"] and df.attrs["unit"] == "m" and df.attrs["rate"] == 100.0
    assert df.index.name == "time" and df.index[0] == pytest.approx(1.56)
    np.testing.assert_array_equal(df["thorax_tz"].to_numpy(), c.values)
    da = c.to_xarray()
    assert da.dims == ("time",) and da.name == "thorax_tz" and da.attrs == {"unit": "m", "rate": 100.0}
    v = np.arange(12.0).reshape(4, 3)
    v[1] = np.nan
    vec = VectorChannel(v, times=[0.0, 0.1, 0.3, 0.7], name="LASI", unit="mm")
    vdf = vec.to_pandas()
    assert list(vdf.columns) == ["LASI.x", "LASI.y", "LASI.z"] and vdf.attrs["rate"] is None
    assert vdf.index.tolist() == [0.0, 0.1, 0.3, 0.7] and np.isnan(vdf.iloc[1]).all()
    vda = vec.to_xarray()
    assert vda.dims == ("time", "component") and "rate" not in vda.attrs
    assert vda.sel(component="z").to_numpy()[3] == 11.0
    q = QuaternionChannel(np.tile([1.0, 0, 0, 0], (3, 1)), rate=10, name="hip")
    assert list(q.to_pandas().columns) == ["hip.w", "hip.x", "hip.y", "hip.z"]
    assert q.to_xarray()["component"].to_numpy().tolist() == ["w", "x", "y", "z"]


def test_events_to_pandas_and_xarray(shared_data):
    xr = pytest.importorskip("xarray")
    ev = mio.read(shared_data / "c3d/vicon_PiG_Motion3_FF.c3d").events
    df = ev.to_pandas()
    assert len(df) == 12 and df.index.name == "time" and list(df.columns) == ["label", "context", "icon"]
    assert df.index.is_monotonic_increasing and df.index[0] == pytest.approx(ev.times[0])
    assert (df["context"] + " " + df["label"]).value_counts().to_dict() == {
        "Left Foot Off": 3, "Left Foot Strike": 3, "Right Foot Off": 3, "Right Foot Strike": 3}
    ds = ev.to_xarray()
    assert isinstance(ds, xr.Dataset) and ds["time"].attrs["unit"] == "s"
    np.testing.assert_array_equal(ds["time"].to_numpy(), ev.times)
    assert ds["label"].to_numpy().tolist() == [e.label for e in ev]


def test_unknown_names_are_key_and_parameter_errors_naming_the_close_ones(shared_data):
    from mocapflow.errors import UnknownNameError

    rec = mio.read(samples.path("opensim/pyomeca_inverse_kin.mot"))
    with pytest.raises(KeyError) as info:
        rec.channels["elbow_flexon"]
    assert isinstance(info.value, ParameterError) and isinstance(info.value, UnknownNameError)
    assert str(info.value).startswith("unknown channel 'elbow_flexon'; did you mean 'elbow_flexion'?")
    assert rec.channels.get("elbow_flexon") is None and "elbow_flexion" in rec.channels
    pig = mio.read(shared_data / "c3d/vicon_PiG_Motion3_FF.c3d")
    with pytest.raises(UnknownNameError, match=r"unknown marker 'LKNEE'; did you mean 'LKNE'"):
        pig.markers["LKNEE"]
    with pytest.raises(KeyError, match=r"unknown analog channel 'Fz 1'; did you mean 'Fz1'"):
        pig.analogs.index("Fz 1")
