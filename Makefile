# Entry points. On a fresh machine: `make demo` runs the main job on the bundled sample mesh,
# `make test` runs every test (installing what it needs). See README.md.

VENV    := .venv
PY      := $(VENV)/bin/python
CLI     := target/release/metahandles
SAMPLE  := tests/data/meshes/clean/spot.obj
OUT     := out

# Pinned test and build tools (bpy 4.5 pins numpy < 2).
PY_DEPS := maturin==1.16.0 ziglang==0.17.1 numpy==1.26.4 libigl==2.6.3 pytest==9.2.0
BENCH_DEPS := tetgen==0.8.4

.PHONY: demo test test-rust test-python native cli wheel extension bench clean

demo: cli $(VENV)/.installed
	mkdir -p $(OUT)
	$(CLI) weights $(SAMPLE) -o $(OUT)/spot_weights.npz
	$(PY) tests/tools/summarize_weights.py $(OUT)/spot_weights.npz

test: test-rust test-python

test-rust:
	cargo test --release --workspace --exclude metahandles-py

test-python: native cli
	$(PY) -m pytest -q tests

$(VENV)/.installed: Makefile
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q $(PY_DEPS)
	touch $@

# The native module, installed into the venv.
native: $(VENV)/.installed
	PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin develop --release -q

cli:
	cargo build --release -p metahandles

# The abi3 wheel Blender loads: manylinux_2_28 (Blender's glibc baseline) through zig.
wheel: $(VENV)/.installed
	PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin build --release --zig \
		--compatibility manylinux_2_28 --out dist -q

extension: wheel

bench: cli $(VENV)/.installed
	$(VENV)/bin/pip install -q $(BENCH_DEPS)
	$(CLI) bench
	$(PY) tests/bench/bench_tet_vs_libigl.py target/bench-data

clean:
	rm -rf target $(VENV) dist $(OUT)
