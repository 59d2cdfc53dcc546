"""Drag-scale estimator: split the axial force residual between thrust and drag (Chapter 8).

The thesis's thrust-mass estimator (Eq. 4.1-4.12) credits thrust with everything the
accelerometer sees that its drag and back-pressure models do not explain. A drag model
wrong by a factor (fsw.ca_scale, or the CA fit off its reference trajectory) is then read as
thrust, and through Eq. 4.9 as mass flow: the mass estimate drifts by the integral of the drag
error, the predicted burnout comes early or late, and Q at burnout misses (Table 7-13).

One accelerometer cannot tell thrust from drag at one instant, but the two have different time
shapes. In terms of the estimated mass M (the stored profiles are functions of mass burned,
Appendix A) the measured net axial force is modelled as

    z_k = M_{k-1} (dVx/Ts + A_atmo + A_cent)
        = KB F_nom(M) + KG F_nom(M) x(M) - KD D_fsw + v_k                  (cf. Eq. 4.1-4.6)

    x(M)  = (M0 - M) / (M0 - Mf)       fraction burned: a thrust gradient (Eq. A.8)
    D_fsw = S q_est CA_est(V)          the stored drag model, the force of Eq. 4.3

KB (level, Eq. 3.17, A.6) and KG (gradient, Eq. A.8) are nuisance parameters: without them a
thrust dispersion would be read as drag. KD, the factor on the stored drag, is what the flight
software uses. The three are constants, estimated by a Kalman filter without process noise
(sequential weighted least squares) from a prior whose standard deviations are the design
dispersions (motor tolerance, CA uncertainty). v_k is the part of z no model explains (fit
errors of CA vs velocity, nozzle deflection, wind-estimate errors); sigma_z is its size.

Observability is limited and the filter says so: while q rises, drag looks much like a thrust
ramp, so KD moves off its prior mostly once q has peaked and falls. That is why the mass is
re-evaluated with the newest KD over the whole flight (thrust_mass.py), not only from now on.

The model must also fit the flight, and the filter checks that it does. Its innovation
nu = z - h' theta has variance s = h' P h + R when it does, so the normalized innovation
nu^2 / s is about 1 (and well below it here: sigma_z is generous). A thrust history of another
shape than level + gradient (the sawtooth of Fig. 2-5) gives nu^2 / s of 10-200 for seconds
on end, and a filter that took those measurements put the whole misfit into KD (sawtooth:
KD 0.41, thrust estimate -8.6 %, Q at burnout +318 psf). So:

* a measurement with nu^2 / s > GATE_NIS (5 sigma) is a misfit (counted in ``n_misfits``);
* more than MAX_MISFITS misfits in the last GATE_WINDOW measurements mean the model does not
  fit this flight: the filter stops for good, and KD falls back to 1, the stored drag (the
  thesis's estimator, fsw.drag_model = "fixed"; the mass is re-evaluated with it over the
  whole flight); ``fallback_t_s`` says when.

A thrust shape too slow for the gate is read as a drag factor instead. Until issue 31 a KD
beyond 9 % (3 sigma of a 3 % prior) made the filter fall back to the stored drag at once: a
cliff, which took truth CA x1.1 (inside the design dispersions, with the stored CA's own 5 %
error on top: 11.2 % at 3 sigma) to +34.7 psf. Now the prior is that root sum of squares
(SIGMA_KD, 3.73 %), there is no fallback on the factor, and the factor flown leans back
continuously instead (``drag_trust``): as estimated out to KD_PLAUSIBLE (4.5 sigma, the
dispersions' corners: truth x1.1 with the stored CA x0.95 is 15.8 %), then falling linearly
to the stored drag at KD_IMPLAUSIBLE (8 sigma), where a factor is more likely a thrust trace
of another shape than drag; the gradient flown and the forecast's thrust ratio lean with it.

What a shape looks like to the filter depends on what it is told. The mission data load may
state the motor's reproducibility (flight_sw/mission.py: a mid-web hump and a Gauss-Markov
residual, 1 sigma each); the filter then carries both as states (KH, E) and does not read
their stretches as drag. Without a load their priors are 0 and the filter is level + gradient
+ drag, as before.

A motor the load does not describe (fsw.residual_hypothesis, the default: docs/gnc.md).
Without a residual stated, a second filter runs beside the first on the same measurements,
modelling a residual of ALT_SIGMA_SHAPE over ALT_TAU_SHAPE_S (the "few percent" of a motor
not characterised); the log likelihood ratio of the two is summed, and the second is flown
(``flown_value``, faded in over SWITCH_FADE_S) once it passes LLR_SWITCH, from
T_SWITCH_MIN_S on. The first filter keeps running and its model check stays the gate. On a
motor the first model fits the ratio only falls, and nothing changes.

A lone misfit is used as any measurement (the first cycle of tailoff gives one, nu^2 / s 80-
280, in flights the model fits). 5 sigma, not 3: the first measurement of a 10 % hot motor
(3 sigma of the prior) has nu^2 / s = 9. In the flights the model fits (nominal, thrust level
+-10 %, gradients, winds, launch angles, CA off by +-10 %) no window ever holds more than one
misfit, so they fly as before; the sawtooth falls back at 13.6 s.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from flight_sw import state as S
from flight_sw import vehicle_model as vm
from flight_sw.launch import T_KICK_S
from links.jit import KERNEL
from links.messages import STEER_PERIOD_S     # one measurement a steering cycle

# Back-pressure for the drag estimator's force balance: P0 exp(-h / h's(h)), h's functionalized
# vs altitude and exact (US 1976) at each breakpoint, as Eq. 4.4 does for density. The single
# h's of Eq. 4.5 (exact at 30 kft) is off by up to ~40 psf at 15 and 50 kft, i.e. ~200 lbf of
# p A: the same size as a 5 % drag error, and with a shape that mimics one.
PRESS_SCALE_HEIGHT_VS_ALT = np.array([
    [0.0, 27680.0], [5000.0, 27200.3], [10000.0, 26722.8], [15000.0, 26239.3],
    [20000.0, 25749.3], [25000.0, 25252.5], [30000.0, 24748.5], [35000.0, 24236.8],
    [36089.0, 24124.3], [40000.0, 23763.5], [45000.0, 23405.9], [50000.0, 23128.7],
    [55000.0, 22907.8], [60000.0, 22727.9], [65000.0, 22578.8], [70000.0, 22457.5],
    [75000.0, 22365.0], [80000.0, 22295.5], [85000.0, 22244.5], [90000.0, 22208.7],
    [95000.0, 22185.3], [100000.0, 22172.3], [120000.0, 22240.8]])


@njit(**KERNEL)
def pressure_fine(alt_ft, scale):
    h = max(alt_ft, 0.0)
    return scale * vm.P0_PSF * math.exp(-h / vm.interp(PRESS_SCALE_HEIGHT_VS_ALT, h))


# prior 1-sigma of the parameters: the Monte Carlo's design dispersions (3 sigma: 10 % thrust
# level, 10 % gradient, a 1 % mid-web hump) and the drag factor's: the root sum of squares of
# the truth's CA uncertainty (10 % at 3 sigma) and the stored CA's own error (5 %), 11.2 %
SIGMA_KB = 0.0333
SIGMA_KG = 0.0333
SIGMA_KD = 0.0373
# A motor's hump (sin(pi x), KH) and the residual no mode explains (E: first-order Gauss-
# Markov in time) are modelled only when the mission data load states their spread (its
# motor.hump_sigma_pct, motor.residual_sigma_pct and motor.residual_tau_s: the motor's
# reproducibility, flight_sw/mission.py); without one, the filter is level + gradient + drag
# (their priors 0: the two states stay at 0 and take no part)
TAU_SHAPE_S = 4.0
SIGMA_Z_LBF = 300.0          # unexplained axial force per steering cycle (1 sigma)
T_START_S = 2.0              # after the thrust rise (0-1 s) and the first second of flight
GATE_NIS = 25.0              # a normalized innovation beyond 5 sigma is a misfit
KD_PLAUSIBLE = 4.5 * SIGMA_KD   # flown as estimated out to 4.5 sigma (16.8 %: the corners)
KD_IMPLAUSIBLE = 8.0 * SIGMA_KD  # ... and leaned back to the stored drag by 8 sigma (30 %)
GATE_WINDOW = S.DE_WINDOW    # steering cycles (2 s; 20, the state's ring) ...
MAX_MISFITS = 5              # ... with more misfits than this: the model does not fit
# The second hypothesis, without a residual stated: a trace that departs from its predicted
# shape by the "few percent" of a motor not characterised (1 %, 1 sigma, over 10 s); flown
# once the measurements make it LLR_SWITCH likelier (e^4.6: 100 to 1), and not before
# T_SWITCH_MIN_S: the kick's end and one whole window of the model check after it. A switch
# during the kick re-targets it (stress run 139 lost control after one at 11.7 s, docs/
# gnc.md), and a thrust of neither shape must meet the check first: the sawtooth makes the
# second hypothesis 100 times likelier at 3.5 s, 10^11 times by 7 s, and is found by the
# check at 13.3-13.4 s, when its thrust turns
ALT_SIGMA_SHAPE = 0.01
ALT_TAU_SHAPE_S = 10.0
LLR_SWITCH = 4.6
T_SWITCH_MIN_S = T_KICK_S + GATE_WINDOW * STEER_PERIOD_S       # 14 s
SWITCH_FADE_S = 0.5


def init_drag_state(fs: np.ndarray, sigma_kb: float = SIGMA_KB, sigma_kg: float = SIGMA_KG,
                    sigma_kd: float = SIGMA_KD, sigma_z_lbf: float = SIGMA_Z_LBF,
                    sigma_kh: float = 0.0, sigma_shape: float = 0.0,
                    tau_shape_s: float = TAU_SHAPE_S, residual_hypothesis: bool = False) -> None:
    """The prior into the filter's slots of ``fs`` (state.DE_*): theta = (1, 0, 1, 0, 0), P
    diagonal; the shape residual's correlation over a steering cycle and its process noise.
    Without a residual stated (``sigma_shape`` 0) and with ``residual_hypothesis``, the second
    filter (ALT_SIGMA_SHAPE over ALT_TAU_SHAPE_S) starts beside it (DE_ALT_*)."""
    vm.ensure_motor(fs)                         # the filter's F_nom(M): the motor flown
    _init_filter(fs, S.DE_THETA, S.DE_P, S.DE_PHI, S.DE_Q,
                 (sigma_kb, sigma_kg, sigma_kd, sigma_kh, sigma_shape), tau_shape_s)
    fs[S.DE_R] = sigma_z_lbf ** 2
    fs[S.DE_N_UPDATES] = fs[S.DE_N_MISFITS] = fs[S.DE_FELL_BACK] = fs[S.DE_N_RECENT] = 0.0
    fs[S.DE_FALLBACK_T] = math.nan
    fs[S.DE_RECENT:S.DE_RECENT + GATE_WINDOW] = 0.0
    alt = residual_hypothesis and sigma_shape == 0.0
    fs[S.DE_ALT_ON] = 1.0 if alt else 0.0
    _init_filter(fs, S.DE_ALT_THETA, S.DE_ALT_P, S.DE_ALT_PHI, S.DE_ALT_Q,
                 (sigma_kb, sigma_kg, sigma_kd, sigma_kh, ALT_SIGMA_SHAPE if alt else 0.0),
                 ALT_TAU_SHAPE_S)
    fs[S.DE_LLR] = 0.0
    fs[S.DE_SWITCH_T] = math.nan
    fs[S.DE_ALT_W] = 0.0


def _init_filter(fs, theta, p, phi_slot, q_slot, sigmas, tau_shape_s) -> None:
    n = S.DE_N
    fs[theta:theta + n] = (1.0, 0.0, 1.0, 0.0, 0.0)
    fs[p:p + n * n] = 0.0
    for i, sig in enumerate(sigmas):
        fs[p + i * n + i] = sig ** 2
    phi = math.exp(-STEER_PERIOD_S / tau_shape_s)
    fs[phi_slot], fs[q_slot] = phi, sigmas[-1] ** 2 * (1.0 - phi * phi)


@njit(**KERNEL)
def drag_kd(fs):
    """The drag factor flown: KD within KD_PLAUSIBLE of 1, leaning back linearly to 1 (the
    stored drag) by KD_IMPLAUSIBLE (``drag_trust``); 1 once the model check found a misfit."""
    if fs[S.DE_FELL_BACK] != 0.0:
        return 1.0
    kd = flown_value(fs, 2)
    d = abs(kd - 1.0)
    if d <= KD_PLAUSIBLE:
        return kd
    if d >= KD_IMPLAUSIBLE:
        return 1.0
    lean = KD_PLAUSIBLE * (KD_IMPLAUSIBLE - d) / (KD_IMPLAUSIBLE - KD_PLAUSIBLE)
    return 1.0 + lean if kd > 1.0 else 1.0 - lean


@njit(**KERNEL)
def drag_kg(fs):
    """The thrust gradient (Eq. A.8) of the level + gradient model; 0 once the model was found
    not to fit, or before the first measurement."""
    if fs[S.DE_FELL_BACK] != 0.0 or fs[S.DE_N_UPDATES] == 0.0:
        return 0.0
    return flown_value(fs, 1) * drag_trust(fs)



@njit(**KERNEL)
def drag_trust(fs):
    """How far the level + gradient + drag model is believed, 0 to 1: 1 while the drag factor
    is within KD_PLAUSIBLE of 1, falling linearly to 0 at KD_IMPLAUSIBLE (a factor that far
    out is more likely a thrust trace of another shape than drag: the flown KD, KG and the
    forecast's thrust ratio lean back to the stored drag, no gradient and the burn's mean
    ratio in step, without a jump); 0 once the model check found a misfit."""
    if fs[S.DE_FELL_BACK] != 0.0:
        return 0.0
    d = abs(flown_value(fs, 2) - 1.0)
    return min(1.0, max(0.0, (KD_IMPLAUSIBLE - d) / (KD_IMPLAUSIBLE - KD_PLAUSIBLE)))


@njit(**KERNEL)
def drag_update(fs, z_lbf, mass_slug, drag_lbf, t_s):
    """One measurement (one steering cycle at ``t_s``) into the filter's slots; returns the
    new KD."""
    if fs[S.DE_FELL_BACK] != 0.0:
        return drag_kd(fs)
    motor = vm.motor_table(fs)
    f_nom = vm.thrust_at_mass(motor, fs[S.MOTOR_ISP], mass_slug)
    burned = vm.fraction_burned_on(motor, mass_slug)
    n = S.DE_N
    # z = F_nom (KB + KG x + KH sin(pi x) + E) - KD D_fsw
    h = np.empty(n)
    h[0], h[1], h[2] = f_nom, f_nom * burned, -drag_lbf
    h[3], h[4] = f_nom * math.sin(math.pi * min(max(burned, 0.0), 1.0)), f_nom
    _predict(fs, S.DE_THETA, S.DE_P, fs[S.DE_PHI], fs[S.DE_Q])
    innov, s, ph = _innovation(fs, S.DE_THETA, S.DE_P, h, z_lbf)
    if fs[S.DE_ALT_ON] != 0.0:
        # the second hypothesis on the same measurement: flown once the evidence is in
        _predict(fs, S.DE_ALT_THETA, S.DE_ALT_P, fs[S.DE_ALT_PHI], fs[S.DE_ALT_Q])
        innov2, s2, ph2 = _innovation(fs, S.DE_ALT_THETA, S.DE_ALT_P, h, z_lbf)
        _correct(fs, S.DE_ALT_THETA, S.DE_ALT_P, ph2, s2, innov2)
        if math.isnan(fs[S.DE_SWITCH_T]):
            fs[S.DE_LLR] += _log_likelihood(innov2, s2) - _log_likelihood(innov, s)
            if fs[S.DE_LLR] > LLR_SWITCH and t_s >= T_SWITCH_MIN_S:
                fs[S.DE_SWITCH_T] = t_s
        else:
            fs[S.DE_ALT_W] = min(1.0, (t_s - fs[S.DE_SWITCH_T]) / SWITCH_FADE_S)
    # the model check stays the first filter's: a thrust of another shape than level +
    # gradient (the sawtooth) falls back to the stored drag whichever filter is flown
    if _gate(fs, innov, s, t_s):
        return drag_kd(fs)
    _correct(fs, S.DE_THETA, S.DE_P, ph, s, innov)
    fs[S.DE_N_UPDATES] += 1.0
    return drag_kd(fs)


@njit(**KERNEL)
def flown_value(fs, i):
    """Parameter ``i`` of the estimate flown: the first filter's, fading over SWITCH_FADE_S to
    the second's once that is taken (no step in the alpha command; a step inside the kick
    stepped its target, and stress run 139 lost control after one at 11.7 s. After the kick a
    longer fade costs loads: docs/gnc.md)."""
    a = fs[S.DE_THETA + i]
    w = fs[S.DE_ALT_W]
    if w == 0.0:
        return a
    return a + w * (fs[S.DE_ALT_THETA + i] - a)


@njit(**KERNEL)
def _predict(fs, T, P, phi, q):
    """The shape residual E (the last state) decays toward 0 and takes its process noise."""
    n = S.DE_N
    e = n - 1
    fs[T + e] *= phi
    for i in range(n):
        if i != e:
            fs[P + i * n + e] *= phi
            fs[P + e * n + i] *= phi
    fs[P + e * n + e] = phi * phi * fs[P + e * n + e] + q


@njit(**KERNEL)
def _innovation(fs, T, P, h, z_lbf):
    """(innovation, its variance h' P h + R, P h) of one filter's slots."""
    n = S.DE_N
    ph = np.zeros(n)                                                       # P h
    for i in range(n):
        for j in range(n):
            ph[i] += fs[P + i * n + j] * h[j]
    s = fs[S.DE_R]                                                         # h' P h + R
    pred = 0.0
    for i in range(n):
        s += h[i] * ph[i]
        pred += h[i] * fs[T + i]
    return z_lbf - pred, s, ph


@njit(**KERNEL)
def _correct(fs, T, P, ph, s, innov):
    n = S.DE_N
    for i in range(n):                                                     # theta += K innov
        fs[T + i] += ph[i] / s * innov
    for i in range(n):                                                     # P -= K h' P
        for j in range(n):
            fs[P + i * n + j] -= ph[i] * ph[j] / s


@njit(**KERNEL)
def _log_likelihood(innov, s):
    """ln of the innovation's Gaussian density, a normalized innovation counted to GATE_NIS at
    most (a lone misfit, the first cycle of tailoff, is not evidence for either model)."""
    return -0.5 * (math.log(s) + min(innov * innov / s, GATE_NIS))


@njit(**KERNEL)
def _gate(fs, innov, s, t_s):
    """The model check on one innovation: counts a misfit, and falls back (True) once the
    window holds more than MAX_MISFITS of them."""
    misfit = innov * innov > GATE_NIS * s
    if misfit:
        fs[S.DE_N_MISFITS] += 1.0
    k = int(fs[S.DE_N_RECENT])
    fs[S.DE_RECENT + k % GATE_WINDOW] = 1.0 if misfit else 0.0
    fs[S.DE_N_RECENT] = k + 1
    recent = 0.0
    for i in range(GATE_WINDOW):
        recent += fs[S.DE_RECENT + i]
    if recent > MAX_MISFITS:
        _fall_back(fs, t_s)
        return True
    return False


@njit(**KERNEL)
def _fall_back(fs, t_s):
    """The model does not fit this flight: the filter stops for good, KD is 1 (the stored
    drag) from ``t_s`` on; returns it."""
    fs[S.DE_FELL_BACK] = 1.0
    fs[S.DE_FALLBACK_T] = t_s
    return drag_kd(fs)


class DragScaleEstimator:
    """The filter on a state vector of its own, for analysis and tests: the flight software
    runs ``drag_update`` on its state's slots inside the steering cycle (core.py). Unlike the
    flight software's default, the second hypothesis is off unless asked for, so that the
    first filter can be tested alone; with it, ``update`` needs the cycle's time (without one
    the second is never taken: T_SWITCH_MIN_S)."""

    def __init__(self, sigma_kb: float = SIGMA_KB, sigma_kg: float = SIGMA_KG,
                 sigma_kd: float = SIGMA_KD, sigma_z_lbf: float = SIGMA_Z_LBF,
                 residual_hypothesis: bool = False):
        self.fs = S.new_state()
        init_drag_state(self.fs, sigma_kb, sigma_kg, sigma_kd, sigma_z_lbf,
                        residual_hypothesis=residual_hypothesis)

    def update(self, z_lbf: float, mass_slug: float, drag_lbf: float,
               t_s: float = math.nan) -> float:
        return float(drag_update(self.fs, z_lbf, mass_slug, drag_lbf, t_s))

    @property
    def theta(self) -> list[float]:
        return [float(flown_value(self.fs, i)) for i in range(S.DE_N)]

    @property
    def kd(self) -> float:
        return float(drag_kd(self.fs))

    @property
    def kg(self) -> float:
        return float(drag_kg(self.fs))

    @property
    def kd_sigma(self) -> float:
        p = S.DE_P if self.fs[S.DE_ALT_W] == 0.0 else S.DE_ALT_P
        return math.sqrt(self.fs[p + 2 * S.DE_N + 2])

    @property
    def n_misfits(self) -> int:
        return int(self.fs[S.DE_N_MISFITS])

    @property
    def switch_t_s(self) -> float | None:
        """When the second hypothesis (a thrust residual) was taken up (None: it was not)."""
        t = float(self.fs[S.DE_SWITCH_T])
        return None if math.isnan(t) else t

    @property
    def fallback_t_s(self) -> float | None:
        """When the model was found not to fit (None: it fits)."""
        return float(self.fs[S.DE_FALLBACK_T]) if self.fs[S.DE_FELL_BACK] != 0.0 else None
