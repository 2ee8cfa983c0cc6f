#!/usr/bin/env bash
# The paper's Tables I–III on the embedded benchmark: every ablation row and the VLM + point head baseline, three
# seeds each, then the report. Re-running skips finished jobs (their metrics.json exists), so the sweep resumes.
set -euo pipefail
cd "$(dirname "$0")/../.."
SWEEP=${SWEEP:-multirun/ablation_table}
PY=${PY:-.venv/bin/python}
$PY -m beacon.train -m experiment=full '+ablation=glob(*)' seed=0,1,2 hydra.sweep.dir="$SWEEP"
$PY -m beacon.train -m experiment=vlm_point_head +ablation=none seed=0,1,2 hydra.sweep.dir="$SWEEP"
$PY -m beacon.report dir="$SWEEP" out=experiments/ablation_table
