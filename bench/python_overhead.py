"""The Python package's cost per run over the Rust engine's, and FASTSim's
run with history export beside it, for the same vehicle and cycle.

- Rust alone: `Scenario._native.bench_rust(n)`, the engine run n times in
  Rust with its time series recorded (no Python in the loop), mean per run.
- Python: `Scenario.run()`, the same run called from Python, its summary as a
  dict and every time-series column as a NumPy array, mean per run.
- FASTSim 3.1.0: `SimDrive(veh, cyc).run()` and `to_dict()` (its history
  into Python), on its Renault Zoe ZE50 file; tractive runs the same file
  imported with `tractive import fastsim`, on FASTSim's trace and air.

Rounds are interleaved (Rust, Python, FASTSim, repeated) and medians are
reported: the machines here are shared and noisy. RUST_BACKTRACE is unset for
the timings (it slows FASTSim); whether the caller had it set is recorded.
Run with bash bench/python.sh [--rounds 30]. Writes bench/results/python_overhead.md.
"""

import argparse
import os
import platform
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TRACTIVE = ROOT / "target" / "release" / "tractive"
PER_ROUND = 200
AIR_DENSITY = 1.172848  # FASTSim's air at 22 C and 180 m (tractive_io::fastsim)


def zoe_scenario(fsim, work):
    import yaml

    veh = fsim.Vehicle.from_resource("2022_Renault_Zoe_ZE50_R135.yaml")
    (work / "zoe.yaml").write_text(yaml.safe_dump(yaml.safe_load(veh.to_yaml()), sort_keys=False))
    subprocess.run([str(TRACTIVE), "import", "fastsim", str(work / "zoe.yaml"), "--out",
                    str(work / "zoe.toml")], check=True, capture_output=True)
    cyc = fsim.Cycle.from_resource("udds.csv").to_dict()
    with (work / "udds_fastsim.csv").open("w") as f:
        f.write("time_s,speed_mps\n")
        for t, v in zip(cyc["time_seconds"], cyc["speed_meters_per_second"]):
            f.write(f"{t!r},{v!r}\n")
    (work / "zoe_udds.toml").write_text(
        'cycle = "udds_fastsim.csv"\nvehicle = "zoe.toml"\n[environment]\n'
        f"ambient_temp_c = 22.0\nair_density_kg_m3 = {AIR_DENSITY}\n")
    return work / "zoe_udds.toml"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=30)
    args = ap.parse_args()
    backtrace = os.environ.get("RUST_BACKTRACE")
    os.environ.pop("RUST_BACKTRACE", None)
    import fastsim as fsim
    import tractive

    work = Path(tempfile.mkdtemp(prefix="tractive-py-bench-"))
    sc = tractive.load(str(zoe_scenario(fsim, work)))
    veh = fsim.Vehicle.from_resource("2022_Renault_Zoe_ZE50_R135.yaml")
    cyc = fsim.Cycle.from_resource("udds.csv")

    def python_round():
        t0 = time.perf_counter()
        for _ in range(PER_ROUND):
            r = sc.run()
        assert len(r.timeseries["time_s"]) == 1370
        return (time.perf_counter() - t0) / PER_ROUND

    def fastsim_once():
        t0 = time.perf_counter()
        sd = fsim.SimDrive(veh, cyc)
        sd.run()
        h = sd.to_dict()["veh"]["history"]
        assert len(h["speed_ach_meters_per_second"]) == 1370
        return time.perf_counter() - t0

    sc._native.bench_rust(50), python_round(), fastsim_once()  # warm up
    rust, py, fs = [], [], []
    for _ in range(args.rounds):
        rust.append(sc._native.bench_rust(PER_ROUND))
        py.append(python_round())
        fs.append(fastsim_once())
    overhead = [p - r for p, r in zip(py, rust)]
    m_rust, m_py, m_fs = statistics.median(rust), statistics.median(py), statistics.median(fs)
    m_over = statistics.median(overhead)
    lines = [
        "# Python call overhead, and FASTSim beside it",
        "",
        f"{time.strftime('%Y-%m-%d %H:%M')}, {platform.platform()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}, tractive {tractive.__version__}, fastsim "
        f"{fsim.__version__}; {args.rounds} interleaved rounds ({PER_ROUND} runs each for tractive, "
        f"one for FASTSim); RUST_BACKTRACE {'was set to ' + repr(backtrace) if backtrace else 'was not set'} "
        "in the caller, unset for the timings.",
        "",
        "FASTSim's Renault Zoe ZE50 on the UDDS, the whole time series available to the caller.",
        "",
        "| | median per run |",
        "|---|---|",
        f"| tractive, Rust alone (time series recorded) | {m_rust * 1e6:.1f} us |",
        f"| tractive from Python (`Scenario.run()`: summary dict, NumPy columns) | {m_py * 1e6:.1f} us |",
        f"| Python overhead (median of per-round differences; target < 20 us) | {m_over * 1e6:.1f} us |",
        f"| FASTSim 3.1.0 (`SimDrive.run()` + `to_dict()`) | {m_fs * 1e3:.2f} ms |",
        f"| FASTSim / tractive from Python | {m_fs / m_py:.0f} x |",
    ]
    text = "\n".join(lines) + "\n"
    out = ROOT / "bench" / "results" / "python_overhead.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
