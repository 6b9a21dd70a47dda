"""The package installs from a wheel and runs from an empty folder, with no source tree.

The slow test builds the wheel from a clean copy of the sources, installs it with ``--no-deps``
into a fresh virtual environment that sees this interpreter's packages (so casadi, mujoco,
pinocchio... are not installed again) and runs the ``scalf`` of that environment from an empty
folder: ``scalf list``, a 2 s ``scalf run com-offset`` and ``scalf fmu controller``. Without
``SCALF_BUILD_DIR`` the generated code must land in the user cache folder (``platformdirs``;
``XDG_CACHE_HOME`` points it at a temporary folder here), not next to the installed package.

The fast tests check the order in which :func:`~scalf_casadi.codegen.build.default_build_dir`
decides.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

from scalf_casadi import config
from scalf_casadi.codegen import build

SKIP_PARTS = ("__pycache__",)
SKIP_SUFFIXES = (".pyc", ".so", ".o")


def _package_files() -> set[str]:
    """Every file of the source package folder, relative to its parent (``scalf_casadi/...``)."""
    out = set()
    for p in config.PACKAGE_DIR.rglob("*"):
        rel = p.relative_to(config.PACKAGE_DIR.parent)
        if p.is_file() and not set(rel.parts) & set(SKIP_PARTS) and p.suffix not in SKIP_SUFFIXES:
            out.add(rel.as_posix())
    return out


# ------------------------------------------------------------------------------------------
# default_build_dir: SCALF_BUILD_DIR > writable checkout's build/ > user cache


def test_scalf_build_dir_overrides_everything(monkeypatch, tmp_path):
    monkeypatch.setenv("SCALF_BUILD_DIR", str(tmp_path / "b"))
    assert build.default_build_dir() == tmp_path / "b"


def test_a_writable_source_checkout_builds_into_its_build_folder(monkeypatch):
    monkeypatch.delenv("SCALF_BUILD_DIR", raising=False)
    if not config.is_source_checkout():
        pytest.skip("not run from a source checkout")
    if not os.access(config.REPO_ROOT, os.W_OK):
        pytest.skip("the checkout is read-only")
    assert build.default_build_dir() == config.REPO_ROOT / "build"


def test_an_installed_or_read_only_package_builds_into_the_user_cache(monkeypatch, tmp_path):
    monkeypatch.delenv("SCALF_BUILD_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    cache = tmp_path / "cache" / build.CACHE_APP_NAME
    monkeypatch.setattr(build, "is_source_checkout", lambda: False)
    assert build.default_build_dir() == cache
    # a checkout whose folder cannot be written falls back to the cache too
    monkeypatch.setattr(build, "is_source_checkout", lambda: True)
    monkeypatch.setattr(build.os, "access", lambda path, mode: False)
    assert build.default_build_dir() == cache


def test_the_checkout_is_recognised_by_its_pyproject(monkeypatch, tmp_path):
    config.is_source_checkout.cache_clear()
    try:
        monkeypatch.setattr(config, "REPO_ROOT", tmp_path)
        assert not config.is_source_checkout()           # site-packages: no pyproject.toml
        config.is_source_checkout.cache_clear()
        (tmp_path / "pyproject.toml").write_text('[project]\nname = "someone-else"\n')
        assert not config.is_source_checkout()
        config.is_source_checkout.cache_clear()
        (tmp_path / "pyproject.toml").write_text('[project]\nname = "scalf_casadi"\n')
        assert config.is_source_checkout()
    finally:
        config.is_source_checkout.cache_clear()


def test_an_installed_package_reports_no_git_revision(monkeypatch):
    """Installed, the package folder may sit inside some other repository: no revision is read
    (the report then says "unknown"); from the checkout it is the checkout's."""
    from scalf_casadi.report import reproduce

    monkeypatch.setattr(reproduce, "is_source_checkout", lambda: False)
    assert reproduce._git_revision() is None


# ------------------------------------------------------------------------------------------
# The wheel, installed into a fresh environment


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel, built from a clean copy of the sources (no stale setuptools build/ folder)."""
    if not config.is_source_checkout():
        pytest.skip("needs the source checkout (pyproject.toml)")
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(config.REPO_ROOT / name, src / name)
    shutil.copytree(config.PACKAGE_DIR, src / "scalf_casadi",
                    ignore=shutil.ignore_patterns(*SKIP_PARTS, *[f"*{s}" for s in SKIP_SUFFIXES]))
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q",
                           "-w", str(tmp / "dist")], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    (whl,) = (tmp / "dist").glob("scalf_casadi-*.whl")
    return whl


def _make_venv(folder: Path) -> Path:
    """A virtual environment that sees this interpreter's packages; returns its python."""
    venv.EnvBuilder(system_site_packages=True, with_pip=False).create(folder)
    py = folder / "bin" / "python"
    # If this interpreter runs in a virtual environment itself, its packages are not the
    # system site: add its site folders (processing their .pth files, e.g. pinocchio's cmeel).
    # They come after the new environment's own site-packages, so the wheel's package wins.
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                              "['purelib'])"], capture_output=True, text=True,
                             check=True).stdout.strip()
    dirs = [d for d in site.getsitepackages() if Path(d).is_dir()]
    (Path(purelib) / "zz_parent_site.pth").write_text(
        "import site; " + "; ".join(f"site.addsitedir({d!r})" for d in dirs) + "\n")
    return py


@pytest.mark.slow
def test_the_wheel_holds_every_file_of_the_package(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {n for n in names if n.startswith("scalf_casadi/")}
    files = _package_files()
    assert files - shipped == set(), "missing from the wheel"
    assert shipped - files == set(), "in the wheel but not in the package folder"
    for data in ("scalf_casadi/py.typed", "scalf_casadi/scenarios/com-offset.toml",
                 "scalf_casadi/models/scalf3/scene.xml",
                 "scalf_casadi/fmu/sources/plant/model.c",
                 "scalf_casadi/codegen/templates/Makefile.in"):
        assert data in shipped, data


@pytest.mark.slow
def test_installed_wheel_lists_runs_and_builds_an_fmu_from_an_empty_folder(wheel, tmp_path):
    py = _make_venv(tmp_path / "venv")
    scalf = tmp_path / "venv" / "bin" / "scalf"
    proc = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q",
                           "--no-deps", "--no-index", str(wheel)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert scalf.is_file()

    work, cache = tmp_path / "empty", tmp_path / "xdg-cache"
    work.mkdir()
    env = {k: v for k, v in os.environ.items()
           if k not in ("SCALF_BUILD_DIR", "PYTHONPATH", "PYTHONHOME")}
    # -O0: the two compiles of the controller C take ~7 s each instead of ~12 s at -O1
    env.update(XDG_CACHE_HOME=str(cache), SCALF_OPT="-O0", SCALF_FMU_OPT="-O0", MPLBACKEND="Agg")

    where = subprocess.run([str(py), "-c", "import scalf_casadi, scalf_casadi.codegen.build as b, "
                            "scalf_casadi.config as c; print(scalf_casadi.__file__); "
                            "print(b.BUILD_DIR); print(c.is_source_checkout())"],
                           cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert where.returncode == 0, where.stderr[-3000:]
    pkg_file, build_dir, checkout = where.stdout.split("\n")[:3]
    assert Path(pkg_file).resolve().is_relative_to((tmp_path / "venv").resolve()), pkg_file
    assert Path(build_dir) == cache / build.CACHE_APP_NAME
    assert checkout == "False"

    listing = subprocess.run([str(scalf), "list"], cwd=work, env=env, capture_output=True,
                             text=True, timeout=120)
    assert listing.returncode == 0, listing.stderr[-3000:]
    listed = {line.split()[0] for line in listing.stdout.splitlines() if line.strip()}
    assert listed == {p.stem for p in config.SCENARIO_DIR.glob("*.toml")}

    # the two compiles (controller library, controller FMU) run side by side
    run = subprocess.Popen([str(scalf), "run", "com-offset", "--set", "duration=2", "--quiet",
                            "--out", "run"], cwd=work, env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    fmu = subprocess.run([str(scalf), "fmu", "controller", "--out", "fmu"], cwd=work, env=env,
                         capture_output=True, text=True, timeout=900)
    run_out, run_err = run.communicate(timeout=900)
    assert run.returncode == 0, run_out[-3000:] + run_err[-3000:]
    metrics = json.loads((work / "run" / "metrics.json").read_text())
    assert metrics["scenario"] == "com-offset" and metrics["completed"]
    assert metrics["sim_time_s"] == pytest.approx(2.0, abs=2e-3)
    assert fmu.returncode == 0, fmu.stdout[-3000:] + fmu.stderr[-3000:]
    assert (work / "fmu" / "scalf3_controller.fmu").is_file()

    # generated code went to the user cache: not into the package, not into the empty folder
    built = {p.name.rsplit("-", 1)[0] for p in (cache / build.CACHE_APP_NAME).iterdir()}
    assert {"scalf_controller", "fmu", "fmu-obj"} <= built, built
    assert sorted(p.name for p in work.iterdir()) == ["fmu", "run"]
    site_pkg = Path(pkg_file).parent.parent
    assert not (site_pkg / "build").exists()
