"""A stand-in flight software for the exit-status tests: speaks the protocol with FswLink,
answers every sensor frame with a centred nozzle, but answers frames FIRST..LAST-1 only after
DELAY_MS (late, paced), and exits with EXIT once the plant ends the run.

    python tests/slow_fsw.py FIRST LAST DELAY_MS EXIT      (run id, endpoint: RTSIM_* env)
"""
import os
import sys
import time

from links.messages import NozzleCommand
from links.transport import FswLink


def main() -> int:
    first, last, delay_ms, status = (int(a) for a in sys.argv[1:5])
    link = FswLink(os.environ["RTSIM_RUN_ID"], connect=os.environ["RTSIM_ENDPOINT"],
                   credential_file=os.environ.get("RTSIM_CREDENTIAL_FILE"))
    link.hello(timeout_s=120.0)
    while link.peer_end_of_run is None and link.plant_alive:
        frame = link.recv_sensor(0.2)
        if frame is None:
            continue
        if first <= frame.seq < last:
            time.sleep(delay_ms * 1e-3)
        link.send_command(NozzleCommand(frame.seq, frame.t_ns, 0.0, 0.0))
    return status


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    os._exit(code)          # zenoh's finalisers can block once the plant is gone
