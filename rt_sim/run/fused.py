"""Batch flights at compiled speed: the executive's frame loop fused into one numba kernel.

Campaigns and Monte Carlo fly thousands of batch flights, and a frame at a time through Python
costs several times the physics. Here one kernel call flies frames until the flight software
wants its 10 Hz steering cycle (Python: the thrust-mass estimator, predictive steering, the
alpha command), which runs between the two halves of that frame's control cycle; then the
kernel resumes. Per frame the kernel does exactly what ``executive.run_frames`` does with an
``InProcessPort``, calling the same kernels in the same order:

  sensors.sensor_vector -> flight_sw.core.estimate_cycle -> [steering cycle, Python]
  -> flight_sw.core.control_cycle -> plant.plant_frame

so a fused flight is bit-identical to a stepwise one (tests/test_batch.py), and to lockstep.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from flight_sw import state as S
from flight_sw.core import FlightSoftware, control_cycle, estimate_cycle, steering_due
from links.messages import FRAME_PERIOD_NS, SV_AID_MASS, SV_AID_THRUST
from rt_sim.plant import kernel as plant
from rt_sim.run.executive import LoopResult, LoopStart
from rt_sim.plant.model import TruthModel
from rt_sim.scenario import Scenario
from rt_sim.plant.sensors import sensor_vector


@njit(cache=True)
def fly_until_steering(k0, n, resume, x, ideal, cmd_prev, truth_prev, noise, err, mstate,
                       aided, fs, cv, kick_t_s, kick_gamma, kc_log, P, thrust_tab, wind_tab,
                       ca_tab, cn_tab, xcp_tab, truth, cmds, sent, tlm):
    """Fly frames k0.. until n, or until a frame whose steering cycle is due: return that
    frame's index with its estimates done (call again with ``resume`` after the steering
    cycle), or n. ``x``, ``ideal``, ``cmd_prev``, ``truth_prev``, ``mstate``, ``fs`` and ``cv``
    carry the loop's state between calls and are updated in place."""
    cmd_new = np.empty(2)
    for k in range(k0, n):
        if not (resume and k == k0):
            s = sent[k]
            sensor_vector(ideal, noise, k, err, mstate, s)
            if aided:
                s[SV_AID_THRUST] = truth_prev[plant.T_FVAC]
                s[SV_AID_MASS] = truth_prev[plant.T_MASS]
            estimate_cycle(fs, s, cv, (k * FRAME_PERIOD_NS) * 1e-9)
            if steering_due(fs):
                return k
        control_cycle(fs, cv, kick_t_s, kick_gamma, kc_log, tlm[k])
        cmd_new[0] = cv[S.C_CMD]
        cmd_new[1] = cv[S.C_CMD + 1]
        x_new, ideal_new, truth_new = plant.plant_frame(x, k, cmd_prev, cmd_new, P, thrust_tab,
                                                        wind_tab, ca_tab, cn_tab, xcp_tab)
        x[:] = x_new
        ideal[:] = ideal_new
        truth_prev[:] = truth_new
        truth[k] = truth_new
        cmds[k] = cmd_new
        cmd_prev[:] = cmd_new
    return n


def fly_fused(scn: Scenario, model: TruthModel, fsw: FlightSoftware, n: int) -> LoopResult:
    """A whole batch flight of ``n`` frames; Ctrl-C ends it with the frames flown so far."""
    st = LoopStart.of(scn, model, n)
    sensors, truth, cmds, sent = st.sensors, st.truth, st.cmds, st.sent
    tlm = np.empty((n, S.N_TLM))
    aided = bool(scn["fsw.true_thrust_mass"])
    k, resume, interrupted = 0, False, False
    try:
        while k < n:
            k = fly_until_steering(k, n, resume, st.x, st.ideal, st.cmd_prev, st.truth_prev,
                                   sensors.noise, sensors.err, sensors.state, aided, fsw.fs,
                                   fsw.cv, fsw.kick_t_s, fsw.kick_gamma, fsw.kc_log,
                                   model.params, model.thrust_tab, model.wind_tab, model.ca_tab,
                                   model.cn_tab, model.xcp_tab, truth, cmds, sent, tlm)
            if k < n:
                fsw.steering_cycle()
                resume = True
    except KeyboardInterrupt:
        interrupted = True
    columns = {name: tlm[:k, S.TLM_NAMES.index(name)].copy() for name in fsw.tlm_names}
    zeros = np.zeros(k, dtype=np.int64)
    return LoopResult(truth[:k], cmds[:k], columns, np.zeros(k, dtype=bool), zeros, zeros.copy(),
                      k, interrupted, None, sent[:k])
