# The two commands of the README. Each sets up everything it needs; a second run skips
# work already done (the stamp files below record it).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.revi-installed
SYSTEM_STAMP := $(VENV)/.system-checked
# The Khronos glTF validator (npm) checks the files our saver writes; optional: the tests
# that need it skip when Node.js is missing.
VALIDATOR := $(VENV)/node/node_modules/gltf-validator
VALIDATOR_VERSION := 2.0.0-dev.3.10
# three.js (npm) draws the browser page's assets; `revi serve` serves it from here.
THREE := $(VENV)/node/node_modules/three
THREE_VERSION := 0.187.0
TORCH := torch==2.13.0
# `make test` runs the tests on every core (pytest-xdist, a module per worker), then the
# ones judged by wall-clock time (marked serial) alone.
TEST_WORKERS ?= auto

.PHONY: demo test test-portable lint setup clean blender

demo: setup
	$(VENV)/bin/revi demo --out runs/demo $(if $(QUICK),--quick) $(if $(PAPER),--paper)

test: setup
	$(VENV)/bin/ruff check src tests benchmarks
	$(VENV)/bin/ruff format --check src tests benchmarks
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not serial"
	$(PY) -m pytest -q -m serial

# The numeric tests (renders, VMAF, kbps) under lavapipe's other code generation: Mesa
# generates its shaders for the CPU it runs on, so renders differ in the last bits from
# machine to machine; GALLIUM_NOSSE=1 varies them on this one (64% of a 160x90 frame's
# pixels, up to 13 levels). Tolerances must hold under both. Not in `test`: it is slow.
PORTABLE_TESTS := tests/render tests/measure tests/profile tests/codec tests/compaction \
	tests/estimate tests/experiments tests/stream/test_corpus.py tests/stream/test_session.py

test-portable: setup
	GALLIUM_NOSSE=1 $(PY) -m pytest -q $(PORTABLE_TESTS)

lint: setup
	$(VENV)/bin/ruff check src tests benchmarks
	$(VENV)/bin/ruff format --check src tests benchmarks

setup: $(SYSTEM_STAMP) $(STAMP) $(VALIDATOR) $(THREE)

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

$(SYSTEM_STAMP): scripts/system-deps.sh | $(PY)
	bash scripts/system-deps.sh
	touch $@

# torch first, pinned: its CPU build lies on disk; an unpinned torch pulls a CUDA build.
$(STAMP): pyproject.toml setup.py src/revi/codec/_bilevel.c | $(PY)
	$(PY) -c "import torch" 2>/dev/null || $(PY) -m pip install -q $(TORCH)
	$(PY) -m pip install -q -e '.[dev]'
	touch $@

$(VALIDATOR): | $(PY)
	@if command -v npm >/dev/null; then \
		npm install --silent --no-audit --no-fund --prefix $(VENV)/node gltf-validator@$(VALIDATOR_VERSION); \
	else echo "npm not found: glTF validator tests will be skipped"; fi

$(THREE): | $(PY)
	@if command -v npm >/dev/null; then \
		npm install --silent --no-audit --no-fund --prefix $(VENV)/node three@$(THREE_VERSION); \
	else echo "npm not found: the browser page will draw no assets"; fi

# Optional: Blender (bpy pins numpy<2) in its own environment, for `--backend blender`.
blender: .venv-blender/bin/python
.venv-blender/bin/python:
	$(PYTHON) -m venv .venv-blender
	.venv-blender/bin/python -m pip install -q "bpy==4.5.*"

clean:
	rm -rf $(VENV) .venv-blender runs .pytest_cache
