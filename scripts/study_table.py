#!/usr/bin/env python3
"""The evidence studies' table from the arms' learning/runs.csv (standard library only).

usage: scripts/study_table.py ROOT ARM [ARM ...]

Per arm and method: seeds, seeds "learned" (median validation ID log evidence >= ln(2 B),
B = 12, and, where runs.csv has prior_val_error, a validation EMD2 at most 80 % of the prior's:
docs/learning.md), mean +- std validation EMD2 of the posterior and of the heads alone, test
overall / ID / OOD EMD2 (mean of the four parameters), the range of the validation ID median log
evidence and of the joint-training epochs. Then, for the first arm, a least-squares fit of each
evidential method's validation EMD2 and of its learned flag on the median training log evidence
after the flow warm-up, over its seeds. Last, every seed of the evidential methods (PIETRA, PP,
EVORA, UPI): its validation EMD2 of the posterior, marked * where the seed is learned.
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


def is_learned(r):
    ok = float(r["val_id_log_n_median"]) >= THRESHOLD
    if "prior_val_error" in r:
        ok = ok and float(r["val_error"]) <= 0.8 * float(r["prior_val_error"])
    return ok


def main():
    root, arms = sys.argv[1], sys.argv[2:]
    print("| arm | method | seeds | learned | val EMD2 | val EMD2, heads | test overall | test ID | test OOD | val ID median log n | epochs |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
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
            learned = f"{sum(is_learned(r) for r in rs)}" if ev else "-"
            heads = "head_val_error" if "head_val_error" in rs[0] else "val_error"
            keys = ["val_error", heads, "test_overall", "test_id", "test_ood"]
            cells = [mean_std(num(k)) for k in keys]
            ln = sorted(num("val_id_log_n_median")) if ev else []
            lnr = f"{ln[0]:.1f} .. {ln[-1]:.1f}" if ev else "-"
            ep = sorted(num("epochs"))
            print(f"| {arm} | {m} | {len(rs)} | {learned} | "
                  + " | ".join(f"{a:.3f} +- {b:.3f}" for a, b in cells)
                  + f" | {lnr} | {ep[0]:.0f} .. {ep[-1]:.0f} |")
    print()
    print("Fit on the first arm: y = a + b * (median training log n after the warm-up)")
    print("| method | seeds | warm-up log n range | b (val EMD2) | r (val EMD2) | b (learned) | r (learned) |")
    print("|---|---|---|---|---|---|---|")
    for m in EVIDENTIAL:
        rs = [r for r in first if r["method"] == m]
        x = [float(r["warmup_log_n_median"]) for r in rs]
        v = [float(r["val_error"]) for r in rs]
        l = [1.0 if is_learned(r) else 0.0 for r in rs]
        b1, _, r1 = fit(x, v)
        b2, _, r2 = fit(x, l)
        print(f"| {m} | {len(rs)} | {min(x):.2f} .. {max(x):.2f} | {b1:.3f} | {r1:.2f} | {b2:.3f} | {r2:.2f} |")
    print()
    print("Every seed: validation EMD2 of the posterior (* learned)")
    seeds = None
    for arm in arms:
        with open(f"{root}/{arm}/learning/runs.csv") as f:
            rows = list(csv.DictReader(f))
        for m in EVIDENTIAL:
            rs = sorted((r for r in rows if r["method"] == m), key=lambda r: int(r["seed"]))
            if seeds is None:
                seeds = [r["seed"] for r in rs]
                print("| arm | method | " + " | ".join(f"s{s}" for s in seeds) + " |")
                print("|---|---|" + "---|" * len(seeds))
            cells = [f"{float(r['val_error']):.3f}{'*' if is_learned(r) else ''}" for r in rs]
            print(f"| {arm} | {m} | " + " | ".join(cells) + " |")


main()
