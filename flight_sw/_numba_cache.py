"""Point numba's on-disk cache at a directory keyed by the hash of this project's sources.

numba keys a cached kernel on its own source file only. A kernel that calls a kernel of
another module, or reads another module's global table, keeps running the stale machine code
after that other module changes (the cached predictor kept an old density table here once).
Keying the whole cache on every source file that holds kernels (any file using ``njit``) makes
any edit to kernel code or tables recompile, at the price of one compile after such a change;
edits elsewhere (the CLI, the link) keep the cache. Runs before numba is first imported; a user's own
NUMBA_CACHE_DIR wins.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
_PACKAGES = ("flight_sw", "rt_sim", "links")


def _source_hash() -> str:
    h = hashlib.sha256()
    for pkg in _PACKAGES:
        base = _ROOT / pkg
        if not base.is_dir():
            continue
        for path in sorted(base.rglob("*.py")):
            src = path.read_bytes()
            if b"njit" not in src:
                continue
            h.update(str(path.relative_to(_ROOT)).encode())
            h.update(src)
    return h.hexdigest()[:16]


def configure() -> None:
    if "NUMBA_CACHE_DIR" in os.environ:
        return
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "rtsim" / "numba"
    os.environ["NUMBA_CACHE_DIR"] = str(base / _source_hash())


configure()
