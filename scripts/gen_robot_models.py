"""Regenerate the MuJoCo models of the URDF robots (models/<name>/robot.xml and scene.xml).

    python scripts/gen_robot_models.py            # every robot with a models/<name>/robot.toml
    python scripts/gen_robot_models.py hyq go2    # some

tests/kinematics/test_robots.py checks that the committed files equal the generator's output.
"""

from __future__ import annotations

import sys

from scalf_casadi.kinematics.robot import robot_names
from scalf_casadi.plant.urdf_model import write_models


def main(argv: list[str]) -> None:
    for name in argv or robot_names():
        for path in write_models(name):
            print(path)


if __name__ == "__main__":
    main(sys.argv[1:])
