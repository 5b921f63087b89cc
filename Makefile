# Two commands do everything on a fresh machine:
#   make run   - set up .venv and run the main job on bundled sample data
#   make test  - set up .venv and run the whole test suite
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: run test bench clean web

$(STAMP): pyproject.toml examples/plugins/mocapflow-gait/pyproject.toml $(wildcard native/Cargo.toml native/Cargo.lock native/src/*.rs)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test]"
	$(PY) -m pip install -q -e examples/plugins/mocapflow-gait
	touch $(STAMP)

run: $(STAMP) web
	$(VENV)/bin/mocapflow experiment paper --out out/paper

test: $(STAMP) web
	$(PY) -m pytest

bench: $(STAMP) web
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis

# The browser editor (web/, Vite) built into the server package: npm ci when the lock file
# changed, a build when its sources changed (the build output is not committed).
WEB_INDEX := src/mocapflow/server/static/index.html
web: $(WEB_INDEX)

web/node_modules/.package-lock.json: web/package-lock.json
	cd web && npm ci --no-audit --no-fund
	touch $@

$(WEB_INDEX): web/node_modules/.package-lock.json $(shell find web/src -type f 2>/dev/null) web/index.html web/package.json web/vite.config.ts
	cd web && npm run build
