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
# The PyTorch anchor of the networks' benchmark, in a venv of its own (PyPI's torch wheel).
TORCH_DEPS := torch==2.5.1 numpy==1.26.4
RUFF := ruff==0.17.5

.PHONY: demo lint test test-rust test-python test-blender bpy-libs sweethome3d-furniture native cli wheel extension extension-zip bench clean

# Blender: the extension zip and the bpy venvs its tests run in (PyPI bpy, CPython 3.11).
BPY_VERSIONS := 42 45 50
BPY_42  := 4.2.23
BPY_45  := 4.5.15
BPY_50  := 5.0.1
BPY_PY  := .venv-bpy45/bin/python
BPY_LIBS := libx11-6 libxrender1 libxfixes3 libxi6 libxkbcommon0 libsm6 libice6 libxext6 libxcb1 libgl1
BLENDER_EXT := .venv-bpy45/lib/python3.11/site-packages/bpy/4.5/scripts/addons_core/bl_pkg/cli/blender_ext.py
EXT_VERSION := $(shell sed -n 's/^version = "\(.*\)"/\1/p' addon/blender_manifest.toml)
EXT_WHEEL := $(shell sed -n 's|.*"./wheels/\(.*\.whl\)".*|\1|p' addon/blender_manifest.toml)
EXT_ZIP := dist/metahandles-$(EXT_VERSION)-linux-x64.zip

demo: cli $(VENV)/.installed
	mkdir -p $(OUT)
	$(CLI) weights $(SAMPLE) -o $(OUT)/spot_weights.npz
	$(PY) tests/tools/summarize_weights.py $(OUT)/spot_weights.npz
	@test -f addon/models/chair.safetensors || { echo "make demo: addon/models/chair.safetensors is missing (the trained chair model)"; exit 1; }
	$(MAKE) bpy-libs extension
	$(BPY_PY) addon/examples/demo.py --zip $(EXT_ZIP) --out $(OUT)/demo

# The style gate (CI runs it before the tests): rustfmt, clippy with warnings as errors over
# every crate and target (the pyo3 crate included, and the fuzz targets, a workspace of their
# own), ruff with its settings in pyproject.toml.
lint: $(VENV)/.ruff
	cargo fmt --all --check
	cargo fmt --manifest-path rust/fuzz/Cargo.toml --check
	cargo clippy --workspace --all-targets --release -- -D warnings
	cargo clippy --manifest-path rust/fuzz/Cargo.toml --target-dir target/fuzz -- -D warnings
	$(VENV)/bin/ruff check addon tests rust/python/python

$(VENV)/.ruff: Makefile
	test -x $(VENV)/bin/pip || python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q $(RUFF)
	touch $@

test: test-rust test-python test-blender

test-rust: sweethome3d-furniture
	cargo test --release --workspace --exclude metahandles-py

# The Sweet Home 3D furniture catalogs the dataset tests import, installed only when missing.
sweethome3d-furniture:
	@dpkg -s sweethome3d-furniture >/dev/null 2>&1 || { sudo=$$([ "$$(id -u)" = 0 ] || echo sudo); \
		$$sudo apt-get update -q && DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y -q sweethome3d-furniture; }

test-python: native cli
	$(PY) -m pytest -q tests --ignore=tests/blender

# The Blender tests, once per bpy version: they install $(EXT_ZIP) into a temporary repository.
test-blender: bpy-libs extension $(BPY_VERSIONS:%=.venv-bpy%/.installed)
	for v in $(BPY_VERSIONS); do .venv-bpy$$v/bin/python -m pytest -q tests/blender || exit 1; done

.venv-bpy%/.installed: Makefile
	python3 -m venv .venv-bpy$*
	.venv-bpy$*/bin/pip install -q --upgrade pip
	.venv-bpy$*/bin/pip install -q bpy==$(BPY_$*) numpy==1.26.4 pytest==9.2.0
	touch $@

# System libraries PyPI bpy needs (X11, GL), installed only when missing.
bpy-libs:
	@missing=$$(for p in $(BPY_LIBS); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then sudo=$$([ "$$(id -u)" = 0 ] || echo sudo); \
		$$sudo apt-get update -q && DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y -q $$missing; fi

$(VENV)/.installed: Makefile
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q $(PY_DEPS)
	touch $@

# The native module, installed into the venv: the abi3 wheel Blender loads, so the tests build
# the Rust extension once.
native: wheel
	$(VENV)/bin/pip install -q --force-reinstall --no-deps dist/$(EXT_WHEEL)

cli:
	cargo build --release -p metahandles

# The abi3 wheel Blender loads: manylinux_2_28 (Blender's glibc baseline) through zig.
wheel: $(VENV)/.installed
	PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin build --release --zig \
		--compatibility manylinux_2_28 --out dist -q

# The installable extension, built by bpy's own extension tool with the wheel bundled.
extension: wheel .venv-bpy45/.installed
	$(MAKE) extension-zip

# The zip alone, around the wheel already in dist/ (after add-on edits that leave Rust alone).
extension-zip:
	rm -rf addon/wheels && mkdir -p addon/wheels dist
	cp dist/$(EXT_WHEEL) addon/wheels/
	$(BPY_PY) $(BLENDER_EXT) build --source-dir addon --output-filepath $(EXT_ZIP)
	$(BPY_PY) $(BLENDER_EXT) validate $(EXT_ZIP)

bench: cli $(VENV)/.installed .venv-torch/.installed
	$(VENV)/bin/pip install -q $(BENCH_DEPS)
	$(CLI) bench
	$(CLI) bench-pull --vertices 100000 --sliders 11
	$(MAKE) sweethome3d-furniture
	for k in chair table; do test -d data/sym-sh3d-$$k || $(CLI) dataset sweethome3d --category $$k --mirror-pairs -o data/sym-sh3d-$$k || exit 1; done
	$(PY) tests/bench/bench_nets_vs_torch.py --cli $(CLI) --torch-python .venv-torch/bin/python --train-data data/sym-sh3d-chair --paper
	$(PY) tests/bench/bench_tet_vs_libigl.py target/bench-data
	for k in chair table; do \
		$(CLI) bench-fit --model $$k --data data/sym-sh3d-$$k --timing-mesh tests/data/meshes/clean/fandisk.obj --vertices 20000 || exit 1; done
	$(MAKE) extension $(BPY_VERSIONS:%=.venv-bpy%/.installed)
	for v in $(BPY_VERSIONS); do .venv-bpy$$v/bin/python tests/bench/bench_blender.py --zip $(EXT_ZIP) || exit 1; done

.venv-torch/.installed: Makefile
	python3 -m venv .venv-torch
	.venv-torch/bin/pip install -q $(TORCH_DEPS)
	touch $@

clean:
	rm -rf target $(VENV) .venv-torch dist $(OUT) $(BPY_VERSIONS:%=.venv-bpy%) addon/wheels
