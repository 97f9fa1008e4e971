# Two commands do everything on a fresh machine: `make paper` and `make test`.
# Requirements come in three pinned layers (requirements/*.lock, `make lock`): `make paper` installs
# run.lock only, `make test` adds test.lock (with colcon), `make setup` (lint, bench) adds dev.lock.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
RUN_STAMP := $(VENV)/.gimbal-run-stamp
TEST_STAMP := $(VENV)/.gimbal-test-stamp
STAMP := $(VENV)/.gimbal-setup-stamp
PTH := $(VENV)/lib/python3.11/site-packages/gimbal_ament_prefix.pth
# Read before ros_wheels_bootstrapper.pth (names sort): gimbal_ws/live/ros_libraries.py says why.
ROS_LIBS_PTH := $(VENV)/lib/python3.11/site-packages/gimbal_ws_ros_libraries.pth
OUT ?= out/paper
PIP_VERSION := 26.3
PIP := $(BIN)/python -m pip install --quiet --disable-pip-version-check

.PHONY: setup setup-run setup-test aot paper test test-full lint bench soak colcon colcon-test clean lock

setup: $(STAMP) $(ROS_LIBS_PTH) aot
setup-run: $(RUN_STAMP) $(ROS_LIBS_PTH) aot
setup-test: $(TEST_STAMP) $(ROS_LIBS_PTH) aot

# The engine's loop and the nodes' kernels compiled ahead of time (gimbal_ws/engine/aot.py,
# gimbal_common/compiled.py: they load without numba), unless this build of the kernels is already
# there (~/.cache/gimbal_ws/aot/<key>); where it cannot be built the engine uses numba's JIT and the
# nodes run their kernels interpreted, each saying so.
aot: $(RUN_STAMP) $(ROS_LIBS_PTH)
	@$(BIN)/python -m gimbal_ws.engine.aot

$(ROS_LIBS_PTH): $(RUN_STAMP) Makefile
	@printf '%s\n' 'import os; os.environ.get("_ROS_WHEELS_BOOTSTRAP_COMPLETE") or exec("try:\n import gimbal_ws.live.ros_libraries as m\n m.defer_at_startup()\nexcept Exception:\n pass")' > $@

$(RUN_STAMP): requirements/run.lock pyproject.toml src/*/setup.py src/*/setup.cfg src/*/package.xml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@# A pinned pip: the one bundled with the venv (23.x) installs setup.py-only packages in legacy
	@# develop mode, which puts the node executables in lib/<pkg> instead of bin/.
	$(PIP) pip==$(PIP_VERSION)
	$(PIP) -r requirements/run.lock
	$(PIP) --no-deps --no-build-isolation \
		-e src/gimbal_common -e src/gimbal_plant -e src/gimbal_sensors -e src/gimbal_control -e .
	@# Editable installs skip data_files: register each package in the venv's ament index by hand,
	@# linking its package.xml and config/ so `get_package_share_directory` finds the live files.
	@for p in gimbal_common gimbal_plant gimbal_sensors gimbal_control; do \
		mkdir -p $(VENV)/share/ament_index/resource_index/packages $(VENV)/share/$$p; \
		touch $(VENV)/share/ament_index/resource_index/packages/$$p; \
		ln -sfn $(CURDIR)/src/$$p/package.xml $(VENV)/share/$$p/package.xml; \
		if [ -d src/$$p/config ]; then ln -sfn $(CURDIR)/src/$$p/config $(VENV)/share/$$p/config; fi; \
	done
	@# The venv is the ament prefix: every Python started from it finds the ament index.
	@echo "import os, sys; os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)" > $(PTH)
	@grep -q AMENT_PREFIX_PATH $(BIN)/activate || \
		echo 'export AMENT_PREFIX_PATH="$$VIRTUAL_ENV"' >> $(BIN)/activate
	@touch $(RUN_STAMP)

$(TEST_STAMP): $(RUN_STAMP) requirements/test.lock
	$(PIP) -r requirements/test.lock
	@touch $(TEST_STAMP)

$(STAMP): $(TEST_STAMP) requirements/dev.lock
	$(PIP) -r requirements/dev.lock
	@touch $(STAMP)

# Every run through the ROS 2 node graph, its nodes composed in one process per run (31 s here;
# each node its own process: drop --composed, 218 s; the recordings are the same, a test checks).
paper: setup-run
	$(BIN)/gimbal-ws paper --out $(OUT) --force --composed

test: setup-test
	$(BIN)/python -m pytest

test-full: setup-test
	$(BIN)/python -m pytest -m ""

lint: setup
	$(BIN)/ruff check gimbal_ws src tests bench examples
	$(BIN)/ruff format --check gimbal_ws src tests bench examples
	$(BIN)/lint-imports --no-logo

# The benchmark suite (bench/README.md): this tree against BASELINE, pair by pair in one run; the
# baseline is built once in a worktree of its own (~/.cache/gimbal_ws/bench/). BENCH_ARGS=--quick
# for a short report, BENCH_ARGS="--only engine,graph" for a subset.
BASELINE ?= main
BENCH_ARGS ?=
bench: setup
	$(BIN)/python -m bench --baseline $(BASELINE) --out bench/results.json $(BENCH_ARGS)

# The lockstep soak (bench/soak.py): short graph runs of both kinds with a core kept busy, counting
# stalls; SOAK_ARGS="--runs 20" for a short one.
SOAK_ARGS ?=
soak: setup-run
	$(BIN)/python -m bench.soak --out bench/soak.json $(SOAK_ARGS)

# colcon's own log goes under build/ (not src/log); colcon-bash writes install/setup.bash.
colcon: setup
	$(BIN)/colcon --log-base build/log build --base-paths src --build-base build --install-base install

# Each ament package's test/ (package checks and core tests) through colcon, results under build/.
colcon-test: colcon
	$(BIN)/colcon --log-base build/log test --base-paths src --build-base build --install-base install
	$(BIN)/colcon --log-base build/log test-result --test-result-base build --verbose

clean:
	rm -rf build install log src/log out

# Re-resolve requirements/{run,test,dev}.in (top-level pins) into the pinned locks.
lock: setup-run
	$(BIN)/python requirements/lock.py
