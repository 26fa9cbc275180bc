# One command each: `make test`, `make datasets`, `make bench` (`make lock` refreshes the lock).
# Every target sets itself up: it creates .venv and installs the project on first use.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
LOCK   := constraints.txt
DATA   ?= data
RUNS   ?= runs
REPORTS ?= reports
SCALE  ?= default
WORKERS ?= 2
# One BLAS/OpenMP thread per process: builds and benches run their own processes on 2 cores.
export OMP_NUM_THREADS ?= 1

.PHONY: setup lock test datasets bench train evaluator eval clean-data

setup: $(STAMP)

# Every package at the version of the lock (constraints.txt, refreshed by `make lock`): pip itself,
# torch (the CPU build on this machine's disk) first, then the project; PIP_CONSTRAINT also
# reaches pip's isolated build environment, so the build back-end is the locked one too.
$(STAMP): pyproject.toml $(LOCK)
	@bash scripts/ensure_system_libs.sh
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	PIP_CONSTRAINT=$(LOCK) $(PY) -m pip install -q pip
	PIP_CONSTRAINT=$(LOCK) $(PY) -m pip install -q torch
	PIP_CONSTRAINT=$(LOCK) $(PY) -m pip install -q -e '.[dev]'
	@touch $(STAMP)

# Re-resolve every dependency in a fresh temporary venv and rewrite the lock (then make test).
lock:
	PYTHON=$(PYTHON) bash scripts/lock.sh

test: $(STAMP)
	@bash scripts/ensure_system_libs.sh
	$(PY) -m pytest -n $(WORKERS) --dist loadgroup tests

datasets: $(STAMP)
	$(PY) -m pipelines datasets --data $(DATA) --scale $(SCALE) --workers $(WORKERS)

bench: $(STAMP)
	$(PY) -m pipelines bench --out bench

# WORKERS training processes (DDP) of OMP_NUM_THREADS torch threads each: one thread per core
# stays fast when other jobs share the cores.
train: $(STAMP)
	$(PY) -m pipelines train --data $(DATA) --runs $(RUNS) --workers $(WORKERS) --threads $(OMP_NUM_THREADS)

# The text-motion evaluator (FID, R-precision) on both datasets' train splits: RUNS/evaluator.
evaluator: $(STAMP)
	$(PY) -m pipelines evaluator --data $(DATA) --runs $(RUNS)

# The paper's Tables 1, 2, 4 (after make train and make evaluator): REPORTS/tables.md, tables.json, figures/.
eval: $(STAMP)
	$(PY) -m pipelines eval --data $(DATA) --runs $(RUNS) --reports $(REPORTS) --workers $(WORKERS)

clean-data:
	rm -rf $(DATA)
