# %% [markdown]
# # tractive in a notebook
#
# Cells for Jupyter, VS Code or `python crates/py/examples/notebook.py`.
# Needs pandas and matplotlib (`pip install pandas matplotlib`).

# %%
import os
from pathlib import Path

import matplotlib

if not os.environ.get("DISPLAY"):
    matplotlib.use("Agg")  # no screen: write files instead
import matplotlib.pyplot as plt
import pandas as pd

import tractive

ROOT = Path(__file__).resolve().parents[3] if "__file__" in globals() else Path.cwd()
OUT = Path(os.environ.get("TRACTIVE_EXAMPLE_OUT", "."))

# %% A run and a plot
r = tractive.run(vehicle="nissan_leaf_2013", cycle="udds")
print(r)
fig = r.plot(["speed_kmh", "battery_power_w", "soc_pct"])
fig.savefig(OUT / "leaf_udds.png", dpi=100)

# %% Editing a vehicle
leaf = tractive.vehicle("nissan_leaf_2013")
print("motor:", leaf.motor.peak_power_kw, "kW,", leaf.motor.peak_torque_nm, "N m")
leaf.motor.peak_power_kw = 110
leaf.payload_kg = 250
faster = tractive.run(vehicle=leaf, cycle="us06")
print(faster.summary["max_speed_deficit_kmh"], "km/h behind the US06 trace at worst")

# %% A sweep: consumption against payload and ambient temperature
df = tractive.sweep(tractive.load(vehicle="nissan_leaf_2013"), {
    "vehicle.payload_kg": [0, 100, 200, 300, 400],
    "environment.ambient_temp_c": [-10, 0, 20],
})
table = df.pivot(index="vehicle.payload_kg", columns="environment.ambient_temp_c", values="energy_wh_per_km")
print(table.round(1))
ax = table.plot(marker="o", ylabel="Wh/km", title="Nissan Leaf on the UDDS")
ax.figure.savefig(OUT / "sweep.png", dpi=100)

# %% Against measured data: the EPA's certified battery-side figures
# data/validation/epa_dc_consumption_examples.csv, simulated on the same
# stated powertrain assumption `tractive validate` uses.
epa = pd.read_csv(ROOT / "data" / "validation" / "epa_dc_consumption_examples.csv")
row = epa.iloc[0]
assumption = tractive.vehicle(str(ROOT / "data" / "validation" / "generic_powertrain.toml"))
assumption.mass_kg = float(row["etw_lb"]) * 0.45359237
assumption.road_load = {"kind": "coastdown_imperial", "a_lbf": float(row["target_A_lbf"]),
                        "b_lbf_per_mph": float(row["target_B_lbf_per_mph"]),
                        "c_lbf_per_mph2": float(row["target_C_lbf_per_mph2"])}
for cycle, column in [("udds", "dc_udds_Wh_per_mi"), ("hwfet", "dc_highway_Wh_per_mi")]:
    predicted = tractive.run(vehicle=assumption, cycle=cycle).summary["energy_wh_per_km"]
    measured = float(row[column]) / 1.609344
    print(f"{row['vehicle']} {cycle}: measured {measured:.1f}, predicted {predicted:.1f} Wh/km "
          f"({100 * (predicted / measured - 1):+.1f} %)")
