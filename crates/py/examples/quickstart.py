"""tractive from Python in twenty lines: python crates/py/examples/quickstart.py"""

import tractive

# The bundled default scenario: a Tesla Model 3 RWD on the EPA city cycle.
r = tractive.run()
print(r)
print(f"{r.summary['energy_wh_per_km']:.1f} Wh/km, SOC {r.summary['initial_soc']:.2f} -> {r.summary['final_soc']:.3f}")

# Every column of the time series is a NumPy array, units in its name.
ts = r.timeseries
print(f"peak battery power {ts['battery_power_w'].max() / 1e3:.1f} kW at t = {ts['time_s'][ts['battery_power_w'].argmax()]:.0f} s")

# Edit a preset and run it on another cycle.
leaf = tractive.vehicle("nissan_leaf_2013")
leaf.payload_kg = 300
print(tractive.run(vehicle=leaf, cycle="wltc_class3b"))

# A sweep, run in parallel in Rust: a pandas DataFrame, one row per run
# (the Leaf has a physical road load, so colder, denser air costs energy).
df = tractive.sweep(tractive.load(vehicle="nissan_leaf_2013"), {"vehicle.payload_kg": [0, 200, 400], "environment.ambient_temp_c": [-10, 20]})
print(df[["vehicle.payload_kg", "environment.ambient_temp_c", "energy_wh_per_km"]])
