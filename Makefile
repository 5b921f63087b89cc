# Two commands do everything on a fresh machine:
#   make run   - set up .venv and run the main job on bundled sample data
#   make test  - set up .venv and run the whole test suite
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: run test bench clean

$(STAMP): pyproject.toml examples/plugins/mocapflow-gait/pyproject.toml $(wildcard native/Cargo.toml native/Cargo.lock native/src/*.rs)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test]"
	$(PY) -m pip install -q -e examples/plugins/mocapflow-gait
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/mocapflow experiment paper --out out/paper

test: $(STAMP)
	$(PY) -m pytest

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
