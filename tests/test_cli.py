"""The examples' and benchmarks' command lines (mompo_sb3.cli)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from mompo_sb3 import cli


@dataclasses.dataclass
class Args:
    task: str = dataclasses.field(metadata={"positional": True, "choices": ["a", "b"]})
    steps: int = 10
    rate: float = 0.5
    out: Path = Path("outputs/x")
    fast: bool = False
    slow: bool = True
    seeds: list[int] = dataclasses.field(default_factory=lambda: [0])
    target: float | None = None


def test_types_defaults_and_lists():
    args = cli.parse_args(Args, argv=["a"])
    assert args == Args("a")
    args = cli.parse_args(Args, argv=["b", "--steps", "7", "--rate", "2", "--out", "o", "--seeds", "1", "2", "--target", "3"])
    assert (args.steps, args.rate, args.out, args.seeds, args.target) == (7, 2.0, Path("o"), [1, 2], 3.0)
    assert isinstance(args.steps, int) and isinstance(args.out, Path)


def test_bool_flags_cannot_be_given_a_value_that_reads_as_true():
    assert cli.parse_args(Args, argv=["a", "--fast"]).fast is True
    assert cli.parse_args(Args, argv=["a", "--no-slow"]).slow is False
    with pytest.raises(SystemExit):  # the old type=bool parser made "--fast false" True
        cli.parse_args(Args, argv=["a", "--fast", "false"])


def test_bad_values_and_types_are_refused():
    with pytest.raises(SystemExit):
        cli.parse_args(Args, argv=["c"])  # not a choice
    with pytest.raises(SystemExit):
        cli.parse_args(Args, argv=["a", "--steps", "1.5"])

    @dataclasses.dataclass
    class Bad:
        mapping: dict = dataclasses.field(default_factory=dict)

    with pytest.raises(TypeError, match="mapping"):
        cli.build_parser(Bad)
