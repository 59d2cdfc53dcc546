"""The flight software as its own process, behind the zenoh link.

    python -m flight_sw --run-id ID --connect tcp/127.0.0.1:PORT [--steering S] [--set K=V]
                        [--mission PATH]

Compiles its kernels and opens its recorder, then says hello (the plant checks protocol
versions, and answers once it is ready itself), then answers every sensor frame with a nozzle
command (and a TELEMETRY frame of its internal signals) until the plant ends the run. If the
plant disappears (liveliness), or falls silent once the run has begun, it says so in one line
and exits non-zero. Run id, endpoint and the run's credential file can also come from the
environment (RTSIM_RUN_ID, RTSIM_ENDPOINT, RTSIM_CREDENTIAL_FILE), as rtsim passes them to any
flight software it starts; so can the mission data load (RTSIM_MISSION_FILE, docs/MISSION.md).

Exit statuses: 0 the plant ended the run; 2 bad arguments; 3 the plant was lost; 4 the
handshake failed (the hello refused, or no plant or answer within --hello-timeout); 5 the
session refused (the plant listens but opened no session with us within 3 s: a wrong
credential, or another process holds the run's one session); 6 the plant ended the run, but
this side saw evidence of a second writer on the plant's keys (a SENSOR seq twice or out of
order, or an END_OF_RUN naming an earlier frame than one that came: forgeries a client-mode
flight software is forwarded behind an open door, PROTOCOL.md section 2); 130 interrupted.
"""
from __future__ import annotations

import argparse
import faulthandler
import gc
import os
import sys
import threading
import time

from flight_sw.config import FswConfig
from flight_sw.core import FlightSoftware
from flight_sw.mission import MISSION_ENV, read_mission
from flight_sw.options import OptionError, parse_assignment
from links import realtime
from links.messages import FswTelemetry
from links.auth import CREDENTIAL_ENV
from links.transport import FswLink, HandshakeError, SessionRefused
from links.zenoh_config import make_config

EXIT_OK, EXIT_USAGE, EXIT_PLANT_LOST, EXIT_HANDSHAKE, EXIT_REFUSED = 0, 2, 3, 4, 5
EXIT_SECOND_WRITER = 6
# No sensor frame for this long once the run has begun, plant alive or not: give up. Paced,
# the plant sends one every 10 ms; in lockstep it waits only for us, but a loaded machine can
# stall it, and the plant's own lockstep timeout (run.lockstep_timeout_s) is 10 s by default.
SILENCE_REALTIME_S = 2.0  # a hung plant is seen by the lease (3 s); this is a live one gone quiet
SILENCE_LOCKSTEP_S = 10.0
START_TIMEOUT_S = 60.0   # from the accepted hello to sensor frame 0 (the plant is warm by then)
# The plant's liveliness DELETE can reach us before the END_OF_RUN it sent before closing
# (zenoh 1.10 on loopback: up to 1.1 ms after it, in 28 of 900 of rtsim's plant's ends, 49 of
# 200 when its token was undeclared before its session closed; links/PROTOCOL.md section 6).
# So a token that goes is the plant lost only if no END_OF_RUN follows within this long.
END_OF_RUN_GRACE_S = 0.25


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="python -m flight_sw", description=__doc__.split("\n")[0])
    ap.add_argument("--run-id", default=os.environ.get("RTSIM_RUN_ID"))
    ap.add_argument("--connect", default=os.environ.get("RTSIM_ENDPOINT"),
                    help="the plant's zenoh endpoint, e.g. tcp/127.0.0.1:7447")
    ap.add_argument("--recording-id", default=os.environ.get("RTSIM_RECORDING_ID", ""))
    ap.add_argument("--steering", choices=("predictive", "logarithmic", "exponential"))
    ap.add_argument("--set", action="append", default=[], metavar="fsw.KEY=VALUE")
    ap.add_argument("--mission", default=os.environ.get(MISSION_ENV) or None, metavar="PATH",
                    help="the mission data load: the weighed vehicle, the motor's lot and the "
                         f"day's sounding (docs/MISSION.md; rtsim hands its path over as "
                         f"{MISSION_ENV}); without one, the nominal vehicle")
    ap.add_argument("--zenoh-config", default=os.environ.get("RTSIM_ZENOH_CONFIG"))
    ap.add_argument("--credential-file", default=os.environ.get(CREDENTIAL_ENV),
                    metavar="PATH", help="the run's credential (a 0600 'user:password' file; "
                    f"rtsim hands its path over as {CREDENTIAL_ENV})")
    ap.add_argument("--allow-remote", action="store_true")
    ap.add_argument("--hello-timeout", type=float, default=90.0,
                    help="how long to keep resending HELLO until the plant answers, s (the "
                         "plant may be compiling, or holding its clock for a live viewer)")
    ap.add_argument("--silence-timeout", type=float, default=None,
                    help="give up when no sensor frame came for this long once the run has "
                         f"begun, s (default {SILENCE_REALTIME_S} with --realtime, else "
                         f"{SILENCE_LOCKSTEP_S})")
    ap.add_argument("--no-telemetry", action="store_true", help="do not send TELEMETRY frames")
    ap.add_argument("--record", default=None, metavar="PATH",
                    help="write this process's part of the run's Rerun recording here")
    ap.add_argument("--live-url", default=None, help="also send it to this viewer (gRPC URL)")
    ap.add_argument("--realtime", action="store_true",
                    help="ask for real-time scheduling (a wall-clock paced run)")
    return ap.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        if not args.run_id or not args.connect:
            raise OptionError("--run-id and --connect (or RTSIM_RUN_ID, RTSIM_ENDPOINT) are needed")
        opts = dict(parse_assignment(s) for s in args.set)
        if args.steering:
            opts["fsw.steering"] = args.steering
        for key in opts:
            if not key.startswith("fsw."):
                raise OptionError(f"{key}: not a flight-software option (fsw.*)")
        cfg = FswConfig.from_options(opts)
        mission = read_mission(args.mission) if args.mission else None
        # the config (and the credential file) are checked before the compile; the session
        # opens after it (no zenoh session is open while a compile hogs the CPU)
        conf = make_config("fsw", connect=[args.connect], user_config_path=args.zenoh_config,
                           allow_remote=args.allow_remote,
                           credential_file=args.credential_file or None)
    except (OptionError, ValueError) as exc:
        print(f"flight_sw: error: {exc}", file=sys.stderr)
        return EXIT_USAGE

    try:
        fsw = FlightSoftware(cfg, mission)
    except OptionError as exc:
        print(f"flight_sw: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    fsw.warm_up()
    lost = threading.Event()
    try:
        link = FswLink(args.run_id, config=conf, software="rtsim-fsw 0.1.0",
                       recording_id=args.recording_id, on_plant_lost=lost.set, rx="channel",
                       telemetry_block=not args.realtime)
    except ValueError as exc:
        print(f"flight_sw: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    recorder = None
    scheduling = "normal"
    try:
        if args.record or args.live_url:       # before the hello: rerun warms up here
            from flight_sw.recorder import FswRecorder   # rerun: only when recording
            recorder = FswRecorder(args.recording_id, args.record, args.live_url)
        if args.realtime:
            scheduling = realtime.elevate()
            gc.collect()
            gc.freeze()
            gc.disable()     # the loop allocates little; a full collection could miss a deadline
        try:
            link.hello(timeout_s=args.hello_timeout)
        except SessionRefused as exc:
            print(f"flight_sw: {exc}", file=sys.stderr)
            return EXIT_REFUSED
        except HandshakeError as exc:
            print(f"flight_sw: {exc}", file=sys.stderr)
            return EXIT_HANDSHAKE
        silence_s = args.silence_timeout or (SILENCE_REALTIME_S if args.realtime
                                             else SILENCE_LOCKSTEP_S)
        return _serve(fsw, link, lost, telemetry=not args.no_telemetry, recorder=recorder,
                      silence_s=silence_s)
    except BaseException as exc:                # Ctrl-C, also from inside a numba kernel
        if realtime.is_interrupt(exc):
            return 130
        raise
    finally:
        realtime.ordinary(scheduling)          # the paced part is over: closing is not
        if recorder is not None:
            recorder.close()
        _close_quickly(link)


def _serve(fsw, link, lost: threading.Event, telemetry: bool, recorder=None,
           silence_s: float = SILENCE_REALTIME_S, start_timeout_s: float = START_TIMEOUT_S,
           end_grace_s: float = END_OF_RUN_GRACE_S) -> int:
    """Answer sensor frames until the run ends or the plant is gone.

    The main thread blocks in the link's fastest receive (no timeout); a watchdog thread ends
    the loop by closing the link when the plant says the run is over, its liveliness token
    goes and no END_OF_RUN follows within ``end_grace_s``, or it falls silent: for
    ``silence_s`` once sensor frames flow, or for ``start_timeout_s`` before the first (the
    silence timer starts at the first frame).
    """
    state = {"why": None, "rx": time.monotonic(), "seq": -1}

    def watchdog() -> None:
        lost_at = None
        while state["why"] is None:
            time.sleep(0.02)
            now = time.monotonic()
            limit = silence_s if state["seq"] >= 0 else start_timeout_s
            if link.peer_end_of_run is not None:
                state["why"] = "end"
            elif lost.is_set() or not link.plant_alive:
                lost_at = now if lost_at is None else lost_at
                if now - lost_at < end_grace_s:
                    continue
                state["why"] = "liveliness lost"
            elif now - state["rx"] > limit:
                state["why"] = (f"no sensor frame for {limit:.1f} s" if state["seq"] >= 0
                                else f"no first sensor frame within {limit:.0f} s")
            else:
                continue
            _close_quickly(link)         # unblocks the receive below

    threading.Thread(target=watchdog, name="fsw-watchdog", daemon=True).start()
    # RTSIM_STALL_DUMP_S=S (diagnosis): every thread's stack on stderr once no frame came for S s
    stall_s = float(os.environ.get("RTSIM_STALL_DUMP_S") or 0.0)
    try:
        while True:
            if stall_s > 0:
                faulthandler.dump_traceback_later(stall_s, repeat=False)
            frame = link.recv_sensor(None)
            if frame is None:
                break
            state["rx"] = time.monotonic()
            cmd = fsw.step(frame.imu, frame.nav, frame.seq)
            link.send_command(cmd)
            if telemetry or recorder is not None:     # after the command: never delays it
                tlm = fsw.tlm
                if telemetry:
                    link.send_telemetry(FswTelemetry.from_dict(frame.seq, frame.t_ns, tlm))
                if recorder is not None:
                    recorder.add_step(frame.seq, frame.t_ns * 1e-9, tlm,
                                      fsw.predictive_updates())
            state["seq"] = frame.seq
    except Exception:                    # the watchdog closed the link under a send
        if state["why"] is None:
            raise
    finally:
        faulthandler.cancel_dump_traceback_later()
    while state["why"] is None and not link.closed:
        time.sleep(0.01)
    why = state["why"] or "link closed"
    if why == "end":
        return _second_writer_status(link, state["seq"])
    print(f"flight_sw: plant lost after frame {state['seq']} ({why})", file=sys.stderr)
    return EXIT_PLANT_LOST


SEQ_EVIDENCE = ("duplicate", "stale", "future")   # the plant sends every seq once, in order


def _second_writer_status(link, last_seq: int) -> int:
    """EXIT_OK, or EXIT_SECOND_WRITER (one line) when sensor frames came with a seq already
    taken or out of range, or the END_OF_RUN names an earlier last frame than one that came
    (one frame of slack: a plant interrupted mid-frame)."""
    bad = sum(link.decoder.dropped[r] for r in SEQ_EVIDENCE)
    eor = link.peer_end_of_run
    early = eor is not None and eor.last_seq + 1 < last_seq
    if not bad and not early:
        return EXIT_OK
    what = [f"{bad} sensor frame(s) with a seq already taken or out of range"] if bad else []
    if early:
        what.append(f"an END_OF_RUN naming frame {eor.last_seq} last, after frame {last_seq}")
    print(f"flight_sw: evidence of a second writer on the plant's keys: {'; '.join(what)}",
          file=sys.stderr)
    return EXIT_SECOND_WRITER


def _close_quickly(link, limit_s: float = 0.1) -> None:
    """Close the link, but never wait long for it: with the plant gone, zenoh's close can
    hang on the dead peer, and this process must be gone within a second."""
    t = threading.Thread(target=link.close, daemon=True)
    t.start()
    t.join(limit_s)


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    # Exit now: with the plant gone, interpreter shutdown can block in zenoh's finalisers.
    os._exit(code)
