"""Recorded-run regression: golden recordings, signal-by-signal comparison, sensor replay.

Golden runs live in ``recordings/golden/<name>/``: ``run.rrd`` (a Rerun recording, read back
with rerun's own reader), ``scenario.toml`` and ``summary.json`` it came from. Beside them,
``tolerances.toml`` (per-signal absolute and relative tolerances, reviewed like code) and
``BLESSINGS.json`` (why and at which commit each blessing happened).

What a golden holds, and why (a few hundred kB each):

* ``/golden/compare``: the signals a reviewer compares, every 10th frame (10 Hz, the steering
  rate: fast enough to place a divergence to 0.1 s, small enough to keep the files small):
  plant truth (altitude, speed, gamma, theta, q, q-alpha, alpha, mass, nozzle) and flight
  software (gamma and alpha commands, alpha estimate, thrust and mass estimates, nozzle
  commands).
* ``/golden/sensor`` and ``/golden/command``: every sensor frame sent and every command
  applied, at 100 Hz and full float64 precision: what ``replay`` feeds a flight software and
  compares its answers with.
"""
from __future__ import annotations

import json
import math
import time
import tomllib
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flight_sw.options import flatten, parse_assignment, validate
from links.messages import FRAME_PERIOD_NS, FRAME_S, EndReason
from rt_sim import strict_json
from rt_sim.plant import kernel as plant
from rt_sim.record import names
from rt_sim.provenance import git_commit
from rt_sim.run import wiring
from rt_sim.run.linked import linked_session
from rt_sim.run.loop import run_frames
from rt_sim.run.options import FlyOptions, LinkOptions
from rt_sim.scenario import SCHEMA, Scenario, load_scenario

GOLDEN_DIR = Path(__file__).resolve().parents[2] / "recordings" / "golden"
COMPARE_EVERY = 10

# (name, scenario, overrides): the chosen set of lockstep runs
GOLDEN_RUNS = (
    ("nominal-predictive", "nominal", ("fsw.steering=predictive",)),
    ("nominal-logarithmic", "nominal", ("fsw.steering=logarithmic",)),
    ("thrust110-predictive", "thrust110", ("fsw.steering=predictive",)),
    ("launch118-headwind-predictive", "launch118",
     ("fsw.steering=predictive", "wind.profile=thesis99", "wind.direction=head")),
    # the program's mode: a mission data load and a measured sounding (load relief, the lead,
    # the path through the wind, the raised steering gain, steering to 2 s before burnout)
    ("sounding-model-wind-predictive", "nominal",
     ("fsw.steering=predictive", "mission.load=vehicle", "mission.sounding=measured",
      "mission.sounding_step_ft=250", "wind.profile=model", "wind.seed=3")),
)

DEG = 180.0 / math.pi
# (name, source, column or key, scale): what /golden/compare holds, in this order
COMPARE_SIGNALS = (
    ("alt_ft", "truth", plant.T_ALT, 1.0),
    ("vel_fps", "truth", plant.T_VEL, 1.0),
    ("gamma_deg", "truth", plant.T_GAMMA, DEG),
    ("theta_deg", "truth", plant.T_THETA, DEG),
    ("qbar_psf", "truth", plant.T_QBAR, 1.0),
    ("qalpha_deg_psf", "truth", plant.T_QALPHA, 1.0),
    ("alpha_deg", "truth", plant.T_ALPHA, DEG),
    ("mass_slug", "truth", plant.T_MASS, 1.0),
    ("nozzle_pitch_deg", "truth", plant.T_NOZ_P, DEG),
    ("nozzle_yaw_deg", "truth", plant.T_NOZ_Y, DEG),
    ("gamma_cmd_deg", "fsw", "gamma_cmd_rad", DEG),
    ("alpha_cmd_deg", "fsw", "alpha_cmd_rad", DEG),
    ("alpha_est_deg", "fsw", "alpha_est_rad", DEG),
    ("thrust_est_lbf", "fsw", "thrust_est_lbf", 1.0),
    ("mass_est_slug", "fsw", "mass_est_slug", 1.0),
    ("nozzle_cmd_pitch_deg", "fsw", "nozzle_cmd_pitch_rad", DEG),
    ("nozzle_cmd_yaw_deg", "fsw", "nozzle_cmd_yaw_rad", DEG),
)
COMMAND_SIGNALS = ("nozzle_cmd_pitch_deg", "nozzle_cmd_yaw_deg")


class GoldenError(ValueError):
    """A golden that is missing, truncated or of another format: one line for the user."""


@dataclass
class Divergence:
    signal: str
    t_s: float
    golden: float
    flown: float
    ratio: float = math.inf                    # deviation / tolerance
    also: tuple[str, ...] = ()                 # other signals out at the same sample


@dataclass
class Curves:
    """A comparison's inputs: the golden's (t, rows x names) and the flown's, and each
    signal's (abs, rel) tolerance."""
    names: tuple[str, ...]
    t_golden: np.ndarray
    golden: np.ndarray
    t_flown: np.ndarray
    flown: np.ndarray
    tolerances: dict[str, tuple[float, float]]


# what a GNC engineer asks first of a changed flight: the thesis's two numbers
HEADLINE = (("q_err_psf", "Q_err", "psf"), ("max_qalpha_deg_psf", "max q-alpha", "deg psf"))


def unit_of(signal: str) -> str:
    """The unit a compared signal's name ends in (``qalpha_deg_psf`` -> ``deg psf``)."""
    return names.unit_of(signal)


@dataclass
class Report:
    name: str
    passed: bool
    first: Divergence | None              # the first (time, signal) out of tolerance
    worst: Divergence | None              # the largest |deviation| / tolerance
    n_signals: int
    # (label, unit, golden, flown) of HEADLINE, when both summaries have them
    headline: tuple[tuple[str, str, float, float], ...] = ()
    curves: "Curves | None" = None        # what was compared, for a picture (regress_plots)

    def line(self) -> str:
        if self.passed:
            return f"PASS {self.name}: {self.n_signals} signals within tolerance"
        f = self.first
        w = self.worst
        also = f" (also {', '.join(f.also)})" if f.also else ""
        uf, uw = unit_of(f.signal), unit_of(w.signal)
        return (f"FAIL {self.name}: first divergence at t = {f.t_s:.2f} s in {f.signal} "
                f"(golden {f.golden:.10g}, flown {f.flown:.10g} {uf}){also}; worst {w.signal} "
                f"at t = {w.t_s:.2f} s, off by {abs(w.flown - w.golden):.4g} {uw} "
                f"({w.ratio:.3g} x its tolerance)")

    def table(self) -> list[str]:
        """The report as the lines a GNC engineer reads: the headline numbers' change, the
        first signal out of tolerance and the worst deviation, each in its unit."""
        lines = [f"{'PASS' if self.passed else 'FAIL'} {self.name}"]
        for label, unit, g, f in self.headline:
            lines.append(f"    {label:<26} {g:>12,.2f} -> {f:>12,.2f} {unit:<8} "
                         f"({f - g:+,.2f})")
        if self.passed:
            lines.append(f"    {self.n_signals} signals within tolerance")
            return lines
        for what, d in (("first out of tolerance", self.first), ("worst", self.worst)):
            u = unit_of(d.signal)
            lines.append(f"    {what:<26} {d.signal} at t = {d.t_s:.2f} s: {d.flown:.6g} {u} "
                         f"(golden {d.golden:.6g}, off by {abs(d.flown - d.golden):.3g} {u}, "
                         f"{d.ratio:.3g} x its tolerance)")
        if self.first.also:
            lines.append(f"    {'also out then':<26} {', '.join(self.first.also)}")
        return lines


# ---- tolerances -------------------------------------------------------------------------------

def load_tolerances(path: Path | None = None) -> dict[str, tuple[float, float]]:
    path = path or GOLDEN_DIR / "tolerances.toml"
    try:
        table = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise GoldenError(f"tolerances file {path}: not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise GoldenError(f"tolerances file {path}: malformed TOML ({exc})") from None
    out = {}
    for name, *_ in COMPARE_SIGNALS:
        entry = table.get(name)
        if not isinstance(entry, dict) or "abs" not in entry or "rel" not in entry:
            raise GoldenError(f"tolerances file {path}: {name} needs abs and rel")
        out[name] = (float(entry["abs"]), float(entry["rel"]))
    return out


# ---- writing and reading goldens ----------------------------------------------------------------

def compare_matrix(rec) -> tuple[np.ndarray, np.ndarray]:
    """(times s, rows x COMPARE_SIGNALS) every COMPARE_EVERY-th frame of a FlightRecord.

    Truth rows are stamped t_{k+1}, flight-software rows t_k: both are put on the truth's time
    (the command of frame k acts on the interval that ends there)."""
    idx = np.arange(COMPARE_EVERY - 1, rec.truth.shape[0], COMPARE_EVERY)
    cols = []
    for _name, src, key, scale in COMPARE_SIGNALS:
        if src == "truth":
            cols.append(rec.truth[idx, key] * scale)
        else:
            arr = rec.fsw.get(key)
            cols.append((arr[idx] if arr is not None else np.full(idx.size, np.nan)) * scale)
    return rec.truth_t_s[idx], np.column_stack(cols)


def write_golden(rec, out_dir: Path) -> Path:
    # rerun (with pyarrow) is heavy: loaded to write or read a golden, not to import this module
    import rerun as rr
    from links.rr_log import send_rows
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "run.rrd"
    stream = rr.RecordingStream("rtsim-golden", recording_id=str(uuid.uuid4()))
    stream.save(str(path))
    t, m = compare_matrix(rec)
    frames = np.round(t / FRAME_S).astype(np.int64)
    send_rows(stream, "/golden/compare", frames, np.round(t * 1e9).astype(np.int64), m)
    k = np.arange(rec.sensors.shape[0])
    t_ns = k * FRAME_PERIOD_NS
    send_rows(stream, "/golden/sensor", k, t_ns, rec.sensors)
    send_rows(stream, "/golden/command", k, t_ns, rec.nozzle_cmd * DEG)
    stream.flush()
    stream.disconnect()
    (out_dir / "scenario.toml").write_text(rec.scenario.to_toml())
    strict_json.write(out_dir / "summary.json", rec.summary, sort_keys=True)
    return path


def read_golden(gdir: Path) -> dict:
    """{'compare': (t, m), 'sensor': (t, m), 'command': (t, m), 'scenario_toml': str}."""
    from rt_sim.record.files import read_scalars  # rerun: see write_golden
    path = gdir / "run.rrd"
    if not path.exists():
        raise GoldenError(f"golden {gdir.name}: {path} not found (re-bless with --update)")
    for extra in ("scenario.toml", "summary.json"):
        if not (gdir / extra).exists():
            raise GoldenError(f"golden {gdir.name}: {gdir / extra} not found")
    with open(path, "rb") as f:
        head = f.read(4)
    if head[:3] != b"RRF":
        raise GoldenError(f"golden {gdir.name}: {path} is not a Rerun recording")
    try:
        data = read_scalars(path, "/golden/")
    except Exception as exc:               # the reader's own words for a broken file
        raise GoldenError(f"golden {gdir.name}: {path} cannot be read "
                          f"({exc.__class__.__name__}: {str(exc).splitlines()[0][:120]})") from None
    out = {}
    for part, width in (("compare", len(COMPARE_SIGNALS)), ("sensor", 21), ("command", 2)):
        got = data.get(f"/golden/{part}")
        if got is None or got[1].ndim != 2 or got[1].shape[1] != width:
            raise GoldenError(f"golden {gdir.name}: {path} is truncated or of another format "
                              f"(/golden/{part} missing or malformed)")
        out[part] = got
    n = out["sensor"][0].size
    if out["command"][0].size != n or out["compare"][0].size != n // COMPARE_EVERY:
        raise GoldenError(f"golden {gdir.name}: {path} is truncated ({n} sensor frames, "
                          f"{out['compare'][0].size} comparison rows)")
    out["scenario_toml"] = (gdir / "scenario.toml").read_text()
    return out


# ---- comparing --------------------------------------------------------------------------------

def compare(name: str, t_g: np.ndarray, golden: np.ndarray, t_f: np.ndarray, flown: np.ndarray,
            names, tolerances: dict[str, tuple[float, float]]) -> Report:
    """Signal-by-signal comparison aligned on sim time (the golden's grid)."""
    firsts: list[Divergence] = []
    worst = None
    for j, sig in enumerate(names):
        a_tol, r_tol = tolerances[sig]
        g = golden[:, j]
        f = np.interp(t_g, t_f, flown[:, j], left=np.nan, right=np.nan) if t_f.size else \
            np.full_like(g, np.nan)
        tol = a_tol + r_tol * np.abs(g)
        both_nan = np.isnan(g) & np.isnan(f)
        dev = np.where(both_nan, 0.0, np.abs(f - g))
        dev = np.where(np.isnan(dev), np.inf, dev)       # one side missing: a divergence
        ratio = dev / np.maximum(tol, 1e-300)
        bad = np.flatnonzero(ratio > 1.0)
        if bad.size:
            i = bad[0]
            firsts.append(Divergence(sig, float(t_g[i]), float(g[i]), float(f[i]),
                                     float(ratio[i])))
        i_w = int(np.argmax(ratio)) if ratio.size else 0
        if ratio.size and (worst is None or ratio[i_w] > worst.ratio):
            worst = Divergence(sig, float(t_g[i_w]), float(g[i_w]), float(f[i_w]),
                               float(ratio[i_w]))
    first = None
    if firsts:
        t0 = min(d.t_s for d in firsts)
        at = sorted((d for d in firsts if d.t_s == t0), key=lambda d: -d.ratio)
        first = at[0]
        first.also = tuple(d.signal for d in at[1:])
    return Report(name, first is None, first, worst, len(names))


def _fly(scenario_toml: str, overrides: list[str], mode: str):
    values = flatten(tomllib.loads(scenario_toml))
    for item in overrides:
        k, v = parse_assignment(item)
        values[k] = v
    scn = Scenario(values.get("name", "golden"), validate(SCHEMA, values), "golden")
    return wiring.fly(scn, FlyOptions(mode=mode, no_record=True))


def _report(name: str, gdir: Path, gold: dict, rec, tol) -> Report:
    """A flown record against its golden: signals, and the headline numbers of both
    summaries (the golden's summary.json)."""
    t_f, m_f = compare_matrix(rec)
    t_g, m_g = gold["compare"]
    names = [c[0] for c in COMPARE_SIGNALS]
    rep = compare(name, t_g, m_g, t_f, m_f, names, tol)
    rep.curves = Curves(tuple(names), t_g, m_g, t_f, m_f, tol)
    try:
        g_sum = json.loads((gdir / "summary.json").read_text())
    except (OSError, ValueError):
        g_sum = {}
    rep.headline = tuple((label, unit, float(g_sum[key]), float(rec.summary[key]))
                         for key, label, unit in HEADLINE
                         if g_sum.get(key) is not None and key in rec.summary)
    return rep


def regress(overrides: list[str] | None = None, mode: str = "lockstep",
            golden_dir: Path = GOLDEN_DIR, only: list[str] | None = None) -> list[Report]:
    tol = load_tolerances(golden_dir / "tolerances.toml")
    reports = []
    for name, _scn, _sets in GOLDEN_RUNS:
        if only and name not in only:
            continue
        gold = read_golden(golden_dir / name)
        rec = _fly(gold["scenario_toml"], list(overrides or []), mode)
        reports.append(_report(name, golden_dir / name, gold, rec, tol))
    return reports


def bless(reason: str, mode: str = "lockstep", golden_dir: Path = GOLDEN_DIR,
          say=print) -> list[Path]:
    """Re-fly every golden scenario, show each against its golden (``say``, a line at a time),
    and rewrite only the goldens that changed (or are missing or unreadable); record why and
    at which commit in BLESSINGS.json when any was rewritten. Returns the paths written."""
    tol = load_tolerances(golden_dir / "tolerances.toml")
    paths, names = [], []
    for name, scn_name, sets in GOLDEN_RUNS:
        scn = load_scenario(scn_name, list(sets))
        rec = _fly(scn.to_toml(), [], mode)
        gdir = golden_dir / name
        try:
            rep = _report(name, gdir, read_golden(gdir), rec, tol)
        except GoldenError as exc:
            say(f"NEW  {name}: {exc}")
            rep = None
        if rep is not None:
            for line in rep.table():
                say(line)
            if rep.passed:
                say(f"    unchanged: {gdir} left as it is")
                continue
        paths.append(write_golden(rec, gdir))
        names.append(name)
    if names:
        log = golden_dir / "BLESSINGS.json"
        history = json.loads(log.read_text()) if log.exists() else []
        history.append({"when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                        "reason": reason, "commit": git_commit(), "mode": mode,
                        "runs": names})
        strict_json.write(log, history)
    return paths


# ---- replay --------------------------------------------------------------------------------------

def replay(recording: Path, fsw: str = "builtin", tolerances_path: Path | None = None,
           timeout_s: float = 2.0) -> Report:
    """Feed a golden's recorded sensor frames, open loop and as fast as the link allows, into a
    flight software process and compare its commands with the recorded ones.

    The frame loop is the one every mode flies (rt_sim/run/loop.py), with the recording as its
    source and the flight software behind a lockstep ``LinkPort``: a command missing
    ``timeout_s`` is a fault, and a faulted replay fails."""
    gdir = recording.parent if recording.is_file() else recording
    gold = read_golden(gdir)
    tol = load_tolerances(tolerances_path or GOLDEN_DIR / "tolerances.toml")
    values = flatten(tomllib.loads(gold["scenario_toml"]))
    scn = Scenario(values.get("name", "golden"), validate(SCHEMA, values), "golden")
    t_s, sensors = gold["sensor"]
    # the door of every linked flight (links/auth.py): the run's credential, one session
    with linked_session(scn, wiring.REPLAY, LinkOptions(fsw=fsw), software="rtsim-replay 0.1.0",
                        grace_s=3.0, run_id_prefix="replay") as run:
        clock = wiring.REPLAY.clock()
        port = run.port(clock, policy="hold", lockstep_timeout_s=timeout_s)
        res = run_frames(wiring.REPLAY.source(sensors), port, clock)
        run.end_of_run(EndReason.COMPLETED, res.frames_flown)
    cmds = np.full((t_s.size, 2), np.nan)
    k_end = port.fault.frame if port.fault is not None else res.frames_flown
    cmds[:k_end] = res.cmds[:k_end] * DEG
    t_c, recorded = gold["command"]
    tol_cmd = {f"nozzle_cmd_{ax}_deg": tol[f"nozzle_cmd_{ax}_deg"] for ax in ("pitch", "yaw")}
    return compare(f"replay {gdir.name} -> {fsw}", t_c, recorded, t_c, cmds,
                   list(tol_cmd), tol_cmd)
