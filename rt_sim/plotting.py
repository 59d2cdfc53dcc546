"""Matplotlib for the studies' PNG files (the thesis campaign's and the Monte Carlo's)."""
from __future__ import annotations

from pathlib import Path


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (files only, no display)."""
    # imported here, at the first plot: matplotlib is heavy and rtsim's start-up needs none of it
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, title: str, path: Path) -> Path:
    """Title ``fig``, lay it out, write it to ``path`` (110 dpi) and close it."""
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    pyplot().close(fig)
    return path
