# The two commands: `make demo` sets up and runs the main job; `make test` sets up and runs the tests.
# `make test` is the full suite as CI runs it; `make test-fast` skips the tests marked slow;
# `make lint` is ruff and mypy on toolkit/ (CI runs it before the tests).
.PHONY: setup demo test test-fast lint bench clean

setup:
	@bash scripts/setup.sh

demo: setup
	.venv/bin/aptk demo

test: setup
	.venv/bin/python -m pytest tests

test-fast: setup
	.venv/bin/python -m pytest tests -m "not slow"

lint: setup
	.venv/bin/ruff check toolkit tests
	.venv/bin/mypy

bench: setup
	.venv/bin/python -m bench.run_all

clean:
	rm -rf .venv build *.egg-info
