"""docs/ARCHITECTURE.md is held to the code: every module of rt_sim, flight_sw and links is in
its package map, and every module it names exists."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "ARCHITECTURE.md").read_text()
PACKAGES = ("rt_sim", "flight_sw", "links")


def _map_rows() -> dict[str, str]:
    """{package cell: holds cell} of the package map's table."""
    section = DOC.split("## Package map", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 2 and cells[0].startswith("`"):
            rows[cells[0]] = cells[1]
    return rows


def _modules() -> list[Path]:
    return [p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))
            if p.name != "__init__.py" and ".venv" not in p.parts]


def _row_for(path: Path, rows: dict[str, str]) -> str | None:
    """The map's row whose package cell names this module's folder (or the file itself)."""
    rel = path.relative_to(ROOT)
    for pkg_cell, holds in rows.items():
        names = re.findall(r"`([^`]+)`", pkg_cell)
        for n in names:
            n = n.rstrip("/")
            if n == str(rel) or n == str(rel.parent):
                return holds
    return None


def test_every_module_is_in_the_package_map():
    rows = _map_rows()
    missing = []
    for path in _modules():
        holds = _row_for(path, rows)
        rel = path.relative_to(ROOT)
        named_as_file = any(str(rel) in cell for cell in rows)
        if not named_as_file and (holds is None or f"`{path.stem}`" not in holds):
            missing.append(str(rel))
    assert not missing, f"docs/ARCHITECTURE.md's package map lacks {missing}"


def test_every_module_the_map_names_exists():
    rows = _map_rows()
    absent = []
    for pkg_cell, holds in rows.items():
        for folder in re.findall(r"`([^`]+/)`", pkg_cell):
            base = ROOT / folder
            if not base.is_dir():
                absent.append(folder)
                continue
            # a lowercase name in backticks is a module (a function is written `name()`)
            for name in re.findall(r"`([a-z_][a-z0-9_]*)`", holds):
                if not (base / f"{name}.py").exists() and not (base / name).is_dir() \
                        and not (base / f"{name}.toml").exists():
                    absent.append(f"{folder}{name}")
        for file in re.findall(r"`([^`]+\.py)`", pkg_cell):
            if not (ROOT / file).exists():
                absent.append(file)
    assert not absent, f"docs/ARCHITECTURE.md names modules that do not exist: {absent}"
