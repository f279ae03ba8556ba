#!/usr/bin/env python3
"""Paired navigation tasks: which tasks one method solves and another does not.

    python3 scripts/paired_tasks.py RUN_DIR [A,B ...]

Reads RUN_DIR/navigation/trials.csv. Every method drives the same tasks (map, start-goal pair,
MPPI noise) at every alpha, so two methods' trials pair by (alpha, map, pair). For each pair of
methods A,B (by default PIETRA against the physics prior, PI, Vanilla and EVORA, PIETRA+avoid
against EVORA and PIETRA, the physics prior against Vanilla; a pair that names a method the run
lacks is refused, a default pair is skipped) prints one Markdown row over all alphas: the tasks
both drove, those only A solved, only B, both, and the two-sided exact sign test's p on the
discordant tasks. Standard library only; every count is from the CSV.
"""
import csv
import os
import sys
from fractions import Fraction
from math import comb

DEFAULT = [
    ("PIETRA", "Physics prior"),
    ("PIETRA", "PI"),
    ("PIETRA", "Vanilla"),
    ("PIETRA", "EVORA"),
    ("PIETRA+avoid", "EVORA"),
    ("PIETRA+avoid", "PIETRA"),
    ("Physics prior", "Vanilla"),
]
NEEDED = ("method", "alpha", "map", "pair", "success")


def fail(msg):
    print(msg, file=sys.stderr)
    sys.exit(2)


def outcomes(path):
    """method -> {(alpha, map, pair): solved}."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    if rows and any(c not in rows[0] for c in NEEDED):
        fail(f"{path}: needs the columns {', '.join(NEEDED)}")
    out = {}
    for i, r in enumerate(rows, start=2):
        if r["success"] not in ("0", "1"):
            fail(f"{path}, line {i}: success is {r['success']!r}, not 0 or 1")
        task = (r["alpha"], r["map"], r["pair"])
        out.setdefault(r["method"], {})[task] = r["success"] == "1"
    return out


def sign_test(a, b):
    """Two-sided exact sign test of a against b discordant tasks (p = 1 with none)."""
    n = a + b
    if n == 0:
        return 1.0
    tail = sum(comb(n, k) for k in range(min(a, b) + 1))
    return float(min(Fraction(1), Fraction(2 * tail, 2**n)))


def row(by_method, a, b):
    ta, tb = by_method[a], by_method[b]
    common = sorted(set(ta) & set(tb))
    only_a = sum(ta[t] and not tb[t] for t in common)
    only_b = sum(tb[t] and not ta[t] for t in common)
    both = sum(ta[t] and tb[t] for t in common)
    p = sign_test(only_a, only_b)
    return f"| {a} | {b} | {len(common)} | {only_a} | {only_b} | {both} | {p:.2g} |"


def pairs(args, known):
    if not args:
        return [p for p in DEFAULT if p[0] in known and p[1] in known]
    out = []
    for arg in args:
        names = arg.split(",")
        if len(names) != 2:
            fail(f"{arg!r}: a pair is two method names joined by a comma, e.g. PIETRA,PI")
        for n in names:
            if n not in known:
                fail(f"{arg!r}: the run has no method {n!r} (it has {', '.join(sorted(known))})")
        out.append(tuple(names))
    return out


def main(argv):
    if not argv:
        fail("usage: " + __doc__.strip().splitlines()[2].strip())
    by_method = outcomes(os.path.join(argv[0], "navigation", "trials.csv"))
    todo = pairs(argv[1:], set(by_method))
    print("| A | B | tasks | only A | only B | both | p (sign test) |")
    print("|---" * 7 + "|")
    for a, b in todo:
        print(row(by_method, a, b))


if __name__ == "__main__":
    main(sys.argv[1:])
