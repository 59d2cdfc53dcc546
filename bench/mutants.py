"""`make mutants`: hand-made mutants of the safety-critical paths, each one condition flipped.

Each mutant is applied to a fresh copy of the tree in a temporary directory (the working tree
is never edited), and the tests that guard that path run there with ``-x -q``; a mutant the
suite fails on is killed, one it passes survives. The areas: the decoder's drop reasons
(links/decoder.py), LinkPort's late-command and fault policy (rt_sim/run/ports.py), the
outcome and exit status (rt_sim/outcome.py), and the refusal of a key without effect
(flight_sw/options.py, rt_sim/scenario.py), and two of the link's (links/realtime.py: a paced
run's threads put back to ordinary scheduling after its frames; links/link.py: a run's drop counters end with its flight software).

    python -m bench.mutants            # all; prints one line per mutant and the tally
    python -m bench.mutants ports      # one area
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IGNORE = shutil.ignore_patterns(".git", ".venv", "*.egg-info", "recordings", "build", "*.rrd",
                                "*.png", ".pytest_cache")


@dataclass(frozen=True)
class Mutant:
    area: str
    name: str
    path: str
    old: str
    new: str


DECODER_TESTS = ["tests/links/test_wire.py", "tests/links/test_transport.py"]
PORT_TESTS = ["tests/run/test_port_policy.py",
              "tests/run/test_faults.py::test_fsw_killed_in_lockstep_is_the_fault_at_the_kill_frame_and_the_policy_applies",
              "tests/run/test_faults.py::test_fsw_killed_with_abort_policy_ends_the_run",
              "tests/run/test_faults.py::test_fsw_hung_in_lockstep_is_a_fault_at_the_first_missed_command",
              "tests/run/test_faults.py::test_fsw_hung_paced_counts_late_commands_then_applies_the_policy",
              "tests/run/test_trust.py", "tests/run/test_hil.py::test_lockstep_over_zenoh_is_bit_identical_to_batch"]
OUTCOME_TESTS = ["tests/run/test_port_policy.py", "tests/run/test_trust.py", "tests/run/test_faults.py::test_fsw_killed_with_abort_policy_ends_the_run"]
APPLIES_TESTS = ["tests/run/test_honest_output.py", "tests/cli/test_cli_input.py",
                 "tests/studies/test_montecarlo.py::test_bad_dispersions_refused_with_one_line"]
LINK_TESTS = ["tests/links/test_realtime.py",
              "tests/links/test_transport.py::test_a_runs_drop_counters_end_with_its_flight_software"]
TESTS = {"decoder": DECODER_TESTS, "ports": PORT_TESTS, "outcome": OUTCOME_TESTS,
         "applies_when": APPLIES_TESTS, "link": LINK_TESTS}

D, P, O = "links/decoder.py", "rt_sim/run/ports.py", "rt_sim/outcome.py"
MUTANTS = [
    # (n < MIN_FRAME_SIZE - 1 would be an equivalent mutant: check 4 then says "short" too)
    Mutant("decoder", "a frame shorter than a header reaches the unpack", D,
           "if n < MIN_FRAME_SIZE:", "if n < 8:"),
    Mutant("decoder", "bad magic counted as bad version", D,
           'return self._drop("bad_magic")', 'return self._drop("bad_version")'),
    Mutant("decoder", "an older protocol version accepted", D,
           "if head[1] != _V:", "if head[1] > _V:"),
    Mutant("decoder", "short and long swapped", D,
           '"short" if n < total else "long"', '"long" if n < total else "short"'),
    Mutant("decoder", "CRC not checked", D,
           "if _crc32(buf[:end]) != _CRC_UNPACK_FROM(buf, end)[0]:",
           "if False and _crc32(buf[:end]) != _CRC_UNPACK_FROM(buf, end)[0]:"),
    Mutant("decoder", "a duplicate seq accepted", D, "if seq <= last:", "if seq < last:"),
    Mutant("decoder", "stale and duplicate swapped", D,
           '"stale" if seq < last else "duplicate"', '"duplicate" if seq < last else "stale"'),
    Mutant("decoder", "payload length checked one way only", D,
           "if plen != size:", "if plen < size:"),
    Mutant("ports", "one late command more before the fault", P,
           "elif self._late_run >= self.max_late:", "elif self._late_run > self.max_late:"),
    Mutant("ports", "late run not reset by a command in time", P,
           "            self._late_run = 0\n            return cmd",
           "            return cmd"),
    Mutant("ports", "center policy holds instead", P,
           'if self.policy == "center":', 'if self.policy == "centre":'),
    Mutant("ports", "the fault's frame overwritten every frame", P,
           "if self.fault is None:\n            self.fault =", "if True:\n            self.fault ="),
    Mutant("ports", "abort policy does not abort", P,
           'if self.policy == "abort":\n            raise', 'if self.policy == "abort!":\n            raise'),
    Mutant("ports", "lockstep miss is not a fault", P,
           "        elif self.lockstep:\n            self._declare_lost",
           "        elif self.lockstep and False:\n            self._declare_lost"),
    Mutant("ports", "a command for a later frame accepted", P,
           "if got.seq == k:", "if got.seq >= k:"),
    Mutant("outcome", "late budget inclusive", O,
           "late_commands > max_late_commands", "late_commands >= max_late_commands"),
    Mutant("outcome", "fault ranks above aborted", O,
           "    if aborted:\n        return Outcome.ABORTED\n    if fault:\n        return Outcome.FAULT",
           "    if fault:\n        return Outcome.FAULT\n    if aborted:\n        return Outcome.ABORTED"),
    Mutant("outcome", "a fault exits 0", O, "Outcome.FAULT: 3", "Outcome.FAULT: 0"),
    Mutant("outcome", "no late budget check", O,
           "if max_late_commands is not None and late_commands",
           "if max_late_commands is None and late_commands"),
    Mutant("outcome", "interrupted not reported", O,
           "    if interrupted:\n        return Outcome.INTERRUPTED\n", ""),
    Mutant("applies_when", "every key applies", "flight_sw/options.py",
           "return cond is None or values[cond[0]] in cond[1]", "return True"),
    Mutant("applies_when", "the user's keys not checked", "flight_sw/options.py",
           "wanted = set(explicit)", "wanted = set()"),
    Mutant("applies_when", "overrides not checked", "rt_sim/scenario.py",
           "        check_applicable(SCHEMA, checked, overrides)\n", ""),
    Mutant("applies_when", "a file's keys not checked", "rt_sim/scenario.py",
           "    check_applicable(SCHEMA, checked, explicit)\n", ""),
    Mutant("link", "threads left at SCHED_FIFO after the paced frames", "links/realtime.py",
           "        _set_all(os.SCHED_OTHER, 0)\n", "        pass\n"),
    Mutant("link", "drops after the flight software's session counted", "links/link.py",
           "return dict(snap) if snap is not None else self.dropped", "return self.dropped"),
]


def make_tree(tmp: Path) -> Path:
    """One copy of the tree for the whole run (mutants are applied to it and undone), with a
    numba cache of its own pinned for every run: kernels compile once, not once a mutant."""
    tree = tmp / "tree"
    shutil.copytree(ROOT, tree, ignore=IGNORE)
    if (ROOT / "recordings").exists():
        (tree / "recordings").symlink_to(ROOT / "recordings")
    return tree


def run_mutant(m: Mutant, python: str, tree: Path, env: dict) -> tuple[bool, float, str]:
    """(killed, seconds, last line of pytest's output) for one mutant, applied to ``tree``
    for the run and undone after it."""
    f = tree / m.path
    text = f.read_text()
    assert text.count(m.old) == 1, f"{m.name}: the text to mutate is not in {m.path} once"
    try:
        if m.old != m.new:
            f.write_text(text.replace(m.old, m.new))
        t0 = time.monotonic()
        # cwd first on sys.path: the copy's packages, not the editable install's, are imported
        res = subprocess.run([python, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                              "-o", "addopts=", "-m", "not slow", *TESTS[m.area]], cwd=tree,
                             capture_output=True, text=True, timeout=1800, env=env)
        took = time.monotonic() - t0
    finally:
        f.write_text(text)
    tail = (res.stdout.strip().splitlines() or [""])[-1]
    if res.returncode not in (0, 1):                 # 2-5: pytest itself could not run
        raise RuntimeError(f"{m.name}: pytest exit {res.returncode}\n{res.stdout[-2000:]}")
    if m.old == m.new and res.returncode:            # a failing control: say why
        print(res.stdout[-3000:], flush=True)
    return res.returncode == 1, took, tail


def main(argv: list[str]) -> int:
    areas = set(argv) or set(TESTS)
    python = sys.executable
    tally: dict[str, list[int]] = {}
    survivors = []
    tmp = tempfile.TemporaryDirectory(prefix="rtsim-mutants-")
    tree = make_tree(Path(tmp.name))
    env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp.name) / "numba"))
    for area in sorted(areas):                    # the control: unmutated, its tests pass
        first = next(m for m in MUTANTS if m.area == area)
        killed, took, tail = run_mutant(Mutant(area, "control", first.path, first.old,
                                               first.old), python, tree, env)
        print(f"control  {area:<13} {'FAILS: ' if killed else 'passes'} {took:6.1f} s  {tail}",
              flush=True)
        if killed:
            return 2
    for m in MUTANTS:
        if m.area not in areas:
            continue
        killed, took, tail = run_mutant(m, python, tree, env)
        k = tally.setdefault(m.area, [0, 0])
        k[0] += killed
        k[1] += 1
        if not killed:
            survivors.append(m)
        print(f"{'KILLED  ' if killed else 'SURVIVED'} {m.area:<13} {m.name:<45} {took:6.1f} s  {tail}",
              flush=True)
    total = [sum(v[0] for v in tally.values()), sum(v[1] for v in tally.values())]
    for area, (k, n) in tally.items():
        print(f"{area:<13} {k}/{n} killed")
    print(f"{'all':<13} {total[0]}/{total[1]} killed")
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
