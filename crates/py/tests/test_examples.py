"""The examples run as shipped."""

import os
import runpy
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_quickstart_runs(capsys):
    runpy.run_path(str(EXAMPLES / "quickstart.py"), run_name="__main__")
    assert "Wh/km" in capsys.readouterr().out


def test_notebook_runs_and_writes_its_figures(tmp_path, monkeypatch, capsys):
    pytest.importorskip("matplotlib")
    monkeypatch.setenv("TRACTIVE_EXAMPLE_OUT", str(tmp_path))
    monkeypatch.delenv("DISPLAY", raising=False)
    runpy.run_path(str(EXAMPLES / "notebook.py"), run_name="__main__")
    assert (tmp_path / "leaf_udds.png").stat().st_size > 10_000
    assert (tmp_path / "sweep.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    assert "measured 93.0" in out and "hwfet" in out


def test_studies_example_runs_every_study(capsys, monkeypatch):
    monkeypatch.chdir(EXAMPLES.parents[2])  # its paths are relative to the repository
    runpy.run_path(str(EXAMPLES / "studies.py"), run_name="__main__")
    out = capsys.readouterr().out
    for word in ("0-100 km/h", "J1634 range", "LHS", "variance shares", "validate:",
                 "coast-down:", "motor losses:", "FASTSim Zoe", "GPS climb"):
        assert word in out, word
