#!/usr/bin/env python3
"""Cross-check a `rocs sensitivity` result with SALib (dev tool; rocs itself needs no Python).

    python3 tools/check_salib.py OUT_DIR

Reads OUT_DIR/indices.json, sample.csv and outputs_<speed>.csv, runs
SALib.analyze.sobol.analyze on the exported outputs (same row order, same second-order
setting) and prints the largest difference of S1, ST (and S2) from rocs's values.
"""
import csv, json, sys
import numpy as np
from SALib.analyze import sobol

out = sys.argv[1]
ix = json.load(open(f"{out}/indices.json"))
params = ix["parameters"]
problem = {"num_vars": len(params), "names": [p["name"] for p in params],
           "bounds": [[0.0, 1.0]] * len(params)}
worst = 0.0
for r in ix["results"]:
    speed = r["speed_kmh"]
    label = f"{speed:g}"
    rows = list(csv.DictReader(open(f"{out}/outputs_{label}.csv")))
    col = {"std": "std_N", "mean": "mean_N", "max": "max_N", "min": "min_N", "stat_max": "stat_max_N",
           "stat_min": "stat_min_N", "contact_loss": "contact_loss_pct"}[r["output"]]
    y = np.array([float(row[col]) for row in rows])
    second = r["indices"].get("s2") is not None
    si = sobol.analyze(problem, y, calc_second_order=second, num_resamples=10, print_to_console=False)
    d = max(np.max(np.abs(si["S1"] - np.array(r["indices"]["s1"]))),
            np.max(np.abs(si["ST"] - np.array(r["indices"]["st"]))))
    if second:
        s2 = r["indices"]["s2"]
        for i in range(len(params)):
            for j in range(i + 1, len(params)):
                d = max(d, abs(si["S2"][i, j] - s2[i][j - i - 1]))
    worst = max(worst, d)
    print(f"{r['output']} at {label} km/h: max |SALib - rocs| = {d:.3e}")
print(f"worst: {worst:.3e}")
sys.exit(0 if worst <= 1e-10 else 1)
