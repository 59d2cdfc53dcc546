"""``rtsim regress --plot DIR`` (issue 33): a failing golden's picture shows the failing
signal beside its golden with the tolerance band; a passing one draws nothing."""
from __future__ import annotations

import os

import numpy as np

from rt_sim.cli.main import main
from rt_sim.studies.regress_plots import BAND_COLOR


def _pixels_of(png, rgb, tol=6) -> int:
    import matplotlib.image as mpimg
    img = (mpimg.imread(png)[:, :, :3] * 255).round().astype(int)
    return int(np.sum(np.all(np.abs(img - np.array(rgb)) <= tol, axis=2)))


def test_a_failing_golden_is_drawn_with_its_tolerance_band(tmp_path, capsys):
    out = tmp_path / "pictures"
    assert main(["regress", "--mode", "batch", "--run", "nominal-predictive",
                 "--set", "fsw.nsteer=12", "--plot", str(out)]) == 1
    text = capsys.readouterr().out
    png = out / "nominal-predictive.png"
    assert f"picture: {png}" in text and os.listdir(out) == ["nominal-predictive.png"]
    band = tuple(round(255 * c) for c in BAND_COLOR)
    red = (0xD6, 0x27, 0x28)                       # tab:red: the flown signal
    assert _pixels_of(png, band) > 20_000          # the band, drawn where it can be seen
    assert _pixels_of(png, red) > 2_000


def test_a_passing_run_draws_nothing_and_a_bad_dir_is_refused(tmp_path, capsys):
    out = tmp_path / "pictures"
    assert main(["regress", "--mode", "batch", "--run", "nominal-predictive",
                 "--plot", str(out)]) == 0
    assert not out.exists() or os.listdir(out) == []
    assert main(["regress", "--plot", str(tmp_path / "no" / "such")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--plot" in err
