"""scalf_casadi: convex-MPC trot of the Scalf-III quadruped with online CoM and payload estimation.

Layers (dependencies point one way, see ``tests/test_layers.py``):
``model`` and ``kinematics`` (CasADi / Pinocchio math) <- ``control`` and ``estimation`` (the
controller, CasADi functions with explicit state) <- ``plant`` (MuJoCo) <- ``sim`` (the loop) <- ``cli``.
"""

import os as _os

# Offscreen rendering (``scalf run --video``) needs an OpenGL platform chosen before mujoco is first
# imported; there is no display, and EGL renders in software without a GPU. An explicit setting
# (e.g. MUJOCO_GL=osmesa) is kept.
_os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
