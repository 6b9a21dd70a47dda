"""Write scalf_casadi/models/scalf3/scalf3_prototype.xml from scalf3.xml: the prototype masses.

Also writes ``scene_prototype.xml`` (``scene.xml`` including the prototype robot). The geometry (links, joints, ranges, actuators, sensors, sites) has one source, ``scalf3.xml``;
this script copies it and replaces only the inertials: the trunk by a 275 kg box (Table 1,
prototype column) and each leg's hip, thigh and calf by the mass distribution of a hydraulic leg
of 15 kg (Table 1), built from the parts listed in :data:`PARTS` (every number and its reason is
in ``models/scalf3/README.md``, "Prototype variant").

Usage: ``python scripts/gen_prototype_model.py`` (write) or ``--check`` (exit 1 if the committed
file is stale; run by ``tests/kinematics/test_model_agreement.py``); ``--table`` prints the parts
and the resulting inertials (the table of ``scalf_casadi/models/scalf3/README.md``).
"""

from __future__ import annotations

import argparse
import re
import sys

import numpy as np

from scalf_casadi import config, conventions

SOURCE = config.MODEL_DIR / "scalf3" / "scalf3.xml"
OUT = config.MODEL_DIR / "scalf3" / "scalf3_prototype.xml"
SCENE_SOURCE = config.MODEL_DIR / "scalf3" / "scene.xml"
SCENE_OUT = config.MODEL_DIR / "scalf3" / "scene_prototype.xml"

TRUNK_MASS = 275.0
"""Table 1, prototype column, kg."""
TRUNK_BOX = (1.36, 0.57, 0.25)
"""Trunk box L x W x H, m (Table 1 length and width; height as in scalf3.xml)."""

# Parts of one LEFT leg, in the frame of the body they belong to (origin at the body's joint,
# axes of B at zero joint angles); right legs are mirrored in y. Each part:
# (name, mass kg, shape, centre (x, y, z) m, size) with shape "box" (size = full edges x, y, z),
# "rod" (solid cylinder along z, size = (radius, length)) or "sphere" (size = radius).
PARTS: dict[str, list[tuple]] = {
    "hip": [
        ("ab/ad bearing housing and hip-cylinder trunnion", 2.5, "box", (0.0, 0.0225, 0.0),
         (0.14, 0.09, 0.12)),
        ("hip-flexion servo valve and manifold", 1.0, "box", (0.05, 0.03, 0.04),
         (0.08, 0.06, 0.05)),
    ],
    "thigh": [
        ("thigh tube (aluminium)", 2.5, "rod", (0.0, 0.0, -0.2255), (0.035, 0.451)),
        ("knee cylinder, barrel + rod + oil", 3.0, "rod", (-0.05, 0.0, -0.19), (0.03, 0.30)),
        ("hip-cylinder rod-end lug", 1.0, "sphere", (-0.05, 0.0, -0.08), 0.04),
        ("knee joint housing and clevis", 1.0, "sphere", (0.0, 0.0, -0.451), 0.04),
    ],
    "calf": [
        ("calf tube (aluminium)", 2.2, "rod", (0.0, 0.0, -0.2025), (0.025, 0.405)),
        ("knee crank (cylinder rod attachment)", 0.8, "box", (-0.05, 0.0, 0.02),
         (0.08, 0.05, 0.06)),
        ("foot: rubber pad and force-sensor bracket", 1.0, "sphere", (0.0, 0.0, -0.405), 0.04),
    ],
}


def _part_inertia(mass: float, shape: str, size) -> np.ndarray:
    """Inertia (3, 3) of a uniform part about its own centre, kg m^2."""
    if shape == "box":
        a, b, c = size
        return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    if shape == "rod":
        r, length = size
        t = mass * (3 * r * r + length * length) / 12.0
        return np.diag([t, t, mass * r * r / 2.0])
    if shape == "sphere":
        return np.eye(3) * 0.4 * mass * size * size
    raise ValueError(shape)


def body_inertial(body: str, mirror_y: bool) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (kg), CoM (3,) m and inertia about the CoM (3, 3) kg m^2 of one leg body."""
    parts = PARTS[body]
    S = np.diag([1.0, -1.0, 1.0]) if mirror_y else np.eye(3)
    m = sum(p[1] for p in parts)
    com = sum(p[1] * (S @ np.asarray(p[3])) for p in parts) / m
    inertia = np.zeros((3, 3))
    for _, mass, shape, centre, size in parts:
        d = S @ np.asarray(centre) - com
        inertia += S @ _part_inertia(mass, shape, size) @ S + mass * (d @ d * np.eye(3)
                                                                       - np.outer(d, d))
    return m, com, inertia


def trunk_inertia() -> np.ndarray:
    """Diagonal (3,) of the uniform 275 kg trunk box, kg m^2."""
    L, W, H = TRUNK_BOX
    m = TRUNK_MASS
    return m / 12.0 * np.array([W * W + H * H, L * L + H * H, L * L + W * W])


def _num(x: float) -> str:
    text = f"{x:.9g}"
    return "0" if text in ("0", "-0") else text


def _inertial_xml(mass: float, com: np.ndarray, inertia: np.ndarray) -> str:
    full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2],
            inertia[1, 2]]
    return (f'<inertial pos="{" ".join(_num(c) for c in com)}" mass="{_num(mass)}" '
            f'fullinertia="{" ".join(_num(v) for v in full)}"/>')


def generate() -> str:
    """The prototype MJCF text."""
    text = SOURCE.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    if not lines[0].startswith("<!--"):
        raise ValueError(f"{SOURCE}: expected a comment on the first line")
    lines[0] = ("<!-- Scalf-III, PROTOTYPE masses of Table 1 (trunk 275 kg, legs 15 kg). GENERATED "
                "by scripts/gen_prototype_model.py\n     from scalf3.xml (the geometry's only "
                "source): do not edit; see README.md, \"Prototype variant\". -->\n")
    text = "".join(lines)
    text, n = re.subn(r'<mujoco model="scalf3">', '<mujoco model="scalf3_prototype">', text)
    assert n == 1
    I = trunk_inertia()
    text, n = re.subn(
        r'<!-- 300 kg box[^>]*-->\n(\s*)<inertial pos="0 0 0" mass="300" diaginertia="[^"]*"/>',
        lambda mt: (f"<!-- {TRUNK_MASS:g} kg box 1.36 x 0.57 x 0.25 m; plant.com_offset moves "
                    f"this inertial at run time -->\n{mt.group(1)}<inertial pos=\"0 0 0\" "
                    f"mass=\"{TRUNK_MASS:g}\" diaginertia=\"{' '.join(_num(v) for v in I)}\"/>"),
        text)
    assert n == 1, "trunk inertial not found"
    for leg in conventions.LEGS:
        for body in ("hip", "thigh", "calf"):
            pattern = rf'(<body name="{leg}_{body}"[^>]*>\n\s*)<inertial [^>]*/>'
            inertial = _inertial_xml(*body_inertial(body, mirror_y=leg[1] == "R"))
            text, n = re.subn(pattern, lambda mt: mt.group(1) + inertial, text)
            assert n == 1, f"inertial of {leg}_{body} not found"
    return text


def generate_scene() -> str:
    """The prototype scene: ``scene.xml`` including the prototype robot instead."""
    text = SCENE_SOURCE.read_text(encoding="utf-8")
    text, n = re.subn(r'<mujoco model="scalf3 scene">\n  <include file="scalf3.xml"/>',
                      '<!-- GENERATED by scripts/gen_prototype_model.py from scene.xml: do not '
                      'edit. -->\n<mujoco model="scalf3_prototype scene">\n'
                      '  <include file="scalf3_prototype.xml"/>', text)
    assert n == 1, "scene header not found"
    return text


def table() -> str:
    """Markdown table of the parts and the bodies' inertials (left legs)."""
    rows = ["| body | part | mass [kg] | centre [m] | shape |", "|---|---|---|---|---|"]
    for body, parts in PARTS.items():
        for name, mass, shape, centre, size in parts:
            rows.append(f"| {body} | {name} | {mass:g} | ({', '.join(f'{c:g}' for c in centre)}) "
                        f"| {shape} {size} |")
    rows += ["", "| body | mass [kg] | CoM [m] | inertia about the CoM [kg m^2] "
             "(xx, yy, zz, xy, xz, yz) |", "|---|---|---|---|"]
    for body in PARTS:
        m, c, I = body_inertial(body, mirror_y=False)
        full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
        rows.append(f"| {body} | {m:g} | ({', '.join(f'{x:.4f}' for x in c)}) | "
                    f"{', '.join(f'{x:.4g}' for x in full)} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if the committed file is stale")
    ap.add_argument("--table", action="store_true", help="print the parts and inertials")
    args = ap.parse_args(argv)
    if args.table:
        print(table())
        return 0
    outputs = {OUT: generate(), SCENE_OUT: generate_scene()}
    if args.check:
        stale = [p for p, text in outputs.items()
                 if not p.is_file() or p.read_text(encoding="utf-8") != text]
        for p in stale:
            print(f"{p} is stale: run python scripts/gen_prototype_model.py", file=sys.stderr)
        return 1 if stale else 0
    for p, text in outputs.items():
        p.write_text(text, encoding="utf-8")
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
