# The commands a newcomer needs. `make demo` runs the main job end to end; `make test` the tests.
.PHONY: setup demo test lint bench clean

setup:
	bash scripts/bootstrap.sh

demo: setup
	bash scripts/demo.sh

STOP_TEST_CLUSTER = [ ! -d .atqc/test ] || .venv/bin/python -c 'from pathlib import Path; \
	from qc.database import cluster; cluster.stop(cluster.locate(Path(".atqc/test"), fast=True))' || true

test: setup
	.venv/bin/python -m pytest -q; rc=$$?; $(STOP_TEST_CLUSTER); \
	if [ $$rc -eq 5 ]; then echo "make test: no tests ran" >&2; exit 1; fi; exit $$rc

lint: setup
	.venv/bin/ruff check qc solver reports tests benchmarks db
	.venv/bin/mypy

clean:  # the test clusters of the checkout; your archive (`atqc db status`) stays
	-$(STOP_TEST_CLUSTER)
	rm -rf .atqc
