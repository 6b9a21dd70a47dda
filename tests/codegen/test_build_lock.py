"""Concurrent builds of one library (Dask workers, pytest-xdist): compiled once, never torn."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

N_PROCESSES = 4

CHILD = textwrap.dedent("""
    import ctypes, sys
    import casadi as ca
    from scalf_casadi.codegen.build import CompileOptions, build_library
    x = ca.SX.sym("x", 3)
    f = ca.Function("lock_probe", [x], [ca.sumsqr(x) + 1.0])
    lib = build_library("lock_probe", [f], CompileOptions(cc=sys.argv[1], opt_level="-O0"))
    ctypes.CDLL(str(lib))  # a torn or half-written library would not load
    print(lib)
""")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="flock lock test (POSIX)")
def test_concurrent_builds_compile_once_and_all_load(tmp_path: Path):
    log = tmp_path / "cc.log"
    cc = tmp_path / "cc-logging"
    # A compiler wrapper that records each call and takes long enough for the runs to overlap.
    cc.write_text(f"#!/bin/sh\necho call >> {log}\nsleep 1\nexec gcc \"$@\"\n")
    cc.chmod(cc.stat().st_mode | stat.S_IEXEC)
    env = {**os.environ, "SCALF_BUILD_DIR": str(tmp_path / "build")}
    procs = [subprocess.Popen([sys.executable, "-c", CHILD, str(cc)], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(N_PROCESSES)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-2000:] for o in outs]
    libs = {o[0].strip() for o in outs}
    assert len(libs) == 1
    assert log.read_text().count("call") == 1
    folder = Path(libs.pop()).parent
    assert not list(folder.glob("*.tmp"))
    assert (folder / "manifest.json").is_file()


def test_an_empty_scalf_opt_means_the_default_level():
    """``SCALF_OPT=`` (set but empty) compiles at -O2: it used to pass "" to gcc, which the
    linker read as a file name ("cannot find : No such file or directory")."""
    env = dict(os.environ, SCALF_OPT="")
    out = subprocess.run([sys.executable, "-c", "from scalf_casadi.codegen.build import "
                          "CompileOptions; print(CompileOptions().flags()[0])"],
                         env=env, capture_output=True, text=True, check=True).stdout.strip()
    assert out == "-O2"
