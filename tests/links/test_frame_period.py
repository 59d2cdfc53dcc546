"""One frame period: the 10 ms frame, the 5 ms command delay and the 10-frame steering cycle are
defined once, in links/messages.py, and every other module of rt_sim, links, flight_sw, bench and
tests takes them from there rather than defining its own."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NAMES = {"FRAME_PERIOD_NS", "FRAME_S", "COMMAND_DELAY_NS", "STEERING_DIVIDER"}
HOME = ROOT / "links" / "messages.py"


def _assigned(tree: ast.AST) -> set[str]:
    """Names bound by an assignment anywhere in the module (module, class or function)."""
    out = set()
    for node in ast.walk(tree):
        targets = []
        if isinstance(node, ast.Assign):
            targets = node.targets
        elif isinstance(node, (ast.AnnAssign, ast.AugAssign)):
            targets = [node.target]
        for t in targets:
            for n in ast.walk(t):
                if isinstance(n, ast.Name):
                    out.add(n.id)
    return out


def test_the_frame_constants_are_defined_only_in_links_messages():
    assert NAMES <= _assigned(ast.parse(HOME.read_text()))
    again = []
    for pkg in ("rt_sim", "links", "flight_sw", "bench", "tests"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if path == HOME or ".venv" in path.parts:
                continue
            hit = NAMES & _assigned(ast.parse(path.read_text()))
            if hit:
                again.append(f"{path.relative_to(ROOT)}: {sorted(hit)}")
    assert not again, f"defined again outside links/messages.py: {again}"


def test_a_redefinition_is_caught():
    assert _assigned(ast.parse("def f():\n    FRAME_S = 0.01\n")) & NAMES == {"FRAME_S"}
