"""Compile time and run time of the generated C: a base commit against this tree, side by side.

Usage: ``PYTHONPATH=$PWD python scripts/build_time_compare.py [--base 1cbac5e] [--opt -O2]
[--jobs 2] [--rounds 3]`` (about 4 min at -O2 with the base 1cbac5e on two loaded cores).

For each side (``before``: the base commit's sources from ``git archive``; ``after``: this
tree), in one sitting on one machine with the same compiler, flags and ``-j``:

1. generates the C of the controller's three functions the way the package does
   (``codegen.build.generate_c``: ``gen_mpc.c`` = ``mpc_step``, ``gen_controller.c`` =
   ``controller_sense`` + ``controller_actuate``), each side in its own Python process;
2. compiles the files with ``$CC`` (default ``cc``) ``OPT -fPIC -c``, ``--jobs`` at once, and
   times the wall clock (the first and the last step run before-after-before... as ``--rounds``
   says, so a load change hits both sides);
3. links a small C harness against each side and times, alternating the sides ``--rounds``
   times: ``mpc_step`` on every recorded QP of ``tests/codegen/data/mpc_qps.txt``, and the whole
   tick (sense, ``mpc_step`` when due, actuate) over a closed-loop sensor sequence recorded
   here (``--scenario``, ``--duration``, controller on CasADi's virtual machine).

Prints, per side: the C bytes of each file, the compile seconds (median over rounds), the
median ``mpc_step``, the median and the mean tick (the mean holds the solves) in microseconds
(median over the rounds); then the ratios
(compile before/after: the speed-up; run after/before: the slow-down), and the largest
difference between the sides of the forces U (N, every recorded QP) and of the torques (N m,
every tick), with the number of QPs whose status differs.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from scalf_casadi.codegen.bench import read_qp_sets
from scalf_casadi.codegen.build import CASADI_DIR
from scalf_casadi.config import REPO_ROOT, load_scenario

FIXTURE = REPO_ROOT / "tests" / "codegen" / "data" / "mpc_qps.txt"
SIDES = ("before", "after")

#: Run in each side's own Python (PYTHONPATH = its tree): writes the generated C into argv[1].
GENERATE = r"""
import sys
from pathlib import Path
from scalf_casadi.codegen.build import generate_c
from scalf_casadi.config import load_scenario
from scalf_casadi.control.controller import Controller, ControllerProblem
cfg = load_scenario(sys.argv[2])
ctl = Controller(ControllerProblem.from_config(cfg.controller), backend="casadi")
fns = {f.name(): f for f in ctl.functions}
out = Path(sys.argv[1])
generate_c("gen_mpc", [fns["mpc_step"]], out)
generate_c("gen_controller", [fns["controller_sense"], fns["controller_actuate"]], out)
"""

HARNESS = r"""
/* Times mpc_step on recorded QPs and the whole tick on a recorded sensor sequence. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "gen_mpc.h"
#include "gen_controller.h"

static double now(void) {
  struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec;
}
static double* block(FILE* f, const char* tag, long* n, long* m) {
  char name[64]; long rows = 1, cols = 0;
  if (fscanf(f, "%63s %ld %ld", name, &rows, &cols) != 3 || strcmp(name, tag)) {
    fprintf(stderr, "data: expected %s\n", tag); exit(2);
  }
  double* v = malloc(sizeof(double) * rows * cols);
  for (long i = 0; i < rows * cols; i++)
    if (fscanf(f, "%lf", &v[i]) != 1) { fprintf(stderr, "data: short %s\n", tag); exit(2); }
  *n = rows; *m = cols; return v;
}
static long nnz(const casadi_int* sp) {  /* colind[0] == 1: CasADi's compact dense form */
  return (long) (sp[2] == 1 ? sp[0] * sp[1] : sp[2 + sp[1]]);
}
static int cmp(const void* a, const void* b) {
  double x = *(const double*) a, y = *(const double*) b; return (x > y) - (x < y);
}
static double median(double* v, long n) { qsort(v, n, sizeof(double), cmp); return v[n / 2]; }

int main(int argc, char** argv) {
  if (argc < 4) { fprintf(stderr, "usage: bench DATA REPEAT OUT|-\n"); return 2; }
  FILE* f = fopen(argv[1], "r"); if (!f) return 2;
  int repeat = atoi(argv[2]);
  long one, n_par, n_mp, n_mem, n_t, n_tc, n_q, n_qc;
  double* par = block(f, "params", &one, &n_par);
  double* mpar = block(f, "mpc_params", &one, &n_mp);
  double* mem0 = block(f, "mem0", &one, &n_mem);
  double* ticks = block(f, "ticks", &n_t, &n_tc);
  double* qps = block(f, "qps", &n_q, &n_qc);
  fclose(f);
  long n_sen = nnz(controller_sense_sparsity_in(1)), n_cmd = nnz(controller_sense_sparsity_in(2));
  long n_mi = nnz(mpc_step_sparsity_in(0)), n_u = nnz(mpc_step_sparsity_out(1));
  if (nnz(controller_sense_sparsity_in(0)) != n_mem || nnz(controller_sense_sparsity_in(3)) != n_par
      || nnz(mpc_step_sparsity_in(1)) != n_mp || n_sen + n_cmd != n_tc || n_mi + n_mp != n_qc) {
    fprintf(stderr, "data sizes do not match the generated functions: mem %ld/%ld params "
            "%ld/%ld mpc_params %ld/%ld sensors+command %ld/%ld qp %ld/%ld\n",
            (long) nnz(controller_sense_sparsity_in(0)), n_mem,
            (long) nnz(controller_sense_sparsity_in(3)), n_par, (long) nnz(mpc_step_sparsity_in(1)),
            n_mp, n_sen + n_cmd, n_tc, n_mi + n_mp, n_qc);
    return 2;
  }
  /* one work area, the largest of the three functions */
  casadi_int sz[3][4], s_arg = 0, s_res = 0, s_iw = 0, s_w = 0;
  controller_sense_work(&sz[0][0], &sz[0][1], &sz[0][2], &sz[0][3]);
  mpc_step_work(&sz[1][0], &sz[1][1], &sz[1][2], &sz[1][3]);
  controller_actuate_work(&sz[2][0], &sz[2][1], &sz[2][2], &sz[2][3]);
  for (int i = 0; i < 3; i++) {
    if (sz[i][0] > s_arg) s_arg = sz[i][0]; if (sz[i][1] > s_res) s_res = sz[i][1];
    if (sz[i][2] > s_iw) s_iw = sz[i][2]; if (sz[i][3] > s_w) s_w = sz[i][3];
  }
  const casadi_real** arg = calloc(s_arg + 8, sizeof(*arg));
  casadi_real** res = calloc(s_res + 8, sizeof(*res));
  casadi_int* iw = calloc(s_iw + 1, sizeof(*iw));
  casadi_real* w = calloc(s_w + 1, sizeof(*w));
  long n_mem1 = nnz(controller_sense_sparsity_out(0)), n_aux = nnz(controller_sense_sparsity_out(3));
  long n_est = nnz(controller_sense_sparsity_out(4));
  double *mem = malloc(sizeof(double) * n_mem), *mem1 = malloc(sizeof(double) * n_mem1);
  double *mi = malloc(sizeof(double) * n_mi), *aux = malloc(sizeof(double) * n_aux);
  double *est = malloc(sizeof(double) * n_est), *u_all = malloc(sizeof(double) * n_u);
  double u0[6], due, status, solved, tau[12];
  double* t_mpc = malloc(sizeof(double) * n_q * repeat);
  double* t_tick = malloc(sizeof(double) * n_t * repeat);
  FILE* out = strcmp(argv[3], "-") ? fopen(argv[3], "w") : NULL;
  long k = 0;
  for (int r = 0; r < repeat; r++)
    for (long q = 0; q < n_q; q++) {
      const double* row = qps + q * n_qc;
      arg[0] = row; arg[1] = row + n_mi; res[0] = u0; res[1] = u_all; res[2] = &status;
      double t0 = now();
      if (mpc_step(arg, res, iw, w, 0)) return 3;
      t_mpc[k++] = now() - t0;
      if (out && r == 0) {
        for (long i = 0; i < n_u; i++) fprintf(out, "%.17g ", u_all[i]);
        fprintf(out, "%.17g\n", status);
      }
    }
  double mpc_us = 1e6 * median(t_mpc, k);
  long solves = 0; k = 0;
  for (int r = 0; r < repeat; r++) {
    memcpy(mem, mem0, sizeof(double) * n_mem);
    for (long t = 0; t < n_t; t++) {
      const double* sen = ticks + t * n_tc;
      double t0 = now();
      arg[0] = mem; arg[1] = sen; arg[2] = sen + n_sen; arg[3] = par;
      res[0] = mem1; res[1] = mi; res[2] = &due; res[3] = aux; res[4] = est;
      if (controller_sense(arg, res, iw, w, 0)) return 3;
      if (due > 0.5) {
        arg[0] = mi; arg[1] = mpar; res[0] = u0; res[1] = u_all; res[2] = &status;
        if (mpc_step(arg, res, iw, w, 0)) return 3;
        solved = status == 0 ? 1.0 : -1.0;
        if (r == 0) solves++;
      } else {
        solved = 0.0; memset(u0, 0, sizeof(u0));
      }
      arg[0] = mem1; arg[1] = aux; arg[2] = u0; arg[3] = &solved; arg[4] = par;
      res[0] = mem; res[1] = tau;
      if (controller_actuate(arg, res, iw, w, 0)) return 3;
      t_tick[k++] = now() - t0;
      if (out && r == 0) {
        for (int i = 0; i < 12; i++) fprintf(out, "%.17g ", tau[i]);
        fprintf(out, "\n");
      }
    }
  }
  if (out) fclose(out);
  double sum = 0.0;
  for (long i = 0; i < k; i++) sum += t_tick[i];
  printf("%.4f %.4f %ld %ld %ld %.4f\n", mpc_us, 1e6 * median(t_tick, k), n_q, n_t, solves,
         1e6 * sum / k);
  return 0;
}
"""


def record_ticks(scenario: str, duration: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Sensors + command of every tick of a closed-loop run (controller on the VM), and the
    controller's parameters, MPC parameters and power-on memory."""
    from scalf_casadi.sim.backends import python_backends
    from scalf_casadi.sim.closed_loop import run_loop

    cfg = load_scenario(scenario, [f"duration={duration}"])
    plant, ctl = python_backends(cfg, "casadi")
    vectors = {"params": np.array(ctl.params), "mpc_params": np.array(ctl.mpc_params),
               "mem0": np.array(ctl.mem)}
    rows: list[np.ndarray] = []
    run_loop(cfg, plant, ctl, observers=[lambda t: rows.append(
        np.concatenate([t.sensors, t.command]))], meta={})
    return np.array(rows), vectors


def write_data(path: Path, ticks: np.ndarray, vectors: dict[str, np.ndarray]) -> int:
    """The harness's input file; returns the number of QPs."""
    qps = [np.concatenate([x, s.params]) for s in read_qp_sets(FIXTURE).values()
           for x in s.inputs]
    def fmt(a) -> str:
        return " ".join(f"{v:.17g}" for v in np.ravel(a))

    with open(path, "w") as fh:
        fh.writelines(f"{name} 1 {v.size}\n{fmt(v)}\n" for name, v in vectors.items())
        fh.write(f"ticks {len(ticks)} {ticks.shape[1]}\n{fmt(ticks)}\n")
        fh.write(f"qps {len(qps)} {len(qps[0])}\n{fmt(np.array(qps))}\n")
    return len(qps)


def compile_side(folder: Path, cc: str, opt: str, jobs: int) -> float:
    """Wall seconds to compile every .c of ``folder`` to objects, ``jobs`` at once."""
    cmds = [[cc, opt, "-fPIC", f"-I{CASADI_DIR / 'include'}", "-c", str(c), "-o",
             str(c.with_suffix(".o"))] for c in sorted(folder.glob("gen_*.c"))]
    t0 = time.perf_counter()
    running: list[subprocess.Popen] = []
    for cmd in cmds:
        if len(running) >= jobs:
            running.pop(0).wait()
        running.append(subprocess.Popen(cmd))
    for p in running:
        p.wait()
    seconds = time.perf_counter() - t0
    if any(not c.with_suffix(".o").is_file() for c in folder.glob("gen_*.c")):
        raise RuntimeError(f"compiling in {folder} failed")
    return seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="1cbac5e", help="the 'before' commit (default 1cbac5e)")
    ap.add_argument("--opt", default="-O2", help="optimisation flag of every compile")
    ap.add_argument("--jobs", type=int, default=2, help="compilers at once (make -j)")
    ap.add_argument("--rounds", type=int, default=1,
                    help="compile rounds per side, alternating (default 1: before, after)")
    ap.add_argument("--run-rounds", type=int, default=5, help="timing rounds per side")
    ap.add_argument("--repeat", type=int, default=3, help="passes over the data per round")
    ap.add_argument("--scenario", default="pendulum")
    ap.add_argument("--duration", type=float, default=9.0)
    ap.add_argument("--keep", help="work in this folder and keep it (default: a temporary one)")
    args = ap.parse_args()
    cc = os.environ.get("CC", "cc")
    work = Path(args.keep or tempfile.mkdtemp(prefix="build_time_"))
    work.mkdir(parents=True, exist_ok=True)
    trees = {"before": work / "base_tree", "after": REPO_ROOT}
    shutil.rmtree(trees["before"], ignore_errors=True)
    trees["before"].mkdir()
    archive = subprocess.run(["git", "-C", str(REPO_ROOT), "archive", args.base],
                             check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(trees["before"])], input=archive, check=True)

    dirs = {side: work / side for side in SIDES}
    env = dict(os.environ, SCALF_BUILD_DIR=str(work / "build"))
    sizes = {}
    for side in SIDES:
        shutil.rmtree(dirs[side], ignore_errors=True)
        subprocess.run([sys.executable, "-c", GENERATE, str(dirs[side]), args.scenario],
                       check=True, env=dict(env, PYTHONPATH=str(trees[side])), cwd=work)
        sizes[side] = {c.name: c.stat().st_size for c in sorted(dirs[side].glob("gen_*.c"))}
        (dirs[side] / "bench.c").write_text(HARNESS)
    version = subprocess.run([cc, "--version"], check=True, capture_output=True,
                             text=True).stdout.splitlines()[0]
    print(f"cc = {cc} ({version}), "
          f"flags {args.opt} -fPIC, -j{args.jobs}, base {args.base}, nproc {os.cpu_count()}, "
          f"load {os.getloadavg()[0]:.1f}", flush=True)

    compile_s: dict[str, list[float]] = {s: [] for s in SIDES}
    for r in range(args.rounds):
        for side in SIDES if r % 2 == 0 else SIDES[::-1]:
            for o in dirs[side].glob("*.o"):
                o.unlink()
            compile_s[side].append(compile_side(dirs[side], cc, args.opt, args.jobs))
            print(f"  compile {side}: {compile_s[side][-1]:.1f} s "
                  f"(load {os.getloadavg()[0]:.1f})", flush=True)

    ticks, vectors = record_ticks(args.scenario, args.duration)
    data = work / "data.txt"
    write_data(data, ticks, vectors)
    for side in SIDES:
        d = dirs[side]
        subprocess.run([cc, args.opt, f"-I{d}", str(d / "bench.c"), *map(str, sorted(
            d.glob("gen_*.o"))), str(CASADI_DIR / "libdaqpstat.a"), "-lm", "-o",
            str(d / "bench")], check=True)
    run: dict[str, list[tuple[float, float]]] = {s: [] for s in SIDES}
    counts = None
    for r in range(args.run_rounds):
        for side in SIDES if r % 2 == 0 else SIDES[::-1]:
            out = str(dirs[side] / "outputs.txt") if r < 2 else "-"
            line = subprocess.run([str(dirs[side] / "bench"), str(data), str(args.repeat), out],
                                  check=True, capture_output=True, text=True).stdout.split()
            run[side].append((float(line[0]), float(line[1]), float(line[5])))
            counts = line[2:]

    def outputs(side: str) -> tuple[np.ndarray, np.ndarray]:
        rows = [np.array(r.split(), dtype=float)
                for r in (dirs[side] / "outputs.txt").read_text().splitlines()]
        n_q = int(counts[0])
        return np.array(rows[:n_q]), np.array(rows[n_q:])

    (qb, tb), (qa, ta) = outputs("before"), outputs("after")
    med = {s: tuple(statistics.median(r[i] for r in run[s]) for i in range(3)) for s in SIDES}
    comp = {s: statistics.median(compile_s[s]) for s in SIDES}
    print(f"QPs {counts[0]} (mpc_qps.txt), ticks {counts[1]} ({args.scenario} "
          f"{args.duration:g} s, {counts[2]} MPC solves), {args.run_rounds} timing rounds x "
          f"{args.repeat} passes")
    for s in SIDES:
        print(f"{s:>6}: C {' + '.join(f'{n} {b / 1e3:.0f} KB' for n, b in sizes[s].items())} = "
              f"{sum(sizes[s].values()) / 1e3:.0f} KB; compile {comp[s]:.1f} s; "
              f"mpc_step median {med[s][0]:.1f} us; tick median {med[s][1]:.2f} us, "
              f"mean {med[s][2]:.2f} us")
    print(f"compile speed-up before/after: {comp['before'] / comp['after']:.2f}x")
    print(f"mpc_step after/before: {med['after'][0] / med['before'][0]:.3f}; tick after/before:"
          f" median {med['after'][1] / med['before'][1]:.3f}, mean "
          f"{med['after'][2] / med['before'][2]:.3f}")
    status_diff = int(np.sum(qb[:, -1] != qa[:, -1]))
    print(f"max |U_after - U_before| = {np.abs(qa[:, :-1] - qb[:, :-1]).max():.3g} N over "
          f"{len(qa)} QPs (status differs on {status_diff}); max |tau_after - tau_before| = "
          f"{np.abs(ta - tb).max():.3g} N m over {len(ta)} ticks")
    (work / "result.json").write_text(json.dumps(
        {"sizes": sizes, "compile_s": compile_s, "run_us": run}, indent=2))
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
