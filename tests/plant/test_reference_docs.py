"""The plant's documentation stands alone: its docstrings cite sections of docs/REFERENCE.md
that exist (and the thesis), never a document outside the repository (issue 13)."""
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CITATION = re.compile(r'docs/REFERENCE\.md,\s+"([^"]+)"')
# the name of the project's old system description, not in the repository (a character class,
# so that this file is not itself a hit of a plain grep for that name)
OUTSIDE = re.compile(r"\bS[P]EC\b")


def _tracked(*patterns: str) -> list[Path]:
    out = subprocess.run(["git", "ls-files", *patterns], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    return [ROOT / p for p in out.split()]


def test_cited_reference_sections_exist():
    headings = [h.split(" (")[0] for h in
                re.findall(r"^## (.+)$", (ROOT / "docs/REFERENCE.md").read_text(), re.M)]
    cited = {}
    for path in _tracked("*.py", "*.md", "*.toml"):
        for name in CITATION.findall(path.read_text(encoding="utf-8")):
            cited.setdefault(name, path.relative_to(ROOT))
    for module in ("rt_sim/plant/vehicle.py", "rt_sim/plant/sensors.py", "rt_sim/plant/kernel.py"):
        assert CITATION.search((ROOT / module).read_text()), f"{module}: no REFERENCE.md section"
    missing = {name: str(where) for name, where in cited.items() if name not in headings}
    assert missing == {}, f"cited sections not in docs/REFERENCE.md: {missing}"


def test_no_citation_of_a_document_outside_the_repository():
    hits = [f"{p.relative_to(ROOT)}:{i}" for p in _tracked("*.py", "*.md", "*.toml")
            for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
            if OUTSIDE.search(line)]
    assert hits == [], hits
