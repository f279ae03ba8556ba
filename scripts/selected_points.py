#!/usr/bin/env python3
"""Prints the `[[learning.points]]` of a finished sweep's selection, for a `*_selected.toml`.

    python3 scripts/selected_points.py results/paper/learning/runs.csv

The rule is the harness's (`bench::learning::selected_points`): per method, the sweep point
(lr, kappa, w_ent, schedule) with the lowest mean validation error over its seeds, the first
point in file order on ties. A point's schedule is printed where it is not "joint" (a runs.csv
without a schedule column is all joint). Standard library only.
"""
import csv
import sys

path = sys.argv[1] if len(sys.argv) > 1 else "results/paper/learning/runs.csv"
points = {}  # (method, lr, kappa, w_ent, schedule) -> [val errors], in order of first appearance
with open(path, newline="") as f:
    for r in csv.DictReader(f):
        key = (r["method"], r["lr"], r["kappa"], r["w_ent"], r.get("schedule", "joint"))
        points.setdefault(key, []).append(float(r["val_error"]))
best = {}
for (m, lr, k, e, sch), vals in points.items():
    mean = sum(vals) / len(vals)
    if m not in best or mean < best[m][0]:
        best[m] = (mean, lr, k, e, sch, len(vals))
for m, (mean, lr, k, e, sch, n) in best.items():
    print(f"\n# mean validation error {mean:.5f} over {n} seeds")
    print("[[learning.points]]")
    print(f'method = "{m}"')
    print(f"lr = {lr}")
    if float(k) != 0.0:
        print(f"kappa = {k}")
    if float(e) != 0.0:
        print(f"w_ent = {e}")
    if sch != "joint":
        print(f'schedule = "{sch}"')
