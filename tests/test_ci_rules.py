"""Under CI=true a missing prerequisite (openssl, chromium) fails the browser and security
tests instead of skipping them (tests/conftest.py ``require_tool``); locally they skip.
Each case runs pytest on one test of the module in a child, with the tool hidden."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _pytest(target: str, env_changes: dict) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env.update(env_changes)
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-rsf", "-p", "no:cacheprovider",
                           target], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


CASES = {
    # openssl hidden: an empty PATH (the child is started by absolute path)
    "openssl": ("tests/tools/test_security.py::test_certificates",
                {"PATH": ""}, "openssl"),
    "chromium": ("tests/record/test_browser.py::test_web_viewer_renders_the_nominal_flight",
                 {"RTSIM_CHROMIUM": "/nonexistent/chromium"}, "chromium"),
}


@pytest.mark.parametrize("tool", sorted(CASES))
@pytest.mark.parametrize("ci", [False, True])
def test_missing_tool_skips_locally_and_fails_in_ci(tool, ci):
    target, hide, word = CASES[tool]
    res = _pytest(target, {**hide, **({"CI": "true"} if ci else {})})
    out = res.stdout + res.stderr
    if ci:
        assert res.returncode == 1, out           # a fixture's failure reports as "error"
        assert ("1 failed" in out or "1 error" in out) and word in out and "CI=true" in out, out
    else:
        assert res.returncode == 0, out
        assert "1 skipped" in out and word in out, out
