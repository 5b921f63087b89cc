"""The paper's experiments: the saved example graphs, and a full (short) run of the report."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mocapflow.data.table import Table
from mocapflow.errors import MocapflowError
from mocapflow.experiments import graphs as G
from mocapflow.experiments.paper import PAPER_TABLE1, run_paper
from mocapflow.flow import dumps, load, run

REPO = Path(__file__).resolve().parents[1]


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
        path = run_paper(out, seeds=3, auto_seeds=1, log=lines.append)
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
