"""Bad input: one line naming the key, exit status 2, no traceback (issues 2 and 8)."""
import pytest

from rt_sim.cli.main import main

BAD = [
    (["fly", "nosuch", "--mode", "batch"], "unknown; built-ins are"),
    (["fly", "nominal", "--mode", "batch", "--set", "foo.bar=1"], "foo.bar: unknown key"),
    (["fly", "nominal", "--mode", "batch", "--set", "launch.angle_deg=abc"],
     "launch.angle_deg: must be a number"),
    (["fly", "nominal", "--mode", "batch", "--set", "propulsion.kburn2=-1"],
     "propulsion.kburn2: must be > 0, got -1"),
    (["fly", "nominal", "--mode", "batch", "--set", "launch.angle_deg=190"],
     "launch.angle_deg: must be between 0 and 180"),
    (["fly", "nominal", "--mode", "batch", "--set", "fsw.nsteer=0"], "fsw.nsteer:"),
    (["fly", "nominal", "--mode", "batch", "--set", "fsw.steering=banana"], "fsw.steering:"),
    (["fly", "nominal", "--mode", "batch", "--set", "junk"], "expected KEY=VALUE"),
    (["fly", "nominal", "--mode", "batch", "--set", "fsw.altitude_compensation=1"],
     "must be true or false"),
]


@pytest.mark.parametrize("argv,needle", BAD)
def test_bad_input_one_line_exit_2(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


def test_malformed_and_unreadable_scenario_files(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[launch\nangle_deg = 90\n")
    assert main(["fly", str(bad), "--mode", "batch"]) == 2
    assert "malformed TOML" in capsys.readouterr().err
    assert main(["fly", str(tmp_path / "missing.toml"), "--mode", "batch"]) == 2
    assert "not found" in capsys.readouterr().err
    unreadable = tmp_path / "binary.toml"
    unreadable.write_bytes(b"\xff\xfe\x00garbage\x80")
    assert main(["fly", str(unreadable), "--mode", "batch"]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert main(["fly", str(tmp_path), "--mode", "batch"]) == 2      # a directory
    assert "cannot read" in capsys.readouterr().err
    wrong = tmp_path / "wrong.toml"
    wrong.write_text("[launch]\nangle_deg = \"steep\"\n")
    assert main(["fly", str(wrong), "--mode", "batch"]) == 2
    assert "launch.angle_deg: must be a number" in capsys.readouterr().err


def test_good_scenario_file_with_overrides(tmp_path, capsys):
    f = tmp_path / "mine.toml"
    f.write_text('name = "mine"\n[launch]\nangle_deg = 100.0\n')
    from rt_sim.scenario import load_scenario
    scn = load_scenario(str(f), ["wind.profile=thesis99", "wind.direction=tail"])
    assert scn["launch.angle_deg"] == 100.0 and scn["wind.direction"] == "tail"
    assert "angle_deg = 100.0" in scn.to_toml()


def test_every_builtin_loads():
    from rt_sim.scenario import builtin_names, load_scenario
    names = builtin_names()
    for n in ["nominal", "thrust90", "thrust110", "gradient5", "gradient10", "sawtooth",
              "launch62", "launch118", "headwind", "tailwind", "crosswind"]:
        assert n in names
        assert load_scenario(n).name == n
