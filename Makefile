# The two commands of the README: `make serve` and `make test` (plus `make bench`).
# Each creates .venv if absent and installs what it needs; a stamp makes the second run fast.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
HOST ?= 127.0.0.1
PORT ?= 8000
export HOST PORT

.PHONY: serve test bench lint format clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed-runtime: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[server]'
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[server,test]'
	touch $(VENV)/.installed-runtime $@

# numba's kernels compiled once into its cache (next to the sources), so that a server or a
# test loads them in a second instead of compiling them for a minute; again when a
# source changes (all of them when a kernel source changed: numba would not notice that a
# kernel's callee in another file did; service/precompile.py).
KERNEL_SOURCES := $(shell find core service -name '*.py' 2>/dev/null)

$(VENV)/.compiled: $(VENV)/.installed-runtime $(KERNEL_SOURCES)
	$(BIN)/python -m service.precompile
	touch $@

serve: $(VENV)/.installed-runtime $(VENV)/.compiled
	exec $(BIN)/python -m service.serve

test: $(VENV)/.installed-test $(VENV)/.compiled
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -q

bench: $(VENV)/.installed-test $(VENV)/.compiled
	$(BIN)/python bench/run.py

lint: $(VENV)/.installed-test
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis
