"""Where a run came from: the git commit of this checkout and the versions of what it ran on.
Recordings (``/meta/run``, ``/meta/versions``) and golden blessings carry them."""
from __future__ import annotations

import importlib.metadata
import platform
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def git_commit() -> str:
    """``HEAD``'s hash, `` (modified)`` when tracked files differ from it; ``unknown`` when
    this is not a git checkout (an installed package) or git is missing."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                              text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return (head or "unknown") + (" (modified)" if head and dirty else "")


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in ("rtsim", "numpy", "numba", "rerun-sdk", "eclipse-zenoh"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out
