"""The flight software's end of the link, :class:`FswLink`, and its :class:`HandshakeError`
(import them through :mod:`links.transport`)."""
from __future__ import annotations

import collections
import json
import socket
import time
from dataclasses import dataclass
from typing import Callable

import zenoh

from links import wire
from links.link import EndConfig, _Link, _settings
from links.messages import FswTelemetry, Hello, HelloStatus, NozzleCommand, Role, SensorFrame
from links.wire import MsgType
from links.zenoh_config import make_config, tcp_address


class HandshakeError(RuntimeError):
    """The plant refused the hello, or did not answer in time. ``reply`` is the plant's
    answer (None on a timeout)."""

    def __init__(self, message: str, reply: Hello | None = None):
        super().__init__(message)
        self.reply = reply


class SessionRefused(HandshakeError):
    """The plant's endpoint accepts TCP connections, but zenoh opened no session with us:
    a wrong credential, or the run's one session is held by another process."""


# the plant listens but no session opens for this long: refused (zenoh retries the connection
# every 0.1-0.5 s, so a plant that listens and would take us does within half a second)
REFUSED_AFTER_S = 3.0


def _tcp_addresses(conf: zenoh.Config) -> list[tuple[str, int]]:
    """(host, port) of the config's tcp connect endpoints."""
    try:
        raw = json.loads(conf.get_json("connect/endpoints"))
    except Exception:
        return []
    eps = [e for v in raw.values() for e in (v or [])] if isinstance(raw, dict) else raw or []
    return [a for a in map(tcp_address, map(str, eps)) if a is not None]


def _listening(addr: tuple[str, int]) -> bool:
    try:
        with socket.create_connection(addr, timeout=0.2):
            return True
    except OSError:
        return False


@dataclass(frozen=True)
class FswLinkConfig(EndConfig):
    """How the flight software's end opens and receives (``FswLink``'s docstring says what
    each does)."""

    connect: str | list[str] | None = None
    software: str = "rtsim-fsw"
    expect_frame_period_ns: int = 0
    expect_command_delay_ns: int = 0
    on_plant_lost: Callable[[], None] | None = None
    on_plant_alive: Callable[[], None] | None = None
    sensor_capacity: int = 256
    telemetry_block: bool = False


class FswLink(_Link):
    """The flight software's end: connects, receives sensor frames, publishes commands.

    Configured by a ``FswLinkConfig`` (or its fields as keywords), whose fields are these.
    ``connect``: the plant's endpoint(s) (default ``tcp/127.0.0.1:7447``).
    ``expect_frame_period_ns`` / ``expect_command_delay_ns``: sent in the hello (0 = accept
    whatever the plant runs). ``on_plant_lost()`` / ``on_plant_alive()`` run on zenoh's thread.
    ``rx``, ``sensor_capacity``, ``poll_interval_s``, ``spin_s``: how sensor frames are
    received (links/transport.py's docstring). ``credential_file``: the run's credential
    (rtsim hands its path to the flight software it starts as ``RTSIM_CREDENTIAL_FILE``;
    links/auth.py).
    """

    ROLE = Role.FSW
    PEER = Role.PLANT
    DATA_IN = "sensors"
    DATA_TYPE = MsgType.SENSOR

    def __init__(self, run_id: str, settings: FswLinkConfig | None = None, /, **fields):
        """``settings`` (a ``FswLinkConfig``) or its fields as keywords (over it, if both)."""
        cfg = _settings(FswLinkConfig, settings, fields)
        self.settings = cfg
        config = cfg.config
        if config is None:
            config = make_config("fsw", connect=cfg.connect, user_config_path=cfg.user_config_path,
                                 allow_remote=cfg.allow_remote,
                                 credential_file=cfg.credential_file)
        self.expect_frame_period_ns = cfg.expect_frame_period_ns
        self.expect_command_delay_ns = cfg.expect_command_delay_ns
        self.plant_hello: Hello | None = None
        self._hello_replies: collections.deque = collections.deque(maxlen=64)
        self._tcp_addresses = _tcp_addresses(config)
        super().__init__(run_id, config=config, software=cfg.software,
                         recording_id=cfg.recording_id, data_capacity=cfg.sensor_capacity,
                         on_peer_lost=cfg.on_plant_lost, on_peer_alive=cfg.on_plant_alive,
                         poll_interval_s=cfg.poll_interval_s, spin_s=cfg.spin_s, rx=cfg.rx)
        try:
            self._data_pub = self._publisher(self.keys.command)
            # DROP when paced (it must never delay the next command); BLOCK in lockstep, where
            # the plant waits anyway and a recording or regression needs every frame's signals
            self._telemetry_pub = self._publisher(self.keys.telemetry,
                                                  block=cfg.telemetry_block)
        except BaseException:
            self.close()
            raise

    @property
    def plant_alive(self) -> bool:
        return self.peer_alive

    def wait_plant_alive(self, timeout_s: float) -> bool:
        return self.wait_peer_alive(timeout_s)

    def _has_session(self) -> bool:
        info = self.session.info
        return bool(list(info.peers_zid()) or list(info.routers_zid()))

    def wait_plant(self, timeout_s: float, refused_after_s: float = REFUSED_AFTER_S) -> None:
        """Wait until the plant's liveliness token is seen. Raises SessionRefused once the
        plant's (tcp) endpoint has accepted connections for ``refused_after_s`` without a
        zenoh session opening with us (a wrong credential, or the run's session is taken),
        HandshakeError after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        refused_since = None
        while not self.wait_plant_alive(max(0.0, min(0.25, deadline - time.monotonic()))):
            now = time.monotonic()
            if self._has_session() or not any(map(_listening, self._tcp_addresses)):
                refused_since = None
            elif refused_since is None:
                refused_since = now
            elif now - refused_since >= refused_after_s and not self._has_session():
                where = ", ".join(f"tcp/{h}:{p}" for h, p in self._tcp_addresses)
                raise SessionRefused(
                    f"refused: the plant at {where} listens but opened no session with us "
                    f"in {refused_after_s:g} s (a wrong credential, or another process holds "
                    "the run's one session)")
            if now >= deadline:
                raise HandshakeError(
                    f"no plant alive on {self.keys.alive_plant} within {timeout_s:g} s")

    def _on_hello(self, h: Hello) -> None:
        if h.role == Role.PLANT and h.status != HelloStatus.REQUEST:
            self._hello_replies.append(h)

    def _on_bad_control(self, raw: bytes) -> None:
        last = self.control_decoder.last_drop
        if last and last[0] == "bad_version" and last[1] == MsgType.HELLO:
            self._hello_replies.append(("bad_version", last[2]))

    def hello(self, timeout_s: float = 5.0, resend_s: float = 0.1) -> Hello:
        """Handshake: wait for the plant's liveliness (:meth:`wait_plant`: SessionRefused if
        the plant listens but takes no session of ours), send HELLO every ``resend_s`` until the
        plant answers. Returns the plant's accepting answer; raises HandshakeError if it refuses
        or nothing comes within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        self.wait_plant(timeout_s)
        self._hello_replies.clear()
        while True:
            seq = self._next_seq(MsgType.HELLO)
            req = Hello(
                role=Role.FSW, software=self.software, run_id=self.run_id,
                recording_id=self.recording_id, status=HelloStatus.REQUEST,
                proto_version=wire.PROTOCOL_VERSION,
                frame_period_ns=self.expect_frame_period_ns,
                command_delay_ns=self.expect_command_delay_ns, seq=seq,
            )
            self._control_pub.put(wire.encode_hello(req))
            resend_at = min(deadline, time.monotonic() + resend_s)
            with self._cond:
                while not self._hello_replies and time.monotonic() < resend_at:
                    self._cond.wait(max(0.0, resend_at - time.monotonic()))
            while self._hello_replies:
                r = self._hello_replies.popleft()
                if isinstance(r, tuple):
                    raise HandshakeError(
                        f"plant speaks protocol version {r[1]}, we speak "
                        f"{wire.PROTOCOL_VERSION}")
                if r.status == HelloStatus.ACCEPTED:
                    self.plant_hello = r
                    return r
                reason = getattr(r.reason, "name", r.reason)
                raise HandshakeError(f"plant refused the hello: {reason}", r)
            if time.monotonic() >= deadline:
                raise HandshakeError(f"no hello answer from the plant within {timeout_s:g} s")

    def poll_sensor(self) -> SensorFrame | None:
        """Next valid sensor frame (FIFO order), or None at once."""
        return self._poll_data()

    def recv_sensor(self, timeout_s: float | None) -> SensorFrame | None:
        """Next valid sensor frame, waiting at most ``timeout_s`` (None: until one comes or the
        link closes). Malformed, stale and duplicate frames are dropped and counted."""
        return self._recv_data(timeout_s)

    def send_command(self, cmd: NozzleCommand, status: int = 0) -> None:
        """Encode and publish one command (ValueError for non-finite deflections)."""
        self._data_pub.put(wire.encode_command(cmd, status=status))

    def send_telemetry(self, tel: FswTelemetry) -> None:
        """Encode and publish one TELEMETRY frame (optional; ``tel.seq`` / ``tel.t_ns``: those
        of the sensor frame it belongs to). ValueError for a wrong number of values or an
        infinite one (NaN, "not available", is fine)."""
        self._telemetry_pub.put(wire.encode_telemetry(tel))
