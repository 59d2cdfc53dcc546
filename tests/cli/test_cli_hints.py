"""The CLI as a GNC engineer meets it: a misspelled key or scenario gets "did you mean", and
``rtsim ... | head`` ends quietly."""
import subprocess
import sys
from pathlib import Path

from rt_sim.cli.main import main

ROOT = Path(__file__).resolve().parents[2]


def test_a_misspelled_key_gets_did_you_mean(capsys):
    assert main(["show", "nominal", "--set", "fsw.nstear=3"]) == 2
    assert capsys.readouterr().err.strip() == \
        "rtsim: error: fsw.nstear: unknown key; did you mean fsw.nsteer?"


def test_a_misspelled_scenario_gets_did_you_mean(capsys):
    assert main(["show", "nominl"]) == 2
    assert "did you mean nominal?" in capsys.readouterr().err


def test_a_key_far_from_any_gets_no_guess(capsys):
    assert main(["show", "nominal", "--set", "zzz.qqq=1"]) == 2
    assert capsys.readouterr().err.strip() == "rtsim: error: zzz.qqq: unknown key"


def test_a_closed_pipe_ends_quietly():
    """`rtsim show nominal | head -1`: the reader leaves after one line."""
    p = subprocess.Popen([sys.executable, "-m", "rt_sim.cli", "show", "nominal"], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.readline()
    p.stdout.close()                       # as head does
    _, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    assert b"Error" not in err and b"error" not in err, err
