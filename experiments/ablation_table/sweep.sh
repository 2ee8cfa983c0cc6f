#!/usr/bin/env bash
# The paper's Tables I–III on the embedded benchmark: every ablation row, the VLM + point head baseline, the
# beyond-the-paper full_xattn row and the reference baselines, three seeds each, then the report.
#
# Seed-major chunks (all rows of seed 0, then seed 1, then seed 2), so a sweep stopped early still has every row.
# After each chunk the finished jobs' metrics.json and config.yaml are copied to experiments/ablation_table/runs/
# <job>/ (commit that folder: it is the sweep's record); before running, the copies there are put back into the
# sweep folder, so a sweep resumes on another machine from a clone, skipping every finished job.
# Schedule: the tiny preset's (conf/optim/tiny.yaml, the one `make demo` uses). SEEDS="0 1" to run fewer.
# Deterministic mode (trainer.deterministic=true): on the CPU the default mode already reproduces a seed exactly
# (experiments/reliability/), on a GPU it is what makes a rerun of a job give its committed metrics.
# Then the report (results.md / .json / .csv / .tex beside runs/) and pictures of the best and worst cases.
set -euo pipefail
cd "$(dirname "$0")/../.."
SWEEP=${SWEEP:-multirun/ablation_table}
RUNS=${RUNS:-experiments/ablation_table/runs}
PY=${PY:-.venv/bin/python}
SEEDS=${SEEDS:-0 1 2}

sync() { # $1 -> $2: every job folder's metrics.json and config.yaml (when present)
    for metrics in "$1"/*/metrics.json; do
        [ -e "$metrics" ] || continue
        job=$(basename "$(dirname "$metrics")")
        mkdir -p "$2/$job"
        cp "$metrics" "$2/$job/"
        [ ! -e "$1/$job/config.yaml" ] || cp "$1/$job/config.yaml" "$2/$job/"
    done
}

mkdir -p "$SWEEP" "$RUNS"
sync "$RUNS" "$SWEEP"
for seed in $SEEDS; do
    $PY -m beacon.train -m experiment=full '+ablation=glob(*)' seed="$seed" trainer.deterministic=true \
        hydra.sweep.dir="$SWEEP"
    sync "$SWEEP" "$RUNS"
    $PY -m beacon.train -m experiment=vlm_point_head,full_xattn +ablation=none seed="$seed" trainer.deterministic=true \
        hydra.sweep.dir="$SWEEP"
    sync "$SWEEP" "$RUNS"
    out="$SWEEP/random_traversable-s$seed"
    [ -e "$out/metrics.json" ] || $PY -m beacon.eval baseline=random_traversable baseline.seed="$seed" out="$out"
    sync "$SWEEP" "$RUNS"
done
for name in straight_ahead visible_floor_oracle; do # deterministic: one "seed"
    [ -e "$SWEEP/$name/metrics.json" ] || $PY -m beacon.eval baseline="$name" out="$SWEEP/$name"
done
sync "$SWEEP" "$RUNS"
$PY -m beacon.report dir="$RUNS" out="$RUNS/.."
# The best, median and worst val cases of seed 0 of the paper's model and of the point-head baseline, as pictures
# (needs the checkpoints, so only on the machine that trained them).
for row in full-none vlm_point_head-none; do
    ckpt="$SWEEP/$row-s0/stage2/checkpoints/last.ckpt"
    [ ! -e "$ckpt" ] || $PY -m beacon.viz.predictions ckpt="$ckpt" n=6 out="$RUNS/../cases/${row%-none}"
done
