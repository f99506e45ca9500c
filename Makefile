# mesocrete — the two commands a lab user needs: `make run` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
WORKERS ?= 1
## Test processes (pytest-xdist). Each test module is a group run in one process (the
## browser tests one group), the longest measured first (tests/conftest.py,
## tests/groups.py); each process has its own Redis and PostgreSQL databases. Three on two
## cores: many tests wait (on servers, workers, timeouts, the browser), and a third
## process fills those waits (the tests' 7 min 17 s became 5 min 50 s, quiet machine).
TEST_PROCESSES ?= 3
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

PYTEST   := $(BIN)/python -m pytest
PARALLEL := -n $(TEST_PROCESSES) --dist loadgroup --no-loadscope-reorder
## junit XML of every pass (each test's seconds and process): `python -m tests.groups
## --write build/test-results/*.xml` rebalances the groups from a whole `make test`.
RESULTS  := build/test-results
## The fast tier: no full curves or seed studies, no browser, SQLite only, no timing.
FAST     := not slow and not browser and not postgresql and not timing

## Compiles (or loads) every numba kernel once into the cache, before the test processes
## and the workers they start load it (a clean clone compiles for about a minute, in
## WARM_UP_PROCESSES processes side by side: numba compiles on one core).
WARM_UP_PROCESSES ?= 2
WARM_UP  := $(BIN)/python -c "from mesocrete.simulation import warm_up; print(f'numba kernels ready in {warm_up($(WARM_UP_PROCESSES)):.0f} s')"

## The whole test suite; first starts Redis and PostgreSQL and installs Chromium where
## missing (each script fails saying what is missing: no test is skipped). The tests
## marked `timing` (bounds on elapsed time) run after the rest, by themselves, spread
## over three processes: all but the browser's draw wait on hung archives, so the draw
## has a core to itself (33 s against 48–65 s one after another); both passes count.
test: $(STAMP)
	bash scripts/ensure-services.sh
	bash scripts/ensure-chromium.sh
	$(WARM_UP)
	@rm -f $(RESULTS)/suite.xml $(RESULTS)/timing.xml
	status=0; \
	$(PYTEST) -q $(PARALLEL) -m "not timing" --durations=25 --junitxml=$(RESULTS)/suite.xml || status=1; \
	$(PYTEST) -q -n 3 --dist load -m timing --durations=5 --junitxml=$(RESULTS)/timing.xml || status=1; \
	$(BIN)/python -m tests.groups $(RESULTS)/suite.xml $(RESULTS)/timing.xml || status=1; \
	exit $$status

## The fast tier (a few minutes): units, laws, geometry, golden runs, elastic lab tests,
## the fast stability cases, the service on SQLite, the paper's rows to the peak.
test-fast: $(STAMP)
	bash scripts/ensure-services.sh redis
	$(WARM_UP)
	@rm -f $(RESULTS)/fast.xml
	status=0; \
	$(PYTEST) -q $(PARALLEL) -m "$(FAST)" --durations=15 --junitxml=$(RESULTS)/fast.xml || status=1; \
	$(BIN)/python -m tests.groups $(RESULTS)/fast.xml || status=1; \
	exit $$status

## Benchmark table (see docs/BENCHMARKS.md).
bench: $(STAMP)
	bash scripts/ensure-services.sh
	bash scripts/ensure-chromium.sh
	$(BIN)/python -m bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
