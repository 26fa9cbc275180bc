"""Command-line options generated from config dataclasses, so that no default is typed twice.

Each field becomes `--field-name` with the field's default and the help text of its line in
the class's `Args:` docstring. Supported field types: bool, int, float, str, Path, their
`| None` forms, `Literal[...]` and `tuple[str, ...]`.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import types
import typing
from collections.abc import Iterable
from pathlib import Path
from typing import Any, Literal

_MISSING = dataclasses.MISSING


def field_docs(cls: type) -> dict[str, str]:
    """`name: text` entries of a dataclass's `Args:` docstring (also `a, b: text`)."""
    docs: dict[str, str] = {}
    text = (cls.__doc__ or "").split("Args:", 1)
    if len(text) < 2:
        return docs
    current: list[str] = []
    for line in text[1].splitlines():
        match = re.match(r"^\s{4,8}([a-z_][a-z0-9_, ]*):\s*(.*)$", line)
        if match:
            current = [name.strip() for name in match.group(1).split(",")]
            for name in current:
                docs[name] = match.group(2).strip()
        elif line.strip() and current:
            for name in current:
                docs[name] += " " + line.strip()
    return docs


def _flag(name: str, prefix: str) -> str:
    return "--" + (prefix + name).replace("_", "-")


def _resolved_type(cls: type, name: str) -> Any:
    return typing.get_type_hints(cls)[name]


def _optional(type_: Any) -> tuple[Any, bool]:
    args = typing.get_args(type_)
    if typing.get_origin(type_) in (typing.Union, types.UnionType) and type(None) in args:
        rest = [a for a in args if a is not type(None)]
        return rest[0], True
    return type_, False


def _default(field: dataclasses.Field) -> Any:
    if field.default is not _MISSING:
        return field.default
    if field.default_factory is not _MISSING:  # type: ignore[misc]
        return field.default_factory()  # type: ignore[misc]
    return _MISSING


def add_options(parser: argparse.ArgumentParser, cls: type, *, fields: Iterable[str] | None = None,
                skip: Iterable[str] = (), prefix: str = "", overrides: bool = False,
                defaults: Any = None, required: Iterable[str] = (), about: str = "") -> None:
    """Add one option per field of dataclass `cls`.

    Args:
        fields: only these fields (default: all but `skip` and nested dataclasses).
        prefix: flag prefix (`base_` gives `--base-steps`); the destination keeps it.
        overrides: flags default to None (keep the value of a preset); help shows `defaults`'s.
        defaults: an instance whose values are the defaults shown (default: the field defaults).
        required: fields the command line must give.
        about: what the options are of, before each help text (e.g. the stage of a prefix).
    """
    docs = field_docs(cls)
    wanted = None if fields is None else list(fields)
    by_name = {f.name: f for f in dataclasses.fields(cls)}
    names = wanted if wanted is not None else [n for n in by_name if n not in set(skip)]
    required = set(required)
    for name in names:
        field = by_name[name]
        type_, optional = _optional(_resolved_type(cls, name))
        if dataclasses.is_dataclass(type_):
            continue
        default = getattr(defaults, name) if defaults is not None else _default(field)
        # argparse formats help with %: a docstring's own % must be doubled.
        text = f"{about}: {docs.get(name, '')}" if about else docs.get(name, "")
        kwargs: dict[str, Any] = {"dest": prefix + name, "help": text.replace("%", "%%")}
        if typing.get_origin(type_) is Literal:
            kwargs["choices"] = list(typing.get_args(type_))
            kwargs["type"] = type(kwargs["choices"][0])
        elif type_ is bool:
            kwargs["action"] = argparse.BooleanOptionalAction
        elif typing.get_origin(type_) is tuple:
            kwargs["nargs"] = "+"
            kwargs["type"] = typing.get_args(type_)[0]
        elif type_ in (int, float, str, Path):
            kwargs["type"] = type_
        else:
            raise TypeError(f"{cls.__name__}.{name}: no command-line form for {type_!r}")
        if name in required:
            kwargs["required"] = True
        elif overrides:
            kwargs["default"] = None
            if default is not _MISSING:
                kwargs["help"] = f"{kwargs['help']} (default: {repr(default).replace('%', '%%')})".strip()
        elif default is not _MISSING:
            kwargs["default"] = default
            kwargs["help"] = f"{kwargs['help']} (default: %(default)r)".strip()
        elif not optional:
            kwargs["required"] = True
        parser.add_argument(_flag(name, prefix), **kwargs)


def values_from(args: argparse.Namespace, cls: type, prefix: str = "", *,
                skip_none: bool = False) -> dict[str, Any]:
    """The values of `cls`'s fields that `add_options` added (tuples as tuples; `skip_none`
    leaves out overrides the command line did not give)."""
    values = {}
    for field in dataclasses.fields(cls):
        dest = prefix + field.name
        if not hasattr(args, dest):
            continue
        value = getattr(args, dest)
        if skip_none and value is None:
            continue
        if isinstance(value, list):
            value = tuple(value)
        if isinstance(value, Path):
            value = str(value) if _optional(_resolved_type(cls, field.name))[0] is str else value
        values[field.name] = value
    return values
