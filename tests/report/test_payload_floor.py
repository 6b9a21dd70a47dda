"""The report quotes the payload floor (``wrench-floor.json`` of ``scripts/wrench_floor.py``)
when the file is beside it, and says nothing of it otherwise."""

from __future__ import annotations

from scalf_casadi.report.writer import _payload_floor

FLOOR = {"draw": "held-out", "positions": 3, "seeds": [0, 1], "floor": {"detected_kg": 3.0,
                                                                         "criteria_kg": None},
         "masses": [{"mass_kg": 3.0, "runs": 6}, {"mass_kg": 30.0, "runs": 6}]}


def test_the_floor_is_quoted_with_its_campaign():
    text = " ".join(_payload_floor(FLOOR))
    assert "held-out draw" in text and "12 runs" in text and "3, 30 kg" in text
    assert "detected in every run from 3 kg" in text
    assert "every run from none of the masses swept" in text


def test_no_floor_file_no_line():
    assert _payload_floor(None) == []
