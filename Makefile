# Quick start: `make demo` then `make test`. Both create .venv on first use.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow bench data clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

# Runs the default studies on the shipped data; writes the report and the firmware header.
demo: $(STAMP)
	$(BIN)/rsea-design bench all --out data/logs --check

# The tests that `make test` runs (everything not marked slow), within 10 minutes on 2 cores.
test: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow" rsea_design tests

# The slow tests only.
test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow tests

# Benchmarks: each script prints a table.
bench: $(STAMP)
	@for f in benchmarks/*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) reports/out .pytest_cache
