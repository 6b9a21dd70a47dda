"""Condensed convex MPC of the trot's standing phase (paper Sec. III-A, eq. 5-9).

Describe, then build: :class:`MpcProblem` is a frozen description (horizon l, step dt, QP
solver) whose :meth:`MpcProblem.qp_function` returns the CasADi Function ``mpc_qp`` that maps
``(mpc_input, mpc_params)`` (layouts ``MPC_INPUT``, ``MPC_PARAMS``) to the condensed QP (a thin MX
wrapper around SX blocks, :meth:`MpcProblem.qp_blocks`, so the generated C holds each block once);
:meth:`MpcSolver.build` turns it into one MX Function ``mpc_step`` (``mpc_qp`` + the QP solver +
a KKT check) that can be embedded in a bigger controller function or code-generated to C.

Per solve, from the measured state X(0) and the command:

* reference (k = 0..l): Theta_ref = [0, 0, psi_k] with psi_k = psi_0 + yaw_rate k dt;
  omega_ref = [0, 0, yaw_rate]; v_ref = Rz(psi_k) [vx, vy, 0]; p_ref(0) = [x0, y0, z_g + z_ref]
  with the ground height z_g = p0_z + mean(z of the current stance feet), p_ref(k+1) = p_ref(k)
  + dt (v_ref(k) + v_ref(k+1)) / 2 (trapezoid, exact for constant yaw); G_ref = G(0, 0)
  (G has weight 0).
* contact schedule (step k covers [k dt, (k+1) dt)): stance pair j = 0 while k dt < t_switch,
  else j = 1 + floor((k dt - t_switch) / t_stance); feet (world-fixed, relative to p0): j = 0 the
  current pair r_cur, odd j the next pair r_next + v_W t_stance (j - 1), even j > 0 the current
  pair r_cur + v_W t_stance j, with v_W = Rz(psi_0) [vx, vy, 0]. The moment arms of step k are
  the feet minus (p_ref(k) - p0). t_switch is symbolic (``if_else``), l and dt are structural.
* model: X(k+1) = A(k) X(k) + B(k) U(k) (eq. 2-4, exact ZOH of ``model.trunk``) at psi_k, with
  mass m_r + m_pyl and the CoM offset r_com (eq. 1).
* condensing (eq. 5-8) with time-varying A(k), B(k): X = A^p X(0) + B^p U, and the cost of
  eq. 9, sum_{k=1..l} (X(k) - X_ref(k))^T Q (X(k) - X_ref(k)) + U^T R U with
  Q = diag(q_theta, q_p, q_omega, q_v, 0) and R = r_force I. H = 2 (B^p' Q B^p + R) is formed by
  a backward recursion (P_l = Q, P_m = Q + A(m)^T P_{m+1} A(m)) instead of the dense product, so
  the expression graph stays O(l^2) small blocks.
* constraints (eq. 9): 0 <= F_z <= F_zmax as simple bounds; |F_x| <= mu F_z and |F_y| <= mu F_z
  as four linear rows per foot and step (8 l rows).

``mpc_qp`` returns the QP in CasADi's conic form (minimise 1/2 U^T H U + g^T U) in newtons.
``mpc_step`` solves it in kN (:data:`FORCE_SCALE`) for the solver's absolute tolerances and
returns newtons.

Solvers (``MpcProblem.solver``):

* ``fast`` (default): the exact QP solver of ``templates/fast_qp.c.in``, a CasADi external
  whose C body the code generator copies into the generated C (pure C99 and libm: it builds
  with any C compiler, for any target). It factorises H once (Cholesky H = R'R), takes the
  unconstrained optimum -H^-1 g and returns it when it violates no bound and no friction row
  (tolerance :data:`FAST_QP_TOL`, in kN: 0, so what it returns is feasible, hence the QP's
  optimum). Otherwise it continues from that very point with the dual active-set method of
  Goldfarb and Idnani (1983): the unconstrained optimum is its dual-feasible start and R^-1 its
  J; it adds the most violated constraint, drops one whose multiplier would turn negative, and
  keeps J and the active rows' triangle by Givens rotations, on a workspace in the caller's
  work vector (no allocation). A solve budget (:func:`fast_qp_budget` additions and removals)
  bounds its time; past it the solver returns the unconstrained optimum projected onto the
  bounds and friction pyramids with status :data:`STATUS_BUDGET`. Its status is the solver's
  own (no KKT check in the graph: :func:`kkt_status` on its multipliers is the check the tests,
  the bench and ``scripts/qp_fallback_check.py`` apply).
  Built with CasADi's Importer (the system C compiler, ``$CC`` or ``gcc``, about 1 s); without
  a compiler :meth:`MpcSolver.build` falls back to ``daqp`` with a warning.
* ``daqp``, ``qpoases``: CasADi conic plugins (set up densely on every call), with the in-graph
  KKT check.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from scalf_casadi.config import MpcConfig
from scalf_casadi.conventions import GRAVITY
from scalf_casadi.model.state import MPC_INPUT, MPC_PARAMS, TRUNK_INPUT, TRUNK_STATE
from scalf_casadi.model.trunk import gravity_vector, rot_z, trunk_discrete

FORCE_SCALE = 1000.0
"""N per unit of the solver's decision variable (the QP is solved in kN)."""

ROWS_PER_FOOT = 4
"""Friction-pyramid rows per foot and step: +-F_x - mu F_z <= 0, +-F_y - mu F_z <= 0."""

MIN_T_STANCE = 1e-3
"""Lower clamp of t_stance in the contact schedule, s (keeps the division finite)."""

#: KKT check of ``mpc_step`` in solver units (kN): primal violation, relative stationarity,
#: relative complementarity. Loose against the solvers' own tolerances; it flags failures only.
KKT_TOL = {"primal": 1e-6, "stationarity": 1e-6, "complementarity": 1e-6}

STATUS_OK = 0
STATUS_NOT_FINITE = 1
STATUS_INFEASIBLE = 2
STATUS_NOT_OPTIMAL = 3
STATUS_BUDGET = 4
"""The fast path's solve budget was reached: its forces are the unconstrained optimum projected
onto the bounds and friction pyramids (feasible, not optimal; see :func:`fast_qp_budget`)."""
APPLIED_STATUSES = (STATUS_OK, STATUS_BUDGET)
"""Statuses whose forces the controller applies (``solved = +1``; with :data:`STATUS_BUDGET` the
tick also raises its budget-fallback flag); any other status takes the static distribution
(``solved = -1``). The projection keeps the plan's feedback: on the pendulum scenario (16.5 s,
two impacts) with the budget forced to 0, so that every constrained QP falls back (143 of 1,639
solves), applying it kept the trot (max roll 1.72 deg, pitch 1.95 deg, against 1.72 / 1.92
solved exactly; with a 100 kg bob 2.74 / 1.95 deg), while the static distribution in its place
fell within 4 s, before the first impact."""

#: Conic plugins ``MpcSolver`` can build, with their options.
SOLVER_OPTIONS: dict[str, dict[str, Any]] = {
    "daqp": {"error_on_fail": False},
    "qpoases": {"error_on_fail": False, "printLevel": "none", "hessian_type": "posdef"},
}
FAST = "fast"
"""Solver name of the fast path (unconstrained optimum, then our dual active set); the default."""
SOLVERS = (FAST, *SOLVER_OPTIONS)
FAST_QP_NAME = "scalf_fast_qp"
"""Name of the fast path's CasADi external (and of its C function in the generated code)."""
FAST_QP_TOL = 0.0
"""Largest violation of a bound or friction row, kN, at which the unconstrained optimum is
returned. 0: what the fast path returns is feasible (then it is the QP's optimum, exactly);
DAQP's own test (primal_tol 1e-6 on normalised rows) is looser, so DAQP returns the same
point on every QP the fast path accepts; otherwise the active set continues from it."""
FAST_QP_TEMPLATE = "fast_qp.c.in"
"""The fast path's C source, package data in ``scalf_casadi/control/templates/``."""
FAST_QP_GI_TOL = 1e-12
"""Largest violation of a bound or friction row, kN, the active-set method leaves (it adds a
constraint violated by more; 1e-9 N, against the 1e-6 N the tests compare solvers to)."""
FAST_QP_INCLUDES: tuple[str, ...] = ()
"""Headers the fast path's C body needs in a generated file beyond CasADi's own: none (it is
pure C99 and uses only <math.h>, which CasADi's generated C includes)."""


def mpc_params_vector(mpc_cfg: MpcConfig, trunk_mass: float,
                      inertia_diag: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """Pack ``MPC_PARAMS`` from the config.

    Args:
        mpc_cfg: MPC section of the controller config (mu, fz_max, weights).
        trunk_mass: trunk mass m_r without payload, kg.
        inertia_diag: principal inertia of the trunk, kg m^2, B axes (3,).

    Returns:
        (MPC_PARAMS.size,) float vector.
    """
    w = mpc_cfg.weights
    return MPC_PARAMS.pack({
        "m_r": trunk_mass, "inertia": inertia_diag, "mu": mpc_cfg.mu, "fz_max": mpc_cfg.fz_max,
        "q_theta": w.theta, "q_p": w.p, "q_omega": w.omega, "q_v": w.v, "r_force": w.force,
    })


@dataclass(frozen=True)
class MpcProblem:
    """Description of the condensed MPC (no side effects; see :class:`MpcSolver` to build it).

    Attributes:
        horizon: prediction horizon l, steps.
        dt: prediction step, s.
        solver: CasADi conic plugin, one of :data:`SOLVER_OPTIONS` (``daqp`` generates C).
    """

    horizon: int
    dt: float
    solver: str = FAST

    def __post_init__(self) -> None:
        if not isinstance(self.horizon, int) or self.horizon < 1:
            raise ValueError(f"MpcProblem.horizon: expected an integer >= 1, got {self.horizon!r}")
        if not self.dt > 0.0:
            raise ValueError(f"MpcProblem.dt: expected > 0 s, got {self.dt!r}")
        if self.solver not in SOLVERS:
            raise ValueError(f"MpcProblem.solver: {self.solver!r} is not one of {list(SOLVERS)}")

    @classmethod
    def from_config(cls, mpc_cfg: MpcConfig, solver: str = FAST) -> MpcProblem:
        """Problem of ``mpc_cfg`` (horizon and dt; weights and limits go to ``mpc_params``)."""
        return cls(horizon=mpc_cfg.horizon, dt=mpc_cfg.dt, solver=solver)

    params_vector = staticmethod(mpc_params_vector)

    @property
    def n_u(self) -> int:
        """Number of QP variables, 6 l."""
        return TRUNK_INPUT.size * self.horizon

    @property
    def n_con(self) -> int:
        """Number of linear constraint rows, 8 l."""
        return 2 * ROWS_PER_FOOT * self.horizon

    # ----------------------------------------------------------------------------------------

    def _reference(self, mi, mp) -> dict:
        """Reference trajectory and the arguments of ``trunk_discrete`` per step."""
        l, dt = self.horizon, float(self.dt)
        inp, par = MPC_INPUT.unpack(mi), MPC_PARAMS.unpack(mp)
        x0 = inp["x0"]
        p0 = TRUNK_STATE.get(x0, "p")
        yaw0 = TRUNK_STATE.get(x0, "theta")[2]
        vx, vy, yaw_rate = inp["command"][0], inp["command"][1], inp["command"][2]
        v_H = ca.vertcat(vx, vy, 0)
        r_cur, r_next = inp["r_cur"], inp["r_next"]
        t_switch = inp["t_switch"]
        t_stance = ca.fmax(inp["t_stance"], MIN_T_STANCE)
        mass = par["m_r"] + inp["m_pyl"]
        g_ref = gravity_vector(0.0, 0.0, GRAVITY)

        ground_z = p0[2] + 0.5 * (r_cur[2] + r_cur[5])
        yaw = [yaw0 + yaw_rate * (k * dt) for k in range(l + 1)]
        v_ref = [ca.mtimes(rot_z(yaw[k]), v_H) for k in range(l + 1)]
        p_ref = [ca.vertcat(p0[0], p0[1], ground_z + inp["z_ref"])]
        for k in range(l):
            p_ref.append(p_ref[k] + 0.5 * dt * (v_ref[k] + v_ref[k + 1]))
        x_ref = [ca.vertcat(0, 0, yaw[k], p_ref[k], 0, 0, yaw_rate, v_ref[k], g_ref)
                 for k in range(l + 1)]

        v_W = ca.repmat(v_ref[0], 2, 1)
        arms = []
        for k in range(l):
            tau = k * dt
            n = ca.floor((tau - t_switch) / t_stance)
            foot_next = r_next + v_W * (t_stance * n)           # j = n + 1 odd
            foot_cur = r_cur + v_W * (t_stance * (n + 1))       # j = n + 1 even
            foot = ca.if_else(tau < t_switch, r_cur,
                              ca.if_else(ca.fmod(n, 2) < 0.5, foot_next, foot_cur))
            arms.append(foot - ca.repmat(p_ref[k] - p0, 2, 1))
        return {"x0": x0, "x_ref": x_ref, "arms": arms, "yaw": yaw, "mass": mass}

    def reference_function(self) -> ca.Function:
        """SX Function ``mpc_reference`` (for logs and tests).

        Inputs: ``mpc_input`` [MPC_INPUT.size], ``mpc_params`` [MPC_PARAMS.size].

        Outputs:
            x_ref: [15 x (l+1)] reference states X_ref(0..l), layout ``TRUNK_STATE`` per column.
            arms: [6 x l] moment arms [r_f; r_h] of steps 0..l-1, m, W axes (foot minus the
                reference trunk centre).
        """
        mi, mp = ca.SX.sym("mpc_input", MPC_INPUT.size), ca.SX.sym("mpc_params", MPC_PARAMS.size)
        ref = self._reference(mi, mp)
        return ca.Function("mpc_reference", [mi, mp], [ca.horzcat(*ref["x_ref"]),
                                                       ca.horzcat(*ref["arms"])],
                           ["mpc_input", "mpc_params"], ["x_ref", "arms"])

    def qp_blocks(self) -> dict[str, ca.Function]:
        """The SX building blocks of ``mpc_qp``, by name (each one C function, called per step
        or per block from the MX wrapper of :meth:`qp_function`).

        * ``mpc_prediction(mpc_input, mpc_params) -> (x0, x_ref_1..l, r_f_0..l-1, r_h_0..l-1,
          yaw_0..l-1, mass)``: the reference and the moment arms (module docstring).
        * ``mpc_discrete(r_f, r_h, r_com_B, mass, inertia_B, yaw) -> (Ad_yaw, Bd)``: eq. 2-4
          (``model.trunk.trunk_discrete``), A(k) as its non-constant entries ``Ad_yaw``.
        * ``mpc_free_response(Ad_yaw, x, x_ref) -> (x_next, err)``: one step of X = A^p X(0).
        * ``mpc_cost_terminal(err, mpc_params) -> (P, lam)`` and ``mpc_cost_to_go(Ad_yaw,
          P_next, lam_next, err, mpc_params) -> (P, lam)``: the backward recursions of the cost.
        * ``mpc_hessian_column(P_next, Bd, lam_next, mpc_input, mpc_params) -> (PB, H_jj, g_j)``
          and ``mpc_hessian_block(Ad_yaw, G, PB) -> (AG, H_ij)``: the blocks of H and g; the
          latter also steps G = Gam[j][i] of B^p (eq. 8) to AG = Gam[j+1][i] = A(j) G.
        * ``mpc_constraints(mpc_params) -> (A, lba, uba, lbx, ubx)``: eq. 9's constraints.

        ``G`` and ``P_next`` take the union of the patterns they meet along the horizon, found
        from the model's structure (the wrapper pads the smaller ones with structural zeros).
        """
        l, nx, nu = self.horizon, TRUNK_STATE.size, TRUNK_INPUT.size
        # Eq. 2-4 with A(k) handed on as its non-constant entries only (the yaw terms): the blocks
        # rebuild A(k) around them, so its constant entries (1, dt, dt^2/2) fold into their
        # arithmetic as in one expanded graph.
        exact = trunk_discrete(float(self.dt))
        model_in = [ca.SX.sym(exact.name_in(i), exact.sparsity_in(i)) for i in range(exact.n_in())]
        ad_expr, bd_expr = exact.call(model_in)
        ad_sp, bd_sp = ad_expr.sparsity(), bd_expr.sparsity()
        ad_nz = [ad_expr.nz[i] for i in range(ad_expr.nnz())]
        varying = [i for i, e in enumerate(ad_nz) if not e.is_constant()]
        disc = ca.Function("mpc_discrete", model_in,
                           [ca.vertcat(*[ad_nz[i] for i in varying]), bd_expr],
                           exact.name_in(), ["Ad_yaw", "Bd"])
        ad_yaw = ca.SX.sym("Ad_yaw", len(varying))
        ad_entries = [ad_yaw[varying.index(i)] if i in varying else e
                      for i, e in enumerate(ad_nz)]
        Ad = ca.SX(ad_sp, ca.vertcat(*ad_entries))
        mi, mp = ca.SX.sym("mpc_input", MPC_INPUT.size), ca.SX.sym("mpc_params", MPC_PARAMS.size)
        par = MPC_PARAMS.unpack(mp)
        ref = self._reference(mi, mp)
        steps = range(l)
        names = (["x0"] + [f"x_ref_{k + 1}" for k in steps] + [f"r_f_{k}" for k in steps]
                 + [f"r_h_{k}" for k in steps] + [f"yaw_{k}" for k in steps] + ["mass"])
        prediction = ca.Function(
            "mpc_prediction", [mi, mp],
            [ref["x0"], *ref["x_ref"][1:], *[a[0:3] for a in ref["arms"]],
             *[a[3:6] for a in ref["arms"]], *ref["yaw"][:l], ref["mass"]],
            ["mpc_input", "mpc_params"], names)

        # Q = diag(q_theta, q_p, q_omega, q_v, 0): the G weights are structural zeros.
        q = ca.vertcat(par["q_theta"], par["q_p"], par["q_omega"], par["q_v"], ca.SX(3, 1))
        Q = ca.diag(q)
        g_sp = _closure(bd_sp, lambda sp: ca.mtimes(Ad, ca.SX.sym("G", sp)).sparsity())
        p_sp = _closure(Q.sparsity(), lambda sp: (Q + ca.mtimes(
            [Ad.T, ca.SX.sym("P", sp), Ad])).sparsity())

        x, x_ref = ca.SX.sym("x", nx), ca.SX.sym("x_ref", nx)
        x_next = ca.mtimes(Ad, x)
        free = ca.Function("mpc_free_response", [ad_yaw, x, x_ref], [x_next, x_next - x_ref],
                           ["Ad_yaw", "x", "x_ref"], ["x_next", "err"])
        G = ca.SX.sym("G", g_sp)

        err, P_next, lam_next = ca.SX.sym("err", nx), ca.SX.sym("P_next", p_sp), ca.SX.sym(
            "lam_next", nx)
        terminal = ca.Function("mpc_cost_terminal", [err, mp], [Q, ca.mtimes(Q, err)],
                               ["err", "mpc_params"], ["P", "lam"])
        cost_to_go = ca.Function(
            "mpc_cost_to_go", [ad_yaw, P_next, lam_next, err, mp],
            [Q + ca.mtimes([Ad.T, P_next, Ad]), ca.mtimes(Q, err) + ca.mtimes(Ad.T, lam_next)],
            ["Ad_yaw", "P_next", "lam_next", "err", "mpc_params"], ["P", "lam"])

        # H_ij = sum_{k>j} Gam[k][i]^T Q Gam[k][j] = Gam[j+1][i]^T P_{j+1} B(j) for i <= j.
        # The force term is r |U - U_nom|^2 with U_nom the static support (m g / 2 on each foot)
        # rather than eq. 9's r |U|^2: the absolute penalty makes the trunk sag unless r is tiny,
        # and a tiny r lets the QP chatter between friction-cone corners from one solve to the next.
        Bd = ca.SX.sym("Bd", bd_sp)
        r_force = par["r_force"]
        mass = par["m_r"] + MPC_INPUT.get(mi, "m_pyl")
        half_weight = 0.5 * mass * GRAVITY
        u_nom = ca.vertcat(0, 0, half_weight, 0, 0, half_weight)
        pb = ca.mtimes(P_next, Bd)
        hjj = 2.0 * ca.mtimes(Bd.T, pb)
        hjj = 0.5 * (hjj + hjj.T) + 2.0 * r_force * ca.DM.eye(nu)
        g_j = 2.0 * ca.mtimes(Bd.T, lam_next) - 2.0 * r_force * u_nom
        column = ca.Function("mpc_hessian_column", [P_next, Bd, lam_next, mi, mp],
                             [pb, hjj, g_j],
                             ["P_next", "Bd", "lam_next", "mpc_input", "mpc_params"],
                             ["PB", "H_jj", "g_j"])
        PB = ca.SX.sym("PB", pb.sparsity())
        g_next = ca.mtimes(Ad, G)
        block = ca.Function("mpc_hessian_block", [ad_yaw, G, PB],
                            [g_next, 2.0 * ca.mtimes(g_next.T, PB)], ["Ad_yaw", "G", "PB"],
                            ["AG", "H_ij"])

        # Friction pyramid and force bounds.
        mu, fz_max = par["mu"], par["fz_max"]
        A = ca.SX(self.n_con, self.n_u)
        row = 0
        for k in range(l):
            for foot in range(2):
                c = nu * k + 3 * foot
                for axis in (0, 1):
                    for sign in (1.0, -1.0):
                        A[row, c + axis] = sign
                        A[row, c + 2] = -mu
                        row += 1
        lba = ca.SX(ca.DM.ones(self.n_con) * -ca.inf)
        uba = ca.SX(ca.DM.zeros(self.n_con))
        lbx_step = ca.vertcat(-ca.inf, -ca.inf, 0.0, -ca.inf, -ca.inf, 0.0)
        ubx_step = ca.vertcat(ca.inf, ca.inf, fz_max, ca.inf, ca.inf, fz_max)
        lbx = ca.SX(ca.repmat(lbx_step, l, 1))
        ubx = ca.repmat(ubx_step, l, 1)
        constraints = ca.Function("mpc_constraints", [mp], [A, lba, uba, lbx, ubx],
                                  ["mpc_params"], ["A", "lba", "uba", "lbx", "ubx"])
        return {f.name(): f for f in (prediction, disc, free, terminal, cost_to_go,
                                      column, block, constraints)}

    def qp_function(self) -> ca.Function:
        """The condensed QP of eq. 5-9 as the Function ``mpc_qp``.

        An MX Function that only calls the SX blocks of :meth:`qp_blocks` and gathers their
        results: CasADi generates each block's C once (``mpc_step``'s C file about 200 KB,
        against 935 KB for one expanded graph: gcc -O2 about 10x faster), and every arithmetic
        operation is the expanded graph's (``mpc_qp.expand()`` is that graph, the reference of
        the tests; the values agree to rounding: an expanded graph writes x * (1/y) as x / y).

        Inputs:
            mpc_input: [MPC_INPUT.size] layout ``MPC_INPUT``.
            mpc_params: [MPC_PARAMS.size] layout ``MPC_PARAMS``.

        Outputs (QP: minimise 1/2 U^T H U + g^T U s.t. lba <= A U <= uba, lbx <= U <= ubx, with
        U = [F_f(0), F_h(0), ..., F_f(l-1), F_h(l-1)], N, W axes):
            H: [6l x 6l] symmetric positive definite, 1/N^2.
            g: [6l] 1/N.
            A: [8l x 6l] friction-pyramid rows (dimensionless).
            lba, uba: [8l] N (-inf and 0).
            lbx, ubx: [6l] N (F_z in [0, fz_max], F_x and F_y free).
        """
        l = self.horizon
        fn = self.qp_blocks()
        mi, mp = ca.MX.sym("mpc_input", MPC_INPUT.size), ca.MX.sym("mpc_params", MPC_PARAMS.size)
        pred = fn["mpc_prediction"](mpc_input=mi, mpc_params=mp)
        Ad, Bd = [], []
        for k in range(l):
            a, b = fn["mpc_discrete"](pred[f"r_f_{k}"], pred[f"r_h_{k}"],
                                        MPC_INPUT.get(mi, "r_com"), pred["mass"],
                                        MPC_PARAMS.get(mp, "inertia"), pred[f"yaw_{k}"])
            Ad.append(a)
            Bd.append(b)

        # Free response and its tracking error e(k) = A(k-1)..A(0) X(0) - X_ref(k), k = 1..l.
        xf, err = pred["x0"], [None]
        for k in range(l):
            xf, e = fn["mpc_free_response"](Ad[k], xf, pred[f"x_ref_{k + 1}"])
            err.append(e)

        # Backward recursions: P_m = sum_{k>=m} Phi(k,m)^T Q Phi(k,m), lam_m likewise for e.
        P = [None] * (l + 1)
        lam = [None] * (l + 1)
        P[l], lam[l] = fn["mpc_cost_terminal"](err[l], mp)
        for m in range(l - 1, 0, -1):
            P[m], lam[m] = fn["mpc_cost_to_go"](Ad[m], P[m + 1], lam[m + 1], err[m], mp)

        # H_ij = Gam[j+1][i]^T P_{j+1} B(j) (i <= j), Gam[k][i] = A(k-1)..A(i+1) B(i) the block
        # (k, i) of B^p (eq. 8), stepped along each block row i as j grows.
        blocks: dict[tuple[int, int], ca.MX] = {}
        pb, g_blocks = [], []
        for j in range(l):
            pb_j, blocks[j, j], g_j = fn["mpc_hessian_column"](P[j + 1], Bd[j], lam[j + 1], mi,
                                                               mp)
            pb.append(pb_j)
            g_blocks.append(g_j)
        for i in range(l):
            gam = Bd[i]
            for j in range(i + 1, l):
                gam, blocks[i, j] = fn["mpc_hessian_block"](Ad[j], gam, pb[j])
        H = _assemble_symmetric(blocks, l, TRUNK_INPUT.size)
        g = ca.vertcat(*g_blocks)
        A, lba, uba, lbx, ubx = fn["mpc_constraints"](mp)
        return ca.Function("mpc_qp", [mi, mp], [H, g, A, lba, uba, lbx, ubx],
                           ["mpc_input", "mpc_params"],
                           ["H", "g", "A", "lba", "uba", "lbx", "ubx"])


def _assemble_symmetric(blocks: dict[tuple[int, int], ca.MX], l: int, n: int) -> ca.MX:
    """The dense symmetric matrix of l x l blocks of n x n from its blocks (i, j), i <= j, with
    one gather of their entries (block (j, i) read transposed; ``ca.blockcat`` writes each block
    column through a sparse transpose, slower)."""
    order = sorted(blocks)
    stacked = ca.vertcat(*[ca.vec(blocks[ij]) for ij in order])
    start = {ij: k * n * n for k, ij in enumerate(order)}
    index = []
    for c in range(l * n):
        for r in range(l * n):
            (i, a), (j, b) = divmod(r, n), divmod(c, n)
            index.append(start[i, j] + b * n + a if i <= j else start[j, i] + a * n + b)
    return ca.reshape(stacked[index], l * n, l * n)


def _closure(sp: ca.Sparsity, step) -> ca.Sparsity:
    """Smallest pattern containing ``sp`` and closed under ``step`` (a pattern -> pattern map
    that grows monotonically): the union of what a recursion meets at every step."""
    while True:
        grown = sp.unite(step(sp))
        if grown == sp:
            return sp
        sp = grown


class MpcSolver:
    """The built MPC: ``mpc_qp`` + a QP solver in one MX Function ``mpc_step``.

    Build with :meth:`build`; then call :meth:`solve` (or embed :attr:`mpc_step`).

    Attributes:
        problem: the description it was built from (``solver`` is what was built: ``daqp``
            if the fast path could not be compiled).
        qp: the Function ``mpc_qp`` (see :meth:`MpcProblem.qp_function`).
        conic: the QP solver on the kN-scaled QP: the fast path's external
            ``(h, g, a, lba, uba, lbx, ubx) -> (x, status, path, n_active, lam)`` (see
            :func:`fast_qp_function`) or a CasADi conic.
        mpc_step: MX Function ``mpc_step(mpc_input, mpc_params) -> (u0[6], u_all[6l], status)``,
            forces in N, W axes; status 0 = solved, 1 = non-finite solution, 2 = primal
            infeasible, 3 = not solved (fast path: H not positive definite; conics: KKT
            conditions not met), 4 = the fast path's solve budget reached (u: the projected
            unconstrained optimum, feasible but not optimal; :data:`STATUS_BUDGET`).
    """

    def __init__(self, problem: MpcProblem, qp: ca.Function, conic: ca.Function,
                 mpc_step: ca.Function) -> None:
        self.problem = problem
        self.qp = qp
        self.conic = conic
        self.mpc_step = mpc_step

    @classmethod
    def build(cls, problem: MpcProblem, solver_options: dict[str, Any] | None = None
              ) -> MpcSolver:
        """Build ``mpc_qp``, the QP solver and ``mpc_step`` for ``problem``.

        Args:
            problem: the MPC description.
            solver_options: options of the conic plugin, replacing :data:`SOLVER_OPTIONS`
                (``fast``: options of CasADi's shell compiler, see :func:`fast_qp_function`,
                and ``max_iter``, the solve budget: default :func:`fast_qp_budget`).

        Returns:
            The built solver.
        """
        qp = problem.qp_function()
        h_sp, a_sp = qp.sparsity_out("H"), qp.sparsity_out("A")
        if problem.solver == FAST:
            try:
                opts = dict(solver_options or {})
                max_iter = opts.pop("max_iter", None)
                conic = fast_qp_function(h_sp, a_sp, opts, max_iter=max_iter)
            except RuntimeError as e:  # no C compiler: the conic, same optimum within 1e-6 N
                warnings.warn(f"MPC fast path not built ({str(e).splitlines()[0][:200]}); "
                              "solving with CasADi's DAQP conic instead", stacklevel=2)
                problem = MpcProblem(problem.horizon, problem.dt, solver="daqp")
        if problem.solver != FAST:
            opts = dict(SOLVER_OPTIONS[problem.solver] if solver_options is None
                        else solver_options)
            # Sparsity from the symbolic structure of mpc_qp, never from a numeric sample.
            conic = ca.conic("mpc_conic", problem.solver, {"h": h_sp, "a": a_sp}, opts)

        mi = ca.MX.sym("mpc_input", MPC_INPUT.size)
        mp = ca.MX.sym("mpc_params", MPC_PARAMS.size)
        H, g, A, lba, uba, lbx, ubx = qp(mi, mp)
        s = FORCE_SCALE
        Hs, gs = H * (s * s), g * s
        lbas, ubas, lbxs, ubxs = lba / s, uba / s, lbx / s, ubx / s
        if problem.solver == FAST:
            x, status = conic(Hs, gs, A, lbas, ubas, lbxs, ubxs)[:2]
        else:
            sol = conic(h=Hs, g=gs, a=A, lba=lbas, uba=ubas, lbx=lbxs, ubx=ubxs)
            x = sol["x"]
            status = kkt_status(Hs, gs, A, lbas, ubas, lbxs, ubxs, x, sol["lam_a"],
                                sol["lam_x"])
        u_all = x * s
        u0 = u_all[0:TRUNK_INPUT.size]
        mpc_step = ca.Function("mpc_step", [mi, mp], [u0, u_all, status],
                               ["mpc_input", "mpc_params"], ["u0", "u_all", "status"])
        return cls(problem, qp, conic, mpc_step)

    def solve(self, mpc_input, mpc_params) -> tuple[np.ndarray, int]:
        """Solve one MPC step.

        Args:
            mpc_input: (MPC_INPUT.size,) numpy array or DM, layout ``MPC_INPUT``.
            mpc_params: (MPC_PARAMS.size,) numpy array or DM, layout ``MPC_PARAMS``.

        Returns:
            (u0, status): u0 (6,) = [F_f, F_h] of step 0, N, W axes; status as ``mpc_step``.
        """
        # Positional numpy/DM arguments: keyword numpy calls cost ~0.5 ms (TOOLCHAIN.md).
        u0, _, status = self.mpc_step(mpc_input, mpc_params)
        return u0.full().ravel(), int(status)

    def solve_all(self, mpc_input, mpc_params) -> tuple[np.ndarray, int]:
        """Like :meth:`solve` but returns the whole force sequence U, (6l,) N, W axes."""
        _, u_all, status = self.mpc_step(mpc_input, mpc_params)
        return u_all.full().ravel(), int(status)


def _c_array(values) -> str:
    return ", ".join(str(int(v)) for v in values)


def _sparsity_c(sp: ca.Sparsity) -> str:
    """CasADi's compressed sparsity [nrow, ncol, colind..., row...] as a C initialiser."""
    return _c_array([sp.size1(), sp.size2(), *sp.colind(), *sp.row()])


def fast_qp_budget(n: int, m_a: int) -> int:
    """The active-set solver's solve budget: additions plus removals of constraints.

    ``n + m_A`` (140 at horizon 10): every constraint side could be added once, or every
    variable fixed and released once (at most n constraints are active at a time). Measured by
    ``scripts/qp_fallback_check.py``: the recorded QPs (trot, payload, pendulum, pushes) need at
    most 8, 1,000 random QPs of the MPC's shape with up to 43 active constraints at most 64.
    Each iteration costs O(n^2) (a Givens sweep over J, one pass over A), so the budget bounds
    the solve's time.
    """
    return n + m_a


def _projection_tables(a_sp: ca.Sparsity) -> dict[str, str]:
    """The budget fallback's tables: per row of A its tangential and normal nonzero (the normal
    column is the one several rows share: a foot's F_z) and per column its normal column."""
    n, ma = a_sp.size2(), a_sp.size1()
    colind, row = a_sp.colind(), a_sp.row()
    by_row: list[list[tuple[int, int]]] = [[] for _ in range(ma)]
    for j in range(n):
        for k in range(colind[j], colind[j + 1]):
            by_row[row[k]].append((k, j))
    uses = np.bincount([j for entries in by_row for _, j in entries], minlength=n)
    t_nz, t_col, z_nz, z_col = [], [], [], []
    normal_of = [-1] * n
    for i, entries in enumerate(by_row):
        if len(entries) != 2 or uses[entries[0][1]] == uses[entries[1][1]]:
            raise ValueError(f"fast QP: row {i} of A is not one tangential and one normal "
                             "variable (the budget fallback's friction-pyramid structure)")
        (kt, jt), (kz, jz) = sorted(entries, key=lambda e: uses[e[1]])
        if normal_of[jt] not in (-1, jz):
            raise ValueError(f"fast QP: column {jt} of A is tangential to two normal columns")
        normal_of[jt] = jz
        t_nz.append(kt), t_col.append(jt), z_nz.append(kz), z_col.append(jz)
    ptr = np.concatenate([[0], np.cumsum([len(e) for e in by_row])])
    return {"PROJ_T": _c_array(t_nz), "PROJ_TC": _c_array(t_col), "PROJ_Z": _c_array(z_nz),
            "PROJ_ZC": _c_array(z_col), "PROJ_OF": _c_array(normal_of),
            "ROW_PTR": _c_array(ptr), "ROW_NZ": _c_array([k for e in by_row for k, _ in e]),
            "ROW_COL": _c_array([j for e in by_row for _, j in e])}


def fast_qp_source(h_sp: ca.Sparsity, a_sp: ca.Sparsity, max_iter: int | None = None) -> str:
    """The fast path's C source for these sparsity patterns (``templates/fast_qp.c.in``).

    Args:
        h_sp: sparsity of H, n x n (only its lower triangle is read).
        a_sp: sparsity of A, m_A x n (two nonzeros per row: a tangential force and its F_z).
        max_iter: the active set's solve budget (default :func:`fast_qp_budget`; the tests
            force a small one to exercise the fallback).

    Returns:
        The rendered C text (a CasADi external named :data:`FAST_QP_NAME`).
    """
    n, ma = h_sp.size2(), a_sp.size1()
    if h_sp.size1() != n or a_sp.size2() != n:
        raise ValueError(f"fast QP: H is {h_sp.size1()}x{n}, A is {ma}x{a_sp.size2()}")
    m = n + ma
    n_tri = n * (n + 1) // 2
    budget = fast_qp_budget(n, ma) if max_iter is None else int(max_iter)
    # w: R, x, A x, x0, J, R_a, d, z, r, u (n + 1), scale; iw: active list, states.
    sz_w = n_tri + n + ma + n + 2 * n * n + 3 * n + (n + 1) + n
    lower = {(int(r), int(c)) for c in range(n) for r in h_sp.row()[h_sp.colind()[c]:
                                                                   h_sp.colind()[c + 1]]}
    h_lower_full = all((r, c) in lower for c in range(n) for r in range(c, n))
    subs = {
        "NAME": FAST_QP_NAME, "N": str(n), "MA": str(ma), "M": str(m), "N1": str(n + 1),
        "MA1": str(ma + 1), "N_TRI": str(n_tri), "N_SQ": str(n * n),
        "H_LOWER_FULL": str(int(h_lower_full)), "TOL": repr(float(FAST_QP_TOL)),
        "GI_TOL": repr(float(FAST_QP_GI_TOL)), "MAX_ITER": str(budget),
        "MAX_ITER_DOC": ("n + m_A: control.mpc.fast_qp_budget" if max_iter is None
                         else "set when rendered"),
        "SZ_W": str(sz_w), "SZ_IW": str(n + m),
        "H_SP": _sparsity_c(h_sp), "A_SP": _sparsity_c(a_sp),
        "N_ROWS": _c_array(range(n)), "MA_ROWS": _c_array(range(ma)),
        "M_ROWS": _c_array(range(m)),
        "H_COLIND": _c_array(h_sp.colind()), "H_ROW": _c_array(h_sp.row()),
        "H_NNZ": str(h_sp.nnz()), "A_COLIND": _c_array(a_sp.colind()),
        "A_ROW": _c_array(a_sp.row()), "A_NNZ": str(a_sp.nnz()),
        **_projection_tables(a_sp),
    }
    text = resources.files("scalf_casadi.control").joinpath(
        "templates", FAST_QP_TEMPLATE).read_text()
    for key, value in subs.items():
        text = text.replace(f"@{key}@", value)
    if "@" in text.split("*/", 1)[1]:
        raise ValueError("fast QP template: a placeholder was left unrendered")
    return text


def fast_qp_function(h_sp: ca.Sparsity, a_sp: ca.Sparsity,
                     compiler_options: dict[str, Any] | None = None,
                     max_iter: int | None = None) -> ca.Function:
    """The fast path as a CasADi external Function (QP in the solver's units, kN).

    ``scalf_fast_qp(h, g, a, lba, uba, lbx, ubx) -> (x, status, path, n_active, lam)``: h, a
    with the patterns given, x [n]; status 0 solved, 1 non-finite, 2 infeasible, 3 not solved,
    4 solve budget reached (x: the projected unconstrained optimum); path 0 fast path, 1 the
    active set; n_active the active constraints at the optimum; lam [n + m_A] the multipliers of
    [bounds; rows] (CasADi's sign convention, 0 on the fast path and the fallback) for
    :func:`kkt_status`. CasADi's Importer compiles the rendered source with the system C
    compiler for the virtual machine (pure C99 and libm); code generation copies the C body
    instead. ``max_iter``: see :func:`fast_qp_source`.

    Raises:
        RuntimeError: no C compiler, or compiling failed.
    """
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise RuntimeError(f"C compiler {cc!r} not found")
    opts = {"compiler": cc, "cleanup": False, "flags": ["-O2", "-fPIC"],
            "linker_flags": ["-lm"]}
    opts.update(compiler_options or {})
    with tempfile.TemporaryDirectory(prefix="scalf_fast_qp-") as tmp:
        src = Path(tmp) / f"{FAST_QP_NAME}.c"
        src.write_text(fast_qp_source(h_sp, a_sp, max_iter))
        opts.setdefault("directory", tmp + os.sep)
        importer = ca.Importer(str(src), "shell", opts)
        return ca.external(FAST_QP_NAME, importer)


def kkt_status(H, g, A, lba, uba, lbx, ubx, x, lam_a, lam_x):
    """KKT certificate of a QP solution (CasADi sign convention: lam < 0 at lower bounds).

    Works on MX/SX expressions (the conics' ``mpc_step``) and on numbers (DM: the tests and the
    bench certify the fast path's answers with the multipliers it returns). Returns 0 if
    finite, primal feasible and KKT-stationary/complementary within :data:`KKT_TOL`, else 1
    (non-finite), 2 (infeasible) or 3 (not optimal). Comparisons are written so that NaN fails them.
    """
    return _kkt_status(H, g, A, lba, uba, lbx, ubx, x, lam_a, lam_x)


def _kkt_status(H, g, A, lba, uba, lbx, ubx, x, lam_a, lam_x):
    """In-graph certificate of a QP solution (CasADi sign convention: lam < 0 at lower bounds).

    Returns an MX scalar: 0 if finite, primal feasible and KKT-stationary/complementary within
    :data:`KKT_TOL`, else 1 (non-finite), 2 (infeasible) or 3 (not optimal). Comparisons are
    written so that NaN fails them.
    """
    big = 1e6
    ax = ca.mtimes(A, x)
    finite = ca.fabs(ca.sum1(x) + ca.sum1(lam_a) + ca.sum1(lam_x)) < 1e300
    prim = ca.fmax(ca.mmax(ca.vertcat(lbx - x, x - ubx, lba - ax, ax - uba)), 0.0)
    stat_res = ca.mtimes(H, x) + g + ca.mtimes(A.T, lam_a) + lam_x
    scale = 1.0 + ca.norm_inf(g) + ca.norm_inf(ca.mtimes(H, x))
    stat = ca.norm_inf(stat_res) / scale

    def comp(lam, v, lo, hi):
        lo_gap = ca.fmin(v - lo, big)
        hi_gap = ca.fmin(hi - v, big)
        return ca.fmax(ca.mmax(ca.fmax(-lam, 0) * lo_gap), ca.mmax(ca.fmax(lam, 0) * hi_gap))

    compl = ca.fmax(comp(lam_x, x, lbx, ubx), comp(lam_a, ax, lba, uba)) / scale
    tol = KKT_TOL
    kkt_ok = ca.logic_and(stat < tol["stationarity"], compl < tol["complementarity"])
    return ca.if_else(finite,
                      ca.if_else(prim < tol["primal"],
                                 ca.if_else(kkt_ok, STATUS_OK, STATUS_NOT_OPTIMAL),
                                 STATUS_INFEASIBLE),
                      STATUS_NOT_FINITE)
