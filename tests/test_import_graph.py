"""The import graph of rt_sim, flight_sw and links, read with ``ast`` (every import statement,
at module level or inside a function, counts: a lazy import that ties two modules is a tie).

- no cycle among the modules of the three packages;
- flight_sw never imports rt_sim; links imports neither rt_sim nor flight_sw;
- inside rt_sim, the layers of docs/ARCHITECTURE.md ("Layers"): a module imports only from its
  own layer or one below it.
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("rt_sim", "flight_sw", "links")

# rt_sim's layers, lowest first: (name, the modules and packages in it)
LAYERS = (
    ("base", ("rt_sim", "rt_sim.provenance", "rt_sim.strict_json", "rt_sim.outcome",
              "rt_sim.plotting")),
    ("plant", ("rt_sim.plant", "rt_sim.scenario", "rt_sim.scenarios")),
    ("record", ("rt_sim.record",)),
    ("run", ("rt_sim.run",)),
    ("studies", ("rt_sim.studies",)),
    ("api", ("rt_sim.api",)),
    ("tools", ("rt_sim.tools",)),
    ("cli", ("rt_sim.cli",)),
)


def module_files() -> dict[str, Path]:
    """{dotted module name: file} of every module of the three packages."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            out[".".join(parts)] = path
    return out


def _resolve(name: str, modules) -> str | None:
    """The module ``name`` denotes (or the nearest package above it), if it is one of ours."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def imports_of(module: str, source: str, modules, is_pkg: bool = False) -> set[str]:
    """The modules of ours (``modules``) that ``module``'s source imports, anywhere in the
    file; ``is_pkg``: the source is the package's ``__init__.py``."""
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = module.split(".") if is_pkg else module.split(".")[:-1]
                pkg = pkg[:len(pkg) - (node.level - 1)]
                base = ".".join(pkg + ([base] if base else []))
            # ``from pkg import name``: the submodule pkg.name if there is one, else pkg
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                     for a in node.names]
        else:
            continue
        for n in names:
            target = _resolve(n, modules)
            if target is not None and target != module:
                out.add(target)
    return out


def import_graph() -> dict[str, set[str]]:
    files = module_files()
    return {m: imports_of(m, p.read_text(), files, p.name == "__init__.py")
            for m, p in files.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _in(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def layer_of(module: str) -> int | None:
    """The index in LAYERS of an rt_sim module (the most specific prefix wins)."""
    best, depth = None, -1
    for i, (_name, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if _in(module, p) and p.count(".") > depth:
                best, depth = i, p.count(".")
    return best


def forbidden(graph: dict[str, set[str]]) -> list[str]:
    """Every import that breaks a rule: across the packages, or up rt_sim's layers."""
    bad = []
    for src, targets in sorted(graph.items()):
        for dst in sorted(targets):
            if _in(src, "flight_sw") and _in(dst, "rt_sim"):
                bad.append(f"{src} -> {dst}: flight_sw never imports rt_sim")
            elif _in(src, "links") and (_in(dst, "rt_sim") or _in(dst, "flight_sw")):
                bad.append(f"{src} -> {dst}: links imports neither rt_sim nor flight_sw")
            elif _in(src, "rt_sim") and _in(dst, "rt_sim"):
                ls, ld = layer_of(src), layer_of(dst)
                if ls is None or ld is None:
                    bad.append(f"{src} -> {dst}: a module in no layer (add it to LAYERS)")
                elif ld > ls:
                    bad.append(f"{src} -> {dst}: layer {LAYERS[ls][0]} imports "
                               f"{LAYERS[ld][0]}, above it")
    return bad


GRAPH = import_graph()


def test_the_graph_is_read():
    """The reader finds what is there: module-level, function-level and relative imports."""
    assert "rt_sim.run.summary" in GRAPH["rt_sim.run.flight"]
    assert "links.messages" in GRAPH["flight_sw.core"]
    assert len(GRAPH) > 100
    mods = {"a": None, "a.b": None, "a.c": None, "a.c.d": None}
    src = "import a.b\ndef f():\n    from a.c import d\n    from ..b import x\n"
    assert imports_of("a.c.e", src, mods) == {"a.b", "a.c.d"}


def test_no_import_cycles():
    found = cycles(GRAPH)
    assert not found, f"import cycles: {found}"


def test_packages_and_layers_point_one_way():
    bad = forbidden(GRAPH)
    assert not bad, "imports against the layers:\n" + "\n".join(bad)


def test_every_rt_sim_module_is_in_a_layer():
    assert [m for m in GRAPH if _in(m, "rt_sim") and layer_of(m) is None] == []


def test_the_checks_catch_a_violation():
    """A lazy import up the layers, one from flight_sw or links into rt_sim, and a cycle
    hidden in a function are each caught."""
    g = {k: set(v) for k, v in GRAPH.items()}
    g["rt_sim.run.flight"].add("rt_sim.cli.main")
    g["flight_sw.core"].add("rt_sim.plant.kernel")
    g["links.messages"].add("flight_sw.core")
    bad = forbidden(g)
    assert any(b.startswith("rt_sim.run.flight -> rt_sim.cli.main") for b in bad)
    assert any(b.startswith("flight_sw.core -> rt_sim.plant.kernel") for b in bad)
    assert any(b.startswith("links.messages -> flight_sw.core") for b in bad)
    g = {k: set(v) for k, v in GRAPH.items()}
    g["rt_sim.plant.thrust"].add("rt_sim.plant.model")     # model imports thrust
    assert any({"rt_sim.plant.thrust", "rt_sim.plant.model"} <= set(c) for c in cycles(g))


def test_the_layers_are_the_architecture_docs():
    """docs/ARCHITECTURE.md's "Layers" line names these layers in this order."""
    doc = (ROOT / "docs" / "ARCHITECTURE.md").read_text()
    line = next(ln for ln in doc.splitlines() if ln.startswith("Layers inside rt_sim"))
    named = [w.split()[-1].strip("`*,.:; ") for w in line.split("<")]
    assert named == [name for name, _ in LAYERS], line
