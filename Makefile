# Two commands on a fresh machine with Python 3.11: `make repro` and `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install repro seeds dashboard test test-slow test-ci-slow test-all params lock clean-venv

# Tests run in TEST_WORKERS pytest-xdist processes, one test file per process at a time; one torch
# thread each (OMP_NUM_THREADS), so the processes share the cores instead of oversubscribing them;
# the files in collection order, the longest first (tests/conftest.py, LONGEST_FIRST).
TEST_WORKERS ?= 2
PYTEST := OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder

$(STAMP): pyproject.toml requirements.lock
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/pip install -q -r requirements.lock
	$(BIN)/pip install -q --no-deps -e .
	@touch $(STAMP)

install: $(STAMP)

# Stage commands call `python`, so the environment's bin/ goes first on PATH. DVC skips the evaluations
# whose committed metrics are current, so these are then logged into MLflow (once; see docs/mlflow.md).
# The target is the default pipeline's dvc.yaml: a bare `dvc repro` collects every dvc.yaml of the
# repository, so in a fresh clone it would run seeds/dvc.yaml's 75 minutes as well.
repro: $(STAMP)
	PATH="$(abspath $(BIN)):$$PATH" dvc repro dvc.yaml
	$(BIN)/python -m potential_field.evaluation.dashboard

# The training-seed spread (reports/seeds.md, seeds/dvc.yaml): every ETH/UCY fold retrained with the
# seeds of conf/seeds/default.yaml, after `make repro` (whose run is the first seed); not part of it
# (BENCHMARKS.md, Seeds: about 75 minutes here).
seeds: $(STAMP)
	PATH="$(abspath $(BIN)):$$PATH" dvc repro seeds/dvc.yaml

# The MLflow UI on 127.0.0.1:$(MLFLOW_PORT), after logging the committed metrics it does not hold yet.
MLFLOW_PORT ?= 5000
dashboard: $(STAMP)
	$(BIN)/python -m potential_field.evaluation.dashboard --serve --port $(MLFLOW_PORT)

test: $(STAMP)
	$(PYTEST)

test-slow: $(STAMP)
	$(PYTEST) -m slow

# What CI (.ci/run) runs after `make test`: the slow tests that fit its 20-minute budget beside the fast
# suite and the install (BENCHMARKS.md, Tests). `make test-slow` runs every slow test.
CI_SLOW_TESTS := tests/test_reproduce.py tests/test_cluster.py
test-ci-slow: $(STAMP)
	$(PYTEST) -m slow $(CI_SLOW_TESTS)

test-all: $(STAMP)
	$(PYTEST) -m "slow or not slow"

# Recompose params.yaml from conf/ without running anything (`dvc exp run` does this itself).
params: $(STAMP)
	$(BIN)/python -m pipeline.compose

# Regenerate the exact lock after changing dependencies in pyproject.toml.
lock: $(STAMP)
	$(BIN)/pip install -q -e ".[dev]"
	$(BIN)/pip freeze --exclude-editable > requirements.lock

clean-venv:
	rm -rf $(VENV)
