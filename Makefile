# Every target does its own set-up: a fresh clone needs only python3 (3.11+).
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test bench startup run-bench lint clean bytecode

$(STAMP): pyproject.toml
	@echo "make: installing mascot and its dependencies into $(VENV) (Spot, numpy, matplotlib, Zenoh, ...; about a minute on a fresh machine)"
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

# An editable install leaves src/ uncompiled, and where PYTHONDONTWRITEBYTECODE is set (as on
# the development machine) every process would compile mascot's modules again: about 0.2 s
# of each `mascot` process (docs/performance.md, "Start-up").
# compileall rewrites only what changed.
bytecode: $(STAMP)
	$(PY) -m compileall -q src

demo: bytecode
	$(VENV)/bin/mascot demo

LINTED := src tests benchmarks tools examples
# The suite on every core (pytest-xdist); the process tests keep to their groups
# (tests/conftest.py). One worker a core: the field runtime's paced runs keep real-time
# schedules, and beside more workers than cores they late-start their periods (a third
# worker at nice 10 cost the namespace run a 30.2 ms gap against its 30 ms bound in a
# fresh clone; docs/performance.md, "The test suite's wall time").
# `make test PYTEST_PARALLEL=` runs it in one process.
PYTEST_PARALLEL ?= -n auto --dist loadgroup

test: bytecode
	$(VENV)/bin/ruff check $(LINTED)
	$(VENV)/bin/ruff format --check $(LINTED)
	$(VENV)/bin/mypy
	$(PY) -m pytest -q $(PYTEST_PARALLEL)

bench: bytecode
	$(PY) benchmarks/run_all.py

startup: bytecode
	$(PY) benchmarks/startup_bench.py

run-bench: bytecode
	$(PY) benchmarks/run_bench.py

lint: $(STAMP)
	$(VENV)/bin/ruff check $(LINTED)
	$(VENV)/bin/ruff format --check $(LINTED)
	$(VENV)/bin/mypy

clean:
	rm -rf out run dist s.toml .pytest_cache .hypothesis
