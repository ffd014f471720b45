# chargehand: two commands for a fresh machine with Python 3.11+ (see README).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
RUN_STAMP := $(VENV)/.installed-run
TEST_STAMP := $(VENV)/.installed-test
# the EV charging mission in the simulated cell, headless
DEMO_MISSION ?= missions/ev_charging.yaml
# the suite runs on every core (pytest-xdist); PYTEST_ARGS adds options, e.g. PYTEST_ARGS="-k signals"
PYTEST_ARGS ?=

.PHONY: demo test bench install clean

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

# what running missions needs
$(RUN_STAMP): pyproject.toml | $(VENV)/bin/python
	$(PY) -m pip install --quiet -e .
	touch $(RUN_STAMP)

# and what the tests need
$(TEST_STAMP): pyproject.toml | $(VENV)/bin/python
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(TEST_STAMP) $(RUN_STAMP)

install: $(TEST_STAMP)

demo: $(RUN_STAMP)
	$(VENV)/bin/chargehand run $(DEMO_MISSION) --seed 1

test: $(TEST_STAMP)
	$(PY) -m pytest -q -n auto --dist loadgroup tests $(PYTEST_ARGS)

bench: $(TEST_STAMP)
	$(PY) tests/benchmarks/run_all.py

clean:
	rm -rf $(VENV) build *.egg-info runs
