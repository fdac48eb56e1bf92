"""Reading what the ``crowdnav`` binary writes."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def read_trajectory(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``crowdnav run --trajectory``'s CSV as its state columns and its ``solver_failed`` flags."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    assert header[-1] == "solver_failed", header
    states = np.array([[float(v) for v in row[:-1]] for row in body])
    failed = np.array([row[-1] == "1" for row in body])
    return states, failed


def run_output(stdout: str) -> dict[str, str]:
    """The ``name value`` lines of ``crowdnav run``'s output, by name."""
    out: dict[str, str] = {}
    for line in stdout.splitlines():
        for name in ("outcome", "time", "steps", "danger steps", "solver failures", "min clearance"):
            if line.startswith(name + " "):
                out[name] = line[len(name) + 1 :]
    return out
