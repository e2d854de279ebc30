# The two commands of the README:
#   make demo   - set up, then the FJM comparison through the real ROS 2 nodes (bags + report)
#   make test   - set up, then lint, type-check and the full test suite
# Set-up is a .venv/ in the repository with the PyPI ROS 2 Jazzy wheels; no sourcing needed.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
OUT ?= out/demo
# No traffic may leave the machine: Fast DDS discovery stays on localhost.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export AMENT_PREFIX_PATH := $(CURDIR)/$(VENV)$(if $(AMENT_PREFIX_PATH),:$(AMENT_PREFIX_PATH))
export MPLBACKEND := Agg

.PHONY: setup test lint typecheck pytest demo demo-usv bench bench-load clean

setup: $(STAMP)

$(STAMP): setup.py setup.cfg package.xml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip "setuptools>=70.1,<80" wheel
	$(PY) -m pip install --quiet -e '.[pypi-ros,test,mujoco,studies]'
	touch $(STAMP)

lint: $(STAMP)
	$(VENV)/bin/ruff check ums_control test launch
	$(VENV)/bin/ruff format --check ums_control test launch

typecheck: $(STAMP)
	$(VENV)/bin/mypy ums_control

# Wall-clock (realtime-marked) tests run alone after the rest: on 2 cores a parallel
# test's load would otherwise become part of what they measure.
pytest: $(STAMP)
	$(PY) -m pytest -n 2 -q -rs -m "not realtime"
	$(PY) -m pytest -q -rs -m realtime

test: lint typecheck pytest

demo: $(STAMP)
	$(PY) -m ums_control.cli demo fjm --out $(OUT)

demo-usv: $(STAMP)
	$(PY) -m ums_control.cli demo usv --out out/demo-usv

bench: $(STAMP)
	$(PY) -m ums_control.cli benchmark

bench-load: $(STAMP)
	$(PY) -m ums_control.cli benchmark --load --figure resource/figures/soak_1khz.png

clean:
	rm -rf build install log out .mypy_cache .ruff_cache .pytest_cache
