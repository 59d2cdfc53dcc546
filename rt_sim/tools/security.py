"""Secure zenoh configurations for a flight computer on another machine.

The link between the plant and a remote flight software is locked three ways, all of them
zenoh 1.10 features set from the configuration (no router, no plugin):

1. **TLS** on the link (``tls/HOST:PORT`` endpoints, ``transport/link/tls/*``): the flight
   software verifies the plant's certificate against the run's CA and the endpoint's host name
   or IP (``verify_name_on_connect``); with **mutual TLS** (``enable_mtls``, the default here)
   the plant also refuses any peer without a client certificate signed by that CA.
2. **User/password** (``transport/auth/usrpwd``): the plant checks the connecting peer against
   its ``dictionary_file`` (``user:password`` lines); the flight software presents ``user`` and
   ``password``. A peer without them, or with a wrong password, never gets a session.
3. **Access control** (``access_control``): default ``deny``; one rule allows every message
   type, in both directions, on ``rtsim/{run_id}/**`` only. On the plant the rule applies to
   the subject "username ``user`` (and, with mTLS, certificate common name ``fsw_cn``)", so an
   authenticated peer is still confined to its run's keys; the flight software carries the same
   rule for any remote, so a plant cannot push it anything else either. Measured in 1.10: a
   remote's subscription wider than the run (``rtsim/**``) receives the run's keys only; a
   wider subscription declared by a side that carries the ACL receives nothing from remote.

Everything is built on :func:`links.zenoh_config.make_config` (so multicast scouting and gossip
stay off, listen/connect endpoints are explicit, low latency and the 3 s lease are the same as
on loopback, and a non-loopback endpoint needs ``allow_remote=True``). The same keys, written
to JSON5 files by :func:`write_config_files` (or ``examples/remote/make_certs.py``), are what
``rtsim ... --zenoh-config plant.json5`` and ``python -m flight_sw ... --zenoh-config fsw.json5``
load.

Files in a ``certs_dir`` (names fixed by :class:`CertPaths`): ``ca.pem`` (the CA certificate,
on both machines), ``ca.key`` (the CA key: keep it off both machines once certificates are
issued), ``plant.pem``/``plant.key`` (the plant's server certificate, SAN = its hosts),
``fsw.pem``/``fsw.key`` (the flight computer's client certificate), ``credentials`` (one
``user:password`` line; the plant's usrpwd dictionary, and where the flight software reads its
password from).
"""
from __future__ import annotations

import ipaddress
import json
import os
import secrets
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import json5
import zenoh

from links.auth import (ACL_MESSAGES, DEFAULT_USER, acl_tree, check_user as _check_user,
                        read_password, run_keys, write_credentials)
from links.transport import check_run_id
from links.zenoh_config import (
    BASE_DEFAULTS,
    DEFAULT_LEASE_MS,
    LOOPBACK_HOST,
    _role_name,
    _split_endpoint,
    is_loopback_endpoint,
    make_config,
)

PLANT_CN = "rtsim-plant"
FSW_CN = "rtsim-fsw"
CA_CN = "rtsim-run-ca"


@dataclass(frozen=True)
class CertPaths:
    """The files of one run's certificate directory."""

    dir: Path

    @property
    def ca_cert(self) -> Path: return self.dir / "ca.pem"
    @property
    def ca_key(self) -> Path: return self.dir / "ca.key"
    @property
    def plant_cert(self) -> Path: return self.dir / "plant.pem"
    @property
    def plant_key(self) -> Path: return self.dir / "plant.key"
    @property
    def fsw_cert(self) -> Path: return self.dir / "fsw.pem"
    @property
    def fsw_key(self) -> Path: return self.dir / "fsw.key"
    @property
    def credentials(self) -> Path: return self.dir / "credentials"


# ---- certificates and credentials ------------------------------------------------------------

def _san_entry(host: str) -> str:
    try:
        ipaddress.ip_address(host)
        return f"IP:{host}"
    except ValueError:
        return f"DNS:{host}"


def _openssl(args: Sequence[str], openssl: str) -> None:
    proc = subprocess.run([openssl, *args], capture_output=True, text=True, timeout=60)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise RuntimeError(f"openssl {args[0]} failed: {last}")


def make_certificates(out_dir: str | os.PathLike, *, plant_hosts: Iterable[str] = (LOOPBACK_HOST,),
                      plant_cn: str = PLANT_CN, fsw_cn: str = FSW_CN, days: int = 30,
                      openssl: str = "openssl", overwrite: bool = False) -> CertPaths:
    """A throwaway CA and two certificates it signs, with the ``openssl`` command line tool
    (EC P-256 keys, PKCS#8 PEM): ``plant.pem`` (server and client use, SAN = ``plant_hosts``,
    IPs as ``IP:``, names as ``DNS:``; the flight software checks the host of its connect
    endpoint against it) and ``fsw.pem`` (SAN ``IP:127.0.0.1``, common name ``fsw_cn``, which
    the plant's ACL matches with mTLS). Keys are written mode 0600. Refuses to overwrite an
    existing CA unless ``overwrite``."""
    if shutil.which(openssl) is None:
        raise RuntimeError(f"{openssl!r} not found (Debian: apt-get install openssl)")
    paths = CertPaths(Path(out_dir))
    paths.dir.mkdir(parents=True, exist_ok=True)
    if paths.ca_cert.exists() and not overwrite:
        raise FileExistsError(f"{paths.ca_cert} exists (pass overwrite=True to replace it)")
    hosts = list(plant_hosts) or [LOOPBACK_HOST]
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    old_umask = os.umask(0o077)
    try:
        _openssl(["req", "-x509", *ec, "-keyout", str(paths.ca_key), "-out", str(paths.ca_cert),
                  "-days", str(days), "-subj", f"/CN={CA_CN}",
                  "-addext", "basicConstraints=critical,CA:TRUE",
                  "-addext", "keyUsage=critical,keyCertSign,cRLSign"], openssl)
        with tempfile.TemporaryDirectory() as tmp:
            for name, cn, cert, key, sans in (
                ("plant", plant_cn, paths.plant_cert, paths.plant_key, hosts),
                ("fsw", fsw_cn, paths.fsw_cert, paths.fsw_key, [LOOPBACK_HOST]),
            ):
                csr = Path(tmp) / f"{name}.csr"
                ext = Path(tmp) / f"{name}.ext"
                ext.write_text(
                    "subjectAltName=" + ",".join(_san_entry(h) for h in sans) + "\n"
                    "basicConstraints=critical,CA:FALSE\n"
                    "keyUsage=critical,digitalSignature\n"
                    "extendedKeyUsage=serverAuth,clientAuth\n")
                _openssl(["req", *ec, "-keyout", str(key), "-out", str(csr),
                          "-subj", f"/CN={cn}"], openssl)
                _openssl(["x509", "-req", "-in", str(csr), "-CA", str(paths.ca_cert),
                          "-CAkey", str(paths.ca_key), "-set_serial",
                          str(secrets.randbits(63)), "-days", str(days),
                          "-out", str(cert), "-extfile", str(ext)], openssl)
    finally:
        os.umask(old_umask)
    for p in (paths.ca_cert, paths.plant_cert, paths.fsw_cert):
        p.chmod(0o644)
    return paths


# ---- configuration trees -----------------------------------------------------------------------

def _check_tls_endpoint(endpoint: str) -> str:
    parts = _split_endpoint(endpoint)
    if parts is None or parts[0] != "tls":
        raise ValueError(f"secure endpoints must be tls/HOST:PORT, not {endpoint!r}")
    return endpoint


def _need(path: Path, what: str) -> str:
    if not path.is_file():
        raise ValueError(f"{what} {str(path)!r} does not exist")
    return str(path)


def secure_tree(role, run_id: str, certs_dir: str | os.PathLike, user: str = DEFAULT_USER,
                password_file: str | os.PathLike | None = None, *, mtls: bool = True,
                fsw_cn: str = FSW_CN, plant_cn: str | None = None,
                password: str | None = None, check_files: bool = True) -> dict:
    """The security keys of one side as a nested dict (``transport/link/tls``,
    ``transport/auth/usrpwd``, ``access_control``, ``transport/link/protocols``), to lay over a
    :func:`make_config` config or write into a JSON5 file.

    Plant: server certificate ``plant.pem``, CA ``ca.pem`` (checks client certificates with
    ``mtls``), usrpwd ``dictionary_file = password_file``; ACL subject ``usernames: [user]``
    plus ``cert_common_names: [fsw_cn]`` with ``mtls``.
    Flight software: CA ``ca.pem`` (checks the plant), client certificate ``fsw.pem`` with
    ``mtls``, usrpwd ``user`` and the password (``password``, or ``user``'s line in
    ``password_file``); ACL subject every remote, or ``cert_common_names: [plant_cn]`` if given.
    ``password_file`` defaults to ``certs_dir/credentials``."""
    name = _role_name(role)
    check_run_id(run_id)
    _check_user(user)
    certs = CertPaths(Path(certs_dir))
    pw_file = Path(password_file) if password_file is not None else certs.credentials
    need = _need if check_files else (lambda p, what: str(p))
    tls: dict = {"root_ca_certificate": need(certs.ca_cert, "CA certificate"),
                 "enable_mtls": bool(mtls), "verify_name_on_connect": True}
    if name == "plant":
        tls["listen_certificate"] = need(certs.plant_cert, "plant certificate")
        tls["listen_private_key"] = need(certs.plant_key, "plant key")
        if check_files:
            read_password(pw_file, user)  # the dictionary must know the ACL's user
        usrpwd = {"dictionary_file": str(pw_file)}
        subject: dict = {"usernames": [user]}
        if mtls:
            subject["cert_common_names"] = [fsw_cn]
    else:
        if mtls:
            tls["connect_certificate"] = need(certs.fsw_cert, "flight-computer certificate")
            tls["connect_private_key"] = need(certs.fsw_key, "flight-computer key")
        if password is None:
            password = read_password(pw_file, user)
        usrpwd = {"user": user, "password": password}
        subject = {"cert_common_names": [plant_cn]} if plant_cn else {}
    return {
        "transport": {
            "link": {"protocols": ["tls"], "tls": tls},
            "auth": {"usrpwd": usrpwd},
        },
        "access_control": acl_tree(run_id, subject),
    }


def _flatten(tree: dict, prefix: str = "") -> list[tuple[str, object]]:
    """Leaves of the nested config as ``("a/b/c", value)``; lists and the ACL section are
    inserted whole."""
    out: list[tuple[str, object]] = []
    for key, value in tree.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and path != "access_control":
            out.extend(_flatten(value, path + "/"))
        else:
            out.append((path, value))
    return out


def apply_tree(conf: zenoh.Config, tree: dict) -> zenoh.Config:
    """Insert every leaf of ``tree`` into ``conf`` (zenoh validates each key as it goes)."""
    for key, value in _flatten(tree):
        conf.insert_json5(key, json.dumps(value))
    return conf


def secure_config(role, run_id: str, endpoint: str, certs_dir: str | os.PathLike,
                  user: str = DEFAULT_USER, password_file: str | os.PathLike | None = None, *,
                  mtls: bool = True, allow_remote: bool = False, fsw_cn: str = FSW_CN,
                  plant_cn: str | None = None, password: str | None = None,
                  lease_ms: int | None = DEFAULT_LEASE_MS, low_latency: bool = True,
                  connect_timeout_s: float | None = None) -> zenoh.Config:
    """A ready ``zenoh.Config`` for one side of a secured link (pass it as ``config=`` to
    :class:`links.transport.PlantLink` / :class:`links.transport.FswLink`).

    ``endpoint`` (``tls/HOST:PORT``): where the plant listens / the flight software connects
    (the other list is empty). Built by :func:`make_config` (scouting and gossip off; loopback
    only unless ``allow_remote``), then :func:`secure_tree` laid over it. For the flight
    software, ``connect_timeout_s`` makes ``zenoh.open`` fail (ZError "Unable to connect")
    when no authenticated session is up in that time, instead of opening a session with no
    peer (zenoh's default for a peer)."""
    name = _role_name(role)
    _check_tls_endpoint(endpoint)
    if name == "plant":
        conf = make_config("plant", listen=[endpoint], connect=[], allow_remote=allow_remote,
                           lease_ms=lease_ms, low_latency=low_latency)
    else:
        conf = make_config("fsw", listen=[], connect=[endpoint], allow_remote=allow_remote,
                           lease_ms=lease_ms, low_latency=low_latency)
        if connect_timeout_s is not None:
            conf.insert_json5("connect/timeout_ms", json.dumps(int(connect_timeout_s * 1000)))
            conf.insert_json5("connect/exit_on_failure", "true")
    return apply_tree(conf, secure_tree(name, run_id, certs_dir, user, password_file, mtls=mtls,
                                        fsw_cn=fsw_cn, plant_cn=plant_cn, password=password))


# ---- JSON5 files for --zenoh-config -----------------------------------------------------------

def file_tree(role, run_id: str, endpoint: str, certs_dir: str | os.PathLike,
              user: str = DEFAULT_USER, password_file: str | os.PathLike | None = None, *,
              mtls: bool = True, fsw_cn: str = FSW_CN, plant_cn: str | None = None,
              password: str | None = None, lease_ms: int = DEFAULT_LEASE_MS,
              check_files: bool = True) -> dict:
    """The whole config file of one side as a nested dict: the same keys
    :func:`make_config` would set (written out, so the file stands on its own) plus
    :func:`secure_tree`."""
    name = _role_name(role)
    _check_tls_endpoint(endpoint)
    tree: dict = {}
    for key, value in {**BASE_DEFAULTS, "transport/link/tx/lease": int(lease_ms)}.items():
        node = tree
        *parents, leaf = key.split("/")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    tree["listen"] = {"endpoints": [endpoint] if name == "plant" else []}
    tree["connect"] = {"endpoints": [] if name == "plant" else [endpoint]}
    sec = secure_tree(name, run_id, certs_dir, user, password_file, mtls=mtls, fsw_cn=fsw_cn,
                      plant_cn=plant_cn, password=password, check_files=check_files)
    tree["transport"]["link"].update(sec["transport"]["link"])
    tree["transport"]["auth"] = sec["transport"]["auth"]
    tree["access_control"] = sec["access_control"]
    return tree


def render_json5(tree: dict, header: str = "") -> str:
    """A JSON5 file: ``//`` header lines, then ``tree`` with unquoted keys and trailing commas
    (the ``json5`` package writes it)."""
    lines = [f"// {line}".rstrip() for line in header.splitlines()]
    body = json5.dumps(tree, indent=2, quote_keys=False, trailing_commas=True)
    return "\n".join(lines + [body, ""])


def write_config_files(out_dir: str | os.PathLike, run_id: str, plant_endpoint: str,
                       certs_dir: str | os.PathLike, user: str = DEFAULT_USER,
                       password_file: str | os.PathLike | None = None, *,
                       fsw_endpoint: str | None = None, fsw_certs_dir: str | None = None,
                       mtls: bool = True, fsw_cn: str = FSW_CN) -> tuple[Path, Path]:
    """Write ``plant.json5`` and ``fsw.json5`` into ``out_dir`` (certificate paths absolute;
    ``fsw.json5`` holds the password, so it is written mode 0600). ``plant_endpoint``: where
    the plant listens (``tls/PLANT_IP:PORT``); ``fsw_endpoint``: where the flight computer
    connects (the same by default; it must name a host in the plant certificate's SAN).
    ``fsw_certs_dir``: where ``ca.pem``, ``fsw.pem`` and ``fsw.key`` will be on the flight
    computer (default: ``certs_dir``, right for a trial on one machine)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    certs = Path(certs_dir).resolve()
    pw = Path(password_file).resolve() if password_file is not None else None
    fsw_endpoint = fsw_endpoint or plant_endpoint
    password = read_password(pw or CertPaths(certs).credentials, user)
    plant_path, fsw_path = out / "plant.json5", out / "fsw.json5"
    remote = ("" if is_loopback_endpoint(plant_endpoint) and is_loopback_endpoint(fsw_endpoint)
              else " --allow-remote")
    plant_path.write_text(render_json5(
        file_tree("plant", run_id, plant_endpoint, certs, user, pw, mtls=mtls, fsw_cn=fsw_cn),
        f"rtsim plant, run {run_id!r}: listens on {plant_endpoint}, TLS"
        f"{' (mutual)' if mtls else ''} + user/password, ACL rtsim/{run_id}/** only.\n"
        f"rtsim fly SCENARIO --run-id {run_id} --mode realtime --fsw external "
        f"--listen {plant_endpoint}{remote} --zenoh-config {plant_path.name}"),
        encoding="utf-8")
    text = render_json5(
        file_tree("fsw", run_id, fsw_endpoint, fsw_certs_dir or certs, user, mtls=mtls,
                  password=password, check_files=fsw_certs_dir is None),
        f"rtsim flight software, run {run_id!r}: connects to {fsw_endpoint}. Holds the "
        f"password: keep it 0600.\npython -m flight_sw --run-id {run_id} --connect "
        f"{fsw_endpoint}{remote} --zenoh-config {fsw_path.name}")
    fd = os.open(fsw_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(text)
    return plant_path, fsw_path


__all__ = [
    "ACL_MESSAGES", "CertPaths", "DEFAULT_USER", "FSW_CN", "PLANT_CN", "acl_tree", "apply_tree",
    "file_tree", "make_certificates", "read_password", "render_json5", "run_keys",
    "secure_config", "secure_tree", "write_config_files", "write_credentials",
]
