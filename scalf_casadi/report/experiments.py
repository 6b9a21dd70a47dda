"""The experiments of the paper's Sec. V, as data: what ``scalf reproduce`` runs.

Each :class:`Experiment` is a shipped scenario plus ``--set`` overrides and a duration; the report
(:mod:`scalf_casadi.report.analysis`) reads every label it needs (true CoM, noise, payload mass)
back from the resolved config, so nothing here is stated twice.

============  =====================================================================  ==========
section       experiments                                                            duration
============  =====================================================================  ==========
V-A           ``com-offset`` with and without adaptation (Fig. 5, 6); ``pendulum``    3 x 20 s
V-B           ``com-offset`` at the four CoMs of Fig. 7; statistics over the last     4 x 70 s
              60 s (the paper's one minute of "convergence horizon")
V-C           ``com-offset`` with the Table 2 noise: force mean 100 N, std 100-400 N; 8 x 40 s
              foot-position std 1, 2, 3, 3.5 mm; statistics over t >= 10 s
V-D           ``moving-load`` with and without adaptation (Fig. 10-12)                2 x 45 s
V-E           ``payload`` at the four CoMs of Table 3 x 20, 40, 60, 80, 100 kg, with    2 x 20 x
              the default identification (``payload_id.method``) and with the         20 s
              paper's eq. 24 (``method = "com-shift"``)
============  =====================================================================  ==========

"Without adaptation" is ``controller.adapt_com=false`` and ``controller.identify_payload=false``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from scalf_casadi.config import ScenarioConfig, load_scenario

SECTIONS = ("V-A", "V-B", "V-C", "V-D", "V-E")
"""The paper's Sec. V subsections, in report order."""

NO_ADAPTATION = ("controller.adapt_com=false", "controller.identify_payload=false")
"""Overrides of the baseline without the paper's method."""


@dataclass(frozen=True)
class Experiment:
    """One simulation of the reproduction.

    Attributes:
        id: unique name, also the Dask task key (e.g. ``"vb-com2"``).
        section: the paper's subsection (one of :data:`SECTIONS`).
        description: one line for the report.
        scenario: shipped scenario name (``scenarios/<name>.toml``).
        overrides: ``KEY=VALUE`` overrides applied on top of the scenario (duration excluded).
        duration: simulated time, s.
        horizon_start: start of the convergence horizon over which the CoM estimate is
            summarised (to the end of the run), s; None: no summary.
        force_window: [start, end] of the full-rate vertical foot forces kept for Fig. 12, s;
            None: not kept.
        tags: free labels (the noise kind of V-C: ``"force"`` or ``"position"``).
    """

    id: str
    section: str
    description: str
    scenario: str
    overrides: tuple[str, ...] = ()
    duration: float = 20.0
    horizon_start: float | None = None
    force_window: tuple[float, float] | None = None
    tags: tuple[str, ...] = field(default=())

    def all_overrides(self, duration_scale: float = 1.0) -> list[str]:
        """The overrides with the (scaled) duration appended."""
        return [*self.overrides, f"duration={self.duration * duration_scale!r}"]

    def config(self, duration_scale: float = 1.0) -> ScenarioConfig:
        """The resolved configuration of the run (``duration`` times ``duration_scale``)."""
        return load_scenario(self.scenario, self.all_overrides(duration_scale))


def _com(x: float, y: float) -> str:
    return f"plant.com_offset=[{x!r}, {y!r}, 0.0]"


# --------------------------------------------------------------------------------------------
# V-A

VA_COM = (0.15, -0.08)
"""True CoM of Sec. V-A and V-C, [x, y] in B, m."""
VA_DURATION_S = 20.0
VA_HORIZON_S = 10.0
"""V-A statistics use t >= 10 s."""

VA_ADAPT = Experiment("va-adapt", "V-A", "trot in place, CoM [0.15, -0.08] m, with adaptation "
                      "(Fig. 5, 6)", "com-offset", (), VA_DURATION_S, VA_HORIZON_S)
VA_NO_ADAPT = Experiment("va-no-adapt", "V-A", "as va-adapt, without adaptation (Fig. 6)",
                         "com-offset", NO_ADAPTATION, VA_DURATION_S, VA_HORIZON_S)
VA_PENDULUM = Experiment("va-pendulum", "V-A", "as va-adapt, 50 kg pendulum impacts (left at "
                         "8 s, front at 14 s)", "pendulum", (), VA_DURATION_S, VA_HORIZON_S)

# --------------------------------------------------------------------------------------------
# V-B

VB_COMS = ((0.15, -0.10), (0.08, 0.12), (-0.10, 0.07), (-0.18, -0.08))
"""The reference CoMs 1-4 of Fig. 7, [x, y] in B, m."""
VB_DURATION_S = 70.0
VB_HORIZON_S = 10.0
"""Fig. 7 summarises one minute of the convergence horizon: t in [10, 70] s."""

VB = tuple(Experiment(f"vb-com{i}", "V-B", f"Fig. 7 case {i}: CoM [{x:.2f}, {y:.2f}] m, "
                      f"{VB_DURATION_S:g} s", "com-offset", (_com(x, y),), VB_DURATION_S,
                      VB_HORIZON_S)
           for i, (x, y) in enumerate(VB_COMS, start=1))

# --------------------------------------------------------------------------------------------
# V-C

VC_FORCE_MEAN_N = 100.0
VC_FORCE_STD_N = (100.0, 200.0, 300.0, 400.0)
"""Table 2, force noise: mu = 100 N, sigma = 100-400 N."""
VC_POSITION_STD_M = (0.001, 0.002, 0.003, 0.0035)
"""Table 2, foot-position noise: mu = 0, sigma = 1-3.5 mm."""
VC_DURATION_S = 40.0
VC_HORIZON_S = 10.0

VC_FORCE = tuple(Experiment(
    f"vc-force-{int(s)}", "V-C", f"Table 2: force noise mu = {VC_FORCE_MEAN_N:g} N, "
    f"sigma = {s:g} N", "com-offset",
    (f"noise.force_mean={VC_FORCE_MEAN_N!r}", f"noise.force_std={s!r}"), VC_DURATION_S,
    VC_HORIZON_S, tags=("force",)) for s in VC_FORCE_STD_N)
VC_POSITION = tuple(Experiment(
    f"vc-pos-{1000 * s:g}mm", "V-C", f"Table 2: foot-position noise mu = 0, sigma = "
    f"{1000 * s:g} mm", "com-offset", (f"noise.position_std={s!r}",), VC_DURATION_S,
    VC_HORIZON_S, tags=("position",)) for s in VC_POSITION_STD_M)

# --------------------------------------------------------------------------------------------
# V-D

VD_DURATION_S = 45.0
"""6 dwells of 5 s (the first while the estimator settles) + 5 moves of 3 s."""
VD_FORCE_WINDOW_S = (2.0, 14.0)
"""Full-rate foot forces kept for Fig. 12 (the load moves O -> 1 in [5, 8] s)."""

VD_ADAPT = Experiment("vd-adapt", "V-D", "moving 50 kg load, trot 0.2 m/s, with adaptation "
                      "(Fig. 10-12)", "moving-load", (), VD_DURATION_S,
                      force_window=VD_FORCE_WINDOW_S)
VD_NO_ADAPT = Experiment("vd-no-adapt", "V-D", "as vd-adapt, without adaptation (Fig. 11, 12)",
                         "moving-load", NO_ADAPTATION, VD_DURATION_S,
                         force_window=VD_FORCE_WINDOW_S)

# --------------------------------------------------------------------------------------------
# V-E

VE_COMS = ((0.0, 0.0), (0.09, -0.07), (-0.10, 0.04), (-0.15, -0.08))
"""The reference CoMs c_CAD of Table 3, [x, y] in B, m."""
VE_MASSES_KG = (20.0, 40.0, 60.0, 80.0, 100.0)
"""The payload masses of Table 3, kg."""
VE_DURATION_S = 20.0


VE_EQ24 = ("controller.payload_id.method=\"com-shift\"",)
"""Override selecting the paper's identification (eq. 24, least squares on the CoM shift)."""


def ve_id(i_com: int, mass: float, eq24: bool = False) -> str:
    """Id of the Table 3 case (CoM row ``i_com`` from 1, payload ``mass`` kg); ``eq24``: the
    paper's identification instead of the default one."""
    return f"ve{'24' if eq24 else ''}-c{i_com}-m{mass:g}"


def _ve(eq24: bool) -> tuple[Experiment, ...]:
    method = "eq. 24 (com-shift)" if eq24 else "default method"
    return tuple(Experiment(
        ve_id(i, m, eq24), "V-E", f"Table 3: CoM [{x:.2f}, {y:.2f}] m, {m:g} kg payload, "
        f"{method}", "payload", (_com(x, y), f"payload.mass={m!r}", *(VE_EQ24 if eq24 else ())),
        VE_DURATION_S, tags=("eq24",) if eq24 else ())
        for i, (x, y) in enumerate(VE_COMS, start=1) for m in VE_MASSES_KG)


VE = _ve(eq24=False)
"""Table 3 with the default identification method (``controller.payload_id.method``)."""
VE_PAPER = _ve(eq24=True)
"""Table 3 with the paper's eq. 24 (``controller.payload_id.method = "com-shift"``)."""

# --------------------------------------------------------------------------------------------

EXPERIMENTS: tuple[Experiment, ...] = (VA_ADAPT, VA_NO_ADAPT, VA_PENDULUM, *VB, *VC_FORCE,
                                       *VC_POSITION, VD_ADAPT, VD_NO_ADAPT, *VE, *VE_PAPER)
"""Every experiment of the reproduction, in report order."""


def experiments(only: list[str] | tuple[str, ...] | None = None) -> tuple[Experiment, ...]:
    """The experiments, or those whose id is in ``only``.

    Raises:
        KeyError: an id of ``only`` is not an experiment.
    """
    if only is None:
        return EXPERIMENTS
    known = {e.id: e for e in EXPERIMENTS}
    missing = [i for i in only if i not in known]
    if missing:
        raise KeyError(f"unknown experiment id(s) {missing} (known: {', '.join(known)})")
    return tuple(e for e in EXPERIMENTS if e.id in set(only))


def by_section(section: str) -> tuple[Experiment, ...]:
    """The experiments of one section, e.g. ``"V-B"``."""
    return tuple(e for e in EXPERIMENTS if e.section == section)


def total_sim_time(exps: tuple[Experiment, ...] = EXPERIMENTS) -> float:
    """Simulated time of the experiments, s (the reproduction's cost is about this / RTF)."""
    return sum(e.duration for e in exps)
