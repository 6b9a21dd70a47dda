"""The log's channels, derived from the layouts of the signals that cross the loop.

One row of a run's log is the concatenation of four layouts (:data:`ROW`): the loop's own
signals (:data:`LOOP`: time, command, torques, MPC forces, wall times), the plant's ground truth
(``signals.TRUTH``, ``signals.TRUTH_EXTRA``) and the controller's estimate
(``control.controller.ESTIMATE``). The loop copies each source vector into its block of the row
as it is (one contiguous copy per layout and tick); every log channel is a view of one field
(or of the first scalars of one) of that row. The channel names are the ones ``sim/log.py``
documents: ``truth_<field>`` for the TRUTH fields, and for the estimate the names below.
"""

from __future__ import annotations

from scalf_casadi.control.controller import ESTIMATE
from scalf_casadi.conventions import N_JOINTS, N_LEGS
from scalf_casadi.layout import Field, Layout
from scalf_casadi.signals import COMMAND, TRUTH, TRUTH_EXTRA

LOOP = Layout("loop", [
    Field("t", 1, "s", "simulated time at the end of the tick"),
    Field("command", COMMAND.size, "m/s, rad/s", "applied command [vx, vy, yaw_rate]"),
    Field("tau", N_JOINTS, "N m", "joint torque command"),
    Field("force_cmd_W", 3 * N_LEGS, "N", "ground force the controller asks of each foot, W"),
    Field("tick_us", 1, "us", "wall time of the controller tick (MPC included)"),
    Field("plant_us", 1, "us", "wall time of one plant step"),
])
"""What the loop itself knows of a tick."""

ROW_BLOCKS: tuple[tuple[str, Layout], ...] = (
    ("loop", LOOP), ("truth", TRUTH), ("extra", TRUTH_EXTRA), ("estimate", ESTIMATE))
"""The blocks of a log row, in order: (block name, its layout)."""

ROW = Layout("log_row", [Field(name, layout.size) for name, layout in ROW_BLOCKS])
"""One log row: the four layouts side by side."""

ESTIMATE_CHANNELS: dict[str, tuple[str, int]] = {
    "est_rpy": ("rpy", 3), "est_v_H": ("v_H", 3), "est_height": ("height", 1),
    "stance": ("stance", N_LEGS), "est_com": ("r_com", 2), "est_m_r": ("m_r", 1),
    "est_m_pyl": ("m_pyl", 1), "est_fz": ("contact_fz", N_LEGS), "s_flag": ("s_flag", 1),
    "force_mass": ("force_mass", 1), "pyl_detected_at": ("detected_at", 1),
    "faults": ("faults", None), "safe_stop": ("safe_stop", 1),
    "wrench_m": ("wrench_m", 1), "wrench_sigma_m": ("wrench_sigma_m", 1),
    "wrench_sigma_pyl": ("wrench_sigma_pyl", 1),
    "wrench_com": ("wrench_c", 2), "wrench_sigma_com": ("wrench_sigma_c", 2),
    "wrench_p_pyl": ("wrench_p_pyl", 2), "wrench_event": ("wrench_event", 1),
    "wrench_event_time": ("wrench_event_time", 1),
    "est_terrain_n": ("terrain_n", 3),
}
"""Log channel -> (ESTIMATE field, number of its first scalars logged; None: all)."""

EXTRA_CHANNELS: dict[str, str] = {
    "truth_com": "com", "truth_m_pyl": "m_pyl", "tau_actuator": "tau_actuator",
    "tau_measured": "tau_measured", "imu_gyro_bias": "gyro_bias", "imu_accel_bias": "accel_bias"}
"""Log channel -> TRUTH_EXTRA field."""

TRUTH_NOT_LOGGED = ("trunk_contact",)
"""TRUTH fields used by the fall test only."""

SHAPES: dict[str, tuple[int, ...]] = {"force_cmd_W": (N_LEGS, 3)}
"""Channels whose rows are not flat vectors."""


def _columns() -> dict[str, tuple[int, int]]:
    """Channel -> (first, end) column of the row, in the channel order of ``sim/log.py``."""
    blocks = {name: (ROW.slice(name).start, layout) for name, layout in ROW_BLOCKS}

    def span(block: str, field: str, count: int | None = None) -> tuple[int, int]:
        start, layout = blocks[block]
        s = layout.slice(field)
        n = (s.stop - s.start) if count is None else count
        return start + s.start, start + s.start + n

    out: dict[str, tuple[int, int]] = {"t": span("loop", "t")}
    out.update({f"truth_{f.name}": span("truth", f.name) for f in TRUTH.fields
                if f.name not in TRUTH_NOT_LOGGED})
    for name in ("command", "tau", "force_cmd_W"):
        out[name] = span("loop", name)
    out.update({ch: span("estimate", f, n) for ch, (f, n) in ESTIMATE_CHANNELS.items()})
    out.update({ch: span("extra", f) for ch, f in EXTRA_CHANNELS.items()})
    out.update({name: span("loop", name) for name in ("tick_us", "plant_us")})
    return out


COLUMNS: dict[str, tuple[int, int]] = _columns()
"""Per-tick channel -> its columns [first, end) in :data:`ROW`."""

CHANNELS: dict[str, tuple[int, ...]] = {
    ch: SHAPES.get(ch, () if b - a == 1 else (b - a,)) for ch, (a, b) in COLUMNS.items()}
"""Per-tick channels and the shape of one row (a scalar channel: ``()``)."""
