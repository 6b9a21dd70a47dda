"""Issue-9 metrics on a synthetic log: events, false events, the paper's band, payload position."""

import numpy as np

from scalf_casadi.config import load_scenario
from scalf_casadi.sim.metrics import compute_metrics


def test_events_band_and_payload_position(make_log):
    cfg = load_scenario("payload", ['controller.com.method="wrench"', "payload.load_time=2.0",
                                    "payload.position=[0.2, -0.15]", "duration=4"])
    log = make_log()
    t = log["t"]
    D = log.data
    D["wrench_event"][:] = 0.0
    D["wrench_event_time"][:] = -1.0
    i_load, i_imp = np.searchsorted(t, 2.25), np.searchsorted(t, 3.0)
    D["wrench_event"][i_load], D["wrench_event_time"][i_load] = 1.0, 2.05
    D["wrench_event"][i_imp], D["wrench_event_time"][i_imp] = 3.0, 3.0   # no pendulum: false
    D["wrench_p_pyl"][:] = [0.21, -0.15]
    D["wrench_sigma_com"][:] = [0.002, 0.003]
    D["truth_com"][:] = [0.1, 0.0]
    D["est_com"][:] = [0.1 + 0.004, 0.0]
    D["est_com"][t < 1.5] = [0.2, 0.0]                    # outside the band before 1.5 s
    m = compute_metrics(log, cfg)
    assert [e["kind"] for e in m["events"]] == ["load", "impact"]
    assert m["events"][0]["time_s"] == 2.05
    assert [e["kind"] for e in m["false_events"]] == ["impact"]
    assert m["com"]["method"] == "wrench"
    np.testing.assert_allclose(m["com"]["sigma_cm"], [0.2, 0.3])
    assert abs(m["com"]["convergence_time_s"] - 1.5) < 2e-3
    np.testing.assert_allclose(m["payload"]["position_error_m"], 0.01, atol=1e-12)
    assert abs(m["payload"]["detected_at_s"] - 2.25) < 2e-3


def _clean(log):
    D = log.data
    D["wrench_event"][:] = 0.0
    D["wrench_event_time"][:] = -1.0
    return D


def test_load_and_unload_latency_from_the_events(make_log):
    cfg = load_scenario("payload", ['controller.com.method="wrench"', "payload.load_time=1.0",
                                    "payload.unload_time=2.5", "duration=4"])
    log = make_log()
    t, D = log["t"], _clean(log)
    for code, onset, confirmed in ((1.0, 1.02, 1.27), (2.0, 2.55, 2.74)):
        i = np.searchsorted(t, confirmed)
        D["wrench_event"][i], D["wrench_event_time"][i] = code, onset
    m = compute_metrics(log, cfg)
    assert abs(m["payload"]["load_latency_s"] - 0.27) < 2e-3
    assert abs(m["payload"]["unload_latency_s"] - 0.24) < 2e-3
    # A missed unload is NaN; the paper's method has no events (NaN too).
    D["wrench_event"][np.searchsorted(t, 2.74)] = 0.0
    m = compute_metrics(log, cfg)
    assert np.isnan(m["payload"]["unload_latency_s"])
    paper = load_scenario("payload", ["payload.load_time=1.0", "duration=4"])
    assert np.isnan(compute_metrics(log, paper)["payload"]["load_latency_s"])


def test_impact_recovery_and_mass_events(make_log):
    cfg = load_scenario("pendulum", ['controller.com.method="wrench"', "duration=4",
                                     "pendulum.impacts=[{time = 1.0, direction = \"left\"}, "
                                     "{time = 2.5, direction = \"front\"}]"])
    log = make_log()
    t, D = log["t"], _clean(log)
    strike = 1.0 + 1.8540746773013719 * np.sqrt(cfg.pendulum.length / 9.81)
    D["truth_com"][:] = [0.15, -0.08]
    D["est_com"][:] = [0.15, -0.08]
    D["est_com"][(t >= strike) & (t < strike + 0.4)] = [0.15, -0.08 + 0.008]  # y out 0.4 s
    D["est_com"][t >= 3.9] = [0.15 + 0.01, -0.08]        # second impact: not back by the end
    i = np.searchsorted(t, strike + 0.2)
    D["wrench_event"][i], D["wrench_event_time"][i] = 1.0, strike   # a load: wrong
    m = compute_metrics(log, cfg)
    first, second = m["impacts"]
    assert abs(first["strike_s"] - strike) < 1e-9
    assert abs(first["recovery_s"] - 0.4) < 2e-3
    assert first["mass_events"] == 1 and second["mass_events"] == 0
    assert np.isnan(second["recovery_s"])


def test_calibration_fractions(make_log):
    cfg = load_scenario("payload", ['controller.com.method="wrench"', "payload.load_time=1.0",
                                    "duration=4"])
    log = make_log()
    t, D = log["t"], _clean(log)
    D["truth_com"][:] = [0.1, 0.0]
    D["est_com"][:] = [0.1 + 0.003, 0.0 - 0.001]
    D["est_com"][t < 1.0] = [0.3, 0.0]                   # converges at 1 s
    D["wrench_sigma_com"][:] = [0.002, 0.002]            # x: 3 mm < 4 mm; y: 1 mm < 4 mm
    D["wrench_sigma_com"][t >= 3.0] = [0.001, 0.002]     # x: 3 mm > 2 mm in the last second
    D["truth_m_pyl"][:] = np.where(t >= 1.0, 60.0, 0.0)
    D["est_m_pyl"][:] = np.where(t >= 1.0, 61.0, 0.0)
    D["wrench_sigma_m"][:] = np.where(t >= 3.5, 0.4, 1.0)  # 1 kg < 2 kg, then 1 kg > 0.8 kg
    m = compute_metrics(log, cfg)
    np.testing.assert_allclose(m["com"]["calibration"], [2.0 / 3.0, 1.0], atol=2e-3)
    # Mass: from 1 s after the load (2 s) to 4 s, 1.5 of 2 s inside.
    assert abs(m["payload"]["mass_calibration"] - 0.75) < 2e-3
    D["est_com"][-1] = [0.3, 0.0]                        # never converged: NaN
    assert np.all(np.isnan(compute_metrics(log, cfg)["com"]["calibration"]))


def test_shares_within_one_and_two_sigma(make_log):
    """CoM error 1 mm on x, 3 mm on y against sigma 2 mm: x within 1 sigma, y within 2 only in
    the second half (1 mm there); the mass error 0.5 kg (sigma 1 kg) in the first half of the
    judged window and 1.5 kg in the second."""
    cfg = load_scenario("payload", ['controller.com.method="wrench"', "payload.load_time=1.0",
                                    "duration=4"])
    log = make_log()
    t, D = log["t"], _clean(log)
    D["truth_com"][:] = [0.1, -0.05]
    D["est_com"][:] = [0.101, -0.053]
    D["est_com"][t >= 2.5, 1] = -0.051
    D["wrench_sigma_com"][:] = 0.002
    D["truth_m_pyl"][:] = np.where(t < 1.0, 0.0, 50.0)
    D["est_m_pyl"][:] = np.where(t < 3.0, 50.5, 51.5)
    D["wrench_sigma_m"][:] = 1.0
    m = compute_metrics(log, cfg)
    np.testing.assert_allclose(m["com"]["within_1sigma"], [1.0, 0.375], atol=2e-3)
    np.testing.assert_allclose(m["com"]["within_2sigma"], [1.0, 1.0], atol=2e-3)
    assert m["com"]["calibration"] == m["com"]["within_2sigma"]
    assert abs(m["payload"]["mass_within_1sigma"] - 0.5) < 2e-3   # judged from 2 s on
    assert abs(m["payload"]["mass_within_2sigma"] - 1.0) < 2e-3
    assert m["payload"]["mass_calibration"] == m["payload"]["mass_within_2sigma"]


def test_payload_judged_against_the_payload_sigma(make_log):
    """The payload m - m_base is judged against ``wrench_sigma_pyl`` (m_base's error included),
    a log without it (NaN) against ``wrench_sigma_m``."""
    cfg = load_scenario("payload", ['controller.com.method="wrench"', "payload.load_time=1.0",
                                    "duration=4"])
    log = make_log()
    t, D = log["t"], _clean(log)
    D["truth_m_pyl"][:] = np.where(t < 1.0, 0.0, 50.0)
    D["est_m_pyl"][:] = np.where(t < 1.0, 0.0, 50.6)
    D["wrench_sigma_m"][:] = 0.4                          # 0.6 kg > 0.4 kg: outside
    D["wrench_sigma_pyl"][:] = np.nan
    assert compute_metrics(log, cfg)["payload"]["mass_within_1sigma"] < 2e-3
    D["wrench_sigma_pyl"][:] = 0.7                        # 0.6 kg < 0.7 kg: inside
    assert compute_metrics(log, cfg)["payload"]["mass_within_1sigma"] > 1 - 2e-3
