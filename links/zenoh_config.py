"""THE one place that builds zenoh configurations for rtsim.

Defaults (every one of them can be overridden by a user JSON5 file that sets the key
explicitly; zenoh's own defaults are never relied upon):

* ``mode: "peer"``; no router is needed, the plant listens, the flight software connects;
* multicast scouting and gossip OFF (zenoh defaults both to on);
* explicit listen endpoints: the plant ``[tcp/127.0.0.1:7447]`` unless told otherwise, the
  flight software ``[]`` (a peer with no listen list would listen on every interface);
* explicit connect endpoints (the flight software ``[tcp/127.0.0.1:7447]`` by default);
* ``transport/unicast/lowlatency: true`` with ``transport/unicast/qos/enabled: false`` (both
  sides must agree, which is why only this module builds configs);
* ``transport/link/tx/lease: 3000`` ms, so a hung peer is noticed within 3 s (10 s by
  default);
* the flight software retries its connection every 0.1-0.5 s (``connect/retry``; zenoh's
  own backoff of 1-4 s cost seconds at every start, the flight software being ready first);
* with a run's credential file (links/auth.py): the plant's user/password dictionary and the
  ACL confining that user to the run's keys, the flight software's user and password; with
  ``max_sessions``, the number of remote sessions the plant accepts.

Precedence for every key: an explicit argument of :func:`make_config` > the user file > the
defaults above. Every endpoint in the final config (listen and connect, from arguments or the
file) must be a loopback one unless ``allow_remote=True``.
"""
from __future__ import annotations

import ipaddress
import json
import os
import socket
from typing import Iterable, Sequence

import zenoh

import json5

from links.auth import fsw_auth_tree, plant_auth_tree, read_credential

LOOPBACK_HOST = "127.0.0.1"
DEFAULT_PORT = 7447
DEFAULT_ENDPOINT = f"tcp/{LOOPBACK_HOST}:{DEFAULT_PORT}"
DEFAULT_LEASE_MS = 3000           # a hung peer seen within 3 s; a 1 s lease dropped starved sessions under load
ROLES = ("plant", "fsw")

CONNECT_RETRY = {"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 1.5}

# Keys this module always decides (unless a user file sets them explicitly).
BASE_DEFAULTS: dict[str, object] = {
    "mode": "peer",
    "scouting/multicast/enabled": False,
    "scouting/gossip/enabled": False,
    "transport/unicast/lowlatency": True,
    "transport/unicast/qos/enabled": False,
}

_IP_PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws")
_LOCAL_PROTOCOLS = ("unixsock-stream", "unixpipe", "vsock")


def tcp_endpoint(port: int, host: str = LOOPBACK_HOST) -> str:
    """``tcp/127.0.0.1:PORT``."""
    if ":" in host and not host.startswith("["):
        host = f"[{host}]"
    return f"tcp/{host}:{int(port)}"


def free_loopback_port() -> int:
    """A TCP port free on 127.0.0.1 right now (the OS picks it; tiny race until it is used)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK_HOST, 0))
        return s.getsockname()[1]


def _split_endpoint(endpoint: str) -> tuple[str, str, str] | None:
    """``proto/host:port[?config][#metadata]`` -> (proto, host, port), or None if malformed."""
    if not isinstance(endpoint, str) or "/" not in endpoint:
        return None
    proto, _, rest = endpoint.partition("/")
    rest = rest.split("#", 1)[0].split("?", 1)[0]
    if proto in _LOCAL_PROTOCOLS:
        return proto, rest, ""
    host, sep, port = rest.rpartition(":")
    if not sep or not host:
        return None
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    return proto, host, port


def tcp_address(endpoint: str) -> tuple[str, int] | None:
    """(host, port) of a ``tcp/HOST:PORT`` endpoint, None for any other."""
    parts = _split_endpoint(endpoint)
    if parts is None or parts[0] != "tcp" or not parts[2].isdigit():
        return None
    return parts[1], int(parts[2])


def is_loopback_endpoint(endpoint: str) -> bool:
    """True if the zenoh endpoint only reaches this machine: an IP endpoint on a loopback
    address (127.0.0.0/8, ::1, ``localhost``) with a numeric port, or a local-only transport
    (unix socket). Wildcards (all interfaces) and every other address are False."""
    parts = _split_endpoint(endpoint)
    if parts is None:
        return False
    proto, host, port = parts
    if proto in _LOCAL_PROTOCOLS:
        return bool(host)
    if proto not in _IP_PROTOCOLS:
        return False
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        return False
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_endpoints(endpoints: Iterable[str], what: str, allow_remote: bool = False) -> None:
    """Raise ValueError (one line, naming the endpoint) for a non-loopback endpoint."""
    for ep in endpoints:
        if not isinstance(ep, str):
            raise ValueError(f"{what} endpoint {ep!r} is not a string")
        if not allow_remote and not is_loopback_endpoint(ep):
            raise ValueError(
                f"refusing non-loopback zenoh {what} endpoint {ep!r} (pass allow_remote=True)"
            )


def _as_list(value, name: str) -> list[str]:
    if value is None:
        return []
    if isinstance(value, str):
        return [value]
    if isinstance(value, Sequence):
        return [str(v) for v in value]
    raise ValueError(f"{name} must be an endpoint string or a list of them, not {value!r}")


def _effective_endpoints(conf: zenoh.Config, key: str) -> list[str]:
    """All endpoints under ``key`` (a list, or a per-mode dict of lists)."""
    raw = json.loads(conf.get_json(key))
    if raw is None:
        return []
    if isinstance(raw, dict):
        out: list[str] = []
        for v in raw.values():
            out.extend(v or [])
        return out
    return list(raw)


def _role_name(role) -> str:
    name = getattr(role, "name", role)
    name = str(name).lower()
    if name not in ROLES:
        raise ValueError(f"role must be one of {ROLES}, not {role!r}")
    return name


def _has_path(tree, path: str) -> bool:
    """True if ``tree`` (nested dicts) has the slash-separated ``path``, e.g.
    ``"scouting/multicast/enabled"``: the user's file decided that key."""
    node = tree
    for part in path.split("/"):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def make_config(
    role,
    listen: str | Sequence[str] | None = None,
    connect: str | Sequence[str] | None = None,
    user_config_path: str | os.PathLike | None = None,
    *,
    allow_remote: bool = False,
    lease_ms: int | None = DEFAULT_LEASE_MS,
    low_latency: bool = True,
    credential_file: str | os.PathLike | None = None,
    run_id: str | None = None,
    max_sessions: int | None = None,
) -> zenoh.Config:
    """Build the zenoh config of one side of the link.

    ``role``: ``"plant"`` (listens; default ``listen=[tcp/127.0.0.1:7447]``, ``connect=[]``) or
    ``"fsw"`` (connects; default ``listen=[]``, ``connect=[tcp/127.0.0.1:7447]``).
    ``user_config_path``: a zenoh JSON5 file (``zenoh.Config.from_file``); keys it sets win over
    the defaults, explicit ``listen``/``connect`` arguments win over it. ``lease_ms=None`` keeps
    zenoh's lease (or the file's). ``credential_file`` (links/auth.py; the plant also needs
    ``run_id`` for its ACL): authenticate with it. ``max_sessions``: the most remote sessions
    this side accepts. Raises ValueError for a non-loopback endpoint unless ``allow_remote``,
    for a file that does not parse, and for a credential file that cannot be used.
    """
    name = _role_name(role)
    explicit_tree: dict = {}
    if user_config_path is not None:
        path = os.fspath(user_config_path)
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        try:
            conf = zenoh.Config.from_file(path)
        except Exception as exc:  # zenoh.ZError
            raise ValueError(f"zenoh config {path!r} does not load: {exc}") from None
        try:
            explicit_tree = json5.loads(text)
        except ValueError as exc:
            raise ValueError(f"zenoh config {path!r}: {exc}") from None
        if not isinstance(explicit_tree, dict):
            raise ValueError(f"zenoh config {path!r} is not a JSON5 object")
    else:
        conf = zenoh.Config()

    def set_default(key: str, value) -> None:
        if not _has_path(explicit_tree, key):
            conf.insert_json5(key, json.dumps(value))

    defaults = dict(BASE_DEFAULTS)
    if not low_latency:
        defaults["transport/unicast/lowlatency"] = False
        defaults["transport/unicast/qos/enabled"] = True
    if lease_ms is not None:
        defaults["transport/link/tx/lease"] = int(lease_ms)
    if credential_file is not None:
        if name == "plant":
            if run_id is None:
                raise ValueError("a plant's credential needs the run id (its ACL names the run)")
            user, _ = read_credential(credential_file)
            defaults.update(plant_auth_tree(run_id, os.path.abspath(credential_file), user))
        else:
            defaults.update(fsw_auth_tree(credential_file))
    if max_sessions is not None:
        defaults["transport/unicast/max_sessions"] = int(max_sessions)
    for key, value in defaults.items():
        set_default(key, value)

    if name == "plant":
        default_listen, default_connect = [DEFAULT_ENDPOINT], []
    else:
        default_listen, default_connect = [], [DEFAULT_ENDPOINT]
        # The flight software may be ready before the plant listens (rtsim's plant compiles
        # its kernels after starting it): retry every 0.1-0.5 s, not zenoh's 1-4 s backoff.
        set_default("connect/retry", CONNECT_RETRY)
    for key, arg, default in (
        ("listen/endpoints", listen, default_listen),
        ("connect/endpoints", connect, default_connect),
    ):
        if arg is not None:
            conf.insert_json5(key, json.dumps(_as_list(arg, key)))
        else:
            set_default(key, default)

    check_endpoints(_effective_endpoints(conf, "listen/endpoints"), "listen", allow_remote)
    check_endpoints(_effective_endpoints(conf, "connect/endpoints"), "connect", allow_remote)
    return conf


def file_sets(user_config_path: str | os.PathLike | None, key: str) -> bool:
    """True if the user's zenoh JSON5 file sets ``key`` (slash-separated), e.g. its own
    ``transport/auth/usrpwd`` for a remote flight computer."""
    if user_config_path is None:
        return False
    try:
        with open(os.fspath(user_config_path), encoding="utf-8") as fh:
            tree = json5.loads(fh.read())
    except (OSError, ValueError):
        return False                     # make_config says what is wrong with it
    return _has_path(tree, key)


def describe(conf: zenoh.Config) -> dict:
    """The keys this module cares about, as a dict (for logs and tests)."""
    keys = ("mode", "scouting/multicast/enabled", "scouting/gossip/enabled",
            "listen/endpoints", "connect/endpoints", "transport/unicast/lowlatency",
            "transport/unicast/qos/enabled", "transport/link/tx/lease",
            "transport/unicast/max_sessions")
    return {k: json.loads(conf.get_json(k)) for k in keys}


__all__ = [
    "LOOPBACK_HOST", "DEFAULT_PORT", "DEFAULT_ENDPOINT", "DEFAULT_LEASE_MS", "BASE_DEFAULTS",
    "make_config", "is_loopback_endpoint", "check_endpoints", "free_loopback_port",
    "tcp_endpoint", "tcp_address", "describe", "file_sets",
]
