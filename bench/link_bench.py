"""Link benchmark: codec cost, and the plant -> fsw -> plant round trip over zenoh beside a raw
TCP socket ping-pong (the floor), measured in one run, interleaved, on 127.0.0.1.

    python -m bench.link_bench            # prints the results
    from bench.link_bench import run; run(results)   # appends {name, value, unit, baseline}

Round trip: the plant (this process) publishes a 188-byte SENSOR frame; a second process
(``--echo-zenoh``) receives it with ``FswLink.recv_sensor``, decodes it and answers with a
60-byte COMMAND; the plant receives and decodes it with ``PlantLink.recv_command``. Variants
(``ZENOH_VARIANTS``, both sides alike, each its own pair of sessions and echo process):

* ``zenoh``: the default receive mode (``rx="queue"``) with bounded waits: what rtsim runs;
* ``zenoh_channel_poll``: ``rx="channel"`` with bounded waits (``try_recv`` polling);
* ``zenoh_channel_block``: ``rx="channel"`` with unbounded blocking ``recv()``: the fastest
  zenoh can do from Python here, for reference.

The zenoh floor (``measure_floor``): two raw zenoh sessions with the project's configuration
and the run's credential, a blocking ping-pong with nothing else, back to back and every 10 ms
(``link.zenoh_pingpong_floor_rtt_*``, ``link.zenoh_pingpong_floor_10ms_rtt_*``; baseline: the
same without the credential). What a flight's round trip cannot go below. A realtime flight's
two processes run elevated (SCHED_FIFO where granted, links/realtime.py), so its floor is the
10 ms ping-pong elevated likewise (``link.zenoh_pingpong_floor_10ms_realtime_rtt_*``).

The TCP floor: the same byte counts over a plain TCP socket pair (``--echo-tcp``, TCP_NODELAY,
blocking reads, no decoding). ``baseline`` of a link entry is the floor's value, measured in
the same run, interleaved in rounds with the zenoh variants, one frame every ~1 ms.
"""
from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
import timeit
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from links import wire  # noqa: E402
from links.messages import ImuFrame, NavFrame, NozzleCommand, SensorFrame  # noqa: E402
from rt_sim import strict_json

SENSOR_BYTES = wire.FRAME_SIZES[wire.MsgType.SENSOR]
COMMAND_BYTES = wire.FRAME_SIZES[wire.MsgType.COMMAND]
N_FRAMES = 2000
ROUNDS = 4
WARMUP = 50
GAP_S = 0.0008
TIMEOUT_S = 0.5
# plant/fsw receive mode and wait of each zenoh variant (both sides use the same)
ZENOH_VARIANTS = {
    "zenoh": ("queue", "bounded"),                # the default: bounded waits on a queue
    "zenoh_channel_poll": ("channel", "bounded"),  # ring channel, bounded poll
    "zenoh_channel_block": ("channel", "block"),   # ring channel, unbounded recv(): fastest
}


def _frame(k: int) -> SensorFrame:
    t = k * 10_000_000
    return SensorFrame(k, ImuFrame(t, (0.1, -32.2, 0.01), (1e-4, 2e-4, -3e-4), 0.001, -0.002),
                       NavFrame(t, (100.0 + k, 0.5, 2000.0 + k), (10.0, 0.1, 300.0), 2000.0 + k,
                                (0.7071067811865476, 0.0, -0.7071067811865476, 0.0)))


def _pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))] if s else float("nan")


# ---- codec ---------------------------------------------------------------------------------

def codec_costs(number: int = 20000) -> dict[str, float]:
    f = _frame(7)
    c = NozzleCommand(7, 70_000_000, 0.01, -0.02)
    sb, cb = wire.encode_sensor(f), wire.encode_command(c)
    d = wire.Decoder(seq_check=False)
    out = {}
    for name, fn in (("encode_sensor", lambda: wire.encode_sensor(f)),
                     ("decode_sensor", lambda: d.decode(sb)),
                     ("encode_command", lambda: wire.encode_command(c)),
                     ("decode_command", lambda: d.decode(cb))):
        out[name] = min(timeit.repeat(fn, number=number, repeat=3)) / number * 1e6
    return out


# ---- echo processes ------------------------------------------------------------------------

def _echo_tcp(port: int) -> None:
    with socket.create_connection(("127.0.0.1", port)) as s:
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        reply = bytes(COMMAND_BYTES)
        buf = bytearray(SENSOR_BYTES)
        view = memoryview(buf)
        while True:
            got = 0
            while got < SENSOR_BYTES:
                n = s.recv_into(view[got:], SENSOR_BYTES - got)
                if n == 0:
                    return
                got += n
            s.sendall(reply)


def _echo_zenoh(port: int, run_id: str, rx: str, wait: str) -> None:
    """The second process: a minimal flight software answering every sensor frame."""
    from links.transport import FswLink
    from links.zenoh_config import tcp_endpoint

    fsw = FswLink(run_id, connect=tcp_endpoint(port), software="link_bench echo", rx=rx)
    try:
        fsw.hello(timeout_s=10.0)
        watcher = None
        if wait == "block":
            def watch() -> None:  # close from a Python thread when the plant ends or vanishes
                while not fsw.closed:
                    if fsw.wait_end_of_run(0.1) is not None or not fsw.plant_alive:
                        break
                fsw.close()

            watcher = threading.Thread(target=watch, daemon=True)
            watcher.start()
        while True:
            s = fsw.recv_sensor(timeout_s=None if wait == "block" else 0.2)
            if s is None:
                if fsw.closed or fsw.peer_end_of_run is not None or not fsw.plant_alive:
                    break
                continue
            fsw.send_command(NozzleCommand(s.seq, s.t_ns, 0.001, -0.001))
        if watcher is not None:
            watcher.join(5.0)
    finally:
        fsw.close()


# ---- the floor: zenoh alone, with the project's own configuration ---------------------------
# A ping-pong between two raw zenoh sessions configured by links.zenoh_config.make_config (the
# plant's and the flight software's, with the run's credential and ACL as rtsim flies them):
# express publishers, RingChannel subscribers and blocking recv(), no link classes, no
# codec, no simulation. Back to back (the lockstep case) and one exchange every 10 ms (the
# paced case: the machine idles between frames, as it does in a realtime flight).
FLOOR_FRAMES = 2000
FLOOR_GAPS_S = {"": 0.0, "_10ms": 0.010}
FLOOR_END = b"end"


def _floor_configs(port: int, run_id: str, credential):
    from links.zenoh_config import make_config, tcp_endpoint
    ep = tcp_endpoint(port)
    return (make_config("plant", listen=[ep], credential_file=credential, run_id=run_id),
            make_config("fsw", connect=[ep], credential_file=credential))


def _echo_floor(port: int, run_id: str, credential: str, elevate: bool = False) -> None:
    import zenoh

    from links import realtime
    from links.keys import Keys
    keys = Keys.for_run(run_id)
    with zenoh.open(_floor_configs(port, run_id, credential or None)[1]) as s:
        pub = s.declare_publisher(keys.command, express=True)
        sub = s.declare_subscriber(keys.sensors, zenoh.handlers.RingChannel(16))
        granted = realtime.elevate() if elevate else "normal"
        reply = bytes(COMMAND_BYTES)
        try:
            while sub.recv().payload.to_bytes() != FLOOR_END:
                pub.put(reply)
        finally:
            realtime.ordinary(granted)


def measure_floor(n_frames: int = FLOOR_FRAMES, credential: bool = True,
                  gaps: dict[str, float] = FLOOR_GAPS_S,
                  elevate: bool = False) -> dict[str, dict]:
    """Round trip (us) of the zenoh ping-pong floor, per ``gaps`` entry: p50, p99, n.
    ``elevate``: both processes scheduled as a paced flight's (links/realtime.py) while they
    ping, as the floor of a realtime flight's round trip."""
    import tempfile

    import zenoh

    from links import realtime
    from links.auth import write_credentials
    from links.keys import Keys
    from links.zenoh_config import free_loopback_port

    port, run_id = free_loopback_port(), f"floor{os.getpid()}"
    keys = Keys.for_run(run_id)
    with tempfile.TemporaryDirectory() as tmp:
        cred = ""
        if credential:
            cred = os.path.join(tmp, "credential")
            write_credentials(cred)
        proc = None
        with zenoh.open(_floor_configs(port, run_id, cred or None)[0]) as s:
            pub = s.declare_publisher(keys.sensors, express=True)
            sub = s.declare_subscriber(keys.command, zenoh.handlers.RingChannel(16))
            try:
                proc = _spawn("--echo-floor", str(port), run_id, cred or "-",
                              *(["--elevate"] if elevate else []))
                payload = bytes(SENSOR_BYTES)
                deadline = time.monotonic() + 15.0
                while True:                       # until the echo is connected and answers
                    pub.put(payload)
                    time.sleep(0.05)
                    if sub.try_recv() is not None:
                        break
                    if time.monotonic() > deadline or proc.poll() is not None:
                        raise RuntimeError("the zenoh floor echo did not answer")
                while sub.try_recv() is not None:
                    pass
                out = {}
                now = time.perf_counter_ns
                granted = realtime.elevate() if elevate else "normal"
                try:
                    for name, gap in gaps.items():
                        xs = []
                        for i in range(n_frames + WARMUP):
                            t0 = now()
                            pub.put(payload)
                            sub.recv()
                            if i >= WARMUP:
                                xs.append((now() - t0) / 1e3)
                            if gap:
                                time.sleep(gap)
                        out[name] = {"p50": _pct(xs, 0.50), "p99": _pct(xs, 0.99),
                                     "n": len(xs)}
                finally:
                    realtime.ordinary(granted)      # the rest of the bench is not paced
                pub.put(FLOOR_END)
                return out
            finally:
                if proc is not None:
                    try:
                        proc.wait(5.0)
                    except subprocess.TimeoutExpired:
                        proc.kill()
                        proc.wait(5.0)


# ---- the measurement -----------------------------------------------------------------------

def _spawn(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "bench.link_bench", *args], cwd=str(ROOT),
                            stdin=subprocess.DEVNULL)


def measure_rtt(n_frames: int = N_FRAMES, rounds: int = ROUNDS) -> dict[str, dict]:
    from links.transport import PlantLink
    from links.zenoh_config import free_loopback_port, tcp_endpoint

    run_id = f"bench{os.getpid()}"
    procs: list[subprocess.Popen] = []
    lsock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    conn = None
    plants: dict = {}
    try:
        lsock.bind(("127.0.0.1", 0))
        lsock.listen(1)
        lsock.settimeout(10.0)
        procs.append(_spawn("--echo-tcp", str(lsock.getsockname()[1])))
        conn, _ = lsock.accept()
        conn.settimeout(TIMEOUT_S)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

        for name, (rx, wait) in ZENOH_VARIANTS.items():
            port = free_loopback_port()
            plants[name] = PlantLink(f"{run_id}{name}", listen=tcp_endpoint(port), rx=rx,
                                     software="link_bench plant")
            procs.append(_spawn("--echo-zenoh", str(port), f"{run_id}{name}", rx, wait))
        for name, plant in plants.items():
            if plant.wait_for_fsw(15.0) is None:
                raise RuntimeError(f"the zenoh echo process ({name}) did not say hello")

        payload = bytes(SENSOR_BYTES)
        rbuf = bytearray(COMMAND_BYTES)
        rview = memoryview(rbuf)

        def tcp_once(_k: int) -> bool:
            conn.sendall(payload)
            got = 0
            while got < COMMAND_BYTES:
                n = conn.recv_into(rview[got:], COMMAND_BYTES - got)
                if n == 0:
                    return False
                got += n
            return True

        def zenoh_once(plant, wait):
            timeout = None if wait == "block" else TIMEOUT_S
            seq = [0]

            def once(_k: int) -> bool:
                k = seq[0]
                seq[0] += 1
                plant.publish_sensor(_frame(k))
                while True:
                    c = plant.recv_command(timeout)
                    if c is None:
                        return False
                    if c.seq == k:
                        return True
            return once

        variants = {"tcp": tcp_once}
        for name, (_rx, wait) in ZENOH_VARIANTS.items():
            variants[name] = zenoh_once(plants[name], wait)
        samples: dict[str, list[float]] = {v: [] for v in variants}
        lost = {v: 0 for v in variants}
        per_round = max(1, n_frames // rounds)
        now = time.perf_counter_ns
        for _ in range(rounds):
            for name, once in variants.items():
                for i in range(per_round + WARMUP):
                    t0 = now()
                    ok = once(i)
                    t1 = now()
                    if not ok:
                        lost[name] += 1
                    elif i >= WARMUP:
                        samples[name].append((t1 - t0) / 1e3)
                    time.sleep(GAP_S)
        out = {}
        for name, xs in samples.items():
            out[name] = {"p50": _pct(xs, 0.50), "p99": _pct(xs, 0.99), "max": max(xs),
                         "n": len(xs), "lost": lost[name]}
        for name, plant in plants.items():
            out[name]["dropped"] = sum(plant.dropped.values())
            plant.send_end_of_run(detail="bench done")
        return out
    finally:
        if conn is not None:
            conn.close()
        lsock.close()
        if plants:
            time.sleep(0.05)
        for plant in plants.values():
            plant.close()
        for p in procs:
            try:
                p.wait(5.0)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5.0)


def run(results: list) -> list:
    """Measure and append ``{name, value, unit, baseline}`` dicts to ``results``."""
    codec = codec_costs()
    for name, us in codec.items():
        results.append({"name": f"link.{name}", "value": round(us, 3), "unit": "us/frame",
                        "baseline": None})
    results.append({"name": "link.codec_per_cycle", "value": round(sum(codec.values()), 3),
                    "unit": "us", "baseline": None})
    rtt = measure_rtt()
    tcp = rtt["tcp"]
    for q in ("p50", "p99"):
        results.append({"name": f"link.tcp_floor_rtt_{q}", "value": round(tcp[q], 1),
                        "unit": "us", "baseline": None})
        for name in ZENOH_VARIANTS:
            results.append({"name": f"link.{name}_rtt_{q}", "value": round(rtt[name][q], 1),
                            "unit": "us", "baseline": round(tcp[q], 1)})
    results.append({"name": "link.zenoh_rtt_max", "value": round(rtt["zenoh"]["max"], 1),
                    "unit": "us", "baseline": round(tcp["max"], 1)})
    results.append({"name": "link.zenoh_rtt_frames", "value": rtt["zenoh"]["n"],
                    "unit": "frames", "baseline": tcp["n"]})
    results.append({"name": "link.zenoh_rtt_lost",
                    "value": sum(rtt[v]["lost"] for v in ZENOH_VARIANTS),
                    "unit": "frames", "baseline": tcp["lost"]})
    results.append({"name": "link.zenoh_rtt_dropped",
                    "value": sum(rtt[v]["dropped"] for v in ZENOH_VARIANTS),
                    "unit": "frames", "baseline": None})
    floor = measure_floor()
    plain = measure_floor(credential=False)
    for gap in FLOOR_GAPS_S:
        for q in ("p50", "p99"):
            results.append({"name": f"link.zenoh_pingpong_floor{gap}_rtt_{q}",
                            "value": round(floor[gap][q], 1), "unit": "us",
                            "baseline": {"name": "without the run's credential and ACL",
                                         "value": round(plain[gap][q], 1), "unit": "us"}})
    # the floor of a realtime flight's round trip: paced, and scheduled as its processes are
    paced = {"_10ms": FLOOR_GAPS_S["_10ms"]}
    rt = measure_floor(gaps=paced, elevate=True)["_10ms"]
    for q in ("p50", "p99"):
        results.append({"name": f"link.zenoh_pingpong_floor_10ms_realtime_rtt_{q}",
                        "value": round(rt[q], 1), "unit": "us",
                        "baseline": {"name": "the same unelevated",
                                     "value": round(floor["_10ms"][q], 1), "unit": "us"}})
    return results


def main(argv: list[str]) -> int:
    if argv[:1] == ["--echo-tcp"]:
        _echo_tcp(int(argv[1]))
        return 0
    if argv[:1] == ["--echo-floor"]:
        _echo_floor(int(argv[1]), argv[2], "" if argv[3] == "-" else argv[3],
                    elevate="--elevate" in argv[4:])
        return 0
    if argv[:1] == ["--echo-zenoh"]:
        _echo_zenoh(int(argv[1]), argv[2], argv[3], argv[4])
        return 0
    results: list = []
    run(results)
    for r in results:
        print(strict_json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
