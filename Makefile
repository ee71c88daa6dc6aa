# Set-up is part of every target: a fresh clone needs only `make test` or `make reproduce`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
# make test on every core (pytest-xdist), each test file in one worker (its module fixtures built once);
# PARALLEL= runs the suite in one process
PARALLEL ?= -n auto --dist loadfile

.PHONY: install lint format test test-fast test-slow mutation docs docs-serve reproduce reproduce-all network ui clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,dask,tracking,lint,mutation,docs]"
	@touch $(STAMP)

install: $(STAMP)

## Lint and types: ruff (rules and format in pyproject.toml) and mypy over spap/ and pipelines/.
lint: install
	$(BIN)/ruff check spap pipelines tests examples
	$(BIN)/ruff format --check spap pipelines tests examples
	$(BIN)/mypy

## Rewrite the code in the project's format and apply ruff's safe fixes.
format: install
	$(BIN)/ruff format spap pipelines tests examples
	$(BIN)/ruff check --fix spap pipelines tests examples

## The test suite (slow full-scale checks excluded; `make test-slow` runs them).
test: install
	$(BIN)/python -m pytest $(PARALLEL)

## The unit tests only (no SUMO process, server or install), for the edit-test loop: about a minute.
test-fast: install
	$(BIN)/python -m pytest $(PARALLEL) -m "not sumo and not slow"

test-slow: install
	$(BIN)/python -m pytest -m slow

## Mutation testing of the safety-critical modules (cosmic-ray; docs/testing.md): hours on 2 cores, resumable.
## MODULE=spap/planners/safety.py: one module; JOBS=N: modules side by side; WORKERS=N: processes per module
## (JOBS x WORKERS <= cores); FRESH=true: start afresh.
mutation: install
	$(BIN)/python -m spap.tools.mutation --jobs $(or $(JOBS),2) --workers $(or $(WORKERS),1) \
		$(if $(MODULE),--module $(MODULE),) \
		$(if $(filter true,$(FRESH)),--fresh,)

## The documentation site from docs/ (mkdocs.yml), strict: a broken link or a missing page fails.
docs: install
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

DOCS_PORT ?= 8000
## The documentation site on http://127.0.0.1:$(DOCS_PORT), rebuilt as pages change.
docs-serve: install
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs serve --strict --dev-addr 127.0.0.1:$(DOCS_PORT)

RESULTS := outputs/published
TABLE1_DIR ?= outputs/table1/reproduce
# `make reproduce RESUME=true` finishes an interrupted run (finished rows are kept).
RESUME_FLAG := $(if $(filter true,$(RESUME)),resume=true,)

## Table I at full scale (7 planners x 10,000 episodes, the same episodes for all), then publish it.
reproduce: install
	$(BIN)/python -m pipelines.table1 $(RESUME_FLAG) hydra.run.dir=$(TABLE1_DIR)
	$(BIN)/python -m pipelines.publish table1=$(TABLE1_DIR)

## Every published run made again and published (spap.config.experiments.PUBLISHED; about 3.5 h on 2 cores):
## the README's sections and docs/reproduction.md regenerate from them. RESUME=true finishes an interrupted one.
reproduce-all: install
	$(BIN)/python -m pipelines.reproduce $(RESUME_FLAG)

## MLflow's UI on the project's tracking store (every tracked run): http://127.0.0.1:$(UI_PORT)
UI_PORT ?= 5000
# TRACKING_URI=...: another store (default: spap.config.defaults.DEFAULT_TRACKING_URI)
ui: install
	@echo "MLflow's UI: http://127.0.0.1:$(UI_PORT)/#/experiments?workflowType=machine_learning (runs, metrics, descriptions)"
	MLFLOW_SERVER_ENABLE_JOB_EXECUTION=false $(BIN)/mlflow ui --host 127.0.0.1 --port $(UI_PORT) --workers 1 \
		--backend-store-uri "$(or $(TRACKING_URI),$$($(BIN)/python -c 'from spap.config.defaults import DEFAULT_TRACKING_URI as u; print(u)'))"

## Rebuild the committed SUMO network from its plain XML sources.
network: install
	$(BIN)/python -m spap.network.build

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis .mypy_cache .ruff_cache .mutation site
