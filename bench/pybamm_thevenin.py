#!/usr/bin/env python3
"""Cross-check tractive's Thevenin 2-RC cell against PyBaMM's Thevenin
equivalent-circuit model (an independent implementation) with the same
parameters on the same current profiles:

  1. a pulse train: 50 pulses of 60 A (about 1.8 C) for 10 s with 30 s rests;
  2. one hour of drive-cycle current: the VW e-Crafter preset with the Nissan
     Leaf pack on two WLTC class 3b cycles back to back, per cell.

Both models get piecewise-constant current (held over each 1 s step).
tractive integrates the RC branches exactly; PyBaMM with its IDAKLU/Casadi
solver at tight tolerances. The terminal voltages are compared at every
second. Target: within 5 mV RMS.

Run from the repository root (see bench/README.md):
    python3 -m venv .venv-bench && .venv-bench/bin/pip install pybamm
    cargo build --release
    .venv-bench/bin/python bench/pybamm_thevenin.py
"""

import csv
import datetime
import json
import math
import os
import platform
import subprocess
import sys
import tempfile

import warnings

import numpy as np
import pybamm

# CasadiSolver is deprecated in favour of IDAKLU; it is kept here because its
# output at the requested times is exact for step inputs.
warnings.filterwarnings("ignore", category=DeprecationWarning)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TRACTIVE = os.path.join(ROOT, "target", "release", "tractive")
RESULTS = os.path.join(ROOT, "bench", "results")

# One Nissan Leaf 2011 cell as in data/batteries/nissan_leaf_2011_24kwh.toml,
# without the thermal model (PyBaMM's resistances are given as constants).
CELL = dict(capacity_ah=33.1, r0=0.0012, r1=0.0005, c1=20000.0, r2=0.0006, c2=500000.0)
OCV_SOC = [0.0, 0.05, 0.10, 0.20, 0.30, 0.40, 0.50, 0.60, 0.70, 0.80, 0.90, 1.0]
OCV_V = [3.00, 3.45, 3.55, 3.63, 3.68, 3.74, 3.80, 3.87, 3.94, 4.02, 4.10, 4.18]
INITIAL_SOC = 0.9


def run(cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def cell_scenario(path):
    with open(path, "w") as f:
        f.write(f"""cycle = "udds"
[vehicle]
preset = "nissan_leaf_2013"
[vehicle.battery]
cells_in_series = 1
cells_in_parallel = 1
cell_capacity_ah = {CELL['capacity_ah']}
cell_min_voltage_v = 2.5
cell_max_voltage_v = 4.2
initial_soc = {INITIAL_SOC}
soc_min = 0.0
soc_max = 1.0
[vehicle.battery.cell]
model = "thevenin_2rc"
r0_ohm = {CELL['r0']}
r1_ohm = {CELL['r1']}
c1_f = {CELL['c1']}
r2_ohm = {CELL['r2']}
c2_f = {CELL['c2']}
[vehicle.battery.cell.ocv]
soc = {OCV_SOC}
voltage_v = {OCV_V}
""")


def tractive_battery(scenario, profile_csv, tmp, tag):
    out = os.path.join(tmp, tag)
    run([TRACTIVE, "battery", scenario, "--profile", profile_csv, "--out", out])
    return read_csv(os.path.join(out, "battery.csv"))


def pybamm_voltage(t_steps, i_steps, t_eval):
    """PyBaMM Thevenin 2-RC on a current held constant over each step
    [t_steps[k], t_steps[k+1]) at i_steps[k]."""
    model = pybamm.equivalent_circuit.Thevenin(options={"number of rc elements": 2})
    params = model.default_parameter_values
    soc = np.array(OCV_SOC)
    ocv = np.array(OCV_V)

    def ocv_fn(sto):
        return pybamm.Interpolant(soc, ocv, sto, interpolator="linear")

    # A step current: level k from just after t_k up to and including t_{k+1},
    # so that the voltage read at t_{k+1} is under the current of the step that
    # ended there (tractive's convention, and a logger's).
    eps = 1e-6
    tt = np.empty(2 * len(i_steps))
    ii = np.empty(2 * len(i_steps))
    tt[0::2] = t_steps[:-1] + eps
    tt[1::2] = t_steps[1:]
    ii[0::2] = i_steps
    ii[1::2] = i_steps
    # Before the first step and a little past the end, for the solver's look-ahead.
    tt = np.concatenate([[t_steps[0] - 10.0, t_steps[0]], tt, [t_steps[-1] + 10.0]])
    ii = np.concatenate([[0.0, 0.0], ii, [i_steps[-1]]])

    def current(t):
        return pybamm.Interpolant(tt, ii, t, interpolator="linear")

    params.update(
        {
            "Cell capacity [A.h]": CELL["capacity_ah"],
            "Nominal cell capacity [A.h]": CELL["capacity_ah"],
            "Initial SoC": INITIAL_SOC,
            "Open-circuit voltage [V]": ocv_fn,
            "Entropic change [V/K]": 0.0,
            "R0 [Ohm]": CELL["r0"],
            "R1 [Ohm]": CELL["r1"],
            "C1 [F]": CELL["c1"],
            "R2 [Ohm]": CELL["r2"],
            "C2 [F]": CELL["c2"],
            "Element-1 initial overpotential [V]": 0.0,
            "Element-2 initial overpotential [V]": 0.0,
            "Current function [A]": current,
            "Lower voltage cut-off [V]": 2.0,
            "Upper voltage cut-off [V]": 4.5,
        },
        check_already_exists=False,
    )
    # The solver reports at every sample time (t_eval), so no output
    # interpolation blurs the current steps.
    solver = pybamm.CasadiSolver(mode="safe", rtol=1e-10, atol=1e-10, dt_max=1.0)
    sim = pybamm.Simulation(model, parameter_values=params, solver=solver)
    sol = sim.solve(t_eval=np.asarray(t_eval, dtype=float))
    return np.asarray(sol["Voltage [V]"].entries)


def compare(name, tr):
    t = tr["time_s"]
    # tractive's row k holds the current of the step ending at t[k].
    t_steps = t
    i_steps = tr["current_a"][1:]
    v_py = pybamm_voltage(t_steps, i_steps, t)
    diff = tr["voltage_v"] - v_py
    rms = math.sqrt(float(np.mean(diff[1:] ** 2)))
    return {
        "profile": name,
        "samples": int(len(t)),
        "duration_s": float(t[-1] - t[0]),
        "rms_difference_mv": 1e3 * rms,
        "max_difference_mv": 1e3 * float(np.max(np.abs(diff[1:]))),
        "voltage_range_v": [float(tr["voltage_v"].min()), float(tr["voltage_v"].max())],
    }


def main():
    if not os.path.exists(TRACTIVE):
        sys.exit(f"{TRACTIVE} not found: run `cargo build --release` first")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        scenario = os.path.join(tmp, "cell.toml")
        cell_scenario(scenario)

        # 1. Pulse train.
        pulses = os.path.join(tmp, "pulses.csv")
        with open(pulses, "w") as f:
            f.write("time_s,current_a\n")
            for k in range(50):
                f.write(f"{40 * k},60\n{40 * k + 10},0\n")
            f.write("2000,0\n")
        rows.append(compare("pulse train 50 x (60 A 10 s, rest 30 s)", tractive_battery(scenario, pulses, tmp, "pulses")))

        # 2. One hour of drive-cycle current: two WLTC class 3b back to back.
        wltc = read_csv(os.path.join(ROOT, "data", "cycles", "wltc_class3b.csv"))
        cyc = os.path.join(tmp, "wltc2.csv")
        with open(cyc, "w") as f:
            f.write("time_s,speed_kmh\n")
            n = len(wltc["time_s"])
            for rep in range(2):
                for k in range(n if rep == 0 else n - 1):
                    kk = k if rep == 0 else k + 1
                    f.write(f"{wltc['time_s'][kk] + rep * wltc['time_s'][-1]},{wltc['speed_kmh'][kk]}\n")
        veh = os.path.join(tmp, "veh")
        run([TRACTIVE, "run", "--vehicle", "vw_ecrafter_leaf", "--cycle", cyc, "--out", veh])
        ts = read_csv(os.path.join(veh, "timeseries.csv"))
        drive = os.path.join(tmp, "drive.csv")
        with open(drive, "w") as f:
            f.write("time_s,current_a\n")
            # Row k's current flowed over (t[k-1], t[k]]; as a profile it starts at t[k-1].
            for k in range(1, len(ts["time_s"])):
                f.write(f"{ts['time_s'][k - 1]},{ts['battery_current_a'][k] / 2.0}\n")
            f.write(f"{ts['time_s'][-1]},0\n")
        rows.append(compare("1 h drive-cycle current (e-Crafter, 2 x WLTC 3b), per cell", tractive_battery(scenario, drive, tmp, "drive")))

    version = run([TRACTIVE, "--version"]).strip()
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "pybamm_thevenin.csv"), "w") as f:
        w = csv.writer(f)
        w.writerow(["profile", "samples", "duration_s", "rms_difference_mv", "max_difference_mv"])
        for r in rows:
            w.writerow([r["profile"], r["samples"], r["duration_s"], f"{r['rms_difference_mv']:.6f}", f"{r['max_difference_mv']:.6f}"])
    with open(os.path.join(RESULTS, "pybamm_thevenin.md"), "w") as f:
        f.write("# tractive Thevenin 2-RC vs PyBaMM Thevenin (2 RC elements)\n\n")
        f.write(f"- date: {stamp}\n- machine: {platform.machine()}, {platform.platform()}, {os.cpu_count()} cores\n")
        f.write(f"- {version}; pybamm {pybamm.__version__}; numpy {np.__version__}; python {platform.python_version()}\n")
        f.write(f"- cell: {json.dumps(CELL)}, OCV table of data/batteries/nissan_leaf_2011_24kwh.toml, initial SOC {INITIAL_SOC}\n")
        f.write("- target: terminal voltage within 5 mV RMS\n\n")
        f.write("| profile | samples | RMS difference (mV) | max difference (mV) |\n|---|---|---|---|\n")
        for r in rows:
            f.write(f"| {r['profile']} | {r['samples']} | {r['rms_difference_mv']:.6f} | {r['max_difference_mv']:.6f} |\n")
    for r in rows:
        print(f"{r['profile']}: RMS {r['rms_difference_mv']:.6f} mV, max {r['max_difference_mv']:.6f} mV over {r['samples']} samples")
    worst = max(r["rms_difference_mv"] for r in rows)
    print(f"worst RMS difference {worst:.6f} mV (target 5 mV): {'PASS' if worst <= 5.0 else 'FAIL'}")
    sys.exit(0 if worst <= 5.0 else 1)


if __name__ == "__main__":
    main()
