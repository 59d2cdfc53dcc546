"""``rtsim compare --plot`` (issue 33): the main signals of two flights overlaid, each run in
its own colour and named by scenario/steering/commit; bad input refused before drawing."""
from __future__ import annotations

import os

import numpy as np
import pytest

from rt_sim.cli.main import main
from rt_sim.record.recording import record_flight

# matplotlib's first two cycle colours: run 1 and run 2
C0, C1 = (0x1F, 0x77, 0xB4), (0xFF, 0x7F, 0x0E)


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory, flight):
    d = tmp_path_factory.mktemp("compare")
    pred = record_flight(flight("nominal"), d / "pred.rrd", run_id="p")
    log = record_flight(flight("nominal", "fsw.steering=logarithmic"), d / "log.rrd",
                        run_id="l")
    return pred, log


def _pixels_of(png, rgb) -> int:
    import matplotlib.image as mpimg
    img = (mpimg.imread(png)[:, :, :3] * 255).round().astype(int)
    return int(np.sum(np.all(np.abs(img - np.array(rgb)) <= 8, axis=2)))


def test_compare_plot_draws_both_runs_named_by_run(two_runs, tmp_path, capsys):
    pred, log = two_runs
    png = tmp_path / "cmp.png"
    assert main(["compare", str(pred), str(log), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "nominal/predictive/" in out and "nominal/logarithmic/" in out
    # both runs drawn: where the flights differ (alpha, q-alpha, gamma after the kick) the
    # first run's colour shows from under the second's...
    assert _pixels_of(png, C0) > 600 and _pixels_of(png, C1) > 3000
    # ...which a flight compared with itself hides all but in the legend
    same = tmp_path / "same.png"
    assert main(["compare", str(pred), str(pred), "--plot", str(same)]) == 0
    assert _pixels_of(same, C0) < 200 < 3000 < _pixels_of(same, C1)
    assert "(pred.rrd)" in capsys.readouterr().out          # two runs that read the same
    pdf = tmp_path / "cmp.pdf"
    assert main(["compare", str(pred), str(log), "--plot", str(pdf)]) == 0
    assert pdf.read_bytes()[:5] == b"%PDF-"


def test_compare_refuses_bad_input_and_draws_nothing(two_runs, tmp_path, capsys):
    pred, _log = two_runs
    cut = tmp_path / "cut.rrd"
    data = pred.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    before = sorted(os.listdir(tmp_path))
    for argv, words in (([str(pred), str(cut), "--plot", str(tmp_path / "x.png")], "truncated"),
                        ([str(pred), str(pred), "--plot", str(tmp_path / "x.txt")], ".png"),
                        ([str(pred), "--plot", str(tmp_path / "x.png")], "two recordings"),
                        ([str(pred), str(tmp_path / "nope.rrd"), "--plot",
                          str(tmp_path / "x.png")], "not found")):
        assert main(["compare", *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err, err
    assert sorted(os.listdir(tmp_path)) == before
