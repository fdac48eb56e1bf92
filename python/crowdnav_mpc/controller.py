"""The paper's controllers (and ORCA) on observations shaped like CrowdNav's."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from . import _options
from ._native import InvalidInput, NativeController

ROBOT_FIELDS = ("px", "py", "vx", "vy", "radius", "gx", "gy", "v_pref", "theta")
"""The robot's full state, in CrowdNav's order (``FullState``)."""

HUMAN_FIELDS = ("px", "py", "vx", "vy", "radius")
"""A human's observable state, in CrowdNav's order (``ObservableState``)."""


class Action(NamedTuple):
    """One step's command, applied for the whole step.

    ``kind`` is ``"acceleration"`` (``x, y`` = ``ax, ay``, m/s^2: the double integrator),
    ``"velocity"`` (``vx, vy``, m/s: ORCA's holonomic command), ``"unicycle"`` (``x, y`` =
    forward speed ``v`` in m/s and turn rate ``omega`` in rad/s) or ``"brake"`` (a full stop,
    ``x = y = 0``).
    """

    kind: str
    x: float
    y: float

    def array(self) -> np.ndarray:
        """``[x, y]`` as a numpy array."""
        return np.array([self.x, self.y])


@dataclass(frozen=True)
class Decision:
    """What a controller decided for one step, with the solve's diagnostics."""

    action: Action
    """The command to apply."""
    solver_failed: bool
    """Whether the solve failed and the controller braked instead (the paper's Algorithm 1)."""
    brake_reason: str | None
    """Why it braked, ``None`` when it did not."""
    solve_time: float | None
    """Wall time of the solve (s), ``None`` for ORCA, which solves nothing."""
    failure: str | None
    """After a failed solve, the worst-violated constraint as the spec names it."""
    penalty_exact: bool | None
    """After an applied plan of SCMPC-CBF or Ours: whether the exact penalty of the softened
    safety rows was exact (the plan is the hard problem's); ``None`` otherwise."""

    @property
    def status(self) -> str:
        """``"solved"`` (a plan's first input), ``"failed"`` (braked) or ``"no-solve"`` (ORCA)."""
        if self.solver_failed:
            return "failed"
        return "solved" if self.solve_time is not None else "no-solve"


def _matrix(value: Any, what: str, columns: int) -> list[list[float]]:
    """``value`` as rows of ``columns`` floats (an empty value is no row)."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"{what} must be numbers: {e}") from e
    if array.size == 0:
        return []
    if array.ndim != 2 or array.shape[1] != columns:
        raise InvalidInput(f"{what} must be an array of shape (n, {columns}), got {array.shape}")
    return array.tolist()


def _vector(value: Any, what: str, length: int) -> list[float]:
    """``value`` as ``length`` floats."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"{what} must be numbers: {e}") from e
    if array.shape != (length,):
        raise InvalidInput(f"{what} must be an array of shape ({length},), got {array.shape}")
    return array.tolist()


class Controller:
    """A controller of the registry by name, as ``crowdnav run`` builds it.

    ``name`` is one of ``ORCA``, ``MPC-DC``, ``MPC-D-CBF``, ``SCMPC-CBF``, ``Ours`` (any
    case); ``robot`` ``"double-integrator"`` or ``"unicycle"``; ``gamma`` the CBF decay rate
    (0.10 when omitted, for the controllers that have one); ``overrides`` the tuning of
    ``--set NAME=VALUE`` (``{"a_max": 2.0}``); ``solver``, ``multistart`` and ``budget_ms``
    those of ``--solver``, ``--multistart`` and ``--budget-ms``. A bad name or value raises
    :class:`InvalidInput` with the command line's message.
    """

    def __init__(
        self,
        name: str,
        robot: str = "double-integrator",
        gamma: float | None = None,
        overrides: _options.Overrides = None,
        *,
        solver: str | None = None,
        multistart: str | None = None,
        budget_ms: float | None = None,
    ) -> None:
        args = [
            f"--controller={name}",
            *_options.option("gamma", gamma),
            *_options.option("robot", robot),
            *_options.solver_args(overrides, solver, multistart, budget_ms),
        ]
        self._native = NativeController(args)

    @property
    def name(self) -> str:
        """The name as the tables print it (``Ours``, ``MPC-D-CBF``, ``ORCA``)."""
        return self._native.name

    @property
    def robot(self) -> str:
        """The robot model of the MPC controllers."""
        return self._native.robot

    @property
    def gamma(self) -> float | None:
        """The CBF decay rate, ``None`` for ORCA and MPC-DC."""
        return self._native.gamma

    @property
    def kinematics(self) -> str:
        """CrowdNav's kinematics of the robot it drives: ``"unicycle"`` for the unicycle's MPC
        controllers, ``"holonomic"`` for the rest (ORCA, the double integrator)."""
        if self.name != "ORCA" and self.robot == "unicycle":
            return "unicycle"
        return "holonomic"

    def reset(self) -> None:
        """Forgets the previous episode (warm starts included); call it before each episode."""
        self._native.reset()

    def act(self, robot: Any, humans: Any, time_step: float) -> Decision:
        """Decides one step.

        ``robot`` is the robot's full state ``[px, py, vx, vy, radius, gx, gy, v_pref, theta]``
        (:data:`ROBOT_FIELDS`), ``humans`` an ``(n, 5)`` array of ``[px, py, vx, vy, radius]``
        (:data:`HUMAN_FIELDS`), ``time_step`` the control period (s). An environment's
        observation fits as ``controller.act(**obs, time_step=env.time_step)``.
        """
        r = _vector(robot, "the robot's state", len(ROBOT_FIELDS))
        h = _matrix(humans, "the humans' states", len(HUMAN_FIELDS))
        try:
            dt = float(time_step)
        except (TypeError, ValueError) as e:
            raise InvalidInput(f"the time step must be a number: {e}") from e
        (kind, x, y), failed, reason, solve_time, failure, exact = self._native.act(r, h, dt)
        return Decision(Action(kind, x, y), failed, reason, solve_time, failure, exact)

    def __repr__(self) -> str:
        gamma = "" if self.gamma is None else f", gamma={self.gamma}"
        return f"Controller({self.name!r}, robot={self.robot!r}{gamma})"
