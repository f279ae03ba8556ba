"""Driver of scripts/compare-baselines.sh: quiet-machine checks, interleaved Rust and Python
runs, contamination checks, results/speed/compare.csv and compare.md.

Usage: compare_baselines.py [ROUNDS] [PARTS], PARTS a comma-separated subset of
`pytorch,engines` (default both)."""

import csv
import datetime
import json
import math
import os
import re
import subprocess
import sys
import time

ROUNDS = int(sys.argv[1]) if len(sys.argv) > 1 else 2
PARTS = (sys.argv[2] if len(sys.argv) > 2 else "pytorch,engines").split(",")
TASK_DIR = os.environ.get("PIETRA_ENGINE_TASK", "target/engine-task")


def locked_version(crate):
    """The version Cargo.lock pins for `crate`."""
    m = re.search(r'name = "' + re.escape(crate) + r'"\nversion = "([^"]+)"', open("Cargo.lock").read())
    return m.group(1) if m else "unknown"


RAPIER = locked_version("rapier3d")
EXAMPLE = os.path.join(os.environ.get("CARGO_TARGET_DIR", "target"), "release", "examples", "engine_speed")
PY = sys.executable
BUSY_SHARE = 0.05  # of one core, averaged over a measurement: more than this from others = contaminated
TRIES = 4


def cpu_model():
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return "unknown"


def vector_extensions():
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("flags"):
                flags = line.split(":", 1)[1].split()
                keep = ["avx2", "fma"] + sorted(x for x in flags if x.startswith("avx512"))
                return " ".join(x for x in keep if x in flags)
    return ""


def busy_jiffies():
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    # user nice system idle iowait irq softirq steal
    return v[0] + v[1] + v[2] + v[5] + v[6] + v[7]


def compilers_running():
    out = subprocess.run(["ps", "-eo", "comm"], capture_output=True, text=True).stdout.split()
    return [c for c in out if c in ("rustc", "cargo", "cc1", "cc1plus", "ld", "clang")]


def wait_quiet(limit_s=1800):
    t0 = time.time()
    while True:
        load = float(open("/proc/loadavg").read().split()[0])
        busy = compilers_running()
        if load < 0.2 and not busy:
            return
        if time.time() - t0 > limit_s:
            sys.exit(f"error: the machine did not become quiet in {limit_s} s (load {load}, {busy})")
        time.sleep(10)


def measured(cmd, env=None):
    """Runs cmd; returns its stdout, or None if other processes used the CPU meanwhile."""
    hz = os.sysconf("SC_CLK_TCK")
    before_all = busy_jiffies()
    before_self = os.times()
    t0 = time.time()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True).stdout
    wall = time.time() - t0
    after_self = os.times()
    ours = (after_self.children_user - before_self.children_user) + (
        after_self.children_system - before_self.children_system
    )
    others = (busy_jiffies() - before_all) / hz - ours
    if others > BUSY_SHARE * wall:
        print(f"  contaminated ({others:.2f} s of other CPU time in {wall:.1f} s): repeating", flush=True)
        return None
    return out


def repeat(cmd, env=None):
    for _ in range(TRIES):
        out = measured(cmd, env)
        if out is not None:
            return out
        wait_quiet()
    sys.exit(f"error: every try of {' '.join(cmd)} was contaminated")


def criterion_median(out, name):
    """The median of criterion's `time: [lo med hi]` line after the bench's name, in ms."""
    m = re.search(re.escape(name) + r"\s+time:\s+\[\S+ \S+ (\S+) (\S+)", out)
    if not m:
        sys.exit(f"error: no criterion result for {name}")
    v, unit = float(m.group(1)), m.group(2)
    return v * {"ns": 1e-6, "µs": 1e-3, "us": 1e-3, "ms": 1.0, "s": 1e3}[unit]


def rust(bench, filt):
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    out = repeat(["cargo", "bench", "--bench", bench, "--", filt], env)
    return out


def pytorch_round(rows):
    out = rust("train", "train_step_batch512")
    for name in ("vanilla_no_flow", "evora_radial_flow8"):
        rows.append(("train_step/" + name, "rust", 1, criterion_median(out, "train_step_batch512/" + name)))
    for threads in (1, 2):
        for flow in (False, True):
            cmd = [PY, "benches/baselines/train_step.py", "--threads", str(threads)] + (["--flow"] if flow else [])
            line = repeat(cmd).strip().splitlines()[-1].split(",")
            rows.append(("train_step/" + line[1], "pytorch", threads, float(line[3])))
    out = rust("plan", "mppi_solve_1024x50")
    rows.append(("mppi_command", "rust", 1, criterion_median(out, "mppi_solve_1024x50")))
    for threads in (1, 2):
        line = repeat([PY, "benches/baselines/mppi_step.py", "--threads", str(threads)]).strip().splitlines()[-1].split(",")
        rows.append(("mppi_command", "pytorch_mppi", threads, float(line[3])))


ENGINE_NOTES = {
    "rapier3d": "the multibody car: rapier's TGS solver, 8 substeps, our default (rapier's own default of 4, the "
    "rapier3d_4_substeps row, under-resolves tyre friction on climbs: docs/simulator.md); the car a reduced-coordinate multibody; rigid "
    "contacts with Coulomb friction; heightfield with internal-edge fixing",
    "rapier3d_ball_cast": "the harness's default car: one rigid chassis in rapier (8 substeps, "
    "its belly's contacts rapier's), each wheel a ball swept down its suspension onto the "
    "heightfield's triangles and its spring, damper and tyres impulses on the chassis, the four "
    "tyres solved together by sequential impulses; engine-only includes the sweeps and impulses",
    "mujoco": "MuJoCo's soft convex contacts (default solref / solimp, pyramidal friction cone), "
    "Newton solver (up to 100 iterations), implicitfast integrator, no substeps; "
    "generalised coordinates",
    "pybullet": "Bullet's sequential-impulse LCP (50 iterations), no substeps; Featherstone "
    "multibody; the suspension spring a joint force set each step; velocity and position motors "
    "as constraints",
}


# The rows of our cars: the multibody car (the model the other engines build; the drives' ends
# are measured from its), at rapier's default substeps, and the ball-cast car (the default).
RUST_IMPL = {"rapier3d": "rust", "rapier3d_4_substeps": "rust_4_substeps", "rapier3d_ball_cast": "rust_ball_cast"}


def engine_round(rows, drives):
    """Ours, MuJoCo's and PyBullet's car on the same task, one after the other."""
    runs = [
        ("rapier3d", [EXAMPLE, "time"]),
        ("rapier3d_4_substeps", [EXAMPLE, "time", "4"]),
        ("rapier3d_ball_cast", [EXAMPLE, "time", "ball_cast"]),
    ]
    for e in ("mujoco", "pybullet"):
        runs.append((e, [PY, "benches/baselines/engine_car.py", "--engine", e, "--dir", TASK_DIR]))
    for engine, cmd in runs:
        r = json.loads([x for x in repeat(cmd).splitlines() if x.startswith("{")][-1])
        impl = RUST_IMPL.get(engine, engine)
        # Milliseconds per 1,000 physics steps (the csv's unit is ms throughout).
        rows.append(("car_1000_steps", impl, 1, 1e6 * r["wall_s"] / r["steps"]))
        rows.append(("car_1000_engine_steps", impl, 1, 1e6 * r["engine_wall_s"] / r["steps"]))
        drives.setdefault(engine, r)


def engine_table(f, med, drives):
    f.write(
        "\n## The car on one rock map, three engines\n\n"
        f"{drives['rapier3d']['sim_s']:.0f} s of simulated driving ({len(drives['rapier3d']['drives'])} "
        f"drives) at the same {drives['rapier3d']['dt_s']} s step, one thread each; "
        "steps/s and the real-time factor from the median time per step of the whole loop "
        "(the controller, the engine's step, reading the pose: in Python for MuJoCo and PyBullet); "
        "engine-only from the time inside the step call alone.\n\n"
        "| engine | version | us per step | steps/s | real-time factor | engine-only us per step | "
        "engine-only steps/s | mean path (m) | mean end distance from ours (m) | "
        "terrain error at nodes (m) |\n|---|---|---|---|---|---|---|---|---|---|\n"
    )
    ours = drives["rapier3d"]["drives"]
    dt_us = 1e6 * drives["rapier3d"]["dt_s"]
    for engine in ("rapier3d", "rapier3d_4_substeps", "rapier3d_ball_cast", "mujoco", "pybullet"):
        impl = RUST_IMPL.get(engine, engine)
        us, eng = med[("car_1000_steps", impl, 1)], med[("car_1000_engine_steps", impl, 1)]
        r = drives[engine]
        path = sum(d["path_m"] for d in r["drives"]) / len(r["drives"])
        gap = sum(math.dist(a["end"][:2], b["end"][:2]) for a, b in zip(r["drives"], ours)) / len(ours)
        err = r.get("terrain_error_m")
        f.write(
            f"| {engine} | {r.get('version', RAPIER)} | {us:.1f} | {1e6 / us:,.0f} | {dt_us / us:.1f} | "
            f"{eng:.1f} | {1e6 / eng:,.0f} | "
            f"{path:.2f} | {gap:.2f} | {'-' if err is None else f'{err:.1e}'} |\n"
        )
    f.write("\nModels:\n\n")
    for engine, note in ENGINE_NOTES.items():
        f.write(f"- {engine}: {note}.\n")


def main():
    rows, drives = [], {}
    wait_quiet()
    for r in range(ROUNDS):
        print(f"round {r + 1} of {ROUNDS}", flush=True)
        if "pytorch" in PARTS:
            pytorch_round(rows)
        if "engines" in PARTS:
            engine_round(rows, drives)
    # Median over rounds of each (bench, impl, threads).
    grouped = {}
    for b, i, t, v in rows:
        grouped.setdefault((b, i, t), []).append(v)
    med = {k: sorted(v)[len(v) // 2] for k, v in grouped.items()}
    model = cpu_model()
    with open("results/speed/compare.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["bench", "impl", "threads", "median", "unit", "ratio_vs_rust", "cpu_model"])
        for (b, i, t), v in sorted(med.items()):
            ratio = v / med[(b, "rust", 1)]
            w.writerow([b, i, t, f"{v:.3f}", "ms", f"{ratio:.2f}", model])
    with open("results/speed/compare.md", "w") as f:
        f.write(
            f"{model}; {os.cpu_count()} cores; vector extensions: {vector_extensions()}; "
            f"{datetime.date.today()}; {ROUNDS} rounds, medians\n\n"
        )
        f.write("| bench | impl | threads | median (ms) | x Rust's time |\n|---|---|---|---|---|\n")
        for (b, i, t), v in sorted(med.items()):
            f.write(f"| {b} | {i} | {t} | {v:.3f} | {v / med[(b, 'rust', 1)]:.2f} |\n")
        if drives:
            engine_table(f, med, drives)
    print(open("results/speed/compare.md").read())


if __name__ == "__main__":
    main()
