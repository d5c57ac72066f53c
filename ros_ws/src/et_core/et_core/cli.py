"""Command-line flags generated from a dataclass, so that its defaults and docstrings exist once.

Each field becomes ``--field-with-dashes``; its help is the field's docstring (the string literal
right after it) and its default. ``bool`` fields become ``--x/--no-x``; ``Path``, ``int``,
``float`` and ``str`` fields (and ``X | None`` of those) take one value of that type. A field's
``metadata`` may name its flag (``{"flag": "episodes"}`` for ``--episodes``) and its
``choices``; the parsed value keeps the field's name either way.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import itertools
import textwrap
import types
import typing
from pathlib import Path
from typing import Any

SCALAR_TYPES = (Path, int, float, str, bool)
"""The field types a flag can be made for."""


def field_docs(cls: type) -> dict[str, str]:
    """Field docstrings (the string literal after each field) of a dataclass, by name."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs = {}
    for node, following in itertools.pairwise(body):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(following, ast.Expr)
            and isinstance(following.value, ast.Constant)
            and isinstance(following.value.value, str)
        ):
            docs[node.target.id] = " ".join(following.value.value.split())
    return docs


def flag_type(annotation: Any) -> type:
    """The value type of a field annotation: ``int`` for ``int`` and for ``int | None``.
    Raises TypeError for anything a single flag cannot parse (lists, unions of two types)."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        others = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(others) == 1:
            annotation = others[0]
    if annotation not in SCALAR_TYPES:
        raise TypeError(f"no command-line flag for a field of type {annotation!r}")
    return annotation


def add_dataclass_flags(
    parser: argparse._ActionsContainer,
    cls: type,
    *,
    defaults_from_dataclass: bool,
    exclude: tuple[str, ...] = (),
) -> None:
    """One flag per field of ``cls``. With ``defaults_from_dataclass`` an unset flag gives the
    field's default; without it it gives None, so the caller can tell "not given" from "given
    the default" (and fill in defaults of its own). The help shows the field's default either
    way. ``parser`` may be an argument group; ``exclude`` names fields the caller parses
    itself. Raises TypeError for a field without a plain default or of a type ``flag_type``
    refuses."""
    docs = field_docs(cls)
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.name in exclude:
            continue
        kind = flag_type(hints[f.name])
        if f.default is dataclasses.MISSING:
            raise TypeError(f"{cls.__name__}.{f.name} has no plain default to show")
        doc = docs.get(f.name, "")
        if f.default is not None:
            doc = f"{doc} (default {f.default})"
        help_text = doc.replace("%", "%%")
        default = f.default if defaults_from_dataclass else None
        flag = "--" + f.metadata.get("flag", f.name).replace("_", "-")
        if kind is bool:
            parser.add_argument(
                flag,
                action=argparse.BooleanOptionalAction,
                default=default,
                help=help_text,
                dest=f.name,
            )
        else:
            parser.add_argument(
                flag,
                type=kind,
                default=default,
                help=help_text,
                dest=f.name,
                choices=f.metadata.get("choices"),
            )


def options_from_args(cls: type, args: argparse.Namespace, **given: Any) -> Any:
    """An instance of ``cls`` from the parsed flags that ``add_dataclass_flags`` made, and
    ``given`` for the fields it excluded."""
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(cls) if f.name not in given}
    return cls(**values, **given)
