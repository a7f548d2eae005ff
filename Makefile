# Two commands for a newcomer: `make demo` and `make test`. Both set up .venv when missing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PYTEST_ARGS ?=
# test processes (pytest-xdist): whole modules to each, so module fixtures run once; 1: in this process
TEST_WORKERS ?= 2
XDIST := $(if $(filter 1,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile)

.PHONY: demo test test-long setup bench conformance clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/digfuzz demo --out out/demo

test: $(STAMP)
	$(PY) -m pytest $(XDIST) $(PYTEST_ARGS)

# Ten times the hypothesis examples per property (tests/profile.py); the same tests.
test-long: $(STAMP)
	DIGFUZZ_TEST_PROFILE=long $(PY) -m pytest $(XDIST) $(PYTEST_ARGS)

bench: $(STAMP)
	$(PY) -m pip install --quiet -e '.[bench]'
	$(PY) benchmarks/run_all.py

# fuzzylite's example engines against digfuzz's import (docs/interchange.md). pyfuzzylite's
# metadata pins numpy<2, hence --no-deps (it needs only numpy, which digfuzz has).
conformance: $(STAMP)
	$(PY) -m pip install --quiet --no-deps 'pyfuzzylite>=8,<9'
	$(PY) -m pytest -m slow tests/interchange/test_conformance.py $(PYTEST_ARGS)

clean:
	rm -rf $(VENV) out .pytest_cache .hypothesis
