"""Hardware-in-the-loop modes: the flight software as another process, over zenoh.

* ``lockstep``: as fast as the link allows; the plant waits (bounded) for each command.
* ``realtime``: frames paced to absolute deadlines on the monotonic clock (sleep, then spin
  the last fraction, never drifting); a command is due 5 ms after its frame's deadline.

Either way a missing command is *late*: counted, and the last command held. The flight
software is ``python -m flight_sw`` by default, any command (``--fsw CMD``) speaking the
protocol in links/PROTOCOL.md, or ``--fsw external`` (one already running). It is told the
run id, endpoint and recording id as environment variables ``RTSIM_RUN_ID``,
``RTSIM_ENDPOINT``, ``RTSIM_RECORDING_ID``, and ``{run_id}``, ``{endpoint}``,
``{recording_id}`` in CMD are replaced by them.
"""
from __future__ import annotations

import gc
import math
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
import uuid

import numpy as np

from flight_sw.options import format_assignment
from links import realtime
from links.messages import (COMMAND_DELAY_NS, FRAME_PERIOD_NS, TELEMETRY_NAMES, EndReason,
                            NozzleCommand)
from links.transport import PlantLink
from links.wire import Decoder
from links.zenoh_config import check_endpoints, free_loopback_port, make_config, tcp_endpoint
from rt_sim.executive import AbortFlight, NoClock, finish_record, run_frames
from rt_sim.model import build_truth_model
from rt_sim.scenario import Scenario

SPIN_NS = 300_000                 # spin the last 0.3 ms before a deadline
WAIT_SLICE_S = 0.02               # re-check the flight software's liveliness this often
FSW_START_TIMEOUT_S = 120.0       # hello wait: a fresh numba cache compiles for a while
START_LEAD_NS = 100_000_000       # first deadline this long after the loop starts


class WallClock:
    """Absolute 10 ms deadlines on the monotonic clock; never drifts (no accumulated sleep)."""

    def __init__(self, period_ns: int = FRAME_PERIOD_NS):
        self.period_ns = period_ns
        self.t0_ns = 0

    def start(self) -> None:
        self.t0_ns = time.monotonic_ns() + START_LEAD_NS

    def deadline_ns(self, k: int) -> int:
        return self.t0_ns + k * self.period_ns

    def wait_frame(self, k: int) -> int:
        """Wait for frame k's deadline; returns the lateness, ns (>= 0 means on or after it)."""
        deadline = self.deadline_ns(k)
        now = time.monotonic_ns()
        if deadline - now > SPIN_NS:
            time.sleep((deadline - now - SPIN_NS) * 1e-9)
        while time.monotonic_ns() < deadline:
            pass
        return time.monotonic_ns() - deadline


class LinkPort:
    """The flight software behind the link: publish frame k, wait for command k.

    Losing the flight software (its liveliness token gone, or ``max_late`` late commands in a
    row: a hung process keeps its token until the lease runs out) is a fault: it is recorded
    once, and from then on every frame gets the policy's command without waiting: ``hold``
    the last one, ``center`` the nozzle, or ``abort`` the run.
    """

    def __init__(self, link: PlantLink, clock, lockstep: bool, lost_event: threading.Event,
                 policy: str = "hold", max_late: int = 20, lockstep_timeout_s: float = 0.5):
        self.link = link
        self.clock = clock
        self.lockstep = lockstep
        self.lost_event = lost_event
        self.policy = policy
        self.max_late = max_late
        self.lockstep_timeout_ns = int(lockstep_timeout_s * 1e9)
        self.rtt_ns: list[int] = []
        self.late_arrivals = 0          # commands that came after their deadline
        self.seq_drops = {"stale": 0, "duplicate": 0, "future": 0}
        self._answered = -1
        self.telemetry: dict[int, tuple] = {}
        self.fault: dict | None = None
        self._late_run = 0
        self.drill = None               # fault drill hook: called with k before each frame

    def _declare_lost(self, k: int, reason: str):
        if self.fault is None:
            self.fault = {"reason": reason, "frame": k, "t_s": k * 0.01, "policy": self.policy}
        if self.policy == "abort":
            raise AbortFlight(reason)

    def _policy_command(self, frame):
        if self.policy == "center":
            return NozzleCommand(frame.seq, frame.t_ns, 0.0, 0.0)
        return None                     # hold: the loop keeps the last command

    def exchange(self, frame, k: int):
        if self.drill is not None:
            self.drill(k)
        if self.fault is not None:
            self._declare_lost(k, self.fault["reason"])
            return self._policy_command(frame)
        if self.lost_event.is_set():
            self._declare_lost(k, "flight software lost (liveliness)")
            return self._policy_command(frame)
        link = self.link
        link.publish_sensor(frame)
        t_pub = time.monotonic_ns()
        if self.lockstep:
            deadline = t_pub + self.lockstep_timeout_ns
        else:
            # 5 ms from the frame's deadline, or from when it actually went out if the plant
            # itself overran (a stalled machine): a plant overrun is recorded as frame
            # lateness, not blamed on the flight software
            deadline = max(self.clock.deadline_ns(k), t_pub) + COMMAND_DELAY_NS
        cmd = None
        while True:
            left = (deadline - time.monotonic_ns()) * 1e-9
            if left <= 0 or self.lost_event.is_set():
                break
            got = link.recv_command(timeout_s=min(left, WAIT_SLICE_S))
            if got is None:
                continue
            if got.seq == k:
                cmd = got
                self._answered = k
                self.rtt_ns.append(time.monotonic_ns() - t_pub)
                break
            if got.seq > k:
                self.seq_drops["future"] += 1     # no flight software answers a frame not sent
            elif got.seq <= self._answered:
                self.seq_drops["duplicate" if got.seq == self._answered else "stale"] += 1
            else:
                self.late_arrivals += 1           # the answer to an earlier frame, too late
        self._drain_telemetry()
        if cmd is None:
            self._late_run += 1
            if self.lost_event.is_set():
                self._declare_lost(k, "flight software lost (liveliness)")
                return self._policy_command(frame)
            if self._late_run >= self.max_late:
                self._declare_lost(k, f"flight software unresponsive ({self._late_run} late "
                                      "commands in a row)")
                return self._policy_command(frame)
        else:
            self._late_run = 0
        return cmd

    def _drain_telemetry(self, timeout_s: float = 0.0) -> None:
        for tel in self.link.drain_telemetry(timeout_s):
            self.telemetry[tel.seq] = tel.values

    def telemetry_rows(self, n: int) -> list[dict]:
        self._drain_telemetry(0.2 if len(self.telemetry) < n else 0.0)
        nan_row = (math.nan,) * len(TELEMETRY_NAMES)
        return [dict(zip(TELEMETRY_NAMES, self.telemetry.get(k, nan_row))) for k in range(n)]


def _fsw_command(spec: str, scn: Scenario, run_id: str, endpoint: str, recording_id: str,
                 scn_mode_realtime: bool = False, record: dict | None = None):
    """argv of the flight software to start, or None for ``external``."""
    if spec == "external":
        return None
    if spec == "builtin":
        argv = [sys.executable, "-m", "flight_sw", "--run-id", run_id, "--connect", endpoint,
                "--recording-id", recording_id]
        for key, value in sorted(scn.fsw_options().items()):
            argv += ["--set", format_assignment(key, value)]
        if scn_mode_realtime:
            argv.append("--realtime")
        if record and record.get("path"):
            argv += ["--record", str(record["path"])]
        if record and record.get("live_url"):
            argv += ["--live-url", record["live_url"]]
        return argv
    subst = {"run_id": run_id, "endpoint": endpoint, "recording_id": recording_id}
    return [part.format(**subst) for part in shlex.split(spec)]


def _percentiles_us(values_ns) -> dict:
    if len(values_ns) == 0:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan}
    a = np.asarray(values_ns, dtype=float) / 1000.0
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max())}


def fly_linked(scn: Scenario, args):
    """Fly ``scn`` with the flight software in another process; returns a FlightRecord."""
    mode = args.mode
    run_id = args.run_id or f"r{uuid.uuid4().hex[:10]}"
    recording_id = str(uuid.uuid4())
    endpoint = args.listen or tcp_endpoint(args.port or free_loopback_port())
    check_endpoints([endpoint], "--listen", allow_remote=args.allow_remote)
    connect = list(getattr(args, "connect", None) or [])
    check_endpoints(connect, "--connect", allow_remote=args.allow_remote)
    wall0 = time.perf_counter()
    model = build_truth_model(scn)
    # compile (or load) the plant kernel before anything is timed
    x0 = model.initial_state()
    model.frame(x0, 0, np.zeros(2), np.zeros(2))
    conf = make_config("plant", listen=[endpoint], connect=connect or None,
                       user_config_path=args.zenoh_config, allow_remote=args.allow_remote)
    lost = threading.Event()
    pr = viewer = None
    if not getattr(args, "no_record", False):
        from rt_sim.recording import open_live
        pr, viewer = open_live(run_id, recording_id, scn, mode, getattr(args, "record", None),
                               getattr(args, "viewer", None))
    link = PlantLink(run_id, config=conf, recording_id=recording_id, software="rtsim-plant 0.1.0",
                     on_fsw_lost=lost.set)
    # The plant judges a command's seq against the frame it waits for (LinkPort), rather than
    # against the last one accepted: a forged or corrupt "future" seq must not make the real
    # answers look stale.
    link.decoder = Decoder(seq_check=False)
    proc = None
    try:
        argv = _fsw_command(args.fsw, scn, run_id, endpoint, recording_id, mode == "realtime",
                            pr.fsw_recorder_args() if pr is not None else None)
        if argv is None:
            print(f"rtsim: waiting for a flight software: run id {run_id}, endpoint {endpoint}",
                  flush=True)
        else:
            env = dict(os.environ, RTSIM_RUN_ID=run_id, RTSIM_ENDPOINT=endpoint,
                       RTSIM_RECORDING_ID=recording_id, RTSIM_MODE=mode)
            try:
                proc = subprocess.Popen(argv, env=env, start_new_session=True)
            except OSError as exc:
                raise ValueError(f"--fsw {args.fsw!r}: cannot start ({exc.strerror})") from None
        _wait_for_fsw(link, proc, args.fsw)
        startup_s = time.perf_counter() - wall0
        scheduling = realtime.elevate() if mode == "realtime" else "normal"
        clock = WallClock() if mode == "realtime" else NoClock()
        port = LinkPort(link, clock, lockstep=(mode == "lockstep"), lost_event=lost,
                        policy=scn["fault.fsw_loss"], max_late=scn["fault.max_consecutive_late"],
                        lockstep_timeout_s=scn["run.lockstep_timeout_s"])
        port.drill = _fault_drill(scn, proc)
        print(f"rtsim: {mode} flight started: run id {run_id}, endpoint {endpoint}", flush=True)
        loop0 = time.perf_counter()
        gc.collect()
        gc.freeze()          # a full collection mid-flight can cost a frame deadline
        gc.disable()
        try:
            res = run_frames(scn, model, port, clock,
                             on_frame=pr.on_frame if pr is not None else None)
        finally:
            gc.enable()
            gc.unfreeze()
        loop_s = time.perf_counter() - loop0
        reason = EndReason.INTERRUPTED if res.interrupted else EndReason.BURNOUT
        try:
            link.send_end_of_run(reason, t_ns=res.frames_flown * FRAME_PERIOD_NS,
                                 last_seq=max(0, res.frames_flown - 1))
        except Exception:
            pass
        rec = finish_record(scn, model, res, [], loop_s, mode=mode)
    finally:
        _stop(proc)
        dropped = dict(link.dropped)
        link.close()
        if pr is not None and "rec" not in locals():
            pr.close()                       # a failed start still leaves a loadable file
            if viewer is not None:
                viewer.stop()                # its own session: nobody else would end it
    s = rec.summary
    s["run_id"] = run_id
    if args.fsw != "builtin":
        s["steering"] = "external"
        s["fsw"] = args.fsw
    s["startup_s"] = startup_s
    s["scheduling"] = scheduling
    s["recording_id"] = recording_id
    for reason, count in port.seq_drops.items():
        dropped[reason] = dropped.get(reason, 0) + count
    s["dropped_frames"] = {k: v for k, v in dropped.items() if v}
    s["late_arrivals"] = port.late_arrivals
    s["frame_lateness_us"] = _percentiles_us(res.lateness_ns if mode == "realtime" else [])
    s["rtt_us"] = _percentiles_us(port.rtt_ns)
    fault = port.fault or res.fault
    if fault is not None:
        s["fault"] = fault
    rec.timing["rtt_ns"] = np.asarray(port.rtt_ns)
    if pr is not None:
        # the file now; the viewer is served by the caller after it has shown the summary
        try:
            out = pr.close(record=rec)
        except BaseException:
            if viewer is not None:
                viewer.stop()
            raise
        print(f"recording: {out}", flush=True)
        s["recording"] = str(out)
        rec.viewer = viewer
    return rec


def _fault_drill(scn: Scenario, proc):
    """The scenario's fault drill (kill or stop the flight software at a sim time), or None."""
    if proc is None:
        return None
    plan = [(int(round(scn[key] / 0.01)), sig) for key, sig in
            (("fault.kill_fsw_at_s", signal.SIGKILL), ("fault.stop_fsw_at_s", signal.SIGSTOP))
            if scn[key] > 0.0]
    if not plan:
        return None

    def drill(k: int) -> None:
        for frame, sig in plan:
            if k == frame and proc.poll() is None:
                os.kill(proc.pid, sig)
    return drill


def _wait_for_fsw(link: PlantLink, proc, spec: str) -> None:
    deadline = time.monotonic() + FSW_START_TIMEOUT_S
    while time.monotonic() < deadline:
        if link.wait_for_fsw(0.2) is not None:
            return
        if proc is not None and proc.poll() is not None:
            raise ValueError(f"--fsw {spec}: the flight software exited with status "
                             f"{proc.returncode} before its hello")
        if link.refused_hellos:
            raise ValueError("flight software refused: protocol version or run mismatch "
                             f"({link.refused_hellos} hello(s) refused)")
    raise ValueError(f"no flight software hello within {FSW_START_TIMEOUT_S:.0f} s")


def _stop(proc, grace_s: float = 5.0) -> None:
    """End the flight software we started (and only it): wait, then TERM, then KILL."""
    if proc is None:
        return
    if proc.poll() is None:
        try:
            os.kill(proc.pid, signal.SIGCONT)      # a stopped process cannot act on TERM
        except OSError:
            pass
    try:
        proc.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        proc.terminate()
        try:
            proc.wait(timeout=3.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
