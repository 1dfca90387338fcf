# velkin: `make demo`, `make test`. Everything runs from the project's own .venv.
# make setup (and make demo) install what velkin runs on, requirements.txt; make test and make bench add the pins
# of the tests and the benchmarks, requirements-test.txt (pytest, hypothesis, the Pinocchio oracle, colcon, ...).

VENV := .venv
PYTHON := $(VENV)/bin/python
PIP := $(PYTHON) -m pip
PACKAGES := velkin_core velkin_msgs_adapters velkin_nodes
# The venv with pip as requirements.txt pins it.
PIP_STAMP := $(VENV)/.velkin-pip-stamp
# What the kernel warm-up imports (velkin_core's requirements), installed first.
CORE_STAMP := $(VENV)/.velkin-core-stamp
CORE_PINS := ^(numpy|numba|llvmlite|PyYAML)==
CORE_MODULES := numpy numba llvmlite yaml _yaml
# Every other pin of requirements.txt.
PINS_STAMP := $(VENV)/.velkin-pins-stamp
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

# Two chains at once (-j2): the kernel warm-up (one process per core) compiles as soon as numba is installed, while
# pip installs, byte-compiles and checks the other pins and the packages, and the packages' sources are byte-compiled.
setup:
	+@$(MAKE) --no-print-directory -j2 $(SETUP_STAMP) $(KERNELS_STAMP) $(BYTECODE_STAMP)

# pip as pinned (a recent pip finds the pins' files in half the time), put in the new venv by the system's pip where
# it has one (without it, by ensurepip, then upgraded).
$(PIP_STAMP): requirements.txt
	test -x $(PYTHON) || python3 -m venv --without-pip $(VENV)
	$(PIP) --version >/dev/null 2>&1 || python3 -m pip --python $(PYTHON) install $$(grep -E '^pip==' requirements.txt) || $(PYTHON) -m ensurepip
	$(PIP) install $$(grep -E '^pip==' requirements.txt)
	touch $@

# Both pip calls install exactly the pins they are given, no dependencies (--no-deps): requirements.txt pins every
# package it needs (`pip check` below and tests/test_requirements.py hold it to that), so the two can run at once.
# Everything installed is byte-compiled: where PYTHONDONTWRITEBYTECODE is set (as on these machines) Python would
# otherwise compile every module it imports again in every process, numba's and rclpy's included. compileall does it
# (one process per core; the core pins at once, as the warm-up imports them), except the packages' own test suites
# (numba's, numpy's, dask's, ...: a quarter of the source, never imported by velkin).
SITE_PACKAGES = $(shell $(PYTHON) -c 'import sysconfig; print(sysconfig.get_path("purelib"))')
COMPILE := $(PYTHON) -m compileall -q -j0 -x '/site-packages/.+/tests?/'
$(CORE_STAMP): $(PIP_STAMP)
	$(PIP) install --no-deps --no-compile $$(grep -E '$(CORE_PINS)' requirements.txt)
	$(COMPILE) $(addprefix $(SITE_PACKAGES)/,$(CORE_MODULES))
	touch $@

$(PINS_STAMP): $(PIP_STAMP)
	$(PIP) install --no-deps --no-compile $$(grep -v -E '^(#|$$)|$(CORE_PINS)' requirements.txt)
	touch $@

# Editable installs as PEP 660 wheels put the console scripts in .venv/bin. Without
# --use-pep517 pip would run `setup.py develop`, which obeys setup.cfg's ROS-layout
# script_dir and hides them in .venv/lib/<pkg>/.
$(SETUP_STAMP): $(SETUP_INPUTS) $(CORE_STAMP) $(PINS_STAMP)
	$(COMPILE) $(VENV)
	$(PIP) install --use-pep517 --no-build-isolation $(foreach p,$(PACKAGES),-e src/$(p))
	$(PIP) check
	touch $@

# The warm-up runs on the sources (it needs velkin_core and the core pins only), one process per core: a cold cache
# compiles in about 1/cores of the time (velkin_core/warmup.py).
$(KERNELS_STAMP): $(CORE_STAMP) $(wildcard src/velkin_core/velkin_core/*.py)
	PYTHONPATH=$(CURDIR)/src/velkin_core $(PYTHON) -m velkin_core.warmup --jobs $(shell nproc 2>/dev/null || echo 1)
	touch $@

# Python reads the byte code it finds but, where PYTHONDONTWRITEBYTECODE is set, never writes any: the venv is compiled
# above, and the packages' editable sources here, else every velkin process compiles its own modules again (about
# 80 ms of a `velkin analyze`; a stale .pyc is never used, Python checks each against its source).
$(BYTECODE_STAMP): $(PIP_STAMP) $(SOURCES)
	$(COMPILE) $(foreach p,$(PACKAGES),src/$(p)/$(p))
	touch $@

# Both files in one pip call, so that pip checks the test pins against the runtime ones (installed: no-ops).
$(TEST_STAMP): requirements-test.txt $(SETUP_STAMP)
	$(PYTHON) -m pip install -r requirements.txt -r requirements-test.txt
	touch $@

# After setup, in a make of its own: even under make -j, setup's two chains are the only ones that install the pins.
test-setup: setup
	+@$(MAKE) --no-print-directory $(TEST_STAMP)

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
