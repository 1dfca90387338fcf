# velkin: `make demo`, `make test`. Everything runs from the project's own .venv.
# make setup (and make demo) install what velkin runs on, requirements.txt; make test and make bench add the pins
# of the tests and the benchmarks, requirements-test.txt (pytest, hypothesis, the Pinocchio oracle, colcon, ...).

VENV := .venv
PYTHON := $(VENV)/bin/python
PACKAGES := velkin_core velkin_msgs_adapters velkin_nodes
# Re-run the install when the pins or any package's metadata change.
SETUP_STAMP := $(VENV)/.velkin-setup-stamp
# Install the tests' and the benchmarks' pins when they (or the runtime pins) change.
TEST_STAMP := $(VENV)/.velkin-test-stamp
# Compile and cache the core's kernels again whenever its sources change.
KERNELS_STAMP := $(VENV)/.velkin-kernels-stamp
# Byte-compile the packages' sources again whenever they change.
BYTECODE_STAMP := $(VENV)/.velkin-bytecode-stamp
SOURCES := $(foreach p,$(PACKAGES),$(wildcard src/$(p)/$(p)/*.py src/$(p)/$(p)/*/*.py))
SETUP_INPUTS := requirements.txt \
	$(foreach p,$(PACKAGES),src/$(p)/setup.py src/$(p)/setup.cfg src/$(p)/package.xml)

# ROS 2 from pip wheels: the venv is the ament prefix. Keep DDS traffic on this host.
export AMENT_PREFIX_PATH := $(CURDIR)/$(VENV)
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 42

.PHONY: setup test-setup test demo bench clean

setup: $(BYTECODE_STAMP) $(KERNELS_STAMP)

# pip byte-compiles what it installs: where PYTHONDONTWRITEBYTECODE is set (as on these machines) Python would
# otherwise compile every module it imports again in every process, numba's and rclpy's included.
# Editable installs as PEP 660 wheels put the console scripts in .venv/bin. Without
# --use-pep517 pip would run `setup.py develop`, which obeys setup.cfg's ROS-layout
# script_dir and hides them in .venv/lib/<pkg>/.

$(SETUP_STAMP): $(SETUP_INPUTS)
	test -x $(PYTHON) || python3 -m venv $(VENV)
	$(PYTHON) -m pip install -r requirements.txt
	$(PYTHON) -m pip install --use-pep517 --no-build-isolation $(foreach p,$(PACKAGES),-e src/$(p))
	touch $@

# One warm-up process per core: a cold cache compiles in about 1/cores of the time (velkin_core/warmup.py).
$(KERNELS_STAMP): $(SETUP_STAMP) $(wildcard src/velkin_core/velkin_core/*.py)
	$(PYTHON) -m velkin_core.warmup --jobs $(shell nproc 2>/dev/null || echo 1)
	touch $@

# Python reads the byte code it finds but, where PYTHONDONTWRITEBYTECODE is set, never writes any: pip compiled what
# it installed, and the editable sources are compiled here, else every velkin process compiles its own modules again
# (about 80 ms of a `velkin analyze`; a stale .pyc is never used, Python checks each against its source).
$(BYTECODE_STAMP): $(SETUP_STAMP) $(SOURCES)
	$(PYTHON) -m compileall -q $(foreach p,$(PACKAGES),src/$(p)/$(p))
	touch $@

# Both files in one pip call, so that pip checks the test pins against the runtime ones (installed: no-ops).
$(TEST_STAMP): requirements-test.txt $(SETUP_STAMP)
	$(PYTHON) -m pip install -r requirements.txt -r requirements-test.txt
	touch $@

test-setup: setup $(TEST_STAMP)

test: test-setup
	$(PYTHON) -m pytest

# The main job: every node on a simulated UR5e, recorded to bags/demo/, then the analysis of that bag.
demo: setup
	$(VENV)/bin/velkin demo
	$(VENV)/bin/velkin analyze bags/demo --robot ur5e --joint-topic /joint_states --wrench-topic /wrench_to_torque/wrench --out bags/demo_report

bench: test-setup
	set -e; for b in $(sort $(wildcard benchmarks/bench_*.py)); do \
		echo "== $$b"; $(PYTHON) $$b; \
	done

clean:
	rm -rf $(VENV) ros2_ws/build ros2_ws/install ros2_ws/log .hypothesis .pytest_cache
	find . -path ./.git -prune -o \( -name __pycache__ -o -name '*.egg-info' \) -prune -exec rm -rf {} +
