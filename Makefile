# Set-up is part of every target: a fresh clone needs only `make test` or `make reproduce`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
RUN_DIR ?= outputs/table1

.PHONY: install test test-slow reproduce network clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,dask]"
	@touch $(STAMP)

install: $(STAMP)

## The test suite (slow full-scale checks excluded; `make test-slow` runs them).
test: install
	$(BIN)/python -m pytest

test-slow: install
	$(BIN)/python -m pytest -m slow

PLANNERS ?= idm1 idm2 idm3 mpc mpc_agg spap spap_agg
EPISODES ?= 10000

## Table I's rows at full scale: one sweep per planner, all on the same episodes, under $(RUN_DIR)/.
reproduce: install
	@for planner in $(PLANNERS); do \
	    $(BIN)/python -m pipelines.sweep planner=$$planner episodes=$(EPISODES) hydra.run.dir=$(RUN_DIR)/$$planner || exit 1; \
	done

## Rebuild the committed SUMO network from its plain XML sources.
network: install
	$(BIN)/python -m spap.sim.network.build

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
