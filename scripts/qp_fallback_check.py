"""Check the MPC's own QP solver (fast path + dual active set) against DAQP and qpOASES.

Usage: ``PYTHONPATH=$PWD python scripts/qp_fallback_check.py [--random 1000] [--reps 7]
[--no-record]`` (a few minutes: two short closed-loop runs record the pushes, then every QP is
solved by four solvers).

The QPs, all in the solver's units (kN) and of the MPC's shape (horizon 10: 60 forces, 80
friction rows, F_z bounds):

* recorded: the fixture ``tests/codegen/data/mpc_qps.txt`` (trot-forward, turn, payload,
  pendulum) and, unless ``--no-record``, two pushes recorded here from closed-loop runs (the
  pendulum's front impact, and a 100 kg bob from the left);
* random: ``--random`` QPs with a random SPD H (eigenvalues 10^U(-1, 2), random eigenvectors),
  the MPC's A structure (mu and fz_max of the recorded runs) and a g whose unconstrained optimum
  leaves the pyramids and the F_z bounds on some feet (feasible: F = 0 satisfies every
  constraint).

Prints, per QP set and over all: the number of QPs and of constrained ones (the unconstrained
optimum violates a constraint: the active-set fallback runs), max |x - x_daqp| and
|x - x_qpoases| in N (tolerance 1e-6 N), the KKT certificate of our answers
(``control.mpc.kkt_status`` on the multipliers returned), QPs that hit the solve budget at the
default and at smaller budgets (columns @B), and what the budget fallback (the projection)
would cost on the constrained QPs; then the fallback's time: the median over the constrained QPs of
each solver's time (the minimum of ``--reps`` calls per QP, interleaved), all compiled C at -O2
called through ctypes from the same loop (the same ~1 us call overhead on each):

* ours: the rendered ``control/templates/fast_qp.c.in``;
* DAQP, the yardstick: the fast path as it was before this solver (template of commit
  ``1cbac5e``, read from git; the same Cholesky and unconstrained test, then DAQP's internals
  handed the factor), linked with the casadi wheel's ``libdaqpstat.a`` (x86_64 only);
* DAQP conic: CasADi's ``daqp`` conic generated to C (dense set-up on every call), for context.

and the ratio ours / DAQP (target <= 1.5). Timings vary between machines and days: only the
ratio, measured in one run, means something.
"""

from __future__ import annotations

import argparse
import ctypes
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from scalf_casadi.codegen.bench import (
    FIXTURE_SOURCES,
    QpSet,
    QpSource,
    random_mpc_qps,
    read_qp_sets,
    record_qp_set,
)
from scalf_casadi.codegen.build import CASADI_DIR
from scalf_casadi.config import REPO_ROOT, load_scenario
from scalf_casadi.control.mpc import (
    FAST_QP_NAME,
    FAST_QP_TOL,
    FORCE_SCALE,
    SOLVER_OPTIONS,
    STATUS_BUDGET,
    STATUS_OK,
    MpcProblem,
    _c_array,
    _sparsity_c,
    fast_qp_budget,
    fast_qp_source,
    kkt_status,
)
from scalf_casadi.model.state import MPC_PARAMS

FIXTURE = REPO_ROOT / "tests" / "codegen" / "data" / "mpc_qps.txt"
TOL_N = 1e-6
"""Largest |x - x_reference| accepted, N."""
RATIO_TARGET = 1.5
"""Largest median fallback time of ours over DAQP's."""
DAQP_COMMIT = "1cbac5e"
"""The commit whose fast-path template linked DAQP (the timing yardstick)."""
PUSH_SOURCES: dict[str, QpSource] = {
    "push-front": QpSource("pendulum", ("duration=16.5",), t_start=13.9),
    "push-100kg": QpSource("pendulum", ("duration=11.5", "pendulum.mass=100.0"), t_start=7.9),
}
NAMES_IN = ("h", "g", "a", "lba", "uba", "lbx", "ubx")


# -------------------------------------------------------------------------------------------
# QPs as numpy arrays (nonzeros of h and a in CasADi's column-major order), kN


def recorded_qps(sets: dict[str, QpSet], sources: dict[str, QpSource]) -> dict[str, list]:
    out = {}
    for name, qps in sets.items():
        cfg = load_scenario(sources[name].scenario, list(sources[name].overrides))
        qp = MpcProblem.from_config(cfg.controller.mpc).qp_function()
        s = FORCE_SCALE
        rows = []
        for x in qps.inputs:
            H, g, A, lba, uba, lbx, ubx = qp(x, qps.params)
            rows.append({"h": np.array(H.nonzeros()) * s * s, "g": g.full().ravel() * s,
                         "a": np.array(A.nonzeros()), "lba": lba.full().ravel() / s,
                         "uba": uba.full().ravel() / s, "lbx": lbx.full().ravel() / s,
                         "ubx": ubx.full().ravel() / s})
        out[name] = rows
    return out


def unconstrained_violation(qp: dict, h_sp, a_sp) -> float:
    H = ca.DM(h_sp, qp["h"]).full()
    A = ca.DM(a_sp, qp["a"]).full()
    x = -np.linalg.solve(H, qp["g"])
    ax = A @ x
    with np.errstate(invalid="ignore"):
        return float(np.max(np.concatenate([qp["lbx"] - x, x - qp["ubx"], qp["lba"] - ax,
                                            ax - qp["uba"]])))


# -------------------------------------------------------------------------------------------
# Compiled C through ctypes


def _compile(src: Path, link: list[str]) -> Path:
    lib = src.with_suffix(".so")
    cmd = ["gcc", "-O2", "-fPIC", "-shared", str(src), "-o", str(lib), *link]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return lib


class CFunction:
    """A CasADi-style C function (``f(arg, res, iw, w, mem)``) of a shared library."""

    def __init__(self, lib: Path, name: str, in_sizes: list[int], out_sizes: list[int]):
        self._lib = ctypes.CDLL(str(lib))
        self.f = getattr(self._lib, name)
        ll = ctypes.c_longlong
        sz = [ll() for _ in range(4)]
        getattr(self._lib, f"{name}_work")(*[ctypes.byref(v) for v in sz])
        n_arg, n_res, n_iw, n_w = (max(int(v.value), 1) for v in sz)
        self.iw = (ll * n_iw)()
        self.w = (ctypes.c_double * n_w)()
        checkout = getattr(self._lib, f"{name}_checkout", None)
        self.mem = int(checkout()) if checkout is not None else 0
        self.n_arg, self.n_res = max(n_arg, len(in_sizes)), max(n_res, len(out_sizes))
        self.out_sizes = out_sizes

    def bind(self, inputs: list[np.ndarray | None]):
        """Argument and result arrays of one call (kept alive with it)."""
        dp = ctypes.POINTER(ctypes.c_double)
        ins = [None if v is None else np.ascontiguousarray(v, dtype=float) for v in inputs]
        outs = [np.zeros(max(s, 1)) for s in self.out_sizes]
        arg = (dp * self.n_arg)(*[v.ctypes.data_as(dp) if v is not None else dp()
                                  for v in ins])
        res = (dp * self.n_res)(*[v.ctypes.data_as(dp) for v in outs])
        return arg, res, ins, outs

    def call(self, bound) -> list[np.ndarray]:
        arg, res, _, outs = bound
        self.f(arg, res, self.iw, self.w, self.mem)
        return outs


def _old_daqp_template(h_sp, a_sp) -> str:
    text = subprocess.run(["git", "-C", str(REPO_ROOT), "show",
                           f"{DAQP_COMMIT}:scalf_casadi/control/templates/fast_qp.c.in"],
                          check=True, capture_output=True, text=True).stdout
    n, ma = h_sp.size2(), a_sp.size1()
    m, n_tri, n_l = n + ma, n * (n + 1) // 2, (n + 1) * (n + 2) // 2
    lower = {(int(r), int(c)) for c in range(n)
             for r in h_sp.row()[h_sp.colind()[c]:h_sp.colind()[c + 1]]}
    subs = {"NAME": "daqp_fast_qp", "N": n, "MA": ma, "M": m, "N1": n + 1, "N_TRI": n_tri,
            "N_MA": n * ma, "H_LOWER_FULL": int(all((r, c) in lower for c in range(n)
                                                      for r in range(c, n))),
            "TOL": repr(float(FAST_QP_TOL)), "SZ_IW": m + n + 1,
            "SZ_W": n_tri + n + ma + n * ma + 5 * m + n + 5 * (n + 1) + 2 * n + n_l,
            "H_SP": _sparsity_c(h_sp), "A_SP": _sparsity_c(a_sp), "N_ROWS": _c_array(range(n)),
            "MA_ROWS": _c_array(range(ma)), "M_ROWS": _c_array(range(m)),
            "H_COLIND": _c_array(h_sp.colind()), "H_ROW": _c_array(h_sp.row()),
            "H_NNZ": h_sp.nnz(), "A_COLIND": _c_array(a_sp.colind()),
            "A_ROW": _c_array(a_sp.row()), "A_NNZ": a_sp.nnz()}
    for key, value in subs.items():
        text = text.replace(f"@{key}@", str(value))
    return text


def build_solvers(h_sp, a_sp, tmp: Path, budgets: list[int]) -> dict[str, CFunction]:
    n, ma = h_sp.size1(), a_sp.size1()
    io_in = [h_sp.nnz(), n, a_sp.nnz(), ma, ma, n, n]
    io_out = [n, 1, 1, 1, n + ma]
    daqp_link = [f"-I{CASADI_DIR / 'include'}", f"-L{CASADI_DIR}", "-l:libdaqpstat.a", "-lm"]
    out = {}
    for b in [None, 0, *budgets]:
        src = tmp / f"ours_{b}.c"
        src.write_text(fast_qp_source(h_sp, a_sp, b))
        out["ours" if b is None else f"ours@{b}"] = CFunction(
            _compile(src, ["-lm"]), FAST_QP_NAME, io_in, io_out)
    src = tmp / "daqp_fast_qp.c"
    src.write_text(_old_daqp_template(h_sp, a_sp))
    out["daqp"] = CFunction(_compile(src, daqp_link), "daqp_fast_qp", io_in, io_out)
    conic = ca.conic("daqp_conic", "daqp", {"h": h_sp, "a": a_sp}, SOLVER_OPTIONS["daqp"])
    gen = ca.CodeGenerator("daqp_conic.c", {"casadi_real": "double",
                                            "casadi_int": "long long int"})
    gen.add(conic)
    gen.generate(str(tmp) + "/")
    out["daqp conic"] = CFunction(_compile(tmp / "daqp_conic.c", daqp_link), "daqp_conic",
                                  [*io_in, n, n, ma, 0, 0], [n, 1, ma, n, 0, 0])
    return out


def _conic_inputs(qp: dict, n: int, ma: int) -> list:
    return [qp[k] for k in NAMES_IN] + [np.zeros(n), np.zeros(n), np.zeros(ma), None, None]


# -------------------------------------------------------------------------------------------


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, default=1000, help="random QPs (default 1000)")
    ap.add_argument("--reps", type=int, default=7, help="timed calls per QP and solver")
    ap.add_argument("--no-record", action="store_true",
                    help="skip recording the pushes (the fixture's sets only)")
    ap.add_argument("--budgets", default="4,8,16,32,64",
                    help="smaller solve budgets to report QPs reaching (comma separated)")
    args = ap.parse_args()
    budgets = [int(b) for b in args.budgets.split(",") if b]

    sets = read_qp_sets(FIXTURE)
    sources = dict(FIXTURE_SOURCES)
    if not args.no_record:
        for name, src in PUSH_SOURCES.items():
            t0 = time.perf_counter()
            sets[name] = record_qp_set(name, src)
            sources[name] = src
            print(f"recorded {name}: {len(sets[name])} QPs ({src.scenario} "
                  f"{' '.join(src.overrides)}, t >= {src.t_start:g} s) in "
                  f"{time.perf_counter() - t0:.0f} s")
    groups = recorded_qps(sets, sources)
    pb = MpcProblem.from_config(load_scenario("trot-forward").controller.mpc)
    qpf = pb.qp_function()
    h_sp, a_sp = qpf.sparsity_out("H"), qpf.sparsity_out("A")
    n, ma = h_sp.size1(), a_sp.size1()
    par = MPC_PARAMS.unpack(sets["trot-forward"].params)
    groups["random"] = random_mpc_qps(args.random, h_sp, a_sp, float(par["mu"][0]),
                                  float(par["fz_max"][0]) / FORCE_SCALE)

    with tempfile.TemporaryDirectory(prefix="qp_fallback_check-") as tmp:
        solvers = build_solvers(h_sp, a_sp, Path(tmp), budgets)
        qpoases = ca.conic("qpoases", "qpoases", {"h": h_sp, "a": a_sp},
                           SOLVER_OPTIONS["qpoases"])
        print(f"QP: n = {n}, {ma} rows; default solve budget {fast_qp_budget(n, ma)}; "
              f"tolerance {TOL_N:g} N")
        head = (f"{'set':<13} {'QPs':>5} {'constr.':>7} {'max active':>10} "
                f"{'|x-x_daqp| N':>13} {'|x-x_qpoases| N':>15} {'KKT fail':>8} "
                + " ".join(f"{'@' + str(b):>5}" for b in budgets))
        print(head)
        t_ours, t_daqp, t_conic = [], [], []
        by_kind: dict[str, list[tuple[float, float]]] = {"recorded": [], "random": []}
        lost = {"recorded": [], "random": []}  # the projection's share of the cost decrease
        dev = {"recorded": [], "random": []}   # max |x_projected - x|, N
        worst = {"daqp": 0.0, "qpoases": 0.0}
        all_ok = True
        for name, qps in groups.items():
            e_d = e_q = 0.0
            n_con = n_kkt = max_act = 0
            over = dict.fromkeys(budgets, 0)
            for qp in qps:
                ins = [qp[k] for k in NAMES_IN]
                x, st, path, na, lam = solvers["ours"].call(solvers["ours"].bind(ins))
                constrained = unconstrained_violation(qp, h_sp, a_sp) > FAST_QP_TOL
                if int(st[0]) != STATUS_OK or int(path[0]) != int(constrained):
                    all_ok = False
                    print(f"  {name}: status {int(st[0])}, path {int(path[0])}, "
                          f"constrained {constrained}")
                dm = [ca.DM(h_sp, qp["h"]), qp["g"], ca.DM(a_sp, qp["a"]),
                      *[qp[k] for k in NAMES_IN[3:]]]
                n_kkt += int(kkt_status(*dm, x, lam[n:], lam[:n])) != STATUS_OK
                xd = solvers["daqp conic"].call(solvers["daqp conic"].bind(
                    _conic_inputs(qp, n, ma)))[0]
                xq = qpoases(**dict(zip(NAMES_IN, dm)))["x"].full().ravel()
                e_d = max(e_d, float(np.abs(x - xd).max()) * FORCE_SCALE)
                e_q = max(e_q, float(np.abs(x - xq).max()) * FORCE_SCALE)
                if not constrained:
                    continue
                n_con += 1
                max_act = max(max_act, int(na[0]))
                proj = solvers["ours@0"].call(solvers["ours@0"].bind(ins))[0]
                H = ca.DM(h_sp, qp["h"]).full()
                cost = lambda v: 0.5 * v @ H @ v + qp["g"] @ v  # noqa: E731
                kind = "random" if name == "random" else "recorded"
                lost[kind].append((cost(proj) - cost(x)) / (0.0 - cost(x)))
                dev[kind].append(float(np.abs(proj - x).max()) * FORCE_SCALE)
                for b in budgets:
                    f = solvers[f"ours@{b}"]
                    over[b] += int(f.call(f.bind(ins))[1][0]) == STATUS_BUDGET
                bound = [(solvers[k], solvers[k].bind(v)) for k, v in
                         (("ours", ins), ("daqp", ins),
                          ("daqp conic", _conic_inputs(qp, n, ma)))]
                best = [np.inf] * 3
                for _ in range(args.reps):
                    for i, (f, b) in enumerate(bound):
                        t0 = time.perf_counter_ns()
                        f.call(b)
                        best[i] = min(best[i], time.perf_counter_ns() - t0)
                t_ours.append(best[0])
                t_daqp.append(best[1])
                t_conic.append(best[2])
                by_kind["random" if name == "random" else "recorded"].append(best[:2])
            worst["daqp"] = max(worst["daqp"], e_d)
            worst["qpoases"] = max(worst["qpoases"], e_q)
            all_ok &= n_kkt == 0
            print(f"{name:<13} {len(qps):>5} {n_con:>7} {max_act:>10} {e_d:>13.2e} {e_q:>15.2e} "
                  f"{n_kkt:>8} " + " ".join(f"{over[b]:>5}" for b in budgets))
    total = sum(len(q) for q in groups.values())
    print(f"all: {total} QPs, {len(t_ours)} constrained; max |x - x_daqp| = "
          f"{worst['daqp']:.2e} N, max |x - x_qpoases| = {worst['qpoases']:.2e} N "
          f"(tolerance {TOL_N:g} N)")
    mo, md, mc = (float(np.median(t)) / 1e3 for t in (t_ours, t_daqp, t_conic))
    ratio = mo / md
    print(f"fallback time, median over the {len(t_ours)} constrained QPs (min of {args.reps} "
          f"calls each, -O2): ours {mo:.1f} us, DAQP (fast path + DAQP) {md:.1f} us, "
          f"CasADi's DAQP conic {mc:.1f} us; ours / DAQP = {ratio:.2f} (target <= "
          f"{RATIO_TARGET:g}), median of per-QP ratios "
          f"{float(np.median(np.array(t_ours) / np.array(t_daqp))):.2f}; max ours "
          f"{max(t_ours) / 1e3:.1f} us, DAQP {max(t_daqp) / 1e3:.1f} us")
    for kind, times in by_kind.items():
        if times:
            tt = np.array(times, dtype=float) / 1e3
            print(f"  {kind} constrained QPs ({len(tt)}): ours {np.median(tt[:, 0]):.1f} us, "
                  f"DAQP {np.median(tt[:, 1]):.1f} us, ratio "
                  f"{np.median(tt[:, 0]) / np.median(tt[:, 1]):.2f}")
    for kind in lost:
        if lost[kind]:
            print(f"  budget fallback (projected unconstrained optimum) on the {kind} constrained "
                  f"QPs: share of the optimal cost decrease (from F = 0) lost median "
                  f"{np.median(lost[kind]):.3f}, max {np.max(lost[kind]):.3f}; max |F - F_opt| "
                  f"median {np.median(dev[kind]):.0f} N, max {np.max(dev[kind]):.0f} N")
    ok = all_ok and max(worst.values()) <= TOL_N and ratio <= RATIO_TARGET
    print("PASS" if ok else "FAIL")


if __name__ == "__main__":
    main()
