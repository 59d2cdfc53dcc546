"""The closed door (links/auth.py, PROTOCOL.md section 8): a flight's link takes only the
flight software holding the run's credential, and one session of it.

Every third peer here is on 127.0.0.1, bounded in count and time, and stops by itself.
"""
from __future__ import annotations

import os
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from links import auth
from links.transport import PlantLink
from links.zenoh_config import free_loopback_port, make_config, tcp_endpoint
from rt_sim.run import linked
from rt_sim.run.flight import fly_batch
from rt_sim.api import fly_scenario
from rt_sim.run.options import FlyOptions
from rt_sim.scenario import load_scenario
from tests.links.test_hostile_peer import _frames

ROOT = Path(__file__).resolve().parents[2]
ATTACK_ROUNDS = 20      # a third peer's rounds of frames before the flight's frame loop starts
KEYS = ("sensors", "command", "telemetry", "control/fsw", "control/plant", "alive/fsw",
        "alive/plant")


def _intruder(run_id: str, endpoint: str, credential: tuple[str, str] | None,
              stop: threading.Event, flying: threading.Event, seen: dict,
              attacking: threading.Event | None = None, rounds: int = 400) -> None:
    """A third peer on the plant's endpoint (with ``credential``, or none): subscribes to the
    run's keys, declares the flight software's liveliness token, and puts a CRC-valid frame of
    every type on every key of the run, seqs 0..rounds-1, one round every 10 ms (bounded:
    ``rounds`` rounds, 30 s); sets ``attacking`` after ATTACK_ROUNDS rounds while flying.
    ``seen``: the peers it got and the samples it received while ``flying`` (once the plant's
    frame loop is over, the flight software's session ends and the door opens for the next: a
    new run would have a new credential)."""
    conf = make_config("fsw", connect=[endpoint])
    if credential is not None:
        conf.insert_json5("transport/auth/usrpwd/user", f'"{credential[0]}"')
        conf.insert_json5("transport/auth/usrpwd/password", f'"{credential[1]}"')
    s = zenoh.open(conf)
    seen.update(peers=0, samples=0, rounds=0)

    def on_sample(_sample):
        if flying.is_set():
            seen["samples"] += 1
    subs = [s.declare_subscriber(f"rtsim/{run_id}/**", on_sample,
                                 allowed_origin=zenoh.Locality.REMOTE)]
    token = s.liveliness().declare_token(f"rtsim/{run_id}/alive/fsw")
    deadline = time.monotonic() + 30.0
    try:
        for seq in range(rounds):
            if stop.is_set() or time.monotonic() > deadline:
                break
            if flying.is_set():
                seen["peers"] = max(seen["peers"], len(list(s.info.peers_zid())))
            for t, raw in _frames(seq).items():
                for key in KEYS:
                    s.put(f"rtsim/{run_id}/{key}", raw)
            seen["rounds"] += flying.is_set()
            if attacking is not None and seen["rounds"] >= ATTACK_ROUNDS:
                attacking.set()
            time.sleep(0.01)
    finally:
        token.undeclare()
        for sub in subs:
            sub.undeclare()
        s.close()


@pytest.fixture
def run_hooks(monkeypatch):
    """The run's credential as the plant creates it (and its secret), and an event ``flying``
    set from the handshake's end to the frame loop's end. Where a test sets ``attacking`` to an
    event (_fly_with_intruder does), the frame loop starts once the third peer sets it (or
    after 20 s without): a lockstep flight lasts 0.4 s on a quiet machine, less than a peer
    takes to open its session and try its rounds."""
    got: dict = {"started": threading.Event(), "flying": threading.Event(), "attacking": None}
    create, start_run = auth.RunCredential.create.__func__, PlantLink.start_run
    end_of_run = linked.LinkedSession.end_of_run

    def spy_create(cls, run_id, user=auth.DEFAULT_USER):
        got["credential"] = cred = create(cls, run_id, user)
        got["secret"] = auth.read_credential(cred.path)
        return cred

    def spy_start(self):
        start_run(self)
        got["flying"].set()
        got["started"].set()
        if got["attacking"] is not None:
            got["attacking"].wait(20.0)

    def spy_end(self, *a, **kw):
        got["flying"].clear()
        return end_of_run(self, *a, **kw)
    monkeypatch.setattr(linked.LinkedSession, "end_of_run", spy_end)
    monkeypatch.setattr(linked.RunCredential, "create", classmethod(spy_create))
    monkeypatch.setattr(PlantLink, "start_run", spy_start)
    return got


def _fly_with_intruder(scn, run_id, with_credential: bool, hooks, wrong_password=False):
    port = free_loopback_port()
    stop, seen = threading.Event(), {}
    attacking = hooks["attacking"] = threading.Event()

    def peer():
        if not hooks["started"].wait(120.0):
            return
        cred = None
        if with_credential or wrong_password:
            user, password = hooks["secret"]
            cred = (user, password + "x" if wrong_password else password)
        _intruder(run_id, tcp_endpoint(port), cred, stop, hooks["flying"], seen, attacking)
    t = threading.Thread(target=peer, daemon=True)
    t.start()
    try:
        rec = fly_scenario(scn, FlyOptions(mode="lockstep", port=port, run_id=run_id,
                                         no_record=True))
    finally:
        stop.set()
        t.join(40)
    return rec, seen


@pytest.mark.parametrize("who", ["no credential", "a wrong password", "the credential"])
def test_a_third_peer_gets_no_session_and_changes_nothing(who, run_hooks):
    """Without the credential (or with a wrong password) the plant refuses the session; with
    it, the plant already has its one session (the flight software's). Either way the third
    peer never reaches a key, and the flight is bit-identical to a clean one."""
    scn = load_scenario("nominal")
    clean = fly_batch(scn)
    rec, seen = _fly_with_intruder(scn, f"door{len(who)}", who == "the credential", run_hooks,
                                   wrong_password=who == "a wrong password")
    assert seen.get("rounds", 0) >= ATTACK_ROUNDS, seen     # it did try, while the flight flew
    assert seen["peers"] == 0 and seen["samples"] == 0, seen
    s = rec.summary
    assert s["outcome"] == "ok" and "fault" not in s, (s.get("fault"), dict(s))
    assert not s["dropped_frames"], s["dropped_frames"]  # nothing even reached the decoders
    assert np.array_equal(rec.truth, clean.truth)
    assert np.array_equal(rec.nozzle_cmd, clean.nozzle_cmd)


def test_the_credential_is_private_and_gone_after_the_run(run_hooks):
    scn = load_scenario("nominal", ["run.stop_s=0.5"])
    rec = fly_scenario(scn, FlyOptions(mode="lockstep", no_record=True))
    assert rec.summary["outcome"] == "ok"
    cred = run_hooks["credential"]
    assert not cred.path.exists() and not cred.path.parent.exists()


def test_a_credential_file_is_checked(tmp_path):
    p = tmp_path / "cred"
    with pytest.raises(ValueError, match="No such file"):
        auth.read_credential(p)
    auth.write_credentials(p, "fsw", "s3cret")
    assert stat.S_IMODE(p.stat().st_mode) == 0o600
    assert auth.read_credential(p) == ("fsw", "s3cret")
    p.chmod(0o644)
    with pytest.raises(ValueError, match=r"open to other users \(mode 0644\): chmod 600"):
        auth.read_credential(p)
    p.chmod(0o600)
    p.write_text("just-a-password\n")
    with pytest.raises(ValueError, match="one 'user:password' line"):
        auth.read_credential(p)


def test_the_plants_config_names_the_run_in_its_acl_and_the_users_file_wins(tmp_path):
    cred = auth.RunCredential.create("aclrun")
    try:
        conf = make_config("plant", credential_file=cred.path, run_id="aclrun", max_sessions=1)
        import json
        acl = json.loads(conf.get_json("access_control"))
        assert acl["enabled"] and acl["default_permission"] == "deny"
        assert acl["rules"][0]["key_exprs"] == ["rtsim/aclrun/**"]
        assert acl["subjects"][0]["usernames"] == ["fsw"]
        assert json.loads(conf.get_json("transport/auth/usrpwd/dictionary_file")) == \
            str(cred.path)
        assert json.loads(conf.get_json("transport/unicast/max_sessions")) == 1
        user_file = tmp_path / "z.json5"
        user_file.write_text("{transport: {unicast: {max_sessions: 3}}}")
        conf = make_config("plant", credential_file=cred.path, run_id="aclrun",
                           max_sessions=1, user_config_path=user_file)
        assert json.loads(conf.get_json("transport/unicast/max_sessions")) == 3
    finally:
        cred.remove()


def test_the_flight_software_refuses_a_bad_credential_file_in_one_line(tmp_path):
    p = tmp_path / "cred"
    auth.write_credentials(p)
    p.chmod(0o640)
    out = subprocess.run([sys.executable, "-m", "flight_sw", "--run-id", "x", "--connect",
                          "tcp/127.0.0.1:7", "--credential-file", str(p)],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 2, out
    err = out.stderr.strip()
    assert len(err.splitlines()) == 1 and "open to other users" in err and str(p) in err


def test_fsw_external_says_how_to_hand_over_the_credential_and_that_flies():
    """``--fsw external`` prints the environment of links/PROTOCOL.md section 9 (run id,
    endpoint, recording id, mode, the credential's path) and rtsim's own command; a flight
    software started with that environment alone flies, and the credential is gone after
    the run."""
    import shlex
    port = free_loopback_port()
    plant = subprocess.Popen(
        [sys.executable, "-m", "rt_sim.cli", "fly", "nominal", "--mode", "lockstep",
         "--no-record", "--fsw", "external", "--port", str(port), "--set", "run.stop_s=1.0"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    fsw = None
    try:
        lines: dict[str, str] = {}
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not {"environment", "credential"} <= set(lines):
            line = plant.stdout.readline()
            assert line, "rtsim ended before it printed the environment and the credential"
            if "its environment (links/PROTOCOL.md section 9): " in line:
                lines["environment"] = line
            elif "the run's credential is" in line:
                lines["credential"] = line
        given = dict(kv.split("=", 1) for kv in
                     shlex.split(lines["environment"].split("section 9): ", 1)[1]))
        assert set(given) == {"RTSIM_RUN_ID", "RTSIM_ENDPOINT", "RTSIM_RECORDING_ID",
                              "RTSIM_MODE", "RTSIM_CREDENTIAL_FILE"}, given
        assert given["RTSIM_MODE"] == "lockstep"
        assert given["RTSIM_ENDPOINT"] == f"tcp/127.0.0.1:{port}"
        path = given["RTSIM_CREDENTIAL_FILE"]
        assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
        assert f"RTSIM_CREDENTIAL_FILE={path} python -m flight_sw" in lines["credential"]
        env = {k: v for k, v in os.environ.items() if not k.startswith("RTSIM_")}
        fsw = subprocess.run([sys.executable, "-m", "flight_sw"], cwd=ROOT,
                             env={**env, **given}, timeout=120, capture_output=True, text=True)
        rest, _ = plant.communicate(timeout=120)
        assert plant.returncode == 0, rest
        assert fsw.returncode == 0, fsw.stderr
        assert "outcome                                  ok" in rest
        assert not os.path.exists(path)          # gone with the run
    finally:
        if plant.poll() is None:
            plant.kill()
            plant.wait()


def test_the_credential_alone_decides_who_gets_a_session():
    """Authentication by itself (no session limit here): a peer without the credential, or
    with a wrong password, opens no session with the plant; the flight software's does."""
    run_id = "authonly"
    cred = auth.RunCredential.create(run_id)
    endpoint = tcp_endpoint(free_loopback_port())
    got = []
    try:
        with PlantLink(run_id, listen=endpoint, credential_file=cred.path) as plant:
            sub = plant.session.declare_subscriber(f"rtsim/{run_id}/command",
                                                   lambda s: got.append(s.payload.to_bytes()))
            user, password = auth.read_credential(cred.path)
            for label, creds in (("none", None), ("wrong", (user, password + "x")),
                                 ("right", (user, password))):
                conf = make_config("fsw", connect=[endpoint])
                if creds:
                    conf.insert_json5("transport/auth/usrpwd/user", f'"{creds[0]}"')
                    conf.insert_json5("transport/auth/usrpwd/password", f'"{creds[1]}"')
                s = zenoh.open(conf)
                try:
                    deadline = time.monotonic() + (5.0 if label == "right" else 1.0)
                    while not list(s.info.peers_zid()) and time.monotonic() < deadline:
                        time.sleep(0.05)
                    peers = len(list(s.info.peers_zid()))
                    s.put(f"rtsim/{run_id}/command", label.encode())
                    time.sleep(0.2)
                finally:
                    s.close()
                assert peers == (1 if label == "right" else 0), label
            sub.undeclare()
    finally:
        cred.remove()
    assert got == [b"right"]


@pytest.mark.parametrize("with_credential", [False, True])
def test_a_second_token_neither_masks_the_flight_softwares_death(with_credential, run_hooks):
    """The flight software is killed at 2.0 s while a third peer holds an ``alive/fsw`` token
    of its own (or tries to: the door keeps it out): the plant sees the death at the kill's
    frame, by liveliness, as with no third peer."""
    kill_frame = 200
    scn = load_scenario("nominal", ["fault.kill_fsw_at_s=2.0", "fault.fsw_loss=center",
                                    "run.stop_s=3.0"])
    rec, seen = _fly_with_intruder(scn, f"token{int(with_credential)}", with_credential,
                                   run_hooks)
    fault = rec.summary["fault"]
    assert fault["frame"] == kill_frame and "liveliness" in fault["reason"], fault
    assert rec.summary["outcome"] == "fault"
    # once the flight software is dead its session's place is free, and a peer holding the
    # secret may take it: it is too late to matter, the fault's policy flies every later
    # frame without waiting for a command
    assert seen["peers"] == 0 or with_credential, seen
    assert np.all(rec.nozzle_cmd[kill_frame:] == 0.0)


def test_the_run_names_every_door_guarantee_its_flags_turn_off(tmp_path):
    """linked.door_notes: nothing for the default door; a line for --no-auth, for more than one
    session (--connect), for --fsw external, for a zenoh file's own credentials."""
    from rt_sim.run.linked import door_notes

    def notes(cred=True, user_file=None, **kw):
        opts = FlyOptions(mode="lockstep", **kw)
        conf = make_config("plant", connect=list(opts.connect) or None,
                           user_config_path=user_file, max_sessions=1 + len(opts.connect))
        return door_notes(opts, conf, cred)
    assert notes() == []
    assert [n.split(":")[0] for n in notes(cred=False, auth=False)] == ["--no-auth"]
    both = notes(cred=False, auth=False, connect=("tcp/127.0.0.1:9",))
    assert len(both) == 2 and both[1].startswith("max_sessions 2"), both
    assert notes(fsw="external")[0].startswith("--fsw external")
    f = tmp_path / "z.json5"
    f.write_text('{transport: {auth: {usrpwd: {user: "u", password: "p"}}}}')
    assert "replaces the run's credential" in notes(cred=False, user_file=f)[0]


def test_what_comes_once_the_run_is_over_is_counted_apart(monkeypatch):
    """The one session is free again once the flight software leaves after the plant's
    END_OF_RUN, and a peer holding the credential may join before the plant closes (seen in
    a full suite: 2 hellos and 24 forged frames after frame 4,319 made an ok flight a fault).
    Evidence until the flight software's session closes after the END_OF_RUN counts; after,
    it is counted apart."""
    from types import SimpleNamespace
    from links.link import _Link
    monkeypatch.setattr(_Link, "send_end_of_run", lambda self, *a, **kw: None)
    link = PlantLink.__new__(PlantLink)           # the counters alone, no zenoh session
    link.foreign_hellos = link.forged_plant_frames = link.after_end_evidence = 0
    link._ended = link._over = False
    link._sessions, link._running = {"fsw"}, True
    link.sessions_joined = link.sessions_left = 0

    def session(zid, kind):
        link._on_transport(SimpleNamespace(transport=SimpleNamespace(zid=zid), kind=kind))
    link._on_forged(None)                        # during the flight: evidence
    link.send_end_of_run()
    link._on_forged(None)                        # after the END, the flight software still on
    assert link.second_writer_evidence == 2 and link.after_end_evidence == 0
    session("fsw", zenoh.SampleKind.DELETE)      # it leaves: the run is over
    session("intruder", zenoh.SampleKind.PUT)
    link._on_forged(None)
    link._foreign_hello()
    assert link.second_writer_evidence == 2 and link.after_end_evidence == 2
