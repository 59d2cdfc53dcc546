"""Batch flights at compiled speed: the frame loop (rt_sim/run/loop.py) fused into one numba kernel.

Campaigns and Monte Carlo fly thousands of batch flights, and a frame at a time through Python
costs several times the physics. Here one kernel call flies the whole flight (it returns early
only to hand the flight software's log of predictive updates to Python when the log is full).
Per frame the kernel does exactly what ``loop.run_frames`` does with an ``InProcessPort``,
calling the same kernels in the same order:

  sensors.sensor_vector -> flight_sw.core.estimate_cycle -> [every 10th frame:
  flight_sw.core.steering_cycle] -> flight_sw.core.control_cycle -> plant.plant_frame (as
  plant.advance_frame, in place: the loop keeps its buffers)

and, as it does, ends the flight with the first frame that ends below ground
(``plant.below_ground``).

The steering cycle comes in as an argument, a first-class function (numba calls it through
its address): linked in, the predictor under it would be compiled again into this kernel, ~2 s
of a fresh machine's first compile for a call ten times slower than a frame's. So the kernel
has an explicit signature, the types of a flight's arguments (``fused_kernel``).

so a fused flight is bit-identical to a stepwise one (tests/run/test_batch.py), and to lockstep.
"""
from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
from numba import njit, typeof, types

from flight_sw import state as S
from flight_sw.core import (FlightSoftware, control_cycle, estimate_cycle, steering_cycle,
                            steering_due)
from flight_sw.predictive import update_log_full
from links.jit import KERNEL
from links.messages import FRAME_PERIOD_NS, SV_AID_MASS, SV_AID_THRUST
from links.realtime import is_interrupt
from rt_sim.plant import kernel as plant
from rt_sim.plant.model import TruthModel
from rt_sim.plant.sensors import sensor_vector
from rt_sim.run.loop import LoopResult, LoopStart
from rt_sim.scenario import Scenario


def _fly_frames(k0, n, loop, sensor_model, aided, fsw, plant_tabs, out, steer):
    """Fly frames k0.. until n, until the flight software's update log is full or until the
    vehicle hits the ground: return the next frame to fly (n: the flight is done; less: drain
    the log, and call again from there unless the last frame ended below ground).

    The arguments are ``FusedArgs.kernel_args()``, plain tuples in the order of the named ones
    below: ``loop`` a ``LoopState``, ``sensor_model`` a ``SensorModelArrays``, ``fsw`` a
    ``FswArrays`` (``FlightSoftware.kernel_state()``), ``plant_tabs``
    ``TruthModel.kernel_tables()``, ``out`` an ``Outputs``; ``steer`` =
    flight_sw.core.steering_cycle."""
    x, ideal, cmd_prev, truth_prev = loop
    noise, err, mstate = sensor_model
    fs, cv, kick_t_s, kick_tab, kc_log, wind_tab, upd_log = fsw
    P, thrust_tab, wind_tab_truth, ca_tab, cn_tab, xcp_tab = plant_tabs
    truth, cmds, sent, tlm = out
    cmd_new = np.empty(2)
    work = np.empty((5, x.shape[0]))            # the plant's RK4 scratch, kept between frames
    for k in range(k0, n):
        s = sent[k]
        sensor_vector(ideal, noise, k, err, mstate, s)
        if aided:
            s[SV_AID_THRUST] = truth_prev[plant.T_FVAC]
            s[SV_AID_MASS] = truth_prev[plant.T_MASS]
        estimate_cycle(fs, s, cv, (k * FRAME_PERIOD_NS) * 1e-9, wind_tab)
        if steering_due(fs):
            steer(fs, cv, kick_tab, wind_tab, upd_log)
        control_cycle(fs, cv, kick_t_s, kick_tab, kc_log, tlm[k])
        cmd_new[0] = cv[S.C_CMD]
        cmd_new[1] = cv[S.C_CMD + 1]
        truth_new = truth[k]
        plant.advance_frame(x, k, cmd_prev, cmd_new, P, thrust_tab, wind_tab_truth, ca_tab,
                            cn_tab, xcp_tab, work, truth_new)
        plant.sensor_outputs_into(x, ideal)
        truth_prev[:] = truth_new
        cmds[k] = cmd_new
        cmd_prev[:] = cmd_new
        if update_log_full(fs) or plant.below_ground(truth_new):
            return k + 1
    return n


_KERNELS: dict = {}          # _type_key(args) -> the fused loop compiled for those types
_STEERING_LOADED: set = set()   # _type_key(fsw state)s the steering cycle is loaded for


class LoopState(NamedTuple):
    """The loop's state, carried between kernel calls and updated in place."""
    x: np.ndarray               # plant state
    ideal: np.ndarray           # ideal sensor outputs
    cmd_prev: np.ndarray        # the command applied last
    truth_prev: np.ndarray      # the last truth row (aiding reads it)


class SensorModelArrays(NamedTuple):
    """The sensor model's arrays (rt_sim/plant/sensors.py)."""
    noise: np.ndarray
    err: np.ndarray
    mstate: np.ndarray


class FswArrays(NamedTuple):
    """``FlightSoftware.kernel_state()`` by name: its state vectors and tables, updated in
    place (flight_sw/core.py)."""
    fs: np.ndarray              # the state vector (flight_sw/state.py)
    cv: np.ndarray              # the cycle's values
    kick_t_s: np.ndarray
    kick_tab: np.ndarray
    kc_log: np.ndarray
    wind_tab: np.ndarray
    upd_log: np.ndarray         # the log of predictive updates (drained when full)


class Outputs(NamedTuple):
    """What the kernel fills, by frame."""
    truth: np.ndarray           # (n, N_TRUTH)
    cmds: np.ndarray            # (n, 2)
    sent: np.ndarray            # (n, N_SENSOR_VECTOR)
    tlm: np.ndarray             # (n, N_TLM)


class FusedArgs(NamedTuple):
    """The fused loop's arguments but the steering cycle, by name. The kernel itself gets
    them as plain tuples of arrays and scalars (``kernel_args``): numba types a named tuple
    as another type, and the kernel's signature is the one ``fused_kernel`` compiles."""
    k0: int
    n: int
    loop: LoopState
    sensor_model: SensorModelArrays
    aided: bool
    fsw: FswArrays
    plant_tabs: tuple           # TruthModel.kernel_tables()
    out: Outputs

    def kernel_args(self) -> tuple:
        return (self.k0, self.n, tuple(self.loop), tuple(self.sensor_model), self.aided,
                tuple(self.fsw), tuple(self.plant_tabs), tuple(self.out))


def _type_key(a):
    """What numba's type of ``a`` depends on, for arrays, scalars and tuples of them: a cheap
    key (numba.typeof costs ~15 us an array, half a millisecond a flight's arguments)."""
    if isinstance(a, tuple):
        return tuple(_type_key(x) for x in a)
    if isinstance(a, np.ndarray):
        f = a.flags
        return (a.dtype.num, a.ndim, f.c_contiguous, f.f_contiguous, f.writeable, f.aligned)
    return type(a)


def fused_kernel(args: FusedArgs):
    """The fused loop compiled (or loaded) for these arguments' types (``_fly_frames``'s but
    ``steer``), once per process."""
    plain = args.kernel_args()
    key = _type_key(plain)
    kern = _KERNELS.get(key)
    if kern is None:
        steer = types.FunctionType(types.void(*_steering_types(args.fsw)))
        kern = _KERNELS[key] = njit(types.int64(*(typeof(a) for a in plain), steer),
                                    **KERNEL)(_fly_frames)
    return kern


def _steering_types(fsw: FswArrays) -> tuple:
    return tuple(typeof(a) for a in (fsw.fs, fsw.cv, fsw.kick_tab, fsw.wind_tab, fsw.upd_log))


def _load_steering(fsw: FswArrays) -> None:
    """The steering cycle loaded under the key a Python call caches it by (its argument
    types), so that handing it over as a function finds it in memory instead of compiling it
    again under the function type's key (~1 s on a fresh machine); once per process."""
    key = _type_key(tuple(fsw))
    if key not in _STEERING_LOADED:
        steering_cycle.compile(_steering_types(fsw))
        _STEERING_LOADED.add(key)


def fused_args(scn: Scenario, model: TruthModel, fsw_state: tuple, n: int) -> FusedArgs:
    """The fused loop's arguments but the steering cycle, for a flight of ``n`` frames from
    frame 0."""
    st = LoopStart.of(scn, model, n)
    tlm = np.empty((n, S.N_TLM))
    return FusedArgs(0, n, LoopState(st.x, st.ideal, st.cmd_prev, st.truth_prev),
                     SensorModelArrays(st.sensors.noise, st.sensors.err, st.sensors.state),
                     bool(scn["fsw.true_thrust_mass"]), FswArrays(*fsw_state),
                     model.kernel_tables(), Outputs(st.truth, st.cmds, st.sent, tlm))


def fly_fused(scn: Scenario, model: TruthModel, fsw: FlightSoftware, n: int) -> LoopResult:
    """A whole batch flight of ``n`` frames; Ctrl-C ends it with the frames flown so far."""
    args = fused_args(scn, model, fsw.kernel_state(), n)
    kern = fused_kernel(args)
    _load_steering(args.fsw)
    plain = args.kernel_args()
    truth, tlm, sent, cmds = args.out.truth, args.out.tlm, args.out.sent, args.out.cmds
    k, interrupted = 0, False
    wall0 = time.perf_counter()
    try:
        while k < n:
            k = kern(k, *plain[1:], steering_cycle)
            fsw.drain_updates()
            if k < n and plant.below_ground(truth[k - 1]):
                break                               # ground impact: the flight is over
    except BaseException as exc:        # Ctrl-C, also from inside a numba kernel
        if not is_interrupt(exc):
            raise
        interrupted = True
    wall_s = time.perf_counter() - wall0
    by_name = np.ascontiguousarray(tlm[:k].T)      # one copy, a row per name
    columns = {name: by_name[S.TLM_NAMES.index(name)] for name in fsw.tlm_names}
    zeros = np.zeros(k, dtype=np.int64)
    return LoopResult(truth[:k], cmds[:k], columns, np.zeros(k, dtype=bool), zeros,
                      zeros.copy(), k, interrupted, None, sent[:k], wall_s)
