"""Options declared once: each option is a dataclass field made by :func:`option` (its
name, type and default are the field's; its range and help the field's metadata), and the
parser and the JSON schema of an options object come from the dataclass
(:class:`OptionSpec`), as pydantic-settings or click do. Every number goes through the
one number parser (:func:`planner_core.numbers.number`)."""
from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any, Generic, TypeVar

from . import numbers
from .errors import InvalidRequest

T = TypeVar("T")


def bad_option(option: str, value: Any, reason: str) -> InvalidRequest:
    return InvalidRequest(f"option {option!r}: {reason}",
                          {"option": option, "value": jsonable(value), "reason": reason})


def jsonable(v: Any) -> Any:
    if isinstance(v, (str, int, float, bool)) or v is None:
        return numbers.shown(v)
    return repr(v)[:200]


class Kind:
    """What values an option takes: ``parse(name, raw JSON value)`` checks the JSON type
    and range first; ``schema()`` is its JSON schema."""

    def parse(self, name: str, v: Any) -> Any:
        raise NotImplementedError

    def schema(self) -> dict[str, Any]:
        raise NotImplementedError


@dataclass(frozen=True)
class Number(Kind):
    """A number in ``[minimum, maximum]`` (``above``: greater than ``minimum``), a whole
    one with ``integer``."""
    minimum: float = -math.inf
    maximum: float = math.inf
    integer: bool = False
    above: bool = False

    def parse(self, name: str, v: Any) -> float | int:
        return numbers.number(v, name, minimum=self.minimum, maximum=self.maximum,
                              integer=self.integer, strict=self.above, refuse=bad_option)

    def schema(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "integer" if self.integer else "number"}
        if math.isfinite(self.minimum):
            out["exclusiveMinimum" if self.above else "minimum"] = self.minimum
        if math.isfinite(self.maximum):
            out["maximum"] = self.maximum
        return out


@dataclass(frozen=True)
class Boolean(Kind):
    def parse(self, name: str, v: Any) -> bool:
        if not isinstance(v, bool):
            raise bad_option(name, v, "must be true or false")
        return v

    def schema(self) -> dict[str, Any]:
        return {"type": "boolean"}


@dataclass(frozen=True)
class OneOf(Kind):
    """One of ``values`` (strings, or whole numbers of exactly that type)."""
    values: tuple

    def parse(self, name: str, v: Any) -> Any:
        if not any(type(v) is type(a) and v == a for a in self.values):
            raise bad_option(name, v, f"must be one of {', '.join(map(str, self.values))}")
        return v

    def schema(self) -> dict[str, Any]:
        return {"enum": list(self.values)}


@dataclass(frozen=True)
class NumberOr(Kind):
    """A number of ``number``'s range, or the word ``word``."""
    number: Number
    word: str

    def parse(self, name: str, v: Any) -> float | str:
        if isinstance(v, str):
            if v == self.word:
                return v
            raise bad_option(name, v, f"must be a number >= {self.number.minimum:g} or "
                                      f'"{self.word}"')
        return self.number.parse(name, v)

    def schema(self) -> dict[str, Any]:
        return {"anyOf": [self.number.schema(), {"const": self.word}]}


@dataclass(frozen=True)
class Nullable(Kind):
    """``kind``, or null (None)."""
    kind: Kind

    def parse(self, name: str, v: Any) -> Any:
        return None if v is None else self.kind.parse(name, v)

    def schema(self) -> dict[str, Any]:
        return {"anyOf": [self.kind.schema(), {"type": "null"}]}


def option(default: Any, kind: Kind, help: str) -> Any:
    """A dataclass field that is an option: ``default``, what values it takes, and its
    help (with units)."""
    return field(default=default, metadata={"kind": kind, "help": help})


class OptionSpec(Generic[T]):
    """The options of a dataclass made with :func:`option` fields: their names, the
    parser of a JSON options object, and its JSON schema. ``what``: what they are called
    in errors ("option", "fleet option")."""

    def __init__(self, cls: type[T], description: str, what: str = "option"):
        self.cls, self.description, self.what = cls, description, what
        self.kinds: dict[str, Kind] = {}
        self.help: dict[str, str] = {}
        self.defaults: dict[str, Any] = {}
        for f in fields(cls):           # type: ignore[arg-type]
            if "kind" in f.metadata:
                self.kinds[f.name] = f.metadata["kind"]
                self.help[f.name] = f.metadata["help"]
                self.defaults[f.name] = None if f.default is MISSING else f.default
        self.names = tuple(self.kinds)

    def parse(self, raw: Any, base: T | None = None) -> T:
        """``base`` (default: the defaults) with the explicit options ``raw`` applied,
        each checked (INVALID_REQUEST naming the option otherwise)."""
        if not isinstance(raw, dict):
            raise InvalidRequest("options must be an object", {"value": jsonable(raw)})
        base = self.cls() if base is None else base
        if not raw:
            return base
        unknown = sorted(str(k)[:100] for k in set(raw) - set(self.kinds))
        if unknown:
            raise InvalidRequest(f"unknown {self.what}(s): {', '.join(unknown)}",
                                 {"unknown": unknown, "known": list(self.names)})
        return replace(base, **{k: self.kinds[k].parse(k, v)      # type: ignore[type-var]
                                for k, v in raw.items()})

    def schema(self) -> dict[str, Any]:
        """The JSON schema of an options object (the service's OpenAPI shows it)."""
        props = {}
        for name, kind in self.kinds.items():
            s = kind.schema()
            default = self.defaults[name]
            props[name] = {**s, "description": self.help[name]
                           + ("" if default is None else f"; default {_shown(default)}")}
        return {"type": "object", "additionalProperties": False,
                "description": self.description, "properties": props}


def _shown(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and v.is_integer():
        return f"{v:g}"
    return str(v)
