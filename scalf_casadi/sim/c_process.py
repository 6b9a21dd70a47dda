"""The controller as its own process: ``scalf_rt`` over UDP on loopback, the plant in Python.

``scalf run NAME --controller c-process`` runs the exported C folder's real-time runtime
(``scalf_rt``, template ``codegen/templates/scalf_rt.c.in``; packets ``scalf_packet.h.in``)
as the controller backend of the one closed loop (:func:`~scalf_casadi.sim.closed_loop.run_loop`):

* **lock-step** (default): each tick sends one sensor packet (layout ``SENSORS`` + ``COMMAND``)
  and waits for the torque packet answering it (same sequence number); ``scalf_rt`` ticks once
  per packet, so the run is deterministic and its torques equal the in-process compiled
  controller's (the same generated C).
* **real-time** (``--realtime``): the plant runs against the wall clock at the controller's rate
  (1 kHz): at each period it sends the sensors, waits for the answer until
  :data:`REPLY_FRACTION` of the period, and applies the newest torques it has (a torque packet
  that comes later is *late* and only used at the next tick). ``scalf_rt`` ticks on its own
  timer and uses the newest sensor packet.

The folder is :func:`~scalf_casadi.codegen.export.export_codegen`'s, in the hash-keyed build
folder, built with ``make scalf_rt`` once while the hash holds (``$SCALF_OPT`` or -O2).
``controller_process`` in the run's metadata (and metrics.json) says how it went: mode, the
round trip measured on the plant's clock, deadline misses and the packet counts of both sides.
"""

from __future__ import annotations

import json
import os
import select
import shutil
import signal
import socket
import struct
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scalf_casadi.codegen.build import BUILD_DIR, build_lock
from scalf_casadi.config import ScenarioConfig, to_toml
from scalf_casadi.control.controller import ESTIMATE, Controller, ControllerProblem
from scalf_casadi.signals import COMMAND, SENSORS

MAGIC = 0x464C4353
"""``SCALF_PKT_MAGIC`` of scalf_packet.h: the bytes "SCLF"."""
VERSION = 1
KIND_SENSORS, KIND_TORQUES = 1, 2
FLAG_FAIL_NEXT_SOLVE, FLAG_STOP = 1, 2
TFLAG_SAFE_STOP, TFLAG_WATCHDOG, TFLAG_STALE = 1, 2, 4
HEADER = struct.Struct("<IHHIIqqHHHH")
"""magic, version, kind, seq, flags, t_send_ns, t_echo_ns, n_a, n_b, n_c, n_d (40 bytes)."""
N_TAU = N_FORCES = 12
INFO = ("solved", "mpc_status", "mpc_due", "tick", "step_s", "mpc_s", "safe_stop",
        "sensor_fault")
"""Block d of a torque packet (``SCALF_INFO_*``)."""
SENSOR_BLOCKS = (SENSORS.size, COMMAND.size, 0, 0)
TORQUE_BLOCKS = (N_TAU, ESTIMATE.size, N_FORCES, len(INFO))
SENSOR_BYTES = HEADER.size + 8 * sum(SENSOR_BLOCKS)
TORQUE_BYTES = HEADER.size + 8 * sum(TORQUE_BLOCKS)
_SENSOR_PAYLOAD = struct.Struct(f"<{sum(SENSOR_BLOCKS)}d")
_TORQUE_PAYLOAD = struct.Struct(f"<{sum(TORQUE_BLOCKS)}d")
_EST = slice(N_TAU, N_TAU + ESTIMATE.size)
_FORCES_SL = slice(_EST.stop, _EST.stop + N_FORCES)
_INFO_SL = slice(_FORCES_SL.stop, _FORCES_SL.stop + len(INFO))
_DUE, _MPC_S, _STEP_S = INFO.index("mpc_due"), INFO.index("mpc_s"), INFO.index("step_s")

LOOPBACK = "127.0.0.1"
REPLY_TIMEOUT_S = 5.0
"""Lock-step: the longest wait for one torque packet before the run stops, s."""
START_TIMEOUT_S = 20.0
"""The longest wait for ``scalf_rt`` to bind its socket, s."""
REPLY_FRACTION = 0.8
"""Real-time: the plant waits for this tick's torques until this fraction of the period
(default of :attr:`ProcessOptions.reply_wait`)."""
SYNC_LEAD = 0.2
"""Real-time: the plant sends its sensors this fraction of a period before ``scalf_rt``'s
next timer tick (default of :attr:`ProcessOptions.sync_lead`)."""
RT_BINARY = "scalf_rt"

class ControllerProcessError(RuntimeError):
    """The controller process died, or did not answer in time; the run stops (its log so far is
    kept by the loop's :class:`~scalf_casadi.sim.closed_loop.SimulationError`)."""


@dataclass(frozen=True)
class PacketFaults:
    """Faults the plant side injects into the link (tests and rehearsals).

    Attributes:
        malformed_ticks: before the sensor packet of these ticks, send two malformed ones (a
            header of version 0; the real packet one double short).
        duplicate_ticks: after the sensor packet of these ticks, send it again.
        stall_tick: before this tick's sensor packet, the plant side stops for ``stall_s``
            (-1: never).
        stall_s: the stall, s.
        kill_tick: before this tick, the plant side kills ``scalf_rt`` (SIGKILL; -1: never).
    """

    malformed_ticks: tuple[int, ...] = ()
    duplicate_ticks: tuple[int, ...] = ()
    stall_tick: int = -1
    stall_s: float = 0.020
    kill_tick: int = -1


@dataclass(frozen=True)
class ProcessOptions:
    """How ``scalf_rt`` runs.

    Attributes:
        realtime: timer-driven at the controller's rate, the plant against the wall clock;
            False: lock-step.
        mpc_thread: the MPC in its own thread (``scalf_rt --mpc-thread``).
        watchdog_ms: ``scalf_rt --watchdog-ms`` (None: its default, 50 ms real-time, off in
            lock-step).
        no_rt: do not ask for SCHED_FIFO and mlockall.
        faults: faults injected into the link.
        reply_wait: real-time: the plant waits for the answer to this tick's sensors until this
            fraction of the period, then applies the newest torques it has (0: never waits,
            the torques then lag by up to a tick).
        sync_lead: real-time: the plant sends its sensors this fraction of a period before
            ``scalf_rt``'s next timer tick.
        hold_stale: real-time: a tick of ``scalf_rt`` without a new sensor packet sends the
            last torques again instead of running the controller on the last packet
            (``scalf_rt --stale hold``): the controller's clock then follows the sensor frames,
            not the wall clock. The rehearsal's default: a plant in Python on a shared machine
            falls behind the wall clock, and a controller stepping on stale frames runs ahead
            of it (a real plant never falls behind); False is ``scalf_rt``'s own default.
    """

    realtime: bool = False
    mpc_thread: bool = False
    watchdog_ms: float | None = None
    no_rt: bool = False
    faults: PacketFaults = field(default_factory=PacketFaults)
    reply_wait: float = REPLY_FRACTION
    sync_lead: float = SYNC_LEAD
    hold_stale: bool = True


def _export(cfg: ScenarioConfig):
    """:func:`~scalf_casadi.codegen.export.export_codegen` of the controller of ``cfg``: the
    folder of ``scalf codegen --scenario`` (its check recording, the same key)."""
    from scalf_casadi.codegen.export import export_codegen
    from scalf_casadi.sim.tick_record import check_scenario, record_ticks

    ctl = Controller(ControllerProblem.from_scenario(cfg), backend="casadi")
    check_cfg = check_scenario(cfg)
    return export_codegen(ctl, lambda: record_ticks(check_cfg, backend="casadi"),
                          to_toml(check_cfg), root=BUILD_DIR)


def build_runtime(cfg: ScenarioConfig, opt_level: str | None = None) -> Path:
    """Export the controller of ``cfg`` (hash-keyed folder in the build folder) and build its
    ``scalf_rt`` (``make scalf_rt``, ``OPT=opt_level``, default ``$SCALF_OPT`` or the
    Makefile's); both are reused while the hash holds (a build at another level serves unless
    ``opt_level`` is given). Returns the folder.

    Raises:
        RuntimeError: ``make scalf_rt`` failed.
    """
    folder = _export(cfg).folder
    binary = folder / RT_BINARY
    opt = opt_level or os.environ.get("SCALF_OPT") or None
    stamp = folder / f".{RT_BINARY}.built"
    want = f"OPT={opt or 'default'}\n"

    def current() -> bool:  # any build serves unless opt_level asks for another
        return binary.is_file() and stamp.is_file() and (
            opt_level is None or stamp.read_text() == want)

    if current():
        return folder
    with build_lock(folder / f".{RT_BINARY}.lock"):
        if current():
            return folder
        cmd = ["make", "-j2", RT_BINARY, *([f"OPT={opt}"] if opt else [])]
        proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed in {folder}:\n{proc.stderr[-4000:]}")
        stamp.write_text(want)
    return folder


def _percentiles_us(values: list[float]) -> dict:
    if not values:
        return {"median": float("nan"), "p99": float("nan"), "max": float("nan")}
    a = np.asarray(values) * 1e6
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max())}


class ProcessController:
    """The controller backend of the loop that talks to ``scalf_rt`` in its own process.

    It has :class:`~scalf_casadi.sim.closed_loop.ControllerBackend`'s interface: ``step``
    sends the sensors and returns the torques of the answer; ``last_estimate``, ``forces``,
    ``last_solve_s`` come from the torque packet (``last_mpc_input`` is not sent: None).
    :meth:`close` ends the process and returns the ``controller_process`` summary.
    """

    last_mpc_input = None

    def __init__(self, folder: Path, dt: float, options: ProcessOptions = ProcessOptions()
                 ) -> None:
        self.options = options
        self.dt = dt
        self._work = Path(tempfile.mkdtemp(prefix="scalf_rt-"))
        self._stats_path = self._work / "stats.json"
        port_file = self._work / "port"
        cmd = [str(folder / RT_BINARY), "--mode", "realtime" if options.realtime else "lockstep",
               "--bind", LOOPBACK, "--port", "0", "--port-file", str(port_file),
               "--stats", str(self._stats_path)]
        if options.mpc_thread:
            cmd.append("--mpc-thread")
        if options.no_rt:
            cmd.append("--no-rt")
        if options.hold_stale:
            cmd += ["--stale", "hold"]
        if options.watchdog_ms is not None:
            cmd += ["--watchdog-ms", repr(float(options.watchdog_ms))]
        self._stderr = open(self._work / "stderr.txt", "w+")  # noqa: SIM115 (its lifetime)
        self._stdout = open(self._work / "stdout.txt", "w+")  # noqa: SIM115
        # Its own session: a Ctrl-C at the terminal reaches the plant side, which ends it.
        self.proc = subprocess.Popen(cmd, cwd=folder, stdout=self._stdout, stderr=self._stderr,
                                     start_new_session=True)
        deadline = time.monotonic() + START_TIMEOUT_S
        while not port_file.is_file():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self._kill()
                raise ControllerProcessError(f"scalf_rt did not start: {self._stderr_text()}")
            time.sleep(0.005)
        self.peer = (LOOPBACK, int(port_file.read_text()))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((LOOPBACK, 0))
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self._rx = bytearray(4096)
        self._seq = 0
        self._fail_next = False
        self._tau = np.zeros(N_TAU)
        self.last_estimate = np.zeros(ESTIMATE.size)
        self._forces = np.zeros(N_FORCES)
        self.last_solve_s: float | None = None
        self.last_info = np.zeros(len(INFO))
        self.round_trip_s: list[float] = []
        self.plant_late = 0        # torque packets that came after their tick
        self.answered = 0          # sensor packets answered (newest first: older ones skipped)
        self.plant_malformed = 0
        self.plant_duplicated = 0
        self.plant_stale = 0       # real-time: answers of scalf_rt's stale ticks
        self.plant_overruns = 0    # real-time: plant periods that started late
        self.ticks = 0
        self._newest_seq = 0
        self._rt_tick_s: float | None = None  # a timer tick of scalf_rt, monotonic s
        self._last_start: float | None = None
        self.summary: dict | None = None
        self.max_gap_s = 0.0  # the longest time between two sensor packets, s
        self._last_send_ns = 0

    # -- ControllerBackend ---------------------------------------------------------------

    @property
    def forces(self) -> np.ndarray:
        """(12,) ground forces asked of the feet, W, N (of the newest answer)."""
        return self._forces

    def inject_qp_failure(self) -> None:
        """The next MPC solve of ``scalf_rt`` reports a failure (flag in the next packet)."""
        self._fail_next = True

    def step(self, sensors: np.ndarray, command: np.ndarray) -> np.ndarray:
        """One tick: sensors (SENSORS.size,), command (3,) -> tau (12,), N m."""
        faults = self.options.faults
        k = self.ticks
        if self.options.realtime:
            self._pace()
        if k == faults.stall_tick:
            time.sleep(faults.stall_s)
        if k == faults.kill_tick:
            self.proc.kill()
            self.proc.wait(timeout=5)
        self._seq += 1
        flags = FLAG_FAIL_NEXT_SOLVE if self._fail_next else 0
        self._fail_next = False
        packet = self._sensor_packet(self._seq, flags, sensors, command)
        if k in faults.malformed_ticks:
            self.sock.sendto(b"SCLF" + bytes(HEADER.size), self.peer)  # version 0
            self.sock.sendto(packet[:-8], self.peer)  # one double short
        t_send = self._send(packet)
        if k in faults.duplicate_ticks:
            self.sock.sendto(packet, self.peer)
        self.ticks += 1
        if self.options.realtime:
            self._await(self._seq, t_send + self.options.reply_wait * self.dt, hard=False)
        else:
            self._await(self._seq, time.monotonic() + REPLY_TIMEOUT_S, hard=True)
        return self._tau.copy()

    # -- packets ---------------------------------------------------------------------------

    @staticmethod
    def _sensor_packet(seq: int, flags: int, sensors: np.ndarray, command: np.ndarray,
                       t_ns: int = 0) -> bytes:
        return (HEADER.pack(MAGIC, VERSION, KIND_SENSORS, seq, flags, t_ns, 0, *SENSOR_BLOCKS)
                + _SENSOR_PAYLOAD.pack(*sensors, *command))

    def _send(self, packet: bytes) -> float:
        """Stamps the packet's t_send_ns (CLOCK_MONOTONIC) and sends it; returns the time, s."""
        t_ns = time.monotonic_ns()
        if self._last_send_ns:
            self.max_gap_s = max(self.max_gap_s, (t_ns - self._last_send_ns) * 1e-9)
        self._last_send_ns = t_ns
        buf = bytearray(packet)
        struct.pack_into("<q", buf, 16, t_ns)
        try:
            self.sock.sendto(buf, self.peer)
        except OSError as e:
            self._died(f"sending to it failed ({e})")
        return t_ns * 1e-9

    def _await(self, seq: int, until: float, hard: bool) -> None:
        """Take torque packets until the one answering ``seq`` (or ``until``, monotonic s)."""
        while True:
            left = until - time.monotonic()
            if left <= 0:
                if hard:
                    self._died(f"no torque packet for {REPLY_TIMEOUT_S:g} s")
                self._drain(seq)  # what came meanwhile; this tick's answer is then late
                return
            # select: microseconds (a socket timeout waits whole milliseconds)
            if not select.select([self.sock], [], [], min(left, 0.05))[0]:
                if self.proc.poll() is not None:
                    self._died("it exited")
                continue
            try:
                n = self.sock.recv_into(self._rx)
            except ConnectionRefusedError:
                self._died("its socket is closed")
            if self._take(n, seq):
                return

    def _drain(self, seq: int) -> None:
        """Take every torque packet already received (no wait)."""
        while True:
            try:
                n = self.sock.recv_into(self._rx, 0, socket.MSG_DONTWAIT)
            except (BlockingIOError, ConnectionRefusedError):
                return
            self._take(n, seq)

    def _take(self, n: int, seq: int) -> bool:
        """Read one torque packet; True if it answers ``seq``."""
        if n != TORQUE_BYTES:
            self.plant_malformed += 1
            return False
        head = HEADER.unpack_from(self._rx)
        if head[0] != MAGIC or head[1] != VERSION or head[2] != KIND_TORQUES or tuple(
                head[7:]) != TORQUE_BLOCKS:
            self.plant_malformed += 1
            return False
        got = head[3]
        if got <= self._newest_seq:
            if got == self._newest_seq and head[4] & TFLAG_STALE:
                self.plant_stale += 1  # a tick of scalf_rt on the sensors it already had
            elif got == self._newest_seq:
                self.plant_duplicated += 1
            else:
                self.plant_late += 1
            return False
        if got < seq:  # newer than what we have, but not this tick's: use it, count it late
            self.plant_late += 1
        self._newest_seq = got
        self.answered += 1
        self.round_trip_s.append((time.monotonic_ns() - head[6]) * 1e-9)  # t_echo_ns: ours
        payload = np.frombuffer(self._rx, dtype="<f8", count=sum(TORQUE_BLOCKS),
                                offset=HEADER.size)
        self._tau[:] = payload[:N_TAU]
        self.last_estimate = payload[_EST].copy()
        self._forces = payload[_FORCES_SL].copy()
        info = payload[_INFO_SL]
        self._rt_tick_s = head[5] * 1e-9 - float(info[_STEP_S])  # its wake-up, about
        self.last_info = info.copy()
        self.last_solve_s = float(info[_MPC_S]) if info[_DUE] > 0.5 else None
        return got == seq

    def _pace(self) -> None:
        """Real-time: wait for this tick's start on the wall clock. Once ``scalf_rt`` has
        answered, the plant sends :attr:`ProcessOptions.sync_lead` before its next timer tick
        (known from the torque packets' stamps: one host clock), as a sensor bus synchronised
        to the controller's clock does; until then, and when it falls behind, every ``dt`` from
        its own start. A start more than half a period after the last one's period is an
        overrun (the simulated time then lags the wall clock by the time lost)."""
        now = time.monotonic()
        dt = self.dt
        if self._rt_tick_s is not None:
            start = self._rt_tick_s - self.options.sync_lead * dt
            start += max(0, int(np.ceil((now - start) / dt))) * dt
        elif self._last_start is None:
            start = now
        else:
            start = max(now, self._last_start + dt)
        if self._last_start is not None and start - self._last_start > 1.5 * dt:
            self.plant_overruns += 1
        self._last_start = start
        while True:  # sleep most of the way, then spin to the start
            left = start - time.monotonic()
            if left <= 0:
                return
            if left > 3e-4:
                time.sleep(left - 2e-4)

    # -- ending ----------------------------------------------------------------------------

    def _stderr_text(self) -> str:
        self._stderr.flush()
        self._stderr.seek(0)
        return self._stderr.read().strip()[-2000:]

    def _died(self, what: str) -> None:
        code = self.proc.poll()
        how = ("running" if code is None else f"exited with code {code}" if code >= 0
               else f"killed by {signal.Signals(-code).name}")
        raise ControllerProcessError(
            f"the controller process scalf_rt (pid {self.proc.pid}, {how}) stopped answering "
            f"at tick {self.ticks}: {what}; the run stops here")

    def _kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=5)

    def close(self) -> dict:
        """End ``scalf_rt`` (a stop packet, else SIGTERM, else SIGKILL) and return the
        ``controller_process`` summary (also in :attr:`summary`)."""
        if self.summary is not None:
            return self.summary
        if self.proc.poll() is None:
            try:
                self._drain(self._seq)
                self._seq += 1
                self._send(self._sensor_packet(self._seq, FLAG_STOP, np.zeros(SENSORS.size),
                                               np.zeros(COMMAND.size)))
                self.proc.wait(timeout=2.0)
            except (subprocess.TimeoutExpired, ControllerProcessError):
                self.proc.terminate()
                try:
                    self.proc.wait(timeout=2.0)
                except subprocess.TimeoutExpired:
                    self._kill()
        self.sock.close()
        try:
            runtime = json.loads(self._stats_path.read_text())
        except (OSError, ValueError):
            runtime = {}
        code = self.proc.returncode
        self.summary = summarise(self, runtime, code)
        self.summary["runtime_stderr"] = self._stderr_text()
        self._stderr.close()
        self._stdout.close()
        shutil.rmtree(self._work, ignore_errors=True)
        return self.summary


def summarise(ctl: ProcessController, runtime: dict, exit_code: int | None) -> dict:
    """``controller_process`` of the metrics: the plant side's figures and ``scalf_rt``'s.

    late_packets: torque packets that came after the plant tick they answered (real-time; by
        construction 0 in lock-step) plus sensor packets ``scalf_rt`` got out of order.
    plant_max_gap_ms: the longest time between two sensor packets the plant side sent, ms
        (``scalf_rt``'s watchdog fires past ``watchdog_ms``).
    lost_packets: sensor packets ``scalf_rt`` saw missing from the sequence plus ticks whose
        sensor packet no torque packet ever answered (real-time: ``scalf_rt`` skips a packet
        a newer one superseded before its tick; the last tick's answer may be in flight).
    deadline_misses: ``scalf_rt``'s ticks that ended after their deadline (lock-step: a tick
        longer than dt); ``plant_overruns``: real-time plant periods that started a period late.
    """
    rt = runtime or {}
    return {
        "mode": "realtime" if ctl.options.realtime else "lockstep",
        "mpc_thread": ctl.options.mpc_thread,
        "stale": "hold" if ctl.options.hold_stale else "step",
        "round_trip_us": _percentiles_us(ctl.round_trip_s),
        "deadline_misses": int(rt.get("deadline_misses", -1)),
        "late_packets": ctl.plant_late + int(rt.get("late_packets", 0)),
        "lost_packets": max(0, ctl.ticks - ctl.answered) + int(rt.get("lost_packets", 0)),
        "duplicated_packets": ctl.plant_duplicated + int(rt.get("duplicated_packets", 0)),
        "malformed_packets": ctl.plant_malformed + int(rt.get("malformed_packets", 0)),
        "plant_overruns": ctl.plant_overruns,
        "plant_max_gap_ms": ctl.max_gap_s * 1e3,
        "stale_ticks": int(rt.get("stale_ticks", 0)),
        "stale_answers": ctl.plant_stale,
        "watchdog_trips": int(rt.get("watchdog_trips", 0)),
        "ticks": ctl.ticks,
        "exit_code": exit_code,
        "runtime": rt,
    }


def process_backends(cfg: ScenarioConfig, options: ProcessOptions = ProcessOptions()):
    """The plant of ``scalf run`` and the controller as ``scalf_rt`` in its own process."""
    from scalf_casadi.plant.scalf3 import Scalf3Plant

    plant = Scalf3Plant.from_scenario(cfg)
    folder = build_runtime(cfg)
    return plant, ProcessController(folder, 1.0 / cfg.controller.rate_hz, options)

