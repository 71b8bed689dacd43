"""Configuration trees (nested frozen dataclasses) to and from JSON, as ``config.json`` holds them.

Reading is strict where a typing error would go unnoticed: a key the tree does not have is
refused, naming it (a misspelt option would otherwise run at its default), and every value is
checked against its field's type by pydantic. A key the file lacks takes its field's default:
a file written before an option existed reads as it ran.
"""

from __future__ import annotations

import json
import typing
from dataclasses import fields, is_dataclass
from typing import TypeVar

from pydantic import TypeAdapter, ValidationError

T = TypeVar("T")


class ConfigTreeError(ValueError):
    """A document that is not a configuration of the expected kind; the message names the keys."""


def tree_to_json(tree: object) -> dict:
    """The tree as JSON values (paths as strings, tuples as lists)."""
    return json.loads(TypeAdapter(type(tree)).dump_json(tree))


def tree_from_json(cls: type[T], doc: dict) -> T:
    """The cls the JSON document describes (tree_to_json's inverse)."""
    if not isinstance(doc, dict):
        raise ConfigTreeError(f"expected an object of {cls.__name__}'s options, got {type(doc).__name__}")
    unknown = _unknown_keys(cls, doc)
    if unknown:
        raise ConfigTreeError(f"unknown option(s) {', '.join(unknown)} (no such field of {cls.__name__})")
    try:
        return TypeAdapter(cls).validate_python(doc)
    except ValidationError as err:
        problems = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in err.errors())
        raise ConfigTreeError(problems) from None


def tree_differences(a: dict, b: dict, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two JSON trees."""
    out = []
    for key in sorted(set(a) | set(b)):
        name = f"{prefix}{key}"
        va, vb = a.get(key), b.get(key)
        if isinstance(va, dict) and isinstance(vb, dict):
            out.extend(tree_differences(va, vb, f"{name}."))
        elif va != vb:
            out.append(name)
    return out


def _unknown_keys(cls: type, doc: dict, prefix: str = "") -> list[str]:
    hints = typing.get_type_hints(cls)
    names = {f.name for f in fields(cls)}
    out = [f"{prefix}{key}" for key in doc if key not in names]
    for f in fields(cls):
        kind, value = hints[f.name], doc.get(f.name)
        if is_dataclass(kind) and isinstance(value, dict):
            out.extend(_unknown_keys(kind, value, f"{prefix}{f.name}."))
    return out
