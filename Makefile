# safeconfirm: every target creates .venv if needed and installs what it needs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test bench bench-perception mutation faults proofs table docs clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e ".[test,plot,bench]"
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m workcell demo

test: $(STAMP)
	$(PY) -m pytest
	$(PY) -m proofs

proofs: $(STAMP)
	$(PY) -m proofs

table: $(STAMP)
	$(PY) -m proofs.table --format md

docs: $(STAMP)
	$(PY) -m proofs.docs --write

bench: $(STAMP)
	$(PY) benchmarks/bench_kernel.py

bench-perception: $(STAMP)
	$(PY) benchmarks/bench_perception.py

mutation: $(STAMP)
	$(PY) -m pip install --quiet -e ".[mutation]"
	$(PY) proofs/mutation.py

faults: $(STAMP)
	$(PY) -m proofs.faults

clean:
	rm -rf $(VENV) build dist *.egg-info mutants out .hypothesis .pytest_cache
