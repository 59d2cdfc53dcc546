"""Point numba's on-disk cache at a directory keyed by the hash of this project's sources.

numba keys a cached kernel on its own source file only. A kernel that calls a kernel of
another module, or reads another module's global table, keeps running the stale machine code
after that other module changes (the cached predictor kept an old density table here once).
Keying the whole cache on every source file that holds kernels (any file using ``njit``), and
on every project module those files import (their constants are frozen into the machine
code: the state-vector slots of flight_sw/state.py, the sensor-vector layout of
links/messages.py), makes any edit to kernel code, tables or layouts recompile, at the price
of one compile after such a change; edits elsewhere (the CLI, the transport) keep the cache.
Runs before numba is first imported; a user's own NUMBA_CACHE_DIR wins.
"""
from __future__ import annotations

import functools
import hashlib
import os
import re
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
_PACKAGES = ("flight_sw", "rt_sim", "links")


_FROM = re.compile(r"^\s*from\s+([\w.]+)\s+import\s+(\([^)]*\)|[^\n]+)", re.M)
_IMPORT = re.compile(r"^\s*import\s+([\w.]+)", re.M)


def _module_file(dotted: str) -> Path | None:
    if dotted.split(".")[0] not in _PACKAGES:
        return None
    path = _ROOT.joinpath(*dotted.split("."))
    for cand in (path.with_suffix(".py"), path / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def _imports(src: str) -> set[Path]:
    """Project modules a source imports (``from a.b import c`` may name module a.b.c)."""
    out = set()
    for mod, names in _FROM.findall(src):
        listed = names.strip("()").replace("\n", " ").split(",")
        for cand in [mod] + [f"{mod}.{n.split()[0]}" for n in listed if n.strip()]:
            f = _module_file(cand)
            if f is not None:
                out.add(f)
    for mod in _IMPORT.findall(src):
        f = _module_file(mod)
        if f is not None:
            out.add(f)
    return out


def kernel_sources() -> list[Path]:
    """Every file with kernels, and every project module they import, transitively."""
    todo = [p for pkg in _PACKAGES if (_ROOT / pkg).is_dir()
            for p in sorted((_ROOT / pkg).rglob("*.py")) if b"njit" in p.read_bytes()]
    seen: set[Path] = set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        todo.extend(_imports(path.read_text(encoding="utf-8")) - seen)
    return sorted(seen)


@functools.cache
def source_hash() -> str:
    """The kernel sources' hash, read once per process, and only when asked for (a user's
    own NUMBA_CACHE_DIR needs it only for cache_file)."""
    h = hashlib.sha256()
    for path in kernel_sources():
        h.update(str(path.relative_to(_ROOT)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def configure() -> None:
    if "NUMBA_CACHE_DIR" in os.environ:
        return
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "rtsim" / "numba"
    os.environ["NUMBA_CACHE_DIR"] = str(base / source_hash())


def cache_file(name: str) -> Path:
    """A file beside the kernels for a table computed from them (the kick table), named with
    the sources' hash: an edit to kernel code, or a user's own NUMBA_CACHE_DIR shared across
    versions, never hands back a stale one."""
    return Path(os.environ["NUMBA_CACHE_DIR"]) / f"{name}-{source_hash()}.npz"


configure()
