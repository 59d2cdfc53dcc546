"""``rtsim compare --plot`` (issue 33): the main signals of two flights overlaid, each run in
its own colour and named by scenario/steering/commit; bad input refused before drawing."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from rt_sim.cli.main import main
from rt_sim.record.batch import record_flight

GOLDEN = Path(__file__).resolve().parents[2] / "recordings/golden/nominal-predictive/run.rrd"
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
                          str(tmp_path / "x.png")], "not found"),
                        ([str(pred), str(GOLDEN), "--plot", str(tmp_path / "x.png")],
                         "rtsim-golden")):
        assert main(["compare", *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err, err
    assert sorted(os.listdir(tmp_path)) == before


def test_the_overlay_holds_every_run_under_its_prefix(two_runs, tmp_path):
    """The recording ``rtsim compare`` opens: each run's signals under /runN, named by its
    run, values as recorded; every entity the overlay layout names is there (the
    logarithmic run has no predictive updates: those views hold the predictive run only)."""
    from rt_sim.record import compare
    from rt_sim.record.blueprint import overlay_tabs
    from rt_sim.record.files import read_recording
    from rt_sim.record.files import read_scalars
    pred, log = two_runs
    tables = compare.read_runs([pred, log])
    labels = compare.run_labels(tables, [pred, log])
    out = compare.write_overlay(tables, labels, tmp_path / "overlay.rrd")
    got = read_recording(out, app_id="rtsim")
    assert got.series["/run1/plant/aero/q"][0].startswith("qbar_psf nominal/predictive/")
    assert got.series["/run2/plant/aero/q"][0].startswith("qbar_psf nominal/logarithmic/")
    for prefix, src in (("/run1", pred), ("/run2", log)):
        t, q = read_scalars(src, "/plant/aero/q")["/plant/aero/q"]
        t2, q2 = got.scalars[f"{prefix}/plant/aero/q"]
        assert np.array_equal(q2, q) and np.allclose(t2 * 1e-9, t, rtol=0, atol=1e-12)
    named = set()
    for grid in overlay_tabs(["/run1", "/run2"]):
        for view in grid.contents:
            contents = getattr(view, "contents", None)
            if isinstance(contents, (list, tuple)):           # a time series' entities
                named.update(str(c) for c in contents)
            if str(getattr(view, "origin", "/")) != "/":
                named.add(str(view.origin))
    present = set(got.scalars) | set(got.texts) | {"/runs"}
    missing = {e for e in named - present if not e.startswith("/run2/fsw/predictive/")}
    assert not missing, sorted(missing)
    assert any(e.startswith("/run2/") for e in named) and "/runs" in named
