#!/usr/bin/env python3
"""Issue 10's study table from the arms' learning/runs.csv (standard library only).

usage: scripts/study_table.py results/study ARM [ARM ...]

Per arm and method: seeds, seeds "learned" (median validation ID log evidence >= ln(2 B),
B = 12), mean +- std validation EMD2 and test overall / ID / OOD EMD2 (mean of the four
parameters). Then, for the first arm, a least-squares fit of each evidential method's
validation EMD2 and of its learned flag on the median training log evidence after the flow
warm-up, over its seeds.
"""
import csv
import math
import sys

THRESHOLD = math.log(2 * 12)
EVIDENTIAL = ["PIETRA", "PP", "EVORA", "UPI"]


def mean_std(v):
    m = sum(v) / len(v)
    s = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0
    return m, s


def fit(x, y):
    n = len(x)
    mx, my = sum(x) / n, sum(y) / n
    sxx = sum((a - mx) ** 2 for a in x)
    sxy = sum((a - mx) * (b - my) for a, b in zip(x, y))
    syy = sum((b - my) ** 2 for b in y)
    slope = sxy / sxx if sxx > 0 else float("nan")
    r = sxy / math.sqrt(sxx * syy) if sxx > 0 and syy > 0 else float("nan")
    return slope, my - slope * mx, r


def main():
    root, arms = sys.argv[1], sys.argv[2:]
    print("| arm | method | seeds | learned | val EMD2 | test overall | test ID | test OOD | val ID median log n |")
    print("|---|---|---|---|---|---|---|---|---|")
    first = None
    for arm in arms:
        with open(f"{root}/{arm}/learning/runs.csv") as f:
            rows = list(csv.DictReader(f))
        if first is None:
            first = rows
        for m in EVIDENTIAL + ["PI", "Vanilla"]:
            rs = [r for r in rows if r["method"] == m]
            if not rs:
                continue
            num = lambda k: [float(r[k]) for r in rs]
            ev = m in EVIDENTIAL
            learned = f"{sum(v >= THRESHOLD for v in num('val_id_log_n_median'))}" if ev else "-"
            cells = [mean_std(num(k)) for k in ["val_error", "test_overall", "test_id", "test_ood"]]
            ln = sorted(num("val_id_log_n_median")) if ev else []
            lnr = f"{ln[0]:.1f} .. {ln[-1]:.1f}" if ev else "-"
            print(f"| {arm} | {m} | {len(rs)} | {learned} | "
                  + " | ".join(f"{a:.3f} +- {b:.3f}" for a, b in cells) + f" | {lnr} |")
    print()
    print("Fit on the first arm: y = a + b * (median training log n after the warm-up)")
    print("| method | seeds | warm-up log n range | b (val EMD2) | r (val EMD2) | b (learned) | r (learned) |")
    print("|---|---|---|---|---|---|---|")
    for m in EVIDENTIAL:
        rs = [r for r in first if r["method"] == m]
        x = [float(r["warmup_log_n_median"]) for r in rs]
        v = [float(r["val_error"]) for r in rs]
        l = [1.0 if float(r["val_id_log_n_median"]) >= THRESHOLD else 0.0 for r in rs]
        b1, _, r1 = fit(x, v)
        b2, _, r2 = fit(x, l)
        print(f"| {m} | {len(rs)} | {min(x):.2f} .. {max(x):.2f} | {b1:.3f} | {r1:.2f} | {b2:.3f} | {r2:.2f} |")


main()
