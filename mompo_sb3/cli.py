"""Command lines from dataclasses: one parser for the examples (``--name value`` per field).

Each field becomes ``--field-name`` with the field's annotated type; ``bool`` fields become a
``--flag/--no-flag`` pair (``argparse.BooleanOptionalAction``), so that ``--flag false`` cannot
silently mean True. Help text comes from ``field(metadata={"help": ...})`` when given.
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
        flag = f"--{field.name.replace('_', '-')}"
        default = field.default if field.default is not dataclasses.MISSING else None
        help_text = field.metadata.get("help", "")
        if kind is bool:
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=default, help=help_text)
        elif kind in _SCALARS:
            parser.add_argument(flag, type=kind, default=default, required=default is None,
                                help=f"{help_text} (default: %(default)s)".strip())  # fmt: skip
        else:
            raise TypeError(
                f"field {field.name!r} of {cls.__name__} has type {kind!r}; supported: bool, int, float, str, Path"
            )
    return parser


def parse_args(cls: type[T], description: str | None = None, argv: Sequence[str] | None = None) -> T:
    """Parse ``argv`` (default ``sys.argv[1:]``) into an instance of the dataclass ``cls``."""
    namespace: dict[str, Any] = vars(build_parser(cls, description).parse_args(argv))
    return cls(**namespace)


__all__ = ["build_parser", "parse_args"]
