# The commands a newcomer needs. `make demo` runs the main job end to end; `make test` the tests.
.PHONY: setup demo test lint bench clean

setup:
	bash scripts/bootstrap.sh

demo: setup
	bash scripts/demo.sh

test: setup
	.venv/bin/python -m pytest -q; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: no tests ran" >&2; exit 1; fi; exit $$rc

lint: setup
	.venv/bin/ruff check qc solver reports tests benchmarks db
	.venv/bin/mypy

clean:
	-.venv/bin/atqc db stop
	rm -rf .atqc
