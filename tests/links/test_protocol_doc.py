"""links/PROTOCOL.md cannot drift from the code: its marked tables are parsed and compared
with the layouts in links/wire.py, the enums in links/messages.py and the keys in
links/transport.py."""
from __future__ import annotations

import re
import struct
from pathlib import Path

import pytest

from links import messages, wire
from links.messages import NozzleCommand
from links.transport import Keys

DOC = Path(wire.__file__).with_name("PROTOCOL.md")
TEXT = DOC.read_text(encoding="utf-8")

_SCALARS = {"u8": "B", "u16": "H", "u32": "I", "u64": "Q", "i64": "q", "f64": "d"}


def tables(marker: str) -> dict[str, list[dict[str, str]]]:
    """``<!-- MARKER: NAME -->`` (or ``<!-- MARKER -->``) followed by a markdown table ->
    {NAME: [row dicts keyed by the header cells]}."""
    out: dict[str, list[dict[str, str]]] = {}
    lines = TEXT.splitlines()
    pat = re.compile(rf"<!--\s*{re.escape(marker)}(?::\s*(\S+))?\s*-->")
    for i, line in enumerate(lines):
        m = pat.fullmatch(line.strip())
        if not m:
            continue
        name = m.group(1) or ""
        assert name not in out, f"two tables marked {marker}: {name}"
        j = i + 1
        rows = []
        while j < len(lines) and lines[j].strip().startswith("|"):
            rows.append([c.strip() for c in lines[j].strip().strip("|").split("|")])
            j += 1
        assert len(rows) >= 3, f"{marker} {name}: no table after the marker"
        head, sep, body = rows[0], rows[1], rows[2:]
        assert all(re.fullmatch(r":?-+:?", c) for c in sep), f"{marker} {name}: bad separator"
        for r in body:
            assert len(r) == len(head), f"{marker} {name}: row {r} has {len(r)} cells"
        out[name] = [dict(zip(head, r)) for r in body]
    return out


def doc_type_to_fmt(t: str) -> str:
    m = re.fullmatch(r"char\[(\d+)\]", t)
    if m:
        return f"{m.group(1)}s"
    m = re.fullmatch(r"(u8|u16|u32|u64|i64|f64)(?:\[(\d+)\])?", t)
    assert m, f"unknown type {t!r} in PROTOCOL.md"
    return (m.group(2) or "") + _SCALARS[m.group(1)]


LAYOUT_TABLES = tables("layout")


def test_every_layout_is_documented_and_nothing_else():
    assert set(LAYOUT_TABLES) == set(wire.LAYOUTS)


@pytest.mark.parametrize("name", sorted(wire.LAYOUTS))
def test_layout_table_matches_code(name):
    rows = LAYOUT_TABLES[name]
    code = wire.layout_offsets(wire.LAYOUTS[name])
    assert [r["name"] for r in rows] == [c[0] for c in code], name
    base = 0 if name in ("HEADER", "TRAILER") else wire.HEADER_SIZE
    for r, (fname, fmt, off, size) in zip(rows, code):
        where = f"{name}.{fname}"
        assert doc_type_to_fmt(r["type"]) == fmt, where
        assert int(r["offset"]) == off, where
        assert int(r["size"]) == size, where
        assert struct.calcsize("<" + doc_type_to_fmt(r["type"])) == size, where
        if name == "TRAILER":
            assert r["abs"].replace(" ", "") == "32+payload_len", where
        else:
            assert int(r["abs"]) == base + off, where
        assert r["unit"] and r["frame"] and r["meaning"], f"{where}: empty doc cell"
    total = sum(int(r["size"]) for r in rows)
    assert total == struct.calcsize("<" + wire.layout_format(wire.LAYOUTS[name]))
    if name == "HEADER":
        assert total == wire.HEADER_SIZE == wire.HEADER.size
    elif name == "TRAILER":
        assert total == wire.TRAILER_SIZE
    else:
        assert total == wire.PAYLOAD_SIZES[wire.MsgType[name]]


@pytest.mark.parametrize("name", sorted(wire.LAYOUTS))
def test_fields_naturally_aligned_as_the_doc_claims(name):
    base = 0 if name in ("HEADER", "TRAILER") else wire.HEADER_SIZE
    for fname, fmt, off, _size in wire.layout_offsets(wire.LAYOUTS[name]):
        elem = 1 if fmt.endswith("s") else struct.calcsize("<" + fmt[-1])
        assert (base + off) % elem == 0, f"{name}.{fname} at {base + off} not aligned"
    if name != "HEADER" and name != "TRAILER":
        assert (wire.HEADER_SIZE + wire.PAYLOAD_SIZES[wire.MsgType[name]]) % 4 == 0


def test_sizes_table():
    rows = tables("sizes")[""]
    assert [r["message"] for r in rows] == [t.name for t in wire.MsgType]
    for r in rows:
        t = wire.MsgType[r["message"]]
        assert int(r["msg_type"]) == int(t)
        assert int(r["payload bytes"]) == wire.PAYLOAD_SIZES[t]
        assert int(r["frame bytes"]) == wire.FRAME_SIZES[t]


ENUMS = ("Role", "HelloStatus", "RefuseReason", "LinkState", "EndReason")


def test_enum_tables_match_code():
    docs = tables("enum")
    assert set(docs) == set(ENUMS)
    for name in ENUMS:
        cls = getattr(messages, name)
        assert [(r["name"], int(r["value"])) for r in docs[name]] == \
            [(m.name, int(m.value)) for m in cls], name


def test_keys_table_matches_transport():
    rows = tables("keys")[""]
    doc_keys = {r["key"].strip("`").replace("{run_id}", "RUNID") for r in rows}
    k = Keys.for_run("RUNID")
    code_keys = {getattr(k, f) for f in k.__slots__ if f != "run_id"}
    assert doc_keys == code_keys


def test_drop_reasons_table_matches_decoder():
    rows = tables("drop-reasons")[""]
    assert tuple(r["reason"] for r in rows) == wire.DROP_REASONS


def test_test_vector():
    m = re.search(r"<!-- vector: COMMAND -->\s*```\s*(.*?)```", TEXT, re.S)
    assert m
    doc_bytes = bytes.fromhex("".join(m.group(1).split()))
    cmd = NozzleCommand(seq=42, t_ns=420000000, pitch_rad=0.01, yaw_rad=-0.02)
    assert f"seq={cmd.seq}, t_ns={cmd.t_ns}, pitch_rad=0.01, yaw_rad=-0.02" in TEXT
    assert doc_bytes == wire.encode_command(cmd)
    assert wire.Decoder().decode(doc_bytes) == cmd


def test_constants_quoted_in_the_doc():
    assert f"version {wire.PROTOCOL_VERSION}" in TEXT.splitlines()[0]
    assert wire.MAGIC == b"RTSM" and "`RTSM`" in TEXT
    assert f"FRAME_PERIOD_NS = {messages.FRAME_PERIOD_NS:_}" in TEXT
    assert f"COMMAND_DELAY_NS = {messages.COMMAND_DELAY_NS:_}" in TEXT
    assert f"STEERING_DIVIDER = {messages.STEERING_DIVIDER}" in TEXT
    assert "0xCBF43926" in TEXT
    import zlib
    assert zlib.crc32(b"123456789") == 0xCBF43926


# ---- what an outside flight software needs besides the frames (sections 2, 8, 9) ------------

def _config_value(conf, key: str):
    """A config key's value; zenoh 1.10's get_json cannot reach inside ``connect/retry``, so a
    key it does not match is looked up in its parent's value."""
    import json

    import zenoh
    try:
        return json.loads(conf.get_json(key))
    except zenoh.ZError:
        parent, _, leaf = key.rpartition("/")
        return _config_value(conf, parent)[leaf]


def test_zenoh_keys_table_is_what_make_config_sets(tmp_path):
    import json

    import json5

    from links import auth
    from links.zenoh_config import make_config
    cred = tmp_path / "cred"
    password = auth.write_credentials(cred)
    conf = make_config("fsw", credential_file=cred)
    rows = tables("zenoh-keys")[""]
    assert len({r["key"] for r in rows}) == len(rows)
    for r in rows:
        key = r["key"].strip("`")
        want = json5.loads(r["value"].strip("`"))
        if key == "transport/auth/usrpwd/password":
            want = password
        assert _config_value(conf, key) == want, key
    documented = {r["key"].strip("`") for r in rows}
    from links.zenoh_config import BASE_DEFAULTS, CONNECT_RETRY
    assert set(BASE_DEFAULTS) <= documented
    assert "connect/retry" in documented            # one object (zenoh refuses its keys one by one)
    assert _config_value(conf, "connect/retry") == CONNECT_RETRY
    assert {"transport/link/tx/lease", "transport/auth/usrpwd/user",
            "transport/auth/usrpwd/password"} <= documented


def test_env_table_is_what_rtsim_hands_its_flight_software(monkeypatch):
    import os

    from rt_sim.run import fsw_process
    seen = {}

    class FakePopen:
        def __init__(self, argv, env, **_kw):
            seen[len(seen)] = env
    monkeypatch.setattr(fsw_process.subprocess, "Popen", FakePopen)
    monkeypatch.setenv("RTSIM_CREDENTIAL_FILE", "/another/runs/credential")
    monkeypatch.setenv("RTSIM_MISSION_FILE", "/another/runs/mission.toml")
    fsw_process.start_fsw(["x"], "x", "rid", "tcp/127.0.0.1:1", "rec", "realtime", "/c",
                          mission_file="/m.toml")
    fsw_process.start_fsw(["x"], "x", "rid", "tcp/127.0.0.1:1", "rec", "lockstep", None)
    with_cred, no_auth = seen[0], seen[1]
    rows = tables("env")[""]
    names = {r["variable"].strip("`") for r in rows}
    assert names == {k for k in with_cred if k.startswith("RTSIM_")} - \
        {k for k in os.environ if k.startswith("RTSIM_")
         and k not in ("RTSIM_CREDENTIAL_FILE", "RTSIM_MISSION_FILE")}
    assert "RTSIM_CREDENTIAL_FILE" not in no_auth        # unset under --no-auth
    assert "RTSIM_MISSION_FILE" not in no_auth           # unset without a data load
    assert with_cred["RTSIM_MISSION_FILE"] == "/m.toml"
    assert with_cred["RTSIM_MODE"] == "realtime" and no_auth["RTSIM_MODE"] == "lockstep"
    mode_row = next(r for r in rows if r["variable"] == "`RTSIM_MODE`")["value"]
    from flight_sw.__main__ import SILENCE_LOCKSTEP_S, SILENCE_REALTIME_S
    assert f"after {SILENCE_REALTIME_S:g} s" in mode_row
    assert f"after {SILENCE_LOCKSTEP_S:g} s" in mode_row


def test_fsw_exit_table_is_the_flight_softwares():
    import flight_sw.__main__ as fsw_main
    rows = tables("fsw-exit")[""]
    code = {v for k, v in vars(fsw_main).items() if k.startswith("EXIT_")} | {130}
    assert {int(r["status"]) for r in rows} == code
    from links.fsw_link import REFUSED_AFTER_S
    refused = next(r for r in rows if int(r["status"]) == fsw_main.EXIT_REFUSED)["meaning"]
    assert f"within {REFUSED_AFTER_S:g} s" in refused
    assert f"for {REFUSED_AFTER_S:g} s with no session" in TEXT


def test_second_writer_table_is_what_the_plant_counts():
    from types import SimpleNamespace

    from rt_sim.run.ports import LinkPort, SESSION_LEFT_WAIT_NS
    link = SimpleNamespace(foreign_hellos=1, forged_plant_frames=1)
    port = LinkPort(link, clock=None, lockstep=True, lost_event=None)
    port.conflicting_commands = 1
    rows = tables("second-writer")[""]
    assert {r["evidence"].strip("`") for r in rows} == set(port.second_writer())
    assert f"no command comes within {SESSION_LEFT_WAIT_NS * 1e-9:g} s" in TEXT


def test_the_credential_line_and_open_to_others_are_as_documented(tmp_path):
    import stat as st

    from links import auth
    p = tmp_path / "cred"
    pw = auth.write_credentials(p)
    assert p.read_bytes() == f"{auth.DEFAULT_USER}:{pw}\n".encode()
    assert re.fullmatch(r"[A-Za-z0-9_-]{32}", pw)
    assert "32 characters from\n`[A-Za-z0-9_-]`" in TEXT and "`USER:SECRET\\n`" in TEXT
    assert "`mode & 0o077 != 0`" in TEXT
    for bit in (st.S_IRGRP, st.S_IWGRP, st.S_IXGRP, st.S_IROTH, st.S_IWOTH, st.S_IXOTH):
        p.chmod(0o600 | bit)
        with pytest.raises(ValueError, match="open to other users"):
            auth.read_credential(p)
    p.chmod(0o700)
    assert auth.read_credential(p) == (auth.DEFAULT_USER, pw)     # owner bits are free
    p.write_text("fsw:a:b\n")
    p.chmod(0o600)
    assert auth.read_credential(p) == ("fsw", "a:b")              # split at the first ':'


def test_the_scheduling_the_doc_asks_for_is_the_plants():
    from links.realtime import FIFO_PRIORITY
    assert f"`SCHED_FIFO` at priority {FIFO_PRIORITY}" in TEXT
    assert f"chrt -f {FIFO_PRIORITY}" in TEXT
