"""links/realtime.py: a paced run raises the threads a frame waits on, and only those."""
import json
import os
import subprocess
import sys
from pathlib import Path

from links.realtime import ZENOH_THREADS

ROOT = Path(__file__).resolve().parents[2]

# In a child process: elevating the test process itself would change the suite's scheduling.
CHILD = r'''
import json, os, threading, zenoh
from links import realtime
from links.zenoh_config import free_loopback_port, make_config, tcp_endpoint
s = zenoh.open(make_config("plant", listen=tcp_endpoint(free_loopback_port())))
ready, stop = threading.Event(), threading.Event()
def recorder_like():
    with open(f"/proc/self/task/{threading.get_native_id()}/comm", "w") as fh:
        fh.write("ChunkBatcher::c")        # what rerun names its batcher thread
    ready.set()
    stop.wait(30.0)
t = threading.Thread(target=recorder_like)
t.start()
ready.wait(30.0)
got = realtime.elevate()
pol = [(name, os.sched_getscheduler(tid)) for tid, name in realtime._threads()]
print(json.dumps({"got": got, "main": os.sched_getscheduler(threading.get_native_id()),
                  "threads": pol}))
stop.set()
t.join()
s.close()
'''


def test_only_the_frame_loop_and_zenoh_are_raised():
    out = subprocess.run([sys.executable, "-c", CHILD], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout.strip().splitlines()[-1])
    by_policy = {}
    for name, policy in res["threads"]:
        by_policy.setdefault(name, set()).add(policy)
    zenoh = {name for name in by_policy if name.startswith(ZENOH_THREADS)}
    assert zenoh, by_policy                          # zenoh's threads were found by name
    assert by_policy["ChunkBatcher::c"] == {os.SCHED_OTHER}    # never raised
    raised = {name for name, ps in by_policy.items() if os.SCHED_FIFO in ps}
    if res["got"] == "fifo":                         # root or CAP_SYS_NICE
        assert res["main"] == os.SCHED_FIFO
        # zenoh's threads (one it starts later from an ordinary thread may stay ordinary)
        assert raised & zenoh, by_policy
        assert raised <= zenoh | {"python"}, by_policy   # and nothing but them and the loop
    else:                                            # refused: nothing is FIFO
        assert res["main"] == os.SCHED_OTHER and not raised
