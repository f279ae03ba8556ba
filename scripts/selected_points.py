#!/usr/bin/env python3
"""The `[[learning.points]]` of a finished sweep's selection, for a `*_selected.toml`.

    python3 scripts/selected_points.py RUNS_CSV                  # prints them
    python3 scripts/selected_points.py RUNS_CSV --write FILE.toml # replaces FILE's points

The rule is the harness's (`learn::selected_points`): per method, the sweep point
(lr, kappa, w_ent, schedule) with the lowest mean validation error over its seeds, the first
point in file order on ties. An evidential method's point names its schedule where runs.csv has
a schedule column (a runs.csv without one is all joint, and its points name none); PI's and
Vanilla's never do (they have one). `--write` replaces every `[[learning.points]]` table of
FILE (with the "mean validation error" comment above it) by the selection, where the first one
was, and leaves every other line as it is. Standard library only.
"""
import csv
import sys

EVIDENTIAL = {"PIETRA", "EVORA", "UPI", "PP"}
COMMENT = "# mean validation error"


def fail(msg):
    print(msg, file=sys.stderr)
    sys.exit(2)


def selection(path):
    """Per method: (mean, lr, kappa, w_ent, schedule or None, seeds), in order of appearance."""
    points = {}  # (method, lr, kappa, w_ent, schedule) -> [val errors], first appearance first
    with open(path, newline="") as f:
        rows = csv.DictReader(f)
        has_schedule = "schedule" in (rows.fieldnames or [])
        for r in rows:
            key = (r["method"], r["lr"], r["kappa"], r["w_ent"], r.get("schedule", "joint"))
            points.setdefault(key, []).append(float(r["val_error"]))
    best = {}
    for (m, lr, k, e, sch), vals in points.items():
        mean = sum(vals) / len(vals)
        if m not in best or mean < best[m][0]:
            named = sch if has_schedule and m in EVIDENTIAL else None
            best[m] = (mean, lr, k, e, named, len(vals))
    return best


def toml(best):
    out = []
    for m, (mean, lr, k, e, sch, n) in best.items():
        out += [f"{COMMENT} {mean:.5f} over {n} seeds", "[[learning.points]]", f'method = "{m}"']
        out.append(f"lr = {lr}")
        if float(k) != 0.0:
            out.append(f"kappa = {k}")
        if float(e) != 0.0:
            out.append(f"w_ent = {e}")
        if sch is not None:
            out.append(f'schedule = "{sch}"')
        out.append("")
    return out


def replace_points(lines, new):
    """`lines` without their `[[learning.points]]` tables, `new` where the first one was."""
    kept, at, i = [], None, 0
    while i < len(lines):
        line = lines[i].strip()
        starts = line == "[[learning.points]]" or (
            line.startswith(COMMENT) and i + 1 < len(lines)
            and lines[i + 1].strip() == "[[learning.points]]")
        if not starts:
            kept.append(lines[i])
            i += 1
            continue
        if at is None:
            at = len(kept)
        i += 2 if line.startswith(COMMENT) else 1
        # The table's keys, then the blank lines after it.
        while i < len(lines) and lines[i].strip() and not lines[i].lstrip().startswith(("[", "#")):
            i += 1
        while i < len(lines) and not lines[i].strip():
            i += 1
    if at is None:
        fail("the file has no [[learning.points]] to replace")
    tail = kept[at:]
    return kept[:at] + new[:-1] + ([""] if tail else []) + tail


def main():
    args = sys.argv[1:]
    if len(args) not in (1, 3) or (len(args) == 3 and args[1] != "--write"):
        fail("usage: selected_points.py RUNS_CSV [--write FILE.toml]")
    try:
        best = selection(args[0])
    except (OSError, KeyError, ValueError) as e:
        fail(f"{args[0]}: cannot read the sweep's runs: {e}")
    new = toml(best)
    if len(args) == 1:
        print("\n".join(new), end="")
        return
    with open(args[2]) as f:
        lines = f.read().split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    text = "\n".join(replace_points(lines, new)) + "\n"
    with open(args[2], "w") as f:
        f.write(text)


if __name__ == "__main__":
    main()
