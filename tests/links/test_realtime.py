"""links/realtime.py: a paced run raises every thread of its process while it paces, and puts
them back once its frames are over."""
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# In a child process: elevating the test process itself would change the suite's scheduling.
CHILD = r'''
import json, os, threading, zenoh
from links import realtime
from links.zenoh_config import free_loopback_port, make_config, tcp_endpoint
s = zenoh.open(make_config("plant", listen=tcp_endpoint(free_loopback_port())))
ready, stop = threading.Event(), threading.Event()
def other():
    ready.set()
    stop.wait(30.0)
t = threading.Thread(target=other)
t.start()
ready.wait(30.0)
def policies():
    return sorted({os.sched_getscheduler(tid) for tid in realtime._threads()})
got = realtime.elevate()
during = policies()
realtime.ordinary(got)
print(json.dumps({"got": got, "during": during, "after": policies()}))
stop.set()
t.join()
s.close()
'''


def test_every_thread_is_raised_while_pacing_and_put_back_after():
    out = subprocess.run([sys.executable, "-c", CHILD], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout.strip().splitlines()[-1])
    if res["got"] == "fifo":                         # root or CAP_SYS_NICE
        # (zenoh's threads, the recorder's and Python's: an ordinary one the loop waits on
        # through the GIL or a queue would stall it)
        assert res["during"] == [os.SCHED_FIFO], res
    else:                                            # refused: nothing is FIFO
        assert os.SCHED_FIFO not in res["during"], res
    assert res["after"] == [os.SCHED_OTHER], res



# a stand-in flight software started through a shell (its child), with a thread of its own
_FSW = ("import os, threading, time; t = threading.Thread(target=time.sleep, args=(30,)); "
        "t.start(); print(os.getpid(), flush=True); time.sleep(30)")


def _can_fifo() -> bool:
    """Can a process here take SCHED_FIFO at all (asked in a child: the suite keeps its own)?"""
    code = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))"
    return subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_the_flight_software_started_gets_what_the_plant_got_and_loses_it_after():
    from links import realtime
    p = subprocess.Popen(["sh", "-c", f'{sys.executable} -c "{_FSW}"; true'], cwd=ROOT,
                         stdout=subprocess.PIPE, text=True)
    child = int(p.stdout.readline())
    try:
        from links.procfs import threads
        tids = threads(p.pid)
        assert p.pid in tids and child in tids and len(tids) >= 3   # the shell's child too
        got = realtime.elevate_process(p.pid, "fifo")
        if _can_fifo():
            assert got == "fifo"
            assert {os.sched_getscheduler(t) for t in tids} == {os.SCHED_FIFO}
            realtime.ordinary_process(p.pid, got)
            assert {os.sched_getscheduler(t) for t in tids} == {os.SCHED_OTHER}
        else:
            assert got.startswith("normal ("), got                    # and says why
        assert realtime.elevate_process(p.pid, "normal").startswith("normal (the plant")
    finally:
        os.kill(child, 9)
        p.wait()
