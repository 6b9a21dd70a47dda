"""``mpc_qp`` as SX blocks called from a thin MX wrapper (one C function per block) against
its expanded graph (``mpc_qp.expand()``: one SX graph, the form the MPC had before the blocks),
on the recorded QPs of ``tests/codegen/data/mpc_qps.txt`` (CasADi's virtual machine)."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from scalf_casadi.codegen.bench import FIXTURE_SOURCES, read_qp_sets
from scalf_casadi.config import load_scenario
from scalf_casadi.control.mpc import FORCE_SCALE, STATUS_OK, MpcProblem, MpcSolver

FIXTURE = Path(__file__).parents[1] / "codegen" / "data" / "mpc_qps.txt"
QP_RTOL = 1e-12
"""Largest |H_blocks - H_expanded| / max|H| (and likewise g): rounding only (an expanded graph
writes x * (1/y) as x / y where both are in one graph; the blocks cannot)."""
FORCE_TOL_N = 1e-9
"""Largest difference of the solved forces U, N."""


@pytest.fixture(scope="module")
def qp_sets():
    return read_qp_sets(FIXTURE)


def _solver(name: str) -> MpcSolver:
    return MpcSolver.build(MpcProblem.from_config(
        load_scenario(FIXTURE_SOURCES[name].scenario).controller.mpc))


def _solve(built: MpcSolver, qp_out) -> tuple[np.ndarray, int]:
    """``mpc_step``'s scaling and solve on one QP (the fast path of ``built``)."""
    H, g, A, lba, uba, lbx, ubx = qp_out
    s = FORCE_SCALE
    x, status = built.conic(H * (s * s), g * s, A, lba / s, uba / s, lbx / s, ubx / s)[:2]
    return np.asarray(x).ravel() * s, int(status)


def test_the_blocks_are_called_not_expanded():
    qp = MpcProblem(10, 1 / 30).qp_function()
    assert qp.is_a("MXFunction")
    names = {f.name() for f in qp.find_functions()}
    assert {"mpc_discrete", "mpc_hessian_block", "mpc_cost_to_go"} <= names
    # The wrapper only calls and concatenates: a few hundred MX nodes against ~36,000
    # scalar operations of the expanded graph.
    assert qp.n_instructions() < 500
    assert qp.expand().n_instructions() > 30_000


@pytest.mark.parametrize("name", list(FIXTURE_SOURCES))
def test_blocks_equal_the_expanded_graph_on_recorded_qps(qp_sets, name):
    built = _solver(name)
    qp = built.qp
    ref = qp.expand()
    assert [qp.sparsity_out(i) == ref.sparsity_out(i) for i in range(qp.n_out())] == [True] * 7
    qps = qp_sets[name]
    worst_h = worst_g = worst_u = 0.0
    for x in qps.inputs:
        out, out_ref = qp(x, qps.params), ref(x, qps.params)
        H, H_ref = out[0].full(), out_ref[0].full()
        worst_h = max(worst_h, np.abs(H - H_ref).max() / np.abs(H_ref).max())
        g, g_ref = out[1].full(), out_ref[1].full()
        worst_g = max(worst_g, np.abs(g - g_ref).max() / np.abs(g_ref).max())
        for i in range(2, 7):  # constraints and bounds: the same operations, bit for bit
            assert np.array_equal(out[i].full(), out_ref[i].full())
        (u, status), (u_ref, status_ref) = _solve(built, out), _solve(built, out_ref)
        assert status == status_ref == STATUS_OK
        worst_u = max(worst_u, np.abs(u - u_ref).max())
    assert worst_h <= QP_RTOL and worst_g <= QP_RTOL, (worst_h, worst_g)
    assert worst_u <= FORCE_TOL_N, f"{name}: {worst_u:.3g} N"


def test_mpc_reference_unchanged_by_the_blocks():
    pb = MpcProblem(10, 1 / 30)
    ref = pb.reference_function()
    mi, mp = ca.SX.sym("mi", ref.size1_in(0)), ca.SX.sym("mp", ref.size1_in(1))
    x_ref, arms = ref(mi, mp)
    assert x_ref.shape == (15, 11) and arms.shape == (6, 10)
