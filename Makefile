# The commands the README names. `make setup` is idempotent: a second run with nothing changed takes seconds.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)

.PHONY: setup test lint format bench demo foundation clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -e '.[dev]'
	@# torch-scatter has no wheel for this torch: build it against the installed torch (about 3 minutes, once).
	@$(PY) -c "import torch_scatter" 2>/dev/null || \
		$(PY) -m pip install -q --no-build-isolation --no-cache-dir torch-scatter
	$(PY) -c "import torch_scatter, beacon; print('setup ok: torch-scatter', torch_scatter.__version__)"
	@rm -f $(VENV)/.installed-*
	@touch $@

# pytest exits 5 when it collected no test; that is not a failure of the suite. The 20 slowest tests are listed at
# the end, so that they stay visible. The files run in parallel, one worker per core (pytest-xdist; a file's tests
# stay on one worker, so its module fixtures are built once; at most 4 workers, each may run a training child):
# TEST_WORKERS=0 runs them in this process. Each worker forks its `python -m beacon.*` children from a warm process
# that has imported torch, Lightning and the rest once (tests/zygote.py); BEACON_TEST_ZYGOTE=0 starts each afresh.
# Each worker and its children run torch on TEST_THREADS threads (1: one per worker's core; two workers of torch's
# default two threads on two cores ran the suite in 1.24x the time); with TEST_WORKERS=0 give it the core count.
TEST_WORKERS ?= auto
TEST_THREADS ?= 1
test: setup
	OMP_NUM_THREADS=$(TEST_THREADS) $(PY) -m pytest -n $(TEST_WORKERS) --maxprocesses 4 --dist loadfile --durations=20 $(PYTEST_ARGS) || [ $$? -eq 5 ]

lint: setup
	$(VENV)/bin/ruff check src tests experiments
	$(VENV)/bin/ruff format --check src tests experiments

format: setup
	$(VENV)/bin/ruff format src tests experiments
	$(VENV)/bin/ruff check --fix src tests experiments

# Every CPU benchmark, each replacing its own section of docs/benchmarks.md (experiments/benchmarks/gpu.sh needs CUDA).
bench: setup
	$(PY) experiments/benchmarks/bev_pool.py --write docs/benchmarks.md
	$(PY) experiments/benchmarks/renderer.py --write docs/benchmarks.md
	$(PY) experiments/benchmarks/geodesic.py --write docs/benchmarks.md
	$(PY) experiments/benchmarks/freespace.py --write docs/benchmarks.md
	$(PY) experiments/benchmarks/loader.py --write docs/benchmarks.md
	$(PY) experiments/benchmarks/data_build.py --write docs/benchmarks.md
	$(PY) experiments/benchmarks/train_step.py --write docs/benchmarks.md
	$(PY) experiments/benchmarks/step_levers.py --write docs/benchmarks.md
	$(PY) experiments/benchmarks/step_levers.py --experiment full_guess_image_foundation --levers bf16_autocast --write docs/benchmarks.md
	$(PY) experiments/benchmarks/voxelize.py --write docs/benchmarks.md
	$(PY) experiments/benchmarks/predictor.py --write docs/benchmarks.md
	$(PY) experiments/benchmarks/scaling.py --write docs/benchmarks.md

# The main job on the embedded default: builds the dataset if missing, trains both stages of the paper's model
# (experiment=full) and of the model that reads the reference most at equal steps (experiment=full_referent_rgb,
# beyond the paper; experiments/grounding/), evaluates each, and prints both rows with their grounding diagnostics.
DEMO_DIR ?= runs/demo
demo: setup
	$(PY) -m beacon.train -m experiment=full,full_referent_rgb hydra.sweep.dir=$(DEMO_DIR)
	$(PY) -m beacon.report dir=$(DEMO_DIR)

# Stage 0: pretrain the tiny foundation from scratch — the image encoder, then the VLM — and ship both into
# src/beacon/zoo/ (docs/foundation.md; about 30 + 40 minutes on 2 cores, rendering their sets included).
# The shipped VLM is run D (1 200 steps from random weights) continued for 1 200 more (run G): two runs, the second
# starting from the first's shipped weights (experiments/foundation/README.md).
foundation: setup
	$(PY) -m beacon.pretrain ship=tiny-image-encoder
	$(PY) -m beacon.pretrain pretrain=vlm hydra.run.dir=runs/foundation/vlm-D ship=tiny-vlm
	$(PY) -m beacon.pretrain pretrain=vlm pretrain.init_from=tiny-vlm hydra.run.dir=runs/foundation/vlm-G ship=tiny-vlm

clean:
	rm -rf runs multirun outputs .pytest_cache
