#!/usr/bin/env python3
"""What offering the schedules changed, from one finished sweep that offered them.

    python3 scripts/schedule_outcome.py RUN_DIR

Reads RUN_DIR/learning/runs.csv and evidence.csv. Per method, two selections by the harness's
rule (the sweep point with the lowest mean validation EMD2 over its seeds, the first in file
order on ties): among the joint schedule's points alone (the sweep as it was before the
schedules) and among all points. Prints each selection's point, mean validation EMD2 and seeds
learned (evidence.csv's `learned`), and the selected mean's change against the joint one: the
numbers the schedule study's acceptance reads (PIETRA and PP learned in at least 4 of 5 seeds,
no evidential method's validation EMD2 more than 5 % worse). Validation only; no test number is
read. Standard library only.
"""
import csv
import os
import sys

KEY = ("method", "lr", "kappa", "w_ent", "schedule")
EVIDENTIAL = {"PIETRA", "EVORA", "UPI", "PP"}


def fail(msg):
    print(msg, file=sys.stderr)
    sys.exit(2)


def read(path):
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    except OSError as e:
        fail(f"{path}: {e.strerror}")


def select(points, keep):
    """Per method: (point, val errors, learned flags) with the lowest mean among `keep`."""
    best = {}
    for p, rows in points.items():
        if not keep(p):
            continue
        vals = [v for v, _ in rows]
        mean = sum(vals) / len(vals)
        if p[0] not in best or mean < best[p[0]][0]:
            best[p[0]] = (mean, p, rows)
    return best


def describe(sel):
    if sel is None:
        return ["-", "-", "-"]
    mean, p, rows = sel
    learned = [l for _, l in rows if l is not None]
    point = f"lr {p[1]}, kappa {p[2]}, w_ent {p[3]}" + (f", {p[4]}" if p[0] in EVIDENTIAL else "")
    return [point, f"{mean:.5f}", f"{sum(learned)} / {len(rows)}" if learned else "-"]


def main():
    if len(sys.argv) != 2:
        fail("usage: schedule_outcome.py RUN_DIR")
    d = os.path.join(sys.argv[1], "learning")
    runs, evidence = read(os.path.join(d, "runs.csv")), read(os.path.join(d, "evidence.csv"))
    try:
        flags = {tuple(r[k] for k in KEY) + (r["seed"],): r["learned"] for r in evidence}
        points = {}
        for r in runs:
            p = tuple(r.get(k, "joint") for k in KEY)
            flag = flags.get(p + (r["seed"],), "nan")
            learned = None if flag in ("", "nan") else int(flag)
            points.setdefault(p, []).append((float(r["val_error"]), learned))
    except (KeyError, ValueError) as e:
        fail(f"{d}: not a sweep's runs.csv and evidence.csv ({e})")
    joint = select(points, lambda p: p[4] == "joint")
    every = select(points, lambda p: True)
    print("| method | joint alone | val EMD2 | learned | selected | val EMD2 | learned | change |")
    print("|---" * 8 + "|")
    for m in every:
        j, s = joint.get(m), every[m]
        change = f"{100 * (s[0] / j[0] - 1):+.1f} %" if j else "-"
        print("| " + " | ".join([m] + describe(j) + describe(s) + [change]) + " |")


if __name__ == "__main__":
    main()
