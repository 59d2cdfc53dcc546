"""Thin zenoh wrappers for the two ends of the link: :class:`PlantLink` and :class:`FswLink`.

No simulation logic here: publish / receive link messages, the hello handshake, liveliness.

Key expressions (``run_id`` is part of every key, so two runs never see each other):

* ``rtsim/{run_id}/sensors``        SENSOR frames, plant -> fsw
* ``rtsim/{run_id}/command``        COMMAND frames, fsw -> plant
* ``rtsim/{run_id}/telemetry``      TELEMETRY frames, fsw -> plant (optional)
* ``rtsim/{run_id}/control/fsw``    HELLO / HEARTBEAT / END_OF_RUN sent by the fsw
* ``rtsim/{run_id}/control/plant``  HELLO answers / HEARTBEAT / END_OF_RUN sent by the plant
* ``rtsim/{run_id}/alive/plant``    liveliness token of the plant
* ``rtsim/{run_id}/alive/fsw``      liveliness token of the flight software

Receiving data (sensor frames at the fsw, commands at the plant), two modes, ``rx=``:

* ``"queue"`` (default): a zenoh callback copies each payload into a FIFO
  ``queue.SimpleQueue`` (bounded: past ``capacity`` the oldest is dropped and counted in
  ``overflow``); ``recv_*(timeout_s)`` is a real bounded blocking wait on it, with no polling
  wake-ups. zenoh's thread needs the GIL for a moment per frame.
* ``"channel"``: a zenoh ``RingChannel`` (FIFO order, drops the oldest when full, so a caller
  that stops draining never blocks zenoh's receive thread, as a full ``FifoChannel`` would);
  nothing runs under the GIL until the caller asks. zenoh 1.10's channels have no receive
  timeout, so a bounded wait polls ``try_recv()`` every ``poll_interval_s`` (a wake-up every
  ~60-100 us while waiting); ``timeout_s=None`` blocks in ``recv()`` (the fastest, unbounded).

Measured here (plant-side A/B, same echo process): a bounded wait on the queue cost about
15-25 us over a bare blocking channel ``recv()``, the polled channel 60-95 us; end to end
(``bench/link_bench.py``) the machine's noise hides much of that.

In both modes ``spin_s`` > 0 busy-polls that long first (lower latency, costs a core), and
``timeout_s=None`` waits until a frame arrives or the link closes (``close()`` unblocks it).
Frames are decoded on the caller's thread by ``self.decoder``.

Flight-software telemetry (optional; a flight software may never send it) always arrives
through a callback into the plant's own bounded FIFO (``telemetry_capacity``, oldest dropped
and counted in ``telemetry_overflow``) and is decoded on the caller's thread by
``plant.telemetry_decoder`` (seq-checked on TELEMETRY): ``poll_telemetry()``,
``drain_telemetry(timeout_s)``.

Control messages and liveliness changes arrive through callbacks on zenoh's thread (they are
rare), so the plant answers a hello whatever its main loop is doing; user callbacks
(``on_peer_lost`` ...) run on that thread too and must return quickly.
"""
from __future__ import annotations

import collections
import queue
import re
import threading
import time
from dataclasses import dataclass
from typing import Callable

import zenoh

from links import wire
from links.messages import (
    COMMAND_DELAY_NS,
    FRAME_PERIOD_NS,
    EndOfRun,
    EndReason,
    FswTelemetry,
    Heartbeat,
    Hello,
    HelloStatus,
    LinkState,
    NozzleCommand,
    RefuseReason,
    Role,
    SensorFrame,
)
from links.wire import Decoder, MsgType
from links.zenoh_config import make_config

_RUN_ID = re.compile(r"[A-Za-z0-9_.\-]{1,32}")

DEFAULT_POLL_INTERVAL_S = 50e-6
RX_MODES = ("queue", "channel")
_CLOSED = object()  # put in the data queue by close() to wake a blocked reader


class HandshakeError(RuntimeError):
    """The plant refused the hello, or did not answer in time. ``reply`` is the plant's
    answer (None on a timeout)."""

    def __init__(self, message: str, reply: Hello | None = None):
        super().__init__(message)
        self.reply = reply


@dataclass(frozen=True, slots=True)
class Keys:
    run_id: str
    sensors: str
    command: str
    control_plant: str
    control_fsw: str
    alive_plant: str
    alive_fsw: str
    telemetry: str

    @classmethod
    def for_run(cls, run_id: str) -> "Keys":
        check_run_id(run_id)
        base = f"rtsim/{run_id}"
        return cls(run_id, f"{base}/sensors", f"{base}/command", f"{base}/control/plant",
                   f"{base}/control/fsw", f"{base}/alive/plant", f"{base}/alive/fsw",
                   f"{base}/telemetry")


def check_run_id(run_id: str) -> str:
    """A run id is 1-32 characters of ``[A-Za-z0-9_.-]`` (one key-expression chunk, and it fits
    the hello's 32-byte field)."""
    if not isinstance(run_id, str) or not _RUN_ID.fullmatch(run_id):
        raise ValueError(f"run_id must match [A-Za-z0-9_.-]{{1,32}}, not {run_id!r}")
    return run_id


class _Link:
    """What both ends share: session, liveliness, control channel, counters, close()."""

    ROLE: Role
    PEER: Role

    def __init__(self, run_id: str, *, config: zenoh.Config, software: str, recording_id: str,
                 data_key_in: str, data_seq_type: MsgType, data_capacity: int,
                 on_peer_lost: Callable[[], None] | None,
                 on_peer_alive: Callable[[], None] | None,
                 poll_interval_s: float, spin_s: float, rx: str):
        if rx not in RX_MODES:
            raise ValueError(f"rx must be one of {RX_MODES}, not {rx!r}")
        self.rx = rx
        self.capacity = int(data_capacity)
        self.overflow = 0
        self._data_q: queue.SimpleQueue = queue.SimpleQueue()
        self.keys = Keys.for_run(run_id)
        self.run_id = run_id
        self.software = software
        self.recording_id = recording_id
        self.poll_interval_s = poll_interval_s
        self.spin_s = spin_s
        self.on_peer_lost = on_peer_lost
        self.on_peer_alive = on_peer_alive
        # Data path: decoded on the caller's thread. Control path: on zenoh's callback thread.
        self.decoder = Decoder(seq_check={data_seq_type})
        self.control_decoder = Decoder(seq_check=False)
        self.peer_lost_count = 0
        self.peer_end_of_run: EndOfRun | None = None
        self.peer_heartbeat: Heartbeat | None = None
        self._control_q: collections.deque = collections.deque(maxlen=1024)
        self._cond = threading.Condition()
        self._peer_alive = threading.Event()
        self._end_event = threading.Event()
        self._seq = {t: 0 for t in (MsgType.HELLO, MsgType.HEARTBEAT, MsgType.END_OF_RUN)}
        self._closed = False
        self._close_lock = threading.Lock()

        me, peer = self.ROLE.name.lower(), self.PEER.name.lower()
        self.session = zenoh.open(config)
        try:
            k = self.keys
            self._control_pub = self.session.declare_publisher(
                getattr(k, f"control_{me}"), express=True)
            if rx == "queue":
                self._data_sub = self.session.declare_subscriber(data_key_in, self._on_data)
            else:
                self._data_sub = self.session.declare_subscriber(
                    data_key_in, zenoh.handlers.RingChannel(self.capacity))
            # Further inputs, declared before the control subscriber: the plant answers a
            # hello only once they are declared, so the peer knows them when it sees the answer.
            self._declare_inputs()
            self._control_sub = self.session.declare_subscriber(
                getattr(k, f"control_{peer}"), self._on_control)
            self._token = self.session.liveliness().declare_token(getattr(k, f"alive_{me}"))
            self._alive_sub = self.session.liveliness().declare_subscriber(
                getattr(k, f"alive_{peer}"), self._on_liveliness, history=True)
        except BaseException:
            self._safe_close_session()
            raise

    def _declare_inputs(self) -> None:  # overridden by the plant (telemetry)
        pass

    # ---- liveliness ------------------------------------------------------------------------
    def _on_liveliness(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            self._peer_alive.set()
            cb = self.on_peer_alive
        else:
            was = self._peer_alive.is_set()
            self._peer_alive.clear()
            if not was:
                return
            self.peer_lost_count += 1
            cb = self.on_peer_lost
        with self._cond:
            self._cond.notify_all()
        if cb is not None:
            try:
                cb()
            except Exception:  # a user callback must not kill zenoh's thread
                pass

    @property
    def peer_alive(self) -> bool:
        """True while the peer's liveliness token is seen."""
        return self._peer_alive.is_set()

    def wait_peer_alive(self, timeout_s: float) -> bool:
        return self._peer_alive.wait(timeout_s)

    # ---- control path ----------------------------------------------------------------------
    def _on_control(self, sample: zenoh.Sample) -> None:
        try:
            raw = sample.payload.to_bytes()
        except Exception:
            self.control_decoder.dropped["bad_input"] += 1
            return
        msg = self.control_decoder.decode(raw)
        if msg is None:
            self._on_bad_control(raw)
            with self._cond:
                self._cond.notify_all()
            return
        if isinstance(msg, Hello):
            self._on_hello(msg)
        elif isinstance(msg, Heartbeat):
            self.peer_heartbeat = msg
        elif isinstance(msg, EndOfRun):
            self.peer_end_of_run = msg
            self._end_event.set()
        self._control_q.append(msg)
        with self._cond:
            self._cond.notify_all()

    def _on_bad_control(self, raw: bytes) -> None:  # overridden by the plant
        pass

    def _on_hello(self, hello: Hello) -> None:  # overridden
        pass

    def poll_control(self) -> Hello | Heartbeat | EndOfRun | None:
        """Next control message received from the peer (oldest first), or None."""
        try:
            return self._control_q.popleft()
        except IndexError:
            return None

    def wait_end_of_run(self, timeout_s: float) -> EndOfRun | None:
        """Wait until the peer sends END_OF_RUN; returns it (or None on timeout)."""
        self._end_event.wait(timeout_s)
        return self.peer_end_of_run

    def _next_seq(self, t: MsgType) -> int:
        s = self._seq[t]
        self._seq[t] = s + 1
        return s

    def send_heartbeat(self, t_ns: int = 0, state: int = LinkState.RUNNING) -> None:
        hb = Heartbeat(self._next_seq(MsgType.HEARTBEAT), t_ns, self.ROLE, state,
                       time.monotonic_ns())
        self._control_pub.put(wire.encode_heartbeat(hb))

    def send_end_of_run(self, reason: int = EndReason.UNSPECIFIED, t_ns: int = 0,
                        last_seq: int = 0, detail: str = "") -> None:
        e = EndOfRun(self._next_seq(MsgType.END_OF_RUN), t_ns, self.ROLE, reason,
                     max(0, last_seq), detail)
        self._control_pub.put(wire.encode_end_of_run(e))

    # ---- data path -------------------------------------------------------------------------
    def _on_data(self, sample: zenoh.Sample) -> None:  # rx="queue": zenoh's thread
        q = self._data_q
        q.put(sample.payload.to_bytes())
        if q.qsize() > self.capacity:
            try:
                q.get_nowait()
                self.overflow += 1
            except queue.Empty:
                pass

    def _raw_nowait(self):
        """Next raw payload if one is there, else None (also once closed)."""
        if self.rx == "queue":
            try:
                raw = self._data_q.get_nowait()
            except queue.Empty:
                return None
            return None if raw is _CLOSED else raw
        try:
            sample = self._data_sub.try_recv()
        except Exception:  # channel closed
            return None
        return None if sample is None else sample.payload.to_bytes()

    def _raw_wait(self, timeout_s: float | None):
        """Next raw payload, waiting at most ``timeout_s`` (None: until one comes or close)."""
        if self.rx == "queue":
            try:
                raw = self._data_q.get(timeout=None if timeout_s is None else max(0.0, timeout_s))
            except queue.Empty:
                return None
            if raw is _CLOSED:
                self._data_q.put(_CLOSED)  # keep waking any other reader
                return None
            return raw
        if timeout_s is None:
            try:
                return self._data_sub.recv().payload.to_bytes()
            except Exception:  # "channel is empty and closed"
                return None
        now = time.perf_counter
        deadline = now() + timeout_s
        interval = self.poll_interval_s
        while True:
            raw = self._raw_nowait()
            if raw is not None:
                return raw
            left = deadline - now()
            if left <= 0 or self._closed:
                return None
            time.sleep(interval if interval < left else left)

    def _poll_data(self):
        """Next valid decoded message, or None at once if none is waiting."""
        dec = self.decoder.decode
        while True:
            raw = self._raw_nowait()
            if raw is None:
                return None
            msg = dec(raw)
            if msg is not None:
                return msg

    def _recv_data(self, timeout_s: float | None):
        msg = self._poll_data()
        if msg is not None or self._closed:
            return msg
        now = time.perf_counter
        deadline = None if timeout_s is None else now() + timeout_s
        if self.spin_s > 0:
            spin_until = now() + self.spin_s
            if deadline is not None:
                spin_until = min(spin_until, deadline)
            while now() < spin_until:
                msg = self._poll_data()
                if msg is not None:
                    return msg
        dec = self.decoder.decode
        while True:
            left = None if deadline is None else deadline - now()
            if left is not None and left <= 0:
                return None
            raw = self._raw_wait(left)
            if raw is None:
                return None
            msg = dec(raw)
            if msg is not None:
                return msg

    # ---- counters, close -------------------------------------------------------------------
    def _decoders(self) -> tuple[Decoder, ...]:
        return (self.decoder, self.control_decoder)

    @property
    def dropped(self) -> dict[str, int]:
        """Frames dropped by reason, all receive paths (data, control, telemetry) together."""
        decs = self._decoders()
        return {k: sum(d.dropped[k] for d in decs) for k in self.decoder.dropped}

    def _safe_close_session(self) -> None:
        try:
            self.session.close()
        except Exception:  # e.g. "close operation timed out" with a hung peer
            pass

    def close(self) -> None:
        """Undeclare everything and close the session. Idempotent and never raises; a second
        caller returns once the first has finished. A blocked ``recv_*(None)`` on another
        thread returns None. Do not call it from a zenoh callback (``on_peer_lost`` ...)."""
        if self._closed and not self._close_lock.locked():
            return
        with self._close_lock:
            if self._closed:
                return
            self._closed = True
            for name in ("_alive_sub", "_token", "_control_sub", "_data_sub", "_telemetry_sub",
                         "_control_pub", "_data_pub", "_telemetry_pub"):
                ent = getattr(self, name, None)
                if ent is not None:
                    try:
                        ent.undeclare()
                    except Exception:
                        pass
            self._safe_close_session()
            self._data_q.put(_CLOSED)
            self._on_closed()
        with self._cond:
            self._cond.notify_all()

    def _on_closed(self) -> None:  # overridden: wake other blocked readers
        pass

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class PlantLink(_Link):
    """The plant's end: listens, publishes sensor frames, receives commands, answers hellos.

    ``listen``: endpoint(s) to listen on (default ``tcp/127.0.0.1:7447``). ``config``: a
    ready ``zenoh.Config`` (from :func:`links.zenoh_config.make_config`) instead of
    ``listen``/``user_config_path``/``allow_remote``. ``frame_period_ns``/``command_delay_ns``
    are announced in the hello answer, and a flight software expecting other values is refused.
    ``on_fsw_lost()`` / ``on_fsw_alive()`` run on zenoh's thread when the fsw's liveliness
    token goes / comes. ``rx``, ``command_capacity``, ``poll_interval_s``, ``spin_s``: how
    commands are received (module docstring). ``telemetry_capacity``: how many undrained
    TELEMETRY frames are kept (the oldest beyond it are dropped, counted in
    ``telemetry_overflow``).
    """

    ROLE = Role.PLANT
    PEER = Role.FSW

    def __init__(self, run_id: str, listen=None, *, config: zenoh.Config | None = None,
                 user_config_path=None, allow_remote: bool = False,
                 software: str = "rtsim-plant", recording_id: str = "",
                 frame_period_ns: int = FRAME_PERIOD_NS,
                 command_delay_ns: int = COMMAND_DELAY_NS,
                 on_fsw_lost: Callable[[], None] | None = None,
                 on_fsw_alive: Callable[[], None] | None = None,
                 command_capacity: int = 256, telemetry_capacity: int = 1024,
                 rx: str = "queue", poll_interval_s: float = DEFAULT_POLL_INTERVAL_S,
                 spin_s: float = 0.0):
        if config is None:
            config = make_config("plant", listen=listen, user_config_path=user_config_path,
                                 allow_remote=allow_remote)
        self.frame_period_ns = frame_period_ns
        self.command_delay_ns = command_delay_ns
        self.fsw_hello: Hello | None = None
        self.refused_hellos = 0
        self._hello_event = threading.Event()
        # Telemetry path: zenoh's callback -> own bounded FIFO -> decoded on the caller's thread.
        self.telemetry_capacity = int(telemetry_capacity)
        self.telemetry_overflow = 0
        self.telemetry_ignored = 0   # valid frames of another type found on the telemetry key
        self.telemetry_decoder = Decoder(seq_check={MsgType.TELEMETRY})
        self._tlm_q: queue.SimpleQueue = queue.SimpleQueue()
        keys = Keys.for_run(run_id)
        super().__init__(run_id, config=config, software=software, recording_id=recording_id,
                         data_key_in=keys.command, data_seq_type=MsgType.COMMAND,
                         data_capacity=command_capacity, on_peer_lost=on_fsw_lost,
                         on_peer_alive=on_fsw_alive, poll_interval_s=poll_interval_s,
                         spin_s=spin_s, rx=rx)
        try:
            self._data_pub = self.session.declare_publisher(
                self.keys.sensors, express=True, congestion_control=zenoh.CongestionControl.DROP)
        except BaseException:
            self.close()
            raise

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
        q = self._tlm_q
        q.put(sample.payload.to_bytes())
        if q.qsize() > self.telemetry_capacity:
            try:
                q.get_nowait()
                self.telemetry_overflow += 1
            except queue.Empty:
                pass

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
        msg = self.telemetry_decoder.decode(raw)
        if msg is None or type(msg) is FswTelemetry:
            return msg
        self.telemetry_ignored += 1
        return None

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

    def _on_hello(self, h: Hello) -> None:
        if h.status != HelloStatus.REQUEST:
            return
        reason = RefuseReason.NONE
        if h.role != Role.FSW:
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


class FswLink(_Link):
    """The flight software's end: connects, receives sensor frames, publishes commands.

    ``connect``: the plant's endpoint(s) (default ``tcp/127.0.0.1:7447``).
    ``expect_frame_period_ns`` / ``expect_command_delay_ns``: sent in the hello (0 = accept
    whatever the plant runs). ``on_plant_lost()`` / ``on_plant_alive()`` run on zenoh's thread.
    ``rx``, ``sensor_capacity``, ``poll_interval_s``, ``spin_s``: how sensor frames are
    received (module docstring).
    """

    ROLE = Role.FSW
    PEER = Role.PLANT

    def __init__(self, run_id: str, connect=None, *, config: zenoh.Config | None = None,
                 user_config_path=None, allow_remote: bool = False,
                 software: str = "rtsim-fsw", recording_id: str = "",
                 expect_frame_period_ns: int = 0, expect_command_delay_ns: int = 0,
                 on_plant_lost: Callable[[], None] | None = None,
                 on_plant_alive: Callable[[], None] | None = None,
                 sensor_capacity: int = 256,
                 rx: str = "queue", poll_interval_s: float = DEFAULT_POLL_INTERVAL_S,
                 spin_s: float = 0.0):
        if config is None:
            config = make_config("fsw", connect=connect, user_config_path=user_config_path,
                                 allow_remote=allow_remote)
        self.expect_frame_period_ns = expect_frame_period_ns
        self.expect_command_delay_ns = expect_command_delay_ns
        self.plant_hello: Hello | None = None
        self._hello_replies: collections.deque = collections.deque(maxlen=64)
        keys = Keys.for_run(run_id)
        super().__init__(run_id, config=config, software=software, recording_id=recording_id,
                         data_key_in=keys.sensors, data_seq_type=MsgType.SENSOR,
                         data_capacity=sensor_capacity, on_peer_lost=on_plant_lost,
                         on_peer_alive=on_plant_alive, poll_interval_s=poll_interval_s,
                         spin_s=spin_s, rx=rx)
        try:
            self._data_pub = self.session.declare_publisher(
                self.keys.command, express=True, congestion_control=zenoh.CongestionControl.DROP)
            self._telemetry_pub = self.session.declare_publisher(
                self.keys.telemetry, express=True,
                congestion_control=zenoh.CongestionControl.DROP)
        except BaseException:
            self.close()
            raise

    @property
    def plant_alive(self) -> bool:
        return self.peer_alive

    def wait_plant_alive(self, timeout_s: float) -> bool:
        return self.wait_peer_alive(timeout_s)

    def _on_hello(self, h: Hello) -> None:
        if h.role == Role.PLANT and h.status != HelloStatus.REQUEST:
            self._hello_replies.append(h)

    def _on_bad_control(self, raw: bytes) -> None:
        last = self.control_decoder.last_drop
        if last and last[0] == "bad_version" and last[1] == MsgType.HELLO:
            self._hello_replies.append(("bad_version", last[2]))

    def hello(self, timeout_s: float = 5.0, resend_s: float = 0.1) -> Hello:
        """Handshake: wait for the plant's liveliness, send HELLO every ``resend_s`` until the
        plant answers. Returns the plant's accepting answer; raises HandshakeError if it refuses
        or nothing comes within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        if not self.wait_plant_alive(max(0.0, deadline - time.monotonic())):
            raise HandshakeError(
                f"no plant alive on {self.keys.alive_plant} within {timeout_s:g} s")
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


__all__ = ["PlantLink", "FswLink", "Keys", "HandshakeError", "check_run_id",
           "DEFAULT_POLL_INTERVAL_S", "RX_MODES"]
