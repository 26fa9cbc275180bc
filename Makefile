# One command each: `make test`, `make datasets`, `make bench`.
# Every target sets itself up: it creates .venv and installs the project on first use.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
DATA   ?= data
RUNS   ?= runs
REPORTS ?= reports
SCALE  ?= default
WORKERS ?= 2
# One BLAS/OpenMP thread per process: builds and benches run their own processes on 2 cores.
export OMP_NUM_THREADS ?= 1

.PHONY: setup test datasets bench train evaluator eval clean-data

setup: $(STAMP)

$(STAMP): pyproject.toml
	@bash scripts/ensure_system_libs.sh
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# torch first, pinned: the CPU build on this machine's disk; later installs then keep it.
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev]'
	@touch $(STAMP)

test: $(STAMP)
	@bash scripts/ensure_system_libs.sh
	$(PY) -m pytest -n $(WORKERS) tests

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
