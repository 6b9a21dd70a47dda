"""Dependencies point one way (STYLE.md): checked by walking the imports of every source file."""

from __future__ import annotations

import ast
from pathlib import Path

import scalf_casadi

PKG = Path(scalf_casadi.__file__).resolve().parent
MUJOCO_ALLOWED = ("scalf_casadi/plant/", "scalf_casadi/sim/", "scalf_casadi/cli.py")


def _imports(source: str, package: list[str]) -> set[str]:
    """Absolute names of every module a source in ``package`` imports (relative ones resolved)."""
    names = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            mod = ".".join([*base, *([node.module] if node.module else [])])
            names.add(mod)
            names.update(f"{mod}.{a.name}" for a in node.names)  # `from pkg import module`
    return names


def _sources() -> dict[str, set[str]]:
    out = {}
    for p in PKG.rglob("*.py"):
        rel = p.relative_to(PKG.parent)
        out[rel.as_posix()] = _imports(p.read_text(), list(rel.parts[:-1]))
    return out


def _uses(names: set[str], *modules: str) -> list[str]:
    return sorted(n for n in names for m in modules if n == m or n.startswith(m + "."))


def test_only_plant_sim_and_cli_import_mujoco():
    bad = {f: _uses(names, "mujoco") for f, names in _sources().items()
           if _uses(names, "mujoco") and not f.startswith(MUJOCO_ALLOWED)}
    assert not bad, f"mujoco imported outside plant/, sim/ and cli.py: {bad}"


def test_model_and_kinematics_know_nothing_of_control_or_estimation():
    forbidden = ("scalf_casadi.control", "scalf_casadi.estimation")
    bad = {f: _uses(names, *forbidden) for f, names in _sources().items()
           if f.startswith(("scalf_casadi/model/", "scalf_casadi/kinematics/"))
           and _uses(names, *forbidden)}
    assert not bad, f"model/ or kinematics/ imports control/ or estimation/: {bad}"


def test_the_walker_resolves_relative_and_nested_imports():
    src = ("from ..control import gait\nfrom . import state\nimport mujoco.viewer as v\n"
           "def f():\n    from scalf_casadi.estimation.state_estimator import X\n")
    names = _imports(src, ["scalf_casadi", "model"])
    assert {"scalf_casadi.control.gait", "scalf_casadi.model.state", "mujoco.viewer",
            "scalf_casadi.estimation.state_estimator"} <= names
    assert len(_sources()) > 10


def _module_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (anywhere in its source: module level or inside
    a function), by dotted name; ``pkg/__init__.py`` is the module ``pkg``."""
    modules = {}
    for p in PKG.rglob("*.py"):
        parts = list(p.relative_to(PKG.parent).with_suffix("").parts)
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    graph = {}
    for name, p in modules.items():
        rel = p.relative_to(PKG.parent)
        names = _imports(p.read_text(), list(rel.parts[:-1]))
        graph[name] = {n for n in names if n in modules and n != name}
    return graph


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` as [a, b, ..., a], or None (depth-first, three colours)."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_package_has_no_import_circle():
    graph = _module_graph()
    assert "scalf_casadi.sim.loop" in graph and "scalf_casadi.cli" in graph
    cycle = _find_cycle(graph)
    assert cycle is None, f"import circle: {' -> '.join(cycle)}"


def test_the_circle_finder_finds_circles():
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_control_does_not_know_how_it_is_compiled():
    bad = {f: _uses(names, "scalf_casadi.codegen") for f, names in _sources().items()
           if f.startswith("scalf_casadi/control/") and _uses(names, "scalf_casadi.codegen")}
    assert not bad, f"control/ imports codegen/ (inject the loader from sim/backends.py): {bad}"
