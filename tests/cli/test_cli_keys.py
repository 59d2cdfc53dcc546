"""``rtsim keys [PREFIX]`` (issue 13): every key of the schema the scenarios are validated
with, with what the validator really accepts; a prefix filters; a bad prefix is one line and
exit 2; dependent keys say when they apply; docs/REFERENCE.md's copies agree with the schema."""
import re
import tomllib
from pathlib import Path

import pytest

from flight_sw.options import OptionError, Range, validate
from rt_sim.cli.keys import HEADER, format_keys
from rt_sim.cli.main import main
from rt_sim.scenario import SCHEMA

ROOT = Path(__file__).resolve().parents[2]


def _listing(capsys, *argv) -> list[dict[str, str]]:
    """The rows of ``rtsim keys ARGV``, split into cells at the header's column starts."""
    assert main(["keys", *argv]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    header, *lines = captured.out.rstrip("\n").split("\n")
    starts = [header.index(name) for name in HEADER]
    assert header.split() == list(HEADER)
    rows = []
    for line in lines:
        cuts = starts[1:] + [len(line)]
        cells = [line[a:b].strip() for a, b in zip(starts, cuts)]
        cells[-1] = line[starts[-1]:]
        assert all(line[c - 1] == " " for c in starts[1:]), line      # columns aligned
        rows.append(dict(zip(HEADER, cells)))
    return rows


def _accepts(key: str, value) -> bool:
    try:
        validate(SCHEMA, {key: value})
    except OptionError:
        return False
    return True


def test_the_listing_is_every_key_of_the_schema(capsys):
    rows = _listing(capsys)
    assert [r["key"] for r in rows] == list(SCHEMA)          # each once, in schema order
    for r in rows:
        opt = SCHEMA[r["key"]]
        assert r["type"] == opt.kind.__name__
        assert tomllib.loads(f"v = {r['default']}")["v"] == opt.default, r
        assert r["unit"] == (opt.unit or "-")
        assert r["meaning"].startswith(opt.doc) and opt.doc and "\n" not in opt.doc


def test_the_allowed_column_is_what_the_validator_accepts(capsys):
    """Each listed range or set of values, tried at and beyond its ends against the schema's
    own validation: the listing says what is checked."""
    for r in _listing(capsys):
        key, allowed, kind = r["key"], r["allowed"], SCHEMA[r["key"]].kind
        step = 1 if kind is int else 1e-6
        if m := re.fullmatch(r"([\[(])(\S+), (\S+)([\])])", allowed):
            lo, hi = kind(float(m[2])), kind(float(m[3]))
            closed = m[1] == "["
            assert _accepts(key, lo) is closed and _accepts(key, hi) is closed, key
            assert _accepts(key, kind((lo + hi) / 2)), key
            assert not _accepts(key, lo - step) and not _accepts(key, hi + step), key
        elif m := re.fullmatch(r"(>=?) (\S+)", allowed):
            lo = kind(float(m[2]))
            assert _accepts(key, lo) is (m[1] == ">="), key
            assert _accepts(key, lo + step) and _accepts(key, kind(lo + 10**6)), key
            assert not _accepts(key, lo - step), key
        elif allowed == "true|false":
            assert kind is bool and _accepts(key, True) and _accepts(key, False), key
            assert not _accepts(key, 1), key
        elif allowed == "text":
            assert kind is str and _accepts(key, "any words at all"), key
        else:
            values = allowed.split("|")
            assert len(values) >= 2, (key, allowed)
            for v in values:
                assert _accepts(key, kind(v)), (key, v)
            assert not _accepts(key, "|".join(values)), key
            assert set(map(str, SCHEMA[key].choices)) == set(values)


def test_every_number_has_a_stated_range_or_set_of_values():
    for key, opt in SCHEMA.items():
        if opt.kind in (int, float):
            assert opt.choices is not None or isinstance(opt.check, Range), key


UNITS = {"_deg_psf": "deg psf", "_psf": "psf", "_deg": "deg", "_pct": "%", "_s": "s"}


def test_units_follow_the_key_names():
    for key, opt in SCHEMA.items():
        suffix = next((s for s in UNITS if key.endswith(s)), None)
        if suffix:
            assert opt.unit == UNITS[suffix], key
            assert not opt.doc.rstrip(")").endswith(f", {opt.unit}"), key   # said once


@pytest.mark.parametrize("prefix", ["fsw.", "propulsion", "wind.", "propulsion.kburn2"])
def test_a_prefix_filters(prefix, capsys):
    keys = [r["key"] for r in _listing(capsys, prefix)]
    assert keys == [k for k in SCHEMA if k.startswith(prefix)] and keys


def test_fsw_keys_are_the_flight_softwares(capsys):
    from flight_sw.config import FSW_SCHEMA
    assert [r["key"] for r in _listing(capsys, "fsw.")] == list(FSW_SCHEMA)


@pytest.mark.parametrize("prefix,needle", [
    ("propulshun", "did you mean propulsion?"),
    ("fsw.nstear", "did you mean fsw.nsteer?"),
    ("zzz", "the sections are actuator, aero, fault, fsw, launch, mass, mission, plant, propulsion, "
            "run, sensors, wind"),
])
def test_a_bad_prefix_is_one_line_and_exit_2(prefix, needle, capsys):
    assert main(["keys", prefix]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"rtsim: error: {prefix}: no key starts with it; ") and needle in err


def test_a_dependent_key_says_when_it_applies(capsys):
    rows = {r["key"]: r["meaning"] for r in _listing(capsys)}
    assert rows["propulsion.kburn2"].endswith('[applies when propulsion.profile = "scaled"]')
    assert rows["fsw.nsteer"].endswith('[applies when fsw.steering = "predictive"]')
    for key, opt in SCHEMA.items():
        assert ("[applies when " in rows[key]) is (opt.applies_when is not None), key


# ------------------------------------------------------------- docs/REFERENCE.md's copies
README = (ROOT / "docs" / "REFERENCE.md").read_text()    # its "Scenarios" section


def test_the_readme_example_is_the_listing():
    block = re.search(r"\$ rtsim keys (\S+)\n(.*?)\n```", README, re.S)
    assert block, "docs/REFERENCE.md: the rtsim keys example"
    assert block[2] == format_keys(block[1])


def test_the_readme_dependency_table_is_the_schema():
    """docs/REFERENCE.md's table of keys that apply only under another key's value."""
    section = README.split("Some keys only mean something under another key's value", 1)[1]
    table = {}
    for line in section.split("\n\n", 2)[1].splitlines()[2:]:
        keys, cond = [c.strip() for c in line.strip("|").split("|")]
        m = re.fullmatch(r'`(\S+) = ("\S+")`((?: or `"\S+"`)*)', cond)
        assert m, cond
        other, values = m[1], tuple(re.findall(r'"(\S+?)"', m[2] + m[3]))
        for key in re.findall(r"`([^`]+)`", keys):
            table[key] = (other, values)
    assert table == {k: o.applies_when for k, o in SCHEMA.items() if o.applies_when}
