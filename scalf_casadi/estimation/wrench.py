"""Mass and CoM of the trunk from its Newton-Euler ("wrench") balance, with events (beyond paper).

One named CasADi function, ``wrench_estimator(mem, inputs, params) -> (mem_next, out)``, with
explicit memory (layouts :data:`WRENCH_MEMORY`, :data:`WRENCH_INPUT`, :data:`WRENCH_PARAMS`,
:data:`WRENCH_OUTPUT`), described by the frozen :class:`WrenchEstimator` (numbers, packed into the
parameter vector) and built by :func:`build_wrench_function`. It is meant to run inside
``controller_sense`` (hence in the generated C and the FMU) in place of eq. 17-24.

Balance of the trunk (a rigid body of mass m, CoM c relative to the trunk centre O, inertia I
about its CoM), with the ground forces F_i on the contact points r_i (eq. 20: F_i from J^-T tau,
the legs' own dynamics removed), all in B axes (c is constant in B):

* force:  sum F_i = m (a_c - g) = m h,  h = f + dw x rho + w x (w x rho),  rho = c - r_imu,
  where f = a_imu - g is the accelerometer's specific force at r_imu and w the gyro. All three
  components hold at every instant (not only on a gait-cycle average), so a trot is as good as a
  stand.
* moment about O:  sum r_i x F_i - I dw - w x I w = c x sum F_i.
  c = [c_x, c_y, c_z] with c_z a parameter (default 0), **not estimated**: while the forces are
  nearly vertical, c_z x F is nearly zero, so c_z is unobservable (as in the paper, which leaves
  it out too). The estimated part is linear: y = H [c_x, c_y] with
  y = sum r_i x F_i - I dw - w x I w - c_z e_z x F,  H = [e_x x F, e_y x F]  (3 x 2).

Heavy legs (``leg_balance``, on with ``controller.leg_dynamics``; kinematics/leg_momentum.py).
The robot is not one rigid body when its legs weigh: with s(q) = sum_j m_j p_j the legs' mass
moment, l and k their linear and angular momentum relative to the trunk (about O, B axes) and
dc = (s(q) - s(q_home)) / m the legs' shift of the CoM from the home stance, the whole robot's
balance is exact with

* force:  sum F - f_leg = m h (rho = c + dc - r_imu),  f_leg = 2 w x l + dl/dt;
* moment: sum r x F - I dw - w x I w - dk/dt - w x k - dc x (sum F - f_leg)
  = c x (sum F - f_leg), I the whole robot's inertia about its CoM (home stance);

c (estimated) is the CoM at the home stance, a constant in B, and the reported CoM is c + dc,
the whole robot's CoM now (what ``Scalf3Plant.true_robot_com_B`` is). dl/dt and dk/dt are
filtered differences of the low-passed momenta (like dw/dt below: exact for the filtered
equations); dc x f_leg takes this tick's dc (a product of two small terms). Left out: the rate
of the configuration-dependent inertia (dI_O/dt w, both factors small).

Filtering. dw/dt is a filtered difference of the gyro. The same first-order low-pass
(x_f <- x_f + alpha (x - x_f), alpha = dt / (tau + dt)) is applied to every term of both
regressions, so that for constant m and c the filtered equations hold exactly
(LP(y) = LP(H) c, and LP(dw/dt) = d/dt LP(w)). The gyro difference (w_k - w_{k-1}) / dt is the
angular acceleration of the previous tick (the forces of a tick act until the next sample), so
the moment regression uses the filter values of the previous tick (one tick late, consistent);
the force regression uses the current tick (force and accelerometer are simultaneous).

Estimators (Kalman filters with random-walk states, information-form updates with isotropic
measurement noise, so each update is a scalar or a 2 x 2 inverse):

* mass:  P^- = P + q_m^2 dt;  P^+ = 1 / (1 / P^- + w |h_f|^2 / R_m);
  m^+ = m + w P^+ h_f^T (y_f - h_f m) / R_m,  R_m = sigma_force^2;
* CoM:   P^- = P + q_c^2 dt I;  P^+ = (P^-^-1 + w H_f^T H_f / R_c)^-1;
  c^+ = c + w P^+ H_f^T (y_f - H_f c) / R_c,  R_c = sigma_moment^2.

The noise levels are those of the raw per-tick residuals: the low-pass keeps the low-frequency
content of white noise unchanged, so that is the right information rate for the correlated
filtered samples (once the filter's memory P / (information per tick) is long against tau).
w in [0, 1] is the support quality (sum of the stance weights / 2, clipped); an update needs
the filtered vertical support above ``min_support`` m_nominal g, and the filters settled
(``WARMUP_TAUS`` filter time constants after power-on).

Events, told apart from the force innovation e = y_f - h_f m rotated to W (:mod:`events`):

* **load / unload**: a persistent step in the vertical innovation e_z. A two-sided CUSUM with
  drift 0.5 ``detect_mass`` g (armed once sigma_m < ``arm_sigma``), on e_z minus a slow mean of
  e_z per stance pattern (four feet, pair A, pair B: a sensor offset gives each pair its own
  residual, which alternates with the gait), raises a suspicion; the
  estimates are rolled back to their values when the CUSUM last left 0 (the change's start) and
  frozen; after ``hold_time`` the load (unload) is confirmed if the mean e_z over the second half
  of the hold is still beyond the drift and above half its mean over the first half (a step or
  a ramp holds its level, a transient decays), and the mass and CoM covariances are inflated
  (``load_sigma_mass``, ``load_sigma_com``) so the estimates move to the new values fast; the
  change applies only from then on. A suspicion that does not persist is a vertical impact
  when the mean over the first half of its hold exceeded ``VERTICAL_IMPACT_N`` (a
  shove); a smaller one is dropped without an event (noise or a step below ``detect_mass``:
  reporting those as impacts gave false events under realistic sensing).
  The sums hold through a stance switch's event guard, or grow with the last innovation
  before it beyond the drift and ``BRIDGE_SIGMAS`` running stds (the guard bridge: a load
  building up when a switch falls is not delayed by the guard). The test is noise-scaled: drift and
  threshold grow by max(1, ``DRIFT_SIGMAS`` sigma_z / drift), sigma_z the running std of e_z
  about its pattern's baseline (sensed-force noise far above the noise model, Table 2's
  300-400 N, raises the drift instead of reading as loads). After a confirmed load/unload every
  pattern's baseline is learnt again (a cumulative mean, once sigma_m is below ``arm_sigma``)
  and the test waits ``REBASE_READY_S`` of it per pattern: the per-pair residual changes with
  the load (the old baselines read it as the opposite event).
* **small steps** (the payload floor, ``small_mass`` > 0): a second CUSUM, drift 0.5
  ``small_mass`` g (noise-scaled by ``SMALL_DRIFT_SIGMAS``), threshold ``small_threshold``, on
  e_test + |h_f| (m - m_slow), m_slow a slow reference of the mass (``SMALL_REF_TIME_S``): the
  fast test's innovation decays as the mass filter and the baselines learn a step, so a step
  below ~6 kg fell under its drift before its sums reached the threshold. Its suspicion holds
  ``small_hold`` and is confirmed if the mean over the whole hold stays beyond its drift and
  ``SMALL_PERSIST_SIGMAS`` running stds. The fast test keeps running through it (the estimates
  are frozen, so a larger step shows in full) and takes it over as its own suspicion (its
  onset, roll-back and hold; confirmed at the lower of the two levels): a step both see is as
  fast as before. A suspicion raised within ``SMALL_RETRY_S`` after one of the same sign was
  dropped for not persisting keeps the dropped one's onset (the same change, seen again).
* **impact** (pendulum strike, push): a transient external wrench, seen as a large horizontal
  force innovation: chi-square (2 dof) of e_xy over its variance above ``impact_chi2``. Updates
  and the CUSUM freeze until ``impact_holdoff`` after the last alarm (nothing is learnt from it;
  a pending load suspicion is dropped).
* **payload**: m_pyl = m - m_old and its position p_pyl = (m c - m_old c_old) / m_pyl (B, m),
  m_old and c_old the estimates before the last load/unload: the newest sample of a reference
  chain (:data:`REF_STAGES`) taken at least :data:`REF_MARGIN_S` before its onset. No cabin
  position is needed.

Every estimate comes with its standard deviation (square roots of P); the payload m - m_base
with the std of that difference, sqrt(P_m + P_bb - 2 P_mb): m_base is a copy of m taken at the
first load/unload, so its error then (the mass still settling after power-on) is a systematic
error of every later payload, which P_m alone does not carry.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import casadi as ca
import numpy as np

from scalf_casadi.conventions import GRAVITY, N_LEGS, TROT_PAIRS
from scalf_casadi.estimation.events import (
    EVENT_IMPACT,
    EVENT_LOAD,
    EVENT_NONE,
    EVENT_UNLOAD,
    chi_square,
    cusum_step,
)
from scalf_casadi.estimation.mass_com import MASS_COM, TICK_PARAMS
from scalf_casadi.layout import Field, Layout
from scalf_casadi.signals import SENSORS
from scalf_casadi.stage import Stage, pick

WRENCH_INPUT = Layout("wrench_input", [
    Field("t", 1, "s", "controller time (stamps the events)"),
    Field("stance", N_LEGS, "1", "stance weight of each foot in [0, 1] (update weight: sum / 2)"),
    Field("f_W", 3 * N_LEGS, "N", "ground force on each foot (eq. 20, legs' dynamics removed; 0 "
          "for a foot in the air), stacked by leg, W axes"),
    Field("r_W", 3 * N_LEGS, "m", "contact point of each foot relative to the trunk centre, "
          "stacked by leg, W axes"),
    Field("acc", 3, "m/s^2", "IMU specific force a - g, B axes"),
    Field("gyro", 3, "rad/s", "IMU angular velocity, B axes"),
    Field("R_WB", 9, "1", "orientation of B in W, row-major"),
    # Joint friction in the force balance (friction-aware balance):
    Field("phi_c_W", 3 * N_LEGS, "N / (N m)", "ground force on each foot of the Coulomb "
          "pattern: eq. 20 applied to tanh(dq / friction_velocity) (0 for a foot in the air), "
          "stacked by leg, W axes"),
    Field("phi_v_W", 3 * N_LEGS, "N / (N m s/rad)", "ground force on each foot of the viscous "
          "pattern: eq. 20 applied to dq (0 for a foot in the air), stacked by leg, W axes"),
    # Split switch guard (heavy legs): the event tests' guard, apart from the learning's.
    Field("event_guard", 1, "1", "1: no event test (impact, load/unload CUSUM) this tick, "
          "while the filters may still learn (a stance switch's guard); 0: tests on"),
    # Heavy legs in the balance (kinematics/leg_momentum.py):
    Field("leg_s", 3, "kg m", "the legs' mass moment sum m_j p_j about the trunk centre, B"),
    Field("leg_l", 3, "kg m/s", "the legs' linear momentum relative to the trunk, B"),
    Field("leg_k", 3, "kg m^2/s", "the legs' angular momentum about the trunk centre relative "
          "to the trunk, B"),
])
"""What the estimator reads each tick."""

WRENCH_PARAMS = Layout("wrench_params", [
    Field("dt", 1, "s", "tick"),
    Field("inertia", 3, "kg m^2", "trunk inertia about its CoM, principal, B axes"),
    Field("r_imu", 3, "m", "IMU position relative to the trunk centre, B"),
    Field("c_z", 1, "m", "CoM height relative to the trunk centre (not estimated), B"),
    Field("filter_tau", 1, "s", "time constant of the low-pass on every regression term"),
    Field("sigma_force", 1, "N", "raw per-tick std of the total-force residual, per component"),
    Field("sigma_moment", 1, "N m", "raw per-tick std of the moment residual, per component"),
    Field("q_mass", 1, "kg/sqrt(s)", "random-walk intensity of the mass"),
    Field("q_com", 1, "m/sqrt(s)", "random-walk intensity of c_x and c_y"),
    Field("m_nominal", 1, "kg", "nominal robot mass (the support gate's scale)"),
    Field("min_support", 1, "1", "updates need the filtered vertical support > this x "
          "m_nominal g"),
    Field("detect_mass", 1, "kg", "smallest payload step detected (CUSUM drift = half of it)"),
    Field("cusum_threshold", 1, "N s", "CUSUM alarm: excess vertical impulse beyond the drift"),
    Field("hold_time", 1, "s", "a load/unload suspicion is confirmed after this"),
    Field("baseline_time", 1, "s", "time constant of the per-pattern innovation baseline"),
    Field("arm_sigma", 1, "kg", "the CUSUM runs only while sigma_m is below this"),
    Field("impact_chi2", 1, "1", "impact alarm: chi-square (2 dof) of the horizontal innovation"),
    Field("impact_holdoff", 1, "s", "updates frozen this long after the last impact alarm"),
    Field("load_sigma_mass", 1, "kg", "mass std added at a confirmed load/unload"),
    Field("load_sigma_com", 1, "m", "c_x, c_y std added at a confirmed load/unload"),
    Field("com_limit", 1, "m", "bound of |c_x| and |c_y|"),
    Field("sigma_floor", 2, "kg, m", "[mass, CoM] systematic error added in quadrature to the "
          "reported sigmas (not to the filters)"),
    Field("sigma_scale", 2, "1", "[mass, CoM] ratio of the estimate's actual error std to the "
          "filter's (its noise model's) in the reported sigmas (not in the filters)"),
    # Friction-aware balance, gated event statistics:
    Field("sigma_friction", 2, "N m, N m s/rad", "prior std of the joint friction [Coulomb, "
          "viscous] estimated with the mass (0: that term is not estimated)"),
    Field("friction_velocity", 1, "rad/s", "velocity scale of the Coulomb pattern tanh(dq / v)"),
    # Heavy legs in the balance:
    Field("leg_balance", 2, "1", "[configuration CoM, momentum rates] of the legs in the "
          "balance: 1 on, 0 off (one rigid body)"),
    Field("leg_s_home", 3, "kg m", "the legs' mass moment at the home stance, B (the estimated "
          "c is the CoM at that stance; the legs' shift from it is known)"),
    # Small-step test (the payload floor):
    Field("small_mass", 1, "kg", "smallest payload step the small-step test detects (its CUSUM "
          "drift = half of it; 0: off)"),
    Field("small_threshold", 1, "N s", "small-step CUSUM alarm: excess vertical impulse beyond "
          "its drift"),
    Field("small_hold", 1, "s", "a small-step suspicion is confirmed after this"),
])
"""Numbers of the estimator (FMU parameters), packed by :meth:`WrenchEstimator.params_vector`."""

WRENCH_MEMORY = Layout("wrench_memory", [
    Field("age", 1, "s", "time since power-on (0: the first tick initialises the filters)"),
    Field("m", 1, "kg", "total supported mass estimate"),
    Field("P_m", 1, "kg^2", "variance of m"),
    Field("c", 2, "m", "CoM estimate [c_x, c_y], B"),
    Field("P_c", 3, "m^2", "covariance of c: [xx, xy, yy]"),
    Field("y_m", 3, "N", "low-passed total ground force, B"),
    Field("h_m", 3, "m/s^2", "low-passed CoM acceleration minus gravity, B"),
    Field("y_c", 3, "N m", "low-passed sum r x F - w x I w - c_z e_z x F, B"),
    Field("H_c", 6, "N", "low-passed regressor [e_x x F, e_y x F] (column-major 3 x 2), B"),
    Field("w_f", 3, "rad/s", "low-passed gyro, B"),
    Field("cusum", 2, "N s", "CUSUM sums [up, down] of the vertical innovation"),
    Field("snap", 6, "kg, m", "[m, c_x, c_y] when each CUSUM sum last left 0 [up; down]"),
    Field("t_zero", 2, "s", "time each CUSUM sum last left 0 [up, down]"),
    Field("suspect", 1, "", "+1 load suspected, -1 unload suspected, 0 none"),
    Field("suspect_time", 1, "s", "time since the suspicion was raised"),
    Field("suspect_onset", 1, "s", "estimated start of the suspected change"),
    Field("early_sum", 1, "N", "sum of the vertical innovation over the first half of the hold"),
    Field("early_n", 1, "ticks", "samples in early_sum"),
    Field("late_sum", 1, "N", "sum of the vertical innovation over the second half of the hold"),
    Field("late_n", 1, "ticks", "samples in late_sum"),
    Field("e_base", 3, "N", "slow mean of the vertical innovation per stance pattern "
          "[four feet, pair A, pair B]"),
    Field("impact_left", 1, "s", "remaining impact hold-off"),
    Field("m_old", 1, "kg", "mass estimate before the last load/unload"),
    Field("c_old", 2, "m", "CoM estimate before the last load/unload, B"),
    Field("n_events", 3, "count", "confirmed events [load, unload, impact]"),
    Field("t_events", 3, "s", "onset of the last event of each kind [load, unload, impact] "
          "(-1 none)"),
    # Friction-aware balance:
    Field("k_f", 2, "N m, N m s/rad", "joint friction estimate [Coulomb, viscous]"),
    Field("P_mf", 5, "", "covariance of [m, k_c, k_v] besides P_m: [m k_c, m k_v, k_c k_c, "
          "k_c k_v, k_v k_v]"),
    Field("phi_c", 3, "N / (N m)", "low-passed total Coulomb pattern force, B"),
    Field("phi_v", 3, "N / (N m s/rad)", "low-passed total viscous pattern force, B"),
    Field("mphi_c", 3, "N m / (N m)", "low-passed sum r x Coulomb pattern force, B"),
    Field("mphi_v", 3, "N m / (N m s/rad)", "low-passed sum r x viscous pattern force, B"),
    Field("m_base", 1, "kg", "mass before the first load/unload (a constant state of the "
          "filter from then on, refined with the friction)"),
    Field("P_b", 4, "", "covariance of m_base with [m, k_c, k_v] and its variance"),
    Field("var_e", 1, "N^2", "running variance of the horizontal force innovation per "
          "component (the impact test's scale, at least the noise model's)"),
    Field("base_age", 3, "s", "time each stance pattern's baseline has learnt [four feet, "
          "pair A, pair B]"),
    # Event timing: noise-scaled vertical test.
    Field("var_z", 1, "N^2", "running variance of the tested vertical innovation e_z minus its "
          "pattern's baseline (scales the load/unload test's drift and threshold; 0 unlearnt)"),
    Field("var_z_age", 1, "s", "time var_z has learnt (a cumulative mean until VAR_TIME_S)"),
    # Payload reference (payload mass and position; see REF_STAGES): [m, c_x, c_y]
    # sampled every REF_PERIOD_S, newest first, held while a load/unload is suspected.
    Field("ref_m", 6, "kg", "mass estimate of each reference stage, newest first"),
    Field("ref_c", 12, "m", "CoM estimate [c_x, c_y] of each stage, stacked, B"),
    Field("ref_t", 6, "s", "controller time each stage was sampled (1e9: empty)"),
    Field("ref_left", 1, "s", "time to the next reference sample"),
    # Guard bridge (load latency; see BRIDGE_SIGMAS): the last tested innovation.
    Field("e_hold", 1, "N", "the load/unload test's last innovation before a stance switch's "
          "guard (the CUSUM carries it through the guard)"),
    # Heavy legs in the balance: low-passed momenta (their differences are the filtered rates)
    # and the low-passed products with the gyro and the forces.
    Field("leg_l_f", 3, "kg m/s", "low-passed legs' linear momentum relative to the trunk, B"),
    Field("leg_k_f", 3, "kg m^2/s", "low-passed legs' angular momentum relative to the trunk, B"),
    Field("leg_wl_f", 3, "N", "low-passed 2 w x l (Coriolis force of the legs' momentum), B"),
    Field("leg_wk_f", 3, "N m", "low-passed w x k, B"),
    Field("leg_dcF_f", 3, "N m", "low-passed dc x sum F (moment of the legs' CoM shift), B"),
    # Small-step test (payload floor; see SMALL_REF_TIME_S):
    Field("m_slow", 1, "kg", "slow reference of the mass estimate (time constant "
          "SMALL_REF_TIME_S; follows m while the test is not armed)"),
    Field("cusum_small", 2, "N s", "small-step CUSUM sums [up, down] of the vertical innovation "
          "against m_slow"),
    Field("snap_small", 6, "kg, m", "[m, c_x, c_y] when each small-step sum last left 0 "
          "[up; down]"),
    Field("t_zero_small", 2, "s", "time each small-step sum last left 0 [up, down]"),
    Field("suspect_small", 1, "", "1: the current suspicion was raised by the small-step test; "
          "2: the fast test took it over; 0: the fast test raised it"),
    Field("retry", 2, "s", "the onset of the last suspicion dropped for not persisting, and the "
          "time it stays the onset of a new one of the same sign (SMALL_RETRY_S; > 0 load, < 0 "
          "unload)"),
])
"""Everything the estimator remembers from one tick to the next."""

WRENCH_OUTPUT = Layout("wrench_output", [
    Field("m", 1, "kg", "total supported mass estimate (robot + payloads)"),
    Field("sigma_m", 1, "kg", "std of the mass"),
    Field("c", 2, "m", "CoM estimate [c_x, c_y] relative to the trunk centre, B (heavy legs "
          "in the balance: the whole robot's now, the home-stance estimate plus the legs' "
          "shift)"),
    Field("sigma_c", 2, "m", "std of c_x, c_y"),
    Field("m_pyl", 1, "kg", "last payload change m - m_old (< 0 unload; 0 before any)"),
    Field("p_pyl", 2, "m", "position of the last payload change (m c - m_old c_old) / m_pyl, B"),
    Field("event", 1, "", "event confirmed this tick: 0 none, 1 load, 2 unload, 3 impact"),
    Field("event_time", 1, "s", "estimated onset of that event (-1 none)"),
    Field("state", 1, "", "0 learning, 1 load/unload suspected, 2 impact hold-off, 3 no support"),
    Field("chi2", 1, "1", "chi-square of the horizontal force innovation"),
    Field("innov_z", 1, "N", "vertical force innovation (low-passed), W"),
    Field("innov_c", 3, "N m", "moment innovation y - H c, B"),
    Field("k_f", 2, "N m, N m s/rad", "joint friction estimate [Coulomb, viscous]"),
    Field("m_base", 1, "kg", "mass before the first load/unload (m until then), refined"),
    Field("sigma_pyl", 1, "kg", "std of the payload m - m_base (the controller's m_pyl; "
          "m_base's error, frozen at the first load/unload, included), scaled and floored as "
          "sigma_m; sigma_m before the first load/unload"),
])
"""Per-tick outputs (logs, ESTIMATE, FMU outputs)."""

WARMUP_TAUS = 5.0
"""Updates and event tests start this many filter time constants after power-on (the filters
start from a raw sample, whose noise is not yet filtered)."""
MIN_MASS = 1.0
"""Lower clamp of the mass estimate, kg (keeps the payload position finite)."""
VERTICAL_IMPACT_N = 0.5 * 3.0 * 20.0 * GRAVITY
"""A load/unload suspicion that does not persist is reported as a (vertical) impact only when
the mean vertical innovation over the first half of its hold exceeded this, N (294 N: three
CUSUM drifts at detect_mass 20 kg, the rule chosen on the tuning cases trot-in-place
[0.05, 0.04] and [-0.06, 0.03] m, the payload scenario with 15-60 kg, the pendulum; realistic
plant; an absolute force since detect_mass may now be lower: a small shove is no event)."""
BASELINE_READY = 0.5
"""The load/unload test runs on a stance pattern once its baseline has learnt this many
``baseline_time`` (0.5 s of gated samples at 1 s: ~1.4 s of trot for each pair)."""
VAR_TIME_S = 1.0
"""Time constant of the running variance of the horizontal innovation, s."""
VAR_CLIP = 25.0
"""A sample enters that variance clipped at this many times the current scale (a push that has
not raised the alarm yet does not inflate it)."""
MIN_LATE_SAMPLES = 10
"""A load/unload suspicion is decided once the second half of its hold has this many gated
samples (ticks) ..."""
MAX_HOLD_FACTOR = 3.0
"""... or, at the latest, this many hold times after it was raised."""
REBASE_READY_S = 0.4
"""After a confirmed load/unload every stance pattern's baseline learns again from scratch (a
cumulative mean, then the ``baseline_time`` average), and the load/unload test runs on a pattern
once it has learnt this long, s (about two stances of each pair, ~1.3 s of trot): the per-pair
residual changes with the load, and the old baseline read it as the opposite event (an 'unload'
0.6 s after a 110 kg load). 0.15 s (one stance) was not enough: the first stance after the load
still carries the friction estimate's settling (82 kg, tuning draw 1, seed 4: a baseline 40 N
off and a false load 1.2 s after the load at cusum_threshold 1.5 N s)."""
BRIDGE_SIGMAS = 1.0
"""Guard bridge: through a stance switch's event guard the CUSUM integrates the last innovation
before the guard less this many running stds of the tested innovation beyond the drift (0: a
single noisy sample, Table 2's 200 N per foot in V-C ideal, bridged into a false load at 2.0 s;
chosen on V-C ideal and the tuning draws tune150 / tune-small, seeds 0-2)."""
DRIFT_SIGMAS = 1.0
"""Noise-scaled vertical test: the CUSUM drift is at least this many running standard deviations
of the tested innovation, and the threshold grows in proportion (realistic sensing: ~20 N
against a 24.5 N drift, unchanged; Table 2's 400 N per foot: ~95 N)."""
PERSIST_SIGMAS = 0.5
"""A suspicion is confirmed only if the mean over the second half of its hold exceeds the drift by
this many running stds of the tested innovation (V-D at 0.2 m/s, seed 0, cusum_threshold 1.5 N s:
a +35 N swell in one stance, 23 N std, read as a load at 16.6 s; realistic: ~11 N, so a step of
detect_mass 5 kg, 49 N, still passes)."""
SMALL_REF_TIME_S = 3.0
"""Small-step test: time constant of the slow mass reference m_slow, s (long against the test's
detection time, ~0.5 s, so that a step keeps its level; short against the estimate's creep,
~0.1 kg/s under realistic sensing, ~3 N of lag)."""
SMALL_DRIFT_SIGMAS = 0.5
"""Small-step test: its drift is at least this many running stds of the tested innovation."""
SMALL_PERSIST_SIGMAS = 0.25
"""A small-step suspicion is confirmed only if the mean over its whole hold exceeds its drift by
this many running stds of the tested innovation."""
SMALL_RETRY_S = 1.0
"""With the small-step test: a suspicion raised within this long after one of the same sign was
dropped for not persisting keeps the dropped one's onset, s."""
MIN_PAYLOAD = 1.0
"""|m_pyl| below this reports no payload position, kg."""
REF_STAGES = 6
"""Payload reference: the estimate [m, c_x, c_y] is sampled every :data:`REF_PERIOD_S` into a
chain of this many stages (newest first; the chain holds while a load/unload is suspected, so
it spans the 0.6 s before the suspicion). A confirmed load/unload takes as its "before" values
(``m_old``, ``c_old``, and ``m_base`` at the first change) the newest stage sampled at least
:data:`REF_MARGIN_S` before the change's estimated onset, instead of the filter's values at the
onset: the onset is when the CUSUM last left 0, and a CUSUM that restarts during the 0.2 s load
ramp (a stance switch's transient pulls it back to 0) puts the onset after the filter has
already learnt part of the load (tuning draw 14.9 kg, seed 4: onset 3.266 s for a ramp from 3.0
s, m had risen 303.4 -> 304.2 kg; the payload read 1.06 kg low)."""
REF_PERIOD_S = 0.1
"""Sampling period of the payload reference chain, s."""
REF_MARGIN_S = 0.2
"""The "before" values of a load/unload are at least this long before its onset, s (the load
ramp, 0.2 s; chosen on the traces of Table 3 c1 20 / 100 kg seed 0, c4 20 kg seed 2 and the
tuning draw 14.9 kg seed 4)."""


@dataclass(frozen=True)
class WrenchEstimator:
    """Description of the wrench estimator (numbers only; :meth:`function` builds the graph).

    Attributes:
        dt: tick, s.
        inertia: trunk inertia about its CoM, principal, B axes, kg m^2 (3,).
        r_imu: IMU position relative to the trunk centre, B, m (3,).
        c_z: CoM height relative to the trunk centre, m (not estimated: unobservable).
        filter_tau: low-pass time constant of every regression term, s.
        sigma_force: raw per-tick std of the total-force residual per component, N (the
            measurement noise of the mass filter; also scales the impact test).
        sigma_moment: raw per-tick std of the moment residual per component, N m.
        q_mass: random walk of the mass, kg/sqrt(s). q_com: of c_x, c_y, m/sqrt(s).
        m_nominal: nominal robot mass, kg: the support gate's scale (not the estimate, which
            could lock the gate shut after a bad start).
        min_support: updates need the filtered vertical support above this fraction of
            m_nominal g.
        detect_mass: smallest payload change to detect, kg (CUSUM drift 0.5 detect_mass g).
        cusum_threshold: CUSUM alarm level, excess vertical impulse, N s.
        hold_time: confirmation time of a load/unload, s.
        baseline_time: time constant of the per-stance-pattern mean of the vertical innovation
            that the load test subtracts (per-pair sensor offsets), s.
        arm_sigma: the load/unload test runs only while sigma_m is below this, kg.
        impact_chi2: impact alarm level of the chi-square (2 dof) of the horizontal innovation.
        impact_holdoff: updates frozen this long after the last impact alarm, s.
        load_sigma_mass: mass std added at a confirmed load/unload, kg.
        load_sigma_com: c_x, c_y std added at a confirmed load/unload, m.
        com_limit: bound of |c_x|, |c_y|, m.
        sigma_floor: [mass kg, CoM m] systematic error (sensor biases, unmodelled leg dynamics)
            added in quadrature to the reported standard deviations only; 0: white noise only.
        sigma_scale: [mass, CoM] factor on the filters' standard deviations in the reported
            ones (1: the filters' own): the filters' noise levels (``sigma_force``,
            ``sigma_moment``) are the raw residuals' bounds, chosen for the event tests, while
            the low-passed residuals the estimates average are smaller; the reported sigma is
            sqrt((scale sqrt(P))^2 + floor^2), P the variance of m (``sigma_m``), of the payload
            m - m_base (``sigma_pyl``) or of c_x, c_y.
        sigma_friction: prior std of the joint friction [Coulomb N m, viscous N m s/rad]
            estimated with the mass (the friction-aware balance); 0: that term is not estimated.
        friction_velocity: velocity scale v of the Coulomb pattern tanh(dq / v), rad/s.
        leg_balance: [configuration CoM, momentum rates] of heavy legs in the balance, 1 on,
            0 off (see the module docstring, "Heavy legs").
        leg_s_home: the legs' mass moment sum m_j p_j at the home stance, B, kg m.
        small_mass: smallest payload step of the small-step test, kg (drift 0.5 small_mass g
            against the slow mass reference; 0: the test is off).
        small_threshold: its CUSUM alarm level, N s. small_hold: its confirmation time, s.
    """

    dt: float = 0.001
    inertia: tuple[float, float, float] = (9.684375, 47.795833, 54.360833)
    r_imu: tuple[float, float, float] = (0.0, 0.0, 0.0)
    c_z: float = 0.0
    filter_tau: float = 0.02
    sigma_force: float = 40.0
    sigma_moment: float = 30.0
    q_mass: float = 0.2
    q_com: float = 0.001
    m_nominal: float = 300.0
    min_support: float = 0.5
    detect_mass: float = 10.0
    cusum_threshold: float = 5.0
    hold_time: float = 0.15
    baseline_time: float = 1.0
    arm_sigma: float = 2.0
    impact_chi2: float = 400.0
    impact_holdoff: float = 0.3
    load_sigma_mass: float = 50.0
    load_sigma_com: float = 0.1
    com_limit: float = 0.3
    sigma_floor: tuple[float, float] = (0.0, 0.0)
    sigma_scale: tuple[float, float] = (1.0, 1.0)
    sigma_friction: tuple[float, float] = (0.0, 0.0)
    friction_velocity: float = 0.05
    leg_balance: tuple[float, float] = (0.0, 0.0)
    leg_s_home: tuple[float, float, float] = (0.0, 0.0, 0.0)
    small_mass: float = 0.0
    small_threshold: float = 3.0
    small_hold: float = 0.3

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            if not all(np.isfinite(x) for x in vals):
                raise ValueError(f"WrenchEstimator.{f.name}: not finite: {v!r}")
        if (len(self.inertia) != 3 or len(self.r_imu) != 3 or len(self.sigma_floor) != 2
                or len(self.sigma_friction) != 2 or len(self.sigma_scale) != 2
                or len(self.leg_balance) != 2 or len(self.leg_s_home) != 3):
            raise ValueError("WrenchEstimator: inertia, r_imu and leg_s_home need 3 values, "
                             "sigma_floor, sigma_scale, sigma_friction and leg_balance 2")
        if not min(self.sigma_scale) > 0:
            raise ValueError(f"WrenchEstimator.sigma_scale: expected > 0, got "
                             f"{self.sigma_scale!r}")
        for name in ("sigma_floor", "sigma_friction"):
            if min(getattr(self, name)) < 0:
                raise ValueError(f"WrenchEstimator.{name}: expected >= 0, got "
                                 f"{getattr(self, name)!r}")
        positive = ("dt", "filter_tau", "m_nominal", "sigma_force", "sigma_moment", "detect_mass",
                    "cusum_threshold", "hold_time", "baseline_time", "arm_sigma", "impact_chi2",
                    "com_limit", "friction_velocity", "small_threshold", "small_hold")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"WrenchEstimator.{name}: expected > 0, got "
                                 f"{getattr(self, name)!r}")
        if min(self.inertia) <= 0:
            raise ValueError(f"WrenchEstimator.inertia: expected > 0, got {self.inertia!r}")
        nonneg = ("q_mass", "q_com", "min_support", "impact_holdoff", "load_sigma_mass",
                  "load_sigma_com", "small_mass")
        for name in nonneg:
            if not getattr(self, name) >= 0:
                raise ValueError(f"WrenchEstimator.{name}: expected >= 0, got "
                                 f"{getattr(self, name)!r}")

    def params_vector(self) -> np.ndarray:
        """(WRENCH_PARAMS.size,) vector of these numbers."""
        return WRENCH_PARAMS.pack({f.name: getattr(self, f.name) for f in fields(self)})

    def initial_memory(self, mass: float, com=(0.0, 0.0), sigma_mass: float = 30.0,
                       sigma_com: float = 0.1) -> np.ndarray:
        """Memory at power-on.

        Args:
            mass: prior total mass, kg (e.g. the nominal trunk mass).
            com: prior [c_x, c_y], B, m.
            sigma_mass: prior std of the mass, kg. sigma_com: prior std of c_x and c_y, m.
        """
        return WRENCH_MEMORY.pack(dict(
            m=mass, P_m=sigma_mass ** 2, c=com, P_c=[sigma_com ** 2, 0.0, sigma_com ** 2],
            m_old=mass, c_old=com, t_events=[-1.0, -1.0, -1.0], m_slow=mass,
            ref_m=[mass] * REF_STAGES, ref_c=list(com) * REF_STAGES, ref_t=[1e9] * REF_STAGES),
            default=0.0)

    @staticmethod
    def function() -> ca.Function:
        """The CasADi function ``wrench_estimator`` (see :func:`build_wrench_function`)."""
        return build_wrench_function()


def _inv3_sym(A):
    """Inverse of a symbolic symmetric positive-definite 3 x 3 matrix by its adjugate."""
    a, b, c = A[0, 0], A[0, 1], A[0, 2]
    d, e, f = A[1, 1], A[1, 2], A[2, 2]
    c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
    c11, c12, c22 = a * f - c * c, b * c - a * e, a * d - b * b
    det = a * c00 + b * c01 + c * c02
    return ca.vertcat(ca.horzcat(c00, c01, c02), ca.horzcat(c01, c11, c12),
                      ca.horzcat(c02, c12, c22)) / det


def _cross(a, b):
    return ca.vertcat(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                      a[0] * b[1] - a[1] * b[0])


def _cumulative_weight(age, horizon, dt):
    """Update weight of a running mean that has learnt ``age`` s: ``dt / age`` (a cumulative
    mean) until ``horizon`` s, then ``dt / horizon`` (a first-order average of that time
    constant)."""
    return dt / ca.fmax(ca.fmin(age, horizon), dt)


def build_wrench_function() -> ca.Function:
    """``wrench_estimator(mem, inputs, params) -> (mem_next, out)`` (see the module doc).

    Inputs:
        mem: [WRENCH_MEMORY.size] layout :data:`WRENCH_MEMORY`.
        inputs: [WRENCH_INPUT.size] layout :data:`WRENCH_INPUT`.
        params: [WRENCH_PARAMS.size] layout :data:`WRENCH_PARAMS`.

    Outputs:
        mem_next: [WRENCH_MEMORY.size]; out: [WRENCH_OUTPUT.size] layout :data:`WRENCH_OUTPUT`.
    """
    mem = ca.SX.sym("mem", WRENCH_MEMORY.size)
    inp = ca.SX.sym("inputs", WRENCH_INPUT.size)
    par = ca.SX.sym("params", WRENCH_PARAMS.size)
    M, U, P = WRENCH_MEMORY.unpack(mem), WRENCH_INPUT.unpack(inp), WRENCH_PARAMS.unpack(par)
    dt, t = P["dt"], U["t"]
    first = M["age"] <= 0
    warm = M["age"] > WARMUP_TAUS * P["filter_tau"]   # filters settled: the tests may run
    alpha = dt / (P["filter_tau"] + dt)
    R = ca.reshape(U["R_WB"], 3, 3).T            # row-major input
    inertia = P["inertia"]
    ex, ey, ez = ca.DM([1, 0, 0]), ca.DM([0, 1, 0]), ca.DM([0, 0, 1])

    # Raw terms of this tick, B axes (the caller zeroes the forces of feet in the air).
    F, Mr = ca.SX.zeros(3), ca.SX.zeros(3)
    Phc, Phv, MPc, MPv = ca.SX.zeros(3), ca.SX.zeros(3), ca.SX.zeros(3), ca.SX.zeros(3)
    for i in range(N_LEGS):
        f_B = R.T @ U["f_W"][3 * i:3 * i + 3]
        r_B = R.T @ U["r_W"][3 * i:3 * i + 3]
        F += f_B
        Mr += _cross(r_B, f_B)
        pc_B = R.T @ U["phi_c_W"][3 * i:3 * i + 3]
        pv_B = R.T @ U["phi_v_W"][3 * i:3 * i + 3]
        Phc += pc_B
        Phv += pv_B
        MPc += _cross(r_B, pc_B)
        MPv += _cross(r_B, pv_B)
    w = U["gyro"]
    w_f_prev = ca.if_else(first, w, M["w_f"])
    w_f = w_f_prev + alpha * (w - w_f_prev)
    dw = (w_f - w_f_prev) / dt                   # LP(dw/dt) of the previous tick
    Iw = inertia * w
    c_prev = M["c"]
    c3 = ca.vertcat(c_prev, P["c_z"])
    # Heavy legs: the whole robot's CoM is c + dc, dc the legs' shift from the home stance
    # (known from the joint angles), and the legs' momenta relative to the trunk enter the
    # balance (module docstring, "Heavy legs"); both 0 with leg_balance = [0, 0].
    g_com, g_mom = P["leg_balance"][0], P["leg_balance"][1]
    dc = g_com * (U["leg_s"] - P["leg_s_home"]) / ca.fmax(M["m"], MIN_MASS)
    l_leg, k_leg = g_mom * U["leg_l"], g_mom * U["leg_k"]
    rho = c3 + dc - P["r_imu"]
    h_raw = U["acc"] + _cross(w, _cross(w, rho))       # a_c - g without the dw term
    yc_raw = Mr - _cross(w, Iw) - P["c_z"] * _cross(ez, F)
    Hc_raw = ca.vertcat(_cross(ex, F), _cross(ey, F))                  # column-major 3 x 2

    def lp(name, raw):
        prev = ca.if_else(first, raw, M[name])
        return prev, prev + alpha * (raw - prev)

    ym_prev, y_m = lp("y_m", F)
    hm_prev, h_m = lp("h_m", h_raw)
    # Heavy legs: the legs' momentum rates are filtered differences of their low-passed
    # momenta (LP(dl/dt) = d/dt LP(l), as the gyro's dw: exact for the filtered equations), the
    # previous tick's; the products with w and the forces are low-passed as they are.
    l_prev, leg_l_f = lp("leg_l_f", l_leg)
    k_prev, leg_k_f = lp("leg_k_f", k_leg)
    wl_prev, leg_wl_f = lp("leg_wl_f", 2 * _cross(w, l_leg))
    wk_prev, leg_wk_f = lp("leg_wk_f", _cross(w, k_leg))
    dcF_prev, leg_dcF_f = lp("leg_dcF_f", _cross(dc, F))
    dl = (leg_l_f - l_prev) / dt
    dk = (leg_k_f - k_prev) / dt
    f_leg = dl + wl_prev                         # the legs' share of sum F: 2 w x l + dl/dt
    # Force balance of the previous tick, with its angular acceleration (LP(dw x rho) =
    # LP(dw) x rho for a constant rho): y_f = h_f m (the ground forces less the legs' share).
    y_f = ym_prev - f_leg
    h_f = hm_prev + _cross(dw, rho)
    yc_prev, y_c = lp("y_c", yc_raw)
    Hc_prev, H_c = lp("H_c", Hc_raw)
    # Friction-aware balance: the load cells measure the actuators, the ground sees the actuators
    # minus the joint friction k_c sgn(dq) + k_v dq, so the true ground force is
    # F - k_c phi_c - k_v phi_v (eq. 20 is linear in the torques): y_f = h_f m + phi_c k_c +
    # phi_v k_v, and the moment regression takes the corrected forces.
    phc_prev, phi_c = lp("phi_c", Phc)
    phv_prev, phi_v = lp("phi_v", Phv)
    mpc_prev, mphi_c = lp("mphi_c", MPc)
    mpv_prev, mphi_v = lp("mphi_v", MPv)
    k_f = M["k_f"]

    # Gate: enough vertical support, feet standing.
    m_prev = M["m"]
    quality = ca.fmin(ca.fmax(ca.sum1(U["stance"]) / 2, 0), 1)
    support = (R @ y_f)[2] > P["min_support"] * P["m_nominal"] * GRAVITY
    gate = ca.logic_and(ca.logic_and(support, quality > 0), warm)
    # The event tests' gate: also shut during a stance switch's event guard (the learning,
    # below, uses ``gate``: with heavy legs it keeps the touchdown / lift-off samples).
    gate_t = ca.logic_and(gate, 1 - U["event_guard"][0])

    # Force innovation (filtered) e = y_f - h_f m, split along h_f (a mass error shows only
    # there: e = (m_true - m) h_f; ~ vertical, W) and across it (an external force: ~ horizontal).
    Hm = ca.horzcat(h_f, phc_prev, phv_prev)            # 3 x 3: [m, k_c, k_v] -> force
    e_B = y_f - Hm @ ca.vertcat(m_prev, k_f)
    h_norm = ca.fmax(ca.norm_2(h_f), 1e-6)
    e_z = ca.dot(h_f, e_B) / h_norm                    # N, > 0: more support than m explains
    e_perp = e_B - h_f * (e_z / h_norm)
    P_m_prev = M["P_m"]
    var_f = P["sigma_force"] ** 2 * alpha / (2 - alpha)
    # The impact test's scale: the noise model's variance or, if larger, the innovation's own
    # running variance (zero-mean sensor noise above the model, e.g. Table 2's 100-400 N per
    # foot, is then not read as a push; an impact is a jump above the running level).
    var_e_prev = ca.if_else(first, var_f, M["var_e"])
    chi2 = chi_square(e_perp, ca.fmax(var_f, var_e_prev))

    # Impact: alarm, hold-off.
    alarm_imp = ca.logic_and(gate_t, chi2 > P["impact_chi2"])
    was_impact = M["impact_left"] > 0
    impact_left = ca.if_else(alarm_imp, P["impact_holdoff"] + dt,
                             ca.fmax(M["impact_left"] - dt, 0))
    in_impact = impact_left > 0
    new_impact = ca.logic_and(alarm_imp, 1 - was_impact)

    # Per-pattern baseline of e_z (four feet, pair A, pair B): sensor offsets (a torque bias
    # maps to a different force bias on each foot) leave each stance pair its own residual,
    # which alternates with the gait; the load test sees e_z minus the current pair's baseline.
    (fa, ha), (fb, hb) = TROT_PAIRS
    s_a = ca.fmin(U["stance"][fa], U["stance"][ha]) > 0
    s_b = ca.fmin(U["stance"][fb], U["stance"][hb]) > 0
    pattern = ca.vertcat(ca.logic_and(s_a, s_b), ca.logic_and(s_a, 1 - s_b),
                         ca.logic_and(s_b, 1 - s_a))
    base = ca.dot(pattern, M["e_base"])
    e_test = e_z - base

    # Load / unload: CUSUM on e_test, suspicion, confirmation after the hold.
    # Noise-scaled vertical test: drift at least DRIFT_SIGMAS running stds of e_test, the
    # threshold in proportion (Table 2's 300-400 N of force noise raise both instead of reading
    # the noise as loads).
    var_z_prev = ca.if_else(first, 0, M["var_z"])
    drift0 = 0.5 * P["detect_mass"] * GRAVITY
    noise_ratio = ca.fmax(1, DRIFT_SIGMAS * ca.sqrt(var_z_prev) / drift0)
    drift = drift0 * noise_ratio
    threshold = P["cusum_threshold"] * noise_ratio
    sigma_ok = ca.sqrt(P_m_prev) < P["arm_sigma"]
    suspect_prev = M["suspect"]
    # ... and only once the current pattern's baseline has learnt for BASELINE_READY
    # baseline times (the first pair stances of the trot otherwise read a sensor offset as a
    # load: false loads at the trot start), REBASE_READY_S after a load/unload (re-baselined).
    had_change = (M["n_events"][0] + M["n_events"][1]) > 0.5  # a load/unload before this tick
    ready_time = ca.if_else(had_change, REBASE_READY_S, BASELINE_READY * P["baseline_time"])
    ready = ca.dot(pattern, M["base_age"]) >= ready_time
    armed = ca.logic_and(sigma_ok, ready)
    # The fast test also runs through a small-step suspicion (the estimates are frozen then, so
    # a larger step shows in full): its alarm takes the suspicion over (``upgrade``, below).
    free = ca.fabs(suspect_prev) < 0.5
    was_small = ca.logic_and(ca.logic_and(M["suspect_small"] > 0.5, M["suspect_small"] < 1.5),
                             1 - free)
    from_small = ca.logic_and(M["suspect_small"] > 1.5, 1 - free)
    free_fast = ca.logic_or(free, was_small)
    cusum_on = ca.logic_and(ca.logic_and(gate_t, armed),
                            ca.logic_and(1 - in_impact, free_fast))
    s_up, s_dn = cusum_step(M["cusum"][0], M["cusum"][1], e_test, drift, dt, cusum_on)
    # While the gate is shut (a stance switch's guard, no support) the sums hold: a step that
    # starts before a switch keeps what it accumulated (before: reset every 0.33 s). Not
    # ``armed``: the guard zeroes the stance weights, hence the pattern and its readiness (the
    # sums were reset at every guard).
    pause = ca.logic_and(ca.logic_and(1 - gate_t, sigma_ok),
                         ca.logic_and(1 - in_impact, free_fast))
    s_up = ca.if_else(pause, M["cusum"][0], s_up)
    s_dn = ca.if_else(pause, M["cusum"][1], s_dn)
    # Guard bridge: through a stance switch's event guard (feet supported) the CUSUM carries on
    # with the last tested innovation before the guard, less BRIDGE_SIGMAS running stds, instead
    # of holding its sums: a load ramping in when a switch falls otherwise waited out the guard's
    # 0.1 s (tuning draws 'tune150' and 'tune-small': 14-17 kg confirmed 0.37 s after the load,
    # 0.28 s with the bridge). The suspicion it raises is still decided on the samples after
    # the guard (early / late sums are gated). A held value within the margin adds nothing (the
    # sums hold, as before), and a test that was off before the guard (not armed, e.g.
    # re-baselining after a load) bridges nothing (e_hold = 0).
    # (Not the support gate: the switch transient itself drops the filtered support below
    # min_support for part of the guard, which ended the bridge after 10-20 ms.)
    in_guard = U["event_guard"][0] > 0.5
    bridge = ca.logic_and(ca.logic_and(pause, warm), in_guard)
    bridge_excess = ca.fabs(M["e_hold"]) - drift - BRIDGE_SIGMAS * ca.sqrt(var_z_prev)
    bridged = ca.fmax(bridge_excess, 0) * dt          # the sums never fall in the guard (hold)
    s_up = ca.if_else(ca.logic_and(bridge, M["e_hold"] > 0), s_up + bridged, s_up)
    s_dn = ca.if_else(ca.logic_and(bridge, M["e_hold"] < 0), s_dn + bridged, s_dn)
    e_hold = ca.if_else(cusum_on, e_test, ca.if_else(bridge, M["e_hold"], 0))
    here = ca.vertcat(m_prev, c_prev)
    snap_up = ca.if_else(s_up <= 0, here, M["snap"][0:3])
    snap_dn = ca.if_else(s_dn <= 0, here, M["snap"][3:6])
    tz_up = ca.if_else(s_up <= 0, t, M["t_zero"][0])
    tz_dn = ca.if_else(s_dn <= 0, t, M["t_zero"][1])
    alarm_up = s_up > threshold
    alarm_dn = ca.logic_and(s_dn > threshold, 1 - alarm_up)
    start_fast = ca.logic_or(alarm_up, alarm_dn)

    # Small-step test (the payload floor): a second CUSUM with a smaller drift on the vertical
    # innovation against a slow reference of the mass, e_test + |h_f| (m - m_slow). The fast
    # test's innovation decays as the mass filter (memory ~0.6 s) and the pattern baselines
    # learn the step: a 3 kg step (29 N) fell below the 24.5 N drift before the sums reached
    # the threshold. Against m_slow (SMALL_REF_TIME_S) the step holds its level for the slower
    # test; a larger threshold and hold keep the stance-to-stance wander of the innovation
    # (+-10 N per stance under realistic sensing) from reading as loads. The fast test keeps
    # priority: a step it sees raises its suspicion first.
    small_on = P["small_mass"] > 0
    m_slow_prev = ca.if_else(first, m_prev, M["m_slow"])
    e_slow = e_test + h_norm * (m_prev - m_slow_prev)
    drift_s0 = 0.5 * P["small_mass"] * GRAVITY
    noise_s = ca.fmax(1, SMALL_DRIFT_SIGMAS * ca.sqrt(var_z_prev) / ca.fmax(drift_s0, 1e-6))
    drift_s = drift_s0 * noise_s
    threshold_s = P["small_threshold"] * noise_s
    cs_up, cs_dn = cusum_step(M["cusum_small"][0], M["cusum_small"][1], e_slow, drift_s, dt,
                              ca.logic_and(ca.logic_and(cusum_on, free), small_on))
    pause_s = ca.logic_and(ca.logic_and(pause, free), small_on)
    cs_up = ca.if_else(pause_s, M["cusum_small"][0], cs_up)
    cs_dn = ca.if_else(pause_s, M["cusum_small"][1], cs_dn)
    snap_up_s = ca.if_else(cs_up <= 0, here, M["snap_small"][0:3])
    snap_dn_s = ca.if_else(cs_dn <= 0, here, M["snap_small"][3:6])
    tz_up_s = ca.if_else(cs_up <= 0, t, M["t_zero_small"][0])
    tz_dn_s = ca.if_else(cs_dn <= 0, t, M["t_zero_small"][1])
    upgrade = ca.logic_and(start_fast, was_small)
    alarm_up_s = ca.logic_and(ca.logic_and(cs_up > threshold_s, small_on), 1 - start_fast)
    alarm_dn_s = ca.logic_and(ca.logic_and(cs_dn > threshold_s, small_on),
                              1 - ca.logic_or(start_fast, alarm_up_s))
    start_small = ca.logic_or(alarm_up_s, alarm_dn_s)
    alarm_up = ca.logic_or(alarm_up, alarm_up_s)
    alarm_dn = ca.logic_or(alarm_dn, alarm_dn_s)
    start = ca.logic_or(start_fast, start_small)

    suspecting = ca.fabs(suspect_prev) > 0.5
    # A small-step suspicion holds small_hold, on e_slow, with the small test's drift.
    hold = ca.if_else(was_small, P["small_hold"], P["hold_time"])
    e_hold_test = ca.if_else(was_small, e_slow, e_test)
    s_time = ca.if_else(suspecting, M["suspect_time"] + dt, 0)
    late = ca.logic_and(suspecting, s_time >= 0.5 * hold)
    early = ca.logic_and(suspecting, 1 - late)
    # Only samples the gate lets through count (a stance switch's guard carries the switch
    # transient, +-500 N: it made a 100 kg load look like a decaying transient).
    early_sum = M["early_sum"] + early * gate_t * e_hold_test
    early_n = M["early_n"] + early * gate_t
    late_sum = M["late_sum"] + late * gate_t * e_hold_test
    late_n = M["late_n"] + late * gate_t
    decide = ca.logic_and(ca.logic_and(suspecting, 1 - upgrade), ca.logic_or(
        ca.logic_and(s_time >= hold, late_n >= MIN_LATE_SAMPLES),
        s_time >= MAX_HOLD_FACTOR * hold))
    late_mean = suspect_prev * late_sum / ca.fmax(late_n, 1)
    early_mean = suspect_prev * early_sum / ca.fmax(early_n, 1)
    # A step (or a ramped load) holds its level; a transient decays: the second half of the
    # hold must stay beyond the drift and above half the first half.
    # ... by PERSIST_SIGMAS running stds of e_test (a within-stance swell of the moving-load
    # trot, ~35 N for 0.15 s, is not a load).
    # (A fast suspicion that took over a small-step one needs only the lower of the two
    # levels: both tests saw the step; at 5 kg the fast level alone, 35 N, cancelled it.)
    level_s = drift_s + SMALL_PERSIST_SIGMAS * ca.sqrt(var_z_prev)
    level_f = drift + PERSIST_SIGMAS * ca.sqrt(var_z_prev)
    level = ca.if_else(was_small, level_s, ca.if_else(from_small, ca.fmin(level_s, level_f),
                                                      level_f))
    # A small-step suspicion is decided on the mean over its whole hold (a small step is no
    # impact to tell from a decay, and one half of the hold is a single stance, whose own
    # +-10 N wander is a third of a 3 kg step).
    hold_mean = suspect_prev * (late_sum + early_sum) / ca.fmax(late_n + early_n, 1)
    persists = ca.if_else(was_small, hold_mean > level,
                          ca.logic_and(late_mean > level, late_mean > 0.5 * early_mean))
    confirm = ca.logic_and(ca.logic_and(decide, persists), 1 - in_impact)
    dropped_by_impact = ca.logic_and(suspecting, in_impact)
    cancel = ca.logic_or(ca.logic_and(decide, 1 - persists), dropped_by_impact)
    vertical_impact = ca.logic_and(ca.logic_and(ca.logic_and(decide, 1 - persists), 1 - in_impact),
                                   early_mean > VERTICAL_IMPACT_N)
    suspect = ca.if_else(start, ca.if_else(alarm_up, 1, -1),
                         ca.if_else(ca.logic_or(confirm, cancel), 0, suspect_prev))
    onset = ca.if_else(start, ca.if_else(alarm_up, tz_up, tz_dn), M["suspect_onset"])
    keep_suspect = ca.fabs(suspect) > 0.5
    late_sum = ca.if_else(keep_suspect, ca.if_else(start, 0, late_sum), 0)
    late_n = ca.if_else(keep_suspect, ca.if_else(start, 0, late_n), 0)
    early_sum = ca.if_else(keep_suspect, ca.if_else(start, 0, early_sum), 0)
    early_n = ca.if_else(keep_suspect, ca.if_else(start, 0, early_n), 0)
    s_time = ca.if_else(ca.logic_and(keep_suspect, 1 - start), s_time, 0)
    suspect_small = ca.if_else(start, ca.if_else(start_small, 1, ca.if_else(upgrade, 2, 0)),
                               ca.if_else(keep_suspect, M["suspect_small"], 0))
    # A fast alarm that takes over a small-step suspicion is a fast start as without the small
    # test: its own onset and roll-back (the small test's onset is earlier, as its sums leave 0
    # at a lower level: the payload's "before" values were then older, and the mass estimate
    # creeps up through a run; Table 3 realistic and the tune-small 15 kg payloads).
    onset = ca.if_else(start_small, ca.if_else(alarm_up_s, tz_up_s, tz_dn_s), onset)
    # Retries (with the small-step test): a suspicion dropped for not persisting, followed
    # within SMALL_RETRY_S by a new one of the same sign, is the same change seen again; the
    # new one keeps the dropped one's onset (held-out 3-4 kg: the retry's own onset came 1.3-1.6
    # s after the load, outside the 1 s in which an event matches its change).
    drop = ca.logic_and(ca.logic_and(decide, 1 - persists), 1 - in_impact)
    retry_prev = M["retry"]
    retry_valid = ca.fabs(retry_prev[1]) > 0
    retry_same = ca.logic_and(ca.logic_and(start, retry_valid),
                              retry_prev[1] * ca.if_else(alarm_up, 1, -1) > 0)
    onset = ca.if_else(ca.logic_and(retry_same, small_on), ca.fmin(onset, retry_prev[0]), onset)
    retry_left = ca.fmax(ca.fabs(retry_prev[1]) - dt, 0) * ca.sign(retry_prev[1])
    chain = ca.logic_and(retry_valid, retry_prev[1] * suspect_prev > 0)
    retry = ca.if_else(ca.logic_and(drop, small_on),
                       ca.vertcat(ca.if_else(chain, ca.fmin(retry_prev[0], M["suspect_onset"]),
                                             M["suspect_onset"]),
                                  suspect_prev * SMALL_RETRY_S),
                       ca.if_else(ca.logic_or(confirm, start), ca.DM.zeros(2),
                                  ca.vertcat(retry_prev[0], retry_left)))
    reset = ca.logic_or(ca.logic_or(start, confirm), cancel)
    # (A small-step alarm leaves the fast sums as they are: the fast test goes on with them.)
    reset_fast = ca.logic_or(ca.logic_or(start_fast, confirm), cancel)
    s_up = ca.if_else(reset_fast, 0, s_up)
    s_dn = ca.if_else(reset_fast, 0, s_dn)
    cs_up = ca.if_else(reset, 0, cs_up)
    cs_dn = ca.if_else(reset, 0, cs_dn)

    # Roll back to the change's start when the suspicion is raised.
    snap = ca.if_else(start_small, ca.if_else(alarm_up_s, snap_up_s, snap_dn_s),
                      ca.if_else(alarm_up, snap_up, snap_dn))
    m0 = ca.if_else(start, snap[0], m_prev)
    c0 = ca.if_else(start, snap[1:3], c_prev)

    # Kalman filters (random walk + information update), frozen when not learning.
    learn = ca.logic_and(ca.logic_and(gate, 1 - in_impact), 1 - keep_suspect)
    learn = ca.logic_and(learn, 1 - start)
    # The tests' statistics (pattern baselines, innovation variance) learn outside the event
    # guard only: the switch transients stay out of them.
    learn_t = ca.logic_and(learn, 1 - U["event_guard"][0])
    # The small test's slow mass reference: follows m at SMALL_REF_TIME_S while the test is
    # armed and learning, is m itself while it is not (sigma_m above arm_sigma, or after a
    # change until a baseline is learnt again), and holds during a suspicion.
    # (Not ``armed``: a stance switch's guard zeroes the pattern, hence its readiness.)
    base_ready = ca.mmax(M["base_age"]) >= ready_time
    track_slow = ca.logic_and(ca.logic_and(small_on, sigma_ok), base_ready)
    m_slow = ca.if_else(track_slow, m_slow_prev + (learn * dt / SMALL_REF_TIME_S)
                        * (m_prev - m_slow_prev), m_prev)
    # Re-baselining: a cumulative mean while a pattern's baseline is younger than
    # baseline_time (weight dt / age), learnt only once the mass has settled (sigma_m below
    # arm_sigma: not the filter's own convergence after a load); a confirmed load/unload
    # restarts every pattern's age (the per-pair residual changes with the load).
    learn_b = ca.logic_and(learn_t, sigma_ok)
    age_next = M["base_age"] + pattern * learn_b * dt
    w_base = _cumulative_weight(age_next, P["baseline_time"], dt)
    e_base = M["e_base"] + pattern * (learn_b * w_base) * (e_z - M["e_base"])
    base_age = ca.if_else(confirm, ca.DM.zeros(3), age_next)
    # Running variance of e_z about its pattern's (updated) baseline, same samples, clipped like
    # var_e; a cumulative mean over its first VAR_TIME_S (it must be learnt when the test arms:
    # Table 2's noise otherwise gave a false load at the first armed tick).
    ez2 = ca.fmin((e_z - ca.dot(pattern, e_base)) ** 2,
                  VAR_CLIP * ca.fmax(var_z_prev, drift0 ** 2))
    var_z_age = M["var_z_age"] + learn_b * dt
    w_z = _cumulative_weight(var_z_age, VAR_TIME_S, dt)
    var_z = var_z_prev + (learn_b * w_z) * (ez2 - var_z_prev)
    e2 = ca.fmin(0.5 * ca.sumsqr(e_perp), VAR_CLIP * ca.fmax(var_f, var_e_prev))
    # It learns whenever the feet carry the trunk (also during an impact hold-off and the warm-up:
    # a first alarm must not stop it from learning the noise level; the clip bounds a push).
    learn_var = ca.logic_and(ca.logic_and(support, quality > 0), 1 - U["event_guard"][0])
    var_e = var_e_prev + (learn_var * dt / VAR_TIME_S) * (e2 - var_e_prev)
    wgt = learn * quality
    inflate_m = confirm * P["load_sigma_mass"] ** 2
    inflate_c = confirm * P["load_sigma_com"] ** 2
    # [m, k_c, k_v]: random walk on m, constant friction; covariance-form update with the three
    # force components (a zero prior std keeps that friction term at 0).
    pf = M["P_mf"]
    sfc, sfv = P["sigma_friction"][0] ** 2, P["sigma_friction"][1] ** 2
    P3 = ca.vertcat(ca.horzcat(P_m_prev, pf[0], pf[1]), ca.horzcat(pf[0], pf[2], pf[3]),
                    ca.horzcat(pf[1], pf[3], pf[4]))
    P3 = ca.if_else(first, ca.diag(ca.vertcat(P_m_prev, sfc, sfv)), P3)
    # m_base: at the first load/unload the filter keeps a copy of m (state and covariance) as a
    # constant state; later friction information then corrects it through the correlations
    # (the payload is m - m_base: both share the friction estimate's error).
    pb = M["P_b"]
    # Payload reference (REF_STAGES): the newest stage sampled REF_MARGIN_S before the onset
    # (the filter's values at the onset if none is).
    m_ref, c_ref = m0, c0
    thr = M["suspect_onset"] - REF_MARGIN_S
    for i in reversed(range(REF_STAGES)):
        ok_i = M["ref_t"][i] <= thr
        m_ref = ca.if_else(ok_i, M["ref_m"][i], m_ref)
        c_ref = ca.if_else(ok_i, M["ref_c"][2 * i:2 * i + 2], c_ref)
    first_change = ca.logic_and(confirm, 1 - had_change)
    col_b = ca.if_else(first_change, P3[:, 0], pb[0:3])
    var_b = ca.if_else(first_change, P3[0, 0], pb[3])
    b0 = ca.if_else(first_change, m_ref, M["m_base"])
    P4 = ca.vertcat(ca.horzcat(P3, col_b), ca.horzcat(col_b.T, var_b))
    P4 = P4 + ca.diag(ca.vertcat(P["q_mass"] ** 2 * dt + inflate_m, 0, 0, 0))
    R_m = P["sigma_force"] ** 2
    Hm4 = ca.horzcat(Hm, ca.SX.zeros(3, 1))
    S3 = wgt * (Hm4 @ P4 @ Hm4.T) + R_m * ca.SX.eye(3)
    K4 = wgt * (P4 @ Hm4.T @ _inv3_sym(S3))
    th0 = ca.vertcat(m0, k_f, b0)
    th = th0 + K4 @ (y_f - Hm4 @ th0)
    P4 = (ca.SX.eye(4) - K4 @ Hm4) @ P4
    P4 = 0.5 * (P4 + P4.T)
    Pm = P4[0, 0]
    m_new = ca.fmax(th[0], MIN_MASS)
    k_f_new = th[1:3]
    P_mf = ca.vertcat(P4[0, 1], P4[0, 2], P4[1, 1], P4[1, 2], P4[2, 2])
    changed = ca.logic_or(had_change, first_change)
    m_base = ca.if_else(changed, th[3], m_new)
    P_b = ca.if_else(changed, ca.vertcat(P4[0:3, 3], P4[3, 3]), ca.SX.zeros(4))

    pc = M["P_c"]
    qc = P["q_com"] ** 2 * dt + inflate_c
    a, b, d = pc[0] + qc, pc[1], pc[2] + qc
    det = a * d - b * b
    # Corrected forces F - k_c phi_c - k_v phi_v in the moment regression (current friction).
    fr_c, fr_v = k_f[0], k_f[1]
    Hc = ca.reshape(Hc_prev, 3, 2) - fr_c * ca.horzcat(_cross(ex, phc_prev), _cross(ey, phc_prev)) \
        - fr_v * ca.horzcat(_cross(ex, phv_prev), _cross(ey, phv_prev)) \
        - ca.horzcat(_cross(ex, f_leg), _cross(ey, f_leg))
    y = (yc_prev - fr_c * (mpc_prev - P["c_z"] * _cross(ez, phc_prev))
         - fr_v * (mpv_prev - P["c_z"] * _cross(ez, phv_prev)) - inertia * dw)
    # Heavy legs: (c + dc) x (F - f_leg) = sum r x F - I dw - w x I w - dk/dt - w x k; the
    # legs' shift dc x f_leg with this tick's dc (a product of two small terms).
    y = (y - dk - wk_prev - dcF_prev + P["c_z"] * _cross(ez, f_leg) + _cross(dc, f_leg))
    R_c = P["sigma_moment"] ** 2
    HtH = Hc.T @ Hc * (wgt / R_c)
    J = ca.vertcat(ca.horzcat(d / det, -b / det), ca.horzcat(-b / det, a / det)) + HtH
    detJ = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    Pc = ca.vertcat(ca.horzcat(J[1, 1], -J[0, 1]), ca.horzcat(-J[1, 0], J[0, 0])) / detJ
    innov_c = y - Hc @ c0
    c_new = c0 + wgt * (Pc @ (Hc.T @ innov_c)) / R_c
    c_new = ca.fmin(ca.fmax(c_new, -P["com_limit"]), P["com_limit"])
    Pc_vec = ca.vertcat(Pc[0, 0], 0.5 * (Pc[0, 1] + Pc[1, 0]), Pc[1, 1])

    # Payload reference chain: a sample every REF_PERIOD_S, held while a load/unload is
    # suspected (the estimates are frozen then, and the chain keeps the time before the onset).
    hold_ref = ca.logic_or(keep_suspect, suspecting)
    due = ca.logic_and(M["ref_left"] <= 0, 1 - hold_ref)
    ref_left = ca.if_else(due, REF_PERIOD_S - dt, ca.if_else(hold_ref, M["ref_left"],
                                                             M["ref_left"] - dt))
    ref_m = ca.if_else(due, ca.vertcat(m_new, M["ref_m"][0:REF_STAGES - 1]), M["ref_m"])
    ref_c = ca.if_else(due, ca.vertcat(c_new, M["ref_c"][0:2 * REF_STAGES - 2]), M["ref_c"])
    ref_t = ca.if_else(due, ca.vertcat(t, M["ref_t"][0:REF_STAGES - 1]), M["ref_t"])

    # Events and the payload.
    is_load = ca.logic_and(confirm, suspect_prev > 0)
    is_unload = ca.logic_and(confirm, suspect_prev < 0)
    imp_event = ca.logic_or(new_impact, vertical_impact)
    event = ca.if_else(is_load, EVENT_LOAD, ca.if_else(is_unload, EVENT_UNLOAD,
                                                       ca.if_else(imp_event, EVENT_IMPACT,
                                                                  EVENT_NONE)))
    event_time = ca.if_else(confirm, M["suspect_onset"],
                            ca.if_else(new_impact, t, ca.if_else(vertical_impact,
                                                                 M["suspect_onset"], -1)))
    n_events = M["n_events"] + ca.vertcat(is_load, is_unload, imp_event)
    t_events = ca.vertcat(ca.if_else(is_load, event_time, M["t_events"][0]),
                          ca.if_else(is_unload, event_time, M["t_events"][1]),
                          ca.if_else(imp_event, event_time, M["t_events"][2]))
    m_old = ca.if_else(confirm, m_ref, M["m_old"])
    c_old = ca.if_else(confirm, c_ref, M["c_old"])
    any_change = (n_events[0] + n_events[1]) > 0
    m_pyl = ca.if_else(any_change, m_new - m_old, 0)
    big = ca.fabs(m_pyl) >= MIN_PAYLOAD
    p_pyl = ca.if_else(big, (m_new * c_new - m_old * c_old) / ca.if_else(big, m_pyl, 1), 0)

    state = ca.if_else(1 - gate, 3, ca.if_else(in_impact, 2, ca.if_else(keep_suspect, 1, 0)))
    mem_next = WRENCH_MEMORY.pack_sx(dict(
        age=M["age"] + dt, m=m_new, P_m=Pm, c=c_new, P_c=Pc_vec, y_m=y_m, h_m=h_m, y_c=y_c, H_c=H_c,
        w_f=w_f, cusum=ca.vertcat(s_up, s_dn), snap=ca.vertcat(snap_up, snap_dn),
        t_zero=ca.vertcat(tz_up, tz_dn), suspect=suspect, suspect_time=s_time,
        suspect_onset=onset, early_sum=early_sum, early_n=early_n, late_sum=late_sum,
        late_n=late_n, e_base=e_base, impact_left=impact_left,
        m_old=m_old, c_old=c_old, n_events=n_events, t_events=t_events, k_f=k_f_new,
        P_mf=P_mf, phi_c=phi_c, phi_v=phi_v, mphi_c=mphi_c, mphi_v=mphi_v, m_base=m_base,
        P_b=P_b, base_age=base_age, var_e=var_e, var_z=var_z,
        var_z_age=var_z_age, ref_m=ref_m, ref_c=ref_c, ref_t=ref_t, ref_left=ref_left,
        e_hold=e_hold, leg_l_f=leg_l_f, leg_k_f=leg_k_f, leg_wl_f=leg_wl_f, leg_wk_f=leg_wk_f,
        leg_dcF_f=leg_dcF_f, m_slow=m_slow, cusum_small=ca.vertcat(cs_up, cs_dn),
        snap_small=ca.vertcat(snap_up_s, snap_dn_s), t_zero_small=ca.vertcat(tz_up_s, tz_dn_s),
        suspect_small=suspect_small, retry=retry))
    # The payload m - m_base: m_base is a copy of m taken at the first load/unload, so its
    # error is frozen there (the mass still settling after power-on: the torque-offset
    # calibration, the friction) and is part of every later payload; its variance is the
    # filter's var(m) + var(m_base) - 2 cov(m, m_base) (P_b = [cov(m, m_base), cov(k_c,
    # m_base), cov(k_v, m_base), var(m_base)]; zeros before the first change: the mass's own).
    var_pyl = ca.fmax(Pm + P_b[3] - 2 * P_b[0], 0)
    out = WRENCH_OUTPUT.pack_sx(dict(
        # Reported sigmas only: the filters' (scaled to the errors' std) and the floor.
        m=m_new, sigma_m=ca.sqrt(P["sigma_scale"][0] ** 2 * Pm + P["sigma_floor"][0] ** 2),
        sigma_pyl=ca.sqrt(P["sigma_scale"][0] ** 2 * var_pyl + P["sigma_floor"][0] ** 2),
        # The whole robot's CoM now: the estimate (home stance) plus the legs' known shift.
        c=c_new + dc[0:2],
        sigma_c=ca.sqrt(P["sigma_scale"][1] ** 2 * ca.vertcat(Pc_vec[0], Pc_vec[2])
                                 + P["sigma_floor"][1] ** 2),
        m_pyl=m_pyl, p_pyl=p_pyl, event=event, event_time=event_time, state=state,
        innov_z=e_z, chi2=chi2, innov_c=innov_c, k_f=k_f_new, m_base=m_base))
    return ca.Function("wrench_estimator", [mem, inp, par], [mem_next, out],
                       ["mem", "inputs", "params"], ["mem_next", "out"])


# --- The estimator as a stage of controller_sense -------------------------------------------

WRENCH_SHARED = {"dt": "dt", "m_nominal": "trunk_mass"}
"""Estimator parameters that are controller parameters already (name -> controller parameter)."""
WRENCH_LATE = ("sigma_friction", "friction_velocity", "leg_balance", "leg_s_home",
               "small_mass", "small_threshold", "small_hold")
"""Estimator parameters added later: their block is at the end of the controller parameters."""

WRENCH_CTRL_PARAMS = Layout("wrench_ctrl_params", [
    *[Field("wrench_" + f.name, f.size, f.unit, "wrench estimator: " + f.doc)
      for f in WRENCH_PARAMS.fields if f.name not in WRENCH_SHARED],
    Field("switch_guard", 1, "s", "wrench estimator: no learning nor event test this long after "
          "each stance switch"),
    Field("learn_guard", 1, "s", "wrench estimator: no learning this long after each stance "
          "switch (switch_guard for light legs, 0 for heavy legs with their dynamics removed; "
          "the event tests keep switch_guard)"),
    Field("wrench_payload_height", 1, "m", "wrench estimator: assumed CoM height of an "
          "identified payload above the trunk centre, B (c_z = (m_r c_z + m_pyl h) / m)"),
])
"""The estimator's parameters as controller parameters (``wrench_<name>`` for
:data:`WRENCH_PARAMS`, and the stage's own)."""

WRENCH_STAGE_MEMORY = Layout("wrench_stage_memory", [
    Field("wrench", WRENCH_MEMORY.size, "", "wrench estimator memory (layout WRENCH_MEMORY)"),
    Field("wrench_m_r", 1, "kg", "wrench mass estimate before the first load/unload"),
])
"""The estimator's memory as controller memory fields."""

WRENCH_STAGE_INPUTS = Layout("wrench_stage_inputs", [
    Field("inputs.sensors", SENSORS.size, "", "the sensor frame (acc: IMU specific force, B)"),
    Field("gait.t", 1, "s", "controller time"),
    Field("gait.trotting", 1, "1", "1 while trotting"),
    Field("gait.t_switch", 1, "s", "time until the standing pair lifts off"),
    Field("contact.contact", N_LEGS, "1", "scheduled stance legs in contact"),
    Field("trunk.R_WB", 9, "1", "trunk attitude R_WB (column-major)"),
    Field("trunk.w_B", 3, "rad/s", "angular velocity, B"),
    Field("trunk.p_BF", 3 * N_LEGS, "m", "foot-centre positions relative to the trunk centre, "
          "stacked by leg, B"),
    Field("terrain.n", 3, "1", "estimated unit normal of the ground, W"),
    Field("legs.F_corr", 3 * N_LEGS, "N", "ground force on each foot from eq. 20 of the "
          "offset-corrected torques, B"),
    Field("legs.F_coulomb", 3 * N_LEGS, "N / (N m)", "eq. 20 of tanh(dq / friction_velocity), B"),
    Field("legs.F_viscous", 3 * N_LEGS, "N / (N m s/rad)", "eq. 20 of dq, B"),
    Field("legs.s_B", 3, "kg m", "the legs' mass moment about the trunk centre, B"),
    Field("legs.l_B", 3, "kg m/s", "the legs' linear momentum relative to the trunk, B"),
    Field("legs.k_B", 3, "kg m^2/s", "the legs' angular momentum relative to the trunk, B"),
])
"""What the estimator's stage reads from the earlier stages of the tick."""


def _wrench_body(M, s, P):
    """The estimator's tick inside ``controller_sense`` (docs/theory.md recipe): its inputs from
    the stage's, the payload-aware c_z, and (m_r, m_pyl) for :data:`MASS_COM`."""
    S = SENSORS.unpack(s["inputs.sensors"])
    R_WB = ca.reshape(s["trunk.R_WB"], 3, 3)
    contact, normal_W, t = s["contact.contact"], s["terrain.n"], s["gait.t"]
    F_B = s["legs.F_corr"]                                                   # eq. 20
    p_BF = s["trunk.p_BF"]
    # Ground forces of the stance feet in contact (a swing leg's, or a late stance leg's, J^-T tau
    # is its swing force, control/contact.py) and
    # the contact points (foot centre minus the foot radius along the ground normal), W axes.
    f_W = ca.vertcat(*[contact[i] * (R_WB @ F_B[3 * i:3 * i + 3]) for i in range(N_LEGS)])
    # Switch guard: with an actuator lag the old pair unloads ~10-15 ms after the scheduled
    # switch, so for a moment the scheduled forces miss (or, with a force-based contact test,
    # double count) ~700 N; measured on trot-in-place (realistic plant) as a chi-square of
    # 260-680 at every switch (impact alarms). For switch_guard after a switch the estimator
    # gets zero stance weights: no update, no event test (its low-passes keep running).
    since = P["period"] / 2 - s["gait.t_switch"]
    guard = ca.logic_and(s["gait.trotting"], since < P["switch_guard"])
    # Split guard: the event tests keep switch_guard, the learning its own (learn_guard).
    learn_off = ca.logic_and(s["gait.trotting"], since < P["learn_guard"])
    stance_w = contact * (1 - learn_off)
    # contact points along the estimated ground normal ``normal_W`` (3,) W
    r_W = ca.vertcat(*[R_WB @ p_BF[3 * i:3 * i + 3] - P["foot_radius"] * normal_W
                       for i in range(N_LEGS)])
    # Friction patterns (the friction-aware balance): eq. 20 of tanh(dq / v) and of dq (dq: the
    # selected joint velocities), for the feet in contact, W axes.
    P_c, P_v = s["legs.F_coulomb"], s["legs.F_viscous"]
    phi_c_W = ca.vertcat(*[contact[i] * (R_WB @ P_c[3 * i:3 * i + 3]) for i in range(N_LEGS)])
    phi_v_W = ca.vertcat(*[contact[i] * (R_WB @ P_v[3 * i:3 * i + 3]) for i in range(N_LEGS)])
    inputs = WRENCH_INPUT.pack_sx(dict(t=t, stance=stance_w, f_W=f_W, r_W=r_W, acc=S["acc"],
                                       gyro=s["trunk.w_B"], R_WB=ca.reshape(R_WB.T, 9, 1),
                                       phi_c_W=phi_c_W, phi_v_W=phi_v_W,
                                       event_guard=guard, leg_s=s["legs.s_B"],
                                       leg_l=s["legs.l_B"], leg_k=s["legs.k_B"]))
    # Slopes: c_z of trunk + identified payload, the payload at payload_height (last tick's
    # masses). On inclined ground c_z x F is not ~0 and c_z unobservable (one gravity
    # direction): a c_z error dz biases c_x by dz tan(slope) (0.56 cm for V-E's 60 kg, 0.125 m
    # high, on 15 deg); on flat ground nothing changes.
    W0 = WRENCH_MEMORY.unpack(M["wrench"])
    _, m_pyl_prev = robot_and_payload(W0["m"], W0["m_base"], W0["n_events"])
    m_prev = ca.fmax(W0["m"], 1.0)
    c_z = ((m_prev - m_pyl_prev) * P["wrench_c_z"] + m_pyl_prev * P["wrench_payload_height"]) \
        / m_prev
    values = {f.name: P[WRENCH_SHARED.get(f.name, "wrench_" + f.name)]
              for f in WRENCH_PARAMS.fields}
    values["c_z"] = c_z
    params = WRENCH_PARAMS.pack_sx(values)
    mem_next, out = build_wrench_function()(M["wrench"], inputs, params)
    o = WRENCH_OUTPUT.unpack(out)
    W = WRENCH_MEMORY.unpack(mem_next)
    m_r, m_pyl = robot_and_payload(o["m"], o["m_base"], W["n_events"])
    return (dict(wrench=mem_next, wrench_m_r=m_r),
            dict(r_com=ca.vertcat(o["c"], c_z), m_pyl=m_pyl, m_r=m_r, output=out))


def robot_and_payload(m, m_base, n_events):
    """(m_r, m_pyl) of the wrench estimator's total mass ``m`` (kg): m_r is the mass before the
    first load/unload, refined by the filter since (``m_base``; ``m`` itself before any change,
    counted in ``n_events`` [load, unload, impact]), and m_pyl = m - m_r."""
    m_r = ca.if_else((n_events[0] + n_events[1]) < 0.5, m, m_base)
    return m_r, m - m_r


WRENCH_STAGE = Stage(
    "wrench", "the wrench estimator: mass and CoM from the trunk's Newton-Euler balance, with "
    "load / unload / impact events (beyond the paper; in place of eq. 17-24)", "",
    _wrench_body,
    outputs=Layout("wrench_stage_output", [
        *MASS_COM.fields,
        Field("output", WRENCH_OUTPUT.size, "", "the estimator's outputs (layout "
              "WRENCH_OUTPUT)")]),
    inputs=WRENCH_STAGE_INPUTS, reads=pick(WRENCH_STAGE_MEMORY, "wrench_reads", ["wrench"]),
    memory=WRENCH_STAGE_MEMORY,
    params=Layout("wrench_stage_params", [
        *pick(TICK_PARAMS, "tick", ("dt", "period", "trunk_mass", "foot_radius")).fields,
        *WRENCH_CTRL_PARAMS.fields]))
"""The wrench estimator as a stage of ``controller_sense`` (runs every tick, whatever
``controller.com.method``: logs and the estimate's ``wrench_*`` fields)."""
