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
# twice the cores: many tests wait on subprocesses, sockets or the wall clock, so 2 per core keep the CPUs busy
PYTEST_WORKERS ?= $(shell echo $$(( 2 * $$(nproc 2>/dev/null || echo 1) )))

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

# two passes: everything else on every core, then the wall-clock tests (the UR emulator keeps
# 125/500 Hz deadlines) one at a time, on a machine the first pass no longer loads; pytest's
# exit code 5 (nothing selected, e.g. with PYTEST_ARGS="-k ...") counts as a pass; a wall-clock
# test that fails is run once more (a shared CI machine's scheduling, not the code, is then the
# usual cause; a real failure fails twice)
test: $(TEST_STAMP)
	@$(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadgroup --durations=20 -m "not realtime" tests $(PYTEST_ARGS); a=$$?; \
	$(PY) -m pytest -q -m realtime tests $(PYTEST_ARGS); b=$$?; \
	if [ $$b -eq 1 ]; then echo "make test: wall-clock tests failed; running the failed ones once more"; \
	  $(PY) -m pytest -q -m realtime --lf tests $(PYTEST_ARGS); b=$$?; fi; \
	[ $$a -eq 5 ] && a=0; [ $$b -eq 5 ] && b=0; \
	if [ $$a -ne 0 ] || [ $$b -ne 0 ]; then echo "make test: failed (parallel pass exit $$a, wall-clock pass exit $$b)"; exit 1; fi

bench: $(TEST_STAMP)
	$(PY) tests/benchmarks/run_all.py

clean:
	rm -rf $(VENV) build *.egg-info runs
