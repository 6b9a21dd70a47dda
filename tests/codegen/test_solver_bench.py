"""``scalf bench --solvers``: every solver on the same recorded QPs, errors against qpOASES.

Timings are printed, not asserted (CI machines are shared); the answers are asserted.
"""

from __future__ import annotations

import numpy as np
import pytest

from scalf_casadi.codegen.bench import (
    DAQP_C,
    FAST,
    REFERENCE,
    SOLVERS,
    TABLE_HEADER,
    bench_solvers,
    max_errors,
    table_rows,
    verdict_lines,
)

pytestmark = pytest.mark.slow

#: Largest |U - U_qpoases| per solver, N (forces ~1 kN). Exact solvers agree to ~1e-8 N; OSQP at
#: its default tolerance 1e-3 (kN) is tens of N off, which is what the benchmark shows.
ERROR_TOL_N = {FAST: 1e-6, DAQP_C: 1e-6, "daqp (CasADi)": 1e-6, "proxsuite dense": 1e-5,
               "proxsuite no-precond": 1e-5, "osqp tight": 1e-3, "osqp": 500.0}


def test_every_solver_answers_the_recorded_qps(controller, compared_inputs, recorded):
    results = bench_solvers(controller, compared_inputs, recorded.params)
    assert [r.name for r in results] == list(SOLVERS)
    n, n_u = len(compared_inputs), controller.mpc.problem.n_u
    for r in results:
        assert r.times_us.shape == (n,) and np.all(r.times_us > 0), r.name
        assert r.solutions.shape == (n, n_u), r.name
    by = {r.name: r for r in results}
    for name in (FAST, DAQP_C, "daqp (CasADi)", REFERENCE):
        assert by[name].failed == 0, name
    errs = max_errors(results)
    assert errs[REFERENCE] == 0.0
    for name, tol in ERROR_TOL_N.items():
        assert errs[name] <= tol, f"{name}: {errs[name]:.3g} N"
    # The answers are forces that carry the robot: about its weight on the stance pair.
    fz = by[REFERENCE].solutions[:, 2:6:3].sum(axis=1)
    assert np.all(fz > 1000.0)

    # Issue 11: exact against DAQP (the generated C with CasADi's conic) too.
    assert max_errors(results, DAQP_C)[FAST] <= 1e-6

    rows = table_rows(results)
    assert len(rows) == len(SOLVERS) and all(len(r) == len(TABLE_HEADER) for r in rows)
    ref_row = next(r for r in rows if r[0] == REFERENCE)
    assert ref_row[4] == "1.00" and ref_row[6] == "reference"
    lines = verdict_lines(results, "trot")
    assert "requirement <= 150 us" in lines[0] and "required 5x" in lines[1]
    assert "goal 10x" in lines[1] and f"{FAST} vs {DAQP_C}" in lines[2]


def test_unknown_solver_is_refused(controller, compared_inputs, recorded):
    with pytest.raises(ValueError, match="unknown solvers"):
        bench_solvers(controller, compared_inputs[:2], recorded.params, ["cplex"])
