# Foilpath developer commands. Every target creates .venv on first use.
PY      ?= python3.11
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
export NUMBA_CACHE_DIR ?= $(CURDIR)/.cache/numba
export MPLBACKEND ?= Agg

.PHONY: run test lint bench bench-plan bench-terrain bench-sim bench-campaign bench-api bench-highwind bench-reach bench-sensing bench-strikes clean terrain-data

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[dev]"
	@touch $(STAMP)

venv: $(STAMP)

# make run [API_PORT=8000] [VIEWER_PORT=8080] [HOST=127.0.0.1]
API_PORT    ?= 8000
VIEWER_PORT ?= 8080
HOST        ?= 127.0.0.1

run: $(STAMP)
	$(BIN)/python -m foilpath_viewer.launch --host $(HOST) --port $(VIEWER_PORT) --api-port $(API_PORT)

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -n 2 tests

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/lint-imports

bench-plan: $(STAMP)
	$(BIN)/python benchmarks/bench_plan.py

bench-terrain: $(STAMP)
	$(BIN)/python benchmarks/bench_terrain.py

bench-sim: $(STAMP)
	$(BIN)/python benchmarks/bench_sim.py

bench-campaign: $(STAMP)
	$(BIN)/python benchmarks/bench_campaign.py

bench-api: $(STAMP)
	$(BIN)/python benchmarks/bench_api.py

bench-highwind: $(STAMP)
	$(BIN)/python benchmarks/bench_high_wind.py

bench-reach: $(STAMP)
	$(BIN)/python benchmarks/bench_reach.py

bench-sensing: $(STAMP)
	$(BIN)/python benchmarks/bench_sensing.py

bench-strikes: $(STAMP)
	$(BIN)/python benchmarks/bench_strikes.py

bench: bench-plan bench-terrain bench-sim bench-campaign bench-highwind bench-sensing bench-api bench-reach bench-strikes

terrain-data: $(STAMP)
	$(BIN)/python terrain/make_builtin_terrains.py

clean:
	rm -rf $(VENV) .cache .pytest_cache
