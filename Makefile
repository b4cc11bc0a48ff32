# Two commands on a fresh machine with Python 3.11: `make repro` and `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install repro test test-slow test-all params lock clean-venv

$(STAMP): pyproject.toml requirements.lock
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/pip install -q -r requirements.lock
	$(BIN)/pip install -q --no-deps -e .
	@touch $(STAMP)

install: $(STAMP)

# Stage commands call `python`, so the environment's bin/ goes first on PATH.
repro: $(STAMP)
	PATH="$(abspath $(BIN)):$$PATH" dvc repro

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -m "slow or not slow"

# Recompose params.yaml from conf/ without running anything (`dvc exp run` does this itself).
params: $(STAMP)
	$(BIN)/python -m pipeline.compose

# Regenerate the exact lock after changing dependencies in pyproject.toml.
lock: $(STAMP)
	$(BIN)/pip install -q -e ".[dev]"
	$(BIN)/pip freeze --exclude-editable > requirements.lock

clean-venv:
	rm -rf $(VENV)
