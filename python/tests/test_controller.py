"""The controllers from Python decide exactly what the Rust controllers decided in
``crowdnav run``, on the observations that run recorded."""

from __future__ import annotations

import math

import numpy as np
import pytest

import crowdnav_mpc as cm
from helpers import read_trajectory

# CrowdNav's robot and human attributes (crowdnav's defaults): radius 0.3, preferred speed 1,
# the robot's goal at (0, 4).
RADIUS, V_PREF, GOAL = 0.3, 1.0, (0.0, 4.0)

CASES = [
    ("double-integrator", "ORCA", None, 0),
    ("double-integrator", "MPC-DC", None, 1),
    ("double-integrator", "MPC-D-CBF", 0.08, 2),
    ("double-integrator", "Ours", 0.1, 3),
    ("unicycle", "SCMPC-CBF", 0.12, 4),
    ("unicycle", "Ours", 0.1, 5),
]


def observation(row: np.ndarray) -> tuple[list[float], list[list[float]]]:
    """The observation of one trajectory row (time, robot px py vx vy heading, humans)."""
    _, px, py, vx, vy, heading = row[:6]
    robot = [px, py, vx, vy, RADIUS, GOAL[0], GOAL[1], V_PREF, heading]
    humans = [[*row[i : i + 4], RADIUS] for i in range(6, len(row), 4)]
    return robot, humans


def advance(robot_row: np.ndarray, action: cm.Action, dt: float) -> list[float]:
    """The robot's ``px, py, vx, vy, heading`` after one step of ``action``, integrated as the
    Rust environment integrates it (same operations in the same order)."""
    px, py, vx, vy, th = robot_row
    if action.kind == "acceleration":
        ax, ay = action.x, action.y
        return [px + vx * dt + 0.5 * ax * dt * dt, py + vy * dt + 0.5 * ay * dt * dt,
                vx + ax * dt, vy + ay * dt, th]
    if action.kind == "velocity":
        return [px + action.x * dt, py + action.y * dt, action.x, action.y, th]
    if action.kind == "unicycle":
        v, omega = action.x, action.y
        return [px + dt * v * math.cos(th), py + dt * v * math.sin(th),
                v * math.cos(th), v * math.sin(th), th + dt * omega]
    assert action.kind == "brake"
    return [px, py, 0.0, 0.0, th]


@pytest.mark.parametrize("robot,name,gamma,case", CASES)
def test_actions_reproduce_the_recorded_run(cli, tmp_path, robot, name, gamma, case):
    path = tmp_path / "trajectory.csv"
    args = ["run", "--controller", name, "--case", str(case), "--robot", robot]
    args += ["--gamma", str(gamma)] if gamma is not None else []
    done = cli(*args, "--trajectory", str(path))
    assert done.returncode == 0, done.stderr
    states, failed = read_trajectory(path)
    dt = 0.2
    controller = cm.Controller(name, robot, gamma)
    controller.reset()
    assert len(states) > 10
    for k in range(len(states) - 1):
        robot_state, humans = observation(states[k])
        decision = controller.act(robot_state, humans, dt)
        assert decision.solver_failed == failed[k + 1], f"step {k}"
        # Every robot field of the next recorded state, bit for bit.
        assert advance(states[k][1:6], decision.action, dt) == list(states[k + 1][1:6]), f"step {k}"
        if name == "ORCA":
            assert decision.solve_time is None and decision.status == "no-solve"
        else:
            assert decision.solve_time is not None and decision.solve_time > 0


def test_a_decision_carries_the_solve_diagnostics():
    env = cm.CrowdNavEnv()
    obs, _ = env.reset(case=0)
    ours = cm.Controller("ours", gamma=0.08)
    assert (ours.name, ours.gamma, ours.robot, ours.kinematics) == ("Ours", 0.08, "double-integrator", "holonomic")
    d = ours.act(**obs, time_step=env.time_step)
    assert d.status == "solved" and d.action.kind == "acceleration"
    assert d.penalty_exact is True and d.failure is None and d.brake_reason is None
    assert d.action.array().shape == (2,)
    assert cm.Controller("Ours", "unicycle").kinematics == "unicycle"
    assert cm.Controller("ORCA", "unicycle").kinematics == "holonomic"


def test_a_non_finite_observation_brakes_without_a_crash():
    ours = cm.Controller("Ours")
    robot = [0.0, -4.0, 0.0, 0.0, 0.3, 0.0, 4.0, 1.0, math.pi / 2]
    d = ours.act(robot, [[1.0, 0.0, float("nan"), 0.0, 0.3]], 0.2)
    assert d.solver_failed and d.action.kind == "brake"
    assert "human 0" in d.brake_reason
    robot[0] = float("inf")
    d = ours.act(robot, [], 0.2)
    assert d.solver_failed and "not finite" in d.brake_reason
    d = ours.act([0.0, -4.0, 0.0, 0.0, 0.3, 0.0, 4.0, 1.0, 0.0], [], -0.2)
    assert d.solver_failed and d.action.kind == "brake"


def test_more_obstacle_slots_see_more_humans():
    env = cm.CrowdNavEnv(humans=8)
    obs, _ = env.reset(case=0)
    assert obs["humans"].shape == (8, 5)
    wide = cm.Controller("Ours", overrides={"slots": 10})
    d = wide.act(**obs, time_step=env.time_step)
    assert d.status == "solved"
