# `make demo` and `make test` create the virtual environment when it is missing.
VENV ?= .venv
PYTHON ?= python3
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: venv test test-fast lint demo check clean mutate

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

# Mutation testing of the safety- and trust-critical modules ([tool.mutmut] in pyproject.toml):
# slow (tens of minutes), not in CI. Works in mutants/ (kept: an unchanged function's results
# are reused; `make clean` drops them); `mutmut browse` shows the survivors. A subset:
# make mutate MUTANTS='dmpc_codegen.safety.* dmpc_codegen.world.touchdown.*'
MUTATE_STAMP := $(VENV)/.installed-mutate
MUTANTS ?=

$(MUTATE_STAMP): pyproject.toml $(STAMP)
	$(PY) -m pip install -q -e '.[test,mutate]'
	touch $(MUTATE_STAMP)

mutate: $(MUTATE_STAMP)
	$(VENV)/bin/mutmut run $(MUTANTS)
	$(VENV)/bin/mutmut results --all true | awk -F': ' '{print $$2}' | sort | uniq -c

demo: $(STAMP)
	$(VENV)/bin/dmpc-codegen simulate configs/scenarios/nominal.yaml --out runs/demo

check: $(STAMP)
	$(VENV)/bin/dmpc-codegen check configs/paper.yaml

clean:
	rm -rf runs build mutants generated/*_N* generated/build generated/CMakeLists.txt generated/multi_solver_test.c
