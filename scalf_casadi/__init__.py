"""scalf_casadi: convex-MPC trot of the Scalf-III quadruped with online CoM and payload estimation.

Layers (dependencies point one way, see ``tests/test_layers.py``):
``model`` and ``kinematics`` (CasADi / Pinocchio math) <- ``control`` and ``estimation`` (the
controller, CasADi functions with explicit state) <- ``plant`` (MuJoCo) <- ``sim`` (the loop) <- ``cli``.
"""

__version__ = "0.1.0"
