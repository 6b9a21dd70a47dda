"""The controller as ``scalf_rt`` in its own process (sim/c_process.py): the lock-step rehearsal
equals the in-process compiled controller; a killed process, malformed and duplicated packets
and a stall of the plant side are said, counted and survived. Loopback only; every wait is
bounded (``REPLY_TIMEOUT_S``, ``scalf_rt --idle-timeout-s``)."""

from __future__ import annotations

import numpy as np
import pytest

from scalf_casadi.config import load_scenario
from scalf_casadi.sim.c_process import (
    INFO,
    PacketFaults,
    ProcessOptions,
    build_runtime,
    process_backends,
)
from scalf_casadi.sim.closed_loop import SimulationError
from scalf_casadi.sim.loop import simulate

pytestmark = pytest.mark.slow

TAU_TOL_NM = 1e-9
DURATION_S = 1.5  # 0.5 s standing, then 1 s of trot (and MPC solves) in place


@pytest.fixture(scope="session")
def cfg():
    return load_scenario("trot-in-place", [f"duration={DURATION_S}"])


@pytest.fixture(scope="session")
def runtime(cfg):
    """The exported folder with its scalf_rt, built once per session (-O1)."""
    try:
        return build_runtime(cfg, opt_level="-O1")
    except FileNotFoundError as e:  # no make
        pytest.skip(f"cannot build scalf_rt: {e}")


@pytest.fixture(scope="session")
def reference(cfg, runtime):
    """The in-process compiled controller's run (same generated C)."""
    log = simulate(cfg)
    assert log.meta["completed"]
    return log


def _process_run(cfg, **options):
    return simulate(cfg, process=ProcessOptions(no_rt=True, **options))


def test_lockstep_equals_in_process(cfg, reference):
    log = _process_run(cfg)
    assert log.n == reference.n
    np.testing.assert_allclose(log["tau"], reference["tau"], rtol=0, atol=TAU_TOL_NM)
    np.testing.assert_allclose(log["force_cmd_W"], reference["force_cmd_W"], rtol=0, atol=1e-9)
    cp = log.meta["controller_process"]
    assert cp["mode"] == "lockstep" and cp["exit_code"] == 0
    assert cp["ticks"] == reference.n == cp["runtime"]["ticks"]
    for key in ("late_packets", "lost_packets", "duplicated_packets", "malformed_packets"):
        assert cp[key] == 0, key
    assert cp["runtime"]["mpc_solves"] == len(reference.solves["mpc_t"])
    assert 0 < cp["round_trip_us"]["median"] <= cp["round_trip_us"]["max"]


def test_malformed_and_duplicated_packets_are_counted_and_ignored(cfg, reference):
    faults = PacketFaults(malformed_ticks=(100, 700, 1200), duplicate_ticks=(150, 800))
    log = _process_run(cfg, faults=faults)
    np.testing.assert_allclose(log["tau"], reference["tau"], rtol=0, atol=TAU_TOL_NM)
    rt = log.meta["controller_process"]["runtime"]
    assert rt["malformed_packets"] == 2 * len(faults.malformed_ticks)
    assert rt["duplicated_packets"] == len(faults.duplicate_ticks)
    assert rt["ticks"] == reference.n  # one tick per new sensor packet, none for the rest


def test_killed_process_stops_the_run_and_keeps_the_log(cfg, reference):
    kill = 600
    with pytest.raises(SimulationError) as err:
        _process_run(cfg, faults=PacketFaults(kill_tick=kill))
    message = str(err.value)
    assert "scalf_rt" in message and "SIGKILL" in message and f"tick {kill + 1}" in message
    log = err.value.log
    assert log.n == kill  # every tick before the kill is logged
    np.testing.assert_allclose(log["tau"], reference["tau"][:kill], rtol=0, atol=TAU_TOL_NM)
    assert "ControllerProcessError" in log.meta["reason"]
    assert log.meta["controller_process"]["exit_code"] == -9


def test_lockstep_stall_changes_nothing(cfg, reference):
    """The plant side stops for 20 ms: in lock-step the controller waits with it."""
    log = _process_run(cfg, faults=PacketFaults(stall_tick=700, stall_s=0.020))
    np.testing.assert_allclose(log["tau"], reference["tau"], rtol=0, atol=TAU_TOL_NM)
    assert log.meta["controller_process"]["runtime"]["watchdog_trips"] == 0


def test_realtime_stall_trips_the_watchdog(cfg, runtime):
    """Real-time: a 20 ms stall of the plant side leaves scalf_rt without sensors; with a 5 ms
    watchdog it latches the safe stop and keeps sending its torques (here with the stale
    ticks stepping the controller, scalf_rt's own default)."""
    plant, ctl = process_backends(cfg, ProcessOptions(
        realtime=True, no_rt=True, watchdog_ms=5.0, hold_stale=False,
        faults=PacketFaults(stall_tick=300, stall_s=0.020)))
    command = np.zeros(3)
    safe_stop = []
    try:
        for _ in range(400):
            tau = ctl.step(plant.sensors(), command)
            safe_stop.append(ctl.last_info[INFO.index("safe_stop")])
            plant.advance(tau, 1)
    finally:
        cp = ctl.close()
    assert cp["mode"] == "realtime" and cp["exit_code"] == 0
    assert cp["watchdog_trips"] >= 1
    assert cp["stale_ticks"] >= 5  # its ticks on the last packet during the stall
    assert safe_stop[-1] == 1.0  # latched: the damped safe stop, still answered


def test_realtime_hold_stale_ticks_once_per_sensor_packet(cfg, runtime):
    """--stale hold: scalf_rt's timer ticks without a new packet resend the last torques; the
    controller itself ticks once per sensor packet it uses (its clock follows the frames)."""
    plant, ctl = process_backends(cfg, ProcessOptions(
        realtime=True, no_rt=True,
        faults=PacketFaults(stall_tick=100, stall_s=0.020)))
    command = np.zeros(3)
    try:
        for _ in range(200):
            tau = ctl.step(plant.sensors(), command)
            plant.advance(tau, 1)
    finally:
        cp = ctl.close()
    rt = cp["runtime"]
    assert rt["stale"] == "hold" and cp["stale_ticks"] >= 5
    assert rt["ticks"] == rt["received"] - rt["superseded_packets"]
    assert rt["watchdog_trips"] == 0  # 20 ms < the 50 ms default
