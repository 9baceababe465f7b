# `make test` and `make run` set everything up on a fresh machine (Debian, Python >= 3.11).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= osmesa
export PYOPENGL_PLATFORM ?= osmesa
export JAX_COMPILATION_CACHE_DIR ?= $(CURDIR)/.jax_cache
export JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS ?= 1

.PHONY: install test run demo bench pictures clean

install: $(STAMP)

# Rebuilt only when the project's dependencies change, so repeated `make install` is a no-op.
$(STAMP): pyproject.toml
	@if ! ldconfig -p 2>/dev/null | grep -q libOSMesa; then \
	  echo "installing libosmesa6 (CPU rendering)"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libosmesa6 >/dev/null; \
	fi
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test]"
	@touch $(STAMP)

test: install
	$(BIN)/python -m pytest -q -n 2 --dist loadfile --durations=15

run: install
	$(BIN)/python experiments/run.py env=pointmaze algo=hiro seeds=2 steps=48000 eval_every=4000 \
	  out=runs/demo-$$(date +%Y%m%d-%H%M%S)

demo: install
	$(BIN)/python experiments/demo.py

bench: install
	$(BIN)/python benchmarks/env_throughput.py
	$(BIN)/python benchmarks/train_throughput.py

pictures: install
	$(BIN)/python experiments/pictures.py

clean:
	rm -rf $(VENV) .jax_cache
