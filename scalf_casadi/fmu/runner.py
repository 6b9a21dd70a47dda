"""One co-simulation FMU instance through FMPy (``FMU2Slave`` / ``FMU3Slave``).

:class:`FmuInstance` instantiates an FMU with a logger that keeps the FMU's messages
(``messages``) and wraps the hot calls (set/get Float64, doStep) as direct ctypes calls on
preallocated buffers: FMPy's Python wrappers cost 60-80 us per set + doStep + get, the direct
calls a few microseconds. Every call checks the FMI status and raises :class:`FmuError` with
the FMU's last logged message.
"""

from __future__ import annotations

import ctypes
import logging
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_LOG = logging.getLogger(__name__)


class FmuError(RuntimeError):
    """An FMI call returned an error status (the message carries the FMU's log)."""


@dataclass(frozen=True)
class LogMessage:
    status: int
    category: str
    message: str


class FmuInstance:
    """An instantiated co-simulation FMU.

    Args:
        path: the ``.fmu``.
        instance_name: FMI instance name.
        echo: also pass the FMU's messages to ``logging`` (logger ``scalf_casadi.fmu.runner``).
    """

    def __init__(self, path: Path | str, instance_name: str | None = None,
                 echo: bool = False) -> None:
        from fmpy import extract, read_model_description

        self.path = Path(path)
        self.md = read_model_description(str(self.path))
        self.fmi_version = 2 if self.md.fmiVersion == "2.0" else 3
        self.identifier = self.md.coSimulation.modelIdentifier
        self.name = instance_name or self.identifier
        self._unzip = extract(str(self.path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[LogMessage] = []
        self._echo = echo
        self._free = False
        if self.fmi_version == 2:
            self._init_fmi2()
        else:
            self._init_fmi3()

    # -- instantiation ---------------------------------------------------------------------

    def _log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        m = LogMessage(int(status), (category or b"").decode(errors="replace"),
                       (message or b"").decode(errors="replace"))
        self.messages.append(m)
        if self._echo:  # FMI status 0 ok, 1 warning, 2 discard, 3 error, 4 fatal
            level = logging.INFO if m.status == 0 else logging.WARNING if m.status < 3 \
                else logging.ERROR
            _LOG.log(level, f"[{self.name}] {m.category}: {m.message}")

    def _init_fmi2(self) -> None:
        from fmpy import calloc, free
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                               fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)

        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzip,
                             modelIdentifier=self.identifier, instanceName=self.name)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg:
                                           self._log(status, cat, msg))
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb
        self._call(lambda: self.fmu.instantiate(callbacks=cb), "instantiate")
        dll, c = self.fmu.dll, self.fmu.component
        vr_p, dbl_p = ctypes.POINTER(ctypes.c_uint), ctypes.POINTER(ctypes.c_double)
        self._set = dll.fmi2SetReal
        self._get = dll.fmi2GetReal
        for f in (self._set, self._get):
            f.argtypes = [ctypes.c_void_p, vr_p, ctypes.c_size_t, dbl_p]
            f.restype = ctypes.c_int
        self._step = dll.fmi2DoStep
        self._step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        self._step.restype = ctypes.c_int
        self._c = c

    def _init_fmi3(self) -> None:
        from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback  # noqa: F401

        self.fmu = FMU3Slave(guid=self.md.guid,
                             unzipDirectory=self._unzip, modelIdentifier=self.identifier,
                             instanceName=self.name)
        self._call(lambda: self.fmu.instantiate(
            logMessage=lambda env, status, cat, msg: self._log(status, cat, msg)),
            "instantiate")
        dll = self.fmu.dll
        vr_p, dbl_p = ctypes.POINTER(ctypes.c_uint), ctypes.POINTER(ctypes.c_double)
        self._set3 = dll.fmi3SetFloat64
        self._get3 = dll.fmi3GetFloat64
        for f in (self._set3, self._get3):
            f.argtypes = [ctypes.c_void_p, vr_p, ctypes.c_size_t, dbl_p, ctypes.c_size_t]
            f.restype = ctypes.c_int
        self._step3 = dll.fmi3DoStep
        b_p = ctypes.POINTER(ctypes.c_bool)
        self._step3.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                ctypes.c_bool, b_p, b_p, b_p, ctypes.POINTER(ctypes.c_double)]
        self._step3.restype = ctypes.c_int
        self._flags = [ctypes.c_bool() for _ in range(3)]
        self._last = ctypes.c_double()
        self._flag_refs = [ctypes.byref(f) for f in self._flags] + [ctypes.byref(self._last)]
        self._c = self.fmu.component

    # -- errors ------------------------------------------------------------------------------

    def last_error(self) -> str:
        errors = [m.message for m in self.messages if m.status >= 3]
        return errors[-1] if errors else "(the FMU logged no message)"

    def _call(self, fn, what: str):
        try:
            return fn()
        except Exception as e:  # FMPy raises on an error status
            raise FmuError(f"{self.name}: {what} failed: {self.last_error()}") from e

    def _check(self, status: int, what: str) -> None:
        if status > 1:
            raise FmuError(f"{self.name}: {what} returned status {status}: {self.last_error()}")

    # -- protocol ----------------------------------------------------------------------------

    def initialize(self, parameters: dict[str, float] | None = None, start_time: float = 0.0
                   ) -> None:
        """Enter initialization, set ``parameters`` (by name), exit initialization."""
        if self.fmi_version == 2:
            self._call(lambda: self.fmu.setupExperiment(startTime=start_time), "setupExperiment")
            self._call(self.fmu.enterInitializationMode, "enterInitializationMode")
        else:
            self._call(lambda: self.fmu.enterInitializationMode(startTime=start_time),
                       "enterInitializationMode")
        if parameters:
            names = list(parameters)
            self.set(self.refs(names), np.array([parameters[n] for n in names], dtype=float))
        self._call(self.fmu.exitInitializationMode, "exitInitializationMode")

    def refs(self, names: list[str]) -> np.ndarray:
        """Value references of ``names`` (a buffer to pass to :meth:`set`/:meth:`get`)."""
        return np.array([self.vr[n] for n in names], dtype=np.uint32)

    def set(self, vrs: np.ndarray, values: np.ndarray) -> None:
        """Set Float64 variables (``vrs`` uint32, ``values`` float64, contiguous)."""
        vp = vrs.ctypes.data_as(ctypes.POINTER(ctypes.c_uint))
        xp = values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        if self.fmi_version == 2:
            s = self._set(self._c, vp, vrs.size, xp)
        else:
            s = self._set3(self._c, vp, vrs.size, xp, values.size)
        self._check(s, "set")

    def get(self, vrs: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Get Float64 variables into ``out`` (allocated if None)."""
        out = np.empty(vrs.size) if out is None else out
        vp = vrs.ctypes.data_as(ctypes.POINTER(ctypes.c_uint))
        xp = out.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        if self.fmi_version == 2:
            s = self._get(self._c, vp, vrs.size, xp)
        else:
            s = self._get3(self._c, vp, vrs.size, xp, out.size)
        self._check(s, "get")
        return out

    def do_step(self, t: float, h: float) -> None:
        if self.fmi_version == 2:
            s = self._step(self._c, t, h, 1)
        else:
            s = self._step3(self._c, t, h, True, *self._flag_refs)
        self._check(s, f"doStep(t={t:.6g}, h={h:g})")

    def close(self) -> None:
        """Terminate (if possible) and free the instance and the unpacked FMU."""
        if self._free:
            return
        self._free = True
        try:
            self.fmu.terminate()
        except Exception:  # noqa: BLE001 - terminating a failed instance may refuse
            pass
        try:
            self.fmu.freeInstance()
        finally:
            shutil.rmtree(self._unzip, ignore_errors=True)

    def __enter__(self) -> FmuInstance:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
