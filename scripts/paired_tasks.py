#!/usr/bin/env python3
"""Paired navigation tasks: which tasks one method solves and another does not.

    python3 scripts/paired_tasks.py RUN_DIR [A,B ...]
    python3 scripts/paired_tasks.py RUN_DIR --csv

Reads RUN_DIR/navigation/trials.csv. Every method drives the same tasks (map, start-goal pair,
MPPI noise) at every alpha, so two methods' trials pair by (alpha, map, pair). For each pair of
methods A,B (by default PIETRA against the physics prior, PI, Vanilla and EVORA, PIETRA+avoid
against EVORA and PIETRA, the physics prior against Vanilla, the oracle against the
terrain-blind floor and the physics prior, PIETRA against the floor; a pair that names a method the run
lacks is refused, a default pair is skipped) prints one Markdown row over all alphas: the tasks
both drove, those only A solved, only B, both, and the two-sided exact sign test's p on the
discordant tasks. With --csv it prints instead, in the columns of navigation/paired.csv, every
pair of methods (in their order in trials.csv) per alpha and over all alphas: the recount that
the harness's own paired.csv must equal. Standard library only; every count is from the CSV.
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
    ("Oracle", "Terrain-blind"),
    ("Oracle", "Physics prior"),
    ("PIETRA", "Terrain-blind"),
]
NEEDED = ("method", "alpha", "map", "pair", "success")


def fail(msg):
    print(msg, file=sys.stderr)
    sys.exit(2)


REFERENCES = ("Oracle", "Terrain-blind")
CSV_COLUMNS = "a,b,a_reference,b_reference,alpha,tasks,both,only_a,only_b,neither,p_sign"


def outcomes(path):
    """method -> {(alpha, map, pair): solved}, in the order the methods first appear."""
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


def counts(by_method, a, b, alpha=None):
    """(tasks, both, only A, only B, neither) on the tasks both drove (at alpha, or all)."""
    ta, tb = by_method[a], by_method[b]
    common = [t for t in sorted(set(ta) & set(tb)) if alpha is None or t[0] == alpha]
    only_a = sum(ta[t] and not tb[t] for t in common)
    only_b = sum(tb[t] and not ta[t] for t in common)
    both = sum(ta[t] and tb[t] for t in common)
    return len(common), both, only_a, only_b, len(common) - both - only_a - only_b


def row(by_method, a, b):
    tasks, both, only_a, only_b, _ = counts(by_method, a, b)
    p = sign_test(only_a, only_b)
    return f"| {a} | {b} | {tasks} | {only_a} | {only_b} | {both} | {p:.2g} |"


def csv_rows(by_method):
    """Every pair of methods in their order, per alpha (ascending) and over all alphas."""
    names = list(by_method)
    alphas = sorted({t[0] for m in by_method.values() for t in m}, key=float)
    print(CSV_COLUMNS)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            for alpha in alphas + [None]:
                tasks, both, only_a, only_b, neither = counts(by_method, a, b, alpha)
                refs = (int(a in REFERENCES), int(b in REFERENCES))
                cells = [a, b, *refs, alpha or "all", tasks, both, only_a, only_b, neither]
                p = sign_test(only_a, only_b)
                print(",".join(map(str, cells)) + f",{p:.6e}")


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
    if argv[1:] == ["--csv"]:
        csv_rows(by_method)
        return
    todo = pairs(argv[1:], set(by_method))
    print("| A | B | tasks | only A | only B | both | p (sign test) |")
    print("|---" * 7 + "|")
    for a, b in todo:
        print(row(by_method, a, b))


if __name__ == "__main__":
    main(sys.argv[1:])
