"""The paper's MPC controllers with control barrier functions, CrowdNav's environment and the
benchmark table, compiled in Rust (the ``crowdnav`` and ``problems`` crates).

- :class:`Controller`: a controller by name, robot, gamma and tuning overrides, called on an
  observation shaped like CrowdNav's; returns a :class:`Decision` (action, status, solve time,
  diagnostics).
- :class:`MpcPolicy`: the same behind CrowdNav's policy interface, for CrowdNav scripts.
- :class:`CrowdNavEnv`: the Rust CrowdNav environment with gymnasium's ``reset``/``step``;
  :func:`run_episode` plays one case as ``crowdnav run`` does.
- :func:`run_table`: ``crowdnav table``'s per-case records.

Bad names or values raise :class:`InvalidInput` (a ``ValueError``) with the command line's
message; a failure while running raises :class:`RunFailure` (a ``RuntimeError``).
"""

from ._native import VERSION, InvalidInput, RunFailure
from .controller import HUMAN_FIELDS, ROBOT_FIELDS, Action, Controller, Decision
from .env import CrowdNavEnv, run_episode
from .policy import ActionRot, ActionXY, MpcPolicy
from .table import Table, run_table

__version__ = VERSION

__all__ = [
    "Action",
    "ActionRot",
    "ActionXY",
    "Controller",
    "CrowdNavEnv",
    "Decision",
    "HUMAN_FIELDS",
    "InvalidInput",
    "MpcPolicy",
    "ROBOT_FIELDS",
    "RunFailure",
    "Table",
    "run_episode",
    "run_table",
]
