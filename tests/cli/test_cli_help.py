"""``rtsim fly --help`` (issue 13): every --mode and --steering choice is described, with the
default."""
import pytest

from flight_sw.config import FSW_SCHEMA, STEERING_LAWS
from rt_sim.cli.main import build_parser, main
from rt_sim.run.options import MODES, FlyOptions


def _help(capsys, *argv) -> str:
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--help"])
    assert exc.value.code == 0
    return capsys.readouterr().out


def _option_help(text: str, flag: str) -> str:
    """The help of ``flag`` alone: from its line to the next option's."""
    lines = text.split("\n")
    i = next(i for i, ln in enumerate(lines) if ln.strip().startswith(flag + " "))
    j = next((j for j in range(i + 1, len(lines)) if lines[j].startswith("  -")), len(lines))
    return "\n".join(lines[i:j])


def _squeezed(text: str) -> str:
    return "".join(text.split())       # argparse re-wraps: compare without whitespace


@pytest.mark.parametrize("command", ["fly", "show"])
def test_every_steering_law_is_described(command, capsys):
    text = _option_help(_help(capsys, command), "--steering")
    assert set(STEERING_LAWS) == set(FSW_SCHEMA["fsw.steering"].choices)
    for law, what in STEERING_LAWS.items():
        assert what and _squeezed(f"{law}: {what}") in _squeezed(text), law
    default = FSW_SCHEMA["fsw.steering"].default
    assert _squeezed(f"(default: the scenario's fsw.steering, {default}") in _squeezed(text)


def test_every_mode_is_described_with_the_default(capsys):
    text = _option_help(_help(capsys, "fly"), "--mode")
    for mode, what in MODES.items():
        assert what and _squeezed(f"{mode}: {what}") in _squeezed(text), mode
        # one choice a line: each description starts a line of its own
        assert any(ln.strip().startswith(f"{mode}: ") for ln in text.split("\n")), mode
    assert f"(default: {FlyOptions.mode})" in text and FlyOptions.mode in MODES
    # the default the help names is the one flown without --mode
    assert FlyOptions.from_namespace(build_parser().parse_args(["fly", "x"])).mode == \
        FlyOptions.mode
