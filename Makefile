# One entry point for the checks CI runs (`.ci/run` calls `make check`).
# Each target works on its own too: `make lint`, `make types`, `make test`.
PYTHON ?= python

.PHONY: check lint format-check types test test-slow format

check: lint format-check types test

lint:
	$(PYTHON) -m ruff check .

format-check:
	$(PYTHON) -m ruff format --check .

types:
	$(PYTHON) -m mypy

test:
	$(PYTHON) -m pytest -q

test-slow:
	$(PYTHON) -m pytest -q -m slow

format:
	$(PYTHON) -m ruff format .
