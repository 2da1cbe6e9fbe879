"""Every study of the command line, from Python: python crates/py/examples/studies.py

Cells (# %%) for a notebook; each prints what it found. Paths are relative
to the repository's root (run it from there)."""

# %% Performance and range
import os
import tempfile

import numpy as np

import tractive

p = tractive.perf(vehicle="nissan_leaf_2013")
print(f"Leaf 0-100 km/h {p['t_0_100_kmh_s']:.1f} s, top speed {p['top_speed_kmh']:.0f} km/h "
      f"({p['top_speed_limit']}), steepest start {p['max_grade_from_standstill_pct']:.0f} %")
r = tractive.range_test(vehicle="nissan_leaf_2013", sequence="j1634")
print(f"Leaf J1634 range {r['range_km']:.0f} km, ended by {r['end']}")
for row in tractive.range_test("data/scenarios/tesla_cabin.toml", ambient_c=[-10, 20, 35]):
    print(f"  Tesla with cabin at {row['ambient_c']:+.0f} C: {row['range']['range_km']:.0f} km, "
          f"HVAC {row['hvac_share_pct']:.0f} % of the energy")

# %% Sampling and uncertainty
df = tractive.sweep(None, {"vehicle.payload_kg": (0, 400), "environment.ambient_temp_c": (-10, 35)},
                    method="lhs", samples=50, seed=1)
print(f"LHS over payload and ambient: {df['energy_wh_per_km'].min():.1f} to "
      f"{df['energy_wh_per_km'].max():.1f} Wh/km")
u = tractive.uncertainty(params={"vehicle.mass_kg": "3%", "vehicle.road_load.c_lbf_per_mph2": "5%"},
                         samples=200)
energy = next(o for o in u if o["output"] == "energy_wh_per_km")
print(f"energy {energy['mean']:.1f} +- {energy['std']:.2f} Wh/km; variance shares "
      + ", ".join(f"{k} {100 * s:.0f} %" for k, s in energy["variance_share"]))

# %% Certified data, a measured log and the fits
v = tractive.validate()
print(f"validate: mean absolute error {v['mean_absolute_error_pct']:.1f} % on {len(v['rows'])} rows")
c = tractive.compare("data/logs/drive_leaf_udds.csv",
                     {"speed_kmh": "vehicle_speed_kmh", "battery_current_a": "pack_current_a"},
                     vehicle="nissan_leaf_2013")
for s in c["signals"]:
    print(f"  {s['signal']}: RMSE {s['rmse']:.2f}, correlation {s['correlation']:.4f}")
road = tractive.fit_coastdown("data/logs/coastdown_leaf.csv", 1573, inertia_factor=1.0319)
print(f"coast-down: A {road['a_n']['value']:.1f} N, C {road['c_n_per_mps2']['value']:.4f} N/(m/s)^2")
losses = tractive.fit_motor("data/logs/motor_points_leaf.csv")
print(f"motor losses: copper {losses['kc_w_per_nm2']['value']:.5f} W/(N m)^2, R^2 {losses['r_squared']:.4f}")

# %% Imports: a FASTSim vehicle and a GPS trace
zoe = tractive.import_fastsim("data/fastsim/2022_Renault_Zoe_ZE50_R135.yaml")
print(f"FASTSim Zoe: {tractive.run(vehicle=zoe['vehicle'], cycle='wltc_class3b').summary['energy_wh_per_km']:.1f} Wh/km "
      f"on the WLTC; {len(zoe['not_imported'])} keys not imported")
with tempfile.TemporaryDirectory() as d:
    trace = os.path.join(d, "climb.csv")
    with open(trace, "w") as f:
        f.write("time_s,latitude,longitude,elevation_m\n")
        for k in range(301):  # 3 km north at 36 km/h, climbing 45 m
            f.write(f"{k},{50 + k * 10 / 111_195:.8f},8.0,{200 + 0.15 * k:.2f}\n")
    climb = tractive.Cycle.from_gps(trace)
    print(f"GPS climb: {climb}, mean grade {np.mean(tractive.run(cycle=climb).timeseries['grade_pct']):.2f} %")
