# The two commands: `make demo` sets up and runs the main job; `make test` sets up and runs the tests.
.PHONY: setup demo test bench clean

setup:
	@bash scripts/setup.sh

demo: setup
	.venv/bin/aptk demo

test: setup
	.venv/bin/python -m pytest tests

bench: setup
	.venv/bin/python -m bench.run_all

clean:
	rm -rf .venv build *.egg-info
