"""The examples run as shipped."""

import os
import runpy
from pathlib import Path

import pytest

import tractive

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


def test_the_package_and_a_typed_use_of_it_type_check(tmp_path):
    """mypy on the package (its native half through _tractive.pyi) and on
    code that passes NumPy arrays where the API takes ArrayLike."""
    api = pytest.importorskip("mypy.api")
    user = tmp_path / "user.py"
    user.write_text(
        "import numpy as np\n"
        "import tractive\n"
        "c = tractive.Cycle.from_arrays(np.arange(10), np.ones(10))\n"
        "r = tractive.run(cycle=c, vehicle__payload_kg=np.int64(100))\n"
        "x: float = r.summary['energy_wh_per_km']\n"
        "p = tractive.perf(grade_pct=np.float32(6))\n"
    )
    # The package by name, as installed (a path inside site-packages would
    # make mypy take site-packages for the user's own modules), then the
    # user's code against it.
    for target in (["-p", "tractive"], [str(user)]):
        out, err, status = api.run(["--ignore-missing-imports", "--no-incremental", *target])
        assert status == 0, out + err
