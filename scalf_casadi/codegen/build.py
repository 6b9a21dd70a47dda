"""CasADi functions -> C -> shared library in ``<build>/<name>-<hash>/``, reused while the hash
holds.

``<build>`` is :data:`BUILD_DIR` (:func:`default_build_dir`: ``$SCALF_BUILD_DIR``, else ``build/``
of a writable source checkout, else the user cache folder).

The hash covers everything that shapes the binary: the generated C text, the compiler, its flags
and the CasADi version. A folder holds the C sources and headers (one translation unit per
function, compiled in parallel), the library and a ``manifest.json``; it is rebuilt only when
the hash changes (acados' ``is_code_reuse_possible``). The MPC's QP solver is part of the
generated C (the fast path and its dual active set); only C holding CasADi's DAQP conic links
the DAQP archive that ships in the casadi wheel.

Calls from Python go through ctypes with preallocated buffers (a few microseconds per call),
not through ``casadi.external`` (about 100 us per call, see ``shared/TOOLCHAIN.md``).
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from scalf_casadi.config import REPO_ROOT, is_source_checkout
from scalf_casadi.control.mpc import FAST_QP_INCLUDES, FAST_QP_NAME

CACHE_APP_NAME = "scalf_casadi"
"""Name of the user cache folder (``platformdirs.user_cache_path``) of an installed package."""


def default_build_dir() -> Path:
    """Root of every generated artefact (C, shared objects, FMUs, ``scalf codegen`` folders).

    In this order: ``$SCALF_BUILD_DIR`` if set; ``REPO_ROOT/build`` (ignored by git) when running
    from a source checkout whose ``build/`` can be written (or created); otherwise the user
    cache folder (``platformdirs``: ``$XDG_CACHE_HOME/scalf_casadi``, by default
    ``~/.cache/scalf_casadi`` on Linux), which is where an installed wheel builds. Generated
    files are never written into the package folder.
    """
    env = os.environ.get("SCALF_BUILD_DIR")
    if env:
        return Path(env).expanduser()
    if is_source_checkout():
        local = REPO_ROOT / "build"
        probe = local if local.exists() else REPO_ROOT
        if os.access(probe, os.W_OK | os.X_OK):
            return local
    import platformdirs

    return platformdirs.user_cache_path(CACHE_APP_NAME)


BUILD_DIR = default_build_dir()
"""The build folder of this process (:func:`default_build_dir`, decided at import)."""

CASADI_DIR = Path(ca.__file__).resolve().parent


class CompilerNotFound(RuntimeError):
    """No C compiler is available; callers fall back to CasADi's virtual machine."""


@dataclass(frozen=True)
class CompileOptions:
    """How generated C is compiled.

    Attributes:
        cc: C compiler (``$CC`` or ``gcc``).
        opt_level: optimisation flag; -O2 is the default, or ``$SCALF_OPT`` when set and not
            empty (an empty one passed "" to the linker).
        extra_flags: more compiler flags.
    """

    cc: str = os.environ.get("CC", "gcc")
    opt_level: str = os.environ.get("SCALF_OPT") or "-O2"
    extra_flags: tuple[str, ...] = ()

    def flags(self) -> list[str]:
        return [self.opt_level, "-fPIC", "-shared", "-fvisibility=default", *self.extra_flags]


DAQP_CONIC_INCLUDE = "#include <daqp/api.h>"
"""How CasADi's generated C of its DAQP conic plugin includes DAQP (the reference solver of the
benchmarks); the controller's own QP solver needs no library."""


def solver_link_flags(c_text: str = "") -> list[str]:
    """Include and link flags for generated C: libm; and DAQP from the casadi wheel (its
    x86_64 archive ``libdaqpstat.a``) only for C that holds CasADi's DAQP conic (``c_text``
    includes its header: the benchmark's reference rows), never for the controller."""
    if DAQP_CONIC_INCLUDE in c_text:
        return [f"-I{CASADI_DIR / 'include'}", f"-L{CASADI_DIR}", "-l:libdaqpstat.a", "-lm"]
    return ["-lm"]


def _uses_fast_qp(functions: list[ca.Function]) -> bool:
    return any(g.name() == FAST_QP_NAME for f in functions for g in [f, *f.find_functions()])


def generate_c(name: str, functions: list[ca.Function], out_dir: Path) -> tuple[Path, Path]:
    """Write ``name.c`` and ``name.h`` for ``functions`` into ``out_dir``.

    The MPC's fast QP path is a CasADi external whose C body is copied into the file; the
    headers it needs (:data:`~scalf_casadi.control.mpc.FAST_QP_INCLUDES`: none, it is pure C99)
    are added when it is present.
    """
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": True, "casadi_real": "double",
                                         "casadi_int": "long long int"})
    if _uses_fast_qp(functions):
        for header in FAST_QP_INCLUDES:
            gen.add_include(header)
    for f in functions:
        gen.add(f)
    out_dir.mkdir(parents=True, exist_ok=True)
    gen.generate(str(out_dir) + os.sep)
    return out_dir / f"{name}.c", out_dir / f"{name}.h"


def generate_units(name: str, functions: list[ca.Function], out_dir: Path) -> list[Path]:
    """One translation unit per function, for compiling in parallel: ``<name>_<function>.c``
    (and its ``.h``) in ``out_dir`` (:func:`generate_c` of each). Returns the C files."""
    return [generate_c(f"{name}_{f.name()}", [f], out_dir)[0] for f in functions]


def _link_flags(c_files: list[Path]) -> list[str]:
    """:func:`solver_link_flags` of the units together."""
    return solver_link_flags("".join(c.read_text() for c in c_files))


def _digest(c_files: list[Path], opts: CompileOptions,
            sources: dict[str, str] | None = None) -> str:
    h = hashlib.sha256()
    for c_file in c_files:
        h.update(c_file.name.encode() + b"\0" + c_file.read_bytes() + b"\0")
    for fname in sorted(sources or {}):
        h.update(fname.encode() + b"\0" + sources[fname].encode() + b"\0")
    h.update(json.dumps([opts.cc, opts.flags(), _link_flags(c_files), ca.__version__]).encode())
    return h.hexdigest()[:16]


def compile_jobs() -> int:
    """Compilers run at once by :func:`build_library`: ``$SCALF_JOBS``, else the CPUs this
    process may use."""
    env = os.environ.get("SCALF_JOBS")
    if env:
        return max(1, int(env))
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def compile_objects(cmds: list[list[str]], jobs: int) -> None:
    """Run the compile commands, at most ``jobs`` at once (a small ``make -j``).

    Raises:
        RuntimeError: a compiler failed (its command and output are in the message; the others
            are waited for).
    """
    pending, running, failed = list(cmds), [], []
    while pending or running:
        while pending and len(running) < jobs:
            cmd = pending.pop(0)
            running.append((cmd, subprocess.Popen(cmd, stdout=subprocess.PIPE,
                                                  stderr=subprocess.STDOUT, text=True)))
        cmd, proc = running.pop(0)
        out, _ = proc.communicate()
        if proc.returncode != 0:
            failed.append(f"{' '.join(cmd)}\n{out[-4000:]}")
            pending.clear()
    if failed:
        raise RuntimeError("\n".join(failed))


def build_library(name: str, functions: list[ca.Function],
                  opts: CompileOptions | None = None, *, sources: dict[str, str] | None = None,
                  c_name: str | None = None) -> Path:
    """Generate, compile (if the hash is new) and return the path of ``lib<name>.so``.

    Each function is its own translation unit (:func:`generate_units`); the units compile in
    parallel (:func:`compile_jobs` at once) and link into one library. ``sources``: more files
    of the library (name -> text, part of the hash), written beside the generated C; the ``.c``
    ones are compiled into the library with it (the C tick). ``c_name``: the prefix of the
    generated C files (default ``name``).

    Raises:
        CompilerNotFound: no C compiler on PATH.
        RuntimeError: the compiler failed (its output is in the message).
    """
    opts = opts or CompileOptions()
    if shutil.which(opts.cc) is None:
        raise CompilerNotFound(f"C compiler {opts.cc!r} not found")
    with tempfile.TemporaryDirectory() as tmp:
        c_files = generate_units(c_name or name, functions, Path(tmp))
        digest = _digest(c_files, opts, sources)
        folder = BUILD_DIR / f"{name}-{digest}"
        lib = folder / f"lib{name}.so"
        manifest = folder / "manifest.json"
        if lib.is_file() and manifest.is_file():
            return lib
        folder.mkdir(parents=True, exist_ok=True)
        # Several processes (Dask workers, pytest-xdist) may ask for the same build at once: one
        # writes and compiles under an exclusive lock, the others wait and then find the finished
        # library. The compiler writes a file of its own (pid in the name), renamed into place
        # when complete, so a library being written is never the one another process loads.
        with build_lock(folder / ".lock"):
            if lib.is_file() and manifest.is_file():
                return lib
            for c_file in c_files:
                shutil.copy(c_file, folder / c_file.name)
                shutil.copy(c_file.with_suffix(".h"), folder / f"{c_file.stem}.h")
            for fname, text in (sources or {}).items():
                (folder / fname).write_text(text)
            link = _link_flags(c_files)
            include = [f"-I{folder}", *(f for f in link if f.startswith("-I"))]
            compile_flags = [f for f in opts.flags() if f != "-shared"]
            # Objects and library are this process's own files (pid in the name) until renamed;
            # one unit compiles and links in one call.
            units = [str(folder / c.name) for c in c_files]
            units += [str(folder / f) for f in sorted(sources or {}) if f.endswith(".c")]
            objects = ([f"{folder / Path(c).stem}.{os.getpid()}.o" for c in units]
                       if len(units) > 1 else [])
            try:
                compile_objects([[opts.cc, *compile_flags, *include, "-c", c, "-o", o]
                                 for c, o in zip(units, objects)], compile_jobs())
                tmp_lib = f"{lib}.{os.getpid()}.tmp"
                cmd = [opts.cc, *opts.flags(), *(include if not objects else []),
                       *(objects or units), "-o", tmp_lib, *link]
                proc = subprocess.run(cmd, check=False, capture_output=True, text=True)
                if proc.returncode != 0:
                    raise RuntimeError(f"{' '.join(cmd)}\n{proc.stderr[-4000:]}")
            except RuntimeError as e:
                raise RuntimeError(f"compiling {name} failed:\n{e}") from None
            finally:
                for o in objects:
                    with contextlib.suppress(FileNotFoundError):
                        os.remove(o)
            os.replace(tmp_lib, lib)
            tmp_manifest = folder / f"manifest.{os.getpid()}.tmp"
            tmp_manifest.write_text(json.dumps({
                "name": name, "hash": digest, "functions": [f.name() for f in functions],
                "sources": [c.name for c in c_files] + sorted(sources or {}),
                "compiler": [opts.cc, *opts.flags()], "link": link,
                "casadi": ca.__version__}, indent=2))
            os.replace(tmp_manifest, manifest)
    return lib


@contextlib.contextmanager
def build_lock(lock_file: Path) -> Iterator[None]:
    """An exclusive advisory lock on ``lock_file`` (created if missing) for one build of the
    build folder: concurrent processes building the same artefact wait for each other (POSIX
    ``flock``; no lock where ``fcntl`` does not exist)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    lock_file.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_file, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


class CompiledFunction:
    """A generated CasADi function called through ctypes with preallocated dense buffers.

    ``f(*inputs) -> list of outputs`` (numpy views, valid until the next call: copy to keep).
    Inputs and outputs must be dense (the controller's functions are built so).
    """

    def __init__(self, lib: ctypes.CDLL, f: ca.Function) -> None:
        name = f.name()
        for i in range(f.n_in()):
            if not f.sparsity_in(i).is_dense():
                raise ValueError(f"{name}: input {f.name_in(i)} is not dense")
        for i in range(f.n_out()):
            if not f.sparsity_out(i).is_dense():
                raise ValueError(f"{name}: output {f.name_out(i)} is not dense")
        self.name = name
        self._fn = getattr(lib, name)
        i64 = ctypes.c_longlong
        sz = [i64() for _ in range(4)]
        getattr(lib, f"{name}_work")(*[ctypes.byref(s) for s in sz])
        n_arg, n_res, n_iw, n_w = (max(int(s.value), 1) for s in sz)
        dbl_p = ctypes.POINTER(ctypes.c_double)
        self._inputs = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self._outputs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        self._arg = (dbl_p * n_arg)(*[a.ctypes.data_as(dbl_p) for a in self._inputs])
        self._res = (dbl_p * n_res)(*[r.ctypes.data_as(dbl_p) for r in self._outputs])
        self._iw = np.zeros(n_iw, dtype=np.int64)
        self._w = np.zeros(n_w)
        self._fn.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
        self._fn.restype = ctypes.c_int
        getattr(lib, f"{name}_incref")()
        checkout = getattr(lib, f"{name}_checkout")
        checkout.restype = ctypes.c_int
        self._mem = checkout()
        self._ptrs = (ctypes.addressof(self._arg), ctypes.addressof(self._res),
                      self._iw.ctypes.data, self._w.ctypes.data, self._mem)

    @property
    def inputs(self) -> list[np.ndarray]:
        """The input buffers (write into them, then :meth:`call`)."""
        return self._inputs

    @property
    def outputs(self) -> list[np.ndarray]:
        """The output buffers (overwritten by every call)."""
        return self._outputs

    def bind_input(self, i: int, array: np.ndarray) -> None:
        """Read input ``i`` from ``array`` (float64, contiguous, its size) from now on, e.g.
        another function's output buffer: chained calls without a copy."""
        self._inputs[i] = self._checked(array, self._inputs[i].size, f"input {i}")
        self._arg[i] = array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def bind_output(self, i: int, array: np.ndarray) -> None:
        """Write output ``i`` into ``array`` (float64, contiguous, its size) from now on. It must
        not be one of this function's own inputs."""
        self._outputs[i] = self._checked(array, self._outputs[i].size, f"output {i}")
        self._res[i] = array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def _checked(self, array: np.ndarray, size: int, what: str) -> np.ndarray:
        if (array.dtype != np.float64 or not array.flags.c_contiguous or array.size != size):
            raise ValueError(f"{self.name}: {what} needs a contiguous float64 array of {size}")
        return array

    @property
    def raw_call(self) -> tuple:
        """``(fn, args)``: ``fn(*args)`` runs on the buffers and returns the C status (0: ok);
        for a caller's hot loop (one Python call less than :meth:`call`)."""
        return self._fn, self._ptrs

    def call(self) -> list[np.ndarray]:
        """Run on the current input buffers; returns the output buffers."""
        if self._fn(*self._ptrs) != 0:
            raise RuntimeError(f"{self.name} returned an error")
        return self._outputs

    def __call__(self, *args) -> list[np.ndarray]:
        for buf, a in zip(self._inputs, args):
            if buf is not a:
                np.copyto(buf, a, casting="unsafe") if np.ndim(a) else buf.fill(a)
        if self._fn(*self._ptrs) != 0:
            raise RuntimeError(f"{self.name} returned an error")
        return self._outputs


def load_functions(name: str, functions: list[ca.Function],
                   opts: CompileOptions | None = None, *, sources: dict[str, str] | None = None,
                   c_name: str | None = None) -> dict[str, CompiledFunction]:
    """Build (or reuse) the library of ``functions`` (and ``sources``, see
    :func:`build_library`) and return callables by function name (each call returns new
    callables with buffers of their own)."""
    return {f.name(): CompiledFunction(lib, f)
            for lib in [load_library(name, functions, opts, sources=sources, c_name=c_name)]
            for f in functions}


def load_library(name: str, functions: list[ca.Function], opts: CompileOptions | None = None,
                 *, sources: dict[str, str] | None = None,
                 c_name: str | None = None) -> ctypes.CDLL:
    """:func:`build_library` (remembered per process), loaded through ctypes."""
    opts = opts or CompileOptions()
    src_key = tuple(sorted((sources or {}).items()))
    key = (name, tuple(id(f) for f in functions), opts, str(BUILD_DIR), src_key, c_name)
    hit = _LIBRARIES.get(key)
    if hit is None or not hit[0].is_file():
        # The same Function objects (a process-level cache of the controller's graphs) give
        # the same library: skip generating 1 MB of C again only to hash it.
        hit = (build_library(name, functions, opts, sources=sources, c_name=c_name),
               tuple(functions))
        _LIBRARIES[key] = hit
        while len(_LIBRARIES) > MAX_CACHED_LIBRARIES:
            _LIBRARIES.pop(next(iter(_LIBRARIES)))
    return ctypes.CDLL(str(hit[0]))


MAX_CACHED_LIBRARIES = 16
"""Libraries remembered by :func:`load_functions` in one process."""
_LIBRARIES: dict[tuple, tuple[Path, tuple[ca.Function, ...]]] = {}
"""(name, function ids, options, build folder) -> (library, the functions, kept alive so their
ids are not reused)."""
