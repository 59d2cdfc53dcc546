"""The plant's liveliness DELETE can reach the flight software before the END_OF_RUN the
plant sent before closing (zenoh 1.10: links/PROTOCOL.md section 6). The flight software's
watchdog (flight_sw/__main__.py ``_serve``) then waits ``END_OF_RUN_GRACE_S`` for it: a
complete flight whose END_OF_RUN comes second still exits 0, and a plant that is gone
without one is still "plant lost" (exit 3)."""
from __future__ import annotations

import threading

import flight_sw.__main__ as fsw_main
from links.messages import EndOfRun, EndReason, Role
from links.wire import Decoder


class _PlantGone:
    """A link whose plant token has gone; its END_OF_RUN, if it sent one, is seen only from
    the watchdog's ``eor_from_read``-th look on (it arrives after the DELETE)."""

    def __init__(self, eor_from_read: int | None):
        self.decoder = Decoder()
        self.plant_alive = False
        self.closed = False
        self._reads = 0
        self._eor_from = eor_from_read
        self._woken = threading.Event()

    @property
    def peer_end_of_run(self):
        self._reads += 1
        if self._eor_from is None or self._reads < self._eor_from:
            return None
        return EndOfRun(0, 0, Role.PLANT, EndReason.BURNOUT, 0, "")

    def recv_sensor(self, timeout_s):
        self._woken.wait(30.0)
        return None

    def close(self):
        self.closed = True
        self._woken.set()


def _serve(link, **kw) -> int:
    lost = threading.Event()
    lost.set()
    return fsw_main._serve(None, link, lost, telemetry=False, **kw)


def test_an_end_of_run_after_the_token_went_is_still_the_end(capsys):
    assert _serve(_PlantGone(eor_from_read=2), end_grace_s=30.0) == fsw_main.EXIT_OK
    assert capsys.readouterr().err == ""


def test_without_the_grace_the_same_end_was_taken_for_a_lost_plant(capsys):
    assert _serve(_PlantGone(eor_from_read=2), end_grace_s=0.0) == fsw_main.EXIT_PLANT_LOST
    assert "plant lost after frame -1 (liveliness lost)" in capsys.readouterr().err


def test_a_plant_gone_without_an_end_of_run_is_lost_after_the_grace(capsys):
    assert _serve(_PlantGone(eor_from_read=None), end_grace_s=0.1) == fsw_main.EXIT_PLANT_LOST
    assert "plant lost after frame -1 (liveliness lost)" in capsys.readouterr().err
