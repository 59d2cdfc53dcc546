"""What both ends of the link share (:class:`_Link`): the zenoh session, liveliness, the
control channel, the data receive path and its two modes, counters, ``close()``. The ends are
links/plant_link.py and links/fsw_link.py; import them through :mod:`links.transport`, whose
docstring describes the keys and receive modes.
"""
from __future__ import annotations

import collections
import dataclasses
import os
import queue
import threading
import time
from typing import Callable

import zenoh

from links import wire
from links.keys import Keys
from links.messages import EndOfRun, EndReason, Heartbeat, Hello, LinkState, Role
from links.wire import Decoder, MsgType

# how far a data frame's seq may jump past the last accepted one (the first: past -1): the
# plant sends every frame, so a real gap is a few lost frames; 100 frames is 1 s
MAX_SEQ_JUMP = 100
# what the control keys carry (each data key carries its one type: DATA_TYPE, TELEMETRY)
CONTROL_TYPES = (MsgType.HELLO, MsgType.HEARTBEAT, MsgType.END_OF_RUN)

DEFAULT_POLL_INTERVAL_S = 50e-6
RX_MODES = ("queue", "channel")
_CLOSED = object()  # put in the data queue by close() to wake a blocked reader


@dataclasses.dataclass(frozen=True)
class EndConfig:
    """What both ends' configurations hold (links/plant_link.py ``PlantLinkConfig``,
    links/fsw_link.py ``FswLinkConfig``): the door (a ready zenoh ``config``, or
    ``user_config_path`` / ``allow_remote``; ``credential_file``), what the hello names
    (``software``, ``recording_id``) and how data is received (``rx``, ``poll_interval_s``,
    ``spin_s``: links/transport.py). Each end's docstring says what each does."""

    config: zenoh.Config | None = None
    user_config_path: str | None = None
    allow_remote: bool = False
    credential_file: str | None = None
    software: str = ""
    recording_id: str = ""
    rx: str = "queue"
    poll_interval_s: float = DEFAULT_POLL_INTERVAL_S
    spin_s: float = 0.0


_zenoh_log_on = False


def _settings(kind: type, settings, fields: dict):
    """An end's configuration: ``settings`` (a ``kind``, or None for the defaults) with
    ``fields`` over it; a TypeError names a field ``kind`` lacks."""
    if settings is not None and not isinstance(settings, kind):
        raise TypeError(f"{kind.__name__} expected, not {type(settings).__name__} (give "
                        "endpoints by name: listen=..., connect=...)")
    try:
        return dataclasses.replace(settings, **fields) if settings is not None else kind(**fields)
    except TypeError as exc:
        raise TypeError(f"{kind.__name__}: {exc}") from None


def zenoh_log_from_env() -> None:
    """Turn zenoh's own log on (to standard output: zenoh-python's choice) when ``RUST_LOG``
    is set, e.g. ``RUST_LOG=zenoh_transport=debug``; once per process, before the first
    session. Off by default: a user sees rtsim's one-line messages, not zenoh's."""
    global _zenoh_log_on
    if not _zenoh_log_on and os.environ.get("RUST_LOG"):
        zenoh.init_log_from_env_or("warn")
        _zenoh_log_on = True


def put_bounded(q: queue.SimpleQueue, raw, capacity: int) -> bool:
    """Put ``raw`` in ``q``; past ``capacity`` drop the oldest. True if one was dropped."""
    q.put(raw)
    if q.qsize() > capacity:
        try:
            q.get_nowait()
            return True
        except queue.Empty:
            pass
    return False


class _Link:
    """What both ends share: session, liveliness, control channel, counters, close()."""

    ROLE: Role
    PEER: Role
    DATA_IN: str            # the key (a Keys field) of the data this end receives
    DATA_TYPE: MsgType      # its message type, the one seq-checked

    def __init__(self, run_id: str, *, config: zenoh.Config, software: str, recording_id: str,
                 data_capacity: int, on_peer_lost: Callable[[], None] | None,
                 on_peer_alive: Callable[[], None] | None,
                 poll_interval_s: float, spin_s: float, rx: str):
        self.keys = Keys.for_run(run_id)  # first: a bad run_id is the first error
        if rx not in RX_MODES:
            raise ValueError(f"rx must be one of {RX_MODES}, not {rx!r}")
        self.rx = rx
        self.capacity = int(data_capacity)
        self.overflow = 0
        self._data_q: queue.SimpleQueue = queue.SimpleQueue()
        self.run_id = run_id
        self.software = software
        self.recording_id = recording_id
        self.poll_interval_s = poll_interval_s
        self.spin_s = spin_s
        self.on_peer_lost = on_peer_lost
        self.on_peer_alive = on_peer_alive
        # Data path: decoded on the caller's thread. Control path: on zenoh's callback thread.
        self.decoder = Decoder(seq_check={self.DATA_TYPE}, accept={self.DATA_TYPE},
                               max_jump=MAX_SEQ_JUMP)
        self.control_decoder = Decoder(seq_check=False, accept=CONTROL_TYPES)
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
        self._dropped_at_loss: dict[str, int] | None = None

        me, peer = self.ROLE.name.lower(), self.PEER.name.lower()
        data_key_in = getattr(self.keys, self.DATA_IN)
        zenoh_log_from_env()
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

    def _publisher(self, key: str, block: bool = False):
        """A data publisher: express, and congestion control DROP (PROTOCOL.md section 2), or
        BLOCK where every frame must arrive and waiting costs no deadline."""
        cc = zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP
        return self.session.declare_publisher(key, express=True, congestion_control=cc)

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
            if self._dropped_at_loss is None:
                self._dropped_at_loss = self.dropped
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
        # BLOCK, not the control publisher's DROP: sent once, and the peer that misses it
        # takes the end for a lost peer (seen beside a second suite: a fsw that exited
        # "plant lost" after a complete flight)
        self.session.put(getattr(self.keys, f"control_{self.ROLE.name.lower()}"),
                         wire.encode_end_of_run(e), express=True,
                         congestion_control=zenoh.CongestionControl.BLOCK)

    # ---- data path -------------------------------------------------------------------------
    def _on_data(self, sample: zenoh.Sample) -> None:  # rx="queue": zenoh's thread
        if put_bounded(self._data_q, sample.payload.to_bytes(), self.capacity):
            self.overflow += 1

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

    def dropped_while_peer_connected(self) -> dict[str, int]:
        """``dropped`` as it was when the peer's liveliness first went (now, if it has not):
        a run's counters end with its flight software's session, whatever comes after it (a
        peer holding the credential may take the freed session while the plant closes)."""
        snap = self._dropped_at_loss
        return dict(snap) if snap is not None else self.dropped

    @property
    def total_dropped(self) -> int:
        """Frames dropped so far, every reason and receive path (cheap: once a frame)."""
        return sum(d.total_dropped for d in self._decoders())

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
            # the liveliness token goes with the session, not before it: undeclared right
            # after an END_OF_RUN, its DELETE reached the peer before the END_OF_RUN in 49 of
            # 200 ends (zenoh 1.10, loopback); closed with the session, in 28 of 900
            for name in ("_alive_sub", "_control_sub", "_data_sub", "_telemetry_sub",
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
