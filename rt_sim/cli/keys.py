"""``rtsim keys [PREFIX]``: every scenario key and ``fsw.*`` key, from the schema itself.

One line a key: type, default (as TOML), allowed values or range, unit, meaning, and for a key
that only has an effect under another key's value, that condition. Everything comes from the
``Option`` entries of ``rt_sim.scenario.SCHEMA``, the same entries a scenario is validated
with, so the listing cannot drift from what is checked.
"""
from __future__ import annotations

from flight_sw.options import Option, OptionError, closest, condition_text, toml_literal
from rt_sim.scenario import SCHEMA

HEADER = ("key", "type", "default", "allowed", "unit", "meaning")


def row(key: str, opt: Option) -> tuple[str, ...]:
    meaning = opt.doc
    if opt.applies_when is not None:
        meaning += f" [applies when {condition_text(opt)}]"
    return (key, opt.type_name, toml_literal(opt.default), opt.allowed, opt.unit or "-",
            meaning)


def matching(prefix: str, schema: dict[str, Option] = SCHEMA) -> list[str]:
    """The keys starting with ``prefix`` (all for ""), in schema order; OptionError, one line
    with the nearest key or section, when none does."""
    keys = [k for k in schema if k.startswith(prefix)]
    if keys:
        return keys
    sections = sorted({k.split(".", 1)[0] for k in schema if "." in k})
    near = closest(prefix, [*schema, *sections, *(f"{s}." for s in sections)])
    hint = (f"did you mean {near}?" if near else
            f"the sections are {', '.join(sections)}")
    raise OptionError(f"{prefix}: no key starts with it; {hint} (rtsim keys lists them all)")


def format_keys(prefix: str = "", schema: dict[str, Option] = SCHEMA) -> str:
    rows = [HEADER] + [row(k, schema[k]) for k in matching(prefix, schema)]
    widths = [max(len(r[i]) for r in rows) for i in range(len(HEADER) - 1)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)) + "  " + r[-1]
                     for r in rows)


def cmd_keys(args) -> int:
    print(format_keys(args.prefix))
    return 0


def register(sub) -> None:
    p = sub.add_parser("keys", help="list every scenario and fsw.* key: type, default, allowed "
                                    "values, unit, meaning",
                       description="Every key a scenario file or --set accepts, from the "
                                   "schema the scenario is validated with. `rtsim show` "
                                   "prints a resolved scenario instead.")
    p.add_argument("prefix", nargs="?", default="",
                   help="only the keys starting with it, e.g. fsw. or propulsion")
    p.set_defaults(func=cmd_keys)
