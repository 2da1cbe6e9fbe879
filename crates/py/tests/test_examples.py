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
