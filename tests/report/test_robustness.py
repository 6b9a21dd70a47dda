"""The robustness campaign's cases and report (the campaign itself: `scalf robustness`)."""

import numpy as np

from scalf_casadi.config import load_scenario
from scalf_casadi.report import robustness as R


def test_push_cases_are_seeded_and_in_range():
    a, b = R.push_cases(100, 0), R.push_cases(100, 0)
    assert a == b and R.push_cases(100, 1) != a
    masses = np.array([c["mass_kg"] for c in a])
    assert masses.min() >= 50.0 and masses.max() <= 100.0
    assert {c["direction"] for c in a} == set(R.PUSH_DIRECTIONS)
    period = 1.0 / 1.5
    releases = np.array([c["release_s"] for c in a])
    assert releases.min() >= R.PUSH_RELEASE_S and releases.max() <= R.PUSH_RELEASE_S + period


def test_soak_overrides_load():
    cfg = load_scenario("trot-in-place", ["duration=600", *R.SOAK_OVERRIDES])
    assert cfg.plant.com_offset == (0.1, -0.05, 0.0)
    assert cfg.command.steps[0].time == 300.0 and cfg.command.steps[0].velocity[0] == 0.5


def test_report_lists_the_falls():
    soak = {"duration_s": 600.0, "fell": False, "faults": {}, "com_true_m": [0.1, -0.05],
            "com_error_max_cm_after_60s": [0.5, 0.2], "com_error_median_cm_after_60s": [0.3, 0.1],
            "roll_rms_deg": 0.1, "pitch_rms_deg": 0.1, "real_time_factor": 12.0}
    pushes = [dict(c, fell=(c["case"] == 3), fall_time_s=4.2 if c["case"] == 3 else float("nan"))
              for c in R.push_cases(10, 0)]
    text = R._markdown({"soak": soak, "pushes": pushes, "wall_time_s": 1.0}, 0)
    assert "**9 of 10 survived**" in text and "| 3 |" in text
