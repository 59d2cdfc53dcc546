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


def test_view_holds_each_failing_signal_beside_its_golden_and_band(tmp_path):
    """What ``rtsim regress --view`` opens: per compared signal the golden, the flown signal
    and the band's edges (golden -+ its tolerance), the deviation with the band about zero;
    the tab opens on the first signal out of tolerance."""
    import rerun.blueprint as rrb

    from rt_sim.record.files import read_recording
    from rt_sim.studies import regress
    from rt_sim.studies.regress_plots import band
    from rt_sim.studies.regress_view import failing_order, failures_blueprint, write_failures
    (rep,) = regress.regress(["fsw.nsteer=12"], mode="batch", only=["nominal-predictive"])
    out = write_failures([rep], tmp_path / "failures.rrd")
    got = read_recording(out, app_id="rtsim")
    c = rep.curves
    moved = {rep.first.signal, rep.worst.signal, *rep.first.also}
    for j, sig in enumerate(c.names):
        t, v = got.scalars[f"/nominal-predictive/{sig}"]
        assert got.series[f"/nominal-predictive/{sig}"] == ("golden - tol", "golden + tol",
                                                             "golden", "flown")
        g = c.golden[:, j]
        half = band(g, c.tolerances[sig])
        assert np.array_equal(v[:, 2], g, equal_nan=True)
        assert np.array_equal(v[:, 0], g - half, equal_nan=True)
        assert np.array_equal(v[:, 1], g + half, equal_nan=True)
        _t, dev = got.scalars[f"/nominal-predictive/{sig}/deviation"]
        assert np.allclose(dev[:, 0], v[:, 3] - g, equal_nan=True)
        assert np.count_nonzero(np.abs(dev[:, 0]) > half) > 0 or sig not in moved
    assert "FAIL nominal-predictive" in got.texts["/nominal-predictive/report"]
    order = failing_order(rep)
    assert order[0] == rep.first.signal and order[1] == rep.worst.signal
    assert sorted(order) == sorted(c.names)
    # the first view of the tab is the first signal out of tolerance
    bp = failures_blueprint([rep])
    tab = bp.root_container.contents[0]
    first = tab.contents[0].contents[0].contents[0]
    assert isinstance(first, rrb.TimeSeriesView)
    assert list(map(str, first.contents)) == [f"/nominal-predictive/{rep.first.signal}"]
