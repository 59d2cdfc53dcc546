"""The plant's end of the link, :class:`PlantLink` (import it through :mod:`links.transport`)."""
from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass
from typing import Callable

import zenoh

from links import wire
from links.link import _CLOSED, EndConfig, _Link, _settings, put_bounded
from links.messages import (COMMAND_DELAY_NS, FRAME_PERIOD_NS, EndReason, FswTelemetry, Hello,
                            HelloStatus, NozzleCommand, RefuseReason, Role, SensorFrame)
from links.wire import Decoder, MsgType
from links.zenoh_config import make_config


@dataclass(frozen=True)
class PlantLinkConfig(EndConfig):
    """How the plant's end opens and receives (``PlantLink``'s docstring says what each does)."""

    listen: str | list[str] | None = None
    software: str = "rtsim-plant"
    frame_period_ns: int = FRAME_PERIOD_NS
    command_delay_ns: int = COMMAND_DELAY_NS
    on_fsw_lost: Callable[[], None] | None = None
    on_fsw_alive: Callable[[], None] | None = None
    command_capacity: int = 256
    telemetry_capacity: int = 1024


class PlantLink(_Link):
    """The plant's end: listens, publishes sensor frames, receives commands, answers hellos.

    Configured by a ``PlantLinkConfig`` (or its fields as keywords), whose fields are these.
    ``listen``: endpoint(s) to listen on (default ``tcp/127.0.0.1:7447``). ``config``: a
    ready ``zenoh.Config`` (from :func:`links.zenoh_config.make_config`) instead of
    ``listen``/``user_config_path``/``allow_remote``. ``frame_period_ns``/``command_delay_ns``
    are announced in the hello answer, and a flight software expecting other values is refused.
    ``on_fsw_lost()`` / ``on_fsw_alive()`` run on zenoh's thread when the fsw's liveliness
    token goes / comes. ``rx``, ``command_capacity``, ``poll_interval_s``, ``spin_s``: how
    commands are received (links/transport.py's docstring). ``telemetry_capacity``: how many
    undrained TELEMETRY frames are kept (the oldest beyond it are dropped, counted in
    ``telemetry_overflow``). ``credential_file``: only a peer presenting it may connect, and
    only on the run's keys (links/auth.py).

    Evidence of a second writer (PROTOCOL.md section 2): ``foreign_hellos`` (a HELLO the
    accepted flight software would not send) and ``forged_plant_frames`` (a sample on the
    plant's own ``sensors`` or ``control/plant`` from another session). Remote sessions:
    ``sessions`` now, ``sessions_at_start`` at ``start_run``, ``sessions_joined`` and
    ``sessions_left`` since (a flight software's session that closes shows its death even
    while a second ``alive/fsw`` token keeps liveliness up).
    """

    ROLE = Role.PLANT
    PEER = Role.FSW
    DATA_IN = "command"
    DATA_TYPE = MsgType.COMMAND

    def __init__(self, run_id: str, settings: PlantLinkConfig | None = None, /, **fields):
        """``settings`` (a ``PlantLinkConfig``) or its fields as keywords (over it, if
        both)."""
        cfg = _settings(PlantLinkConfig, settings, fields)
        self.settings = cfg
        config = cfg.config
        if config is None:
            config = make_config("plant", listen=cfg.listen, user_config_path=cfg.user_config_path,
                                 allow_remote=cfg.allow_remote,
                                 credential_file=cfg.credential_file, run_id=run_id)
        # One flight software per run: once the run has started (start_run), every hello is
        # refused BUSY, so no other peer is taken for the flight software mid-flight.
        self._running = False
        self.busy_hellos = 0
        self.frame_period_ns = cfg.frame_period_ns
        self.command_delay_ns = cfg.command_delay_ns
        self.fsw_hello: Hello | None = None
        self.refused_hellos = 0
        # Evidence of a second writer (PROTOCOL.md section 2, "What the plant sees"): HELLO
        # requests no accepted flight software sends, and frames on the plant's own keys
        # (sensors, control/plant) from another session. Counted on zenoh's threads.
        self.foreign_hellos = 0
        self.forged_plant_frames = 0
        # ... until the run is over: once the plant has sent its END_OF_RUN and a session has
        # closed (the flight software's, as it leaves), the one session the door allows is free
        # and a peer holding the run's credential may join. What it sends cannot touch the
        # flight flown; it is counted apart (``after_end_evidence``), not as a second writer.
        self._ended = False
        self._over = False
        self.after_end_evidence = 0
        # remote sessions (zids): now, at start_run, joined and left since
        self._sessions: set[str] = set()
        self.sessions_at_start = 0
        self.sessions_joined = 0
        self.sessions_left = 0
        self._hello_event = threading.Event()
        # Telemetry path: zenoh's callback -> own bounded FIFO -> decoded on the caller's thread.
        self.telemetry_capacity = int(cfg.telemetry_capacity)
        self.telemetry_overflow = 0
        # no max_jump here: telemetry is optional and informs no command, and a flight whose
        # first 100 TELEMETRY frames were lost must not lose the rest as `future`
        self.telemetry_decoder = Decoder(seq_check={MsgType.TELEMETRY}, accept={MsgType.TELEMETRY})
        self._tlm_q: queue.SimpleQueue = queue.SimpleQueue()
        super().__init__(run_id, config=config, software=cfg.software,
                         recording_id=cfg.recording_id, data_capacity=cfg.command_capacity,
                         on_peer_lost=cfg.on_fsw_lost, on_peer_alive=cfg.on_fsw_alive,
                         poll_interval_s=cfg.poll_interval_s, spin_s=cfg.spin_s, rx=cfg.rx)
        try:
            self._data_pub = self._publisher(self.keys.sensors)
            # only the plant writes these keys: a sample on them from elsewhere is a forgery
            remote = zenoh.Locality.REMOTE
            self._forged_subs = [self.session.declare_subscriber(k, self._on_forged,
                                                                 allowed_origin=remote)
                                 for k in (self.keys.sensors, self.keys.control_plant)]
            # history=False: zenoh 1.10's history lists the transports, which panics ("no
            # reactor running") with a low-latency transport already open (a --connect peer);
            # the sessions already there come from peers_zid() instead
            self._transport_listener = self.session.info.declare_transport_events_listener(
                self._on_transport, history=False)
            self._sessions.update(str(z) for z in self.session.info.peers_zid())
        except BaseException:
            self.close()
            raise

    def _on_forged(self, _sample) -> None:          # zenoh's thread
        if self._over:
            self.after_end_evidence += 1
        else:
            self.forged_plant_frames += 1

    def _foreign_hello(self) -> None:
        if self._over:
            self.after_end_evidence += 1
        else:
            self.foreign_hellos += 1

    def send_end_of_run(self, reason: int = EndReason.UNSPECIFIED, t_ns: int = 0,
                        last_seq: int = 0, detail: str = "") -> None:
        self._ended = True
        super().send_end_of_run(reason, t_ns=t_ns, last_seq=last_seq, detail=detail)

    def _on_transport(self, event) -> None:         # zenoh's thread
        try:
            zid, put = str(event.transport.zid), event.kind == zenoh.SampleKind.PUT
        except Exception:
            return
        if put and zid not in self._sessions:
            self._sessions.add(zid)
            self.sessions_joined += self._running
        elif not put and zid in self._sessions:
            self._sessions.discard(zid)
            self.sessions_left += self._running
            if self._ended:
                self._over = True

    @property
    def sessions(self) -> int:
        """Remote zenoh sessions connected to the plant now."""
        return len(self._sessions)

    @property
    def second_writer_evidence(self) -> int:
        """Foreign hellos and forged plant frames so far (LinkPort adds conflicting
        commands)."""
        return self.foreign_hellos + self.forged_plant_frames

    def close(self) -> None:
        for ent in (*getattr(self, "_forged_subs", ()),
                    getattr(self, "_transport_listener", None)):
            if ent is not None:
                try:
                    ent.undeclare()
                except Exception:
                    pass
        super().close()

    def _declare_inputs(self) -> None:
        self._telemetry_sub = self.session.declare_subscriber(
            self.keys.telemetry, self._on_telemetry)

    def _decoders(self) -> tuple[Decoder, ...]:
        return (self.decoder, self.control_decoder, self.telemetry_decoder)

    def _on_closed(self) -> None:
        self._tlm_q.put(_CLOSED)

    # liveliness, under the plant's names
    @property
    def fsw_alive(self) -> bool:
        return self.peer_alive

    def wait_fsw_alive(self, timeout_s: float) -> bool:
        return self.wait_peer_alive(timeout_s)

    def publish_sensor(self, frame: SensorFrame) -> None:
        """Encode and publish one sensor frame (ValueError if it cannot be encoded)."""
        self._data_pub.put(wire.encode_sensor(frame))

    def poll_command(self) -> NozzleCommand | None:
        """Next valid command (FIFO order), or None at once if there is none."""
        return self._poll_data()

    def recv_command(self, timeout_s: float | None) -> NozzleCommand | None:
        """Next valid command, waiting at most ``timeout_s`` (None: until one comes or the link
        closes). Malformed, stale, duplicate and non-finite commands are dropped and counted in
        ``self.decoder.dropped``."""
        return self._recv_data(timeout_s)

    # ---- telemetry (optional, fsw -> plant) -------------------------------------------------
    def _on_telemetry(self, sample: zenoh.Sample) -> None:  # zenoh's thread
        if put_bounded(self._tlm_q, sample.payload.to_bytes(), self.telemetry_capacity):
            self.telemetry_overflow += 1

    def _tlm_raw(self, timeout_s: float | None = 0.0):
        """Next raw telemetry payload: at once (``timeout_s`` 0), within ``timeout_s``, or
        (None) until one comes or the link closes; None if there is none."""
        try:
            if timeout_s is not None and timeout_s <= 0.0:
                raw = self._tlm_q.get_nowait()
            else:
                raw = self._tlm_q.get(timeout=timeout_s)
        except queue.Empty:
            return None
        if raw is _CLOSED:
            self._tlm_q.put(_CLOSED)  # stays at the end: wakes every later reader
            return None
        return raw

    def _tlm_decode(self, raw) -> FswTelemetry | None:
        return self.telemetry_decoder.decode(raw)     # TELEMETRY only: others are wrong_type

    def poll_telemetry(self) -> FswTelemetry | None:
        """Next valid telemetry frame (FIFO order), or None at once if there is none.
        Malformed, stale, duplicate and infinite-valued frames are dropped and counted in
        ``self.telemetry_decoder.dropped`` (and in ``dropped``)."""
        while (raw := self._tlm_raw()) is not None:
            msg = self._tlm_decode(raw)
            if msg is not None:
                return msg
        return None

    def drain_telemetry(self, timeout_s: float | None = 0.0) -> list[FswTelemetry]:
        """Every valid telemetry frame queued now, oldest first. If there is none, wait up to
        ``timeout_s`` (None: until one comes or the link closes) for at least one, then take
        whatever else has queued behind it. Returns [] on a timeout."""
        out: list[FswTelemetry] = []
        while (raw := self._tlm_raw()) is not None:
            msg = self._tlm_decode(raw)
            if msg is not None:
                out.append(msg)
        if out or self._closed or (timeout_s is not None and timeout_s <= 0.0):
            return out
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while not out:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0.0:
                return out
            raw = self._tlm_raw(left)
            if raw is None:  # timed out, or closed
                return out
            msg = self._tlm_decode(raw)
            if msg is not None:
                out.append(msg)
        while (raw := self._tlm_raw()) is not None:
            msg = self._tlm_decode(raw)
            if msg is not None:
                out.append(msg)
        return out

    @property
    def last_command_status(self) -> int:
        """The status/flags u32 of the last accepted command (0 in protocol version 1)."""
        return self.decoder.last_status

    def wait_for_fsw(self, timeout_s: float) -> Hello | None:
        """Wait until a flight software's hello has been accepted AND its liveliness token is
        seen (the two travel separately and may arrive in either order); returns the accepted
        hello, or None if that did not happen within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        if not self._hello_event.wait(timeout_s):
            return None
        if not self._peer_alive.wait(max(0.0, deadline - time.monotonic())):
            return None
        return self.fsw_hello

    def _answer(self, status: HelloStatus, reason: RefuseReason, to_seq: int) -> None:
        reply = Hello(
            role=Role.PLANT, software=self.software, run_id=self.run_id,
            recording_id=self.recording_id, status=status, reason=reason,
            proto_version=wire.PROTOCOL_VERSION, capabilities=0,
            frame_period_ns=self.frame_period_ns, command_delay_ns=self.command_delay_ns,
            seq=to_seq, t_ns=0,
        )
        try:
            self._control_pub.put(wire.encode_hello(reply))
        except Exception:
            pass  # closing

    def start_run(self) -> None:
        """The flight software is accepted and frames are about to flow: from now on every
        hello is refused BUSY (PROTOCOL.md section 6)."""
        self.sessions_at_start = len(self._sessions)
        self._running = True

    def _is_foreign(self, h: Hello) -> bool:
        """A HELLO request the accepted flight software would not send: another identity, a
        hello counter that did not move on, or any request once its first command is in (it
        has its answer by then: zenoh keeps one session's messages in order)."""
        acc = self.fsw_hello
        if acc is None:
            return False
        return ((h.role, h.software, h.run_id, h.recording_id, h.proto_version,
                 h.frame_period_ns, h.command_delay_ns)
                != (acc.role, acc.software, acc.run_id, acc.recording_id, acc.proto_version,
                    acc.frame_period_ns, acc.command_delay_ns)
                or h.seq <= acc.seq or (self._running and self.decoder.accepted > 0))

    def _on_hello(self, h: Hello) -> None:
        if h.status != HelloStatus.REQUEST:
            self._foreign_hello()        # an answer on the flight software's key: not its
            return
        if self._is_foreign(h):
            self._foreign_hello()
        reason = RefuseReason.NONE
        if self._running:
            reason = RefuseReason.BUSY
            self.busy_hellos += 1
        elif h.role != Role.FSW:
            reason = RefuseReason.ROLE
        elif h.proto_version != wire.PROTOCOL_VERSION:
            reason = RefuseReason.VERSION
        elif h.run_id != self.run_id:
            reason = RefuseReason.RUN_ID
        elif ((h.frame_period_ns and h.frame_period_ns != self.frame_period_ns)
              or (h.command_delay_ns and h.command_delay_ns != self.command_delay_ns)):
            reason = RefuseReason.TIMING
        if reason is RefuseReason.NONE:
            self.fsw_hello = h
            self._answer(HelloStatus.ACCEPTED, reason, h.seq)
            self._hello_event.set()
        else:
            self.refused_hellos += 1
            self._answer(HelloStatus.REFUSED, reason, h.seq)

    def _on_bad_control(self, raw: bytes) -> None:
        # A hello of another protocol version: answer with ours, refused, so that side can
        # read our version at offset 4 of the answer (the first 8 bytes never change layout).
        last = self.control_decoder.last_drop
        if last and last[0] == "bad_version" and last[1] == MsgType.HELLO:
            self.refused_hellos += 1
            hdr = wire.peek_header(raw)
            self._answer(HelloStatus.REFUSED, RefuseReason.VERSION, hdr[3] if hdr else 0)
