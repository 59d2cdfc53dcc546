"""The sounding checked in flight, before the kick ends (``fsw.sounding_check_z``).

A sounding is flown by everything that uses one: the kick's target, the predictor's drag and
path, the load relief's room, the alpha loop's lead (prelaunch.py, predictor.py, core.py). One
that is wrong is flown as if it were right: thesis99 loaded as a head wind on a tail-wind day
lands 84 psf low; a constant 200 ft/s head wind loaded over a calm day, 60 psf low.

The flight software measures the wind from the two angles of attack (wind_estimator.py). The
sounding's wind at the vehicle's altitude is put through that estimate's gate and filter
(``ref``), so the two differ by the estimate's errors, not by its lag through the shears; and
the flight software asks how much of the sounding the measured wind holds, a factor c:
est ~ c ref, fitted by least squares from the gate's opening (q 150 psf, about 6 s) to the
end of the kick (CHECK_END_S):

    S_rr = sum |ref|^2 T,   S_er = sum est . ref T,   c = S_er / S_rr
    z = (S_er - S_rr) / sqrt(S_rr)          (ft/s sqrt(s): c's distance from 1, in noise)

With the sounding right, est - ref is the estimate's noise n and z = sum n.ref T / sqrt(S_rr)
has the noise's scale whatever the wind: docs/gnc.md has its spread over the program's set.
Once |z| passes ``fsw.sounding_check_z``, the sounding is flown times c (within C_RANGE) for
the rest of the flight: its winds are scaled in the table the kernels fly (the pressure, a
measurement of its own, is kept), and everything that flies it follows. After the kick the
factor is left as it is: a correction that late costs more than it saves (a head-for-tail
sounding corrected at 16 s lands 45 psf low, at 20 s 95 psf, against 84 never corrected), and
it is the kick and the first steering that a wrong sounding bends. The kick has flown the
path for the sounding as loaded, so the steering's correction from it is held to what the
nozzle trims with a quarter of its travel (alpha_command.TRIM_FRACTION): uncapped, with the
90 % motor, a reversed sounding's correction asked 11 deg at q 700 psf and the vehicle tumbled.
State: state.SC_*, and state.AC_TRIM.
"""
from __future__ import annotations

import math

from numba import njit

from flight_sw import state as S
from flight_sw.alpha_command import TRIM_FRACTION
from flight_sw.wind_dol import wind_at
from flight_sw.wind_estimator import FILTER_RPS, estimate_gated
from links.jit import KERNEL

CHECK_END_S = 12.0          # the kick's end (launch.T_KICK_S): after it, the factor is kept
C_RANGE = (-1.0, 2.0)       # from the sounding reversed to twice it


def init_check_state(fs, z_limit: float) -> None:
    """The check's configuration into ``fs``: its limit on |z| (0: off, as without a
    sounding)."""
    fs[S.SC_Z_LIMIT] = z_limit
    fs[S.SC_REF:S.SC_REF + 2] = 0.0
    fs[S.SC_RR] = fs[S.SC_ER] = 0.0
    fs[S.SC_FACTOR] = 1.0
    fs[S.SC_AT] = math.nan


@njit(**KERNEL)
def check_update(fs, cv, wtab, T):
    """One control cycle, after the wind estimate (wind_estimator.wind_update)."""
    t = cv[S.C_T]
    if fs[S.SC_Z_LIMIT] <= 0.0 or not math.isnan(fs[S.SC_AT]) or t > CHECK_END_S:
        return                      # off (no sounding, or 0), done, or past the kick
    gated = estimate_gated(cv)
    # the sounding as the wind estimate would read it: the same gate, the same filter
    ux, uy = wind_at(wtab, cv[S.C_ALT]) if gated else (0.0, 0.0)
    a = FILTER_RPS * T
    fs[S.SC_REF] += a * (ux - fs[S.SC_REF])
    fs[S.SC_REF + 1] += a * (uy - fs[S.SC_REF + 1])
    if not gated:
        return
    rx, ry = fs[S.SC_REF], fs[S.SC_REF + 1]
    fs[S.SC_RR] += (rx * rx + ry * ry) * T
    fs[S.SC_ER] += (fs[S.WIND] * rx + fs[S.WIND + 1] * ry) * T
    if fs[S.SC_RR] <= 0.0:
        return
    z = (fs[S.SC_ER] - fs[S.SC_RR]) / math.sqrt(fs[S.SC_RR])
    if abs(z) > fs[S.SC_Z_LIMIT]:
        c = min(max(fs[S.SC_ER] / fs[S.SC_RR], C_RANGE[0]), C_RANGE[1])
        scale_sounding(fs, wtab, c, t)


@njit(**KERNEL)
def scale_sounding(fs, wtab, c, t_s):
    """Fly the sounding's winds times ``c`` from now on."""
    fs[S.SC_FACTOR] = c
    fs[S.SC_AT] = t_s
    # the path the kick flew is now off the sounding's: the steering's correction is held to
    # what the nozzle trims with three quarters of its travel to spare (alpha_command.py)
    fs[S.AC_TRIM] = TRIM_FRACTION
    for i in range(wtab.shape[0]):
        wtab[i, 1] *= c
        wtab[i, 2] *= c
