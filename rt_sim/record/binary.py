"""The rerun command-line binary: where it is, and the environment every child of it runs in
(analytics off). The viewers (rt_sim/record/viewer.py) and the file tools
(rt_sim/record/files.py: ``rerun rrd merge``, ``verify``, ``optimize``) start it."""
from __future__ import annotations

import importlib.util
import os
import shutil
from pathlib import Path


def rerun_binary() -> str:
    """The rerun CLI binary itself (not the Python wrapper, which would add a process)."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec and spec.submodule_search_locations:
        exe = Path(list(spec.submodule_search_locations)[0]) / "rerun"
        if exe.is_file():
            return str(exe)
    exe = shutil.which("rerun")
    if exe is None:
        raise RuntimeError("rerun CLI not found (pip install rerun-sdk)")
    return exe


def child_env() -> dict[str, str]:
    env = dict(os.environ)
    env["CI"] = "1"                 # rerun analytics off in this child, whatever the config
    env.setdefault("RUST_LOG", "warn")
    return env
