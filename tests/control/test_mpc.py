"""Condensed MPC (eq. 5-9): solvers against each other, condensing against numpy, physics."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import proxsuite
import pytest
from numpy.testing import assert_allclose

from scalf_casadi.config import MpcConfig
from scalf_casadi.control.mpc import (
    FORCE_SCALE,
    STATUS_BUDGET,
    STATUS_OK,
    MpcProblem,
    MpcSolver,
    mpc_params_vector,
)
from scalf_casadi.conventions import GRAVITY
from scalf_casadi.model.state import MPC_INPUT, MPC_PARAMS, TRUNK_STATE
from scalf_casadi.model.trunk import trunk_discrete

INERTIA = (9.684375, 47.795833, 54.360833)  # models/scalf3/scalf3.xml, kg m^2
MASS = 300.0
CFG = MpcConfig()
PARAMS = mpc_params_vector(CFG, MASS, INERTIA)
MU = CFG.mu
FEET_A = np.array([[0.6, 0.265, -0.67], [-0.6, -0.265, -0.67]])   # FL, RR minus trunk centre
FEET_B = FEET_A * [1.0, -1.0, 1.0]                                  # FR, RL
N_RANDOM = 25
U_TOL = 1e-6   # N, between exact solvers


def _rz(psi: float) -> np.ndarray:
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def standing_input(theta=(0.0, 0.0, 0.0), v=(0.0, 0.0, 0.0), **kw) -> np.ndarray:
    """Trunk at the reference, 0.70 m above the ground, stance pair FL/RR, next FR/RL."""
    x0 = TRUNK_STATE.pack(dict(theta=theta, p=[0.0, 0.0, 0.70], omega=[0.0] * 3, v=v,
                               g=[0.0, 0.0, -GRAVITY]))
    d = dict(x0=x0, command=[0.0, 0.0, 0.0], z_ref=0.67, r_cur=FEET_A.ravel(),
             r_next=FEET_B.ravel(), t_switch=0.2, t_stance=1.0 / 3.0, r_com=[0.0] * 3,
             m_pyl=0.0)
    d.update(kw)
    return MPC_INPUT.pack(d)


def random_input(rng: np.random.Generator) -> np.ndarray:
    """Random but physical: attitude within 5 deg, speeds up to 1.2 m/s, payload up to 100 kg."""
    yaw = rng.uniform(-np.pi, np.pi)
    rz = _rz(yaw)
    z = rng.uniform(0.64, 0.74)
    x0 = TRUNK_STATE.pack(dict(
        theta=np.r_[rng.uniform(-0.09, 0.09, 2), yaw], p=np.r_[rng.uniform(-2, 2, 2), z],
        omega=rng.uniform(-0.4, 0.4, 3), v=np.r_[rng.uniform(-1, 1, 2), rng.uniform(-0.2, 0.2)],
        g=[0.0, 0.0, -GRAVITY]))
    cur = (FEET_A + rng.uniform(-0.06, 0.06, (2, 3))) @ rz.T
    nxt = (FEET_B + rng.uniform(-0.06, 0.06, (2, 3))) @ rz.T
    cur[:, 2] = -z + rng.uniform(-0.02, 0.02, 2)
    nxt[:, 2] = -z + rng.uniform(-0.02, 0.02, 2)
    t_stance = rng.uniform(0.25, 0.4)
    return MPC_INPUT.pack(dict(
        x0=x0, command=[rng.uniform(-1.2, 1.2), rng.uniform(-0.4, 0.4), rng.uniform(-0.6, 0.6)],
        z_ref=rng.uniform(0.65, 0.72), r_cur=cur.ravel(), r_next=nxt.ravel(),
        t_switch=rng.uniform(0.0, t_stance), t_stance=t_stance,
        r_com=np.r_[rng.uniform(-0.1, 0.1, 2), 0.0], m_pyl=rng.uniform(0.0, 100.0)))


RANDOM_INPUTS = [random_input(np.random.default_rng(seed)) for seed in range(N_RANDOM)]


@pytest.fixture(scope="module")
def daqp() -> MpcSolver:
    return MpcSolver.build(MpcProblem.from_config(CFG))


@pytest.fixture(scope="module")
def qpoases() -> MpcSolver:
    return MpcSolver.build(MpcProblem.from_config(CFG, solver="qpoases"))


@pytest.fixture(scope="module")
def daqp_solutions(daqp):
    return [daqp.solve_all(mi, PARAMS) for mi in RANDOM_INPUTS]


def _qp_numpy(solver: MpcSolver, mi: np.ndarray) -> list[np.ndarray]:
    out = solver.qp(mi, PARAMS)
    return [o.full() if o.shape[1] > 1 else o.full().ravel() for o in out]


def moment_about_centre(u: np.ndarray, feet: np.ndarray) -> np.ndarray:
    return np.cross(feet[0], u[0:3]) + np.cross(feet[1], u[3:6])


# ------------------------------------------------------------------------------------------
# Description, build, API


def test_problem_is_a_description():
    p = MpcProblem.from_config(CFG)
    assert (p.horizon, p.dt, p.solver) == (CFG.horizon, CFG.dt, "fast")
    assert (p.n_u, p.n_con) == (6 * CFG.horizon, 8 * CFG.horizon)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.horizon = 3  # type: ignore[misc]
    for bad in (dict(horizon=0, dt=0.03), dict(horizon=5, dt=0.0),
                dict(horizon=5, dt=0.03, solver="nope")):
        with pytest.raises(ValueError):
            MpcProblem(**bad)


def test_params_vector_packs_config():
    par = MPC_PARAMS.unpack(MpcProblem.params_vector(CFG, MASS, INERTIA))
    w = CFG.weights
    assert par["m_r"][0] == MASS and par["mu"][0] == CFG.mu and par["fz_max"][0] == CFG.fz_max
    assert_allclose(par["inertia"], INERTIA)
    assert_allclose(par["q_theta"], w.theta)
    assert_allclose(par["q_v"], w.v)
    assert par["r_force"][0] == w.force


def test_function_signatures(daqp):
    l = daqp.problem.horizon
    qp, step = daqp.qp, daqp.mpc_step
    assert qp.name() == "mpc_qp" and qp.name_in() == ["mpc_input", "mpc_params"]
    assert qp.name_out() == ["H", "g", "A", "lba", "uba", "lbx", "ubx"]
    assert qp.sparsity_out("H").shape == (6 * l, 6 * l)
    assert qp.sparsity_out("A").shape == (8 * l, 6 * l) and qp.nnz_out("A") == 2 * 8 * l
    assert step.name() == "mpc_step" and step.name_in() == ["mpc_input", "mpc_params"]
    assert step.name_out() == ["u0", "u_all", "status"]
    assert isinstance(step, ca.Function) and step.is_a("MXFunction")
    assert step.size1_in(0) == MPC_INPUT.size and step.size1_in(1) == MPC_PARAMS.size
    u0, status = daqp.solve(standing_input(), PARAMS)
    assert u0.shape == (6,) and isinstance(status, int) and status == STATUS_OK


# ------------------------------------------------------------------------------------------
# The QP itself


def test_condensing_matches_dense_numpy(daqp):
    """H and g of the backward recursion equal the dense B^p' Q B^p of eq. 5-8 (numpy)."""
    prob = daqp.problem
    l, dt = prob.horizon, prob.dt
    disc = trunk_discrete(dt)
    par = MPC_PARAMS.unpack(PARAMS)
    q = np.r_[par["q_theta"], par["q_p"], par["q_omega"], par["q_v"], np.zeros(3)]
    ref = prob.reference_function()
    for mi in RANDOM_INPUTS[:5]:
        inp = MPC_INPUT.unpack(mi)
        x_ref, arms = (m.full() for m in ref(mi, PARAMS))
        mass = par["m_r"][0] + inp["m_pyl"][0]
        ad, bd = [], []
        for k in range(l):
            a, b = disc(arms[0:3, k], arms[3:6, k], inp["r_com"], mass, par["inertia"],
                        x_ref[2, k])
            ad.append(a.full())
            bd.append(b.full())
        ap = np.zeros((15 * l, 15))
        bp = np.zeros((15 * l, 6 * l))
        phi = np.eye(15)
        for k in range(l):                        # rows of X(k+1)
            phi = ad[k] @ phi
            ap[15 * k:15 * k + 15] = phi
            for j in range(k + 1):
                blk = bd[j]
                for m in range(j + 1, k + 1):
                    blk = ad[m] @ blk
                bp[15 * k:15 * k + 15, 6 * j:6 * j + 6] = blk
        qbar = np.diag(np.tile(q, l))
        e0 = ap @ inp["x0"] - x_ref[:, 1:].T.ravel()
        h_ref = 2.0 * (bp.T @ qbar @ bp + par["r_force"][0] * np.eye(6 * l))
        # force term r |U - U_nom|^2 around the static support m g / 2 per foot
        u_nom = np.tile([0.0, 0.0, 0.5 * mass * GRAVITY] * 2, l)
        g_ref = 2.0 * bp.T @ qbar @ e0 - 2.0 * par["r_force"][0] * u_nom
        h, g, *_ = _qp_numpy(daqp, mi)
        assert_allclose(h, h_ref, rtol=1e-10, atol=1e-10 * np.abs(h_ref).max())
        assert_allclose(g, g_ref, rtol=1e-10, atol=1e-10 * np.abs(g_ref).max())
        assert np.linalg.eigvalsh(h).min() >= 2.0 * par["r_force"][0] * (1 - 1e-9)


def test_reference_and_contact_schedule():
    """Pair 0 while k dt < t_switch, then the next pair, then the current pair one step on."""
    l, dt, t_switch, t_stance, vx, z_ref = 14, 1.0 / 30.0, 0.11, 0.2, 0.5, 0.66
    prob = MpcProblem(l, dt)
    mi = standing_input(command=[vx, 0.0, 0.0], t_switch=t_switch, t_stance=t_stance,
                        z_ref=z_ref)
    x_ref, arms = (m.full() for m in prob.reference_function()(mi, PARAMS))
    ground = 0.70 - 0.67
    assert_allclose(x_ref[TRUNK_STATE.slice("p"), :][2], ground + z_ref, atol=1e-14)
    assert_allclose(x_ref[TRUNK_STATE.slice("v"), :][0], vx, atol=1e-14)
    for k in range(l):
        tau = k * dt
        shift = np.array([vx * tau, 0.0, ground + z_ref - 0.70])
        if tau < t_switch:
            feet = FEET_A
        elif tau < t_switch + t_stance:
            feet = FEET_B
        else:
            feet = FEET_A + [vx * 2 * t_stance, 0.0, 0.0]
        assert_allclose(arms[:, k], (feet - shift).ravel(), atol=1e-12, err_msg=f"k={k}")


# ------------------------------------------------------------------------------------------
# Solvers against each other


def test_daqp_matches_qpoases(daqp_solutions, qpoases):
    errs = []
    for mi, (u_d, s_d) in zip(RANDOM_INPUTS, daqp_solutions):
        u_q, s_q = qpoases.solve_all(mi, PARAMS)
        assert s_d == STATUS_OK and s_q == STATUS_OK
        errs.append(np.abs(u_d - u_q).max())
    assert max(errs) <= U_TOL, f"max |u_daqp - u_qpoases| = {max(errs):.3g} N"


def _solve_proxsuite(h, g, a, lba, uba, lbx, ubx) -> np.ndarray | None:
    """proxsuite dense (own API), eps_abs 1e-10 in kN; None if it does not report solved."""
    s = FORCE_SCALE
    n, m = h.shape[0], a.shape[0]
    qp = proxsuite.proxqp.dense.QP(n, 0, m, True)
    qp.settings.eps_abs, qp.settings.eps_rel, qp.settings.max_iter = 1e-10, 0.0, 100000
    clip = lambda v: np.clip(v / s, -1e20, 1e20)  # noqa: E731
    qp.init(h * s * s, g * s, None, None, a, clip(lba), clip(uba), clip(lbx), clip(ubx))
    qp.solve()
    if qp.results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
        return None
    return qp.results.x * s


def test_daqp_matches_proxsuite(daqp, daqp_solutions):
    # proxsuite 0.8 wrongly reports "primal infeasible" on ~0.4 % of these always-feasible QPs
    # (U = 0 is feasible); those are not comparisons.
    errs = []
    for mi, (u_d, _) in zip(RANDOM_INPUTS, daqp_solutions):
        u_p = _solve_proxsuite(*_qp_numpy(daqp, mi))
        if u_p is not None:
            errs.append(np.abs(u_d - u_p).max())
    assert len(errs) >= N_RANDOM - 2
    assert max(errs) <= U_TOL, f"max |u_daqp - u_proxsuite| = {max(errs):.3g} N"


def test_friction_pyramid_and_bounds(daqp_solutions):
    tol = 1e-6  # N
    active = 0
    for u_all, _ in daqp_solutions:
        f = u_all.reshape(-1, 3)
        assert np.all(f[:, 2] >= -tol) and np.all(f[:, 2] <= CFG.fz_max + tol)
        assert np.all(np.abs(f[:, 0]) <= MU * f[:, 2] + tol)
        assert np.all(np.abs(f[:, 1]) <= MU * f[:, 2] + tol)
        active += np.sum(np.abs(f[:, :2]) >= MU * f[:, 2:] - 1e-6)
    assert active > 0, "the random inputs should exercise the friction constraints"


def test_status_reports_solver_failure():
    """daqp stopped after 3 iterations: the in-graph KKT check flags it."""
    solver = MpcSolver.build(MpcProblem.from_config(CFG, solver="daqp"),
                             {"error_on_fail": False, "daqp": {"iter_limit": 3}})
    assert any(solver.solve(mi, PARAMS)[1] != STATUS_OK for mi in RANDOM_INPUTS[:5])


def test_the_solve_budget_falls_back_to_forces_in_the_cones(daqp_solutions):
    """Budget 0: every QP the fast path cannot accept ends with status 4 and the projected
    unconstrained optimum, inside the friction pyramids and the F_z bounds (N); the others are
    solved as with the default budget."""
    solver = MpcSolver.build(MpcProblem.from_config(CFG), {"max_iter": 0})
    budget = 0
    for mi, (u_ref, s_ref) in zip(RANDOM_INPUTS, daqp_solutions):
        u_all, status = solver.solve_all(mi, PARAMS)
        assert s_ref == STATUS_OK and status in (STATUS_OK, STATUS_BUDGET)
        f = u_all.reshape(-1, 3)
        assert np.all(f[:, 2] >= 0.0) and np.all(f[:, 2] <= CFG.fz_max * (1 + 1e-12))
        assert np.all(np.abs(f[:, :2]) <= MU * f[:, 2:] + 1e-9)
        if status == STATUS_OK:
            assert_allclose(u_all, u_ref, rtol=0, atol=U_TOL)
        budget += status == STATUS_BUDGET
    assert budget > 0, "the random inputs should exercise the friction constraints"


# ------------------------------------------------------------------------------------------
# Physics of the default weights (300 kg trunk standing at 0.70 m)


def test_standing_supports_gravity(daqp):
    u, status = daqp.solve(standing_input(), PARAMS)
    assert status == STATUS_OK
    assert_allclose(u[2] + u[5], MASS * GRAVITY, rtol=0.02)
    assert_allclose(u[2], u[5], rtol=0.02)
    assert np.abs(u[[0, 1, 3, 4]]).max() < 0.01 * MASS * GRAVITY


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_roll_error_gives_restoring_moment(daqp, sign):
    u, status = daqp.solve(standing_input(theta=(sign * np.deg2rad(5.0), 0.0, 0.0)), PARAMS)
    assert status == STATUS_OK
    assert sign * moment_about_centre(u, FEET_A)[0] < -100.0   # N m, opposes the roll


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_lateral_velocity_error_gives_restoring_force(daqp, sign):
    u, status = daqp.solve(standing_input(v=(0.0, sign * 0.2, 0.0)), PARAMS)
    assert status == STATUS_OK
    assert sign * (u[1] + u[4]) < -50.0   # N, opposes the lateral velocity


def test_com_offset_shifts_vertical_split(daqp):
    """CoM 0.1 m forward: the front foot carries more, about (0.6 + 0.1) / (0.6 - 0.1)."""
    u0, _ = daqp.solve(standing_input(), PARAMS)
    u1, status = daqp.solve(standing_input(r_com=[0.1, 0.0, 0.0]), PARAMS)
    assert status == STATUS_OK
    assert u1[2] - u1[5] > (u0[2] - u0[5]) + 300.0
    assert_allclose(u1[2] / u1[5], 0.7 / 0.5, rtol=0.05)
    assert_allclose(u1[2] + u1[5], MASS * GRAVITY, rtol=0.02)


def test_payload_raises_vertical_force(daqp):
    u0, _ = daqp.solve(standing_input(), PARAMS)
    u1, status = daqp.solve(standing_input(m_pyl=50.0), PARAMS)
    assert status == STATUS_OK
    assert_allclose((u1[2] + u1[5]) - (u0[2] + u0[5]), 50.0 * GRAVITY, rtol=0.02)


@pytest.mark.parametrize("horizon", [1, 10, 20])
def test_horizon_is_configurable(horizon):
    solver = MpcSolver.build(MpcProblem(horizon, CFG.dt))
    u_all, status = solver.solve_all(standing_input(), PARAMS)
    assert status == STATUS_OK and u_all.shape == (6 * horizon,)
    u0, status = solver.solve(random_input(np.random.default_rng(99)), PARAMS)
    assert status == STATUS_OK and u0.shape == (6,)
    assert u_all[2] + u_all[5] > 0.5 * MASS * GRAVITY
