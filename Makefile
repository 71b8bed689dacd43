# Two entry points: `make episode` (the main job) and `make test` (the whole suite).
# Both create the virtual environment on first use.
PYTHON ?= python3.11
VENV := .venv
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: episode test venv clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	@# open3d links against libusb-1.0 at import time
	@if ! ldconfig -p | grep -q libusb-1.0.so.0; then \
		echo "installing libusb-1.0-0 (needed by open3d)"; \
		(apt-get install -y libusb-1.0-0 || (apt-get update && apt-get install -y libusb-1.0-0)); \
	fi
	@# EGL through Mesa renders MuJoCo headless on the CPU
	@if ! ldconfig -p | grep -q libEGL.so.1; then \
		(apt-get install -y libegl1 libgl1 || (apt-get update && apt-get install -y libegl1 libgl1)); \
	fi
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	@# torch first and pinned: a range resolved by pip alone would pull the CUDA build
	$(VENV)/bin/pip install -q torch==2.13.0
	$(VENV)/bin/pip install -q -e '.[test]'
	touch $(STAMP)

episode: $(STAMP)
	$(VENV)/bin/cell episode --preset default --out recordings/default

# one worker per core; tests that share a fixture run on the same worker (tests/conftest.py)
test: $(STAMP)
	$(VENV)/bin/python -m pytest -q -n auto --dist loadgroup --durations=40

clean:
	rm -rf $(VENV)
