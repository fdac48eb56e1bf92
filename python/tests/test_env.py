"""An episode through the Python environment is the episode of ``crowdnav run``."""

from __future__ import annotations

import numpy as np
import pytest

import crowdnav_mpc as cm
from helpers import read_trajectory, run_output

EPISODES = [
    ("double-integrator", "ORCA", None, 7, []),
    ("double-integrator", "MPC-DC", None, 3, []),
    ("double-integrator", "Ours", 0.1, 11, []),
    ("unicycle", "Ours", 0.08, 12, []),
    ("double-integrator", "ORCA", None, 5, ["--visible", "--time-step", "0.25"]),
    ("double-integrator", "MPC-D-CBF", 0.12, 9, ["--humans", "8", "--randomize-attributes"]),
    ("unicycle", "MPC-DC", None, 4, ["--phase", "val", "--crossing", "square"]),
]


def env_options(flags: list[str]) -> dict:
    """The keyword arguments of ``flags`` for :class:`CrowdNavEnv`."""
    out: dict = {}
    i = 0
    while i < len(flags):
        name = flags[i][2:].replace("-", "_")
        if name in ("visible", "randomize_attributes"):
            out[name] = True
            i += 1
        else:
            value = flags[i + 1]
            out[name] = int(value) if name == "humans" else float(value) if name == "time_step" else value
            i += 2
    return out


@pytest.mark.parametrize("robot,name,gamma,case,flags", EPISODES)
def test_an_episode_equals_the_command_lines(cli, tmp_path, robot, name, gamma, case, flags):
    path = tmp_path / "trajectory.csv"
    args = ["run", "--controller", name, "--case", str(case), "--robot", robot, *flags]
    args += ["--gamma", str(gamma)] if gamma is not None else []
    done = cli(*args, "--trajectory", str(path))
    assert done.returncode == 0, done.stderr
    printed = run_output(done.stdout)
    states, failed = read_trajectory(path)

    env = cm.CrowdNavEnv(robot, **env_options(flags))
    episode = cm.run_episode(env, cm.Controller(name, robot, gamma), case)
    assert episode["outcome"] == printed["outcome"]
    assert episode["steps"] == int(printed["steps"])
    assert f"{episode['time']:.3f} s" == printed["time"]
    assert episode["danger_steps"] == int(printed["danger steps"])
    assert episode["failures"] == int(printed["solver failures"])
    assert f"{episode['min_dist']:.4f} m" == printed["min clearance"]
    # Every state of every agent at every step, bit for bit, and the steps that braked.
    assert episode["trajectory"].shape == states.shape
    assert np.array_equal(episode["trajectory"], states)
    assert np.array_equal(episode["solver_failed"], failed)


def test_the_step_api_is_gymnasiums():
    env = cm.CrowdNavEnv()
    obs, info = env.reset(seed=3)
    assert info["case"] == 3 and env.case == 3
    assert obs["robot"].shape == (9,) and obs["humans"].shape == (5, 5)
    assert list(obs["robot"][[0, 1, 5, 6]]) == [0.0, -4.0, 0.0, 4.0]
    orca = cm.Controller("ORCA")
    rewards, terminated, truncated = [], False, False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(orca.act(**obs, time_step=env.time_step))
        rewards.append(reward)
        if info["outcome"] == "danger":
            assert -0.02 <= reward < 0
    assert info["episode_outcome"] in ("success", "collision")
    assert rewards[-1] == (1.0 if info["episode_outcome"] == "success" else -0.25)
    with pytest.raises(cm.InvalidInput, match="call reset"):
        env.step(cm.Action("brake", 0.0, 0.0))
    _, info = env.reset()
    assert info["case"] == 4


def test_a_timeout_truncates():
    env = cm.CrowdNavEnv(humans=0)
    env.reset(case=0)
    truncated = terminated = False
    steps = 0
    while not (terminated or truncated):
        _, reward, terminated, truncated, info = env.step(cm.Action("brake", 0.0, 0.0))
        steps += 1
    assert truncated and not terminated and info["episode_outcome"] == "timeout" and reward == 0.0
    # The step that starts at the time limit less one second (24 s) times out; 0.2 s added up
    # 120 times falls just short of 24, so it is the 122nd.
    assert steps == info["steps"] == 122
    assert abs(info["time"] - 24.4) < 1e-9


def test_actions_of_every_form():
    env = cm.CrowdNavEnv("unicycle")
    env.reset(case=0)
    env.step([0.5, 0.1])
    heading = env.observation()["robot"][8]
    assert heading == np.pi / 2 + 0.2 * 0.1
    env.step(cm.policy.ActionXY(0.0, 0.5))
    assert list(env.observation()["robot"][2:4]) == [0.0, 0.5]
    with pytest.raises(cm.InvalidInput, match="finite"):
        env.step([float("nan"), 0.0])
    with pytest.raises(cm.InvalidInput, match="unknown action kind"):
        env.step(cm.Action("teleport", 0.0, 0.0))
    with pytest.raises(cm.InvalidInput):
        env.step("fast")
    with pytest.raises(cm.InvalidInput, match="ActionRot"):
        env.step(cm.ActionRot(0.5, 0.1))
