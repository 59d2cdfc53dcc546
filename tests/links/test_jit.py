"""One way to compile a kernel (links/jit.py): every numba kernel of both processes is
compiled with ``KERNEL``, which caches it, keeps IEEE division (no exception path) and never
asks for fastmath (the regression tests compare flights bit for bit)."""
from __future__ import annotations

import ast
import math
from pathlib import Path

from numba import njit

from links.jit import KERNEL

ROOT = Path(__file__).resolve().parents[2]


def _njit_uses(tree):
    """(line, its options are **KERNEL) of every njit in a module: calls and bare decorators."""
    calls = {id(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    for n in ast.walk(tree):
        if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "njit":
            # **KERNEL, and beside it only numba's inline hint (no fastmath, no own cache)
            yield n.lineno, (any(k.arg is None and isinstance(k.value, ast.Name)
                                 and k.value.id == "KERNEL" for k in n.keywords)
                             and all(k.arg in (None, "inline") for k in n.keywords))
        elif isinstance(n, ast.Name) and n.id == "njit" and id(n) not in calls \
                and isinstance(n.ctx, ast.Load):
            yield n.lineno, False                   # @njit bare, or njit handed on


def test_every_kernel_is_compiled_with_the_one_option_set():
    uses, bad = 0, []
    for pkg in ("flight_sw", "rt_sim", "links", "bench"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            for line, ok in _njit_uses(ast.parse(path.read_text())):
                uses += 1
                if not ok:
                    bad.append(f"{path.relative_to(ROOT)}:{line}")
    assert uses > 40 and not bad, bad


def test_the_options_cache_divide_as_ieee_and_keep_exact_arithmetic():
    assert KERNEL["cache"] is True and KERNEL["error_model"] == "numpy"
    assert not KERNEL.get("fastmath")

    @njit(**{**KERNEL, "cache": False})
    def ratio(a, b):
        return a / b
    assert ratio(1.0, 0.0) == math.inf and math.isnan(ratio(0.0, 0.0))
