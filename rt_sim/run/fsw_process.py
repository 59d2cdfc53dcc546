"""The flight-software process rtsim starts (and only that one): its command line, its start,
the wait for its hello, its end, and the fault drills that kill or stop it.

The flight software is ``python -m flight_sw`` by default, any command (``--fsw CMD``)
speaking the protocol in links/PROTOCOL.md, or ``--fsw external`` (one already running). It
is told the run id, endpoint, recording id and the path of the run's credential file as
environment variables ``RTSIM_RUN_ID``, ``RTSIM_ENDPOINT``, ``RTSIM_RECORDING_ID``,
``RTSIM_CREDENTIAL_FILE``, and ``{run_id}``, ``{endpoint}``, ``{recording_id}``,
``{credential_file}`` in CMD are replaced by them (the secret itself is only in the file,
mode 0600: never on a command line).
"""
from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
import time

from flight_sw.options import format_assignment
from flight_sw.mission import MISSION_ENV
from links.auth import CREDENTIAL_ENV
from links.messages import FRAME_S
from links.procfs import descendants, inodes_connected_to, socket_inodes
from links.transport import PlantLink
from links.zenoh_config import is_loopback_endpoint, tcp_address
from rt_sim.scenario import Scenario

FSW_START_TIMEOUT_S = 120.0       # hello wait: a fresh numba cache compiles for a while
SESSION_CHECK_S = 10.0            # how long the child may take to be seen holding the session
FSW_REFUSED_STATUS = 5            # python -m flight_sw: the plant took no session of ours


class StartFault(RuntimeError):
    """A fault before frame 0 (the run never started): one line, exit status 3."""


def holds_connection(pid: int, port: int) -> bool | None:
    """Does process ``pid`` (or a descendant) hold a TCP connection to local port ``port``?
    None where this cannot be told (no /proc)."""
    if not os.path.isdir("/proc/self/fd"):
        return None
    inodes = inodes_connected_to(port)
    return bool(inodes) and bool(inodes & socket_inodes(descendants(pid)))


def _loopback_port(endpoint: str) -> int | None:
    addr = tcp_address(endpoint)
    return addr[1] if addr is not None and is_loopback_endpoint(endpoint) else None


def fsw_command(spec: str, scn: Scenario, run_id: str, endpoint: str, recording_id: str,
                realtime: bool = False, record: dict | None = None,
                credential_file: str | None = None,
                mission_file: str | None = None) -> list[str] | None:
    """argv of the flight software to start, or None for ``external``."""
    if spec == "external":
        return None
    if spec == "builtin":
        argv = [sys.executable, "-m", "flight_sw", "--run-id", run_id, "--connect", endpoint,
                "--recording-id", recording_id, "--hello-timeout", f"{FSW_START_TIMEOUT_S:g}"]
        for key, value in sorted(scn.fsw_options().items()):
            argv += ["--set", format_assignment(key, value)]
        if mission_file:
            argv += ["--mission", mission_file]
        if realtime:
            argv.append("--realtime")
        if record and record.get("path"):
            argv += ["--record", str(record["path"])]
        if record and record.get("live_url"):
            argv += ["--live-url", record["live_url"]]
        return argv
    subst = {"run_id": run_id, "endpoint": endpoint, "recording_id": recording_id,
             "credential_file": credential_file or "", "mission_file": mission_file or ""}
    return [part.format(**subst) for part in shlex.split(spec)]


def fsw_environment(run_id: str, endpoint: str, recording_id: str, mode: str,
                    credential_file: str | None = None,
                    mission_file: str | None = None) -> dict[str, str]:
    """The variables a flight software of the run is given (links/PROTOCOL.md section 9):
    in the environment of one rtsim starts, printed for an external one."""
    env = {"RTSIM_RUN_ID": run_id, "RTSIM_ENDPOINT": endpoint,
           "RTSIM_RECORDING_ID": recording_id, "RTSIM_MODE": mode}
    if credential_file is not None:
        env[CREDENTIAL_ENV] = credential_file
    if mission_file is not None:
        env[MISSION_ENV] = mission_file
    return env


def start_fsw(argv: list[str] | None, spec: str, run_id: str, endpoint: str,
              recording_id: str, mode: str, credential_file: str | None = None,
              mission_file: str | None = None) -> subprocess.Popen | None:
    """Start ``argv`` in its own session (None: an external one, nothing to start)."""
    if argv is None:
        return None
    env = dict(os.environ)
    env.pop(CREDENTIAL_ENV, None)           # never another run's
    env.pop(MISSION_ENV, None)
    env.update(fsw_environment(run_id, endpoint, recording_id, mode, credential_file,
                               mission_file))
    try:
        return subprocess.Popen(argv, env=env, start_new_session=True)
    except OSError as exc:
        raise ValueError(f"--fsw {spec!r}: cannot start ({exc.strerror})") from None


def wait_for_fsw(link: PlantLink, proc, spec: str, timeout_s: float = FSW_START_TIMEOUT_S,
                 endpoint: str | None = None) -> None:
    """Until a flight software's hello is accepted and its token seen; one-line ValueError if
    it exits first, is refused, or does not come. With the flight software rtsim started
    (``proc``) on a loopback tcp ``endpoint``, also until that process is seen holding a
    connection to the plant: else (it exits, refused, or never connects) the hello came from
    another process holding the run's session, a StartFault."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if link.wait_for_fsw(0.2) is not None:
            _check_child_holds_session(proc, spec, endpoint)
            return
        if proc is not None and proc.poll() is not None:
            raise ValueError(f"--fsw {spec}: the flight software exited with status "
                             f"{proc.returncode} before its hello")
        if link.refused_hellos:
            raise ValueError("flight software refused: protocol version or run mismatch "
                             f"({link.refused_hellos} hello(s) refused)")
    raise ValueError(f"no flight software hello within {timeout_s:.0f} s")


def _check_child_holds_session(proc, spec: str, endpoint: str | None,
                               timeout_s: float = SESSION_CHECK_S) -> None:
    """The accepted hello is the child's only if the child holds a connection to the plant,
    seen twice 0.25 s apart (a refused attempt's connection lasts milliseconds)."""
    port = _loopback_port(endpoint) if (proc is not None and endpoint) else None
    if port is None:
        return
    deadline = time.monotonic() + timeout_s
    seen = 0
    while time.monotonic() < deadline:
        held = holds_connection(proc.pid, port)
        if held is None:
            return
        seen = seen + 1 if held else 0
        if seen >= 2:
            return
        if proc.poll() is not None:
            why = ("it was refused its session" if proc.returncode == FSW_REFUSED_STATUS
                   else f"it exited with status {proc.returncode}")
            raise StartFault(f"another process holds the run's session: the flight software "
                             f"rtsim started ({spec}) could not get it ({why}); that process "
                             "said hello in its place")
        time.sleep(0.25)
    raise StartFault(f"another process holds the run's session: the flight software rtsim "
                     f"started ({spec}) holds no connection to the plant after "
                     f"{timeout_s:g} s, and a hello came from elsewhere")


def stop_fsw(proc, grace_s: float = 5.0) -> int | None:
    """End the flight software we started (and only it): wait, then TERM, then KILL. Returns
    its exit status (negative: the signal that ended it), None if we started none."""
    if proc is None:
        return None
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
    return proc.returncode


def fault_drill(scn: Scenario, proc):
    """The scenario's fault drill (kill or stop the flight software at a sim time) as a hook
    called with k before each frame, or None."""
    if proc is None:
        return None
    plan = [(int(round(scn[key] / FRAME_S)), sig) for key, sig in
            (("fault.kill_fsw_at_s", signal.SIGKILL), ("fault.stop_fsw_at_s", signal.SIGSTOP))
            if scn[key] > 0.0]
    if not plan:
        return None

    def drill(k: int) -> None:
        for frame, sig in plan:
            if k == frame and proc.poll() is None:
                os.kill(proc.pid, sig)
    return drill
