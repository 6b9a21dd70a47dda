"""The reproduction's ``summary.json``: strict JSON (NaN as null), shared by ``reproduce`` and
``writer`` (neither imports the other for it)."""

from __future__ import annotations

import json
from pathlib import Path


def write_summary(summary: dict, path: Path) -> None:
    """Strict JSON (NaN as null) of a summary, compact: the full report's summary is ~1.9 MB
    this way and ~3.5 MB indented (it is committed under docs/results/)."""
    from scalf_casadi.sim.metrics import nan_to_none

    path.write_text(json.dumps(nan_to_none(summary), separators=(",", ":"), allow_nan=False) + "\n")
