#!/usr/bin/env python3
"""Two runs' learning tables side by side, for the docs' "now against before" tables.

    python3 scripts/compare_runs.py NOW_DIR BEFORE_DIR [table1|table2]

Reads `learning/table1.csv` (or `table2.csv`) of both run folders and prints one Markdown row per
method of NOW: overall / ID / OOD test EMD2 (mean of the four parameters, mean +- std over seeds)
and seeds learned, then the same four cells of BEFORE ("-" where BEFORE lacks the method). Then,
where both folders have `navigation/summary.csv`, the success rate per method and alpha, now and
before. Standard library only; every number is a CSV cell, formatted as the result pages do.
"""
import csv
import os
import sys


def read(path):
    if not os.path.exists(path):
        return None
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def pm(r, stem):
    m, s = float(r[stem + "_mean"]), float(r[stem + "_std"])
    if m != m:
        return "-"
    return f"{m:.3f}" if s == 0.0 or s != s else f"{m:.3f} +- {s:.3f}"


def learned(r):
    if r["seeds_learned"] in ("", "nan"):
        return "-"
    return f"{r['seeds_learned']} / {r['n_seeds']}"


def cells(r):
    if r is None:
        return ["-", "-", "-", "-"]
    return [pm(r, "overall"), pm(r, "id"), pm(r, "ood"), learned(r)]


def learning(now_dir, before_dir, table):
    now = read(os.path.join(now_dir, "learning", table + ".csv"))
    before = read(os.path.join(before_dir, "learning", table + ".csv")) or []
    if now is None:
        fail(f"{now_dir}: no learning/{table}.csv")
    by_method = {r["method"]: r for r in before}
    print("| method | overall | ID | OOD | seeds learned "
          "| overall before | ID before | OOD before | learned before |")
    print("|---" * 9 + "|")
    for r in now:
        row = [r["method"]] + cells(r) + cells(by_method.get(r["method"]))
        print("| " + " | ".join(row) + " |")


def navigation(now_dir, before_dir):
    now = read(os.path.join(now_dir, "navigation", "summary.csv"))
    before = read(os.path.join(before_dir, "navigation", "summary.csv"))
    if now is None or before is None:
        return
    old = {(r["method"], r["alpha"]): r for r in before}
    print("\n| method | alpha | trials | success rate | before |")
    print("|---" * 5 + "|")
    for r in now:
        b = old.get((r["method"], r["alpha"]))
        print(f"| {r['method']} | {r['alpha']} | {r['n_trials']} | {r['success_rate']} "
              f"| {b['success_rate'] if b else '-'} |")


def fail(msg):
    print(msg, file=sys.stderr)
    sys.exit(2)


def main():
    if len(sys.argv) not in (3, 4):
        fail("usage: " + __doc__.strip().splitlines()[2].strip())
    table = sys.argv[3] if len(sys.argv) == 4 else "table1"
    if table not in ("table1", "table2"):
        fail(f"'{table}' is not table1 or table2")
    learning(sys.argv[1], sys.argv[2], table)
    navigation(sys.argv[1], sys.argv[2])


if __name__ == "__main__":
    main()
