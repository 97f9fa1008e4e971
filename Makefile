# Two commands do everything on a fresh machine: `make paper` and `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.gimbal-setup-stamp
PTH := $(VENV)/lib/python3.11/site-packages/gimbal_ament_prefix.pth
OUT ?= out/paper
PIP_VERSION := 26.3

.PHONY: setup paper test test-full lint bench colcon clean lock

setup: $(STAMP)

$(STAMP): requirements.lock pyproject.toml src/*/setup.py src/*/package.xml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@# A pinned pip: the one bundled with the venv (23.x) installs setup.py-only packages in legacy
	@# develop mode, which puts the node executables in lib/<pkg> instead of bin/.
	$(BIN)/python -m pip install --quiet --disable-pip-version-check pip==$(PIP_VERSION)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation \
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
	@touch $(STAMP)

# Every run through the ROS 2 node graph, its nodes composed in one process per run (70 s here;
# each node its own process: drop --composed, 218 s; the recordings are the same, a test checks).
paper: setup
	$(BIN)/gimbal-ws paper --out $(OUT) --force --composed

test: setup
	$(BIN)/python -m pytest

test-full: setup
	$(BIN)/python -m pytest -m ""

lint: setup
	$(BIN)/ruff check gimbal_ws src tests bench
	$(BIN)/ruff format --check gimbal_ws src tests bench

bench: setup
	$(BIN)/python bench/run_bench.py --out bench/results.json
	$(BIN)/python bench/study_bench.py --out bench/study_results.json

colcon: setup
	cd src && ../$(BIN)/colcon build --base-paths . --build-base ../build --install-base ../install

clean:
	rm -rf build install log out

# Re-resolve requirements.in (top-level pins) into the full pinned set, requirements.lock.
lock: setup
	$(BIN)/python -m pip install --dry-run --ignore-installed --quiet --report .lock-report.json -r requirements.in
	$(BIN)/python -c "import json; r = json.load(open('.lock-report.json')); \
	pins = sorted({(i['metadata']['name'].lower(), i['metadata']['version']) for i in r['install']}); \
	open('requirements.lock', 'w').write('# Every dependency pinned (generated from requirements.in by make lock).\n' \
	+ ''.join(f'{n}=={v}\n' for n, v in pins))"
	rm -f .lock-report.json
