"""Keyword arguments to the ``crowdnav`` command line's options.

The native part parses and checks the options with the command line's own definitions, so a
bad value raises the message ``crowdnav`` prints. ``None`` leaves an option out, which gives
the command line's default.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable, Mapping
from typing import Any, Union

Overrides = Union[Mapping[str, float], Iterable[tuple[str, float]], None]


def number(value: Any) -> str:
    """``value`` as the command line would be given it: integers plainly, other real numbers
    in Python's shortest round-trip form (which Rust reads back to the same float)."""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    return str(value)


def option(flag: str, value: Any) -> list[str]:
    """``[--flag=value]``, or nothing for ``None``."""
    if value is None:
        return []
    return [f"--{flag}={number(value)}"]


def switch(flag: str, on: bool) -> list[str]:
    """``[--flag]`` when ``on``."""
    return [f"--{flag}"] if on else []


def overrides_args(overrides: Overrides) -> list[str]:
    """``--set NAME=VALUE`` for each override, in the given order."""
    if overrides is None:
        return []
    pairs = overrides.items() if isinstance(overrides, Mapping) else overrides
    return [f"--set={name}={number(value)}" for name, value in pairs]


def listing(values: Any) -> str | None:
    """A comma-separated list of ``values`` (a string is passed as it is)."""
    if values is None or isinstance(values, str):
        return values
    return ",".join(number(v) for v in values)


def env_args(
    robot: str | None = None,
    time_step: float | None = None,
    visible: bool = False,
    phase: str | None = None,
    crossing: str | None = None,
    humans: int | None = None,
    randomize_attributes: bool = False,
) -> list[str]:
    """The environment options every ``crowdnav`` subcommand shares."""
    return [
        *option("robot", robot),
        *option("time-step", time_step),
        *switch("visible", visible),
        *option("phase", phase),
        *option("crossing", crossing),
        *option("humans", humans),
        *switch("randomize-attributes", randomize_attributes),
    ]


def solver_args(
    overrides: Overrides = None,
    solver: str | None = None,
    multistart: str | None = None,
    budget_ms: float | None = None,
) -> list[str]:
    """The MPC controllers' tuning and solver options."""
    return [
        *overrides_args(overrides),
        *option("solver", solver),
        *option("multistart", multistart),
        *option("budget-ms", budget_ms),
    ]
