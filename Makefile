# Every target sets up (or updates) .venv on its own: on a fresh machine `make demo` and `make test` suffice.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.plantorv-installed
PYTEST_WORKERS ?= 2

.PHONY: setup demo test lint bench clean reliability

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	@$(BIN)/python -m pip install -q --upgrade pip
	@$(BIN)/python -m pip install -q -e '.[dev]'
	@touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/plantorv solve "put blocks in matching trays"

test: $(STAMP)
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) -p no:cacheprovider -ra

lint: $(STAMP)
	$(BIN)/ruff check plantorv tests bench
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python -m bench

# The full reliability suites (corpus also in fresh processes, 200 solve runs, 10,000 fuzzed targets);
# one process (-n 0) so the figures table at the end covers every suite; -s shows each soak run as it starts.
reliability: $(STAMP)
	PLANTORV_RELIABILITY=1 $(BIN)/python -m pytest -n 0 -p no:cacheprovider -q -s -rfEX tests/reliability

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache build *.egg-info
