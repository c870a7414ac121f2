# safeconfirm: every target creates .venv if needed and installs what it needs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test bench bench-perception bench-live crash-live mutation proofs table docs clean bench-diagnostics recordings bench-live-frames bench-view chromium soak fuzz faults

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e ".[test,plot,bench]"
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m workcell demo

# The live view's browser tests need Debian's chromium: installed here where we are root, else a clear failure.
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    apt-get update && apt-get install -y chromium; \
	  else \
	    echo "make: chromium is not on PATH and cannot be installed here (needs root and apt-get)." >&2; \
	    echo "      Install Debian's chromium (apt-get install chromium): the live view's browser tests need it." >&2; \
	    exit 1; \
	  fi; }

# The suite runs in TEST_WORKERS processes (pytest-xdist), a test file per worker at a time: the live tests' module
# fixtures (recordings, a scenario behind a browser) are made once per file. TEST_WORKERS=0 runs it in one process.
TEST_WORKERS ?= 2
test: $(STAMP) chromium
	$(PY) -m pytest -n $(TEST_WORKERS) --dist loadfile
	$(PY) -m proofs

proofs: $(STAMP)
	$(PY) -m proofs

table: $(STAMP)
	$(PY) -m proofs.table --format md

docs: $(STAMP)
	$(PY) -m proofs.docs --write

bench: $(STAMP)
	$(PY) benchmarks/bench_kernel.py

bench-live: $(STAMP)
	$(PY) -m pip install --quiet -e ".[live]"
	$(PY) benchmarks/bench_live.py --json benchmarks/live.json

crash-live: $(STAMP)
	SERVE_CRASH_RUNS=20 $(PY) -m pytest tests/workcell/test_serve_crash.py -q

bench-perception: $(STAMP)
	$(PY) benchmarks/bench_perception.py

bench-diagnostics: $(STAMP)
	$(PY) benchmarks/bench_diagnostics.py

bench-view: $(STAMP) chromium
	$(PY) benchmarks/bench_view.py

# Soak (issue 15 part 2, docs/RELIABILITY.md "Soak"): SOAK_MIN minutes (default 10) of a live cell with faults;
# figures in out/soak.json and out/soak.txt.
SOAK_MIN ?= 10
soak: $(STAMP)
	$(PY) -m pip install --quiet -e ".[live]"
	SOAK_MIN=$(SOAK_MIN) $(PY) benchmarks/soak.py --out out

# Wire fuzz (issue 15 part 1, docs/RELIABILITY.md "Wire fuzz"): FUZZ_CASES (10^6) hostile claims on FUZZ_WORKERS
# processes against the independent checker, the two controls (a kernel with freshness or integrity switched off
# must be caught), then FUZZ_EXAMPLES of the hypothesis fuzz. Figures in out/fuzz*.json and out/fuzz*.txt.
FUZZ_CASES ?= 1000000
FUZZ_WORKERS ?= 2
FUZZ_EXAMPLES ?= 1000
fuzz: $(STAMP)
	$(PY) -m tests.reliability.wire_campaign --cases $(FUZZ_CASES) --workers $(FUZZ_WORKERS) --out out/fuzz.json
	$(PY) -m tests.reliability.wire_campaign --cases 100000 --workers 1 --broken freshness --expect-failure \
		--out out/fuzz-control-freshness.json
	$(PY) -m tests.reliability.wire_campaign --cases 100000 --workers 1 --broken integrity --expect-failure \
		--out out/fuzz-control-integrity.json
	FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(PY) -m pytest tests/reliability/test_wire_fuzz.py -q -p no:cacheprovider \
		--hypothesis-show-statistics

mutation: $(STAMP)
	$(PY) -m pip install --quiet -e ".[mutation]"
	$(PY) proofs/mutation.py

faults: $(STAMP)
	$(PY) -m proofs.faults

clean:
	rm -rf $(VENV) build dist *.egg-info mutants out .hypothesis .pytest_cache

# Live cell: recordings of seed 001 scenarios 1a and 2a for the adapter processes (about 110 MB, generated, not
# bundled), and the frame-to-decision benchmark with real processes (README "Running a live cell").
recordings: $(STAMP)
	@for s in s001_1a_trolley_exception s001_2a_person_in_out; do \
	  test -f build/recordings/$$s/recording.json || $(PY) -m workcell record $$s --out build/recordings/$$s; done

bench-live-frames: $(STAMP)
	$(PY) benchmarks/bench_frames.py
