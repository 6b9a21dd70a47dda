"""Eq. 23's signed count of half-cycles (the load / unload detection of the paper's method)."""

from __future__ import annotations

import casadi as ca

from scalf_casadi.estimation.payload import half_cycle_count

_n, _dm, _th, _c, _a = (ca.SX.sym(s) for s in ("n", "dm", "th", "c", "a"))
STEP = ca.Function("count", [_n, _dm, _th, _c, _a], [half_cycle_count(_n, _dm, _th, _c, _a)])
DETECT_KG = 10.0


def _counts(changes, armed=1.0):
    """The count after each completed half-cycle whose mass changed ``changes[k]`` kg."""
    n, out = 0.0, []
    for dm in changes:
        n = float(STEP(n, dm, DETECT_KG, 0.0, armed))  # a tick inside the half-cycle: holds
        n = float(STEP(n, dm, DETECT_KG, 1.0, armed))  # the touchdown that completes it
        out.append(n)
    return out


def test_two_rises_are_a_load_and_two_drops_an_unload():
    assert _counts([12.0, 15.0]) == [1.0, 2.0]
    assert _counts([-12.0, -15.0, -11.0]) == [-1.0, -2.0, -3.0]


def test_alternating_half_cycles_are_no_load():
    # The trot start's half-cycle means, -18 / +11 / -15 kg: beyond the threshold every time,
    # never two of one sign in a row.
    assert _counts([-18.0, 11.0, -15.0, 12.0]) == [-1.0, 1.0, -1.0, 1.0]


def test_a_quiet_half_cycle_restarts_the_count():
    assert _counts([12.0, 4.0, 13.0]) == [1.0, 0.0, 1.0]
    assert _counts([-12.0, 0.0]) == [-1.0, 0.0]


def test_nothing_counts_before_the_detection_is_armed():
    assert _counts([12.0, 15.0, 20.0], armed=0.0) == [0.0, 0.0, 0.0]
