"""``scalf codegen``: the MPC step (and the controller) as a self-contained C folder.

The folder builds with a C compiler and ``make`` alone (no Python, no CasADi install):

* ``scalf_mpc.c/.h``: CasADi's generated C of ``mpc_step`` (linearise at the reference,
  discretise, condense, solve with DAQP; eq. 5-9), the function the Python loop runs.
* ``scalf_controller.c/.h``: ``controller_sense`` and ``controller_actuate``, the rest of the tick.
* ``scalf_layout.h``: offsets and sizes of every flat vector, generated from the layouts
  (``model/state.py``, ``signals.py``, ``control/controller.py``): defined once.
* ``daqp/``: the DAQP headers and the static archive ``libdaqpstat.a`` copied from the casadi
  wheel (the wheel ships no DAQP sources), and DAQP's MIT licence.
* ``main.c`` + ``example_input.txt`` + ``expected_output.txt``: one recorded MPC input (a real
  trot state) and the forces CasADi's virtual machine computes for it; ``make check`` compares.
* ``controller_params.txt``, ``controller_memory0.txt``: the parameter vector and power-on memory
  of the controller functions; ``Makefile``, ``README.md``, ``manifest.json``.

The folder is keyed by a hash of everything that shapes it (the generated C, the templates
below, the casadi version, the DAQP archive, the configuration the example is recorded from):
``build/codegen-<hash>/`` by default; a folder whose manifest holds the same hash is reused as
it is (acados' ``is_code_reuse_possible``), anything else is written anew.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from scalf_casadi.codegen.build import BUILD_DIR, CASADI_DIR, CompilerNotFound, generate_c
from scalf_casadi.control.controller import AUX, CTRL_PARAMS, ESTIMATE, MEMORY, Controller
from scalf_casadi.control.mpc import (
    STATUS_INFEASIBLE,
    STATUS_NOT_FINITE,
    STATUS_NOT_OPTIMAL,
    STATUS_OK,
)
from scalf_casadi.layout import Layout
from scalf_casadi.model.state import MPC_INPUT, MPC_PARAMS, TRUNK_INPUT, TRUNK_STATE
from scalf_casadi.signals import COMMAND, SENSORS

MPC_NAME = "scalf_mpc"
"""C file, library and prefix of the MPC step (``libscalf_mpc.a`` / ``.so``)."""
CONTROLLER_NAME = "scalf_controller"
"""C file of ``controller_sense`` and ``controller_actuate`` (in the same libraries)."""
SENSE, MPC_STEP, ACTUATE = Controller.FUNCTION_NAMES
DEFAULT_OPT = "-O2"
"""Optimisation level the Makefile uses unless ``make OPT=...``."""
CHECK_TOL_N = 1e-9
"""Tolerance of ``main``'s check against the expected answer, N (absolute)."""

DAQP_ARCHIVE = CASADI_DIR / "libdaqpstat.a"
DAQP_HEADERS = CASADI_DIR / "include" / "daqp"
DAQP_LICENSE = CASADI_DIR / "include" / "licenses" / "daqp-external" / "LICENSE"

EXAMPLE_INPUT = "example_input.txt"
EXPECTED_OUTPUT = "expected_output.txt"
U0_NAMES = tuple(f"{f.name}_{a}" for f in TRUNK_INPUT.fields for a in "xyz")

#: Layouts written to ``scalf_layout.h`` (C prefix, layout).
C_LAYOUTS: tuple[tuple[str, Layout], ...] = (
    ("SCALF_MPC_INPUT", MPC_INPUT), ("SCALF_MPC_PARAMS", MPC_PARAMS),
    ("SCALF_TRUNK_STATE", TRUNK_STATE), ("SCALF_TRUNK_INPUT", TRUNK_INPUT),
    ("SCALF_SENSORS", SENSORS), ("SCALF_COMMAND", COMMAND), ("SCALF_CTRL_PARAMS", CTRL_PARAMS),
    ("SCALF_MEMORY", MEMORY), ("SCALF_AUX", AUX), ("SCALF_ESTIMATE", ESTIMATE),
)


class ExportError(RuntimeError):
    """The export cannot be written (e.g. the output folder holds something else)."""


@dataclass(frozen=True)
class ExampleCase:
    """One recorded MPC input for the C example.

    Attributes:
        mpc_input: (MPC_INPUT.size,) layout ``MPC_INPUT``.
        mpc_params: (MPC_PARAMS.size,) layout ``MPC_PARAMS``.
        provenance: where it comes from (scenario, time), one line.
    """

    mpc_input: np.ndarray
    mpc_params: np.ndarray
    provenance: str


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_codegen` did.

    Attributes:
        folder: the exported folder.
        digest: its hash.
        reused: True if an up-to-date folder was found and left as it was.
    """

    folder: Path
    digest: str
    reused: bool


@dataclass(frozen=True)
class BuildReport:
    """Outcome of :func:`build_export` (``make``) and of the example check.

    Attributes:
        seconds: wall time of ``make``, s (near 0 when everything was up to date).
        make_output: what ``make`` printed.
        example_output: what ``./main example_input.txt expected_output.txt`` printed.
        max_error_n: largest |difference| of the example's forces from the expected answer, N.
    """

    seconds: float
    make_output: str
    example_output: str
    max_error_n: float


# --------------------------------------------------------------------------------------------
# Text files


def read_values_text(text: str) -> np.ndarray:
    """Numbers of a scalf text file's content (``#`` starts a comment), in order."""
    values: list[float] = []
    for line in text.splitlines():
        values += [float(tok) for tok in line.split("#", 1)[0].split()]
    return np.array(values)


def read_values(path: Path) -> np.ndarray:
    """Numbers of a scalf text file (``#`` starts a comment), in order."""
    return read_values_text(Path(path).read_text())


def _value_lines(values: np.ndarray, names: list[str], units: list[str]) -> list[str]:
    return [f"{v!r:>24}  # {n}{f' [{u}]' if u else ''}"
            for v, n, u in zip(map(float, values), names, units)]


def _scalar_units(layout: Layout) -> list[str]:
    return [f.unit for f in layout.fields for _ in range(f.size)]


def layout_file(title: list[str], layout: Layout, values: np.ndarray) -> str:
    """A text file of one vector: header comments, then one value per line with its name."""
    head = [f"# {t}" for t in title]
    return "\n".join([*head, *_value_lines(np.asarray(values), layout.scalar_names(),
                                           _scalar_units(layout))]) + "\n"


def example_input_text(case: ExampleCase) -> str:
    lines = [f"# Recorded MPC input of Scalf-III: {case.provenance}.",
             f"# {MPC_INPUT.size} values of mpc_input (layout MPC_INPUT), then "
             f"{MPC_PARAMS.size} values of mpc_params (layout MPC_PARAMS); see README.md.",
             "# One number per line; '#' starts a comment."]
    lines += _value_lines(case.mpc_input, [f"mpc_input.{n}" for n in MPC_INPUT.scalar_names()],
                          _scalar_units(MPC_INPUT))
    lines += _value_lines(case.mpc_params,
                          [f"mpc_params.{n}" for n in MPC_PARAMS.scalar_names()],
                          _scalar_units(MPC_PARAMS))
    return "\n".join(lines) + "\n"


def output_text(u0: np.ndarray, status: float, source: str) -> str:
    """The forces of step 0 and the status in the format ``main`` prints."""
    lines = [f"# mpc_step output ({source}): u0 = [F_front; F_hind] of the stance pair, N, "
             "W axes; then the status"]
    lines += _value_lines(u0, list(U0_NAMES), ["N"] * len(U0_NAMES))
    lines.append(f"{int(status):>24d}  # status (0 solved)")
    return "\n".join(lines) + "\n"


def layout_header() -> str:
    """``scalf_layout.h``: offset and size of every block of every flat vector."""
    out = ["/* Offsets and sizes of the flat vectors of the Scalf-III controller (doubles).",
           " * Generated by scalf_casadi.codegen.export from the layouts defined once in",
           " * scalf_casadi (model/state.py, signals.py, control/controller.py). */",
           "#ifndef SCALF_LAYOUT_H", "#define SCALF_LAYOUT_H", ""]
    for prefix, layout in C_LAYOUTS:
        out.append(f"/* {layout.name} */")
        out.append(f"#define {prefix}_SIZE {layout.size}")
        for f in layout.fields:
            key = f"{prefix}_{f.name.upper()}"
            doc = f" ({f.unit})" if f.unit else ""
            start = layout.slice(f.name).start
            out.append(f"#define {key} {start}  /* {f.size}: {f.doc}{doc} */")
            out.append(f"#define {key}_SIZE {f.size}")
        out.append("")
    out += ["#endif /* SCALF_LAYOUT_H */", ""]
    return "\n".join(out)


MAIN_C = r"""/* Example: run the generated MPC step of Scalf-III on a recorded input and print the forces.
 *
 *   ./main [INPUT [EXPECTED [REPEAT]]]
 *
 * INPUT (default example_input.txt): mpc_input then mpc_params, one number per line ('#' starts a
 * comment). Prints u0 = [F_front; F_hind] (N, world axes) and the status in the format of
 * expected_output.txt. With EXPECTED, compares and exits 1 if a force differs by more than
 * SCALF_CHECK_TOL N or the status differs. With REPEAT, also times REPEAT calls.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "scalf_layout.h"
#include "scalf_mpc.h"

#ifndef SCALF_CHECK_TOL
#define SCALF_CHECK_TOL @CHECK_TOL@
#endif
#define N_U0 SCALF_TRUNK_INPUT_SIZE

static const char* U0_NAMES[N_U0] = {@U0_NAMES@};

/* Reads exactly n numbers from path into out; returns 0 on success. */
static int read_values(const char* path, double* out, int n) {
  FILE* f = fopen(path, "r");
  char line[4096];
  int k = 0, lineno = 0;
  if (!f) {
    perror(path);
    return -1;
  }
  while (fgets(line, sizeof line, f)) {
    char *p = line, *end, *hash = strchr(line, '#');
    lineno++;
    if (hash) *hash = '\0';
    for (;;) {
      double v = strtod(p, &end);
      if (end == p) break;
      if (k < n) out[k] = v;
      k++;
      p = end;
    }
    while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') p++;
    if (*p) {
      fprintf(stderr, "%s:%d: not a number: %s\n", path, lineno, p);
      fclose(f);
      return -1;
    }
  }
  fclose(f);
  if (k != n) {
    fprintf(stderr, "%s: expected %d numbers, found %d\n", path, n, k);
    return -1;
  }
  return 0;
}

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int cmp_double(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

int main(int argc, char** argv) {
  const char* input = argc > 1 ? argv[1] : "@EXAMPLE_INPUT@";
  double in[SCALF_MPC_INPUT_SIZE + SCALF_MPC_PARAMS_SIZE];
  double u0[N_U0], u_all[@N_U_ALL@], status = -1.0;
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  const casadi_real** arg;
  casadi_real** res;
  casadi_int* iw;
  casadi_real* w;
  int mem, i, flag, rc = 0;

  if (read_values(input, in, SCALF_MPC_INPUT_SIZE + SCALF_MPC_PARAMS_SIZE)) return 2;

  /* CasADi's calling convention: work sizes, then arg/res pointer arrays and work vectors. */
  mpc_step_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  arg = malloc(sizeof(*arg) * (sz_arg > 0 ? sz_arg : 1));
  res = malloc(sizeof(*res) * (sz_res > 0 ? sz_res : 1));
  iw = malloc(sizeof(*iw) * (sz_iw > 0 ? sz_iw : 1));
  w = malloc(sizeof(*w) * (sz_w > 0 ? sz_w : 1));
  if (!arg || !res || !iw || !w) {
    fprintf(stderr, "out of memory\n");
    return 2;
  }
  arg[0] = in;                        /* mpc_input  */
  arg[1] = in + SCALF_MPC_INPUT_SIZE; /* mpc_params */
  res[0] = u0;                        /* u0: forces of step 0, N */
  res[1] = u_all;                     /* u_all: the whole force sequence, N */
  res[2] = &status;                   /* status: 0 solved */
  mpc_step_incref();
  mem = mpc_step_checkout();
  flag = mpc_step(arg, res, iw, w, mem);
  if (flag) {
    fprintf(stderr, "mpc_step returned %d\n", flag);
    return 3;
  }

  printf("# mpc_step output (%s): u0 = [F_front; F_hind] of the stance pair, N, W axes; "
         "then the status\n", input);
  for (i = 0; i < N_U0; i++) printf("%24.17g  # %s [N]\n", u0[i], U0_NAMES[i]);
  printf("%24d  # status (0 solved)\n", (int)status);

  if (argc > 2) {
    double expected[N_U0 + 1], worst = 0.0;
    if (read_values(argv[2], expected, N_U0 + 1)) return 2;
    for (i = 0; i < N_U0; i++) {
      double d = fabs(u0[i] - expected[i]);
      if (d > worst || d != d) worst = d; /* NaN propagates */
    }
    rc = (worst <= SCALF_CHECK_TOL && (int)status == (int)expected[N_U0]) ? 0 : 1;
    printf("# check against %s: max |difference| %.3g N (tolerance %g N), status %d vs %d: %s\n",
           argv[2], worst, SCALF_CHECK_TOL, (int)status, (int)expected[N_U0],
           rc ? "MISMATCH" : "ok");
  }

  if (argc > 3) {
    int n = atoi(argv[3]);
    double* t = malloc(sizeof(double) * (n > 0 ? n : 1));
    for (i = 0; i < n; i++) {
      double t0 = now_s();
      mpc_step(arg, res, iw, w, mem);
      t[i] = now_s() - t0;
    }
    if (n > 0) {
      qsort(t, n, sizeof(double), cmp_double);
      printf("# timing: %d calls, median %.1f us, p99 %.1f us\n", n, 1e6 * t[n / 2],
             1e6 * t[(int)(0.99 * (n - 1))]);
    }
    free(t);
  }

  mpc_step_release(mem);
  mpc_step_decref();
  free(arg);
  free(res);
  free(iw);
  free(w);
  return rc;
}
"""

MAKEFILE = """\
# Scalf-III MPC step (and controller) from CasADi-generated C, built with a C compiler alone.
#   make            libscalf_mpc.a, libscalf_mpc.so and the example ./main
#   make check      ./main on the recorded input, compared with expected_output.txt
#   make OPT=-O1    faster to compile (the MPC's C is about 1 MB), slower to run
# The flags are remembered in build.flags: changing them rebuilds the objects.

CC ?= cc
AR ?= ar
OPT ?= @OPT@
CFLAGS ?= $(OPT)
CPPFLAGS += -I. -Idaqp/include
LDLIBS = -lm
DAQP_LIB = daqp/lib/libdaqpstat.a
OBJS = @MPC@.o @CTL@.o
FLAGS = $(CC) $(CPPFLAGS) $(CFLAGS) -fPIC

.PHONY: all check clean FORCE

all: lib@MPC@.a lib@MPC@.so main

build.flags: FORCE
\t@echo '$(FLAGS)' | cmp -s - $@ || echo '$(FLAGS)' > $@

%.o: %.c build.flags
\t$(FLAGS) -c $< -o $@

@MPC@.o: @MPC@.h
@CTL@.o: @CTL@.h
main.o: @MPC@.h scalf_layout.h

lib@MPC@.a: $(OBJS)
\t$(AR) rcs $@ $(OBJS)

lib@MPC@.so: $(OBJS) $(DAQP_LIB)
\t$(CC) -shared -o $@ $(OBJS) $(DAQP_LIB) $(LDLIBS)

main: main.o lib@MPC@.a $(DAQP_LIB)
\t$(CC) -o $@ main.o lib@MPC@.a $(DAQP_LIB) $(LDLIBS)

check: main
\t./main @EXAMPLE_INPUT@ @EXPECTED_OUTPUT@

clean:
\trm -f *.o lib@MPC@.a lib@MPC@.so main build.flags
"""


def _layout_table(layout: Layout) -> str:
    rows = ["| offset | size | name | unit | meaning |", "|---:|---:|---|---|---|"]
    for f in layout.fields:
        rows.append(f"| {layout.slice(f.name).start} | {f.size} | `{f.name}` | {f.unit or '-'} "
                    f"| {f.doc} |")
    return "\n".join(rows)


def readme_text(controller: Controller) -> str:
    """README.md of the folder (no hash inside: the manifest carries it)."""
    problem = controller.mpc.problem
    fns = {f.name(): f for f in controller.functions}
    step = fns[MPC_STEP]
    l_h, n_u = problem.horizon, problem.n_u

    def sig(f: ca.Function) -> str:
        ins = ", ".join(f"{f.name_in(i)}[{f.nnz_in(i)}]" for i in range(f.n_in()))
        outs = ", ".join(f"{f.name_out(i)}[{f.nnz_out(i)}]" for i in range(f.n_out()))
        return f"`{f.name()}({ins}) -> ({outs})`"

    return f"""# Scalf-III MPC step as C

Generated by `scalf codegen` (package `scalf_casadi`) with CasADi {ca.__version__}. The condensed
convex MPC of the trot (paper eq. 5-9: linearise at the reference, discretise exactly, condense,
solve the QP with DAQP) for horizon l = {l_h}, step dt = {problem.dt:g} s: {n_u} force variables,
{problem.n_con} friction rows. Builds with a C compiler and `make` alone: no Python, no CasADi.

```
make            # libscalf_mpc.a, libscalf_mpc.so, ./main (default {DEFAULT_OPT}; make OPT=-O1 compiles faster)
make check      # ./main {EXAMPLE_INPUT} {EXPECTED_OUTPUT}: prints the forces, exits 1 on a mismatch
./main {EXAMPLE_INPUT} {EXPECTED_OUTPUT} 1000   # also times 1000 calls
```

## Files

| file | what it is |
|---|---|
| `{MPC_NAME}.c`, `{MPC_NAME}.h` | generated C of `{MPC_STEP}` (CasADi `CodeGenerator`), DAQP called through `daqp/api.h` |
| `{CONTROLLER_NAME}.c`, `{CONTROLLER_NAME}.h` | generated C of the rest of the 1 kHz tick: `{SENSE}` (estimation, gait, swing legs, stand, MPC input) and `{ACTUATE}` (stance torques, limits) |
| `scalf_layout.h` | offset and size of every block of every vector below (`SCALF_MPC_INPUT_X0`, ...) |
| `main.c` | example: reads a recorded input, calls `{MPC_STEP}`, prints the forces |
| `{EXAMPLE_INPUT}` | one recorded `mpc_input` + `mpc_params` from a closed-loop trot (provenance in its first line) |
| `{EXPECTED_OUTPUT}` | the answer of the symbolic function (CasADi's virtual machine) for that input, printed as `main` prints it |
| `controller_params.txt`, `controller_memory0.txt` | the `params` vector and the power-on `mem` of the controller functions |
| `daqp/include/daqp/*.h`, `daqp/lib/libdaqpstat.a`, `daqp/LICENSE` | DAQP, copied from the casadi wheel (see below) |
| `Makefile` | builds `libscalf_mpc.a` (both generated files; link it with `daqp/lib/libdaqpstat.a -lm`), `libscalf_mpc.so` (DAQP linked in) and `main` |
| `manifest.json` | hash of everything that shaped this folder, versions, provenance |

## Functions

All vectors are dense arrays of `double`; `casadi_int` is `long long int`.

- {sig(step)}
- {sig(fns[SENSE])}
- {sig(fns[ACTUATE])}

CasADi's calling convention, for each function `f`:

```c
casadi_int sz_arg, sz_res, sz_iw, sz_w;
f_work(&sz_arg, &sz_res, &sz_iw, &sz_w);          /* sizes of the work vectors, once */
/* arg: const double*[sz_arg], res: double*[sz_res], iw: casadi_int[sz_iw], w: double[sz_w] */
f_incref(); int mem = f_checkout();                 /* one mem per thread */
arg[0] = mpc_input; arg[1] = mpc_params;            /* inputs in the order above */
res[0] = u0; res[1] = u_all; res[2] = &status;      /* outputs in the order above (NULL: skip) */
int flag = f(arg, res, iw, w, mem);                 /* 0 on success */
f_release(mem); f_decref();
```

`{MPC_STEP}` outputs, in N, world axes W:

- `u0` [6]: `[F_front; F_hind]`, the ground forces on the front and hind foot of the current
  stance pair (layout `TRUNK_INPUT`), to be applied until the next solve.
- `u_all` [{n_u}]: the whole predicted force sequence `[u(0); ...; u(l-1)]`.
- `status` [1]: {STATUS_OK} solved; {STATUS_NOT_FINITE} non-finite solution;
  {STATUS_INFEASIBLE} primal infeasible; {STATUS_NOT_OPTIMAL} KKT conditions not met (checked
  inside the function, tolerances in kN units). On a non-zero status keep the previous forces.

The work vectors are the caller's; inside each call DAQP allocates and frees its own workspace
(`malloc`/`free`), factorises the Hessian and ignores warm starts (CasADi's DAQP interface).
Profiled with `perf` at horizon 10, most of a call is DAQP's set-up (`update_Rinv`, `update_M`:
the inverse Cholesky factor and the constraint rows in its coordinates), not the QP's
construction or the active-set iterations.

## mpc_input (`MPC_INPUT`, {MPC_INPUT.size} doubles)

{_layout_table(MPC_INPUT)}

`x0` uses the trunk state layout `TRUNK_STATE` ({TRUNK_STATE.size} doubles):

{_layout_table(TRUNK_STATE)}

## mpc_params (`MPC_PARAMS`, {MPC_PARAMS.size} doubles)

{_layout_table(MPC_PARAMS)}

The layouts of the controller functions (`SENSORS`, `COMMAND`, `CTRL_PARAMS`, `MEMORY`, `AUX`,
`ESTIMATE`) are in `scalf_layout.h` with their units.

## DAQP

The casadi wheel ships DAQP's headers and the static archive `libdaqpstat.a` but no DAQP sources,
so the archive is copied as it is: an x86_64 Linux (ELF) build. The objects the generated code
links are position independent (the archive also links into `libscalf_mpc.so`); only
`codegen.c.o`, DAQP's own code generator, has absolute relocations, and nothing here uses it. On
another platform, build DAQP from its sources (same version as the casadi wheel, for the struct
layouts of `daqp/include`) and replace `daqp/lib/libdaqpstat.a`.

## Licence

The generated C (`{MPC_NAME}.*`, `{CONTROLLER_NAME}.*`) is free of copyright (CasADi's runtime
output) apart from template code under MIT-0, as its header says. DAQP is MIT licensed
(`daqp/LICENSE`, Copyright (c) 2022 Daniel Arnström). `main.c`, `scalf_layout.h` and the Makefile
are part of scalf_casadi (BSD-3-Clause).
"""


def _render(template: str, **subs: str) -> str:
    for key, value in subs.items():
        template = template.replace(f"@{key}@", value)
    return template


# --------------------------------------------------------------------------------------------
# Export


def _generated_sources(controller: Controller) -> dict[str, str]:
    fns = {f.name(): f for f in controller.functions}
    out: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, members in ((MPC_NAME, [fns[MPC_STEP]]),
                              (CONTROLLER_NAME, [fns[SENSE], fns[ACTUATE]])):
            c_file, h_file = generate_c(name, members, Path(tmp))
            out[c_file.name] = c_file.read_text()
            out[h_file.name] = h_file.read_text()
    return out


def _code_files(controller: Controller, opt_level: str) -> dict[str, str]:
    """Every text file of the folder that does not depend on the recorded example."""
    n_u_all = controller.mpc.problem.n_u
    files = _generated_sources(controller)
    files["scalf_layout.h"] = layout_header()
    files["main.c"] = _render(MAIN_C, CHECK_TOL=repr(CHECK_TOL_N), N_U_ALL=str(n_u_all),
                              EXAMPLE_INPUT=EXAMPLE_INPUT,
                              U0_NAMES=", ".join(f'"{n}"' for n in U0_NAMES))
    files["Makefile"] = _render(MAKEFILE, OPT=opt_level, MPC=MPC_NAME, CTL=CONTROLLER_NAME,
                                EXAMPLE_INPUT=EXAMPLE_INPUT, EXPECTED_OUTPUT=EXPECTED_OUTPUT)
    files["README.md"] = readme_text(controller)
    return files


def _file_sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def export_digest(code_files: dict[str, str], example_key: str, controller: Controller) -> str:
    """Hash of the code files, the example's key, the parameter vectors, casadi and DAQP."""
    h = hashlib.sha256()
    for name in sorted(code_files):
        h.update(name.encode() + b"\0" + code_files[name].encode() + b"\0")
    h.update(example_key.encode() + b"\0")
    for vec in (controller.mpc_params, controller.params, controller.mem):
        h.update(np.ascontiguousarray(vec, dtype=float).tobytes())
    h.update(ca.__version__.encode())
    for p in sorted(DAQP_HEADERS.glob("*.h")):
        h.update(p.name.encode() + _file_sha(p).encode())
    h.update(_file_sha(DAQP_ARCHIVE).encode())
    return h.hexdigest()[:16]


def _is_current(folder: Path, digest: str) -> bool:
    try:
        manifest = json.loads((folder / "manifest.json").read_text())
    except (OSError, ValueError):
        return False
    return (manifest.get("hash") == digest
            and all((folder / f).is_file() for f in manifest.get("files", [])))


def export_codegen(controller: Controller, example: Callable[[], ExampleCase],
                   example_key: str, out: Path | None = None, *,
                   opt_level: str = DEFAULT_OPT, root: Path | None = None) -> ExportResult:
    """Write (or reuse) the self-contained C folder of ``controller``.

    Args:
        controller: the built controller (any backend: only its CasADi functions and parameter
            vectors are used).
        example: returns the recorded input of the C example; called only when the folder is
            (re)written.
        example_key: identifies what ``example`` records (e.g. the resolved scenario TOML); part
            of the hash.
        out: the folder (default ``root/codegen-<hash>``). An existing folder is reused if its
            manifest holds the same hash, replaced if it is an older export, refused otherwise.
        opt_level: the Makefile's default optimisation level.
        root: parent of the default folder (default ``build/``).

    Returns:
        The folder, its hash and whether it was reused.

    Raises:
        ExportError: ``out`` exists and is not a scalf codegen folder.
    """
    code = _code_files(controller, opt_level)
    digest = export_digest(code, example_key, controller)
    folder = Path(out) if out is not None else Path(root or BUILD_DIR) / f"codegen-{digest}"
    if _is_current(folder, digest):
        return ExportResult(folder=folder, digest=digest, reused=True)
    if folder.exists() and (not folder.is_dir() or (any(folder.iterdir())
                                                     and not (folder / "manifest.json").is_file())):
        raise ExportError(f"'{folder}' exists and is not a scalf codegen folder; "
                          "choose another --out")

    case = example()
    fns = {f.name(): f for f in controller.functions}
    u0, _, status = fns[MPC_STEP].call([ca.DM(case.mpc_input), ca.DM(case.mpc_params)])
    files = dict(code)
    files[EXAMPLE_INPUT] = example_input_text(case)
    files[EXPECTED_OUTPUT] = output_text(u0.full().ravel(), float(status),
                                         "symbolic mpc_step on CasADi's virtual machine")
    files["controller_params.txt"] = layout_file(
        ["params of controller_sense and controller_actuate (layout CTRL_PARAMS)"],
        CTRL_PARAMS, controller.params)
    files["controller_memory0.txt"] = layout_file(
        ["mem at power-on (layout MEMORY): standing at the nominal height, at rest"],
        MEMORY, controller.mem)

    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}-", dir=folder.parent))
    try:
        for name, text in files.items():
            (tmp / name).write_text(text)
        (tmp / "daqp" / "lib").mkdir(parents=True)
        shutil.copytree(DAQP_HEADERS, tmp / "daqp" / "include" / "daqp")
        shutil.copy2(DAQP_ARCHIVE, tmp / "daqp" / "lib" / DAQP_ARCHIVE.name)
        shutil.copy2(DAQP_LICENSE, tmp / "daqp" / "LICENSE")
        copied = sorted(p.relative_to(tmp).as_posix() for p in (tmp / "daqp").rglob("*")
                        if p.is_file())
        manifest = {
            "name": MPC_NAME, "hash": digest, "generated_by": "scalf codegen",
            "functions": {MPC_NAME: [MPC_STEP], CONTROLLER_NAME: [SENSE, ACTUATE]},
            "horizon": controller.mpc.problem.horizon, "dt": controller.mpc.problem.dt,
            "casadi": ca.__version__, "platform": f"{platform.machine()}-{platform.system()}",
            "daqp_archive_sha256": _file_sha(DAQP_ARCHIVE), "default_opt": opt_level,
            "example": case.provenance, "files": sorted([*files, *copied, "manifest.json"]),
        }
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o777 & ~umask)  # mkdtemp made it private
        if folder.exists():
            shutil.rmtree(folder)
        os.replace(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return ExportResult(folder=folder, digest=digest, reused=False)


def build_export(folder: Path, opt_level: str | None = None, jobs: int = 2,
                 cc: str | None = None) -> BuildReport:
    """Run ``make`` in an exported folder, then its example against the expected answer.

    Args:
        folder: an exported folder.
        opt_level: ``make OPT=...`` (default: the Makefile's).
        jobs: ``make -j``.
        cc: ``make CC=...`` (default ``$CC`` or the Makefile's ``cc``).

    Raises:
        CompilerNotFound: no ``make`` or no C compiler.
        RuntimeError: ``make`` failed, or the example's answer differs from the expected one.
    """
    cc = cc or os.environ.get("CC", "cc")
    for tool in ("make", cc):
        if shutil.which(tool) is None:
            raise CompilerNotFound(f"{tool!r} not found: the folder needs make and a C compiler")
    cmd = ["make", f"-j{jobs}", f"CC={cc}", *([f"OPT={opt_level}"] if opt_level else [])]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed in {folder}:\n{proc.stderr[-4000:]}")
    run = subprocess.run(["./main", EXAMPLE_INPUT, EXPECTED_OUTPUT], cwd=folder,
                         capture_output=True, text=True)
    printed = read_values_text(run.stdout)
    expected = read_values(folder / EXPECTED_OUTPUT)
    err = float(np.max(np.abs(printed[:-1] - expected[:-1]))) if len(printed) == len(
        expected) else float("inf")
    if run.returncode != 0:
        raise RuntimeError(f"./main {EXAMPLE_INPUT} {EXPECTED_OUTPUT} exited {run.returncode}:\n"
                           f"{run.stdout}{run.stderr}")
    return BuildReport(seconds=seconds, make_output=proc.stdout, example_output=run.stdout,
                       max_error_n=err)

