"""The CLI frame and ``mocapflow demo``."""

from __future__ import annotations

import subprocess
import sys

from mocapflow.cli import main


def test_demo_prints_what_it_did(capsys):
    assert main(["demo", "--length", "256"]) == 0
    out = capsys.readouterr().out
    assert "Round trip: max error" in out
    err = float(out.split("max error ")[1].split(" rad")[0])
    assert err < 1e-12
    assert "levels 7…0" in out and "Compression" in out


def test_bad_parameters_are_one_line_errors_with_exit_2(capsys):
    assert main(["demo", "--length", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mocapflow demo: error:") and "--length" in err


def test_console_script_runs_as_a_module():
    proc = subprocess.run([sys.executable, "-m", "mocapflow.cli", "--version"], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.startswith("mocapflow ")
    proc = subprocess.run([sys.executable, "-m", "mocapflow.cli"], capture_output=True, text=True)
    assert proc.returncode == 2 and "COMMAND" in proc.stdout
