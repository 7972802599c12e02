# Two commands do all the set-up on a fresh clone: `make demo` and `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
# torch is pinned first where an extra needs it: the pinned CPU build lies on this machine's
# disk, while a bare `torch` requirement would pull a multi-GB CUDA build. It stays pinned in the
# install of the extras too: BenchMARL wants torchvision, whose newest release would upgrade torch.
TORCH ?= torch==2.13.0
export MUJOCO_GL ?= egl

.PHONY: venv install install-test install-bench install-all demo soccer-demo test test-min test-rllib bench mutation clean docs

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --upgrade pip

venv: $(PY)

install: $(PY)
	$(PIP) install "$(TORCH)"
	$(PIP) install "$(TORCH)" -e ".[baselines]"

install-test: $(PY)
	$(PIP) install "$(TORCH)"
	$(PIP) install "$(TORCH)" -e ".[test]"

install-bench: $(PY)
	$(PIP) install -e ".[bench]"

install-all: $(PY)
	$(PIP) install "$(TORCH)"
	$(PIP) install "$(TORCH)" -e ".[all]"

# The demo: a scripted gait losing a leg (seconds); the pretrained MAPPO policy healthy, with its
# front-left leg dead, and after 300k env steps of training with it (the recovery, seconds); then a
# short real MAPPO training on faulty ant 4x2 (PAPER_R2) whose front-left leg dies halfway (about a
# minute on 2 cores). Each step prints what it wrote.
DEMO_STEPS ?= 60000
demo: install
	$(PY) examples/faulty_ant_demo.py
	$(PY) examples/recovery_demo.py
	$(PY) -m baselines train --algo mappo --preset PAPER_R2 --env-kwargs '{"partition": "4x2"}' \
		--n-envs 4 --total-timesteps $(DEMO_STEPS) --trainer-faults "step=$$(( $(DEMO_STEPS) / 2 )):dead(leg_1)" \
		--eval-faults none --eval-faults "dead(leg_1)" --eval-episodes 10 --run-name "" --runs-dir runs

soccer-demo: $(PY)
	$(PIP) install -e ".[soccer]"
	$(PY) examples/soccer_match.py --purple scripted-dead

# The documentation site (Sphinx, furo, MyST): warnings are errors, then every local link of the
# built pages is checked (docs/linkcheck.py). Opens at docs/_build/html/index.html.
docs: install-test
	$(PIP) install -e ".[docs]"
	$(PY) -m sphinx -W --keep-going -q -b html docs docs/_build/html
	$(PY) docs/linkcheck.py docs/_build/html

test: install-test
	$(PY) -m pytest -n 2 --dist loadgroup -q -m "not rllib" tests

# RLlib pins gymnasium (1.2.2 for ray 2.6x): its example's tests run in an environment of their own.
RLLIB_VENV ?= .venv-rllib
test-rllib:
	test -x $(RLLIB_VENV)/bin/python || $(PYTHON) -m venv $(RLLIB_VENV)
	$(RLLIB_VENV)/bin/python -m pip install "$(TORCH)"
	$(RLLIB_VENV)/bin/python -m pip install "$(TORCH)" "ray[rllib]" pytest -e .
	$(RLLIB_VENV)/bin/python -m pytest -q -p no:cacheprovider -m rllib tests/test_rllib.py

# The envs on the lowest versions setup.cfg declares (the baselines and the test extras need
# newer ones: gymnasium-robotics wants gymnasium >= 1.2), in a virtual environment of their own.
MIN_VENV ?= .venv-min
MIN_PINS ?= numpy==1.24.4 mujoco==3.1.6 "gymnasium[mujoco]==1.0.0" pettingzoo==1.27.0
MIN_TESTS ?= tests/test_ant_env.py tests/test_client_options.py tests/test_fault_spec.py tests/test_gym_ant.py tests/test_make_bounds.py \
	tests/test_pettingzoo_api.py tests/test_soccer_api.py tests/test_soccer_rules.py tests/test_batched.py \
	tests/test_batched_soccer.py tests/test_physical_faults.py
test-min:
	test -x $(MIN_VENV)/bin/python || $(PYTHON) -m venv $(MIN_VENV)
	$(MIN_VENV)/bin/python -m pip install $(MIN_PINS) pytest pytest-xdist -e .
	$(MIN_VENV)/bin/python -m pytest -n 2 -q -p no:cacheprovider $(MIN_TESTS)

# Mutation testing (not in CI): every declared one-line bug of benchmarks/mutations/ against the
# tests that cover it, two workers; writes benchmarks/results/mutation.json, rendered into the docs.
mutation: install-test
	$(PY) benchmarks/mutation.py --jobs 2; status=$$?; $(PY) benchmarks/render_results.py && exit $$status

bench: install-bench
	$(PY) benchmarks/env_throughput.py
	$(PY) benchmarks/soccer_throughput.py
	$(PY) benchmarks/render_results.py

clean:
	rm -rf $(VENV) $(MIN_VENV) build dist *.egg-info
