# twolink_reach_ros: `make demo`, `make test`, `make bench` (each sets up .venv/ first).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
RUN := tools/loopback-only
# DDS stays on loopback and in a domain of its own for everything started here.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 57
# Python's own cache of compiled modules, even where the environment turns it off
# (PYTHONDONTWRITEBYTECODE, set on some CI images): without it every test worker and
# every tool the tests start compiles the package and the tests again, about a fifth
# of make test-core. The __pycache__/ directories are ignored by git.
unexport PYTHONDONTWRITEBYTECODE

# The planner's compiled kernels (twolink_reach_ros/core/kernel.py): Cython compiles
# these modules with the C types of their .pxd files; each is built again when its
# source changes (an outdated kernel is not used: the module then runs as Python).
KERNEL_SOURCES := $(wildcard twolink_reach_ros/core/*.pxd) \
	$(patsubst %.pxd,%.py,$(wildcard twolink_reach_ros/core/*.pxd)) twolink_reach_ros/core/kernel.py
KERNEL := $(VENV)/.kernel

.PHONY: venv demo test test-load test-slow test-full test-core lint bench bench-network study figures clean

venv: $(KERNEL)

# (--no-compile: Python compiles the modules it imports on first use, and keeps them;
# byte-compiling every installed module up front took a quarter of the set-up)
$(STAMP): requirements.txt setup.py setup.cfg package.xml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade 'pip>=23'
	$(PY) -m pip install --quiet --no-compile -r requirements.txt
	TWOLINK_PURE_PYTHON=1 $(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

# (the editable install above leaves the kernels to this rule: they are compiled once)
$(KERNEL): $(STAMP) $(KERNEL_SOURCES)
	$(PY) setup.py --quiet build_ext --inplace --parallel 2
	touch $(KERNEL)

demo: $(KERNEL)
	$(RUN) $(VENV)/bin/demo

# two workers, a test file each at a time (each in a DDS domain of its own), the
# files that start processes first (conftest.py)
test: $(KERNEL)
	$(RUN) $(PY) -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder test

# the checks at full length (issue 19's delivery: 20 one-shot sends from fresh processes,
# a plain client 10 goals x 5 with fresh nodes, a burst of 2000 goals; the stream's two
# turns, 20 SIGKILLed runs, every node's every bad start-up): minutes, so make test runs
# them short; .ci/run runs them after it
test-load: $(KERNEL)
	$(RUN) $(PY) -m pytest -q -n 2 --dist loadfile -m load test

# the long checks: hundreds of LP solves, the full model's thousand random problems and its
# transcriptions (over 20 min)
test-slow: $(KERNEL)
	$(PY) -m pytest -q -n 2 -m slow test

# the full model's thousand random problems, each checked by an independent integrator and
# its refusals counted (issue 27): minutes, so not in make test; .ci/run runs it last
test-full: $(KERNEL)
	$(PY) -m pytest -q -m slow test/test_full_random.py -k thousand

# everything that needs no DDS: the core, the pure decisions, files, the CLI, the linters
test-core: $(KERNEL)
	$(PY) -m pytest -q -n 2 -m "not ros and not slow and not network" test

lint: $(KERNEL)
	$(PY) -m pytest -q test/test_flake8.py test/test_mypy.py test/test_annotations.py

bench: $(KERNEL)
	$(PY) bench/bench_core.py
	$(PY) bench/bench_velocity_limited.py
	$(PY) bench/bench_moving_start.py
	$(PY) bench/bench_full_model.py
	$(PY) bench/bench_cli.py
	$(RUN) $(PY) bench/bench_system.py
	$(RUN) $(PY) bench/bench_idle.py
	$(RUN) $(PY) bench/bench_recording.py
	$(RUN) $(PY) bench/bench_preemption.py
	$(RUN) $(PY) bench/bench_tracking.py

# Across hosts and through loss: network namespaces, veth, nftables (root only).
bench-network: $(KERNEL)
	@if [ "$$(id -u)" != 0 ]; then \
		echo "bench-network: skipped: needs root (network namespaces, veth pairs, nftables)"; \
		exit 0; fi; \
	mkdir -p runs && \
	$(RUN) $(PY) -m pytest -q -m network test/test_network.py && \
	$(RUN) $(PY) bench/bench_network.py --json runs/bench-network.json

study: $(KERNEL)
	mkdir -p runs
	$(RUN) $(PY) bench/study.py --output-dir runs

figures: $(KERNEL)
	mkdir -p runs
	$(VENV)/bin/twolink_reach domain --params config/paper_case_a.yaml --out runs/paper_case_a.png
	$(VENV)/bin/twolink_reach domain --params config/paper_case_b.yaml --out runs/paper_case_b.png

clean:
	rm -rf runs build install log .pytest_cache
