#!/usr/bin/env bash
# Rust against the Python tools a user would pick instead, on this machine: the training step
# (benches/train.rs against benches/baselines/train_step.py, with and without the flow), one MPPI
# command (benches/plan.rs against benches/baselines/mppi_step.py on pytorch_mppi), and our car
# on a rock map against the same car in MuJoCo and PyBullet (examples/engine_speed.rs against
# benches/baselines/engine_car.py). Makes a virtual environment with torch, numpy, pytorch-mppi,
# mujoco and pybullet from the Python registry (a large download), waits until the machine is
# quiet, runs Rust and Python interleaved for two rounds, repeats any measurement during which
# another process used the CPU, and writes results/speed/compare.csv and results/speed/compare.md.
# Not part of CI. Usage: scripts/compare-baselines.sh [ROUNDS] [PARTS], PARTS a comma-separated
# subset of pytorch,engines (default both).
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${PIETRA_BASELINE_VENV:-${HOME:-/tmp}/.cache/pietra-baselines-venv}"
parts="${2:-pytorch,engines}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --upgrade pip
fi
case "$parts" in *pytorch*)
    "$venv/bin/python" -c "import torch, pytorch_mppi" 2>/dev/null ||
        "$venv/bin/pip" install --quiet torch numpy pytorch-mppi ;;
esac
case "$parts" in *engines*)
    "$venv/bin/python" -c "import mujoco, pybullet" 2>/dev/null ||
        "$venv/bin/pip" install --quiet numpy "mujoco==4.2.0" "pybullet==3.2.7" ;;
esac
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-${HOME:-/tmp}/.cache/pietra-target}"
# Build everything before anything is timed, so no compiler runs during a measurement.
case "$parts" in *pytorch*) cargo bench --no-run --bench train --bench plan >/dev/null 2>&1 ;; esac
case "$parts" in *engines*)
    cargo build --release --example engine_speed >/dev/null 2>&1
    export PIETRA_ENGINE_TASK="$CARGO_TARGET_DIR/engine-task"
    "$CARGO_TARGET_DIR/release/examples/engine_speed" export "$PIETRA_ENGINE_TASK" ;;
esac
mkdir -p results/speed
exec "$venv/bin/python" scripts/compare_baselines.py "${1:-2}" "$parts"
