# The README's two commands: `make run` and `make test` (each bootstraps the package first).

PYTHON ?= python

.PHONY: bootstrap run test reproduce report wheel

bootstrap:
	$(PYTHON) -m pip install -e ".[test]"

run: bootstrap
	$(PYTHON) -m scalf_casadi.cli run com-offset --out results/com-offset

test: bootstrap
	$(PYTHON) -m pytest

# The paper's Sec. V, every experiment on a local Dask cluster -> results/reproduce/report.md.
reproduce: bootstrap
	scalf reproduce --out results/reproduce

# Regenerate the committed report docs/results/ (report.md + PNGs + summary.json).
report: bootstrap
	scripts/regenerate_report.sh

# The wheel: dist/scalf_casadi-<version>-py3-none-any.whl (`pip install dist/*.whl` anywhere).
# setuptools stages into build/lib and would ship files deleted since: start from a clean stage.
wheel:
	rm -rf build/lib build/bdist.* build/scalf_casadi.egg-info
	$(PYTHON) -m pip wheel . --no-deps -w dist
