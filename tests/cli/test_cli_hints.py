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


def test_a_bad_key_in_a_scenario_file_names_the_file_and_the_line(tmp_path, capsys):
    f = tmp_path / "mine.toml"
    f.write_text('name = "mine"\n# a comment\n[launch]\nangle_deg = 80.0\n\n[fsw]\n'
                 'nstear = 3\n')
    assert main(["show", str(f)]) == 2
    assert capsys.readouterr().err.strip() == \
        f"rtsim: error: {f}:7: fsw.nstear: unknown key; did you mean fsw.nsteer?"
    f.write_text('name = "mine"\nlaunch.angle_deg = "high"\n')       # a dotted key, wrong type
    assert main(["show", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"rtsim: error: {f}:2: launch.angle_deg:") and len(err.splitlines()) == 1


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
