"""The held-out CoMs and payloads of ``scalf reproduce`` under ``plant.realism = "realistic"``,
seed 0, with the paper's estimator (our tuned defaults) against ``controller.com.method =
"wrench"``: one line per run (fell, CoM error, convergence at the paper's band, sigma,
payload error and position error, events and false events) to stdout; writes nothing. A
diagnostic: the report's held-out rows (``scalf reproduce``) are the judged figures.

    PYTHONPATH=$PWD python scripts/heldout_wrench_realistic.py
"""
import numpy as np
from multiprocessing import Pool
from scalf_casadi.report.experiments import heldout_coms, heldout_payloads
def job(a):
    from scalf_casadi.config import load_scenario
    from scalf_casadi.sim.loop import simulate
    from scalf_casadi.sim.metrics import compute_metrics
    kind, k, c, method = a
    ov = ["plant.realism=realistic", f"controller.com.method={method}"]
    if kind == "com":
        cfg = load_scenario("com-offset", ov + [f"plant.com_offset=[{c[0]}, {c[1]}, 0.0]", "duration=20"])
    else:
        ov += [f"plant.com_offset=[{c['com'][0]}, {c['com'][1]}, 0.0]", f"payload.mass={c['mass']}",
               f"payload.position=[{c['position'][0]}, {c['position'][1]}]", "duration=24"]
        cfg = load_scenario("payload", ov)
    m = compute_metrics(simulate(cfg), cfg)
    return a, m
if __name__ == "__main__":
    coms = heldout_coms(); pyls = heldout_payloads()
    jobs = [("com", k, c, meth) for k, c in enumerate(coms) for meth in ("paper", "wrench")]
    jobs += [("pyl", k, p, meth) for k, p in enumerate(pyls) for meth in ("paper", "wrench")]
    with Pool(2) as p:
        for (kind, k, c, meth), m in p.imap(job, jobs):
            cm = m["com"]; py = m["payload"]
            print(kind, k, meth, "fell" if m["fell"] else "ok", "err_cm", [round(x, 2) for x in cm["error_cm"]],
                  "conv", cm["convergence_time_s"], "sigma", cm.get("sigma_cm"),
                  "pyl", py.get("true_kg"), py.get("estimate_kg"), py.get("error_pct"),
                  "pos_err", py.get("position_error_m"), "events", len(m.get("events", [])),
                  "false", len(m.get("false_events", [])), flush=True)
