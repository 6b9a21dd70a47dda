"""The bad-input catalogue (docs/robustness.md): every kind is exit 2 and one line, no traceback.

Each case runs the real entry point ``python -m scalf_casadi.cli`` in a subprocess. None of them
may start a simulation: the subprocesses get a ``sitecustomize`` that makes importing the closed
loop (``scalf_casadi.sim.loop``) fail, so a case that got as far as simulating would exit 1, not 2
(``test_the_guard_stops_a_simulation`` checks the guard itself). The cases run four at a time in
one module fixture (about 0.4 s each, a few seconds in all).
"""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from scalf_casadi.config import REPO_ROOT

GUARD = '''
import importlib.abc, sys

class _NoSimulation(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "scalf_casadi.sim.loop":
            raise ImportError("test guard: bad input must not start a simulation")
        return None

sys.meta_path.insert(0, _NoSimulation())
'''

FILES = {
    "malformed.toml": b"duration = [1,\n",
    "duplicate.toml": b"duration = 1\nduration = 2\n",
    "unknown-key.toml": b"[plant]\nmasss = 300\n",
    "unknown-section.toml": b"[plants]\ntrunk_mass = 300\n",
    "string.toml": b'duration = "ten"\n',
    "nan.toml": b"duration = nan\n",
    "section-value.toml": b"pendulum = 3\n",
    "direction.toml": b'[[pendulum.impacts]]\ntime = 1.0\ndirection = "up"\n',
    "impact-key.toml": b'[[pendulum.impacts]]\ntime = 1.0\nside = "left"\n',
    "latin1.toml": 'description = "Schwerlast-Vierbeiner f\u00fcr M\u00fcll"\n'.encode("latin-1"),
    "payload-outside.toml": b"[payload]\nmass = 50.0\nposition = [0.9, 0.0]\n",
    "unload-first.toml": b"[payload]\nmass = 50.0\nload_time = 5.0\nunload_time = 2.0\n",
    "a-file": b"not a folder\n",
    "not-a-log.npz": b"hello\n",
}
FOLDERS = ("a-folder", "folder.toml")

RUN = ("run", "trot-in-place")
# (kind, arguments, words the one line must hold: the problem and what is allowed)
CASES = [
    # Scenario files
    ("unknown scenario name", ["run", "no-such-scenario"],
     ["no such shipped scenario", "trot-in-place"]),
    ("missing scenario file", ["run", "missing.toml"], ["missing.toml", "does not exist"]),
    ("a folder as the scenario", ["run", "a-folder"], ["is a folder", "TOML file"]),
    ("a folder named like a TOML file", ["run", "folder.toml"], ["is a folder", "TOML file"]),
    ("malformed TOML", ["run", "malformed.toml"], ["malformed TOML", "at end of document"]),
    ("duplicate key in TOML", ["run", "duplicate.toml"], ["malformed TOML", "line 2"]),
    ("non-UTF-8 file", ["run", "latin1.toml"], ["not UTF-8 text", "byte"]),
    ("unknown key", ["run", "unknown-key.toml"],
     ["plant.masss: unknown key", "allowed in plant:", "trunk_mass"]),
    ("unknown section", ["run", "unknown-section.toml"],
     ["plants: unknown key", "allowed in the top level", "plant"]),
    ("a string where a number is expected (file)", ["run", "string.toml"],
     ["duration: expected a number", "'ten'"]),
    ("NaN in a file", ["run", "nan.toml"], ["duration: must be a finite number", "nan"]),
    ("a value where a table is expected", ["run", "section-value.toml"],
     ["pendulum: expected a table", "3"]),
    ("unknown pendulum direction", ["run", "direction.toml"],
     ["pendulum.impacts[0].direction", "'up' is not one of", "'left'", "'back'"]),
    ("unknown key in a list of tables", ["run", "impact-key.toml"],
     ["pendulum.impacts[0].side: unknown key", "time, direction"]),
    ("payload outside the trunk (x)", ["run", "payload-outside.toml"],
     ["payload.position[0]", "out of range", "<= 0.68"]),
    ("payload outside the trunk (y)", [*RUN, "--set", "payload.position=[0.0,0.4]"],
     ["payload.position[1]", "outside the trunk footprint", "<= 0.285"]),
    ("payload unloaded before it is loaded", ["run", "unload-first.toml"],
     ["payload.unload_time", "negative (never) or >= load_time + 0.2 s"]),
    # Values given with --set
    ("NaN", [*RUN, "--set", "duration=nan"], ["duration: must be a finite number", "nan"]),
    ("inf", [*RUN, "--set", "duration=inf"], ["duration: must be a finite number", "inf"]),
    ("-inf", [*RUN, "--set", "controller.mpc.mu=-inf"],
     ["controller.mpc.mu: must be a finite number", "-inf"]),
    ("negative mass", [*RUN, "--set", "plant.trunk_mass=-300"],
     ["plant.trunk_mass: -300 is out of range", "> 0.0"]),
    ("zero payload-bob mass", [*RUN, "--set", "pendulum.mass=0"],
     ["pendulum.mass: 0 is out of range", "> 0.0"]),
    ("mu = 0", [*RUN, "--set", "controller.mpc.mu=0"],
     ["controller.mpc.mu: 0 is out of range", "> 0.0 and <= 2.0"]),
    ("mu < 0", [*RUN, "--set", "controller.mpc.mu=-0.5"],
     ["controller.mpc.mu: -0.5 is out of range", "> 0.0"]),
    ("floor friction 0", [*RUN, "--set", "plant.friction=0"],
     ["plant.friction: 0 is out of range", "> 0.0 and <= 3.0"]),
    ("horizon 0", [*RUN, "--set", "controller.mpc.horizon=0"],
     ["controller.mpc.horizon: 0 is out of range", ">= 1 and <= 50"]),
    ("horizon not an integer", [*RUN, "--set", "controller.mpc.horizon=2.5"],
     ["controller.mpc.horizon: expected an integer", "2.5"]),
    ("duration 0", [*RUN, "--set", "duration=0"],
     ["duration: 0 is out of range", "> 0.0 and <= 3600.0"]),
    ("negative duration", [*RUN, "--set", "duration=-5"],
     ["duration: -5 is out of range", "> 0.0"]),
    ("duration too long", [*RUN, "--set", "duration=1e9"], ["duration:", "<= 3600.0"]),
    ("negative seed", [*RUN, "--set", "seed=-1"], ["seed: -1 is out of range", ">= 0"]),
    ("a string where a number is expected", [*RUN, "--set", "duration=ten"],
     ["duration: expected a number", "'ten'"]),
    ("a boolean where a number is expected", [*RUN, "--set", "duration=true"],
     ["duration: expected a number", "True"]),
    ("a number where a boolean is expected", [*RUN, "--set", "controller.adapt_com=1"],
     ["controller.adapt_com: expected true or false", "1"]),
    ("a list of the wrong length", [*RUN, "--set", "command.velocity=[0.5,0]"],
     ["command.velocity: expected an array of 3 numbers", "[0.5, 0]"]),
    ("a wrong element in a list", [*RUN, "--set", 'command.velocity=[0.5,"fast",0]'],
     ["command.velocity[1]: expected a number", "'fast'"]),
    ("a velocity command out of range", [*RUN, "--set", "command.velocity=[5,0,0]"],
     ["command.velocity[0]: 5 is out of range", ">= -3.0 and <= 3.0"]),
    ("an unknown choice", [*RUN, "--set", "controller.backend=gpu"],
     ["controller.backend: 'gpu' is not one of", "'compiled'", "'casadi'"]),
    ("a duty factor the MPC cannot do", [*RUN, "--set", "controller.gait.duty=0.6"],
     ["controller.gait.duty: 0.6 is out of range", ">= 0.5 and <= 0.5"]),
    ("a controller rate that does not divide the plant rate",
     [*RUN, "--set", "controller.rate_hz=300"],
     ["controller.rate_hz", "not an integer divisor", "1000 Hz"]),
    ("negative noise", [*RUN, "--set", "noise.force_std=-1"],
     ["noise.force_std: -1 is out of range", ">= 0.0"]),
    ("no moving-load waypoint", [*RUN, "--set", "moving_load.waypoints=[]"],
     ["moving_load.waypoints", "at least one [x, y] waypoint"]),
    ("moving-load waypoint off the trunk", [*RUN, "--set", "moving_load.waypoints=[[0,0.5]]"],
     ["moving_load.waypoints[0][1]", "outside the trunk footprint", "<= 0.285"]),
    ("an unknown pendulum direction (--set)",
     [*RUN, "--set", 'pendulum.impacts=[{time=1.0,direction="up"}]'],
     ["pendulum.impacts[0].direction", "'up' is not one of", "'front'"]),
    # Malformed --set
    ("--set without '='", [*RUN, "--set", "duration"], ["expected KEY=VALUE", "duration=5"]),
    ("--set with a bad key", [*RUN, "--set", "1x=2"],
     ["'1x' is not a dotted key", "controller.mpc.horizon"]),
    ("--set with an empty key", [*RUN, "--set", "=3"], ["is not a dotted key"]),
    ("--set with an empty part in the key", [*RUN, "--set", "controller..mu=1"],
     ["'controller..mu' is not a dotted key"]),
    ("--set with a bad value", [*RUN, "--set", "duration=[1,"],
     ["'[1,' is not a TOML value", "quoted string"]),
    ("--set with no value", [*RUN, "--set", "duration="],
     ["'' is not a TOML value", "numbers, true/false"]),
    ("--set unknown key", [*RUN, "--set", "controller.mpc.horizonn=5"],
     ["controller.mpc.horizonn: unknown key", "allowed in controller.mpc:", "horizon"]),
    ("--set into a value as if it were a table", [*RUN, "--set", "duration.x=1"],
     ["duration is a value, not a table", "controller.mpc.horizon"]),
    ("--set a table to a value", [*RUN, "--set", "controller.mpc=5"],
     ["controller.mpc: expected a table", "5"]),
    ("--set missing its argument", [*RUN, "--set"], ["--set: expected one argument"]),
    # Output folder and logs
    ("unwritable output folder (under a file)", [*RUN, "--out", "a-file/out"],
     ["output folder 'a-file/out' is not writable", "Not a directory"]),
    ("output folder is a file", [*RUN, "--out", "a-file"],
     ["output folder 'a-file' is a file", "give a folder"]),
    ("plot: missing log", ["plot", "missing.npz"],
     ["log 'missing.npz' does not exist", "log.npz.parts/", "the run's folder"]),
    ("plot: not a log", ["plot", "not-a-log.npz"],
     ["'not-a-log.npz' is not a scalf run log", "written by 'scalf run'"]),
    ("plot: a folder without a log", ["plot", "a-folder"], ["does not exist", "run's folder"]),
    # The command line itself
    ("unknown subcommand", ["frobnicate"], ["invalid choice: 'frobnicate'", "'run'"]),
    ("no subcommand", [], ["required: COMMAND", "scalf --help"]),
    ("unknown option", [*RUN, "--frobnicate"], ["unrecognized arguments: --frobnicate"]),
    ("missing scenario argument", ["run"], ["required: SCENARIO", "scalf run --help"]),
    ("bench: non-numeric duration", ["bench", "--duration", "abc"],
     ["--duration: invalid float value: 'abc'"]),
    ("bench: NaN duration", ["bench", "--duration", "nan"], ["duration: must be a finite number"]),
    ("bench: negative duration", ["bench", "--duration", "-1"],
     ["duration: -1.0 is out of range", "> 0.0"]),
    ("bench: unknown key", ["bench", "--set", "nope=1"], ["nope: unknown key"]),
    ("reproduce: zero workers", ["reproduce", "--workers", "0"],
     ["--workers must be at least 1", "got 0"]),
    ("reproduce: workers and scheduler together",
     ["reproduce", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
     ["--workers and --scheduler exclude each other"]),
]
IDS = [kind for kind, _, _ in CASES]
assert len(set(IDS)) == len(IDS), "every kind once"


def _run(args: list[str], cwd: Path, guard: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(guard), *filter(None, [os.environ.get("PYTHONPATH")])])}
    return subprocess.run([sys.executable, "-m", "scalf_casadi.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> tuple[Path, Path]:
    work = tmp_path_factory.mktemp("bad-input")
    for name, content in FILES.items():
        (work / name).write_bytes(content)
    for name in FOLDERS:
        (work / name).mkdir()
    guard = tmp_path_factory.mktemp("guard")
    (guard / "sitecustomize.py").write_text(GUARD)
    return work, guard


@pytest.fixture(scope="module")
def answers(workdir) -> dict[str, subprocess.CompletedProcess]:
    work, guard = workdir
    with ThreadPoolExecutor(max_workers=4) as pool:
        done = pool.map(lambda case: _run(case[1], work, guard), CASES)
        return dict(zip(IDS, done))


def test_the_catalogue_has_at_least_20_kinds():
    assert len(CASES) >= 20


@pytest.mark.parametrize("kind, args, words", CASES, ids=IDS)
def test_bad_input_is_exit_2_and_one_line(answers, workdir, kind, args, words):
    r = answers[kind]
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout
    assert r.stdout == "", r.stdout
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    line = lines[0]
    assert line.startswith("scalf: error: "), line
    for w in words:
        assert w in line, f"{w!r} not in {line!r}"
    assert not (workdir[0] / "results").exists(), "bad input writes nothing"


def test_the_guard_stops_a_simulation(workdir):
    """A good run under the guard fails with exit 1: so exit 2 above means no simulation."""
    work, guard = workdir
    r = _run([*RUN, "--set", "duration=0.1", "--out", str(work / "guarded")], work, guard)
    assert r.returncode == 1 and "test guard" in r.stderr, r.stderr


def test_the_catalogue_is_documented():
    doc = (REPO_ROOT / "docs" / "robustness.md").read_text()
    missing = [kind for kind in IDS if f"| {kind} |" not in doc]
    assert not missing, f"kinds missing from docs/robustness.md: {missing}"
