"""The paper's experiments: the saved example graphs, and a full (short) run of the report."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mocapflow.data.table import Table
from mocapflow.errors import MocapflowError
from mocapflow.experiments import codec_curve as K
from mocapflow.experiments import graphs as G
from mocapflow.experiments.paper import PAPER_TABLE1, run_paper
from mocapflow.flow import dumps, load, run

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("MOCAPFLOW_SHARED_DATA", REPO.parent / "shared" / "data"))
MEASUREMENTS = SHARED.parent / "docs" / "measurements.md"
"""ACL's figures, measured outside the project (the codec's rate–distortion section reads them)."""


@pytest.mark.parametrize("name", sorted(G.EXAMPLES()))
def test_example_graphs_are_what_the_builders_make(name):
    path = REPO / "examples" / "graphs" / name
    assert path.read_text() == dumps(G.EXAMPLES()[name]), \
        f"examples/graphs/{name} is stale: python -m mocapflow.experiments.graphs examples/graphs"
    assert load(path).validate() == []


def test_example_graph_runs_from_the_cli(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "mocapflow", "run", str(REPO / "examples/graphs/table2_compression.json")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    rows = Table.read(tmp_path / "table2.csv")
    assert len(rows) == 9 and (tmp_path / "figure5b.png").stat().st_size > 10_000
    lifting = rows.where(method="lifting, drop 8").rows[0]
    assert lifting["kept_share"] == 0.5 and lifting["kept"] == 768 and 0 < lifting["sum_dq_exact"] < 1


def test_denoising_graph_rows(tmp_path):
    g = G.denoising_graph(G.PAPER_KNEE, sweep="sigma_deg=2; seed=0:3", results="")
    result = run(g, executor="threads")
    table = result["table.result"]
    methods = set(table.column("method"))
    assert len(methods) == len(G.DENOISERS) + 2 and len(table) == 3 * len(methods)
    assert all(math.isfinite(r["sum_dq"]) and r["sum_dq"] > 0 for r in table)
    noisy = table.where(method="noisy (no denoising)", seed=0).rows[0]["sum_dq"]
    butter = table.where(method="Butterworth 6 Hz on Euler", seed=0).rows[0]["sum_dq"]
    assert butter < 0.6 * noisy


def test_measuring_nodes_name_the_node_behind_each_label():
    g = G.denoising_graph(G.PAPER_KNEE, sweep="sigma_deg=2; seed=0:2", results="")
    nodes = G.measuring_nodes(g)
    assert nodes["noisy (no denoising)"] == G.NOISY and nodes["lifting hard (eq. 8, paper)"] == G.distance_id("hard")
    assert len(nodes) == len(G.DENOISERS) + 2
    c = G.compression_graph(G.PAPER_KNEE, results="")
    assert [G.measuring_nodes(c)[f"lifting, drop {d}"] for d in G.DROPS] == \
        [G.compression_measures(d)[0] for d in G.DROPS]
    g.set(G.distance_id("soft"), label="noisy (no denoising)")
    with pytest.raises(MocapflowError, match="both write the method label"):
        G.measuring_nodes(g)


def _relabelled(build):
    """``build``, with every measuring node's label given underscores for spaces."""
    def build_relabelled(*args, **kwargs):
        g = build(*args, **kwargs)
        for label, nid in G.measuring_nodes(g).items():
            g.set(nid, label=label.replace(" ", "_"))
        return g
    return build_relabelled


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The paper report (3 seeds) of graphs whose measuring nodes were all renamed: the report joins
    rows on node ids, so it is still written, with the new labels only (one run for every test below)."""
    out = tmp_path_factory.mktemp("paper")
    with pytest.MonkeyPatch.context() as mp:
        for name in ("denoising_graph", "compression_graph", "rate_distortion_graph", "threshold_sweep_graph",
                     "all_joints_graph"):
            mp.setattr(G, name, _relabelled(getattr(G, name)))
        lines: list[str] = []
        started = time.monotonic()
        path = run_paper(out, seeds=3, auto_seeds=1, log=lines.append, measurements=MEASUREMENTS)
        (out / "run.log").write_text("\n".join(lines + [f"wall {time.monotonic() - started:.3f}"]))
        return path


def test_the_closing_line_says_the_whole_run_and_the_report_holds_every_section(report):
    *lines, wall = (report.parent / "run.log").read_text().splitlines()
    done = re.fullmatch(r"Done in (\d+) s\. Report: .*report\.md", lines[-1])
    assert done, lines[-1]
    assert abs(int(done.group(1)) - float(wall.split()[1])) <= 1.0
    text = report.read_text()
    assert text.index("## Why our numbers differ") < text.index("## Automatic denoising")
    assert "| GCV spline (tangent) | all |" in text and "| GCV spline (Euler) | all |" in text
    assert f"Produced by `mocapflow experiment paper` in {done.group(1)} s." in text


def test_renaming_display_labels_leaves_the_report_computable(report):
    old = set(G.measuring_nodes(G.denoising_graph(G.PAPER_KNEE), G.all_joints_graph("sample:bvh/*.bvh")))
    text = report.read_text()
    assert "lifting_hard_(eq._8,_paper)" in text and "tangent-space_low-pass_6_Hz" in text
    assert [label for label in old if label in text] == []
    t1 = Table.read(report.parent / "table1_cmu12_120hz.csv")
    assert "noisy_(no_denoising)" in t1.column("method")


def test_report_has_the_tables_and_figures(report):
    text = report.read_text()
    out = report.parent
    for heading in ("## Table 1: noise reduction", "## Table 2: compression", "### Rate–distortion",
                    "### The best threshold per noise level", "### Every joint of every recording",
                    "### Where Euler-angle filtering breaks", "## Why our numbers differ"):
        assert heading in text
    assert "D_eq10" in text and "sum_dq" in text
    for fig in ("figure3_data.png", "figure5a_denoising.png", "figure5b_compression.png", "rate_distortion.png",
                "threshold_sweep.png", "euler_breaks.png"):
        assert (out / fig).stat().st_size > 10_000, fig
        assert f"]({fig})" in text
    assert len(list((out / "graphs").glob("*.json"))) >= 10


def test_report_tables_have_the_expected_rows_and_finite_values(report):
    out = report.parent
    t1 = Table.read(out / "table1_cmu12_120hz.csv")
    assert sorted(set(t1.column("sigma_deg"))) == [s for s, *_ in PAPER_TABLE1]
    assert len(t1) == 3 * (len(G.DENOISERS) + 2) and set(t1.column("n")) == {3}
    assert all(math.isfinite(v) for v in t1.column("sum_dq_mean") + t1.column("D_eq10_mean"))
    raw = Table.read(out / "table1_cmu12_120hz_runs.csv")
    assert len(raw) == 3 * 3 * (len(G.DENOISERS) + 2)
    t2 = Table.read(out / "table2_cmu12_120hz.csv")
    drops = [r for r in t2 if r["method"].startswith("lifting")]
    assert [r["kept_share"] for r in drops] == [0.5, 0.25, 0.125]
    assert drops[0]["sum_dq_exact"] < drops[1]["sum_dq_exact"] < drops[2]["sum_dq_exact"]
    assert all(r["nbytes"] > 0 for r in drops)
    joints = Table.read(out / "all_joints.csv")
    assert {"cmu_12_01_walk", "cmu_131_02_start_walk_stop"} <= set(joints.column("recording"))
    assert all(math.isfinite(v) for v in joints.column("sum_dq"))


def test_the_whole_motion_rate_distortion_has_the_codec_and_the_drop_levels_scheme(report):
    out, text = report.parent, report.read_text()
    assert (out / "codec_rate_distortion.png").stat().st_size > 30_000
    assert "](codec_rate_distortion.png)" in text and "### Rate–distortion of the whole motion" in text
    rows = Table.read(out / "codec_rate_distortion.csv")
    seconds = 524 / 120.00048  # cmu_12_01_walk.bvh, the whole file, 31 joints
    codec = rows.where(scheme=K.CODEC, rate_hz=120.0).rows
    assert [r["tolerance_pct"] for r in codec] == pytest.approx([100 * s for s in K.SHARES])
    for r in codec:
        assert r["max_error_pct"] <= r["tolerance_pct"]
        assert r["bytes_per_joint_s"] == pytest.approx(r["bytes"] / 31 / seconds)
    # the encoder spends its slack, except at 1 %, where the 0.5° bound on local rotations binds first
    assert all(r["max_error_pct"] > 0.9 * r["tolerance_pct"] for r in codec[:-1])
    assert [r["bytes"] for r in codec] == sorted((r["bytes"] for r in codec), reverse=True)
    assert 5_000 < codec[0]["bytes"] < 40_000 and codec[-1]["bytes"] < 0.6 * codec[0]["bytes"]
    drops = rows.where(scheme=K.DROP).rows
    assert [str(r["levels_dropped"]) for r in drops] == list(G.DROPS) and {r["frames"] for r in drops} == {512}
    assert drops[0]["bytes"] > drops[1]["bytes"] > drops[2]["bytes"]
    assert 0.1 < drops[0]["max_error_pct"] < drops[1]["max_error_pct"] < drops[2]["max_error_pct"] < 10
    ours = {r["rate_hz"]: r for r in rows.where(scheme=K.CODEC, tolerance_pct=0.05)}
    assert ours[30.0]["frames"] == 131 and ours[30.0]["max_error_pct"] <= 0.05


@pytest.mark.skipif(not MEASUREMENTS.is_file(), reason=f"ACL's figures are not here ({MEASUREMENTS})")
def test_the_whole_motion_rate_distortion_has_acl_beside_the_codec(report):
    text = report.read_text()
    rows = Table.read(report.parent / "codec_rate_distortion.csv")
    acl = rows.where(scheme=K.ACL).rows
    assert [(r["rate_hz"], r["frames"], r["bytes_per_joint_s"], r["tolerance_pct"]) for r in acl] == \
        [(120.0, 524, 263.7, 0.05), (30.0, 131, 82.4, 0.05)]
    assert K.acl_figures(MEASUREMENTS)["cmu_12_01_walk.bvh"] == (263.7, 82.4)
    ours = {r["rate_hz"]: r for r in rows.where(scheme=K.CODEC, tolerance_pct=0.05)}
    for r in acl:  # the codec is smaller than ACL at both rates, by the factors the text states
        assert ours[r["rate_hz"]]["bytes_per_joint_s"] < r["bytes_per_joint_s"]
        ratio = r["bytes_per_joint_s"] / ours[r["rate_hz"]]["bytes_per_joint_s"]
        assert f"at {r['rate_hz']:g} Hz ACL takes {r['bytes_per_joint_s']:.1f} B/(joint·s)" in text
        assert f"({ratio:.2f}× smaller)" in text
    assert text.count("| ACL (measured elsewhere, measurements.md) | whole file |") == 2


def test_without_the_measurements_file_the_section_says_so_and_draws_the_codec_alone(report, tmp_path):
    missing = tmp_path / "docs" / "measurements.md"
    assert K.acl_figures(missing) is None
    rows = Table([r for r in Table.read(report.parent / "codec_rate_distortion.csv") if r["scheme"] != K.ACL])
    text = K.write(tmp_path, rows, "cmu_12_01_walk.bvh", missing, found=False)
    assert f"looked for at `{missing}`) are not on this machine: the codec is drawn without them." in text
    assert "ACL takes" not in text and "| ACL" not in text
    assert (tmp_path / "codec_rate_distortion.png").stat().st_size > 20_000
    assert len(Table.read(tmp_path / "codec_rate_distortion.csv")) == len(rows)
