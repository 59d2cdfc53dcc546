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

from links.fsw_link import FswLink, FswLinkConfig, HandshakeError, SessionRefused
from links.keys import Keys, check_run_id
from links.link import DEFAULT_POLL_INTERVAL_S, RX_MODES
from links.plant_link import PlantLink, PlantLinkConfig

__all__ = ["PlantLink", "PlantLinkConfig", "FswLink", "FswLinkConfig", "Keys", "HandshakeError",
           "SessionRefused", "check_run_id", "DEFAULT_POLL_INTERVAL_S", "RX_MODES"]
