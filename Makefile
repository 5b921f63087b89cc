# Two commands do everything on a fresh machine:
#   make run   - set up .venv and build the web editor and notebook widget, run the paper's experiments on the
#                bundled recordings, then start the workbench (its URL with the token is printed; Ctrl+C stops it)
#   make test  - set up .venv and run the whole test suite
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: run test bench clean fuzz web widget wheel sdist docs

$(STAMP): pyproject.toml plugins/mocapflow-gait/pyproject.toml $(wildcard native/Cargo.toml native/Cargo.lock native/src/*.rs)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test,docs]"
	$(PY) -m pip install -q -e plugins/mocapflow-gait
	touch $(STAMP)

run: $(STAMP) web widget
	$(VENV)/bin/mocapflow experiment paper --out out/paper
	$(VENV)/bin/mocapflow serve

# The suite on TEST_WORKERS pytest-xdist workers (default: one more than the CPUs, as the browser, server,
# cluster and subprocess tests spend part of their time waiting); --dist loadgroup keeps the tests of a
# module with a module-wide fixture (a server and browser, a Dask cluster, a wheel) on one worker, in order.
TEST_WORKERS ?= $(shell $(PYTHON) -c "import os; print((os.cpu_count() or 1) + 1)")
test: $(STAMP) web widget
	$(PY) -m pytest -n $(TEST_WORKERS) --dist loadgroup

bench: $(STAMP) web
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis dist build/docs

# make wheel: the binary wheel in dist/ (the Rust kernel compiled, the web editor inside), built by
# maturin; --compatibility pypi tags it manylinux_2_X after maturin's own auditwheel check of the
# glibc symbols the kernel needs (an error if it could not be). tests/test_wheel.py installs it
# (MOCAPFLOW_WHEEL=dist/...whl) or builds its own the same way.
# make wheel ZIG=1: a manylinux2014 (glibc 2.17) wheel for older Linux, linked by zig (the ziglang
# package from PyPI); a full kernel build, a few minutes.
# The gait plug-in's wheel (pure Python, its web/*.js visualisers inside) goes beside it:
# dist/mocapflow_gait-*.whl (MOCAPFLOW_GAIT_WHEEL for tests/test_wheel.py); setuptools' build/ folder
# is removed before and after, so a module deleted from the sources never comes back from it.
wheel: $(STAMP) web widget
ifeq ($(ZIG),1)
	$(PY) -m pip install -q ziglang
	PATH="$(CURDIR)/$(VENV)/bin:$$PATH" $(VENV)/bin/maturin build --release --zig --compatibility manylinux2014 \
		-i $(PY) --out dist
else
	$(VENV)/bin/maturin build --release --compatibility pypi -i $(PY) --out dist
endif
	rm -rf plugins/mocapflow-gait/build
	$(PY) -m pip wheel -q --no-deps -w dist plugins/mocapflow-gait
	rm -rf plugins/mocapflow-gait/build

# make sdist: the source distribution in dist/ (maturin sdist) with the built web editor and notebook widget
# inside, so that installing it needs no Node.js: with cargo on PATH it compiles the kernel, without it
# the build backend makes the pure-Python package (the numpy reference); tests/test_wheel.py installs one.
sdist: $(STAMP) web widget
	$(VENV)/bin/maturin sdist --out dist

# make docs: the API reference and the docs/*.md pages with the example notebooks (executed) as HTML in
# build/docs (git-ignored), Sphinx warnings as errors; tests/test_docs.py builds it the same way.
DOCS_OUT ?= build/docs
docs: $(STAMP) widget
	$(PY) docs/api/build.py $(DOCS_OUT)

# The browser editor (web/, Vite) built into the server package: npm ci when the lock file
# changed, a build when its sources changed (the build output is not committed).
WEB_INDEX := src/mocapflow/server/static/index.html
web: $(WEB_INDEX)

web/node_modules/.package-lock.json: web/package-lock.json
	cd web && npm ci --no-audit --no-fund
	touch $@

$(WEB_INDEX): web/node_modules/.package-lock.json $(filter-out web/src/widget/%,$(shell find web/src -type f 2>/dev/null)) web/index.html web/package.json web/vite.config.ts
	cd web && npm run build

# The notebook widget (mocapflow.show): web/src/widget/index.tsx and the editor's views it imports, built by
# Vite as one ES module and its CSS into the display package (not committed either; in the wheel).
WIDGET_JS := src/mocapflow/display/static/widget.js
widget: $(WIDGET_JS)

$(WIDGET_JS): web/node_modules/.package-lock.json $(shell find web/src -type f 2>/dev/null) web/package.json web/vite.widget.config.ts
	cd web && npm run build:widget

# make fuzz: the long fuzz runs (FUZZ_SECONDS each, default 10 min): atheris on the BVH and C3D
# readers, then the mutation campaign over every real file; findings land in fuzz/findings/
FUZZ_SECONDS ?= 600
fuzz: $(STAMP)
	$(PY) -m pip install -q atheris
	mkdir -p fuzz/findings/work-bvh fuzz/findings/work-c3d
	$(PY) fuzz/fuzz_bvh.py fuzz/findings/work-bvh tests/corpus/bvh -max_total_time=$(FUZZ_SECONDS) -rss_limit_mb=1600 -timeout=5 -artifact_prefix=fuzz/findings/bvh- -print_final_stats=1
	$(PY) fuzz/fuzz_c3d.py fuzz/findings/work-c3d tests/corpus/c3d -max_total_time=$(FUZZ_SECONDS) -rss_limit_mb=1600 -timeout=5 -artifact_prefix=fuzz/findings/c3d- -print_final_stats=1
	$(PY) fuzz/campaign.py --seconds $(FUZZ_SECONDS) --findings fuzz/findings
