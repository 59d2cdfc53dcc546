"""No run credential outlives its run by more than the next rtsim start (links/auth.py,
``remove_stale_credentials``): a SIGKILLed plant cannot remove its credential folder, so the
next linked run removes the folders of dead runs, and only those."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

from links import auth
from links.procfs import process_start
from rt_sim.api import fly_scenario
from rt_sim.run.options import FlyOptions
from rt_sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
KILLED_PLANTS = 10

# a stand-in for a plant: makes its run's credential as the plant does, says where, waits
_HOLDER = ("import sys, time; from links.auth import RunCredential; "
           "c = RunCredential.create(sys.argv[1]); print(c.path, flush=True); time.sleep(120)")


def _holder(run_id: str, env: dict) -> tuple[subprocess.Popen, Path]:
    p = subprocess.Popen([sys.executable, "-c", _HOLDER, run_id], cwd=ROOT, env=env,
                         stdout=subprocess.PIPE, text=True)
    return p, Path(p.stdout.readline().strip())


def _folders(base: Path) -> list[Path]:
    return sorted(p for p in base.iterdir() if p.name.startswith("rtsim-"))


def test_dead_runs_credentials_go_at_the_next_start_and_a_live_ones_stay(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))
    env = dict(os.environ, XDG_RUNTIME_DIR=str(tmp_path))
    killed = []
    for i in range(KILLED_PLANTS):
        p, path = _holder(f"killed{i}", env)
        assert path.exists() and path.parent.parent == tmp_path
        p.send_signal(signal.SIGKILL)
        p.wait()
        killed.append(path.parent)
    live, live_path = _holder("alive", env)
    # a folder whose owner pid was reused by another process (this one): another start time
    reused = tmp_path / "rtsim-reused-x"
    reused.mkdir(mode=0o700)
    (reused / auth.OWNER_FILE).write_text(f"{os.getpid()} 1\n")
    # one without an owner file (nothing can be told about it) and one of this very process
    legacy = tmp_path / "rtsim-legacy-x"
    legacy.mkdir(mode=0o700)
    mine = auth.RunCredential.create("mine")
    try:
        assert all(k.exists() for k in killed)
        rec = fly_scenario(load_scenario("nominal", ["run.stop_s=0.3"]),
                         FlyOptions(mode="lockstep", no_record=True))
        assert rec.summary["outcome"] == "ok", dict(rec.summary)
        left = _folders(tmp_path)
        assert not any(k.exists() for k in killed)       # the goal: 0 of the 10 left
        assert not reused.exists()
        assert left == sorted([live_path.parent, legacy, mine.path.parent]), left
        assert live_path.read_text().startswith("fsw:")  # a live run's secret is untouched
    finally:
        live.kill()
        live.wait()
        mine.remove()


def test_the_owner_file_names_the_process_and_its_start(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))
    cred = auth.RunCredential.create("owner")
    try:
        pid, start = (cred.path.parent / auth.OWNER_FILE).read_text().split()
        assert int(pid) == os.getpid() and start == process_start(os.getpid())
        assert oct((cred.path.parent / auth.OWNER_FILE).stat().st_mode & 0o777) == "0o600"
        assert auth.remove_stale_credentials() == []       # alive: stays
        assert cred.path.exists()
    finally:
        cred.remove()


def test_only_folders_this_user_owns_and_real_directories_are_touched(tmp_path):
    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / auth.OWNER_FILE).write_text("999999999 1\n")     # a dead owner
    link = tmp_path / "rtsim-link-x"
    link.symlink_to(target, target_is_directory=True)
    plain = tmp_path / "rtsim-file-x"
    plain.write_text("999999999 1\n")
    assert auth.remove_stale_credentials(tmp_path) == []
    assert link.is_symlink() and target.exists() and plain.exists()
    dead = tmp_path / "rtsim-dead-x"
    dead.mkdir()
    (dead / auth.OWNER_FILE).write_text("999999999 1\n")
    assert auth.remove_stale_credentials(tmp_path) == [dead]
