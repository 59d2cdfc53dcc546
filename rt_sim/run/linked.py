"""Hardware-in-the-loop modes: the flight software as another process, over zenoh.

* ``lockstep``: as fast as the link allows; the plant waits for each command, at most
  ``run.lockstep_timeout_s``: a miss is a fault, so lockstep flies the batch trajectory bit
  for bit, or says why not.
* ``realtime``: frames paced to absolute deadlines on the monotonic clock; a command is due
  5 ms after its frame's deadline, else it is *late*: counted, and the last command held; too
  many in a row is a fault, more than ``run.max_late_commands`` in all makes the outcome
  ``late``.

Which of them a flight is comes from its ``Wiring`` (rt_sim/run/wiring.py): its clock and its
port. ``linked_session`` is the one way a linked run starts and ends (the credential, the
flight-software process, the link, the handshake, the teardown): realtime, lockstep and
``rtsim replay`` (rt_sim/studies/regress.py) all go through it. The frame loop is
rt_sim/run/loop.py's, with a ``LinkPort`` (rt_sim/run/ports.py); the flight-software process
is rt_sim/run/fsw_process.py. A recording is not this module's business: the caller hands in
a ``RecorderSink`` that opens the live recorder (rt_sim/api.py gives rt_sim/record's).
"""
from __future__ import annotations

import gc
import os
import shlex
import math
import threading
import time
import uuid
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator, Protocol

import numpy as np

from flight_sw.mission import Mission
from links import realtime
from links.auth import CREDENTIAL_ENV, RunCredential, remove_stale_credentials
from links.messages import FRAME_PERIOD_NS, EndReason, frame_time_s
from links.procfs import descendants
from links.transport import PlantLink, PlantLinkConfig
from links.wire import Decoder, MsgType
from links.zenoh_config import (DEFAULT_ENDPOINT, check_endpoints, describe, file_sets,
                                free_loopback_port, make_config, tcp_endpoint)
from rt_sim.plant.model import build_truth_model
from rt_sim.run.flight import FlightRecord, finish_record
from rt_sim.run.fsw_process import (fault_drill, fsw_command, fsw_environment, start_fsw,
                                    stop_fsw, wait_for_fsw)
from rt_sim.run.loop import frames_to_fly, hit_ground, run_frames, warm_up_kernels
from rt_sim.run.mission_load import mission_for, remove_mission, write_mission
from rt_sim.run.options import FlyOptions, LinkOptions
from rt_sim.run.ports import LinkPort
from rt_sim.run.summary import Fault
from rt_sim.scenario import Scenario

class Wiring(Protocol):
    """What a linked flight reads of its mode's wiring (rt_sim/run/wiring.py's ``Wiring``,
    which is above this module: the table names ``fly_linked``)."""
    name: str
    source: type
    port: type
    clock: type

    @property
    def paced(self) -> bool: ...

    @property
    def lockstep(self) -> bool: ...

    def max_late_commands(self, scn: Scenario) -> int: ...

PLANT_SOFTWARE = "rtsim-plant 0.1.0"


class LiveRecorder(Protocol):
    """What a linked flight asks of its recorder (rt_sim/record/live.py's
    ``PlantRecorder``)."""

    def fsw_recorder_args(self) -> dict:
        """What the flight-software process is told to record to (its part, a live URL)."""

    def on_frame(self, k: int, t_s: float, truth_row, cmd, stats: dict) -> None:
        """One frame, as the frame loop sees it."""

    def close(self, record=None) -> Path:
        """The file, whole (with the flight software's part merged): its path."""


# (run id, recording id) -> (the live recorder, the viewer it streams to or None), opened
# first, so that a viewer shows the flight from its first frame
RecorderSink = Callable[[str, str], tuple[LiveRecorder, object]]


def percentiles_us(values_ns) -> dict:
    """{p50, p99, max} in microseconds (NaN for none)."""
    if len(values_ns) == 0:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan}
    a = np.asarray(values_ns, dtype=float) / 1000.0
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max())}


class LinkedSession:
    """One linked run's resources, opened in the start-up order (``open``) and closed in
    reverse (``close``); ``linked_session`` is the way to have one."""

    def __init__(self, scn: Scenario, wiring: Wiring, opts: LinkOptions, *,
                 software: str = PLANT_SOFTWARE, mission: Mission | None = None,
                 sink: RecorderSink | None = None, grace_s: float = 5.0,
                 run_id_prefix: str = "r", viewer_hold: tuple[float, float] = (0.0, 0.0)):
        self.scn, self.wiring, self.opts = scn, wiring, opts
        self.viewer_hold = viewer_hold      # (wait, settle) s: Viewer.hold_for_watcher
        self.viewer_start: str | None = None
        self.software, self.mission, self.sink, self.grace_s = software, mission, sink, grace_s
        self.run_id = opts.run_id or f"{run_id_prefix}{uuid.uuid4().hex[:10]}"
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
        self.argv = None
        self.mission_file = None
        self.fsw_status: int | None = None
        self.dropped: dict = {}

    def _config(self, endpoint: str, credential_path: str | None):
        opts = self.opts
        return make_config("plant", listen=[endpoint], connect=list(opts.connect) or None,
                           user_config_path=opts.zenoh_config, allow_remote=opts.allow_remote,
                           credential_file=credential_path, run_id=self.run_id,
                           max_sessions=1 + len(opts.connect))

    def open(self, while_fsw_starts: Callable[[], None] | None = None) -> None:
        """Start-up, in this order, so that nothing compiles or warms up once the handshake
        is done and the flight software's silence timer can only start with frame 0: the
        recorder (and its viewer); the endpoint and the credential; the flight-software
        process (it compiles its kernels and opens its recorder, then connects and says
        hello); ``while_fsw_starts`` (the plant's own kernels, compiling meanwhile on the
        other core); a live viewer's hold (``viewer_hold``); then the plant listens and
        answers the hello (the flight software's connection attempts retry until it does)."""
        self.open_recorder()
        self.choose_endpoint()
        self.start_fsw()
        if while_fsw_starts is not None:
            while_fsw_starts()
        self.hold_for_viewer()
        self.open_link()
        self.handshake()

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
        if self.sink is not None:
            # its URL is printed as soon as it answers: live from frame 0
            self.recorder, self.viewer = self.sink(self.run_id, self.recording_id)

    def start_fsw(self) -> None:
        """Start the flight software: it compiles its kernels and opens its recorder before it
        connects, so no zenoh session of either side is open while a compile hogs the CPU
        (a starved session can miss its lease)."""
        rec_args = self.recorder.fsw_recorder_args() if self.recorder is not None else None
        folder = str(self.credential.path.parent) if self.credential is not None else None
        self.mission_file = write_mission(self.mission, self.run_id, folder)
        self.argv = fsw_command(self.opts.fsw, self.scn, self.run_id, self.endpoint,
                                self.recording_id, self.wiring.paced, rec_args,
                                self.credential_path, self.mission_file)
        self.proc = start_fsw(self.argv, self.opts.fsw, self.run_id, self.endpoint,
                              self.recording_id, self.wiring.name, self.credential_path,
                              self.mission_file)

    def hold_for_viewer(self) -> None:
        """With the web viewer, the clock waits for a page to connect and settle (rt_sim/record/
        viewer.py ``hold_for_watcher``); the recorders of rtsim and of the flight software it
        started stream to the same port, and are not counted."""
        if self.viewer is None:
            return
        own = {os.getpid()} | (descendants(self.proc.pid) if self.proc is not None else set())
        self.viewer_start = self.viewer.hold_for_watcher(*self.viewer_hold, own_pids=own)

    def open_link(self) -> None:
        """Listen, once the plant is ready: its hello answers mean "frame 0 follows"."""
        self.link = PlantLink(self.run_id, PlantLinkConfig(
            config=self.conf, recording_id=self.recording_id, software=self.software,
            on_fsw_lost=self.lost.set))
        # The plant judges a command's seq against the frame it waits for (LinkPort), rather
        # than against the last one accepted: a forged or corrupt "future" seq must not make
        # the real answers look stale.
        self.link.decoder = Decoder(seq_check=False, accept={MsgType.COMMAND})

    def handshake(self) -> None:
        if self.argv is None:
            print(f"rtsim: waiting for a flight software: run id {self.run_id}, endpoint "
                  f"{self.endpoint}", flush=True)
            env = fsw_environment(self.run_id, self.endpoint, self.recording_id,
                                  self.wiring.name, self.credential_path, self.mission_file)
            # what links/PROTOCOL.md section 9 says a flight software is given, for one of
            # the user's own
            print("rtsim: its environment (links/PROTOCOL.md section 9): "
                  + " ".join(f"{k}={shlex.quote(v)}" for k, v in env.items()), flush=True)
            if self.credential is not None:
                print(f"rtsim: the run's credential is {self.credential_path} (mode 0600, "
                      f"removed after the run); rtsim's own flight software: "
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

    def port(self, clock, policy: str = "hold", max_late: int = 20,
             lockstep_timeout_s: float = 10.0) -> LinkPort:
        """The frame loop's port to the flight software, as the wiring says (lockstep or
        paced by ``clock``), with the fault drill of the scenario when rtsim started it."""
        port = self.wiring.port(self.link, clock, lockstep=self.wiring.lockstep,
                                lost_event=self.lost, policy=policy, max_late=max_late,
                                lockstep_timeout_s=lockstep_timeout_s)
        port.drill = fault_drill(self.scn, self.proc)
        return port

    def end_of_run(self, reason: EndReason, frames: int, t_ns: int = 0) -> None:
        try:
            self.link.send_end_of_run(reason, t_ns=t_ns, last_seq=max(0, frames - 1))
        except Exception:
            pass                                  # the link is closing: nothing to tell

    def close(self, failed: bool) -> None:
        """End the flight software and the link; on a failed run also the recorder (a
        loadable file) and the viewer. Sets ``fsw_status`` (its exit status) and ``dropped``
        (frames dropped by reason)."""
        self.fsw_status = stop_fsw(self.proc, grace_s=self.grace_s)
        self.dropped = (self.link.dropped_while_peer_connected()
                        if self.link is not None else {})
        if self.link is not None:
            self.link.close()
        self.remove_credential()
        remove_mission(self.mission_file)
        if failed:
            if self.recorder is not None:
                self.recorder.close()
            if self.viewer is not None:
                self.viewer.stop()


@contextmanager
def linked_session(scn: Scenario, wiring: Wiring, opts: LinkOptions,
                   while_fsw_starts: Callable[[], None] | None = None,
                   **kw) -> Iterator[LinkedSession]:
    """A linked run from the credential to the handshake, torn down on the way out (the
    recorder and viewer too when the body raised). ``kw``: ``LinkedSession``'s."""
    session = LinkedSession(scn, wiring, opts, **kw)
    ok = False
    try:
        session.open(while_fsw_starts)
        yield session
        ok = True
    finally:
        session.close(failed=not ok)


def door_notes(opts: LinkOptions, conf, credential: bool) -> list[str]:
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


def fly_linked(scn: Scenario, opts: FlyOptions, wiring: Wiring,
               sink: RecorderSink | None = None) -> FlightRecord:
    """Fly ``scn`` with the flight software in another process (``wiring``: lockstep or
    realtime); ``sink`` opens the live recorder (None: none). Returns a FlightRecord; the
    clock starts as soon as the flight software's hello is accepted (``LinkedSession.open``
    has the start-up order)."""
    wall0 = time.perf_counter()
    model = build_truth_model(scn)
    with linked_session(scn, wiring, opts.link, lambda: warm_up_kernels(scn, model),
                        mission=mission_for(scn, model, opts.mission), sink=sink,
                        viewer_hold=(opts.viewer_wait_s, opts.viewer_settle_s)) as run:
        startup_s = time.perf_counter() - wall0
        paced = wiring.paced
        scheduling = realtime.elevate() if paced else "normal"
        # the flight software rtsim started paces too: it gets what the plant got
        fsw_scheduling = (realtime.elevate_process(run.proc.pid, scheduling)
                          if run.proc is not None and paced else None)
        clock = wiring.clock()
        port = run.port(clock, policy=scn["fault.fsw_loss"],
                        max_late=scn["fault.max_consecutive_late"],
                        lockstep_timeout_s=scn["run.lockstep_timeout_s"])
        print(f"rtsim: {wiring.name} flight started: run id {run.run_id}, endpoint "
              f"{run.endpoint}", flush=True)
        try:
            res = _fly_frames(wiring.source(scn, model, frames_to_fly(scn, model)), port, clock,
                              run.recorder)
        finally:
            realtime.ordinary(scheduling)     # the summary and the recording are not paced
            if fsw_scheduling is not None:
                realtime.ordinary_process(run.proc.pid, fsw_scheduling)
        reason = (EndReason.INTERRUPTED if res.interrupted else
                  EndReason.GROUND_IMPACT if hit_ground(res) else EndReason.BURNOUT)
        run.end_of_run(reason, res.frames_flown, t_ns=res.frames_flown * FRAME_PERIOD_NS)
        rec = finish_record(scn, model, res, [], mode=wiring.name)
    _link_summary(rec, run, port, res, startup_s, scheduling)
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


def _link_summary(rec: FlightRecord, run: LinkedSession, port: LinkPort, res,
                  startup_s: float, scheduling: str) -> None:
    """The linked mode's part of the summary and timing: link counters, the fault (the
    port's, the loop's, or a flight software that exited with an error) and the outcome."""
    s = rec.summary
    fsw_status, dropped = run.fsw_status, dict(run.dropped)
    s.run_id = run.run_id
    if run.opts.fsw != "builtin":
        s.steering = "external"
        s.fsw = run.opts.fsw
    s.startup_s = startup_s
    s.viewer_start = run.viewer_start
    s.scheduling = scheduling
    s.recording_id = run.recording_id
    for reason, count in port.seq_drops.items():
        dropped[reason] = dropped.get(reason, 0) + count
    s.dropped_frames = {k: v for k, v in dropped.items() if v}
    s.late_arrivals = port.late_arrivals
    s.frame_lateness_us = percentiles_us(res.lateness_ns if run.wiring.paced else [])
    s.rtt_us = percentiles_us(port.rtt_ns)
    s.fsw_exit_status = fsw_status
    port.check_second_writer(max(0, res.frames_flown - 1))   # evidence after the last frame
    s.second_writer = port.second_writer() or None
    s.after_run_messages = getattr(run.link, "after_end_evidence", 0) or None
    s.door = list(run.door) or None
    faults = [f for f in (port.fault, res.fault, port.second_writer_fault) if f is not None]
    fault = min(faults, key=lambda f: f.frame) if faults else None
    if fault is None and fsw_status not in (None, 0) and not res.interrupted:
        fault = Fault(f"flight software exited with status {fsw_status}", res.frames_flown,
                      frame_time_s(res.frames_flown), "none")
    if fault is not None:
        s.fault = fault
    s.decide_outcome(run.wiring.max_late_commands(run.scn))
    rtt = np.asarray(port.frame_rtt_ns[:res.frames_flown], dtype=np.float64)
    rtt[rtt < 0] = math.nan
    rec.timing["round_trip_ns"] = rtt
