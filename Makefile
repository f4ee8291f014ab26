# `make demo` and `make test` create the virtual environment when it is missing.
VENV ?= .venv
PYTHON ?= python3
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: venv test test-fast lint demo check clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check dmpc_codegen tests scripts

# The inner loop: no solver compilation, no real-time agent processes.
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow and not realtime"

demo: $(STAMP)
	$(VENV)/bin/dmpc-codegen simulate configs/scenarios/nominal.yaml --out runs/demo

check: $(STAMP)
	$(VENV)/bin/dmpc-codegen check configs/paper.yaml

clean:
	rm -rf runs build generated/*_N* generated/build generated/CMakeLists.txt generated/multi_solver_test.c
