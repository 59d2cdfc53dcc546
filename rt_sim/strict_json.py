"""Strict JSON (RFC 8259) for everything rtsim writes for users: summaries, Monte Carlo
statistics, golden summaries and blessings, benchmark results.

A number that is not finite (NaN, +-inf: an estimator column that was never filled, a
percentile of no samples, a real-time factor of a zero wall time) is written ``null``; Python's
``json`` would write the non-standard ``NaN`` / ``Infinity`` that other parsers refuse. The
encoder runs with ``allow_nan=False``, so a value that slips past the conversion is an error
here, not a file no one else can read.
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np


def finite_or_null(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by None (dicts and other mappings, such as
    a ``FlightSummary``, lists and tuples walked, a mapping written as a dict of its items;
    numpy scalars and arrays turned into Python values)."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, (str, int)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, np.ndarray):
        return finite_or_null(obj.tolist())
    if isinstance(obj, np.generic):
        return finite_or_null(obj.item())
    if isinstance(obj, Mapping):
        return {k: finite_or_null(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_null(v) for v in obj]
    return obj


def dumps(obj: Any, **kwargs) -> str:
    """``json.dumps`` of ``obj`` as strict JSON: non-finite numbers as null."""
    return json.dumps(finite_or_null(obj), allow_nan=False, **kwargs)


def write(path: str | Path, obj: Any, **kwargs) -> Path:
    """Write ``obj`` to ``path`` as strict JSON (indented by 2 unless told), newline-ended."""
    kwargs.setdefault("indent", 2)
    path = Path(path)
    path.write_text(dumps(obj, **kwargs) + "\n")
    return path
