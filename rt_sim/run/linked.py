"""Hardware-in-the-loop modes: the flight software as another process, over zenoh.

* ``lockstep``: as fast as the link allows; the plant waits for each command, at most
  ``run.lockstep_timeout_s``: a miss is a fault, so lockstep flies the batch trajectory bit
  for bit, or says why not.
* ``realtime``: frames paced to absolute deadlines on the monotonic clock; a command is due
  5 ms after its frame's deadline, else it is *late*: counted, and the last command held; too
  many in a row is a fault, more than ``run.max_late_commands`` in all makes the outcome
  ``late``.

The frame loop is rt_sim/run/loop.py's, with a ``LinkPort`` (rt_sim/run/ports.py) and, paced,
a ``WallClock`` (rt_sim/run/clock.py); the flight-software process is rt_sim/run/fsw_process.py.
"""
from __future__ import annotations

import gc
import math
import threading
import time
import uuid

import numpy as np

from links import realtime
from links.auth import CREDENTIAL_ENV, RunCredential, remove_stale_credentials
from links.messages import FRAME_PERIOD_NS, EndReason, frame_time_s
from links.transport import PlantLink
from links.wire import Decoder, MsgType
from links.zenoh_config import (DEFAULT_ENDPOINT, check_endpoints, describe, file_sets,
                                free_loopback_port, make_config, tcp_endpoint)
from rt_sim.plant.model import build_truth_model
from rt_sim.run.clock import NoClock, WallClock
from rt_sim.run.flight import FlightRecord, finish_record
from rt_sim.run.fsw_process import fault_drill, fsw_command, start_fsw, stop_fsw, wait_for_fsw
from rt_sim.run.loop import TruthSource, frames_to_fly, hit_ground, run_frames, warm_up_kernels
from rt_sim.run.mission_load import mission_for, remove_mission, write_mission
from rt_sim.run.options import FlyOptions
from rt_sim.run.ports import LinkPort
from rt_sim.run.summary import Fault
from rt_sim.scenario import Scenario


def percentiles_us(values_ns) -> dict:
    """{p50, p99, max} in microseconds (NaN for none)."""
    if len(values_ns) == 0:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan}
    a = np.asarray(values_ns, dtype=float) / 1000.0
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max())}


class _Run:
    """One linked flight's resources, opened in the start-up order and closed in reverse."""

    def __init__(self, scn: Scenario, opts: FlyOptions):
        self.scn, self.opts, self.mode = scn, opts, opts.mode
        self.run_id = opts.run_id or f"r{uuid.uuid4().hex[:10]}"
        self.recording_id = str(uuid.uuid4())
        # a free port is picked once the viewer has bound its own (choose_endpoint): picked
        # first, the viewer's gRPC server once took the same one while the plant compiled
        self.endpoint = opts.listen or (tcp_endpoint(opts.port) if opts.port else None)
        if self.endpoint is not None:
            check_endpoints([self.endpoint], "--listen", allow_remote=opts.allow_remote)
        check_endpoints(list(opts.connect), "--connect", allow_remote=opts.allow_remote)
        self._config(self.endpoint or DEFAULT_ENDPOINT, None)    # a bad zenoh file: now
        self.credential = None
        self.door: list[str] = []
        self.lost = threading.Event()
        self.recorder = self.viewer = self.link = self.proc = None
        self.mission_file = None

    def _config(self, endpoint: str, credential_path: str | None):
        opts = self.opts
        return make_config("plant", listen=[endpoint], connect=list(opts.connect) or None,
                           user_config_path=opts.zenoh_config, allow_remote=opts.allow_remote,
                           credential_file=credential_path, run_id=self.run_id,
                           max_sessions=1 + len(opts.connect))

    def choose_endpoint(self) -> None:
        """The listen endpoint and the plant's zenoh config. The closed door (links/auth.py):
        a per-run credential, unless turned off or the user's zenoh file brings its own (a
        remote flight computer's); and one remote session (one more per --connect endpoint)
        whatever the credential."""
        opts = self.opts
        if self.endpoint is None:
            self.endpoint = tcp_endpoint(free_loopback_port())
        # no credential outlives its run by more than the next start: a killed plant's
        # (SIGKILL leaves no time to remove it) goes now
        stale = remove_stale_credentials()
        if stale:
            print(f"rtsim: removed {len(stale)} credential folder(s) of dead runs", flush=True)
        if opts.auth and not file_sets(opts.zenoh_config, "transport/auth/usrpwd"):
            self.credential = RunCredential.create(self.run_id)
        self.conf = self._config(self.endpoint, self.credential_path)
        self.door = door_notes(opts, self.conf, self.credential is not None)
        for note in self.door:
            print(f"rtsim: door open: {note}", flush=True)

    @property
    def credential_path(self) -> str | None:
        return str(self.credential.path) if self.credential is not None else None

    def remove_credential(self) -> None:
        if self.credential is not None:
            self.credential.remove()

    def open_recorder(self) -> None:
        if self.opts.no_record:
            return
        from rt_sim.record.show import open_live  # rerun: not on the no-record path
        # its URL is printed as soon as it answers: live from frame 0
        self.recorder, self.viewer = open_live(self.run_id, self.recording_id, self.scn,
                                               self.mode, self.opts.record, self.opts.viewer)

    def start_fsw(self, model) -> None:
        """Start the flight software: it compiles its kernels and opens its recorder before it
        connects, so no zenoh session of either side is open while a compile hogs the CPU
        (a starved session can miss its lease)."""
        rec_args = self.recorder.fsw_recorder_args() if self.recorder is not None else None
        folder = str(self.credential.path.parent) if self.credential is not None else None
        self.mission_file = write_mission(mission_for(self.scn, model, self.opts.mission),
                                          self.run_id, folder)
        self.argv = fsw_command(self.opts.fsw, self.scn, self.run_id, self.endpoint,
                                self.recording_id, self.mode == "realtime", rec_args,
                                self.credential_path, self.mission_file)
        self.proc = start_fsw(self.argv, self.opts.fsw, self.run_id, self.endpoint,
                              self.recording_id, self.mode, self.credential_path,
                              self.mission_file)

    def open_link(self) -> None:
        """Listen, once the plant is ready: its hello answers mean "frame 0 follows"."""
        self.link = PlantLink(self.run_id, config=self.conf, recording_id=self.recording_id,
                              software="rtsim-plant 0.1.0", on_fsw_lost=self.lost.set)
        # The plant judges a command's seq against the frame it waits for (LinkPort), rather
        # than against the last one accepted: a forged or corrupt "future" seq must not make
        # the real answers look stale.
        self.link.decoder = Decoder(seq_check=False, accept={MsgType.COMMAND})

    def handshake(self) -> None:
        if self.argv is None:
            print(f"rtsim: waiting for a flight software: run id {self.run_id}, endpoint "
                  f"{self.endpoint}", flush=True)
            if self.credential is not None:
                print(f"rtsim: the run's credential is {self.credential_path} (mode 0600, "
                      f"removed after the run); start the flight software with "
                      f"{CREDENTIAL_ENV}={self.credential_path} python -m flight_sw "
                      f"--run-id {self.run_id} --connect {self.endpoint}", flush=True)
            elif not self.opts.auth:
                print("rtsim: --no-auth: any process on this machine may join the run",
                      flush=True)
        wait_for_fsw(self.link, self.proc, self.opts.fsw, endpoint=self.endpoint)
        self.link.start_run()                 # one flight software per run: others are BUSY
        if self.link.sessions_at_start > 1:
            note = (f"{self.link.sessions_at_start} sessions at frame 0: a second alive/fsw "
                    "token would hide the flight software's death from liveliness (its "
                    "session's end is still seen, within 1 s)")
            self.door.append(note)
            print(f"rtsim: door open: {note}", flush=True)
        # The credential file stays until the run ends (close): while it was removed here,
        # the link dropped at frame 0 more often beside a second suite (a starved flight
        # software missing its lease; links/realtime.py has the likely cause).

    def end_of_run(self, frames: int, interrupted: bool, impact: bool) -> None:
        reason = (EndReason.INTERRUPTED if interrupted else
                  EndReason.GROUND_IMPACT if impact else EndReason.BURNOUT)
        try:
            self.link.send_end_of_run(reason, t_ns=frames * FRAME_PERIOD_NS,
                                      last_seq=max(0, frames - 1))
        except Exception:
            pass                                  # the link is closing: nothing to tell

    def close(self, failed: bool) -> tuple[int | None, dict]:
        """End the flight software and the link; on a failed start also the recorder (a
        loadable file) and the viewer. Returns (fsw exit status, frames dropped by reason)."""
        status = stop_fsw(self.proc)
        dropped = self.link.dropped_while_peer_connected() if self.link is not None else {}
        if self.link is not None:
            self.link.close()
        self.remove_credential()
        remove_mission(self.mission_file)
        if failed:
            if self.recorder is not None:
                self.recorder.close()
            if self.viewer is not None:
                self.viewer.stop()
        return status, dropped


def door_notes(opts: FlyOptions, conf, credential: bool) -> list[str]:
    """The guarantees of PROTOCOL.md section 2 ("Who may join a run") that a run's flags and
    zenoh config turn off, one line each (none: the door is closed)."""
    notes = []
    if not opts.auth:
        notes.append("--no-auth: no credential and no ACL, any process on this machine may "
                     "take the run's session before its flight software")
    elif not credential:
        notes.append("the zenoh file's own transport/auth/usrpwd replaces the run's credential "
                     "and ACL")
    elif opts.fsw == "external":
        notes.append("--fsw external: a process of this user holding the run's secret that "
                     "connects first is taken for the flight software (rtsim started none to "
                     "check against)")
    sessions = describe(conf).get("transport/unicast/max_sessions")
    if sessions is not None and int(sessions) > 1:
        notes.append(f"max_sessions {sessions} (--connect or the zenoh file): a second peer may "
                     "join; its frames are evidence of a second writer, a fault")
    return notes


def fly_linked(scn: Scenario, opts: FlyOptions) -> FlightRecord:
    """Fly ``scn`` with the flight software in another process; returns a FlightRecord.

    Start-up, in this order, so that nothing compiles or warms up once the handshake is done
    and the flight software's silence timer can only start with frame 0: the viewer and the
    plant's recorder; the flight-software process (it compiles its kernels and opens its
    recorder, then connects and says hello); the plant's own kernels, compiling meanwhile on
    the other core; then the plant listens and answers the hello (the flight software's
    connection attempts retry until it does), and the clock starts as soon as it is accepted.
    """
    wall0 = time.perf_counter()
    model = build_truth_model(scn)
    run = _Run(scn, opts)
    rec = None
    try:
        run.open_recorder()
        run.choose_endpoint()
        run.start_fsw(model)
        warm_up_kernels(scn, model)           # compiles (or loads) while the child does its own
        run.open_link()
        run.handshake()
        startup_s = time.perf_counter() - wall0
        scheduling = realtime.elevate() if opts.mode == "realtime" else "normal"
        # the flight software rtsim started paces too: it gets what the plant got
        fsw_scheduling = (realtime.elevate_process(run.proc.pid, scheduling)
                          if run.proc is not None and opts.mode == "realtime" else None)
        clock = WallClock() if opts.mode == "realtime" else NoClock()
        port = LinkPort(run.link, clock, lockstep=(opts.mode == "lockstep"),
                        lost_event=run.lost, policy=scn["fault.fsw_loss"],
                        max_late=scn["fault.max_consecutive_late"],
                        lockstep_timeout_s=scn["run.lockstep_timeout_s"])
        port.drill = fault_drill(scn, run.proc)
        print(f"rtsim: {opts.mode} flight started: run id {run.run_id}, endpoint "
              f"{run.endpoint}", flush=True)
        loop0 = time.perf_counter()
        try:
            res = _fly_frames(TruthSource(scn, model, frames_to_fly(scn, model)), port, clock,
                              run.recorder)
        finally:
            realtime.ordinary(scheduling)     # the summary and the recording are not paced
            if fsw_scheduling is not None:
                realtime.ordinary_process(run.proc.pid, fsw_scheduling)
        run.end_of_run(res.frames_flown, res.interrupted, hit_ground(res))
        rec = finish_record(scn, model, res, [], time.perf_counter() - loop0, mode=opts.mode)
    finally:
        fsw_status, dropped = run.close(failed=rec is None)
    _link_summary(rec, run, port, res, fsw_status, dropped, startup_s, scheduling)
    rec.summary.fsw_scheduling = fsw_scheduling
    if run.recorder is not None:
        # the file now; the viewer is served by the caller after it has shown the summary
        try:
            out = run.recorder.close(record=rec)
        except BaseException:
            if run.viewer is not None:
                run.viewer.stop()
            raise
        print(f"recording: {out}", flush=True)
        rec.summary.recording = str(out)
        rec.viewer = run.viewer
    return rec


def _fly_frames(source, port, clock, recorder):
    """The frame loop with the garbage collector frozen (a full collection mid-flight can
    cost a frame deadline)."""
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        return run_frames(source, port, clock,
                          on_frame=recorder.on_frame if recorder is not None else None)
    finally:
        gc.enable()
        gc.unfreeze()


def _link_summary(rec: FlightRecord, run: _Run, port: LinkPort, res, fsw_status, dropped,
                  startup_s: float, scheduling: str) -> None:
    """The linked mode's part of the summary and timing: link counters, the fault (the
    port's, the loop's, or a flight software that exited with an error) and the outcome."""
    s = rec.summary
    s.run_id = run.run_id
    if run.opts.fsw != "builtin":
        s.steering = "external"
        s.fsw = run.opts.fsw
    s.startup_s = startup_s
    s.scheduling = scheduling
    s.recording_id = run.recording_id
    for reason, count in port.seq_drops.items():
        dropped[reason] = dropped.get(reason, 0) + count
    s.dropped_frames = {k: v for k, v in dropped.items() if v}
    s.late_arrivals = port.late_arrivals
    s.frame_lateness_us = percentiles_us(res.lateness_ns if run.mode == "realtime" else [])
    s.rtt_us = percentiles_us(port.rtt_ns)
    s.fsw_exit_status = fsw_status
    port.check_second_writer(max(0, res.frames_flown - 1))   # evidence after the last frame
    s.second_writer = port.second_writer() or None
    s.door = list(run.door) or None
    faults = [f for f in (port.fault, res.fault, port.second_writer_fault) if f is not None]
    fault = min(faults, key=lambda f: Fault.of(f).frame) if faults else None
    if fault is None and fsw_status not in (None, 0) and not res.interrupted:
        fault = Fault(f"flight software exited with status {fsw_status}", res.frames_flown,
                      frame_time_s(res.frames_flown), "none")
    if fault is not None:
        s.fault = Fault.of(fault)
    s.decide_outcome(run.scn["run.max_late_commands"] if run.mode == "realtime" else 0)
    rtt = np.asarray(port.frame_rtt_ns[:res.frames_flown], dtype=np.float64)
    rtt[rtt < 0] = math.nan
    rec.timing["round_trip_ns"] = rtt
