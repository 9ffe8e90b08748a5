"""Command lines from dataclasses: one parser for every example and benchmark (``--name value`` per field).

Each field becomes ``--field-name`` with the field's annotated type; ``bool`` fields become a
``--flag/--no-flag`` pair (``argparse.BooleanOptionalAction``), so that ``--flag false`` cannot
silently mean True; ``list[int]``/``list[float]``/``list[str]`` fields take one or more values;
``X | None = None`` fields are optional. ``field(metadata={"help": ..., "choices": [...]})``
adds help text and allowed values; ``metadata={"positional": True}`` makes a field (with no
default) a positional argument.
"""

from __future__ import annotations

import argparse
import dataclasses
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")

_SCALARS = (int, float, str, Path)


def build_parser(cls: type, description: str | None = None) -> argparse.ArgumentParser:
    """An ``ArgumentParser`` with one option per field of the dataclass ``cls``."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    hints = typing.get_type_hints(cls)
    parser = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    for field in dataclasses.fields(cls):
        kind = hints[field.name]
        optional = type(None) in typing.get_args(kind)  # `X | None = None`: not required
        if optional:
            kind = next(arg for arg in typing.get_args(kind) if arg is not type(None))
        flag = field.name if field.metadata.get("positional") else f"--{field.name.replace('_', '-')}"
        default: Any = None
        if field.default is not dataclasses.MISSING:
            default = field.default
        elif field.default_factory is not dataclasses.MISSING:
            default = field.default_factory()
        required = default is None and not optional
        help_text = f"{field.metadata.get('help', '')} (default: %(default)s)".strip()
        choices = field.metadata.get("choices")
        if kind is bool:
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=default, help=help_text)
        elif kind in _SCALARS and field.metadata.get("positional"):
            parser.add_argument(flag, type=kind, choices=choices, help=field.metadata.get("help"))
        elif kind in _SCALARS:
            parser.add_argument(flag, type=kind, default=default, required=required, choices=choices, help=help_text)
        elif typing.get_origin(kind) is list and typing.get_args(kind)[0] in _SCALARS:
            item = typing.get_args(kind)[0]
            parser.add_argument(
                flag, type=item, nargs="+", default=default, required=required, choices=choices, help=help_text
            )
        else:
            raise TypeError(
                f"field {field.name!r} of {cls.__name__} has type {kind!r}; "
                "supported: bool, int, float, str, Path, list of those, or one of them | None"
            )
    return parser


def parse_args(cls: type[T], description: str | None = None, argv: Sequence[str] | None = None) -> T:
    """Parse ``argv`` (default ``sys.argv[1:]``) into an instance of the dataclass ``cls``."""
    namespace: dict[str, Any] = vars(build_parser(cls, description).parse_args(argv))
    return cls(**namespace)


__all__ = ["build_parser", "parse_args"]
