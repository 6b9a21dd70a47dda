"""Load, instantiate, step and free an FMU many times in one process, as a reloading master does.

FMPy's ``simulate_fmu`` does this once per call: it extracts the FMU, loads its shared library
(``FMU2Slave`` / ``FMU3Slave``: ctypes, i.e. ``dlopen``), instantiates, steps, and
``freeInstance()`` frees the instance and unloads the library (``dlclose``). This script repeats
that cycle (the model description is read once) and prints how many cycles completed; a host
abort (e.g. a thread-local key per load of a bundled library that no unload gives back) shows
as a non-zero exit status before ``--cycles`` is reached.

It imports FMPy only (not mujoco, not scalf_casadi): a process that has imported the mujoco
Python package already holds a ``libmujoco`` with the same soname, which the plant FMU's binary
would then share, hiding the reload behaviour of the FMU's own copy. A diagnostic (run by
``tests/fmu/test_reload.py``): it prints and writes nothing but FMPy's temporary folders.

Usage::

    python scripts/fmu_reload.py build/fmu-<hash>/scalf3_plant.fmu --cycles 1500 --steps 2
    python scripts/fmu_reload.py X.fmu --extract-each   # a fresh folder per cycle, as
                                                        # simulate_fmu(filename.fmu) does
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("fmu", help="the .fmu file")
    ap.add_argument("--cycles", type=int, default=1500, help="load/instantiate/free cycles")
    ap.add_argument("--steps", type=int, default=2, help="doStep calls per cycle")
    ap.add_argument("--step-size", type=float, default=1e-3, help="communication step, s")
    ap.add_argument("--extract-each", action="store_true",
                    help="extract the FMU into a new folder every cycle (simulate_fmu's way)")
    ap.add_argument("--every", type=int, default=100, help="print progress every N cycles")
    args = ap.parse_args(argv)

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(args.fmu)
    cls = FMU2Slave if md.fmiVersion == "2.0" else FMU3Slave
    ident = md.coSimulation.modelIdentifier
    unzipdir = None if args.extract_each else extract(args.fmu)
    t0 = time.perf_counter()
    for k in range(args.cycles):
        folder = extract(args.fmu) if args.extract_each else unzipdir
        fmu = cls(guid=md.guid, unzipDirectory=folder, modelIdentifier=ident,
                  instanceName=f"reload{k}")
        fmu.instantiate()
        if md.fmiVersion == "2.0":
            fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        t = 0.0
        for _ in range(args.steps):
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=args.step_size)
            t += args.step_size
        fmu.terminate()
        fmu.freeInstance()          # fmiFreeInstance, then dlclose of the binary
        if args.extract_each:
            shutil.rmtree(folder, ignore_errors=True)
        if (k + 1) % args.every == 0:
            print(f"cycles {k + 1}", flush=True)
    wall = time.perf_counter() - t0
    if "mujoco" in sys.modules:
        raise RuntimeError("the mujoco Python package was imported: its libmujoco would be shared")
    if unzipdir:
        shutil.rmtree(unzipdir, ignore_errors=True)
    print(f"completed {args.cycles} cycles in {wall:.1f} s "
          f"({1e3 * wall / max(args.cycles, 1):.2f} ms per cycle)", flush=True)
    print(f"mapped: {_mapped(ident)}", flush=True)
    return 0


def _mapped(identifier: str) -> str:
    """How many distinct libmujoco and FMU binary files the process maps now, and its RSS."""
    try:
        with open("/proc/self/maps") as f:
            files = {line.split(maxsplit=5)[-1].strip().removesuffix(" (deleted)")
                     for line in f if "/" in line}
        with open("/proc/self/status") as f:
            rss = next(line.split(":")[1].strip() for line in f if line.startswith("VmRSS"))
    except OSError:
        return "unknown (no /proc)"
    n_mj = sum("libmujoco" in p for p in files)
    n_fmu = sum(p.endswith(f"{identifier}.so") for p in files)
    return f"{n_mj} libmujoco, {n_fmu} {identifier}.so, RSS {rss}"


if __name__ == "__main__":
    sys.exit(main())
