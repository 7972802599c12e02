# Two commands do all the set-up on a fresh clone: `make demo` and `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
# torch is pinned first where an extra needs it: the pinned CPU build lies on this machine's
# disk, while a bare `torch` requirement would pull a multi-GB CUDA build.
TORCH ?= torch==2.13.0
export MUJOCO_GL ?= egl

.PHONY: venv install install-test install-bench install-all demo soccer-demo test bench clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --upgrade pip

venv: $(PY)

install: $(PY)
	$(PIP) install -e ".[plot]"

install-test: $(PY)
	$(PIP) install "$(TORCH)"
	$(PIP) install -e ".[test]"

install-bench: $(PY)
	$(PIP) install -e ".[bench]"

install-all: $(PY)
	$(PIP) install "$(TORCH)"
	$(PIP) install -e ".[all]"

demo: install
	$(PY) examples/faulty_ant_demo.py

soccer-demo: $(PY)
	$(PIP) install -e ".[soccer]"
	$(PY) examples/soccer_match.py --purple scripted-dead

test: install-test
	$(PY) -m pytest -n 2 -q tests

bench: install-bench
	$(PY) benchmarks/env_throughput.py
	$(PY) benchmarks/soccer_throughput.py

clean:
	rm -rf $(VENV) build dist *.egg-info
