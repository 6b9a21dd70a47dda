"""The generated C MPC step against other QP solvers, on the same recorded QPs.

Every solver gets the same condensed QPs (``MpcProblem.qp_function`` at the recorded
``mpc_input``s) and answers with the whole force sequence U (6 l forces, N). Timed, one call per
QP, with the garbage collector off:

* ``fast path (C)``: ``mpc_step`` of the controller's compiled library through ctypes, the call
  the closed loop makes (QP construction and the fast path of ``control/mpc.py`` in C: the
  unconstrained optimum, our dual active set continuing from it when a constraint is violated);
* ``daqp (C)``: the same call on ``mpc_step`` built with CasADi's DAQP conic instead (the path
  before the fast path: dense set-up of DAQP and the in-graph KKT check on every call),
  compiled alone;
* ``daqp (CasADi)``: ``MpcSolver.solve_all`` with the DAQP conic on CasADi's virtual machine,
  from Python: QP construction and DAQP;
* ``qpoases (CasADi)``: the same with ``MpcProblem(solver='qpoases')``: the reference of the
  error column;
* ``proxsuite dense`` and ``osqp``: their own Python APIs on the numeric QP (built beforehand,
  outside the timing: these rows time the solver alone), scaled to kN as ``mpc_step`` does.
  proxsuite is set up anew per QP (``init`` + ``solve``, eps_abs 1e-9 kN, box constraints),
  with its default Ruiz preconditioner and without it; OSQP is set up once and updated per QP
  (``update`` + ``solve``), warm-started from the previous solution as OSQP does by default,
  with its default tolerances and with tight ones (1e-9, polished).

Speed is reported as ratios to the qpOASES row measured in the same run (this machine's speed
varies 4-5x from day to day), errors against qpOASES and against DAQP (``daqp (C)``, else
``daqp (CasADi)``). :func:`fast_path_stats` adds the share of QPs that took the fallback.
The QP sets are recorded from closed-loop runs (:data:`BENCH_SOURCES`: trot, pendulum impact) or
read from a fixture (:func:`read_qp_sets`). Figures are those of one run; nothing is stored.
"""

from __future__ import annotations

import contextlib
import gc
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from scalf_casadi.codegen.build import load_functions
from scalf_casadi.control.controller import Controller
from scalf_casadi.control.mpc import (
    FORCE_SCALE,
    STATUS_OK,
    MpcProblem,
    MpcSolver,
    fast_qp_function,
    kkt_status,
)
from scalf_casadi.model.state import MPC_INPUT, MPC_PARAMS

MEDIAN_REQUIREMENT_US = 150.0
"""The requirement on the median of the generated C MPC step at horizon 10, us."""
MEDIAN_GOAL_US = 50.0
"""The project's goal for the generated C MPC step, us."""
SPEEDUP_GOAL = 10.0
"""The project's goal: generated C this many times faster than qpOASES through CasADi."""
#: The QP fast path's required median speed-up over qpOASES (CasADi), per QP set.
SPEEDUP_REQUIRED = {"trot": 5.0, "pendulum": 2.0}
EXACT_TOL_N = 1e-6
"""The QP fast path's exactness: largest allowed |U - U_daqp|, N."""
FAST = "fast path (C)"
"""The row of the closed loop's generated C (the fast path)."""
DAQP_C = "daqp (C)"
"""The row of the generated C with CasADi's DAQP conic (the path before the fast path)."""
REFERENCE = "qpoases (CasADi)"
"""The row whose solutions the error column compares against."""
BIG = 1e20
"""Stand-in for an infinite bound (proxsuite, OSQP)."""
WARMUP = 5


@dataclass(frozen=True)
class SolverResult:
    """Timings and answers of one solver over the recorded QPs.

    Attributes:
        name: row name.
        how: what is timed.
        times_us: (n,) wall time per QP, us.
        solutions: (n, 6 l) force sequences, N (NaN where the solver failed).
        failed: QPs the solver did not report solved.
    """

    name: str
    how: str
    times_us: np.ndarray
    solutions: np.ndarray
    failed: int

    @property
    def median_us(self) -> float:
        return float(np.median(self.times_us))

    @property
    def p99_us(self) -> float:
        return float(np.percentile(self.times_us, 99))


def _timed(fn: Callable[[int], tuple[np.ndarray, bool]], n: int) -> tuple[np.ndarray, list, int]:
    for i in range(min(WARMUP, n)):
        fn(i)
    times = np.empty(n)
    sols: list[np.ndarray] = []
    failed = 0
    enabled = gc.isenabled()
    gc.disable()
    try:
        for i in range(n):
            t0 = time.perf_counter_ns()
            u, ok = fn(i)
            times[i] = (time.perf_counter_ns() - t0) * 1e-3
            sols.append(np.array(u, dtype=float).ravel() if ok else None)
            failed += not ok
    finally:
        if enabled:
            gc.enable()
    return times, sols, failed


def _result(name: str, how: str, fn, n: int, n_u: int) -> SolverResult:
    times, sols, failed = _timed(fn, n)
    arr = np.full((n, n_u), np.nan)
    for i, u in enumerate(sols):
        if u is not None:
            arr[i] = u
    return SolverResult(name, how, times, arr, failed)


class _NumericQps:
    """The recorded QPs in numbers, kN-scaled, in the forms proxsuite and OSQP take."""

    def __init__(self, problem: MpcProblem, inputs: np.ndarray, params: np.ndarray) -> None:
        qp = problem.qp_function()
        mi = ca.SX.sym("mpc_input", MPC_INPUT.size)
        mp = ca.SX.sym("mpc_params", MPC_PARAMS.size)
        H, _, A, *_ = qp(mi, mp)
        self.n, self.m = problem.n_u, problem.n_con
        # OSQP's upper triangle of P and [A; I] with the structural sparsity of the expressions
        # (never a pattern from a numeric sample, where some entries happen to be zero).
        parts = ca.Function("osqp_parts", [mi, mp],
                            [ca.triu(H), ca.vertcat(A, ca.SX.eye(self.n))])
        self.p_sp, self.a_sp = parts.sparsity_out(0), parts.sparsity_out(1)
        s = FORCE_SCALE
        clip = lambda v: np.clip(v.full().ravel() / s, -BIG, BIG)  # noqa: E731
        self.H, self.g, self.A, self.lba, self.uba, self.lbx, self.ubx = ([] for _ in range(7))
        self.Px, self.Ax = [], []
        for x in inputs:
            h, g, a, lba, uba, lbx, ubx = qp(x, params)
            self.H.append(h.full() * s * s)
            self.g.append(g.full().ravel() * s)
            self.A.append(a.full())
            for dst, v in ((self.lba, lba), (self.uba, uba), (self.lbx, lbx), (self.ubx, ubx)):
                dst.append(clip(v))
            p_nz, a_nz = parts(x, params)
            self.Px.append(np.array(p_nz.nonzeros()) * s * s)
            self.Ax.append(np.array(a_nz.nonzeros()))


def _csc(sp: ca.Sparsity, data: np.ndarray):
    from scipy import sparse

    return sparse.csc_matrix((data, np.array(sp.row()), np.array(sp.colind())),
                             shape=(sp.size1(), sp.size2()))


def bench_solvers(controller: Controller, inputs: np.ndarray, params: np.ndarray,
                  solvers: Sequence[str] | None = None) -> list[SolverResult]:
    """Time each solver on the recorded QPs.

    Args:
        controller: the built controller; its ``mpc_step`` is loaded from the compiled library
            the closed loop uses (built into ``build/`` if needed).
        inputs: (n, MPC_INPUT.size) recorded ``mpc_input``s.
        params: (MPC_PARAMS.size,) ``mpc_params``.
        solvers: rows to run (names of :data:`SOLVERS`), default all.

    Returns:
        One result per solver, in the order of :data:`SOLVERS`.
    """
    inputs = np.asarray(inputs, dtype=float).reshape(-1, MPC_INPUT.size)
    params = np.asarray(params, dtype=float).ravel()
    problem = controller.mpc.problem
    n, n_u = len(inputs), problem.n_u
    wanted = list(SOLVERS) if solvers is None else list(solvers)
    unknown = sorted(set(wanted) - set(SOLVERS))
    if unknown:
        raise ValueError(f"unknown solvers {unknown}; choose from {list(SOLVERS)}")
    results = []
    numeric = (_NumericQps(problem, inputs, params)
               if any(w in NUMERIC_SOLVERS for w in wanted) else None)
    with _quiet_stdout():  # qpOASES' banner, OSQP's polishing notes (printed from C)
        for name in SOLVERS:
            if name in wanted:
                how, fn = SOLVERS[name](controller, problem, inputs, params, numeric)
                results.append(_result(name, how, fn, n, n_u))
    return results


@contextlib.contextmanager
def _quiet_stdout():
    """Send the C-level standard output to /dev/null (Python's is flushed first)."""
    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # e.g. captured by pytest
        yield
        return
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            try:
                yield
            finally:
                sys.stdout.flush()
                os.dup2(saved, fd)
    finally:
        os.close(saved)


def _generated_c(controller, problem, inputs, params, numeric):
    mpc = load_functions("scalf_controller", controller.functions)["mpc_step"]

    def fn(i):
        _, u_all, status = mpc(inputs[i], params)
        return u_all, status[0] == STATUS_OK
    return f"mpc_step in C via ctypes (QP build + {problem.solver})", fn


def _daqp_c(controller, problem, inputs, params, numeric):
    built = MpcSolver.build(MpcProblem(problem.horizon, problem.dt, solver="daqp"))
    mpc = load_functions("scalf_mpc_daqp", [built.mpc_step])["mpc_step"]

    def fn(i):
        _, u_all, status = mpc(inputs[i], params)
        return u_all, status[0] == STATUS_OK
    return "mpc_step in C via ctypes (QP build + DAQP conic + KKT)", fn


def _casadi(solver: str):
    def make(controller, problem, inputs, params, numeric):
        built = MpcSolver.build(MpcProblem(problem.horizon, problem.dt, solver=solver))

        def fn(i):
            u_all, status = built.solve_all(inputs[i], params)
            return u_all, status == STATUS_OK
        return f"MpcSolver.solve_all, {solver} (QP build + solve)", fn
    return make


def _proxsuite(precondition: bool):
    def make(controller, problem, inputs, params, numeric):
        import proxsuite

        q = numeric
        qp = proxsuite.proxqp.dense.QP(q.n, 0, q.m, True)  # True: box constraints
        qp.settings.eps_abs, qp.settings.eps_rel, qp.settings.verbose = 1e-9, 0.0, False
        solved = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED

        def fn(i):
            qp.init(q.H[i], q.g[i], None, None, q.A[i], q.lba[i], q.uba[i], q.lbx[i], q.ubx[i],
                    compute_preconditioner=precondition)
            qp.solve()
            return qp.results.x * FORCE_SCALE, qp.results.info.status == solved
        what = "" if precondition else ", no preconditioner"
        return f"init + solve, eps_abs 1e-9 kN{what} (solver only)", fn
    return make


def _osqp(tight: bool):
    def make(controller, problem, inputs, params, numeric):
        import osqp

        q = numeric
        settings = dict(verbose=False)
        if tight:
            settings.update(eps_abs=1e-9, eps_rel=1e-9, polishing=True, max_iter=100000)
        solver = osqp.OSQP()
        inf = lambda v: np.where(v >= BIG, np.inf, np.where(v <= -BIG, -np.inf, v))  # noqa: E731
        lows = [inf(np.concatenate([q.lba[i], q.lbx[i]])) for i in range(len(q.g))]
        highs = [inf(np.concatenate([q.uba[i], q.ubx[i]])) for i in range(len(q.g))]
        solver.setup(_csc(q.p_sp, q.Px[0]), q.g[0], _csc(q.a_sp, q.Ax[0]), lows[0], highs[0],
                     **settings)
        solved = osqp.SolverStatus.OSQP_SOLVED if hasattr(osqp, "SolverStatus") else 1

        def fn(i):
            solver.update(q=q.g[i], l=lows[i], u=highs[i], Px=q.Px[i], Ax=q.Ax[i])
            res = solver.solve(raise_error=False)
            return res.x * FORCE_SCALE, res.info.status_val == solved
        tol = "eps 1e-9, polished" if tight else "default eps 1e-3"
        return f"update + solve, {tol}, warm start (solver only)", fn
    return make


SOLVERS: dict[str, Callable] = {
    FAST: _generated_c,
    DAQP_C: _daqp_c,
    "daqp (CasADi)": _casadi("daqp"),
    REFERENCE: _casadi("qpoases"),
    "proxsuite dense": _proxsuite(True),
    "proxsuite no-precond": _proxsuite(False),
    "osqp": _osqp(False),
    "osqp tight": _osqp(True),
}
"""Rows of the benchmark: name -> maker(controller, problem, inputs, params, numeric QPs)."""
NUMERIC_SOLVERS = ("proxsuite dense", "proxsuite no-precond", "osqp", "osqp tight")
"""Rows that take the numeric QP (built beforehand, outside the timing)."""


def max_errors(results: list[SolverResult], reference: str = REFERENCE) -> dict[str, float]:
    """Largest |U - U_ref| over the QPs both solved, N, per solver (default reference: qpOASES;
    NaN where the reference row is absent)."""
    ref = next((r for r in results if r.name == reference), None)
    if ref is None:
        return {r.name: float("nan") for r in results}
    out = {}
    for r in results:
        diff = np.abs(r.solutions - ref.solutions)
        ok = ~np.isnan(diff).any(axis=1)
        out[r.name] = float(diff[ok].max()) if ok.any() else float("nan")
    return out


def daqp_reference(results: list[SolverResult]) -> str:
    """The DAQP row the exactness of the fast path is judged against."""
    names = [r.name for r in results]
    return DAQP_C if DAQP_C in names else "daqp (CasADi)"


def _speedup(ref: SolverResult | None, r: SolverResult, p99: bool = False) -> str:
    if ref is None:
        return "n/a"
    return (f"{ref.p99_us / r.p99_us:.2f}" if p99 else f"{ref.median_us / r.median_us:.2f}")


TABLE_HEADER = ("solver", "what is timed", "median us", "p99 us", "x qpOASES median",
                "x qpOASES p99", "max err N", "err vs DAQP N", "failed")
"""Columns of :func:`table_rows` (speed-ups: qpOASES time / this row's, same run)."""


def table_rows(results: list[SolverResult]) -> list[tuple[str, ...]]:
    """Rows of :data:`TABLE_HEADER` for printing (errors: max |U - U_ref|, N)."""
    errs = max_errors(results)
    dref = daqp_reference(results)
    errs_d = max_errors(results, dref)
    ref = next((r for r in results if r.name == REFERENCE), None)
    rows = []
    for r in results:
        rows.append((r.name, r.how, f"{r.median_us:.1f}", f"{r.p99_us:.1f}", _speedup(ref, r),
                     _speedup(ref, r, p99=True),
                     "reference" if r.name == REFERENCE else f"{errs[r.name]:.2g}",
                     "reference" if r.name == dref else f"{errs_d[r.name]:.2g}",
                     str(r.failed)))
    return rows


def verdict_lines(results: list[SolverResult], qp_set: str | None = None) -> list[str]:
    """The issues' and the project's targets against the measured figures.

    Args:
        results: the rows of one QP set.
        qp_set: its name; ``trot`` and ``pendulum`` have the speed-ups of
            :data:`SPEEDUP_REQUIRED`.
    """
    by = {r.name: r for r in results}
    c = by.get(FAST)
    if c is None:
        return []
    ok = lambda b: "ok" if b else "MISSED"  # noqa: E731
    lines = [f"{FAST} median {c.median_us:.1f} us: requirement <= {MEDIAN_REQUIREMENT_US:.0f}"
             f" us {ok(c.median_us <= MEDIAN_REQUIREMENT_US)}, goal <= {MEDIAN_GOAL_US:.0f} us "
             f"{ok(c.median_us <= MEDIAN_GOAL_US)}"]
    if REFERENCE in by:
        sp = by[REFERENCE].median_us / c.median_us
        need = SPEEDUP_REQUIRED.get(qp_set or "")
        req = f"required {need:g}x {ok(sp >= need)}, " if need else ""
        lines.append(f"{FAST} vs {REFERENCE}: {sp:.1f}x faster (median), {req}goal "
                     f"{SPEEDUP_GOAL:.0f}x {ok(sp >= SPEEDUP_GOAL)}")
    dref = daqp_reference(results)
    if dref in by:
        err = max_errors(results, dref)[FAST]
        lines.append(f"{FAST} vs {dref}: {by[dref].median_us / c.median_us:.1f}x faster "
                     f"(median), max |dU| {err:.2g} N: required <= {EXACT_TOL_N:g} N "
                     f"{ok(err <= EXACT_TOL_N)}")
    return lines


# --------------------------------------------------------------------------------------------
# Recorded QP sets (trot, pendulum, ...): recorded from closed-loop runs, or read from a fixture


@dataclass(frozen=True)
class QpSource:
    """Where a set of QPs is recorded from.

    Attributes:
        scenario: scenario name (``scenarios/<name>.toml``).
        overrides: ``KEY=VALUE`` overrides (e.g. the duration).
        t_start: first controller time kept, s (e.g. just before an impact).
    """

    scenario: str
    overrides: tuple[str, ...] = ()
    t_start: float = 0.0


@dataclass(frozen=True)
class QpSet:
    """Recorded MPC inputs of one run (the QPs are ``mpc_qp`` at them).

    Attributes:
        name: label of the set (its scenario).
        inputs: (n, MPC_INPUT.size) ``mpc_input`` of every kept solve.
        times: (n,) controller time of each, s.
        params: (MPC_PARAMS.size,) ``mpc_params`` of the run.
    """

    name: str
    inputs: np.ndarray
    times: np.ndarray
    params: np.ndarray

    def __len__(self) -> int:
        return len(self.inputs)


#: ``scalf bench --solvers``: the trot QPs (no active constraint on recorded runs) and the
#: pendulum QPs (an impact: about a third with active friction or force constraints).
BENCH_SOURCES: dict[str, QpSource] = {
    "trot": QpSource("trot-forward", ("duration=4.0",)),
    "pendulum": QpSource("pendulum", ("duration=11.5",), t_start=7.9),
}
#: The fixture of ``tests/codegen/data/mpc_qps.txt`` (``scripts/record_qp_fixture.py``).
FIXTURE_SOURCES: dict[str, QpSource] = {
    "trot-forward": QpSource("trot-forward", ("duration=3.0",)),
    "turn": QpSource("turn", ("duration=3.0",)),
    "payload": QpSource("payload", ("duration=12.0",), t_start=9.8),
    "pendulum": QpSource("pendulum", ("duration=11.5",), t_start=7.9),
}


def record_qp_set(name: str, source: QpSource, backend: str | None = None) -> QpSet:
    """Run ``source`` in closed loop and keep the MPC inputs from ``t_start`` on.

    Raises:
        RuntimeError: the run fell or kept no solve.
    """
    from scalf_casadi.config import load_scenario
    from scalf_casadi.sim.record import record_mpc_inputs

    cfg = load_scenario(source.scenario, list(source.overrides))
    rec = record_mpc_inputs(cfg, backend=backend)
    keep = rec.times >= source.t_start
    if rec.fell or not keep.any():
        raise RuntimeError(f"recording {source.scenario}: "
                           f"{'the run fell' if rec.fell else 'no MPC solve kept'}")
    return QpSet(name, rec.inputs[keep], rec.times[keep], rec.params)


def write_qp_sets(path, sets: Sequence[QpSet], header: Sequence[str] = ()) -> None:
    """Write QP sets as text: ``params NAME v...`` once per set, then ``qp NAME t v...`` lines
    (``%.17g``: read back bit for bit)."""
    lines = [f"# {h}" for h in header]
    lines += [f"# params NAME: {MPC_PARAMS.size} values of mpc_params (layout MPC_PARAMS); "
              f"qp NAME t: controller time, s, then {MPC_INPUT.size} values of mpc_input "
              "(layout MPC_INPUT)"]
    fmt = lambda v: " ".join(f"{float(x):.17g}" for x in v)  # noqa: E731
    for s in sets:
        lines.append(f"params {s.name} {fmt(s.params)}")
        lines += [f"qp {s.name} {t:.17g} {fmt(x)}" for t, x in zip(s.times, s.inputs)]
    Path(path).write_text("\n".join(lines) + "\n")


def read_qp_sets(path) -> dict[str, QpSet]:
    """The QP sets of a file written by :func:`write_qp_sets`, by name, in file order."""
    params: dict[str, np.ndarray] = {}
    rows: dict[str, list[tuple[float, np.ndarray]]] = {}
    for line in Path(path).read_text().splitlines():
        tok = line.split("#", 1)[0].split()
        if not tok:
            continue
        if tok[0] == "params":
            params[tok[1]] = np.array(tok[2:], dtype=float)
        elif tok[0] == "qp":
            rows.setdefault(tok[1], []).append((float(tok[2]), np.array(tok[3:], dtype=float)))
        else:
            raise ValueError(f"{path}: unknown line kind {tok[0]!r}")
    out = {}
    for name, r in rows.items():
        inputs = np.array([x for _, x in r]).reshape(-1, MPC_INPUT.size)
        if params[name].size != MPC_PARAMS.size:
            raise ValueError(f"{path}: params of {name} has {params[name].size} values")
        out[name] = QpSet(name, inputs, np.array([t for t, _ in r]), params[name])
    return out


@dataclass(frozen=True)
class FastPathStats:
    """What the fast path did on each QP of a set (evaluated on the numeric QP, kN).

    Attributes:
        path: (n,) 0 unconstrained optimum returned, 1 the active-set fallback.
        n_active: (n,) active constraints at the optimum.
        status: (n,) the fast path's status (0 solved).
        max_violation: (n,) largest violation of a bound or friction row by the unconstrained
            optimum -H^-1 g, kN (computed in numpy; <= 0: feasible).
        kkt: (n,) :func:`~scalf_casadi.control.mpc.kkt_status` of the fast path's answer and
            multipliers (0: certified optimal within ``KKT_TOL``).
    """

    path: np.ndarray
    n_active: np.ndarray
    status: np.ndarray
    max_violation: np.ndarray
    kkt: np.ndarray

    @property
    def fallback_share(self) -> float:
        return float(np.mean(self.path)) if len(self.path) else float("nan")


def fast_path_stats(problem: MpcProblem, qps: QpSet) -> FastPathStats:
    """Run the fast path's external on every QP of ``qps``, certify each answer (KKT, with the
    multipliers it returns) and check the unconstrained optimum independently (numpy)."""
    qp = problem.qp_function()
    fast = fast_qp_function(qp.sparsity_out("H"), qp.sparsity_out("A"))
    s = FORCE_SCALE
    n = problem.n_u
    path, nact, status, viol, kkt = [], [], [], [], []
    for x in qps.inputs:
        H, g, A, lba, uba, lbx, ubx = qp(x, qps.params)
        Hs, gs = H * (s * s), g * s
        b = [v / s for v in (lba, uba, lbx, ubx)]
        u, st, p, na, lam = fast(Hs, gs, A, *b)
        kkt.append(int(kkt_status(Hs, gs, A, *b, u, lam[n:], lam[:n])))
        path.append(int(p))
        nact.append(int(na))
        status.append(int(st))
        xu = -np.linalg.solve(Hs.full(), gs.full().ravel())
        ax = A.full() @ xu
        lba_, uba_, lbx_, ubx_ = (v.full().ravel() for v in b)
        with np.errstate(invalid="ignore"):
            viol.append(float(np.max(np.concatenate([lbx_ - xu, xu - ubx_, lba_ - ax,
                                                     ax - uba_]))))
    return FastPathStats(np.array(path), np.array(nact), np.array(status), np.array(viol),
                         np.array(kkt))


def random_mpc_qps(count: int, h_sp: ca.Sparsity, a_sp: ca.Sparsity, mu: float, fz_max: float,
                   seed: int = 0) -> list[dict[str, np.ndarray]]:
    """Random feasible QPs of the MPC's shape, in the solver's units (kN).

    H: random SPD (eigenvalues 10^U(-1, 2), random orthonormal eigenvectors); A: the MPC's
    friction rows (+-F_x - mu F_z <= 0, +-F_y - mu F_z <= 0 per foot, in the order of
    :meth:`MpcProblem.qp_function`), 0 <= F_z <= fz_max; g = -H x_t with a target x_t whose
    F_z are U(-0.2, 1.3) fz_max and tangential forces U(0, 2 mu) |F_z| of random sign, so the
    unconstrained optimum leaves the pyramids and the F_z bounds on some feet. Feasible:
    F = 0 satisfies every constraint.

    Args:
        count: number of QPs.
        h_sp, a_sp: the patterns of ``mpc_qp``'s H (n x n) and A (8 l x n).
        mu: friction coefficient.
        fz_max: F_z bound, kN.
        seed: random seed.

    Returns:
        Per QP the nonzeros of h and a (CasADi's column-major order) and the vectors g, lba,
        uba, lbx, ubx, keyed by the conic's input names.
    """
    rng = np.random.default_rng(seed)
    n, ma = h_sp.size1(), a_sp.size1()
    A = ca.DM(a_sp, 0)
    row = 0
    for c in range(0, n, 3):
        for axis in (0, 1):
            for sign in (1.0, -1.0):
                A[row, c + axis], A[row, c + 2] = sign, -mu
                row += 1
    if row != ma or A.sparsity() != a_sp:
        raise ValueError("random_mpc_qps: a_sp is not the MPC's friction-row pattern")
    a_nz = np.array(A.nonzeros())
    lbx = np.tile([-np.inf, -np.inf, 0.0], n // 3)
    ubx = np.tile([np.inf, np.inf, fz_max], n // 3)
    out = []
    for _ in range(count):
        q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        H = (q * 10.0 ** rng.uniform(-1, 2, size=n)) @ q.T
        H = (H + H.T) / 2
        fz = rng.uniform(-0.2, 1.3, size=n // 3) * fz_max
        tang = rng.uniform(0.0, 2.0 * mu, size=(n // 3, 2)) * rng.choice([-1, 1], (n // 3, 2))
        x_t = np.column_stack([tang * np.abs(fz)[:, None], fz]).ravel()
        out.append({"h": np.array(ca.project(ca.DM(H), h_sp).nonzeros()), "g": -H @ x_t,
                    "a": a_nz, "lba": -np.inf * np.ones(ma), "uba": np.zeros(ma),
                    "lbx": lbx, "ubx": ubx})
    return out
