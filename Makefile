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

# The benchmarks' peers that are not plantorv's dependencies (Open3D for segmentation) live in their own venv,
# built once on demand; when it cannot be built (no wheel for this Python, no registry), the peer is skipped.
# Open3D needs libusb-1.0, which a bare machine lacks: the libusb-package wheel brings it (linked into lib/).
BENCH_VENV := .venv-bench
$(BENCH_VENV)/.peers:
	@echo "bench: building $(BENCH_VENV) with open3d for the segmentation peer (once, ~1 GB; BENCH_PEERS=0 skips it)"
	@if $(PY) -m venv $(BENCH_VENV) && $(BENCH_VENV)/bin/python -m pip install --progress-bar on --timeout 60 open3d libusb-package \
		&& ln -sf "$$($(BENCH_VENV)/bin/python -c 'import libusb_package, pathlib; print(pathlib.Path(libusb_package.__file__).parent / "libusb-1.0.so")')" $(BENCH_VENV)/lib/libusb-1.0.so.0; then \
		touch $@; else echo "bench: $(BENCH_VENV) not built; the Open3D peer is skipped (by hand: $(PY) -m venv $(BENCH_VENV) && $(BENCH_VENV)/bin/pip install open3d)"; fi

BENCH_PEERS ?= 1
bench: $(STAMP) $(if $(filter 1,$(BENCH_PEERS)),$(BENCH_VENV)/.peers)
	$(BIN)/python -m bench

# The full reliability suites (corpus also in fresh processes, 200 solve runs, 10,000 fuzzed targets);
# one process (-n 0) so the figures table at the end covers every suite; -s shows each soak run as it starts.
reliability: $(STAMP)
	PLANTORV_RELIABILITY=1 $(BIN)/python -m pytest -n 0 -p no:cacheprovider -q -s -rfEX tests/reliability

clean:
	rm -rf $(VENV) $(BENCH_VENV) .pytest_cache .mypy_cache .ruff_cache build *.egg-info
