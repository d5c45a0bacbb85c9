# Quick start: `make demo`, then `make test`. Both create .venv on first use.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT := reports

.PHONY: demo test test-slow test-all test-target bench browser clean docs findings

LOCK := requirements.lock
LOCK_TOOL := .venv-lock
UV_VERSION := 0.13.15

.PHONY: lock

# The venv installs exactly the locked versions (hashes checked), then the package itself without
# dependencies; a changed lock (or pyproject.toml) reinstalls.
$(STAMP): $(LOCK) pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --require-hashes -r $(LOCK)
	$(BIN)/pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

# Renews requirements.lock from pyproject.toml's ranges (newest versions that satisfy them, for
# every platform and Python >= 3.11), with hashes. Installs its own tool (uv) in $(LOCK_TOOL).
lock:
	$(PY) -m venv $(LOCK_TOOL)
	$(LOCK_TOOL)/bin/pip install --quiet uv==$(UV_VERSION)
	$(LOCK_TOOL)/bin/uv pip compile pyproject.toml --extra test --extra distributed --extra docs \
	  --generate-hashes --universal --python-version 3.11 --quiet -o $(LOCK)

# Checks the shipped bench logs regenerate from their seed (to the 7 digits they are written with), runs the two default studies on the
# shipped data, and prints where their reports and firmware headers are.
demo: $(STAMP)
	$(BIN)/rsea-design bench all --out data/logs --check
	$(BIN)/rsea-design run studies/kong2012_crsea.yaml --out $(OUT)/kong2012_crsea
	$(BIN)/rsea-design run studies/bae2011_rsea_smc.yaml --out $(OUT)/bae2011_rsea_smc
	@echo
	@echo "reports:  $(OUT)/kong2012_crsea/report.html  $(OUT)/bae2011_rsea_smc/report.html"
	@echo "headers:  $(OUT)/kong2012_crsea/rsea_gains.h  $(OUT)/bae2011_rsea_smc/rsea_smc_gains.h"

# Test processes (pytest-xdist): one per core by default; `make test JOBS=1` runs them in one.
# Each test file runs whole in one process (--dist loadfile), so module fixtures are built once.
JOBS ?= auto
PYTEST := $(BIN)/python -m pytest -q -n $(JOBS) --dist loadfile

# Every test not marked slow (under 10 minutes on 2 cores). Installs Debian's chromium for the
# report's browser test when it is missing and we are root; without it that test skips.
test: $(STAMP) browser
	$(PYTEST) -m "not slow" rsea_design tests

# The slow tests only (end-to-end studies, 200-sample Monte Carlo, held-out walk checks).
test-slow: $(STAMP) browser
	$(PYTEST) -m slow tests

test-all: test test-slow

# The exported C on an emulated Cortex-M3 (export --verify --target): the whole verify
# trajectories, float and double, both controllers. Needs Debian's gcc-arm-none-eabi,
# libnewlib-arm-none-eabi and qemu-system-arm (the tests skip, saying so, without them).
test-target: $(STAMP)
	$(BIN)/python -m pytest -q -n 0 -rs tests/export/test_target_run.py tests/export/test_target_strict.py

browser:
	@command -v chromium >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && \
	  apt-get update -qq >/dev/null && \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; } || \
	  echo "chromium is not installed: the browser test of the report will skip"

# The documentation site in site/ (MkDocs, warnings as errors); its reference pages are generated
# from the code at build time (docs/hooks/reference.py). `make test` builds it too (tests/test_docs.py).
docs: $(STAMP)
	$(BIN)/mkdocs build --strict --site-dir site

# The papers' numbers beside ours, from the demo's studies, into docs/findings.json (the docs'
# findings page) and the README's results block: run after a change that moves a result.
findings: demo
	$(BIN)/rsea-design findings $(OUT)/kong2012_crsea $(OUT)/bae2011_rsea_smc \
	  --rig docs/_partials/tmech12_bench.json \
	  --out docs/findings.json --readme README.md --data-page docs/data.md

# Benchmarks: each script prints a table.
bench: $(STAMP)
	@for f in benchmarks/*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) $(LOCK_TOOL) .pytest_cache $(OUT)/kong2012_crsea $(OUT)/bae2011_rsea_smc $(OUT)/sweep_margin
