"""A refused flight software says why and exits non-zero within seconds (links/fsw_link.py,
``SessionRefused``; exit status 5), and the flight software rtsim started that could not get
the run's session is a fault before frame 0 (rt_sim/run/fsw_process.py, ``StartFault``).
Every peer here is on 127.0.0.1, bounded in count and time, and stops by itself."""
from __future__ import annotations

import shlex
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh

from links import auth, wire
from links.messages import Hello, Role
from links.transport import FswLink, PlantLink, SessionRefused
from links.zenoh_config import free_loopback_port, make_config, tcp_endpoint
from rt_sim.run import linked
from rt_sim.run.fsw_process import StartFault
from rt_sim.api import fly_scenario
from rt_sim.run.options import FlyOptions
from rt_sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]


def _fsw(run_id: str, endpoint: str, credential: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "flight_sw", "--run-id", run_id, "--connect",
                           endpoint, "--credential-file", str(credential)],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)


def test_a_wrong_credential_is_told_in_one_line_and_exit_5(tmp_path):
    run_id = "wrongcred"
    cred = auth.RunCredential.create(run_id)
    wrong = tmp_path / "cred"
    auth.write_credentials(wrong, "fsw", "not-the-secret")
    endpoint = tcp_endpoint(free_loopback_port())
    try:
        with PlantLink(run_id, listen=endpoint, credential_file=cred.path) as plant:
            out = _fsw(run_id, endpoint, wrong)
            assert plant.fsw_hello is None
    finally:
        cred.remove()
    assert out.returncode == 5, out
    err = out.stderr.strip()
    assert len(err.splitlines()) == 1, err
    assert "refused" in err and endpoint in err and "wrong credential" in err, err


def test_a_taken_session_is_told_too_and_the_holder_keeps_it():
    run_id = "taken"
    cred = auth.RunCredential.create(run_id)
    endpoint = tcp_endpoint(free_loopback_port())
    user, password = auth.read_credential(cred.path)
    try:
        conf = make_config("plant", listen=[endpoint], credential_file=cred.path,
                           run_id=run_id, max_sessions=1)
        with PlantLink(run_id, config=conf) as plant, \
                FswLink(run_id, connect=endpoint, credential_file=cred.path) as holder:
            holder.hello(timeout_s=10.0)
            out = _fsw(run_id, endpoint, cred.path)
            assert holder.plant_alive and plant.fsw_alive
    finally:
        cred.remove()
    assert out.returncode == 5, out
    assert "another process holds the run's one session" in out.stderr, out.stderr
    assert user == auth.DEFAULT_USER and password


def test_nobody_listening_is_not_a_refusal():
    """The plant may still be compiling: with nothing listening, the wait runs to its timeout
    as a plain HandshakeError, never SessionRefused (the two tests above are refusals)."""
    from links.transport import HandshakeError
    port = free_loopback_port()
    with FswLink("nobody", connect=tcp_endpoint(port)) as fsw:
        with pytest.raises(HandshakeError) as exc:
            fsw.wait_plant(1.0, refused_after_s=0.3)
        assert not isinstance(exc.value, SessionRefused)
        assert "no plant alive" in str(exc.value)


def _first_in(run_id: str, endpoint: str, secret: tuple[str, str], stop: threading.Event,
              said: list) -> None:
    """A same-user process holding the credential that connects before the flight software
    and says hello as one (bounded: 30 s, a hello every 100 ms)."""
    conf = make_config("fsw", connect=[endpoint])
    conf.insert_json5("transport/auth/usrpwd/user", f'"{secret[0]}"')
    conf.insert_json5("transport/auth/usrpwd/password", f'"{secret[1]}"')
    s = zenoh.open(conf)
    token = s.liveliness().declare_token(f"rtsim/{run_id}/alive/fsw")
    deadline = time.monotonic() + 30.0
    try:
        i = 0
        while not stop.is_set() and time.monotonic() < deadline:
            s.put(f"rtsim/{run_id}/control/fsw", wire.encode_hello(
                Hello(role=Role.FSW, software="first-in", run_id=run_id, seq=i)))
            said.append(i)
            i += 1
            time.sleep(0.1)
    finally:
        token.undeclare()
        s.close()


def test_the_fsw_rtsim_started_locked_out_is_a_fault_before_frame_0(monkeypatch):
    """A process with the credential takes the run's one session first; the flight software
    rtsim started (here delayed 4 s) is refused. The run never starts: StartFault, one line
    saying another process holds the session; the CLI makes it exit status 3."""
    run_id = "lockedout"
    port = free_loopback_port()
    stop, said = threading.Event(), []
    create = auth.RunCredential.create.__func__
    peer = []

    def spy_create(cls, rid, user=auth.DEFAULT_USER):
        cred = create(cls, rid, user)
        t = threading.Thread(target=_first_in, daemon=True, args=(
            run_id, tcp_endpoint(port), auth.read_credential(cred.path), stop, said))
        t.start()
        peer.append(t)
        return cred
    monkeypatch.setattr(linked.RunCredential, "create", classmethod(spy_create))
    fsw = f"sh -c {shlex.quote(f'sleep 4; exec {sys.executable} -m flight_sw')}"
    try:
        with pytest.raises(StartFault, match="another process holds the run's session") as exc:
            fly_scenario(load_scenario("nominal", ["run.stop_s=1.0"]),
                       FlyOptions(mode="lockstep", port=port, run_id=run_id, no_record=True,
                                  fsw=fsw))
    finally:
        stop.set()
        for t in peer:
            t.join(40)
    # which comes first depends on the machine's load: the child's refusal (exit 5), or the
    # plant's wait for the child to hold a connection running out
    why = str(exc.value)
    assert "refused its session" in why or "holds no connection to the plant" in why, why
    assert len(why.splitlines()) == 1
    assert said


def test_the_cli_makes_a_fault_before_frame_0_exit_3_in_one_line(monkeypatch, capsys):
    from rt_sim.cli import main as cli

    def locked_out(_scn, _opts):
        raise StartFault("another process holds the run's session: test")
    monkeypatch.setattr(cli, "fly_scenario", locked_out)
    assert cli.main(["fly", "nominal", "--mode", "lockstep", "--no-record"]) == 3
    err = capsys.readouterr().err.strip()
    assert err == "rtsim: fault before frame 0: another process holds the run's session: test"


def test_the_flight_software_does_not_take_forged_plant_frames_silently(capsys):
    """What a client-mode flight software is forwarded behind an open door: a SENSOR seq twice
    (the plant's and a forgery) or an END_OF_RUN naming an earlier frame than one that came.
    The run's end is then exit status 6 with one line, not 0."""
    from types import SimpleNamespace

    import flight_sw.__main__ as fsw_main
    from links.messages import EndOfRun, EndReason
    from links.wire import Decoder

    def link(dup=0, last=99):
        dec = Decoder()
        dec.dropped["duplicate"] = dup
        return SimpleNamespace(decoder=dec, peer_end_of_run=EndOfRun(
            0, 0, Role.PLANT, EndReason.BURNOUT, last, ""))
    assert fsw_main._second_writer_status(link(), 99) == fsw_main.EXIT_OK
    assert capsys.readouterr().err == ""
    assert fsw_main._second_writer_status(link(dup=1), 99) == fsw_main.EXIT_SECOND_WRITER
    assert fsw_main._second_writer_status(link(last=40), 99) == fsw_main.EXIT_SECOND_WRITER
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "1 sensor frame(s) with a seq already taken" in err[0]
    assert "END_OF_RUN naming frame 40 last, after frame 99" in err[1]
