# guidepipe: `make all` sets up .venv and runs the default pipeline; `make test` sets up and tests.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# The CPU build of torch that lies on this machine's disk; override on other machines.
TORCH_SPEC ?= torch==2.13.0
PYTEST_ARGS ?=

.PHONY: help setup all test test-fast bench lint format ui mlflow-ui clean

help: ## list the targets
	@grep -E '^[a-zA-Z_ -]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*?## "}; {printf "  %-15s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q "$(TORCH_SPEC)"
	$(PY) -m pip install -q -e ".[dev]"
	touch $(STAMP)

setup: $(STAMP) ## create .venv and install guidepipe with its dependencies

all: setup ## run the default pipeline: collect, preprocess, train BC+AFBC, evaluate, report
	$(VENV)/bin/guidepipe all

test: setup ## run the test suite (includes the reduced-pipeline regression test)
	$(PY) -m pytest -q -n 2 $(PYTEST_ARGS)

test-fast: setup ## tests without the slow end-to-end ones
	$(PY) -m pytest -q -n 2 -m "not slow" $(PYTEST_ARGS)

bench: setup ## benchmarks: print figures, write outputs/bench/results.json
	$(PY) bench/run.py

lint: setup ## ruff check and format check
	$(VENV)/bin/ruff check . && $(VENV)/bin/ruff format --check .

format: setup ## ruff format and autofix
	$(VENV)/bin/ruff format . && $(VENV)/bin/ruff check --fix .

ui mlflow-ui: setup ## serve the MLflow UI on http://127.0.0.1:5000
	$(VENV)/bin/mlflow ui --backend-store-uri sqlite:///outputs/mlflow.db --host 127.0.0.1 --port 5000

clean: ## remove outputs and generated data (keeps .venv)
	rm -rf outputs data/raw/* data/processed/* multirun
