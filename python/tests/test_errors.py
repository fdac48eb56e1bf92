"""Bad input raises InvalidInput (a ValueError) with the command line's message."""

from __future__ import annotations

import pytest

import crowdnav_mpc as cm

# (keyword arguments of Controller, the same as `crowdnav run` flags)
CONTROLLERS = [
    ({"name": "PID"}, ["--controller", "PID"]),
    ({"name": "Ours", "gamma": 1.5}, ["--controller", "Ours", "--gamma", "1.5"]),
    ({"name": "Ours", "gamma": 0.0}, ["--controller", "Ours", "--gamma", "0"]),
    ({"name": "MPC-DC", "gamma": 0.1}, ["--controller", "MPC-DC", "--gamma", "0.1"]),
    ({"name": "Ours", "robot": "tank"}, ["--controller", "Ours", "--robot", "tank"]),
    ({"name": "Ours", "overrides": {"a_max": -1}}, ["--controller", "Ours", "--set", "a_max=-1"]),
    ({"name": "Ours", "overrides": {"dt": 0.1}}, ["--controller", "Ours", "--set", "dt=0.1"]),
    ({"name": "Ours", "overrides": {"wheels": 3}}, ["--controller", "Ours", "--set", "wheels=3"]),
    ({"name": "Ours", "overrides": [("eta", 0.05)], "gamma": 0.1},
     ["--controller", "Ours", "--set", "eta=0.05", "--gamma", "0.1"]),
    ({"name": "Ours", "overrides": {"gamma": 0.2}, "gamma": 0.1},
     ["--controller", "Ours", "--set", "gamma=0.2", "--gamma", "0.1"]),
    ({"name": "Ours", "overrides": {"spread": -1}}, ["--controller", "Ours", "--set", "spread=-1"]),
    ({"name": "Ours", "overrides": {"a_max": float("nan")}}, ["--controller", "Ours", "--set", "a_max=nan"]),
    ({"name": "Ours", "solver": "newton"}, ["--controller", "Ours", "--solver", "newton"]),
    ({"name": "Ours", "overrides": {"slots": 7}}, ["--controller", "Ours", "--set", "slots=7"]),
    ({"name": "Ours", "budget_ms": 0}, ["--controller", "Ours", "--budget-ms", "0"]),
]

ENVS = [
    ({"time_step": -0.1}, ["--time-step=-0.1"]),
    ({"time_step": 30.0}, ["--time-step", "30"]),
    ({"humans": -1}, ["--humans=-1"]),
    ({"humans": 400}, ["--humans", "400"]),
    ({"phase": "exam"}, ["--phase", "exam"]),
    ({"crossing": "diamond"}, ["--crossing", "diamond"]),
]


def cli_message(cli, args: list[str]) -> str:
    done = cli(*args)
    assert done.returncode == 2, (args, done.stdout, done.stderr)
    assert done.stderr.startswith("error: "), done.stderr
    return done.stderr


@pytest.mark.parametrize("kwargs,flags", CONTROLLERS)
def test_a_bad_controller_raises_the_command_lines_message(cli, kwargs, flags):
    with pytest.raises(cm.InvalidInput) as raised:
        cm.Controller(**kwargs)
    assert isinstance(raised.value, ValueError)
    message = str(raised.value)
    assert message
    assert cli_message(cli, ["run", "--case", "0", *flags]).startswith("error: " + message)


@pytest.mark.parametrize("kwargs,flags", ENVS)
def test_a_bad_environment_raises_the_command_lines_message(cli, kwargs, flags):
    with pytest.raises(cm.InvalidInput) as raised:
        cm.CrowdNavEnv(**kwargs).reset(case=0)
    message = str(raised.value)
    args = ["run", "--controller", "ORCA", "--case", "0", *flags]
    assert cli_message(cli, args).startswith("error: " + message)


@pytest.mark.parametrize("case,phase", [(500, None), (-1, None), (100, "val")])
def test_a_bad_case_raises_the_command_lines_message(cli, case, phase):
    env = cm.CrowdNavEnv(phase=phase)
    with pytest.raises(cm.InvalidInput) as raised:
        env.reset(case=case)
    args = ["run", "--controller", "ORCA", f"--case={case}"] + (["--phase", phase] if phase else [])
    assert cli_message(cli, args).startswith("error: " + str(raised.value))


@pytest.mark.parametrize(
    "kwargs,flags",
    [
        ({"controllers": ["ORCA", "orca"]}, ["--controllers", "ORCA,orca"]),
        ({"controllers": "ORCA,PID"}, ["--controllers", "ORCA,PID"]),
        ({"gammas": [0.1, 2]}, ["--gammas", "0.1,2"]),
        ({"cases": 0}, ["--cases", "0"]),
        ({"cases": 501}, ["--cases", "501"]),
        ({"jobs": 0}, ["--jobs", "0"]),
        ({"gammas": [0.1], "overrides": {"gamma": 0.1}}, ["--gammas", "0.1", "--set", "gamma=0.1"]),
    ],
)
def test_a_bad_table_raises_the_command_lines_message(cli, tmp_path, kwargs, flags):
    with pytest.raises(cm.InvalidInput) as raised:
        cm.run_table(**kwargs)
    args = ["table", "--out", str(tmp_path / "out"), *flags]
    assert cli_message(cli, args).startswith("error: " + str(raised.value))
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "robot,humans,message",
    [
        ([0.0] * 8, [], "must be an array of shape \\(9,\\)"),
        ([[0.0] * 9], [], "must be an array of shape \\(9,\\)"),
        ([0.0] * 9, [[0.0] * 4], "shape \\(n, 5\\)"),
        ([0.0] * 9, [0.0] * 5, "shape \\(n, 5\\)"),
        (["a"] * 9, [], "must be numbers"),
        ([0.0] * 9, None, "shape \\(n, 5\\)"),
    ],
)
def test_an_observation_of_the_wrong_shape_raises(robot, humans, message):
    with pytest.raises(cm.InvalidInput, match=message):
        cm.Controller("Ours").act(robot, humans, 0.2)


def test_other_bad_input_raises():
    with pytest.raises(cm.InvalidInput, match="time step must be a number"):
        cm.Controller("Ours").act([0.0] * 9, [], "fast")
    with pytest.raises(cm.InvalidInput, match="case must be an integer"):
        cm.CrowdNavEnv().reset(case=1.5)
    with pytest.raises(cm.InvalidInput, match="call reset first"):
        cm.CrowdNavEnv().step([0.0, 0.0])
    with pytest.raises(cm.InvalidInput, match="time_step is not set"):
        cm.MpcPolicy().predict(None)
