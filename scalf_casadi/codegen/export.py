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

The text files other than the generated C are rendered from the package's templates
(``scalf_casadi/codegen/templates/``: ``main.c.in``, ``Makefile.in``, ``README*.md.in``).

The folder is keyed by a hash of everything that shapes it (the generated C, the templates,
the casadi version, the DAQP archive, the configuration the example is recorded from):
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
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from scalf_casadi.codegen.build import BUILD_DIR, CASADI_DIR, CompilerNotFound, generate_c
from scalf_casadi.control.controller import AUX, CTRL_PARAMS, ESTIMATE, MEMORY, Controller
from scalf_casadi.control.mpc import (
    FAST,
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

RUNTIME_FILES = ("scalf_rt.c", "scalf_packet.h", "scalf_tick_shim.c", "scalf_tick_shim.h")
"""The real-time runtime ``scalf_rt`` (``make scalf_rt``), copied from the templates as they are."""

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


TEMPLATES = "templates"
"""Package-data folder of the text templates (``scalf_casadi/codegen/templates/``)."""


def template(name: str) -> str:
    """The text of a template file of the package (``main.c.in``, ``Makefile.in``,
    ``README.md.in``); ``@KEY@`` placeholders are filled by :func:`_render`."""
    return resources.files("scalf_casadi.codegen").joinpath(TEMPLATES, name).read_text()


#: README text that depends on the MPC's QP solver: [CasADi's DAQP conic, the fast path]; the
#: paragraph on the QP solver is the template ``README-qp-daqp.md.in`` / ``README-qp-fast.md.in``.
QP_SOLVE = ("solve the QP with DAQP", "solve the QP: fast path, else DAQP")
STATUS_NOT_OPTIMAL_TEXT = (
    "KKT conditions not met (checked\n  inside the function, tolerances in kN units). On a "
    "non-zero status keep the previous forces.",
    "not solved (the Hessian is not\n  positive definite, or DAQP hit its cycle or iteration "
    "limit). On a non-zero status keep\n  the previous forces.")
QP_NOTE = ("README-qp-daqp.md.in", "README-qp-fast.md.in")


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

    fast = problem.solver == FAST
    return _render(
        template("README.md.in"), QP_SOLVE=QP_SOLVE[fast],
        QP_NOTE=template(QP_NOTE[fast]).rstrip("\n"),
        STATUS_NOT_OPTIMAL_TEXT=STATUS_NOT_OPTIMAL_TEXT[fast], CASADI_VERSION=ca.__version__,
        HORIZON=str(l_h),
        DT=f"{problem.dt:g}", N_U=str(n_u), N_CON=str(problem.n_con), DEFAULT_OPT=DEFAULT_OPT,
        EXAMPLE_INPUT=EXAMPLE_INPUT, EXPECTED_OUTPUT=EXPECTED_OUTPUT, MPC=MPC_NAME,
        MPC_STEP=MPC_STEP, CTL=CONTROLLER_NAME, SENSE=SENSE, ACTUATE=ACTUATE,
        SIG_MPC_STEP=sig(step), SIG_SENSE=sig(fns[SENSE]), SIG_ACTUATE=sig(fns[ACTUATE]),
        STATUS_OK=str(STATUS_OK), STATUS_NOT_FINITE=str(STATUS_NOT_FINITE),
        STATUS_INFEASIBLE=str(STATUS_INFEASIBLE), STATUS_NOT_OPTIMAL=str(STATUS_NOT_OPTIMAL),
        MPC_INPUT_SIZE=str(MPC_INPUT.size), MPC_INPUT_TABLE=_layout_table(MPC_INPUT),
        TRUNK_STATE_SIZE=str(TRUNK_STATE.size), TRUNK_STATE_TABLE=_layout_table(TRUNK_STATE),
        MPC_PARAMS_SIZE=str(MPC_PARAMS.size), MPC_PARAMS_TABLE=_layout_table(MPC_PARAMS))


def _render(text: str, **subs: str) -> str:
    """Fill the ``@KEY@`` placeholders of a template; a placeholder left unfilled raises."""
    for key, value in subs.items():
        text = text.replace(f"@{key}@", value)
    left = re.findall(r"@[A-Z][A-Z0-9_]*@", text)
    if left:
        raise ValueError(f"template placeholders left unfilled: {sorted(set(left))}")
    return text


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
    files["main.c"] = _render(template("main.c.in"), CHECK_TOL=repr(CHECK_TOL_N),
                              N_U_ALL=str(n_u_all), EXAMPLE_INPUT=EXAMPLE_INPUT,
                              U0_NAMES=", ".join(f'"{n}"' for n in U0_NAMES))
    files["Makefile"] = _render(template("Makefile.in"), OPT=opt_level, MPC=MPC_NAME,
                                CTL=CONTROLLER_NAME, EXAMPLE_INPUT=EXAMPLE_INPUT,
                                EXPECTED_OUTPUT=EXPECTED_OUTPUT)
    files["README.md"] = readme_text(controller)
    files.update({name: template(f"{name}.in") for name in RUNTIME_FILES})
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

