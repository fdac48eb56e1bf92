"""``crowdnav table`` from Python: the per-case records instead of the files."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from typing import Any

from . import _options
from ._native import run_table as _run_table


@dataclass(frozen=True)
class Table:
    """A table's results: what ``crowdnav table`` writes, read back."""

    records: list[dict[str, Any]]
    """One dict per row and case, rows in table order, cases ascending: the lines of
    ``cases.jsonl`` (``controller``, ``gamma``, ``case``, ``outcome``, ``time``, ``steps``,
    ``danger_steps``, ``failures``, ``penalty_steps``, ``inexact_penalty_steps``,
    ``solve_ms_mean``, ``solve_ms_max``, ``min_dist``, ``path_length``, ``discomfort``,
    ``jerk``, ``brake_time``; ``crowdnav/README.md`` defines each)."""
    summary: list[dict[str, str]]
    """One dict per row: the lines of ``summary.csv``, as text."""
    settings: dict[str, Any]
    """``settings.json``: everything that decided the episodes."""
    cases_jsonl: str
    """The text of ``cases.jsonl``, byte for byte."""
    summary_csv: str
    """The text of ``summary.csv``."""
    settings_json: str
    """The text of ``settings.json``."""


def run_table(
    robot: str | None = None,
    *,
    controllers: Any = None,
    gammas: Any = None,
    cases: int | None = None,
    jobs: int | None = None,
    overrides: _options.Overrides = None,
    time_step: float | None = None,
    visible: bool = False,
    phase: str | None = None,
    crossing: str | None = None,
    humans: int | None = None,
    randomize_attributes: bool = False,
    solver: str | None = None,
    multistart: str | None = None,
    budget_ms: float | None = None,
    progress: bool = False,
) -> Table:
    """Runs ``crowdnav table`` with these options (``None`` gives the command line's default:
    the paper's rows for the robot, gammas 0.08, 0.10, 0.12, 500 cases, every core) and
    returns its records. ``controllers`` and ``gammas`` are lists (or comma-separated
    strings); every option is checked as the command line checks it, before anything runs.
    Nothing is written."""
    args = [
        *_options.env_args(robot, time_step, visible, phase, crossing, humans, randomize_attributes),
        *_options.solver_args(overrides, solver, multistart, budget_ms),
        *_options.option("controllers", _options.listing(controllers)),
        *_options.option("gammas", _options.listing(gammas)),
        *_options.option("cases", cases),
        *_options.option("jobs", jobs),
        *_options.switch("no-progress", not progress),
    ]
    settings_json, cases_jsonl, summary_csv = _run_table(args)
    records = [json.loads(line) for line in cases_jsonl.splitlines() if line]
    summary = list(csv.DictReader(io.StringIO(summary_csv)))
    return Table(
        records=records,
        summary=summary,
        settings=json.loads(settings_json),
        cases_jsonl=cases_jsonl,
        summary_csv=summary_csv,
        settings_json=settings_json,
    )
