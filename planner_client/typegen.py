"""Writes :mod:`planner_client.types` from the service's OpenAPI document, so the client's
answer types are the server's schemas, never a hand copy.

``python -m planner_client.typegen [--write] [openapi.json]`` prints the module, or with
``--write`` replaces ``planner_client/types.py`` (without a file, from the document of the
service in this checkout, which needs the service extra); the tests check that the
committed module is what this writes.

Every schema an answer refers to becomes a ``TypedDict`` (fields the schema does not
require are ``NotRequired``), an enum of strings a ``Literal``; the client's names for the
answers follow as aliases.
"""
from __future__ import annotations

import json
import keyword
import sys
from pathlib import Path
from typing import Any

#: the client's names for the service's answers
ALIASES = {"Results": "ResultsResponse", "CostMatrix": "CostResponse",
           "FleetPlan": "FleetPlanResponse", "Assignment": "FleetAssignResponse",
           "Job": "JobInfo", "OrderUpdate": "OrderUpdateResponse",
           "Catalogue": "AlgorithmsResponse"}
REF = "#/components/schemas/"
HEADER = '''"""The shapes of the service's answers, as typed dicts, written by
``python -m planner_client.typegen`` from the service's OpenAPI document (``/openapi.json``
has every field with its description). Do not edit by hand."""
from __future__ import annotations

from typing import Any, Literal, NotRequired, TypedDict
'''


def _refs(schema: Any, out: set[str]) -> None:
    if isinstance(schema, dict):
        ref = schema.get("$ref")
        if isinstance(ref, str) and ref.startswith(REF):
            out.add(ref[len(REF):])
        for v in schema.values():
            _refs(v, out)
    elif isinstance(schema, list):
        for v in schema:
            _refs(v, out)


def answer_schemas(doc: dict) -> list[str]:
    """The component names every operation's 2xx JSON answers refer to, with everything
    they refer to in turn, sorted."""
    comps = doc["components"]["schemas"]
    todo: set[str] = set()
    for ops in doc["paths"].values():
        for op in ops.values():
            for status, resp in (op.get("responses") or {}).items():
                if str(status).startswith("2"):
                    _refs((resp.get("content") or {}).get("application/json"), todo)
    done: set[str] = set()
    while todo:
        name = todo.pop()
        if name in done or name not in comps:
            continue
        done.add(name)
        found: set[str] = set()
        _refs(comps[name], found)
        todo |= found - done
    return sorted(done)


def annotation(s: dict) -> str:
    """The Python type of a JSON schema."""
    if not s:
        return "Any"
    if "$ref" in s:
        return s["$ref"][len(REF):]
    for key in ("anyOf", "oneOf"):
        if key in s:
            parts = []
            for p in s[key]:
                a = annotation(p)
                if a not in parts:
                    parts.append(a)
            return " | ".join(parts)
    if "const" in s:
        return f"Literal[{s['const']!r}]"
    if "enum" in s:
        return "Literal[" + ", ".join(repr(v) for v in s["enum"]) + "]"
    t = s.get("type")
    if t == "array":
        return f"list[{annotation(s.get('items') or {})}]"
    if t == "object":
        extra = s.get("additionalProperties")
        return f"dict[str, {annotation(extra) if isinstance(extra, dict) else 'Any'}]"
    return {"integer": "int", "number": "float", "string": "str", "boolean": "bool",
            "null": "None"}.get(t, "Any")


def wrapped(line: str, width: int = 96) -> str:
    """``line`` broken after commas inside brackets to fit ``width`` (continuation lines
    indented by eight)."""
    out, depth, start, cut = [], 0, 0, -1
    for k, ch in enumerate(line):
        depth += ch in "[(" and 1 or (ch in "])" and -1 or 0)
        if ch == "," and depth > 0:
            cut = k + 1
        if k - start >= width - (8 if out else 0) and cut > start:
            out.append(line[start:cut])
            start = cut + 1                      # the space after the comma
            cut = -1
    out.append(line[start:])
    return ("\n" + " " * 8).join(out)


def _fields(s: dict) -> dict[str, str]:
    """A schema's fields as their annotations (``NotRequired`` where not required)."""
    required = set(s.get("required") or ())
    out = {}
    for field, fs in s["properties"].items():
        if not field.isidentifier() or keyword.iskeyword(field):
            raise ValueError(f"{field} is not a Python name")
        a = annotation(fs)
        out[field] = a if field in required else f"NotRequired[{a}]"
    return out


#: fields two answers must share, at the least, for one to be written as the other's subclass
SHARED = 8


def _base(name: str, fields: dict[str, str], all_fields: dict[str, dict[str, str]]) -> str:
    """The largest other answer schema (of at least SHARED fields) whose fields are all
    ``name``'s, as they are (a pydantic subclass: PlanResponse of PlanAnswer), or
    ``TypedDict``."""
    best = None
    for other, of in all_fields.items():
        if other != name and SHARED <= len(of) < len(fields) and \
                all(fields.get(k) == v for k, v in of.items()) and \
                (best is None or len(of) > len(all_fields[best])):
            best = other
    return best or "TypedDict"


def _typed_dict(name: str, items: list[str], width: int = 92) -> str:
    """``name = TypedDict(name, {items})`` on one line, or the items packed into lines of
    ``width``."""
    one = f"{name} = TypedDict({name!r}, {{{' '.join(items)[:-1]}}})"
    if len(one) <= width:
        return one + "\n"
    lines, line = [f"{name} = TypedDict({name!r}, {{"], "   "
    for item in items:
        if len(line) + 1 + len(item) > width and line.strip():
            lines.append(line)
            line = "   "
        line += " " + item
    lines.append(line[:-1] + "})")
    return "\n".join(lines) + "\n"


def render(doc: dict) -> str:
    """The module's text: each answer schema a ``TypedDict`` in the functional form, its
    fields packed a few to a line (their types as strings: the schemas refer to each other
    in any order); one whose fields are all another's a subclass of it."""
    comps = doc["components"]["schemas"]
    names = answer_schemas(doc)
    all_fields = {n: _fields(comps[n]) for n in names if "properties" in comps[n]}
    bases = {n: _base(n, f, all_fields) for n, f in all_fields.items()}
    names = sorted(names, key=lambda n: (bases.get(n, "TypedDict") != "TypedDict", n))
    blocks = [HEADER]
    for name in names:
        s = comps[name]
        if "properties" not in s:
            blocks.append(wrapped(f"{name} = {annotation(s)}") + "\n")
            continue
        fields, base = all_fields[name], bases[name]
        if base == "TypedDict":
            blocks.append(_typed_dict(name, [f"{k!r}: {a!r}," for k, a in fields.items()]))
            continue
        lines = [f"class {name}({base}):"]
        lines += [wrapped(f"    {field}: {a}") for field, a in fields.items()
                  if field not in all_fields[base]]
        blocks.append("\n".join(lines) + "\n")
    aliases = [f"{alias} = {target}" for alias, target in ALIASES.items() if target in names]
    blocks.append("# the client's names for the answers\n" + "\n".join(aliases) + "\n")
    return "\n".join(blocks)


def service_document() -> dict:
    """The OpenAPI document of the service in this checkout."""
    from app.main import create_app
    from app.settings import Settings
    return create_app(Settings(warm_up=False)).openapi()


TYPES = Path(__file__).with_name("types.py")


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    write = "--write" in argv
    files = [a for a in argv if a != "--write"]
    text = render(json.loads(Path(files[0]).read_text()) if files else service_document())
    if write:
        TYPES.write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
