"""The command line: ``scalf codegen`` and ``scalf bench --solvers``."""

from __future__ import annotations

import json

import pytest

from scalf_casadi.cli import main
from scalf_casadi.codegen.bench import FAST, SOLVERS

pytestmark = pytest.mark.slow


def test_codegen_writes_builds_checks_and_then_reuses(tmp_path, capsys):
    out = tmp_path / "mpc"
    # --opt O1: the Makefile's default level, chosen low here to keep CI's compile short.
    assert main(["codegen", "--out", str(out), "--opt", "O1"]) == 0
    first = capsys.readouterr().out
    assert first.startswith(f"wrote: {out}/") and "make check: checked " in first
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["default_opt"] == "-O1" and "pendulum" in manifest["recording"]
    assert (out / "main").is_file()

    assert main(["codegen", "--out", str(out), "--opt", "O1", "--no-build"]) == 0
    assert capsys.readouterr().out.startswith(f"up to date: {out}/")


def test_codegen_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    target = tmp_path / "a-file"
    target.write_text("not a folder")
    assert main(["codegen", "--out", str(target), "--no-build"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("scalf: error:") and err.count("\n") == 1
    assert main(["codegen", "--opt", "O9"]) == 2
    assert main(["codegen", "--scenario", "no-such-scenario", "--no-build"]) == 2


def test_bench_solvers_prints_the_table(capsys):
    assert main(["bench", "--solvers", "--duration", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "[trot]" in out and "QPs recorded from trot-forward" in out
    assert "[pendulum]" in out and "QPs recorded from pendulum" in out
    assert "reference qpoases" in out and "x qpOASES median" in out
    for name in SOLVERS:
        assert out.count(f"\n{name}  ") == 2, name  # one table row per QP set
    assert out.count("took the constrained path") == 2
    assert f"{FAST} median" in out and "x faster" in out and "required 2x" in out
