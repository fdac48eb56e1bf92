"""CrowdNav's circle-crossing environment (the ``crowdnav`` crate's), gymnasium-shaped."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _options
from ._native import InvalidInput, NativeEnv
from .controller import Action, Controller, Decision

SUCCESS_REWARD = 1.0
"""CrowdNav's reward for reaching the goal."""
COLLISION_PENALTY = -0.25
"""CrowdNav's reward for a collision."""
DISCOMFORT_PENALTY_FACTOR = 0.5
"""CrowdNav's factor of the discomfort penalty ``(d_min - discomfort_dist) * factor * dt``."""

TERMINAL = {"reach_goal": "success", "collision": "collision", "timeout": "timeout"}
"""A step's terminal outcome and the episode outcome it gives (as ``cases.jsonl`` names it)."""


class CrowdNavEnv:
    """CrowdNav's environment: ORCA humans, one robot, CrowdNav's step rules.

    The options are those of the command line (``None`` gives its default): ``robot`` the
    robot model whose actions a plain array means, ``time_step`` (s, default 0.2),
    ``visible`` (humans see the robot), ``phase`` (``"test"``, ``"val"``, ``"train"``),
    ``crossing`` (``"circle"``, ``"square"``), ``humans`` (default 5) and
    ``randomize_attributes``. A case plays out exactly as ``crowdnav run --case K`` plays it
    under the same options.

    ``reset`` returns ``(observation, info)`` and ``step`` ``(observation, reward,
    terminated, truncated, info)`` as gymnasium's API does. An observation is a dict of
    ``robot`` (the full state ``[px, py, vx, vy, radius, gx, gy, v_pref, theta]``) and
    ``humans`` (an ``(n, 5)`` array of ``[px, py, vx, vy, radius]``).
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        robot: str | None = None,
        *,
        time_step: float | None = None,
        visible: bool = False,
        phase: str | None = None,
        crossing: str | None = None,
        humans: int | None = None,
        randomize_attributes: bool = False,
    ) -> None:
        args = _options.env_args(
            robot, time_step, visible, phase, crossing, humans, randomize_attributes
        )
        self._native = NativeEnv(args)
        self._next_case = 0

    @property
    def robot(self) -> str:
        """The robot model (``"double-integrator"`` or ``"unicycle"``)."""
        return self._native.robot

    @property
    def time_step(self) -> float:
        """The simulation and control time step (s)."""
        return self._native.time_step

    @property
    def time_limit(self) -> float:
        """The time limit (s): a step that starts at ``time_limit - 1`` or later times out."""
        return self._native.time_limit

    @property
    def discomfort_dist(self) -> float:
        """The clearance below which a step is dangerous (m)."""
        return self._native.discomfort_dist

    @property
    def case(self) -> int:
        """The case of the current episode."""
        return self._native.case

    def reset(
        self,
        *,
        seed: int | None = None,
        options: dict[str, Any] | None = None,
        case: int | None = None,
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Starts a case: ``case``, else ``options["case"]``, else ``seed``, else the case after
        the previous one (from 0). A case fixes everything random in an episode (CrowdNav's
        numpy seed is the phase's offset plus the case), so a seed is a case index."""
        if case is None and options is not None:
            case = options.get("case")
        if case is None:
            case = seed if seed is not None else self._next_case
        if isinstance(case, bool) or not isinstance(case, (int, np.integer)):
            raise InvalidInput(f"the case must be an integer, got {case!r}")
        robot, humans = self._native.reset(int(case))
        self._next_case = int(case) + 1
        return _observation(robot, humans), {"case": int(case), "time": 0.0, "steps": 0}

    def step(
        self, action: Any
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Advances one step with ``action``: an :class:`Action` (or a :class:`Decision`), an
        object with ``vx`` and ``vy`` (CrowdNav's ``ActionXY``: a velocity), or two numbers
        read by the robot model (``[ax, ay]`` for the double integrator, ``[v, omega]`` for
        the unicycle). The reward is CrowdNav's; a collision or the goal terminates the
        episode, the time limit truncates it."""
        kind, x, y = self._action(action)
        outcome, clearance, time, steps = self._native.step(kind, x, y)
        robot, humans = self._native.observation()
        info: dict[str, Any] = {
            "outcome": outcome,
            "min_clearance": clearance,
            "time": time,
            "steps": steps,
            "case": self.case,
        }
        if outcome in TERMINAL:
            info["episode_outcome"] = TERMINAL[outcome]
        reward = self._reward(outcome, clearance)
        terminated = outcome in ("reach_goal", "collision")
        truncated = outcome == "timeout"
        return _observation(robot, humans), reward, terminated, truncated, info

    def observation(self) -> dict[str, np.ndarray]:
        """The current observation."""
        return _observation(*self._native.observation())

    def trajectory(self) -> np.ndarray:
        """The episode's states so far, one row per step plus the initial one: ``time``, the
        robot's ``px, py, vx, vy, heading``, then ``px, py, vx, vy`` of each human (the
        columns of ``crowdnav run --trajectory`` but its last, ``solver_failed``)."""
        return np.array(self._native.trajectory(), dtype=np.float64)

    def _reward(self, outcome: str, clearance: float) -> float:
        if outcome == "reach_goal":
            return SUCCESS_REWARD
        if outcome == "collision":
            return COLLISION_PENALTY
        if outcome == "danger":
            return (clearance - self.discomfort_dist) * DISCOMFORT_PENALTY_FACTOR * self.time_step
        return 0.0

    def _action(self, action: Any) -> tuple[str, float, float]:
        if isinstance(action, Decision):
            action = action.action
        if isinstance(action, Action):
            return action.kind, float(action.x), float(action.y)
        if hasattr(action, "vx") and hasattr(action, "vy"):
            return "velocity", float(action.vx), float(action.vy)
        if hasattr(action, "v") and hasattr(action, "r"):
            raise InvalidInput(
                "CrowdNav's ActionRot turns by r before it moves, which this environment's "
                "unicycle does not: give Action('unicycle', v, omega) with omega = r / time_step"
            )
        try:
            x, y = (float(v) for v in np.asarray(action, dtype=np.float64).reshape(-1))
        except (TypeError, ValueError) as e:
            raise InvalidInput(
                "an action is an Action, a Decision, an object with vx and vy, or two numbers"
            ) from e
        kind = "unicycle" if self.robot == "unicycle" else "acceleration"
        return kind, x, y


def _observation(robot: list[float], humans: list[list[float]]) -> dict[str, np.ndarray]:
    return {
        "robot": np.array(robot, dtype=np.float64),
        "humans": np.array(humans, dtype=np.float64).reshape(-1, 5),
    }


def run_episode(env: CrowdNavEnv, controller: Controller, case: int) -> dict[str, Any]:
    """Runs ``controller`` on ``case`` of ``env`` until the episode ends, as ``crowdnav run``
    does (the controller is reset first), and returns the figures ``run`` prints first:
    ``outcome``
    (``success``, ``collision``, ``timeout``), ``time`` (s), ``steps``, ``danger_steps``,
    ``failures``, ``min_dist`` (m), ``solve_times`` (s, one per solve) and the
    ``trajectory`` (:meth:`CrowdNavEnv.trajectory`) with its ``solver_failed`` flags."""
    controller.reset()
    obs, _ = env.reset(case=case)
    danger = failures = 0
    min_dist = float("inf")
    solve_times: list[float] = []
    failed = [False]
    while True:
        decision = controller.act(**obs, time_step=env.time_step)
        failures += decision.solver_failed
        failed.append(decision.solver_failed)
        if decision.solve_time is not None:
            solve_times.append(decision.solve_time)
        obs, _, terminated, truncated, info = env.step(decision)
        min_dist = min(min_dist, info["min_clearance"])
        danger += info["outcome"] == "danger"
        if terminated or truncated:
            return {
                "outcome": info["episode_outcome"],
                "time": info["time"],
                "steps": info["steps"],
                "danger_steps": danger,
                "failures": failures,
                "min_dist": min_dist,
                "solve_times": solve_times,
                "trajectory": env.trajectory(),
                "solver_failed": np.array(failed),
            }
