"""The closed door: TLS / mutual TLS + user/password + access control (rt_sim/tools/security.py).

Loopback only (tls/127.0.0.1:PORT on fresh free ports), certificates generated into tmp dirs at
test time with the openssl command line tool, every wait bounded, every session closed.
"""
from __future__ import annotations

import functools
import json
import shutil
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import poll_until
import zenoh

import json5
from rt_sim.tools import security as sec
from links.transport import FswLink, PlantLink
from links.zenoh_config import describe, free_loopback_port, make_config
from links.messages import ImuFrame, NavFrame, NozzleCommand, SensorFrame


@pytest.fixture(scope="module", autouse=True)
def _openssl(require):
    """Before any certificate is made: without openssl skip here, fail under CI=true."""
    require(shutil.which("openssl") is not None, "needs the openssl command line tool (not on PATH)")


ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "remote"
RUN = "sec-run"
OTHER = "other-run"
WAIT = 3.0           # bound on any wait for something that should happen
QUIET = 0.5          # how long we listen for something that must not happen
JOIN_TIMEOUT_S = 1.0  # connect timeout of a peer that must not get in
REMOTE = zenoh.Locality.REMOTE


# ---- fixtures ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    """The run's CA, certificates and credentials."""
    d = tmp_path_factory.mktemp("pki")
    certs = sec.make_certificates(d)
    sec.write_credentials(certs.credentials, "fsw", "correct-horse")
    return certs


@pytest.fixture(scope="module")
def rogue(tmp_path_factory):
    """Another CA (same names, same password): what an impostor could make on its own."""
    d = tmp_path_factory.mktemp("rogue")
    certs = sec.make_certificates(d)
    sec.write_credentials(certs.credentials, "fsw", "correct-horse")
    return certs


@pytest.fixture
def endpoint():
    return f"tls/127.0.0.1:{free_loopback_port()}"


@pytest.fixture
def sessions():
    """open(conf) -> session; every session is closed at the end, in reverse order."""
    opened: list[zenoh.Session] = []

    def open_(conf):
        s = zenoh.open(conf)
        opened.append(s)
        return s

    yield open_
    for s in reversed(opened):
        s.close()


def frame(k: int) -> SensorFrame:
    t = k * 10_000_000
    return SensorFrame(k, ImuFrame(t, (0.1, -32.174, 0.0), (1e-6, 0.0, 0.0), 0.0, 0.0),
                       NavFrame(t, (0.0, 0.0, 1000.0), (10.0, 0.0, 300.0), 1000.0,
                                (1.0, 0.0, 0.0, 0.0)))


wait_until = functools.partial(poll_until, timeout=WAIT)


def fsw_conf(certs, endpoint, mutate=None, *, mtls=True, timeout_s=None):
    """A flight-software config from secure_tree, with ``mutate(tree)`` applied first."""
    conf = make_config("fsw", listen=[], connect=[endpoint])
    if timeout_s is not None:
        conf.insert_json5("connect/timeout_ms", json.dumps(int(timeout_s * 1000)))
        conf.insert_json5("connect/exit_on_failure", "true")
    tree = sec.secure_tree("fsw", RUN, certs.dir, "fsw", mtls=mtls)
    if mutate is not None:
        mutate(tree)
    return sec.apply_tree(conf, tree)


def counter(session, key):
    """Declare a remote-only subscriber on ``key``; returns the list its payloads go to."""
    got: list[str] = []
    session.declare_subscriber(key, lambda s: got.append(str(s.key_expr)), allowed_origin=REMOTE)
    return got


# ---- certificates and configs ----------------------------------------------------------------

def test_certificates(pki):
    for cert, cn in ((pki.plant_cert, sec.PLANT_CN), (pki.fsw_cert, sec.FSW_CN)):
        text = subprocess.run(["openssl", "x509", "-in", str(cert), "-noout", "-subject",
                               "-ext", "subjectAltName"], capture_output=True, text=True,
                              check=True).stdout
        assert "IP Address:127.0.0.1" in text and cn in text
        subprocess.run(["openssl", "verify", "-CAfile", str(pki.ca_cert), str(cert)],
                       capture_output=True, check=True)
    for key in (pki.ca_key, pki.plant_key, pki.fsw_key, pki.credentials):
        assert stat.S_IMODE(key.stat().st_mode) == 0o600, key
    with pytest.raises(FileExistsError):
        sec.make_certificates(pki.dir)
    assert sec.read_password(pki.credentials, "fsw") == "correct-horse"
    with pytest.raises(ValueError, match="nobody"):
        sec.read_password(pki.credentials, "nobody")


def test_secure_configs_keep_the_defaults(pki, endpoint):
    p = sec.secure_config("plant", RUN, endpoint, pki.dir)
    f = sec.secure_config("fsw", RUN, endpoint, pki.dir)
    for conf in (p, f):
        d = describe(conf)
        assert d["scouting/multicast/enabled"] is False
        assert d["scouting/gossip/enabled"] is False
        assert d["transport/unicast/lowlatency"] is True
        assert json.loads(conf.get_json("access_control/enabled")) is True
        assert json.loads(conf.get_json("access_control/default_permission")) == "deny"
        assert json.loads(conf.get_json("transport/link/protocols")) == ["tls"]
        assert json.loads(conf.get_json("transport/link/tls/enable_mtls")) is True
    assert describe(p)["listen/endpoints"] == [endpoint] and describe(p)["connect/endpoints"] == []
    assert describe(f)["listen/endpoints"] == [] and describe(f)["connect/endpoints"] == [endpoint]
    assert json.loads(p.get_json("transport/auth/usrpwd/dictionary_file")) == str(pki.credentials)
    assert json.loads(f.get_json("transport/auth/usrpwd/user")) == "fsw"
    rules = json.loads(p.get_json("access_control/rules"))
    assert rules[0]["key_exprs"] == [f"rtsim/{RUN}/**"]
    assert json.loads(p.get_json("access_control/subjects"))[0]["usernames"] == ["fsw"]

    with pytest.raises(ValueError, match="tls/"):
        sec.secure_config("plant", RUN, endpoint.replace("tls/", "tcp/"), pki.dir)
    with pytest.raises(ValueError, match="192.0.2.5"):
        sec.secure_config("fsw", RUN, "tls/192.0.2.5:7447", pki.dir)
    sec.secure_config("fsw", RUN, "tls/192.0.2.5:7447", pki.dir, allow_remote=True)  # not opened
    with pytest.raises(ValueError, match="run_id"):
        sec.secure_config("plant", "a/b", endpoint, pki.dir)
    with pytest.raises(ValueError, match="does not exist"):
        sec.secure_config("plant", RUN, endpoint, pki.dir / "missing")
    with pytest.raises(ValueError, match="nobody"):
        sec.secure_config("fsw", RUN, endpoint, pki.dir, user="nobody")


# ---- who gets in ------------------------------------------------------------------------------

def test_peer_with_credentials_joins_and_round_trips(pki, endpoint):
    with PlantLink(RUN, config=sec.secure_config("plant", RUN, endpoint, pki.dir)) as plant, \
            FswLink(RUN, config=sec.secure_config("fsw", RUN, endpoint, pki.dir,
                                                  connect_timeout_s=WAIT)) as fsw:
        assert fsw.hello(timeout_s=WAIT).status == 1
        assert plant.wait_for_fsw(WAIT) is not None
        plant.publish_sensor(frame(1))
        got = fsw.recv_sensor(WAIT)
        assert got is not None and got.seq == 1
        fsw.send_command(NozzleCommand(1, got.imu.t_ns, 0.01, -0.02))
        cmd = plant.recv_command(WAIT)
        assert cmd is not None and cmd.seq == 1 and cmd.pitch_rad == 0.01


def _drop_password(t):
    del t["transport"]["auth"]


def _wrong_password(t):
    t["transport"]["auth"]["usrpwd"]["password"] = "wrong"


def _wrong_user(t):
    t["transport"]["auth"]["usrpwd"]["user"] = "intruder"


def _no_client_cert(t):
    """Right password, trusts the right CA, but no client certificate (and not asking for
    mTLS itself, so only the plant can be the one refusing)."""
    tls = t["transport"]["link"]["tls"]
    del tls["connect_certificate"], tls["connect_private_key"]
    tls["enable_mtls"] = False


def _rogue_client_cert(rogue):
    """Right password, trusts the right CA (it is public), client certificate from another CA
    (same common name)."""
    def mutate(t):
        tls = t["transport"]["link"]["tls"]
        tls["connect_certificate"] = str(rogue.fsw_cert)
        tls["connect_private_key"] = str(rogue.fsw_key)
    return mutate


OUTSIDERS = {
    "no password": lambda rogue: _drop_password,
    "wrong password": lambda rogue: _wrong_password,
    "wrong user": lambda rogue: _wrong_user,
    "no client certificate": lambda rogue: _no_client_cert,
    "client certificate from another CA": _rogue_client_cert,
}


@pytest.mark.parametrize("case", list(OUTSIDERS))
def test_peer_without_credentials_cannot_join(case, pki, rogue, endpoint, sessions):
    mutate, certs = OUTSIDERS[case](rogue), pki
    plant = sessions(sec.secure_config("plant", RUN, endpoint, pki.dir))
    # With a connect timeout, opening fails outright ...
    with pytest.raises(zenoh.ZError, match="Unable to connect"):
        zenoh.open(fsw_conf(certs, endpoint, mutate, timeout_s=JOIN_TIMEOUT_S))
    # ... and with zenoh's default (a peer opens anyway) it is alone and hears nothing.
    outsider = sessions(fsw_conf(certs, endpoint, mutate))
    got = counter(outsider, f"rtsim/{RUN}/sensors")
    deadline = time.monotonic() + QUIET
    while time.monotonic() < deadline:
        plant.put(f"rtsim/{RUN}/sensors", b"frame")
        time.sleep(0.02)
    assert got == [] and list(outsider.info.peers_zid()) == []
    assert list(plant.info.peers_zid()) == []


def test_plant_from_another_ca_is_refused(pki, rogue, endpoint, sessions):
    """The flight computer does not talk to an impostor plant (certificate not from its CA)."""
    sessions(sec.secure_config("plant", RUN, endpoint, rogue.dir))
    with pytest.raises(zenoh.ZError, match="Unable to connect"):
        zenoh.open(sec.secure_config("fsw", RUN, endpoint, pki.dir,
                                     connect_timeout_s=JOIN_TIMEOUT_S))


def test_plaintext_peer_cannot_join(pki, endpoint, sessions):
    sessions(sec.secure_config("plant", RUN, endpoint, pki.dir))
    conf = make_config("fsw", connect=[endpoint.replace("tls/", "tcp/")])
    conf.insert_json5("transport/auth/usrpwd", json.dumps(
        {"user": "fsw", "password": "correct-horse"}))
    conf.insert_json5("connect/timeout_ms", json.dumps(int(JOIN_TIMEOUT_S * 1000)))
    conf.insert_json5("connect/exit_on_failure", "true")
    with pytest.raises(zenoh.ZError, match="Unable to connect"):
        zenoh.open(conf)


def test_tls_and_password_without_mtls(pki, endpoint, sessions):
    """The lighter setup (server certificate + password, no client certificate) lets the
    right password in and keeps a wrong one out."""
    plant = sessions(sec.secure_config("plant", RUN, endpoint, pki.dir, mtls=False))
    with pytest.raises(zenoh.ZError):
        zenoh.open(fsw_conf(pki, endpoint, _wrong_password, mtls=False,
                            timeout_s=JOIN_TIMEOUT_S))
    fsw = sessions(fsw_conf(pki, endpoint, mtls=False, timeout_s=WAIT))
    got = counter(fsw, f"rtsim/{RUN}/sensors")
    assert wait_until(lambda: (plant.put(f"rtsim/{RUN}/sensors", b"x"), got)[1])


# ---- what an authenticated peer may touch ---------------------------------------------------

def _unconfined(t):
    """Right credentials, but the peer's own ACL removed (a hostile or edited config)."""
    t["access_control"]["enabled"] = False


def test_acl_confines_an_authenticated_peer_to_its_run(pki, endpoint, sessions):
    plant = sessions(sec.secure_config("plant", RUN, endpoint, pki.dir))
    peer = sessions(fsw_conf(pki, endpoint, _unconfined, timeout_s=WAIT))
    plant_own = counter(plant, f"rtsim/{RUN}/command")
    plant_other = counter(plant, f"rtsim/{OTHER}/command")
    peer_own = counter(peer, f"rtsim/{RUN}/sensors")
    peer_other = counter(peer, f"rtsim/{OTHER}/sensors")
    peer_wide = counter(peer, "rtsim/**")

    def exchange():
        for key in (f"rtsim/{RUN}/sensors", f"rtsim/{OTHER}/sensors"):
            plant.put(key, b"s")
        for key in (f"rtsim/{OTHER}/command", f"rtsim/{OTHER}/control/fsw",
                    f"rtsim/{RUN}/command"):
            peer.put(key, b"c")
        return plant_own and peer_own

    assert wait_until(exchange)        # the run's own keys flow both ways ...
    deadline = time.monotonic() + QUIET
    while time.monotonic() < deadline:
        exchange()
        time.sleep(0.02)
    assert plant_other == [] and peer_other == []   # ... another run's keys do not
    assert peer_wide and set(peer_wide) == {f"rtsim/{RUN}/sensors"}


def test_flight_software_acl_confines_the_plant_side(pki, endpoint, sessions):
    """The flight computer's own ACL: even a plant without one cannot reach other keys."""
    plant = sessions(sec.apply_tree(
        make_config("plant", listen=[endpoint]),
        {**sec.secure_tree("plant", RUN, pki.dir), "access_control": {"enabled": False}}))
    fsw = sessions(sec.secure_config("fsw", RUN, endpoint, pki.dir, connect_timeout_s=WAIT))
    own = counter(fsw, f"rtsim/{RUN}/sensors")
    other = counter(fsw, f"rtsim/{OTHER}/sensors")
    plant_other = counter(plant, f"rtsim/{OTHER}/command")

    def exchange():
        plant.put(f"rtsim/{RUN}/sensors", b"s")
        plant.put(f"rtsim/{OTHER}/sensors", b"s")
        fsw.put(f"rtsim/{OTHER}/command", b"c")
        return own

    assert wait_until(exchange)
    deadline = time.monotonic() + QUIET
    while time.monotonic() < deadline:
        exchange()
        time.sleep(0.02)
    assert other == [] and plant_other == []


# ---- the files a user passes with --zenoh-config --------------------------------------------

def test_make_certs_script_files_round_trip(tmp_path):
    """examples/remote/make_certs.py output, loaded the way rtsim and flight_sw load it."""
    port = free_loopback_port()
    out = tmp_path / "bundle"
    proc = subprocess.run([sys.executable, str(EXAMPLES / "make_certs.py"), str(out),
                           "--run-id", RUN, "--port", str(port)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert stat.S_IMODE((out / "fsw.json5").stat().st_mode) == 0o600
    plant_conf = make_config("plant", user_config_path=out / "plant.json5")
    fsw_conf_ = make_config("fsw", user_config_path=out / "fsw.json5")
    for conf in (plant_conf, fsw_conf_):
        assert describe(conf)["scouting/multicast/enabled"] is False
        assert describe(conf)["scouting/gossip/enabled"] is False
    assert describe(plant_conf)["listen/endpoints"] == [f"tls/127.0.0.1:{port}"]
    with PlantLink(RUN, config=plant_conf) as plant, FswLink(RUN, config=fsw_conf_) as fsw:
        assert fsw.hello(timeout_s=WAIT).status == 1
        plant.publish_sensor(frame(3))
        got = fsw.recv_sensor(WAIT)
        assert got is not None and got.seq == 3
        check = subprocess.run([sys.executable, str(EXAMPLES / "check_link.py"), "--run-id", RUN,
                                "--zenoh-config", str(out / "fsw.json5"), "--timeout", "3"],
                               capture_output=True, text=True, timeout=30)
        assert check.returncode == 0, check.stderr
        assert "OK" in check.stdout


@pytest.mark.parametrize("role", ["plant", "fsw"])
def test_example_files_match_the_helpers(role):
    """examples/remote/*.json5 (annotated, for reading) say what the helpers generate."""
    path = EXAMPLES / f"{role}.json5"
    tree = json5.loads(path.read_text(encoding="utf-8"))
    want = sec.file_tree(role, "bench1", "tls/192.0.2.10:7447", "certs",
                         password="CHANGE-ME" if role == "fsw" else None, check_files=False)
    assert tree == want
    conf = make_config(role, user_config_path=path, allow_remote=True)   # zenoh accepts it
    assert describe(conf)["scouting/multicast/enabled"] is False
    with pytest.raises(ValueError, match="192.0.2.10"):
        make_config(role, user_config_path=path)                         # needs --allow-remote
