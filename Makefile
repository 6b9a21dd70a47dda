# The README's two commands: `make run` and `make test` (each bootstraps the package first).

PYTHON ?= python

.PHONY: bootstrap run test

bootstrap:
	$(PYTHON) -m pip install -e ".[test]"

run: bootstrap
	scalf run trot-forward --out results/trot-forward

test: bootstrap
	$(PYTHON) -m pytest
