# mesocrete — the two commands a lab user needs: `make run` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
WORKERS ?= 1
## Test processes (pytest-xdist): the science modules share them; the service and browser
## tests stay in one (tests/conftest.py).
TEST_PROCESSES ?= 2
STAMP  := $(VENV)/.installed
## One numba cache for the tests, the workers they start and `make run` (scripts/run.sh
## uses the same default), so the kernels `make test` compiles first are the ones loaded.
export NUMBA_CACHE_DIR ?= $(CURDIR)/data/numba-cache

.PHONY: run test test-fast bench install clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[service,test]'
	@touch $(STAMP)

install: $(STAMP)

## Set everything up and serve the UI and API on http://127.0.0.1:8000 (WORKERS=N workers).
run: $(STAMP)
	WORKERS=$(WORKERS) bash scripts/run.sh

## The whole test suite; first starts Redis and PostgreSQL and installs Chromium where
## missing (each script fails saying what is missing: no test is skipped).
test: $(STAMP)
	bash scripts/ensure-services.sh
	bash scripts/ensure-chromium.sh
	@# compile (or load) every numba kernel once into the cache, before the test processes
	@# and the workers they start load it (a clean clone compiles for minutes)
	$(BIN)/python -c "from mesocrete.simulation import warm_up; print(f'numba kernels ready in {warm_up():.0f} s')"
	$(BIN)/python -m pytest -q -n $(TEST_PROCESSES) --dist loadgroup --durations=25

## Everything except the long physics runs and the browser.
test-fast: $(STAMP)
	bash scripts/ensure-services.sh
	$(BIN)/python -m pytest -q -m "not slow and not browser"

## Benchmark table (see docs/BENCHMARKS.md).
bench: $(STAMP)
	bash scripts/ensure-services.sh
	bash scripts/ensure-chromium.sh
	$(BIN)/python -m bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
