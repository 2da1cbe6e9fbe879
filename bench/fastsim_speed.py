"""One cycle run with its full time series: NREL FASTSim 3.1.0 against tractive.

Until tractive can import FASTSim vehicles (issue 6), the two tools run their
own vehicle descriptions of the same car (FASTSim's "2022 Tesla Model 3 RWD",
tractive's `tesla_model3_rwd` preset) on the same cycle, so this compares the
cost of the work (one UDDS or HWFET simulation with every step's state kept
and read back), not the answers. Timings are interleaved (A B A B ...) and the
medians reported with their ratio, because the machines here are shared and
noisy.

- FASTSim: `SimDrive(veh, cyc)`, `walk()`, then the history read back into
  Python (`to_dict()`), in-process.
- tractive, library: the Rust library in a loop (`examples/profile_udds` with
  `TRACTIVE_PROFILE_READ=1`: each run's time series is also read back row by
  row), 200 runs per round, the mean per run;
- tractive, whole command: `tractive run --vehicle ... --cycle ... --out DIR`
  (process start, scenario, run, CSV and JSON written).

RUST_BACKTRACE slows FASTSim (its error paths capture backtraces): the script
times FASTSim with it unset, and reports whether it was set in the caller's
environment. Run from the repository root:

    python3 -m venv .venv-fastsim && .venv-fastsim/bin/pip install fastsim==3.1.0
    cargo build --release && cargo build --release -p tractive-io --example profile_udds
    .venv-fastsim/bin/python bench/fastsim_speed.py [--runs 30]

Writes bench/results/fastsim_speed.md.
"""

import argparse
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TRACTIVE = ROOT / "target" / "release" / "tractive"
PROFILE = ROOT / "target" / "release" / "examples" / "profile_udds"
LIBRARY_RUNS_PER_ROUND = 200
CASES = [
    ("2022 Tesla Model 3 RWD thrml.yaml", "tesla_model3_rwd", "udds"),
    ("2022 Tesla Model 3 RWD thrml.yaml", "tesla_model3_rwd", "hwfet"),
]


def fastsim_run(fsim, veh_file, cycle):
    veh = fsim.Vehicle.from_resource(veh_file)
    cyc = fsim.Cycle.from_resource(f"{cycle}.csv")
    sd = fsim.SimDrive(veh, cyc)
    t0 = time.perf_counter()
    sd.run()
    history = sd.to_dict()["veh"]["history"]
    t1 = time.perf_counter()
    assert len(history["speed_ach_meters_per_second"]) > 100
    return t1 - t0


def tractive_library(vehicle, cycle):
    env = dict(os.environ, TRACTIVE_PROFILE_VEHICLE=vehicle, TRACTIVE_PROFILE_CYCLE=cycle,
               TRACTIVE_PROFILE_READ="1")
    p = subprocess.run([str(PROFILE), str(LIBRARY_RUNS_PER_ROUND)], check=True, env=env,
                       capture_output=True, text=True)
    # stderr: "<microseconds> us per run"
    return float(p.stderr.split()[0]) * 1e-6


def tractive_run(vehicle, cycle, out_dir):
    t0 = time.perf_counter()
    subprocess.run(
        [str(TRACTIVE), "run", "--vehicle", vehicle, "--cycle", cycle, "--out", out_dir],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    t1 = time.perf_counter()
    return t1 - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=30)
    args = ap.parse_args()
    backtrace_in_caller = os.environ.get("RUST_BACKTRACE")
    # Unset for the fair figure; the subprocess and FASTSim (loaded below) both see this.
    os.environ.pop("RUST_BACKTRACE", None)
    import fastsim as fsim  # noqa: E402  (after the environment is set)

    for exe in (TRACTIVE, PROFILE):
        if not exe.exists():
            sys.exit(f"{exe} is missing: run `cargo build --release && cargo build --release "
                     "-p tractive-io --example profile_udds` first")
    out_dir = tempfile.mkdtemp(prefix="tractive-fastsim-speed-")
    rows = []
    try:
        for veh_file, preset, cycle in CASES:
            # Warm both (file caches, FASTSim's first-call set-up).
            fastsim_run(fsim, veh_file, cycle)
            tractive_library(preset, cycle)
            tractive_run(preset, cycle, out_dir)
            fs, lib, cmd = [], [], []
            for _ in range(args.runs):
                fs.append(fastsim_run(fsim, veh_file, cycle))
                lib.append(tractive_library(preset, cycle))
                cmd.append(tractive_run(preset, cycle, out_dir))
            f, l, c = statistics.median(fs), statistics.median(lib), statistics.median(cmd)
            rows.append((cycle, veh_file, preset, f, l, c))
    finally:
        shutil.rmtree(out_dir, ignore_errors=True)

    lines = [
        "# FASTSim 3.1.0 against tractive: one cycle run with its time series",
        "",
        f"{time.strftime('%Y-%m-%d')}, {platform.platform()}, Python {platform.python_version()}, "
        f"fastsim {fsim.__version__}; {args.runs} interleaved runs each; RUST_BACKTRACE "
        f"{'was set to ' + repr(backtrace_in_caller) if backtrace_in_caller else 'was not set'} "
        "in the caller and unset for the timings.",
        "",
        "Not the same vehicle data yet (FASTSim's resource file against tractive's preset "
        "of the same car): compare costs, not energies. FASTSim's only Tesla file includes "
        "its cabin and battery thermal models, which tractive's preset has none of, so "
        "FASTSim does more per step here; the fair ratio waits for the importer.",
        "",
        "| cycle | FASTSim vehicle | tractive preset | FASTSim run + history | "
        "tractive library run + time series read | ratio | tractive whole command | ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for cycle, veh_file, preset, f, l, c in rows:
        lines.append(
            f"| {cycle} | {veh_file} | {preset} | {f * 1e3:.2f} ms | {l * 1e6:.0f} us | "
            f"{f / l:.0f} x | {c * 1e3:.2f} ms | {f / c:.1f} x |"
        )
    lines += [
        "",
        "Medians over the rounds. The whole command includes process start and writing the "
        "time series as CSV (about 0.5 MB for the UDDS).",
    ]
    text = "\n".join(lines) + "\n"
    out = ROOT / "bench" / "results" / "fastsim_speed.md"
    out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
