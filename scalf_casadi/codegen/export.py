"""``scalf codegen``: the controller as a self-contained C folder with a tick API.

The folder builds with a C99 compiler and ``make`` (or CMake) alone (no Python, no CasADi, no
library):

* ``scalf_controller.h`` / ``scalf_controller.c``: the tick API (``scalf_init``,
  ``scalf_step``...; package templates, ``codegen/tick.py``), the rules between the generated
  functions, once;
* ``scalf_mpc.c/.h``: CasADi's generated C of ``mpc_step`` (linearise at the reference,
  discretise, condense, solve the QP; eq. 5-9); ``scalf_sense_actuate.c/.h``:
  ``controller_sense`` and ``controller_actuate``, the rest of the tick;
* ``scalf_defaults.c``: the configuration's parameter vectors and power-on memory as ``const``
  initialisers; ``scalf_layout.h`` (every flat vector's offsets, from the layouts) and
  ``scalf_work.h`` (CasADi's work sizes);
* ``main.c`` + ``check_ticks.bin``: whole ticks recorded from the Python controller on CasADi's
  virtual machine in closed loop (a pendulum impact: constrained QP solves; one NaN sensor
  frame); ``make check`` runs ``scalf_step`` over them and compares the torques;
* ``Makefile``, ``CMakeLists.txt``, ``README.md``, ``manifest.json``;
* ``daqp/`` only when the generated C includes DAQP's headers (an export of CasADi's DAQP
  conic, ``MpcProblem(solver="daqp")``; the default fast path needs no library): its headers,
  the casadi wheel's static archive (x86_64 only) and its licence.

The folder is keyed by a hash of everything that shapes it (the generated C, the templates,
the casadi version, the DAQP archive if copied, the configuration the check is recorded from):
``build/codegen-<hash>/`` by default; a folder whose manifest holds the same hash is reused as
it is (acados' ``is_code_reuse_possible``), anything else is written anew.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import re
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
from scalf_casadi.codegen.tick import (
    C_LAYOUTS,
    TickRecording,
    defaults_source,
    layout_header,
    recording_bytes,
    render,
    template,
    tick_sources,
)
from scalf_casadi.control.controller import MEMORY, Controller
from scalf_casadi.control.mpc import (
    FAST,
    STATUS_INFEASIBLE,
    STATUS_NOT_FINITE,
    STATUS_NOT_OPTIMAL,
    STATUS_OK,
)
from scalf_casadi.layout import Layout
from scalf_casadi.model.state import MPC_INPUT, MPC_PARAMS, TRUNK_STATE
from scalf_casadi.signals import COMMAND, SENSORS

__all__ = ["C_LAYOUTS", "layout_header"]

MPC_NAME = "scalf_mpc"
"""C file of ``mpc_step``."""
SENSE_ACTUATE_NAME = "scalf_sense_actuate"
"""C file of ``controller_sense`` and ``controller_actuate``."""
LIBRARY = "scalf_controller"
"""The folder's libraries: ``libscalf_controller.a`` / ``.so`` (the tick and the functions)."""
SENSE, MPC_STEP, ACTUATE = Controller.FUNCTION_NAMES
DEFAULT_OPT = "-O2"
"""Optimisation level the Makefile uses unless ``make OPT=...``."""
CHECK_TOL = 1e-9
"""Tolerance of ``make check`` natively: max |torque difference|, N m (absolute)."""
CROSS_TOL = 1e-6
"""The tolerance the README suggests for another target (``make check CHECK_TOL=...``): its
compiler may contract a * b + c into fused multiply-adds, which round differently, N m."""
RECORDING = "check_ticks.bin"
BENCH_TICKS = 100_000
HEAP_TICKS = 10_000
CHECK_LINE = re.compile(r"checked (\d+) ticks \((\d+) constrained solves\), max \|dtau\| = "
                        r"(\S+) N m")
"""The one line ``make check`` prints."""

DAQP_ARCHIVE = CASADI_DIR / "libdaqpstat.a"
DAQP_HEADERS = CASADI_DIR / "include" / "daqp"
DAQP_LICENSE = CASADI_DIR / "include" / "licenses" / "daqp-external" / "LICENSE"
_DAQP_INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]daqp/', re.MULTILINE)
RUNTIME_FILES = ("scalf_rt.c", "scalf_packet.h")
"""The real-time runtime ``scalf_rt`` (``make scalf_rt``), copied from the templates as they are."""


class ExportError(RuntimeError):
    """The export cannot be written (e.g. the output folder holds something else)."""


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
    """Outcome of :func:`build_export` (``make``, then ``make check``).

    Attributes:
        seconds: wall time of ``make``, s (near 0 when everything was up to date).
        make_output: what ``make`` printed.
        check_line: the line ``make check`` printed.
        ticks, constrained: ticks checked, of which constrained solves.
        max_dtau: largest |torque difference| from the recorded one, N m.
    """

    seconds: float
    make_output: str
    check_line: str
    ticks: int
    constrained: int
    max_dtau: float


def parse_check_line(text: str) -> tuple[int, int, float]:
    """(ticks, constrained solves, max |dtau| N m) of ``make check``'s line in ``text``."""
    m = CHECK_LINE.search(text)
    if m is None:
        raise ValueError(f"no check line in: {text[-500:]!r}")
    return int(m.group(1)), int(m.group(2)), float(m.group(3))


# --------------------------------------------------------------------------------------------
# Text files


#: README text that depends on the MPC's QP solver: [CasADi's DAQP conic, the fast path]; the
#: paragraph on the QP solver is the template ``README-qp-daqp.md.in`` / ``README-qp-fast.md.in``.
QP_SOLVE = ("solve the QP with DAQP", "solve the QP: fast path, else the constrained solver")
STATUS_NOT_OPTIMAL_TEXT = (
    "KKT conditions not met (checked\n  inside the function, tolerances in kN units).",
    "not solved (the Hessian is not\n  positive definite, or the constrained solver failed).")
QP_NOTE = ("README-qp-daqp.md.in", "README-qp-fast.md.in")


def _layout_table(layout: Layout) -> str:
    rows = ["| offset | size | name | unit | meaning |", "|---:|---:|---|---|---|"]
    for f in layout.fields:
        rows.append(f"| {layout.slice(f.name).start} | {f.size} | `{f.name}` | {f.unit or '-'} "
                    f"| {f.doc} |")
    return "\n".join(rows)


def readme_text(controller: Controller, uses_daqp: bool) -> str:
    """README.md of the folder (no hash inside: the manifest carries it)."""
    problem = controller.mpc.problem
    fns = {f.name(): f for f in controller.functions}

    def sig(f: ca.Function) -> str:
        ins = ", ".join(f"{f.name_in(i)}[{f.nnz_in(i)}]" for i in range(f.n_in()))
        outs = ", ".join(f"{f.name_out(i)}[{f.nnz_out(i)}]" for i in range(f.n_out()))
        return f"`{f.name()}({ins}) -> ({outs})`"

    fast = problem.solver == FAST
    daqp = ("\n* `daqp/`: DAQP's headers, the static archive `libdaqpstat.a` copied from the "
            "casadi wheel\n  (x86_64 only: this folder then links on x86_64 alone) and DAQP's MIT "
            "licence." if uses_daqp else "")
    return render(
        template("README.md.in"), QP_SOLVE=QP_SOLVE[fast],
        QP_NOTE=template(QP_NOTE[fast]).rstrip("\n"), DAQP_FILES=daqp,
        STATUS_NOT_OPTIMAL_TEXT=STATUS_NOT_OPTIMAL_TEXT[fast], CASADI_VERSION=ca.__version__,
        HORIZON=str(problem.horizon), DT=f"{problem.dt:g}", N_U=str(problem.n_u),
        N_CON=str(problem.n_con), DEFAULT_OPT=DEFAULT_OPT, RECORDING=RECORDING,
        CHECK_TOL=f"{CHECK_TOL:g}", CROSS_TOL=f"{CROSS_TOL:g}", BENCH_TICKS=str(BENCH_TICKS),
        HEAP_TICKS=str(HEAP_TICKS), MPC=MPC_NAME, SA=SENSE_ACTUATE_NAME,
        SIG_MPC_STEP=sig(fns[MPC_STEP]), SIG_SENSE=sig(fns[SENSE]), SIG_ACTUATE=sig(fns[ACTUATE]),
        STATUS_OK=str(STATUS_OK), STATUS_NOT_FINITE=str(STATUS_NOT_FINITE),
        STATUS_INFEASIBLE=str(STATUS_INFEASIBLE), STATUS_NOT_OPTIMAL=str(STATUS_NOT_OPTIMAL),
        SENSORS_SIZE=str(SENSORS.size), SENSORS_TABLE=_layout_table(SENSORS),
        COMMAND_SIZE=str(COMMAND.size), COMMAND_TABLE=_layout_table(COMMAND),
        MPC_INPUT_SIZE=str(MPC_INPUT.size), MPC_INPUT_TABLE=_layout_table(MPC_INPUT),
        TRUNK_STATE_SIZE=str(TRUNK_STATE.size), TRUNK_STATE_TABLE=_layout_table(TRUNK_STATE),
        MPC_PARAMS_SIZE=str(MPC_PARAMS.size), MPC_PARAMS_TABLE=_layout_table(MPC_PARAMS),
        MEMORY_SIZE=str(MEMORY.size))


# --------------------------------------------------------------------------------------------
# Export


def _generated_sources(controller: Controller) -> dict[str, str]:
    fns = {f.name(): f for f in controller.functions}
    out: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, members in ((MPC_NAME, [fns[MPC_STEP]]),
                              (SENSE_ACTUATE_NAME, [fns[SENSE], fns[ACTUATE]])):
            c_file, h_file = generate_c(name, members, Path(tmp))
            out[c_file.name] = c_file.read_text()
            out[h_file.name] = h_file.read_text()
    return out


def uses_daqp(code_files: dict[str, str]) -> bool:
    """Whether the generated C includes DAQP's headers (then the folder carries ``daqp/``)."""
    return any(_DAQP_INCLUDE.search(text) for name, text in code_files.items()
               if name.endswith((".c", ".h")))


def _code_files(controller: Controller, opt_level: str) -> tuple[dict[str, str], bool]:
    """Every text file of the folder that does not depend on the recording, and whether the
    generated C needs DAQP."""
    files = _generated_sources(controller)
    daqp = uses_daqp(files)
    files.update(tick_sources(controller.functions, defaults=True))
    subs = {"RECORDING": RECORDING, "CHECK_TOL": repr(CHECK_TOL), "CROSS_TOL": f"{CROSS_TOL:g}",
            "BENCH_TICKS": str(BENCH_TICKS), "HEAP_TICKS": str(HEAP_TICKS)}
    files["main.c"] = render(template("main.c.in"), RECORDING=RECORDING,
                             CHECK_TOL=repr(CHECK_TOL))
    files["Makefile"] = render(
        template("Makefile.in"), OPT=opt_level,
        QP_CPPFLAGS=" -Idaqp/include" if daqp else "",
        QP_LIBS="daqp/lib/libdaqpstat.a " if daqp else "",
        QP_LIB_DEPS=" daqp/lib/libdaqpstat.a" if daqp else "", **subs)
    files["CMakeLists.txt"] = render(
        template("CMakeLists.txt.in"), RECORDING=RECORDING, CHECK_TOL=repr(CHECK_TOL),
        QP_CMAKE_INCLUDES=" ${CMAKE_CURRENT_SOURCE_DIR}/daqp/include" if daqp else "",
        QP_CMAKE_LIBS=" ${CMAKE_CURRENT_SOURCE_DIR}/daqp/lib/libdaqpstat.a" if daqp else "")
    files["README.md"] = readme_text(controller, daqp)
    files.update({name: template(f"{name}.in") for name in RUNTIME_FILES})
    return files, daqp


def _file_sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def export_digest(code_files: dict[str, str], recording_key: str, controller: Controller,
                  daqp: bool) -> str:
    """Hash of the code files, the recording's key, the parameter vectors, casadi and (when it
    is copied) DAQP."""
    h = hashlib.sha256()
    for name in sorted(code_files):
        h.update(name.encode() + b"\0" + code_files[name].encode() + b"\0")
    h.update(recording_key.encode() + b"\0")
    for vec in (controller.mpc_params, controller.params, controller.mem):
        h.update(np.ascontiguousarray(vec, dtype=float).tobytes())
    h.update(ca.__version__.encode())
    if daqp:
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


def constrained_solves(controller: Controller, rec: TickRecording) -> np.ndarray:
    """(len(rec),) 1 at the ticks whose MPC solve the fast path rejected (``path`` = 1: a
    friction or force bound active), else 0 (every solve when the MPC has no fast path)."""
    out = np.zeros(len(rec))
    ticks = np.flatnonzero(rec.solved)
    if not len(ticks):
        return out
    if controller.mpc.problem.solver != FAST:
        out[ticks] = 1.0
        return out
    from scalf_casadi.codegen.bench import QpSet, fast_path_stats

    qps = QpSet("check", rec.mpc_inputs, np.zeros(len(ticks)), rec.mpc_params)
    out[ticks] = fast_path_stats(controller.mpc.problem, qps).path
    return out


def export_codegen(controller: Controller, recording: Callable[[], TickRecording],
                   recording_key: str, out: Path | None = None, *,
                   opt_level: str = DEFAULT_OPT, root: Path | None = None) -> ExportResult:
    """Write (or reuse) the self-contained C folder of ``controller``.

    Args:
        controller: the built controller (any backend: only its CasADi functions and parameter
            vectors are used).
        recording: returns the closed-loop ticks of ``make check`` (the same controller
            configuration); called only when the folder is (re)written.
        recording_key: identifies what ``recording`` records (e.g. the resolved scenario TOML);
            part of the hash.
        out: the folder (default ``root/codegen-<hash>``). An existing folder is reused if its
            manifest holds the same hash, replaced if it is an older export, refused otherwise.
        opt_level: the Makefile's default optimisation level.
        root: parent of the default folder (default ``build/``).

    Returns:
        The folder, its hash and whether it was reused.

    Raises:
        ExportError: ``out`` exists and is not a scalf codegen folder, or the recording is not
            of this controller.
    """
    code, daqp = _code_files(controller, opt_level)
    digest = export_digest(code, recording_key, controller, daqp)
    folder = Path(out) if out is not None else Path(root or BUILD_DIR) / f"codegen-{digest}"
    if _is_current(folder, digest):
        return ExportResult(folder=folder, digest=digest, reused=True)
    if folder.exists() and (not folder.is_dir() or (any(folder.iterdir())
                                                     and not (folder / "manifest.json").is_file())):
        raise ExportError(f"'{folder}' exists and is not a scalf codegen folder; "
                          "choose another --out")

    rec = recording()
    for what, mine, theirs in (("params", controller.params, rec.params),
                               ("mpc_params", controller.mpc_params, rec.mpc_params),
                               ("memory", controller.mem, rec.memory0)):
        if not np.array_equal(np.asarray(mine), np.asarray(theirs)):
            raise ExportError(f"the recording's {what} are not the exported controller's")
    constrained = constrained_solves(controller, rec)
    files = dict(code)
    files["scalf_defaults.c"] = defaults_source(controller.params, controller.mpc_params,
                                                controller.mem, rec.provenance)
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}-", dir=folder.parent))
    try:
        for name, text in files.items():
            (tmp / name).write_text(text)
        (tmp / RECORDING).write_bytes(recording_bytes(rec, constrained))
        copied: list[str] = []
        if daqp:
            (tmp / "daqp" / "lib").mkdir(parents=True)
            shutil.copytree(DAQP_HEADERS, tmp / "daqp" / "include" / "daqp")
            shutil.copy2(DAQP_ARCHIVE, tmp / "daqp" / "lib" / DAQP_ARCHIVE.name)
            shutil.copy2(DAQP_LICENSE, tmp / "daqp" / "LICENSE")
            copied = sorted(p.relative_to(tmp).as_posix() for p in (tmp / "daqp").rglob("*")
                            if p.is_file())
        manifest = {
            "name": LIBRARY, "hash": digest, "generated_by": "scalf codegen",
            "functions": {MPC_NAME: [MPC_STEP], SENSE_ACTUATE_NAME: [SENSE, ACTUATE]},
            "horizon": controller.mpc.problem.horizon, "dt": controller.mpc.problem.dt,
            "casadi": ca.__version__, "platform": f"{platform.machine()}-{platform.system()}",
            "daqp_archive_sha256": _file_sha(DAQP_ARCHIVE) if daqp else None,
            "default_opt": opt_level, "recording": rec.provenance,
            "recorded_ticks": len(rec), "constrained_solves": int(constrained.sum()),
            "files": sorted([*files, RECORDING, *copied, "manifest.json"]),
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
    """Run ``make`` in an exported folder, then ``make check``.

    Args:
        folder: an exported folder.
        opt_level: ``make OPT=...`` (default: the Makefile's).
        jobs: ``make -j``.
        cc: ``make CC=...`` (default ``$CC`` or the Makefile's ``cc``).

    Raises:
        CompilerNotFound: no ``make`` or no C compiler.
        RuntimeError: ``make`` failed, or the check did.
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
    run = subprocess.run([*cmd[:1], "-s", *cmd[2:], "check"], cwd=folder, capture_output=True,
                         text=True)
    try:
        ticks, constrained, worst = parse_check_line(run.stdout)
    except ValueError:
        raise RuntimeError(f"make check failed in {folder}:\n{run.stdout}{run.stderr}") from None
    if run.returncode != 0:
        raise RuntimeError(f"make check failed in {folder}: {run.stdout.strip()}\n{run.stderr}")
    return BuildReport(seconds=seconds, make_output=proc.stdout, check_line=run.stdout.strip(),
                       ticks=ticks, constrained=constrained, max_dtau=worst)
