"""Bad FMU use returns the FMI error status and logs why; it never crashes the host.

Each case runs in a subprocess (a crash would kill only the subprocess): NaN and Inf inputs,
a doStep before the initialisation, an out-of-range or non-finite parameter, a step that is
not a multiple of the tick, setting an output, a parameter after the initialisation, a wrong
instantiation token. After an input is refused the instance still steps.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.slow

SCRIPT = textwrap.dedent(r'''
    import json, sys
    import numpy as np
    from scalf_casadi.fmu.runner import FmuError, FmuInstance

    path, which = sys.argv[1], sys.argv[2]
    results = {}

    def expect_error(name, fn, inst):
        n = len(inst.messages)
        try:
            fn()
        except FmuError as e:
            logged = [m for m in inst.messages[n:] if m.status >= 3]
            results[name] = {"error": True, "logged": [m.message for m in logged]}
        else:
            results[name] = {"error": False, "logged": []}

    inp = "sensors.q[0]" if which == "controller" else "actuators.tau[0]"
    par = "mpc_params.mu" if which == "controller" else "plant_params.trunk_mass"
    out = "actuators.tau[0]" if which == "controller" else "truth.height"

    with FmuInstance(path) as f:
        expect_error("step_before_init", lambda: f.do_step(0.0, 1e-3), f)
    with FmuInstance(path) as f:
        f.fmu.enterInitializationMode()
        expect_error("parameter_out_of_range",
                     lambda: f.set(f.refs([par]), np.array([-1.0])), f)
        expect_error("parameter_nan", lambda: f.set(f.refs([par]), np.array([np.nan])), f)
        f.fmu.exitInitializationMode()
        expect_error("parameter_after_init", lambda: f.set(f.refs([par]), np.array([1.0])), f)
        expect_error("input_nan", lambda: f.set(f.refs([inp]), np.array([np.nan])), f)
        expect_error("input_inf", lambda: f.set(f.refs([inp]), np.array([np.inf])), f)
        expect_error("set_output", lambda: f.set(f.refs([out]), np.array([0.0])), f)
        expect_error("step_not_multiple", lambda: f.do_step(0.0, 1.5e-3), f)
        expect_error("wrong_time", lambda: f.do_step(1.0, 1e-3), f)
        f.do_step(0.0, 1e-3)  # still usable after refused calls
        results["steps_after_errors"] = bool(np.isfinite(f.get(f.refs([out])))[0])
    print("RESULTS " + json.dumps(results))
''')

EXPECTED = {
    "step_before_init": "initialization",
    "parameter_out_of_range": "out of its range",
    "parameter_nan": "not finite",
    "parameter_after_init": "fixed",
    "input_nan": "not finite",
    "input_inf": "not finite",
    "set_output": "output",
    "step_not_multiple": "multiple",
    "wrong_time": "communication point",
}


@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("which", ["controller", "plant"])
def test_bad_use_returns_an_error_and_logs_why(fmus, which, fmi_version):
    b = fmus[which, fmi_version]
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(b.path), which],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"the host died: {proc.returncode}\n{proc.stderr[-2000:]}"
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULTS ")][-1]
    results = json.loads(line[len("RESULTS "):])
    for case, words in EXPECTED.items():
        r = results[case]
        assert r["error"], f"{case}: no error status"
        assert any(words in msg for msg in r["logged"]), f"{case}: logged {r['logged']}"
    assert results["steps_after_errors"]


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_wrong_instantiation_token_is_refused_and_logged(fmus, fmi_version, tmp_path):
    import zipfile

    b = fmus["controller", fmi_version]
    bad = tmp_path / b.path.name
    with zipfile.ZipFile(b.path) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.namelist():
            data = zin.read(item)
            if item == "modelDescription.xml":
                text = data.decode()
                token = b.table.guid("x")
                text = re.sub(r'(guid|instantiationToken)="[^"]+"', rf'\1="{token}"', text)
                data = text.encode()
            zout.writestr(item, data)
    code = textwrap.dedent(f'''
        from scalf_casadi.fmu.runner import FmuError, FmuInstance
        try:
            FmuInstance({str(bad)!r})
        except FmuError as e:
            print("REFUSED", e)
    ''')
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout
    assert "REFUSED" in out and ("token" in out.lower() or "GUID" in out), out
