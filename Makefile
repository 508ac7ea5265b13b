# `make run`: one vision mission on the default scenario, ending with its HTML page; `make test`: the test
# suite. Both set up first.
VENV ?= .venv
STAMP := $(VENV)/.hopsim-installed
SCENARIO ?= valley-plateau
OUT ?= runs/default
PERCEPTION ?= vision

.PHONY: run test test-fast lint setup bench clean

$(STAMP): pyproject.toml scripts/setup.sh
	VENV=$(VENV) bash scripts/setup.sh
	touch $(STAMP)

setup: $(STAMP)

run: $(STAMP)
	$(VENV)/bin/hopsim run $(SCENARIO) --perception $(PERCEPTION) --out $(OUT)

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q -p no:cacheprovider

test-fast: $(STAMP)
	$(VENV)/bin/python -m pytest -q -p no:cacheprovider -m "not regression"

lint: $(STAMP)
	$(VENV)/bin/ruff check .

bench: $(STAMP)
	$(VENV)/bin/python benchmarks/bench_core.py

clean:
	rm -rf runs .cache
