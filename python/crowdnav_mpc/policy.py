"""A CrowdNav policy (``crowd_sim``'s ``Policy`` interface) driven by one of the controllers.

The class is duck-typed: it does not import ``crowd_sim``. CrowdNav's environment checks
actions with ``isinstance`` against its own ``ActionXY`` and ``ActionRot``, so the policy
returns those classes when ``crowd_sim`` is already loaded (as it is in a CrowdNav script),
the classes given to it otherwise, and this module's look-alike named tuples by default.

Mapping of the observation (``JointState``): ``state.self_state`` is CrowdNav's ``FullState``
``(px, py, vx, vy, radius, gx, gy, v_pref, theta)``, read as the robot's position, velocity,
radius, goal, preferred speed and heading; each of ``state.human_states`` is an
``ObservableState`` ``(px, py, vx, vy, radius)``. The time step is the policy's
``time_step``, which CrowdNav's environment sets at every reset.

Mapping of the action:

- ORCA (holonomic): its velocity, as ``ActionXY(vx, vy)``.
- Double integrator (``kinematics = "holonomic"``): the acceleration ``a`` becomes the
  velocity of the step's displacement, ``ActionXY(vx + a_x dt / 2, vy + a_y dt / 2)``, so the
  robot moves to the planned position and CrowdNav's collision check (on the segment swept at
  the commanded velocity) is the one the Rust environment makes. CrowdNav then reports that
  velocity as the robot's, not the planned end-of-step ``v + a dt``.
- Unicycle (``kinematics = "unicycle"``): speed ``v`` and turn rate ``omega`` become
  ``ActionRot(v, omega dt)``, CrowdNav's rotation per step. CrowdNav turns first and then
  moves along the new heading, while the controllers' model (and the Rust environment) moves
  along the old heading and then turns: the paths differ by one step's turn.
- A brake (after a failed solve): ``ActionXY(0, 0)`` or ``ActionRot(0, 0)``.
"""

from __future__ import annotations

import sys
from collections import namedtuple
from typing import Any

from . import _options
from ._native import InvalidInput
from .controller import Controller, Decision

ActionXY = namedtuple("ActionXY", ["vx", "vy"])
"""A look-alike of ``crowd_sim.envs.utils.action.ActionXY``."""
ActionRot = namedtuple("ActionRot", ["v", "r"])
"""A look-alike of ``crowd_sim.envs.utils.action.ActionRot``."""


def _crowd_sim_actions() -> tuple[Any, Any] | None:
    module = sys.modules.get("crowd_sim.envs.utils.action")
    if module is None:
        return None
    return getattr(module, "ActionXY", ActionXY), getattr(module, "ActionRot", ActionRot)


class MpcPolicy:
    """A CrowdNav robot policy: one of the paper's controllers (or ORCA) by name.

    The arguments are :class:`~crowdnav_mpc.Controller`'s; ``action_xy`` and ``action_rot``
    are the action classes to return (by default ``crowd_sim``'s when it is loaded). The
    controller is reset at the start of every episode, which the policy tells from the
    environment's time being 0 (CrowdNav's ``env.global_time``; with no environment set,
    call :meth:`reset`).
    """

    def __init__(
        self,
        controller: str = "Ours",
        robot: str = "double-integrator",
        gamma: float | None = None,
        overrides: _options.Overrides = None,
        *,
        action_xy: Any = None,
        action_rot: Any = None,
        **solver: Any,
    ) -> None:
        self.controller = Controller(controller, robot, gamma, overrides, **solver)
        self.name = self.controller.name
        self.trainable = False
        self.multiagent_training = None
        self.kinematics = self.controller.kinematics
        self.time_step: float | None = None
        self.phase: str | None = None
        self.device: Any = None
        self.env: Any = None
        self.model: Any = None
        self.last_state: Any = None
        self.last_decision: Decision | None = None
        self._action_xy = action_xy
        self._action_rot = action_rot

    def configure(self, config: Any) -> None:
        """CrowdNav's ``policy.configure(policy_config)``: a ``[mpc]`` section, if the config
        has one, may name the ``controller``, ``robot`` and ``gamma``."""
        if config is None or not config.has_section("mpc"):
            return
        section = config["mpc"]
        gamma = section.get("gamma")
        self.controller = Controller(
            section.get("controller", self.controller.name),
            section.get("robot", self.controller.robot),
            float(gamma) if gamma is not None else self.controller.gamma,
        )
        self.name = self.controller.name
        self.kinematics = self.controller.kinematics

    def set_phase(self, phase: str) -> None:
        """Records the phase (``train``, ``val``, ``test``); the controller does not use it."""
        self.phase = phase

    def set_device(self, device: Any) -> None:
        """Records the device; the controller runs on the CPU."""
        self.device = device

    def set_env(self, env: Any) -> None:
        """Records the environment, whose ``global_time`` tells a new episode."""
        self.env = env

    def get_model(self) -> Any:
        """``None``: the policy has no trainable model."""
        return self.model

    def reset(self) -> None:
        """Forgets the previous episode (the controller's warm starts)."""
        self.controller.reset()

    def predict(self, state: Any) -> Any:
        """The action for CrowdNav's ``JointState`` ``state``."""
        if self.time_step is None:
            raise InvalidInput(
                "the policy's time_step is not set: CrowdNav's environment sets it at reset, "
                "or set policy.time_step"
            )
        if getattr(self.env, "global_time", None) == 0:
            self.controller.reset()
        s = state.self_state
        robot = [s.px, s.py, s.vx, s.vy, s.radius, s.gx, s.gy, s.v_pref, s.theta]
        humans = [[h.px, h.py, h.vx, h.vy, h.radius] for h in state.human_states]
        decision = self.controller.act(robot, humans, self.time_step)
        self.last_state = state
        self.last_decision = decision
        return self._crowdnav_action(decision, s)

    def _crowdnav_action(self, decision: Decision, s: Any) -> Any:
        loaded = _crowd_sim_actions()
        xy = self._action_xy or (loaded[0] if loaded else ActionXY)
        rot = self._action_rot or (loaded[1] if loaded else ActionRot)
        a = decision.action
        dt = float(self.time_step)
        if a.kind == "velocity":
            return xy(a.x, a.y)
        if a.kind == "acceleration":
            return xy(s.vx + 0.5 * a.x * dt, s.vy + 0.5 * a.y * dt)
        if a.kind == "unicycle":
            return rot(a.x, a.y * dt)
        return rot(0.0, 0.0) if self.kinematics == "unicycle" else xy(0.0, 0.0)

    @staticmethod
    def reach_destination(state: Any) -> bool:
        """CrowdNav's test: the robot is within its radius of the goal."""
        s = state.self_state
        return bool(((s.px - s.gx) ** 2 + (s.py - s.gy) ** 2) ** 0.5 < s.radius)
