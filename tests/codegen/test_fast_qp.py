"""The MPC's own exact QP solver (fast path + dual active set): the same answer as DAQP and
qpOASES on recorded and random constrained QPs, the active set taken exactly when the
unconstrained optimum violates a constraint, the solve budget's projected fallback, no
allocation and no library, one C source.

The recorded QPs are ``data/mpc_qps.txt`` (``scripts/record_qp_fixture.py``: trot-forward, turn,
payload after the load, pendulum after the first impact; every payload / pendulum QP with an
active constraint up to a cap, and unconstrained ones spread over each run).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from scalf_casadi.codegen.bench import (
    FIXTURE_SOURCES,
    fast_path_stats,
    random_mpc_qps,
    read_qp_sets,
)
from scalf_casadi.codegen.build import generate_c, solver_link_flags
from scalf_casadi.config import load_scenario
from scalf_casadi.control.mpc import (
    FAST,
    FAST_QP_NAME,
    FAST_QP_TOL,
    FORCE_SCALE,
    SOLVER_OPTIONS,
    STATUS_BUDGET,
    STATUS_INFEASIBLE,
    STATUS_NOT_FINITE,
    STATUS_NOT_OPTIMAL,
    STATUS_OK,
    MpcProblem,
    MpcSolver,
    fast_qp_budget,
    fast_qp_function,
    fast_qp_source,
    kkt_status,
)

FIXTURE = Path(__file__).parent / "data" / "mpc_qps.txt"
TOL_N = 1e-6
"""Largest |U_fast - U_other| on every QP, N (forces ~1 kN)."""
BODY_START = f"/* {FAST_QP_NAME}: exact QP"
BODY_END = "if (res[3]) res[3][0] = n_active;"


@pytest.fixture(scope="module")
def qp_sets():
    return read_qp_sets(FIXTURE)


@cache
def _problem(scenario: str) -> MpcProblem:
    return MpcProblem.from_config(load_scenario(scenario).controller.mpc)


@cache
def _solver(horizon: int, dt: float, solver: str) -> MpcSolver:
    return MpcSolver.build(MpcProblem(horizon, dt, solver=solver))


def _solutions(name, qps, solver):
    pb = _problem(FIXTURE_SOURCES[name].scenario)
    built = _solver(pb.horizon, pb.dt, solver)
    out = [built.solve_all(x, qps.params) for x in qps.inputs]
    assert all(status == STATUS_OK for _, status in out), (name, solver)
    return np.array([u for u, _ in out])


def test_the_fixture_holds_trot_and_active_constraint_qps(qp_sets):
    assert list(qp_sets) == list(FIXTURE_SOURCES)
    active = {}
    for name, qps in qp_sets.items():
        stats = fast_path_stats(_problem(FIXTURE_SOURCES[name].scenario), qps)
        active[name] = (int(stats.path.sum()), int(stats.n_active.max()))
    assert active["trot-forward"] == (0, 0) and active["turn"] == (0, 0)
    assert active["payload"][0] >= 10 and active["pendulum"][0] >= 30
    assert active["pendulum"][1] >= 3, active


@pytest.mark.parametrize("name", list(FIXTURE_SOURCES))
def test_fast_path_equals_daqp_and_qpoases_on_recorded_qps(qp_sets, name):
    qps = qp_sets[name]
    fast = _solutions(name, qps, FAST)
    for other in ("daqp", "qpoases"):
        err = np.abs(fast - _solutions(name, qps, other)).max()
        assert err <= TOL_N, f"{name}: fast path vs {other}: {err:.3g} N"
    # The forces carry the robot (about its weight on the stance pair at step 0).
    assert np.all(fast[:, 2] + fast[:, 5] > 1000.0)


@pytest.mark.parametrize("name", ["payload", "pendulum", "trot-forward"])
def test_the_fallback_is_taken_exactly_when_a_constraint_is_violated(qp_sets, name):
    stats = fast_path_stats(_problem(FIXTURE_SOURCES[name].scenario), qp_sets[name])
    # max_violation: the unconstrained optimum from numpy's solve, checked in numpy.
    np.testing.assert_array_equal(stats.path == 1, stats.max_violation > FAST_QP_TOL)
    assert np.all(stats.n_active[stats.path == 0] == 0)
    assert np.all(stats.n_active[stats.path == 1] >= 1)
    assert np.all(stats.status == STATUS_OK)
    # The KKT certificate the graph does not compute: the answer and its multipliers.
    assert np.all(stats.kkt == STATUS_OK)


# --------------------------------------------------------------------------------------------
# Synthetic QPs in kN, the MPC's structure at horizon 2 (12 forces, 16 friction rows)


def _synthetic(seed: int, tangential: float):
    """A random SPD H and g whose unconstrained optimum pushes every foot's force sideways by
    ``tangential`` x F_z (beyond the friction pyramid if > mu)."""
    qp = MpcProblem(2, 0.04).qp_function()
    h_sp, a_sp = qp.sparsity_out("H"), qp.sparsity_out("A")
    rng = np.random.default_rng(seed)
    n = h_sp.size1()
    q = rng.normal(size=(n, n))
    H = q @ q.T + n * np.eye(n)
    x_target = np.tile([tangential * 0.8, -tangential * 0.6, 0.8], n // 3)
    x_target += rng.normal(scale=0.02, size=n)
    g = -H @ x_target
    mu, fz_max = 0.6, 1.5
    A = ca.DM(a_sp, 0)
    row = 0
    for step in range(2):
        for foot in range(2):
            c = 6 * step + 3 * foot
            for axis in (0, 1):
                for sign in (1.0, -1.0):
                    A[row, c + axis], A[row, c + 2] = sign, -mu
                    row += 1
    lbx = np.tile([-np.inf, -np.inf, 0.0], n // 3)
    ubx = np.tile([np.inf, np.inf, fz_max], n // 3)
    lba, uba = -np.inf * np.ones(a_sp.size1()), np.zeros(a_sp.size1())
    return h_sp, a_sp, dict(h=ca.DM(H), g=g, a=A, lba=lba, uba=uba, lbx=lbx, ubx=ubx)


def _conic(plugin, h_sp, a_sp, q):
    conic = ca.conic("c", plugin, {"h": ca.DM(q["h"]).sparsity(), "a": a_sp},
                     SOLVER_OPTIONS[plugin])
    return conic(**q)["x"].full().ravel()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_synthetic_qp_with_several_active_constraints(seed):
    h_sp, a_sp, q = _synthetic(seed, tangential=1.2)  # twice the friction coefficient
    fast = fast_qp_function(ca.DM(q["h"]).sparsity(), a_sp)
    args = [q[k] for k in ("h", "g", "a", "lba", "uba", "lbx", "ubx")]
    x, status, path, n_active, lam = fast(*args)
    assert int(kkt_status(*args, x, lam[12:], lam[:12])) == STATUS_OK
    x = x.full().ravel()
    assert int(status) == STATUS_OK and int(path) == 1 and int(n_active) >= 4
    for plugin in ("daqp", "qpoases"):
        err = np.abs(x - _conic(plugin, h_sp, a_sp, q)).max() * FORCE_SCALE
        assert err <= TOL_N, f"{plugin}: {err:.3g} N"
    ax = ca.mtimes(q["a"], ca.DM(x)).full().ravel()
    assert ax.max() <= 1e-9 and x[2::3].min() >= -1e-12


def test_an_unconstrained_synthetic_qp_takes_the_fast_path():
    h_sp, a_sp, q = _synthetic(3, tangential=0.2)  # well inside the pyramid
    fast = fast_qp_function(ca.DM(q["h"]).sparsity(), a_sp)
    x, status, path, n_active, lam = fast(*(q[k] for k in ("h", "g", "a", "lba", "uba", "lbx",
                                                           "ubx")))
    assert np.all(lam.full() == 0.0)
    assert int(status) == STATUS_OK and int(path) == 0 and int(n_active) == 0
    np.testing.assert_allclose(x.full().ravel(), np.linalg.solve(q["h"].full(), -q["g"]),
                               rtol=0, atol=1e-12)


def test_status_of_infeasible_indefinite_and_non_finite_qps():
    h_sp, a_sp, q = _synthetic(4, tangential=1.2)
    fast = fast_qp_function(ca.DM(q["h"]).sparsity(), a_sp)

    def status(**change):
        args = {**q, **change}
        return int(fast(*(args[k] for k in ("h", "g", "a", "lba", "uba", "lbx", "ubx")))[1])

    lbx = q["lbx"].copy()
    lbx[2] = 2.0  # above fz_max = 1.5
    assert status(lbx=lbx) == STATUS_INFEASIBLE
    assert status(h=-q["h"]) == STATUS_NOT_OPTIMAL
    g = q["g"].copy()
    g[4] = np.nan
    assert status(g=g) == STATUS_NOT_FINITE
    a = ca.DM(q["a"])
    a[3, 2] = np.nan  # a friction coefficient
    assert status(a=a) == STATUS_NOT_FINITE
    ubx = q["ubx"].copy()
    ubx[5] = np.nan
    assert status(ubx=ubx) == STATUS_NOT_FINITE


# --------------------------------------------------------------------------------------------
# Random QPs of the MPC's shape (horizon 10: 60 forces, 80 rows), many active constraints


@pytest.fixture(scope="module")
def mpc_shape():
    qp = MpcProblem(10, 0.04).qp_function()
    return qp.sparsity_out("H"), qp.sparsity_out("A")


@pytest.fixture(scope="module")
def random_qps(mpc_shape):
    return random_mpc_qps(12, *mpc_shape, mu=0.6, fz_max=4.0, seed=7)


def _args(q, h_sp, a_sp):
    return [ca.DM(h_sp, q["h"]), q["g"], ca.DM(a_sp, q["a"]), q["lba"], q["uba"], q["lbx"],
            q["ubx"]]


def test_random_constrained_qps_equal_daqp_and_qpoases(mpc_shape, random_qps):
    h_sp, a_sp = mpc_shape
    n = h_sp.size1()
    fast = fast_qp_function(h_sp, a_sp)
    conics = {p: ca.conic(p, p, {"h": h_sp, "a": a_sp}, SOLVER_OPTIONS[p])
              for p in ("daqp", "qpoases")}
    actives = []
    for q in random_qps:
        args = _args(q, h_sp, a_sp)
        x, status, path, n_active, lam = fast(*args)
        assert int(status) == STATUS_OK and int(path) == 1
        assert int(kkt_status(*args, x, lam[n:], lam[:n])) == STATUS_OK
        actives.append(int(n_active))
        for name, conic in conics.items():
            ref = conic(**dict(zip(("h", "g", "a", "lba", "uba", "lbx", "ubx"), args)))["x"]
            err = float(ca.mmax(ca.fabs(x - ref))) * FORCE_SCALE
            assert err <= TOL_N, f"{name}: {err:.3g} N"
    assert min(actives) >= 10, actives  # degenerate, many-constraint active sets


def _projection(q, h_sp, a_sp, mu):
    """The budget fallback in numpy: -H^-1 g, F_z clamped, F_x and F_y scaled by one factor
    into the pyramid |F_x|, |F_y| <= mu F_z."""
    x = -np.linalg.solve(ca.DM(h_sp, q["h"]).full(), q["g"]).reshape(-1, 3)
    x[:, 2] = np.clip(x[:, 2], q["lbx"][2::3], q["ubx"][2::3])
    tang = np.abs(x[:, :2]).max(axis=1)
    scale = np.where(tang > mu * x[:, 2], mu * x[:, 2] / np.maximum(tang, 1e-300), 1.0)
    x[:, :2] *= scale[:, None]
    return x.ravel()


@pytest.mark.parametrize("max_iter", [0, 3])
def test_the_solve_budget_returns_the_projected_unconstrained_optimum(mpc_shape, random_qps,
                                                                       max_iter):
    h_sp, a_sp = mpc_shape
    assert f"max_iter = {fast_qp_budget(60, 80)};" in fast_qp_source(h_sp, a_sp)
    fast = fast_qp_function(h_sp, a_sp, max_iter=max_iter)
    for q in random_qps:
        x, status, path, n_active, lam = fast(*_args(q, h_sp, a_sp))
        assert int(status) == STATUS_BUDGET and int(path) == 1 and int(n_active) == 0
        assert np.all(lam.full() == 0.0)
        x = x.full().ravel()
        f = x.reshape(-1, 3)
        # In the cones and bounds (kN; 1e-12 kN = 1e-9 N for rounding).
        assert np.all(f[:, 2] >= 0.0) and np.all(f[:, 2] <= 4.0)
        assert np.all(np.abs(f[:, :2]) <= 0.6 * f[:, 2:] + 1e-12)
        np.testing.assert_allclose(x, _projection(q, h_sp, a_sp, 0.6), rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------------
# No allocation; one source


def _body(text: str) -> list[str]:
    """The fast path's C body in ``text``, line by line without indentation (CasADi's code
    generator indents what it copies)."""
    start = text.index(BODY_START)
    return [ln.strip() for ln in text[start:text.index(BODY_END, start)].splitlines()]


@pytest.fixture(scope="module")
def source() -> str:
    qp = MpcProblem(10, 0.04).qp_function()
    return fast_qp_source(qp.sparsity_out("H"), qp.sparsity_out("A"))


def test_the_fast_path_allocates_nothing_and_calls_only_libm(source):
    body = "\n".join(_body(source))
    assert len(body) > 2000
    assert not re.search(r"\b(malloc|calloc|realloc|free|alloca)\s*\(", body)
    code = re.sub(r"/\*.*?\*/", "", body, flags=re.S)  # without the comments
    called = set(re.findall(r"\b([A-Za-z_]\w*)\s*\(", code))
    assert called - {"if", "for", "while", "switch", "return", "sizeof"} == {"sqrt", "hypot"}
    head = source[:source.index("/*CASADIEXTERNAL")]
    assert re.findall(r"#include\s*<([^>]+)>", head) == ["math.h"]
    assert "daqp" not in source.lower()


def test_the_fast_path_builds_as_strict_c99(source):
    """Pure C99 (no extension, no warning) with only libm: a cross compiler needs nothing else."""
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("gcc is needed")
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "fast_qp.c"
        src.write_text(source)
        proc = subprocess.run([cc, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror",
                               "-Wno-unused-parameter", "-c", str(src), "-o",
                               str(Path(tmp) / "fast_qp.o")], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr[-3000:]


CROSS_TARGETS = {  # compiler, its flags, the emulator
    "aarch64": ("aarch64-linux-gnu-gcc", ["-static"],
                ["qemu-aarch64", "-L", "/usr/aarch64-linux-gnu"]),
    "armhf": ("arm-linux-gnueabihf-gcc", ["-static"],
              ["qemu-arm", "-L", "/usr/arm-linux-gnueabihf"]),
    "native-sanitizers": ("gcc", ["-fsanitize=address,undefined", "-fno-sanitize-recover=all"],
                          []),
}
CROSS_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
/* Reads QPs (hex floats: h, g, a, lba, uba, lbx, ubx per QP) from stdin, prints status and x. */
int main(void) {
  static double in[@IN@], out[@OUT@], w[@SZ_W@];
  static casadi_int iw[@SZ_IW@];
  const int sizes[7] = {@SIZES@};
  int count, q, i, k;
  if (scanf("%d", &count) != 1) return 1;
  for (q = 0; q < count; ++q) {
    const casadi_real* arg[7];
    casadi_real* res[5];
    double* v = in;
    for (k = 0; k < 7; ++k) {
      arg[k] = v;
      for (i = 0; i < sizes[k]; ++i) {
        char tok[64];
        if (scanf("%63s", tok) != 1) return 1;
        *v++ = strtod(tok, 0);
      }
    }
    res[0] = out; res[1] = out + @N@; res[2] = out + @N@ + 1; res[3] = out + @N@ + 2;
    res[4] = out + @N@ + 3;
    scalf_fast_qp(arg, res, iw, w, 0);
    printf("%d", (int)out[@N@]);
    for (i = 0; i < @N@; ++i) printf(" %a", out[i]);
    printf("\n");
  }
  return 0;
}
"""


@pytest.mark.parametrize("target", list(CROSS_TARGETS))
def test_the_solver_cross_builds_and_runs_clean(mpc_shape, random_qps, target):
    """The constrained path built for ARM (no library: the QP solver alone) returns the native
    answers under qemu-user, within the exactness tolerance (fused multiply-add may differ);
    natively under AddressSanitizer and UBSan it runs clean."""
    cc, flags, emu = CROSS_TARGETS[target]
    if shutil.which(cc) is None or (emu and shutil.which(emu[0]) is None):
        pytest.skip(f"{cc} / {emu[0]} missing: apt-get install -y gcc-aarch64-linux-gnu "
                    "gcc-arm-linux-gnueabihf qemu-user")
    h_sp, a_sp = mpc_shape
    n, ma = h_sp.size1(), a_sp.size1()
    source = fast_qp_source(h_sp, a_sp)
    sizes = [h_sp.nnz(), n, a_sp.nnz(), ma, ma, n, n]
    sz = {k: re.search(rf"\*sz_{k} = (\d+);", source).group(1) for k in ("w", "iw")}
    main = (CROSS_MAIN.replace("@IN@", str(sum(sizes))).replace("@OUT@", str(2 * n + ma + 3))
            .replace("@SZ_W@", sz["w"]).replace("@SZ_IW@", sz["iw"]).replace("@N@", str(n))
            .replace("@SIZES@", ", ".join(map(str, sizes))))
    keys = ("h", "g", "a", "lba", "uba", "lbx", "ubx")
    text = f"{len(random_qps)}\n" + "\n".join(
        " ".join(float(v).hex() for k in keys for v in q[k]) for q in random_qps) + "\n"
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "main.c").write_text(source + main)
        exe = Path(tmp) / "main"
        subprocess.run([cc, "-std=c99", "-O2", *flags, str(Path(tmp) / "main.c"), "-o",
                        str(exe), "-lm"], check=True, capture_output=True, text=True)
        run = subprocess.run([*emu, str(exe)], input=text, capture_output=True, text=True,
                             check=True, timeout=120)
    fast = fast_qp_function(h_sp, a_sp)
    worst = 0.0
    for q, line in zip(random_qps, run.stdout.splitlines(), strict=True):
        status, *x = line.split()
        native = fast(*_args(q, h_sp, a_sp))[0].full().ravel()
        assert int(status) == STATUS_OK
        worst = max(worst, np.abs(np.array([float.fromhex(v) for v in x]) - native).max())
    print(f"{target}: {len(random_qps)} constrained QPs, max |x - x_native| = "
          f"{worst * FORCE_SCALE:.3g} N")
    assert worst * FORCE_SCALE <= TOL_N, f"{target}: {worst * FORCE_SCALE:.3g} N"


def test_the_loop_codegen_and_fmu_compile_the_same_fast_path(source, controller, exported):
    """The body CasADi copies into the generated C is the template's, in the controller library
    (Python loop), in ``scalf codegen``'s folder and in the controller FMU's sources."""
    body = _body(source)
    with tempfile.TemporaryDirectory() as tmp:
        c_file, _ = generate_c("scalf_controller", controller.functions, Path(tmp))
        loop_c = c_file.read_text()
    assert _body(loop_c) == body
    assert "daqp" not in loop_c.lower()
    assert solver_link_flags(loop_c) == ["-lm"]
    assert _body((exported.folder / "scalf_mpc.c").read_text()) == body

    from scalf_casadi.fmu.build import GENERATED_NAME, _controller_recipe

    cfg = load_scenario("trot-forward")
    recipe = _controller_recipe(cfg.controller)
    fmu_c = recipe.sources[f"{GENERATED_NAME}.c"]
    assert _body(fmu_c) == body
    with tempfile.TemporaryDirectory() as tmp:
        c_file, _ = generate_c(GENERATED_NAME, controller.functions, Path(tmp))
        assert fmu_c == c_file.read_text()


def test_the_templates_are_package_data():
    """The C, Makefile and README templates are files of the package, listed in pyproject's
    package-data (so the wheel carries them)."""
    import fnmatch
    import tomllib
    from importlib import resources

    from scalf_casadi.config import REPO_ROOT

    data = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())
    patterns = data["tool"]["setuptools"]["package-data"]
    for pkg in ("scalf_casadi.codegen", "scalf_casadi.control"):
        files = [p.name for p in resources.files(pkg).joinpath("templates").iterdir()]
        assert files, pkg
        for name in files:
            assert any(fnmatch.fnmatch(f"templates/{name}", pat) for pat in patterns[pkg]), name
    names = {p.name for p in resources.files("scalf_casadi.codegen").joinpath(
        "templates").iterdir()}
    assert {"main.c.in", "Makefile.in", "README.md.in"} <= names
