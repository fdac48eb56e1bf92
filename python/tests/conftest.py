"""Shared fixtures: the ``crowdnav`` binary whose results the package must reproduce.

The binary is ``$CROWDNAV_BIN`` when set (``.ci/run`` sets it), otherwise it is built with
``cargo build --profile test-release -p crowdnav-python -p crowdnav --bin crowdnav`` in the
workspace: with the package selected too, its dependencies resolve with the package's
features, so the binary reuses what the package's build compiled.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

WORKSPACE = Path(__file__).resolve().parents[2]


def _build_binary() -> Path:
    cargo = ["cargo", "build", "--profile", "test-release", "-p", "crowdnav-python", "-p", "crowdnav"]
    cargo += ["--bin", "crowdnav"]
    subprocess.run(cargo, cwd=WORKSPACE, check=True)
    meta = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps"],
        cwd=WORKSPACE,
        check=True,
        capture_output=True,
        text=True,
    )
    return Path(json.loads(meta.stdout)["target_directory"]) / "test-release" / "crowdnav"


@pytest.fixture(scope="session")
def crowdnav_bin() -> Path:
    """The ``crowdnav`` binary."""
    given = os.environ.get("CROWDNAV_BIN")
    path = Path(given) if given else _build_binary()
    assert path.is_file(), f"no crowdnav binary at {path}"
    return path


@pytest.fixture(scope="session")
def cli(crowdnav_bin: Path):
    """Runs ``crowdnav ARGS...`` and returns the finished process (text output)."""

    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [str(crowdnav_bin), *args], capture_output=True, text=True, timeout=600
        )

    return run
